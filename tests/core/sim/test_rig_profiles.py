"""Each rig-profile effect against an expectation derived independently (a law, a closed-form
solution or a count), and the profile files' validation."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stewart_gui.core.loop import SimClock
from stewart_gui.core.sim import BALLS, BallPlant, PlantConfig, ServoBank, ServoSpec
from stewart_gui.core.sim.profiles import (
    RigProfile,
    RigProfileError,
    load_rig_profile,
    randomised,
    rig_profile_names,
)
from stewart_gui.core.sim.rig import CameraTiming, SimConfig, SimRig

G = 9810.0
K_SHELL = 3.0 / 5.0


# -- rolling resistance, the stiction fix -----------------------------------------------------


def test_a_ball_on_a_0_07_degree_slope_rolls_when_the_slope_beats_resistance():
    # k·g·sin(0.07°) = 7.19 mm/s² against k·c_rr·g·cos = 2.94 mm/s² (c_rr 0.0005): it rolls,
    # x = ½·k·g·(sin θ − c_rr·cos θ)·t² (the old model reset its speed every step: it never moved).
    plant = BallPlant(PlantConfig(ball=BALLS["ping-pong"], rolling_resistance=0.0005))
    plant.place(0.0, 0.0)
    plant.set_tilt(0.0, 0.07)
    t = 3.0
    plant.step(t)
    th = math.radians(0.07)
    expected = 0.5 * K_SHELL * G * (math.sin(th) - 0.0005 * math.cos(th)) * t * t
    assert expected > 10.0
    assert plant.position_mm[0] == pytest.approx(expected, rel=0.02)


def test_a_ball_stays_put_while_resistance_beats_the_slope():
    # c_rr 0.002 > tan(0.07°) = 0.00122: held.
    plant = BallPlant(PlantConfig(ball=BALLS["ping-pong"], rolling_resistance=0.002))
    plant.place(10.0, 0.0)
    plant.set_tilt(0.0, 0.07)
    plant.step(3.0)
    assert plant.position_mm == pytest.approx((10.0, 0.0), abs=1e-9)


def test_rolling_resistance_is_k_g_sin_minus_c_rr_cos_on_a_steeper_slope():
    plant = BallPlant(PlantConfig(ball=BALLS["steel"], rolling_resistance=0.01, plate_size_mm=4000))
    plant.place(0.0, 0.0)
    plant.set_tilt(0.0, 2.0)
    plant.step(1.0)
    th = math.radians(2.0)
    expected = 0.5 * (5 / 7) * G * (math.sin(th) - 0.01 * math.cos(th))
    assert plant.position_mm[0] == pytest.approx(expected, rel=0.01)


# -- air drag, plate motion, level bias -------------------------------------------------------


def test_air_drag_coasts_down_as_one_over_v():
    # dv/dt = −c·v² with c = k·½ρC_dA/m gives 1/v − 1/v0 = c·t.
    ball = BALLS["ping-pong"]
    cfg = PlantConfig(
        ball=ball, rolling_resistance=0.0, drag_coefficient=0.5, plate_size_mm=20000.0, rim=False
    )
    plant = BallPlant(cfg)
    plant.place(-9000.0, 0.0, 2000.0, 0.0)
    t = 2.0
    plant.step(t)
    r_m = ball.radius_mm / 1000
    c_per_m = K_SHELL * 0.5 * 1.2 * 0.5 * math.pi * r_m**2 / (ball.mass_g / 1000)
    v = 1.0 / (1.0 / 2.0 + c_per_m * t) * 1000.0  # mm/s
    assert plant.velocity_mm_s[0] == pytest.approx(v, rel=0.01)
    assert plant.velocity_mm_s[0] < 1900.0  # it did slow down


def test_plate_spinning_about_y_flings_the_ball_out_as_cosh():
    # Level plate turning at ω: ẍ = k·x·ω², so x = x0·cosh(√k·ω·t).
    plant = BallPlant(PlantConfig(rolling_resistance=0.0, plate_motion=True, plate_size_mm=4000))
    plant.place(20.0, 0.0)
    omega_deg = 120.0
    plant.set_tilt(0.0, 0.0, (0.0, omega_deg), (0.0, 0.0))
    t = 0.8
    plant.step(t)
    expected = 20.0 * math.cosh(math.sqrt(K_SHELL) * math.radians(omega_deg) * t)
    assert plant.position_mm[0] == pytest.approx(expected, rel=0.01)


def test_plate_angular_acceleration_pushes_by_k_h_theta_ddot():
    # A constant θ̈ about y: a = −k·h·θ̈ with h the ball centre's height above the pivot.
    cfg = PlantConfig(rolling_resistance=0.0, plate_motion=True, pivot_below_mm=10.0)
    plant = BallPlant(cfg)
    plant.place(0.0, 0.0)
    alpha_deg = 500.0
    plant.set_tilt(0.0, 0.0, (0.0, 0.0), (0.0, alpha_deg))
    t = 0.5
    plant.step(t)
    h = cfg.ball.radius_mm + 10.0
    expected = -0.5 * K_SHELL * h * math.radians(alpha_deg) * t * t
    assert plant.position_mm[0] == pytest.approx(expected, rel=0.02)  # as the tilt law's test


def test_a_plate_off_level_at_home_rolls_the_ball_by_the_bias():
    plant = BallPlant(PlantConfig(rolling_resistance=0.0, level_pitch_deg=0.3))
    plant.place(0.0, 0.0)
    plant.set_tilt(0.0, 0.0)  # "level", as the platform believes
    t = 1.0
    plant.step(t)
    assert plant.position_mm[0] == pytest.approx(
        0.5 * K_SHELL * G * math.sin(math.radians(0.3)) * t * t, rel=0.01
    )


# -- servos -------------------------------------------------------------------------------------


def _bank(**kw) -> ServoBank:
    spec = ServoSpec(lag_s=0.0, dead_band_deg=0.0, resolution_deg=0.0, **kw)
    return ServoBank(spec, [-90.0], [90.0], [0.0])


def test_backlash_leaves_the_horn_half_the_play_behind_after_a_reversal():
    bank = _bank(backlash_deg=0.5)
    bank.command([5.0])
    for _ in range(100):
        bank.step(0.01)
    assert bank.angles_deg[0] == pytest.approx(4.75)  # dragged by the motor, half the play back
    bank.command([0.0])
    for _ in range(100):
        bank.step(0.01)
    assert bank.angles_deg[0] == pytest.approx(0.25)  # pushed by the other face of the play


def test_a_loaded_servo_lifts_slower_by_its_slowdown():
    def time_to(target: float, bank: ServoBank) -> float:
        bank.command([target])
        t = 0.0
        while abs(bank.angles_deg[0] - target) > 1e-9:
            bank.step(0.001)
            t += 0.001
        return t

    up = time_to(30.0, _bank(load_slowdown=0.3))
    down = time_to(-30.0, _bank(load_slowdown=0.3))
    assert up / down == pytest.approx(1.0 / 0.7, rel=0.02)
    assert down == pytest.approx(30.0 / (60.0 / 0.17), rel=0.02)


# -- the camera's timing --------------------------------------------------------------------------


def _frames(timing: CameraTiming, fps: float = 30.0, seconds: float = 60.0):
    from stewart_gui.core.sim.camera import CameraConfig

    clock = SimClock()
    cfg = SimConfig(camera=CameraConfig(fps=fps, noise_sigma=0.0, gradient=0.0), timing=timing)
    rig = SimRig(cfg, clock=clock)
    rig.open()
    got = []
    period = 1.0 / (4 * fps)  # read four times a frame: see every frame that arrives
    for k in range(int(seconds / period)):
        clock.sleep_until(k * period)
        f = rig.read()
        if f is not None:
            got.append((f.index, f.timestamp_s, clock.now()))
    return np.array(got)


def test_webcam_frames_arrive_80_ms_late_with_15_ms_jitter_stamped_on_arrival():
    got = _frames(CameraTiming(latency_s=0.08, jitter_s=0.015, timestamp="arrival"))
    index, stamp = got[:, 0], got[:, 1]
    late = stamp - index / 30.0
    assert np.mean(late) == pytest.approx(0.08, abs=0.004)
    assert np.std(late) == pytest.approx(0.015, rel=0.25)  # in-order delivery trims a little
    assert np.all(np.diff(stamp) >= 0)  # in order


def test_one_percent_of_frames_never_arrive():
    got = _frames(CameraTiming(latency_s=0.08, drop_fraction=0.01), seconds=120.0)
    frames = got[:, 0].max() + 1
    missing = frames - len(got)
    assert abs(missing - 0.01 * frames) < 4 * math.sqrt(0.01 * 0.99 * frames)  # binomial


def test_capture_stamped_frames_carry_their_exposure_time():
    got = _frames(CameraTiming(latency_s=0.015), fps=120.0, seconds=2.0)
    assert np.allclose(got[:, 1], got[:, 0] / 120.0)
    assert np.all(got[:, 2] - got[:, 1] >= 0.015 - 1e-6)


def test_centroid_noise_moves_the_drawn_ball_by_its_pixels():
    from stewart_gui.core.sim.camera import CameraConfig

    clock = SimClock()
    cfg = SimConfig(camera=CameraConfig(fps=60.0), timing=CameraTiming(centroid_noise_px=0.3))
    rig = SimRig(cfg, clock=clock)
    rig.open()
    xs = []
    for k in range(1, 2000):
        clock.sleep_until(k / 60.0)
        rig.advance_to(clock.now())
        xs.append(rig._frames[-1].ball[0])
    mm_per_px = rig.camera.config.distance_mm / rig.camera.focal_px
    assert np.std(xs) / mm_per_px == pytest.approx(0.3, rel=0.1)


def test_camera_off_scale_reads_positions_one_percent_long():
    from stewart_gui.core import experiment as ex

    rig_profile = load_rig_profile("bias").replace(level_roll_deg=0.0, level_pitch_deg=0.0)
    loop, rig = ex.build_sim_loop(
        ex.controller_factory("pid")(), ex.ExperimentConfig(rig=rig_profile)
    )
    rig.place_ball(100.0, 0.0)
    m = loop.sensor.read()
    while m is None:
        rig.clock.sleep_until(rig.clock.now() + 1 / 60)
        m = loop.sensor.read()
    assert m.ball_mm[0] == pytest.approx(101.0, abs=0.5)


# -- profiles -----------------------------------------------------------------------------------


def test_every_shipped_profile_loads_and_builds_a_twin():
    names = rig_profile_names()
    assert names[:2] == ("ideal", "default")
    for name in ("webcam", "fast-camera", "servo", "bias", "drag", "rolling", "plate-motion"):
        assert name in names
    for name in names:
        p = load_rig_profile(name)
        p.sim_config(seed=1)
        assert RigProfile.from_dict(p.to_dict()) == p  # round trip through its own tables


def test_the_webcam_profile_says_what_the_issue_says():
    p = load_rig_profile("webcam")
    assert (p.fps, p.latency_s, p.jitter_ms, p.drop_fraction, p.centroid_noise_px) == (
        30.0,
        0.08,
        15.0,
        0.01,
        0.3,
    )
    assert p.timestamp == "arrival"
    assert load_rig_profile("fast-camera").latency_s == pytest.approx(0.015)
    assert load_rig_profile("default") == RigProfile(
        name="default", label="Default twin", description=load_rig_profile("default").description
    )


@pytest.mark.parametrize(
    ("text", "match"),
    [
        ("[camera]\nfps = 'fast'\n", r"\[camera\] fps must be a number"),
        ("[camera]\nfps = 0\n", r"fps must be between 1 and 1000"),
        ("[camera]\nfsp = 30\n", r"unknown key 'fsp' in \[camera\]"),
        ("[servos]\n", r"unknown section or key 'servos'"),
        ("[plate]\nplate_motion = 1\n", r"must be true or false"),
        ("[camera]\ntimestamp = 'exposure'\n", r"must be one of capture, arrival"),
        ("[camera\n", r"not valid TOML"),
        ("camera = 3\n", r"\[camera\] must be a table"),
    ],
)
def test_bad_profile_files_are_refused_with_the_key_named(tmp_path, text, match):
    path = tmp_path / "bad.toml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(RigProfileError, match=match):
        load_rig_profile(path)


def test_unknown_names_and_missing_files_are_refused(tmp_path):
    with pytest.raises(RigProfileError, match="unknown rig profile 'nope'.*webcam"):
        load_rig_profile("nope")
    with pytest.raises(RigProfileError, match="cannot read rig profile"):
        load_rig_profile(tmp_path / "missing.toml")


def test_randomised_rigs_are_seeded_and_stay_near_the_base():
    base = load_rig_profile("webcam")
    assert randomised(base, 0) == base
    a, b = randomised(base, 3), randomised(base, 3)
    assert a == b and a != randomised(base, 4)
    assert 0.06 <= a.latency_s <= 0.1
    assert abs(a.level_roll_deg) <= 0.3 and 0.0 <= a.backlash_deg <= 0.5
