"""ControlLoop on the simulator: the chain closes, faults level the plate, telemetry is kept."""

from __future__ import annotations

import csv
import threading

import numpy as np
import pytest

from stewart_gui.core.control import PIDController, make_estimator
from stewart_gui.core.geometry import PlatformGeometry, Pose
from stewart_gui.core.kinematics import inverse_kinematics
from stewart_gui.core.loop import (
    FRAME_MARGIN_S,
    TELEMETRY_FIELDS,
    ControlLoop,
    IdealSensor,
    LoopConfig,
    LoopState,
    PoseSolver,
    Recorder,
    SimClock,
    SteadyStamps,
    Telemetry,
    WallClock,
)
from stewart_gui.core.sim.rig import SimConfig, SimRig
from stewart_gui.core.sources import Frame


def _pid(**gains) -> PIDController:
    """A brisk PD (the defaults are a gentle starting point)."""
    return PIDController(**{"kp": 0.1, "ki": 0.0, "kd": 0.05, **gains})


def _loop(rig_config=None, loop_config=None, clock=None):
    clock = clock or SimClock()
    rig = SimRig(rig_config or SimConfig(), clock=clock)
    rig.connect()
    loop = ControlLoop(
        sensor=IdealSensor(rig),
        board=rig,
        controller=_pid(),
        estimator=make_estimator("lowpass"),
        clock=clock,
        config=loop_config,
    )
    return loop, rig


@pytest.mark.parametrize(
    ("roll", "pitch", "yaw", "offset"),
    [(0, 0, 0, None), (3, -2, 0, None), (-6, 5, 4, (2.0, -1.0, 5.0))],
)
def test_pose_solver_matches_inverse_kinematics(roll, pitch, yaw, offset):
    g = PlatformGeometry.default()
    x, y, z = offset or (0, 0, 0)
    expected = inverse_kinematics(g, Pose(x, y, z, roll, pitch, yaw)).servo_angles_deg
    np.testing.assert_allclose(
        PoseSolver(g).angles_deg(roll, pitch, yaw, offset), expected, atol=1e-9
    )


def test_loop_brings_the_ball_from_a_corner_to_the_centre():
    loop, rig = _loop()
    rig.place_ball(120.0, -120.0)
    assert loop.run(15.0) is LoopState.IDLE
    assert np.hypot(*rig.ball_mm) < 10.0
    tel = loop.telemetry.latest()
    assert len(tel["t_s"]) == loop.ticks == pytest.approx(1500, abs=2)
    assert np.all(np.diff(tel["t_s"]) > 0)
    # The ball at +x, -y needs negative pitch and negative roll (docs/architecture.md).
    assert tel["pitch_deg"][1] < 0 and tel["roll_deg"][1] < 0


def test_ball_vanishing_faults_and_levels_the_plate():
    loop, rig = _loop()
    rig.set_rim(False)
    rig.place_ball(100.0, 0.0, 2000.0, 0.0)  # flung off the edge
    events = []
    loop.fault_raised.connect(events.append)
    assert loop.run(3.0) is LoopState.FAULT
    assert "ball lost" in loop.reason and events == [loop.reason]
    rig.advance_to(rig.clock.now() + 1.0)
    assert rig.tilt_deg == pytest.approx((0.0, 0.0), abs=0.2)


def test_on_fault_hold_leaves_the_plate_tilted():
    loop, rig = _loop(loop_config=LoopConfig(on_fault="hold"))
    rig.place_ball(120.0, 0.0)
    loop.run(0.3)
    tilt = rig.tilt_deg
    assert abs(tilt[1]) > 1.0
    rig.fail_board()
    assert loop.run(1.0) is LoopState.FAULT and "board lost" in loop.reason
    assert rig.tilt_deg == pytest.approx(tilt, abs=0.5)


def test_camera_failure_is_a_fault_with_its_reason():
    loop, rig = _loop()
    states = []
    loop.state_changed.connect(lambda s, r: states.append(s))
    rig.fail_camera()
    loop.sensor = _FailingSensor()
    assert loop.run(1.0) is LoopState.FAULT
    assert loop.reason.startswith("camera lost")
    assert states == ["running", "fault"]


class _FailingSensor:
    def read(self):
        raise OSError("unplugged")


def test_a_sensor_that_goes_quiet_is_camera_lost():
    loop, _ = _loop(loop_config=LoopConfig(camera_timeout_s=0.2))
    loop.sensor = _QuietSensor()
    assert loop.run(1.0) is LoopState.FAULT
    assert "no frame" in loop.reason


