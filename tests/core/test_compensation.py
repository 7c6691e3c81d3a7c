"""Latency compensation, feedforward, integral action and the fixed PID, against closed-form
expectations."""

from __future__ import annotations

import dataclasses
import math

import pytest

from stewart_gui.core.control import (
    BallState,
    CompensatedController,
    Compensation,
    PIDController,
    RigFacts,
    TiltCommand,
    make_controller,
)

KG = 0.6 * 9810.0


class _Echo:
    """An inner controller that returns a fixed tilt and remembers what it was shown."""

    output_limit_deg = 10.0

    def __init__(self, roll=0.0, pitch=0.0):
        self.out = TiltCommand(roll, pitch)
        self.seen = []

    def reset(self):
        self.seen = []

    def update(self, state, setpoint, dt):
        self.seen.append((state, setpoint))
        return self.out


def test_prediction_carries_the_ball_ahead_under_the_tilt_already_commanded():
    # Commanding pitch −2° (u_x = +2) for longer than the delay: over the next d seconds the
    # ball accelerates at −k·g·sin(2°) along x: x + v·d − ½·k·g·sin(2°)·d².
    inner = _Echo(pitch=-2.0)
    c = CompensatedController(inner, Compensation(feedforward=False, delay_s=0.1))
    for k in range(30):
        c.update(BallState(k * 0.01, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.01)
    state = BallState(0.3, 50.0, 0.0, 100.0, 0.0)
    c.update(state, (0.0, 0.0), 0.01)
    ahead, _ = inner.seen[-1]
    a = -KG * math.sin(math.radians(2.0))
    assert ahead.x_mm == pytest.approx(50.0 + 100.0 * 0.1 + 0.5 * a * 0.01, rel=1e-9)
    assert ahead.vx_mm_s == pytest.approx(100.0 + a * 0.1, rel=1e-9)


def test_prediction_from_level_uses_the_commands_as_they_come_into_effect():
    # The first command acts d after its measurement: a ball seen at rest at t = 0 is still at
    # rest d later whatever is commanded now.
    inner = _Echo(pitch=-5.0)
    c = CompensatedController(inner, Compensation(feedforward=False, delay_s=0.05))
    c.update(BallState(0.0, 10.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.01)
    ahead, _ = inner.seen[-1]
    assert (ahead.x_mm, ahead.vx_mm_s) == (10.0, 0.0)


def test_feedforward_is_the_tilt_of_the_set_points_acceleration_on_a_circle():
    # On a circle of radius r at ω the set point accelerates at r·ω² toward the centre; the
    # tilt that gives it is asin(r·ω²/(k·g)).
    r, period = 80.0, 8.0
    w = 2 * math.pi / period
    inner = _Echo()
    c = CompensatedController(inner, Compensation(predict=False))
    dt = 1 / 240
    for k in range(200):
        t = k * dt
        sp = (r * math.cos(w * t), r * math.sin(w * t))
        cmd = c.update(BallState(t, *sp, 0.0, 0.0), sp, dt)
    t = 199 * dt
    ax, ay = -r * w * w * math.cos(w * t), -r * w * w * math.sin(w * t)
    # u pushes toward negative: u_x = −asin(a_x / kg); pitch = −u_x, roll = u_y (the second
    # difference is centred one step back: within ω·dt of the exact value)
    assert cmd.pitch_deg == pytest.approx(math.degrees(math.asin(ax / KG)), rel=5e-3)
    assert cmd.roll_deg == pytest.approx(-math.degrees(math.asin(ay / KG)), rel=5e-3)


def test_integral_action_grows_by_ki_times_the_error_and_stops_at_its_limit():
    inner = _Echo()
    comp = Compensation(predict=False, feedforward=False, integral_gain=0.05, integral_limit_deg=1)
    c = CompensatedController(inner, comp)
    for k in range(100):  # 1 s at 10 mm: 0.05 · 10 · 1 = 0.5°
        cmd = c.update(BallState(k * 0.01, 10.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.01)
    assert -cmd.pitch_deg == pytest.approx(0.5, rel=1e-9)
    for k in range(100, 400):
        cmd = c.update(BallState(k * 0.01, 10.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.01)
    assert -cmd.pitch_deg == pytest.approx(1.0)


def test_the_shipped_tuned_preset_comes_compensated():
    c = make_controller("tuned-pd")
    assert isinstance(c, CompensatedController)
    assert c.compensation.predict and c.compensation.feedforward
    assert c.compensation.integral_gain > 0


def test_bad_compensation_files_are_refused(tmp_path):
    path = tmp_path / "x.control.toml"
    for text, match in [
        ("[compensation]\ndelay_s = -1\n", "delay_s must be >= 0"),
        ("[compensation]\nfeedforward = 2\n", "wrong type"),
        ("[compensation]\nspeed = 2\n", "unknown key"),
        ("[other]\n", "one \\[compensation\\] table"),
        ("[compensation\n", "cannot read"),
    ]:
        path.write_text(text, encoding="utf-8")
        with pytest.raises(ValueError, match=match):
            Compensation.from_toml(path)


def test_the_fixed_pid_tracks_a_circle_as_its_linear_loop_predicts():
    # Linear PD on a = K·u (K = k·g·π/180 per degree): the error on a circle r, ω is
    # r·ω² / |K·kp − ω² + j·K·kd·ω| (plus what latency adds). The old PID, on the measured
    # position's derivative, dragged: 50 mm RMS.
    from stewart_gui.core import experiment as ex

    pid = PIDController(ki=0.0)
    K = KG * math.pi / 180.0
    w = 2 * math.pi / 8.0
    linear = 80.0 * w * w / abs(complex(K * pid.kp - w * w, K * pid.kd * w))
    path = ex.circle()
    config = ex.ExperimentConfig(duration_s=12.0, band_mm=5.0)
    run = ex.run_experiment(
        lambda: PIDController(ki=0.0), path.position(0.0), config, trajectory=path
    )
    assert not run.metrics.ball_lost
    assert 0.5 * linear < run.metrics.tracking_rms_mm < 1.5 * linear


def _plate_tilt_after(command_roll_deg, comp):
    """Drive the twin's servo model (backlash, dead band) through inverse kinematics along a
    roll sequence, each step held until the servos rest; the plate's (roll, pitch) by forward
    kinematics of the horns' angles at the end."""
    from stewart_gui.core.geometry import PlatformGeometry
    from stewart_gui.core.kinematics import forward_kinematics
    from stewart_gui.core.loop import PoseSolver
    from stewart_gui.core.sim.servos import ServoBank, ServoSpec

    geometry = PlatformGeometry.default()
    solver = PoseSolver(geometry)
    spec = ServoSpec(lag_s=0.005, dead_band_deg=0.25, resolution_deg=0.0, backlash_deg=0.5)
    bank = ServoBank(spec, geometry.servo_min_deg, geometry.servo_max_deg, solver.angles_deg(0, 0))
    c = CompensatedController(_Echo(), comp)
    for k, roll in enumerate(command_roll_deg):
        c.inner.out = TiltCommand(roll, 0.0)
        cmd = c.update(BallState(0.1 * k, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.1)
        bank.command(solver.angles_deg(cmd.roll_deg, cmd.pitch_deg))
        for _ in range(500):
            bank.step(0.001)
    pose = forward_kinematics(geometry, bank.angles_deg.copy())
    return pose.roll, pose.pitch


def test_the_play_inverse_puts_the_plate_where_it_was_told_after_a_reversal():
    # Roll up to 2°, then back to 1°: the horns trail their motors by dead band + half the
    # backlash (0.5° of servo angle each), which leaves the plain command's plate about 0.3°
    # short; with the inverse of that play added the plate ends within the FK's resolution of
    # the servo model's (no quantisation here) — a tenth of it.
    path = [0.5, 1.0, 1.5, 2.0, 1.5, 1.0]
    plain = Compensation(predict=False, feedforward=False)
    undone = Compensation(
        predict=False, feedforward=False, servo_backlash_deg=0.5, servo_dead_band_deg=0.25
    )
    roll_plain, _ = _plate_tilt_after(path, plain)
    roll_undone, pitch_undone = _plate_tilt_after(path, undone)
    assert abs(roll_plain - 1.0) > 0.2
    assert abs(roll_undone - 1.0) < 0.1 * abs(roll_plain - 1.0)
    assert abs(pitch_undone) < 0.03


def test_the_play_inverse_undoes_its_fraction_of_the_play():
    # Told to undo half the play, the plate ends half as far short as with the plain command
    # (the horns' errors are linear in the play: the same path, half the width added)
    path = [0.5, 1.0, 1.5, 2.0, 1.5, 1.0]
    plain = Compensation(predict=False, feedforward=False)
    half = Compensation(
        predict=False,
        feedforward=False,
        servo_backlash_deg=0.5,
        servo_dead_band_deg=0.25,
        play_fraction=0.5,
    )
    short_plain = _plate_tilt_after(path, plain)[0] - 1.0
    short_half = _plate_tilt_after(path, half)[0] - 1.0
    assert short_half == pytest.approx(0.5 * short_plain, abs=0.1 * abs(short_plain))


def test_the_play_inverse_stays_inside_the_output_limit():
    comp = Compensation(
        predict=False, feedforward=False, servo_backlash_deg=2.0, servo_dead_band_deg=1.0
    )
    c = CompensatedController(_Echo(), comp)
    c.output_limit_deg = 4.0
    for k, roll in enumerate([0.0, 3.0, 6.0, 9.0, -9.0, 9.0]):
        c.inner.out = TiltCommand(roll, -roll)
        cmd = c.update(BallState(0.1 * k, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.1)
        assert abs(cmd.roll_deg) <= 4.0 and abs(cmd.pitch_deg) <= 4.0
        assert math.isfinite(cmd.roll_deg) and math.isfinite(cmd.pitch_deg)


def _observed(comp, seconds=2.0, fps=30.0, tilt_deg=2.0, bias_mm_s2=0.0, noise_mm=0.5):
    """A ball rolling under a constant commanded pitch (and a bias acceleration), seen with
    Gaussian noise. Returns the controller and, over the second half, the observer's speed
    errors and those of a difference of two measured positions (mm/s)."""
    import numpy as np

    rng = np.random.default_rng(3)
    inner = _Echo(pitch=-tilt_deg)  # u_x = +tilt: a = −k·g·sin(tilt) + bias
    c = CompensatedController(inner, comp)
    a = -KG * math.sin(math.radians(tilt_deg)) + bias_mm_s2
    x0, v0 = 40.0, 100.0
    n = int(seconds * fps)
    observed, differenced, last = [], [], None
    for k in range(n + 1):
        t = k / fps
        z = x0 + v0 * t + 0.5 * a * t * t + float(rng.normal(0.0, noise_mm))
        c.update(BallState(t, z, 0.0, v0, 0.0), (0.0, 0.0), 1 / fps)
        if k > n // 2:
            v = v0 + a * t
            observed.append(c._obs.v[0] - v)
            differenced.append((z - last) * fps - (v - 0.5 * a / fps))
        last = z
    rms = lambda e: float(np.sqrt(np.mean(np.square(e))))  # noqa: E731
    return c, rms(observed), rms(differenced)


def test_the_observer_knows_the_balls_speed_far_better_than_a_difference_of_positions():
    # At 30 fps and 0.5 mm of noise a difference of two positions is off by 0.5·√2·30 = 21 mm/s
    # (one σ); a filter that knows the commanded tilt's acceleration need not differentiate.
    comp = Compensation(predict=False, feedforward=False, delay_s=0.0, observer=True)
    _, observed, differenced = _observed(comp)
    assert differenced == pytest.approx(0.5 * math.sqrt(2) * 30, rel=0.3)
    assert observed < differenced / 3


def test_the_observer_finds_a_bias_acceleration():
    # A plate 0.2° off level: k·g·sin(0.2°) = 20.5 mm/s² that no command explains.
    bias = KG * math.sin(math.radians(0.2))
    comp = Compensation(
        predict=False,
        feedforward=False,
        delay_s=0.0,
        observer=True,
        accel_noise_mm_s2=30.0,
        bias_noise_mm_s2=100.0,
    )
    c, _, _ = _observed(comp, seconds=4.0, bias_mm_s2=bias)
    assert c._obs.b[0] == pytest.approx(bias, abs=4.0)


def test_a_compensation_file_from_before_the_observer_still_loads(tmp_path):
    path = tmp_path / "old.control.toml"
    path.write_text(
        "[compensation]\npredict = true\nfeedforward = true\nintegral_gain = 0.15\n"
        "integral_limit_deg = 1.5\nintegral_band_mm = 6.0\nrolling_factor = 0.6\n"
        "delay_s = 0.045\noutput_limit_deg = 10.0\n",
        encoding="utf-8",
    )
    comp = Compensation.from_toml(path)
    assert not comp.observer
    assert comp.servo_backlash_deg == comp.servo_dead_band_deg == 0.0
    assert Compensation.from_toml(path) == Compensation.from_toml(path)  # parsed, stable


def test_prediction_lets_the_tilt_reach_a_command_at_the_servos_rate():
    # A command of 2° acting from t = 0.1 s, reached at the tilt rate R (the servo rate over
    # the largest servo-per-pitch ratio of the home Jacobian): the tilt ramps 0 → 2° over
    # 2/R s. Predicting a ball at rest at 0.15 s to 0.25 s integrates −k·g·sin(u(τ)) along
    # that ramp (here by a fine Euler sum).
    import numpy as np

    from stewart_gui.core.geometry import PlatformGeometry, Pose
    from stewart_gui.core.kinematics import servo_jacobian

    jac = servo_jacobian(PlatformGeometry.default(), Pose())
    rate = 10.0  # deg/s of pitch
    inner = _Echo(pitch=-2.0)
    c = CompensatedController(inner, Compensation(feedforward=False))
    c.set_rig(RigFacts(delay_s=0.1, servo_rate_deg_s=rate * float(np.abs(jac[:, 4]).max())))
    c.update(BallState(0.0, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.01)
    c.update(BallState(0.15, 0.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.15)
    ahead, _ = inner.seen[-1]
    n = 100_000
    tau = 0.15 + (np.arange(n) + 0.5) * (0.1 / n)
    a = -KG * np.sin(np.radians(np.clip((tau - 0.1) * rate, 0.0, 2.0)))
    v = np.cumsum(a) * (0.1 / n)
    assert ahead.vx_mm_s == pytest.approx(v[-1], rel=1e-3)
    assert ahead.x_mm == pytest.approx(np.sum(v) * (0.1 / n), rel=1e-3)


@pytest.mark.parametrize("trim", [False, True])
def test_a_known_level_error_is_trimmed_from_the_first_command(trim):
    # The plate sits at roll 0.2°, pitch -0.3° at home: the tilt the ball feels is the command
    # plus that, so a trimmed first command is (-0.2°, +0.3°) and the plate is level.
    comp = Compensation(predict=False, feedforward=False, integral_gain=0.1, level_trim=trim)
    c = CompensatedController(_Echo(), comp)
    c.set_rig(RigFacts(level_roll_deg=0.2, level_pitch_deg=-0.3))
    cmd = c.update(BallState(0.0, 30.0, 30.0, 0.0, 0.0), (0.0, 0.0), 0.01)  # outside the band
    want = (-0.2, 0.3) if trim else (0.0, 0.0)
    assert (cmd.roll_deg, cmd.pitch_deg) == pytest.approx(want)


def test_facts_as_a_fit_measures_them_are_off_by_its_tolerances():
    true = RigFacts(delay_s=0.12, stamp_lag_s=0.08, servo_backlash_deg=0.5, servo_rate_deg_s=300)
    fit = true.measured(latency_s=0.01, level_deg=-0.1, servo_rate=0.9, backlash=1.5)
    assert (fit.delay_s, fit.stamp_lag_s) == pytest.approx((0.13, 0.09))
    assert (fit.level_roll_deg, fit.level_pitch_deg) == pytest.approx((-0.1, -0.1))
    assert (fit.servo_rate_deg_s, fit.servo_backlash_deg) == pytest.approx((270.0, 0.75))
    with pytest.raises(ValueError):
        RigFacts(delay_s=0.01, stamp_lag_s=0.02)


def _approach_only(**changes) -> Compensation:
    values = {"predict": False, "feedforward": False, "delay_s": 0.0, "approach": True}
    values.update(approach_near_mm=0.0, approach_far_mm=0.01, approach_accel_fraction=0.8)
    return Compensation(**{**values, **changes})


def test_the_approach_brakes_at_full_tilt_on_the_braking_curve():
    # Servos of unknown rate (T = 0): the braking curve is v = sqrt(2·A·d), A = 0.8·k·g·sin 10°.
    # A ball 80 mm out at rest gets full tilt toward the centre; one on the curve, full tilt back.
    a = 0.8 * KG * math.sin(math.radians(10.0))
    c = CompensatedController(_Echo(), _approach_only())
    assert c.update(BallState(0.0, 80.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.01).pitch_deg == -10.0
    c.reset()
    on_curve = -math.sqrt(2.0 * a * 80.0)
    braking = c.update(BallState(0.0, 80.0, 0.0, on_curve, 0.0), (0.0, 0.0), 0.01)
    assert braking.pitch_deg == pytest.approx(10.0)


def test_the_approach_is_near_the_bang_bang_time_on_a_rolling_ball():
    # a = −k·g·sin(u) with no delay and instant servos: bang-bang at the 10° limit brings the
    # ball from 120 mm to rest at the centre in 2·sqrt(120 mm / (k·g·sin 10°)) = 0.685 s; the
    # approach (braking planned at 0.8 of full tilt, then a linear tail) within 15 % of that.
    bang = 2.0 * math.sqrt(120.0 / (KG * math.sin(math.radians(10.0))))
    c = CompensatedController(_Echo(), _approach_only())
    x, v, dt = 120.0, 0.0, 0.001
    inside = None
    past = 0.0
    for k in range(3000):
        u = -c.update(BallState(k * dt, x, 0.0, v, 0.0), (0.0, 0.0), dt).pitch_deg
        v -= KG * math.sin(math.radians(u)) * dt
        x += v * dt
        past = min(past, x)
        if abs(x) > 2.0:
            inside = None
        elif inside is None:
            inside = (k + 1) * dt
    assert inside is not None and 0.85 * bang < inside < 1.15 * bang
    assert past > -2.0  # no overshoot beyond 2 mm


def test_the_approach_needs_a_blend_zone():
    with pytest.raises(ValueError, match="approach_far_mm"):
        Compensation(approach_near_mm=10.0, approach_far_mm=10.0)


def _plant_after_a_turn(plate_motion, rate_deg_s, x0_mm, pitch_deg, start_s, end_s):
    """The twin's plant (pymunk) with the plate turning from level to ``pitch_deg`` at
    ``rate_deg_s`` from ``start_s``: the ball's (x, vx) at ``end_s``, from rest at x0."""
    from stewart_gui.core.sim.plant import BallPlant, PlantConfig

    plant = BallPlant(
        PlantConfig(plate_motion=plate_motion, pivot_below_mm=10.0, rolling_resistance=0.0)
    )
    plant.place(x0_mm, 0.0)
    h = 1e-4
    last = (0.0, 0.0)  # pitch and its rate a step ago, differenced as the twin does
    for n in range(round(end_s / h)):
        pitch = math.copysign(
            min(abs(pitch_deg), max(0.0, (n + 1) * h - start_s) * rate_deg_s), pitch_deg
        )
        rate = (pitch - last[0]) / h
        plant.set_tilt(0.0, pitch, (0.0, rate), (0.0, (rate - last[1]) / h))
        last = (pitch, rate)
        plant.step(h)
    return plant.position_mm[0], plant.velocity_mm_s[0]


def test_prediction_knows_the_plates_own_motion_on_a_rig_that_has_it():
    # A ball at rest 80 mm out, the plate turning 10° to send it back toward the centre at the
    # servos' rate: the turning plate throws it out (k·x·θ̇²) and shifts it out by k·h·Δθ
    # (h = 20 mm radius + 10 mm pivot: 3.1 mm). The prediction, told the rig has the plate's motion, lands where the
    # twin's plant does; told nothing, it misses by millimetres.
    import numpy as np

    from stewart_gui.core.geometry import PlatformGeometry, Pose
    from stewart_gui.core.kinematics import servo_jacobian

    jac = servo_jacobian(PlatformGeometry.default(), Pose())
    rate = 150.0  # deg/s of pitch
    servo_rate = rate * float(np.abs(jac[:, 4]).max())
    expected = _plant_after_a_turn(True, rate, 80.0, -10.0, 0.2, 0.3)
    plain = _plant_after_a_turn(False, rate, 80.0, -10.0, 0.2, 0.3)
    assert expected[0] - plain[0] > 2.0  # the plate's motion matters here
    seen = {}
    for motion in (True, False):
        inner = _Echo(pitch=-10.0)
        c = CompensatedController(inner, Compensation(feedforward=False))
        facts = RigFacts(delay_s=0.2, servo_rate_deg_s=servo_rate, plate_lever_mm=30.0)
        c.set_rig(dataclasses.replace(facts, plate_motion=motion))
        # commanded at 0 (acting from 0.2 s); the ball still at rest at 0.1 s, seen 0.2 s ahead
        c.update(BallState(0.0, 80.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.01)
        c.update(BallState(0.1, 80.0, 0.0, 0.0, 0.0), (0.0, 0.0), 0.1)
        seen[motion] = inner.seen[-1][0]
    assert seen[True].x_mm == pytest.approx(expected[0], abs=0.3)
    assert seen[True].vx_mm_s == pytest.approx(expected[1], abs=3.0)
    assert seen[False].x_mm == pytest.approx(plain[0], abs=0.3)
