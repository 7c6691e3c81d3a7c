"""SimRig closes the loop: pulses → servos → forward kinematics → ball → frames."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stewart_gui.core.boards import BoardDisconnected, ServoBoard, open_board
from stewart_gui.core.kinematics import forward_kinematics
from stewart_gui.core.loop import SimClock
from stewart_gui.core.sim import BALLS, PlantConfig
from stewart_gui.core.sim.rig import SimConfig, SimRig
from stewart_gui.core.sources import FrameSource, SourceError


def _rig(**kw) -> tuple[SimRig, SimClock]:
    clock = SimClock()
    rig = SimRig(SimConfig(**kw), clock=clock)
    rig.connect()
    return rig, clock


def _run(rig, clock, seconds, dt=0.01):
    for _ in range(int(round(seconds / dt))):
        clock.sleep_until(clock.now() + dt)
        rig.advance_to(clock.now())


def test_plate_pose_is_the_forward_kinematics_of_the_actual_servo_angles():
    rig, clock = _rig()
    rig.write_pulses(rig.calibration.angles_to_pulses(rig.solver.angles_deg(4.0, -3.0)).pulses_us)
    _run(rig, clock, 0.5)
    fk = forward_kinematics(rig.geometry, rig.servos.angles_deg)
    np.testing.assert_allclose(rig.pose, fk.as_array(), atol=1e-6)
    # Dead band and resolution leave the plate near, not exactly at, the command.
    assert rig.tilt_deg == pytest.approx((4.0, -3.0), abs=0.3)


def test_servo_speed_delays_the_plate():
    # 0.17 s/60°: a 10° servo move takes at least 28 ms, so after 10 ms the plate lags.
    rig, clock = _rig()
    rig.write_pulses(rig.calibration.angles_to_pulses(rig.solver.angles_deg(8.0, 0.0)).pulses_us)
    moves = []
    prev = rig.servos.angles_deg.copy()
    for _ in range(30):
        _run(rig, clock, 0.01)
        moves.append(np.abs(rig.servos.angles_deg - prev).max())
        prev = rig.servos.angles_deg.copy()
    assert max(moves) <= 60.0 / 0.17 * 0.01 + 1e-9
    assert rig.tilt_deg[0] == pytest.approx(8.0, abs=0.3)


def test_unreachable_command_saturates_instead_of_failing():
    rig, clock = _rig()
    rig.write_pulses(np.full(6, 2300.0))  # every servo to its limit pulse
    _run(rig, clock, 1.0)
    angles = rig.servos.angles_deg
    assert np.all(angles <= rig.geometry.servo_max_deg)
    assert np.all(angles >= rig.geometry.servo_min_deg)
    assert np.all(np.isfinite(rig.pose))


def test_ideal_mode_set_tilt_rolls_the_ball_by_the_law():
    rig, clock = _rig(ideal=True, plant=PlantConfig(ball=BALLS["steel"], rolling_resistance=0.0))
    rig.place_ball(-100.0, 0.0)
    rig.set_tilt(0.0, 1.5)
    _run(rig, clock, 0.5)
    expected = -100.0 + 0.5 * (5 / 7) * 9810 * math.sin(math.radians(1.5)) * 0.25
    assert rig.ball_mm[0] == pytest.approx(expected, rel=0.02)


def test_ideal_mode_pulses_apply_at_once():
    rig, _ = _rig(ideal=True)
    rig.write_pulses(rig.calibration.angles_to_pulses(rig.solver.angles_deg(-2.0, 3.0)).pulses_us)
    assert rig.tilt_deg == pytest.approx((-2.0, 3.0), abs=0.15)  # within the servo resolution


def test_frames_come_at_the_frame_rate_with_the_latency():
    rig, clock = _rig()
    rig.set_latency(2)
    rig.open()
    frames = []
    for _ in range(100):
        clock.sleep_until(clock.now() + 0.005)
        f = rig.read()
        if f is not None:
            frames.append((clock.now(), f))
    # 0.5 s at 60 fps, less the two frames still in flight.
    assert len(frames) == pytest.approx(30 - 2, abs=1)
    indices = [f.index for _, f in frames]
    assert indices == sorted(set(indices))
    for now, f in frames:
        assert now - f.timestamp_s == pytest.approx(2 / 60, abs=0.006)
        assert f.image_bgr.shape == (480, 640, 3)


def test_failures_can_be_injected():
    rig, _ = _rig()
    rig.open()
    rig.fail_camera()
    with pytest.raises(SourceError, match="camera"):
        rig.read()
    rig.fail_board()
    with pytest.raises(BoardDisconnected, match="board"):
        rig.write_pulses(np.full(6, 1500.0))
    assert not rig.connected
    rig.fail_board(False)
    assert rig.reconnect().kind == "sim" and rig.connected


def test_rig_is_both_frame_source_and_servo_board_and_opens_by_kind():
    rig = open_board("sim", "sim://")
    assert isinstance(rig, SimRig)
    assert isinstance(rig, FrameSource) and isinstance(rig, ServoBoard)
    info = rig.connect()
    assert info.limits.min_us[0] == 700.0 and info.limits.max_us[0] == 2300.0
    rig.write_pulses(np.full(6, 1500.0))
    status = rig.read_status()
    assert status.connected and status.counters.sent == 1 and len(status.outputs_us) == 6


def test_bad_settings_are_refused():
    rig, _ = _rig()
    with pytest.raises(ValueError, match="latency"):
        rig.set_latency(-1)
    with pytest.raises(ValueError, match="ping-pong"):
        rig.set_ball("bowling")
    with pytest.raises(ValueError, match="speed"):
        rig.set_servo_speed(0)


def _frames_with(prefetch: bool, change=None, n: int = 40):
    from stewart_gui.core.sim.camera import CameraConfig

    rig, clock = _rig(camera=CameraConfig(noise_sigma=6.0, gradient=0.2, latency_frames=1))
    rig.place_ball(60.0, -40.0)
    rig.write_pulses(rig.calibration.angles_to_pulses(rig.solver.angles_deg(3.0, -2.0)).pulses_us)
    rig.open()
    frames = []
    for i in range(n):
        clock.sleep_until(clock.now() + 1 / 60)
        f = rig.read()
        if f is not None:
            frames.append(f)
        if prefetch:
            rig.prefetch()
        if change is not None and i == n // 2:
            change(rig)
    return frames


def test_a_frame_drawn_ahead_is_the_frame_read_would_have_drawn():
    """prefetch() draws the next frame in the loop's idle time: the same pixels, noise and all."""
    plain, ahead = _frames_with(False), _frames_with(True)
    assert len(plain) == len(ahead) >= 35
    for a, b in zip(plain, ahead):
        assert (a.index, a.timestamp_s) == (b.index, b.timestamp_s)
        np.testing.assert_array_equal(a.image_bgr, b.image_bgr)
    assert len({f.image_bgr.tobytes() for f in ahead}) == len(ahead)  # noise differs frame to frame


@pytest.mark.parametrize(
    "change",
    [
        lambda rig: rig.set_gradient(0.6),
        lambda rig: rig.set_camera_orientation(90, True),
        lambda rig: rig.set_ball("steel"),
    ],
)
def test_a_change_between_prefetch_and_read_shows_in_the_next_frame(change):
    plain, ahead = _frames_with(False, change), _frames_with(True, change)
    for a, b in zip(plain, ahead):
        np.testing.assert_array_equal(a.image_bgr, b.image_bgr)