class _QuietSensor:
    def read(self):
        return None


def test_estop_levels_and_stays_stopped_until_reset():
    loop, rig = _loop()
    rig.place_ball(120.0, 120.0)
    loop.run(0.3)
    loop.estop()
    assert loop.state is LoopState.ESTOP
    assert loop.run(1.0) is LoopState.ESTOP  # refuses to run
    rig.advance_to(rig.clock.now() + 1.0)
    assert rig.tilt_deg == pytest.approx((0.0, 0.0), abs=0.2)
    loop.reset()
    assert loop.state is LoopState.IDLE


def test_an_outside_estop_flag_is_read_every_tick_and_ends_the_run_level():
    """The loop's process reads the GUI's E-STOP flag (shared memory) at every tick."""
    loop, rig = _loop()
    flag = [False]
    ticks_at_press = []

    def pressed() -> bool:
        if not flag[0] and loop.ticks >= 20:
            flag[0] = True  # pressed between two ticks, no call into the loop
            ticks_at_press.append(loop.ticks)
        return flag[0]

    loop.estop_requested = pressed
    rig.place_ball(120.0, 120.0)
    assert loop.run(5.0) is LoopState.ESTOP  # the run ends at the next tick, in E-STOP
    assert loop.ticks == ticks_at_press[0]  # no pulse written after the press
    rig.advance_to(rig.clock.now() + 1.0)
    assert rig.tilt_deg == pytest.approx((0.0, 0.0), abs=0.2)


def test_same_seed_gives_identical_runs():
    runs = []
    for _ in range(2):
        loop, rig = _loop(SimConfig(seed=4))
        rig.place_ball(-110.0, 90.0)
        loop.run(3.0)
        tel = loop.telemetry.latest()
        runs.append(np.column_stack([tel["x_mm"], tel["y_mm"], tel["pulse0_us"]]))
    np.testing.assert_array_equal(runs[0], runs[1])


def test_setpoint_and_controller_swap_while_running():
    loop, rig = _loop()
    rig.place_ball(0.0, 0.0)
    loop.set_setpoint(lambda t: (60.0, 0.0) if t > 0.5 else (0.0, 0.0))
    loop.run(8.0)
    assert rig.ball_mm[0] == pytest.approx(60.0, abs=10.0)
    loop.set_controller(_pid(kp=0.0, kd=0.0))
    loop.run(0.5)
    assert np.allclose(loop.telemetry.series("pitch_cmd_deg", 0.4), 0.0)


def test_thread_start_and_stop_in_real_time():
    loop, rig = _loop(clock=WallClock())
    ticked = threading.Event()
    loop.tick_done.connect(lambda i: ticked.set() if i >= 5 else None)
    loop.start()
    assert ticked.wait(10.0)
    loop.stop()
    assert loop.state is LoopState.IDLE
    assert not loop._thread.is_alive()


def test_telemetry_ring_buffer_keeps_the_newest_rows_in_order():
    tel = Telemetry(("t_s", "v"), capacity=5)
    for i in range(8):
        tel.append(np.array([i * 0.1, i]))
    assert len(tel) == 5 and tel.count == 8
    np.testing.assert_array_equal(tel.series("v"), [3, 4, 5, 6, 7])
    np.testing.assert_array_equal(tel.latest(0.2)["v"], [5, 6, 7])
    with pytest.raises(KeyError, match="no telemetry field"):
        tel.series("nope")


def test_recorder_writes_one_row_per_tick_and_a_video(tmp_path):
    loop, rig = _loop()
    rig.place_ball(50.0, 0.0)
    rec = Recorder(tmp_path / "run.csv", video_path=tmp_path / "run.avi", fps=100)
    loop.recorder = rec
    loop.run(0.5)
    frame = np.zeros((48, 64, 3), np.uint8)
    rec.write(np.zeros(len(TELEMETRY_FIELDS)), frame)
    rec.close()
    rows = list(csv.reader((tmp_path / "run.csv").open()))
    assert rows[0] == list(TELEMETRY_FIELDS)
    assert len(rows) - 1 == loop.ticks + 1
    assert float(rows[1][TELEMETRY_FIELDS.index("x_mm")]) == pytest.approx(50.0, abs=1.0)
    assert (tmp_path / "run.avi").stat().st_size > 0


def test_bad_loop_config_is_refused():
    with pytest.raises(ValueError, match="on_fault"):
        LoopConfig(on_fault="panic")


