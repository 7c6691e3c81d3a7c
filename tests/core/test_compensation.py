"""Latency compensation, feedforward, integral action and the fixed PID, against closed-form
expectations."""

from __future__ import annotations

import math

import pytest

from stewart_gui.core.control import (
    BallState,
    CompensatedController,
    Compensation,
    PIDController,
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