class _Recording(PIDController):
    def __init__(self):
        super().__init__()
        self.seen = []

    def update(self, s, sp, dt):
        self.seen.append(s.vx_mm_s)
        return super().update(s, sp, dt)


@pytest.mark.parametrize(("relative", "expected"), [(True, -100.0), (False, 0.0)])
def test_controller_sees_the_rate_of_the_error_for_a_moving_setpoint(relative, expected):
    loop, rig = _loop(loop_config=LoopConfig(relative_rate=relative))
    ctl = _Recording()
    loop.set_controller(ctl)
    loop.set_setpoint(lambda t: (100.0 * t, 0.0))  # 100 mm/s along x
    loop.run(0.03)  # the ball has barely started to move
    assert ctl.seen[-1] == pytest.approx(expected, abs=3.0)
    assert abs(loop.telemetry.series("vx_mm_s")[-1]) < 3.0  # telemetry: the ball's own velocity


def test_a_failing_recorder_is_dropped_and_the_loop_goes_on(tmp_path):
    loop, rig = _loop()
    rig.place_ball(60.0, 0.0)
    rec = Recorder(tmp_path / "run.csv")
    rec.close()  # writing to a closed file fails as a full disk would
    loop.recorder = rec
    assert loop.run(0.5) is LoopState.IDLE
    assert loop.recorder is None and "recording stopped" in loop.recorder_error
    assert loop.ticks == pytest.approx(50, abs=2)


def test_telemetry_fields_hold_what_their_names_say():
    loop, rig = _loop()
    rig.place_ball(80.0, -40.0)
    loop.set_setpoint((10.0, 5.0))
    loop.run(0.5)
    tel = loop.telemetry.latest()
    np.testing.assert_allclose(tel["error_x_mm"], tel["setpoint_x_mm"] - tel["x_mm"])
    np.testing.assert_allclose(tel["error_y_mm"], tel["setpoint_y_mm"] - tel["y_mm"])
    assert np.all(tel["setpoint_x_mm"] == 10.0) and np.all(tel["ball_seen"] == 1.0)
    angles = np.column_stack([tel[f"servo{i}_deg"] for i in range(6)])
    pulses = np.column_stack([tel[f"pulse{i}_us"] for i in range(6)])
    np.testing.assert_allclose(pulses[-1], loop.calibration.angles_to_pulses(angles[-1]).pulses_us)
    np.testing.assert_allclose(
        angles[-1], PoseSolver(loop.geometry).angles_deg(tel["roll_deg"][-1], tel["pitch_deg"][-1])
    )
    assert np.all(tel["work_ms"] >= tel["sense_ms"]) and np.all(tel["dt_s"] > 0)


def test_the_vision_sees_the_tilt_the_loop_just_sent():
    """A round plate's outline alone cannot tell which way it tilts: the loop hands the pipeline
    the roll and pitch it sent, for the next frame (core/vision: ``process(tilt_deg=)``)."""
    from stewart_gui.core.experiment import ExperimentConfig, build_sim_loop

    loop, sim = build_sim_loop(_pid(), ExperimentConfig(duration_s=0.5))
    sim.place_ball(100.0, -60.0)
    seen = []
    read = loop.sensor.read
    loop.sensor.read = lambda: (seen.append(loop.sensor.tilt_deg), read())[1]
    loop.run(0.5)
    t = loop.telemetry.latest(10.0)
    hints = [h for h in seen if h is not None]  # none before the first command went out
    assert seen[0] is None and len(hints) >= 25
    # each frame's hint is the command of the tick before it, as the telemetry recorded it
    cmds = np.c_[t["roll_cmd_deg"], t["pitch_cmd_deg"]]
    np.testing.assert_allclose(np.array(hints[-20:]), cmds[-21:-1])
    assert np.abs(t["roll_cmd_deg"]).max() > 1.0 and np.abs(t["pitch_cmd_deg"]).max() > 1.0


def test_the_plates_routine_redetection_runs_after_the_command_is_out():
    """Every few frames the plate is found again (a few ms): the loop runs that after the
    board write, so no command waits for it; the next frame uses the refreshed plate."""
    from stewart_gui.core.experiment import ExperimentConfig, build_sim_loop

    loop, sim = build_sim_loop(_pid(), ExperimentConfig(duration_s=1.0))
    sim.place_ball(100.0, -60.0)
    pipeline, events = loop.sensor.pipeline, []
    write, refresh, detect = sim.write_pulses, pipeline.refresh_plate, pipeline._redetect_plate
    sim.write_pulses = lambda pulses: (events.append("w"), write(pulses))[1]
    pipeline.refresh_plate = lambda: (events.append("r"), refresh())[1]
    pipeline._redetect_plate = lambda frame: (events.append("p"), detect(frame))[1]
    loop.run(1.0)
    ticks = "".join(events)  # w(rite), r(efresh_plate), p(late found)
    every = pipeline.config.plate_redetect_every
    first = ticks.index("p")
    assert "w" not in ticks[:first]  # the first frame finds the plate before any command
    again = [i for i, c in enumerate(ticks) if c == "p" and i > first]
    assert all(ticks[i - 1] == "r" for i in again)  # found again only inside refresh_plate()
    assert len(again) >= ticks.count("w") // (every + 2)  # and as often as before


class _CameraFrames:
    """The rig's camera frames, with the true ball (the vision is not under test here)."""

    def __init__(self, rig):
        self.rig = rig

    def read(self):
        from stewart_gui.core.loop import Measurement

        frame = self.rig.read()
        return None if frame is None else Measurement(frame.timestamp_s, self.rig.ball_mm, frame)


@pytest.mark.parametrize("sync", [False, True])
def test_frame_synced_ticks_take_each_frame_as_it_arrives(sync):
    """Frames that arrive 1.8 ms after the ticks of a loop on its own clock wait a whole
    period (14.8 ms more); a frame-synced loop looks again within a millisecond and then ticks
    just after the frames (LoopConfig.frame_sync)."""
    from stewart_gui.core.sim.rig import CameraTiming

    period = 1 / 60
    late_s = 0.0185  # one frame and 1.83 ms
    timing = CameraTiming(latency_s=late_s, timestamp="arrival")
    loop, rig = _loop(SimConfig(timing=timing), LoopConfig(period_s=period, frame_sync=sync))
    loop.sensor = _CameraFrames(rig)
    rig.open()
    rig.place_ball(40.0, -30.0)
    handled = []
    loop.tick_done.connect(lambda _i: handled.append(loop.clock.now()))
    loop.run(2.0)
    arrivals = loop.telemetry.latest(10.0)["t_s"]
    wait_ms = (np.array(handled) - arrivals[-len(handled) :]) * 1e3
    assert len(handled) >= 2.0 / period - 3  # every frame, once
    if sync:
        assert np.median(wait_ms) <= 1.0 + 1e3 * FRAME_MARGIN_S
        np.testing.assert_allclose(np.diff(handled)[5:], period, atol=1e-6)
    else:
        assert np.median(wait_ms) == pytest.approx(1e3 * (2 * period - late_s), abs=0.1)


def _frame(arrival_s: float, driver_s: float) -> Frame:
    return Frame(np.zeros((2, 2, 3), np.uint8), arrival_s, 0, driver_s)


def test_steady_stamps_take_the_arrival_jitter_out_and_keep_its_mean():
    # 30 fps, stamped on arrival 80 ms ± 15 ms after the capture; the driver stamps each buffer
    # one frame after the capture on its own clock (zero 3600 s earlier), ±1 ms
    rng = np.random.default_rng(1)
    stamps = SteadyStamps()
    capture = np.arange(300) / 30.0
    latency = 0.080 + rng.normal(0.0, 0.015, capture.size)
    driver = 3600.0 + capture + 1.0 / 30.0 + rng.normal(0.0, 0.001, capture.size)
    out = np.array([stamps.stamp_s(_frame(a, d)) for a, d in zip(capture + latency, driver)])
    late = (out - capture)[SteadyStamps.WINDOW :]  # once the window is full
    # the stamp is as late as an arrival on average (the controller's latency is the mean) ...
    assert abs(late.mean() - 0.080) < 3.0 * 0.015 / np.sqrt(SteadyStamps.WINDOW)
    # ... but jitters as the driver's stamp and the window's mean do, not as the arrival
    assert latency.std() > 0.013
    assert late.std() < 0.004


def test_steady_stamps_without_a_driver_stamp_or_after_its_clock_restarts():
    stamps = SteadyStamps()
    assert stamps.stamp_s(_frame(1.25, float("nan"))) == 1.25  # no driver stamp: the arrival
    for k in range(10):
        stamps.stamp_s(_frame(1.0 + k / 30.0 + 0.05, 100.0 + k / 30.0))
    # the driver's clock restarts at 0: the offset is learnt afresh from this frame alone
    assert stamps.stamp_s(_frame(2.0, 0.5)) == pytest.approx(2.0)
