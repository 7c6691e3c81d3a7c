"""Experiment metrics on synthetic traces whose answers are known in closed form."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stewart_gui.core.experiment import compute_metrics


def test_exponential_decay_settles_when_it_enters_the_band():
    # x = 120·e^(-t/τ) enters a 10 mm band at t = τ·ln(12); no overshoot, never crosses zero.
    tau = 0.8
    t = np.arange(0, 10, 0.001)
    x = 120.0 * np.exp(-t / tau)
    m = compute_metrics(t, x, np.zeros_like(t), 0.0, 0.0, band_mm=10.0)
    assert m.settling_time_s == pytest.approx(tau * math.log(12.0), abs=0.002)
    assert m.overshoot_pct == 0.0
    assert m.time_to_centre_s is None
    # Steady band: over the second half of the time after settling.
    t_steady = m.settling_time_s + 0.5 * (t[-1] - m.settling_time_s)
    assert m.band_peak_mm == pytest.approx(120.0 * math.exp(-t_steady / tau), rel=0.01)
    assert not m.ball_lost


def test_underdamped_second_order_overshoot_and_first_crossing():
    # x = x0·e^(-ζωt)·(cos ωd t + ζ/√(1-ζ²) sin ωd t): overshoot exp(-πζ/√(1-ζ²)),
    # first zero crossing where tan(ωd t) = -√(1-ζ²)/ζ.
    zeta, w = 0.3, 4.0
    wd = w * math.sqrt(1 - zeta**2)
    t = np.arange(0, 20, 0.0005)
    x0 = 100.0
    s = math.sqrt(1 - zeta**2)
    x = x0 * np.exp(-zeta * w * t) * (np.cos(wd * t) + zeta / s * np.sin(wd * t))
    # Approach along the diagonal from the corner (-x, -x) toward a set point at (5, 5).
    m = compute_metrics(t, 5 - x / math.sqrt(2), 5 - x / math.sqrt(2), 5.0, 5.0)
    assert m.overshoot_pct == pytest.approx(100 * math.exp(-math.pi * zeta / s), rel=1e-3)
    t_cross = (math.pi - math.atan(math.sqrt(1 - zeta**2) / zeta)) / wd
    assert m.time_to_centre_s == pytest.approx(t_cross, abs=0.001)


def test_steady_oscillation_band_of_a_limit_cycle_never_settles():
    # A 40 mm sine that never decays: never settles in a 10 mm band; peak 40, RMS 40/√2.
    t = np.arange(0, 30, 0.01)
    x = 40.0 * np.sin(2 * math.pi * 0.5 * t)
    m = compute_metrics(t, x, np.zeros_like(t), 0.0, 0.0)
    assert m.settling_time_s is None and not m.settled
    assert m.band_peak_mm == pytest.approx(40.0, rel=1e-3)
    assert m.band_rms_mm == pytest.approx(40.0 / math.sqrt(2), rel=1e-2)


def test_settling_needs_the_ball_to_stay_not_just_pass():
    # Inside the band only for the last 0.5 s: with a 1 s dwell it has not settled.
    t = np.arange(0, 5, 0.01)
    x = np.where(t < 4.5, 50.0, 2.0)
    assert compute_metrics(t, x, 0 * t, 0, 0, dwell_s=1.0).settling_time_s is None
    assert compute_metrics(t, x, 0 * t, 0, 0, dwell_s=0.3).settling_time_s == pytest.approx(4.5)


def test_tracking_rms_of_a_constant_lag_on_a_circle():
    # Ball follows an 80 mm circle a quarter of a radian late: error 2·80·sin(0.125) everywhere.
    t = np.arange(0, 16, 0.01)
    w = 2 * math.pi / 8
    sx, sy = 80 * np.cos(w * t), 80 * np.sin(w * t)
    x, y = 80 * np.cos(w * t - 0.25), 80 * np.sin(w * t - 0.25)
    m = compute_metrics(t, x, y, sx, sy, tracking=True)
    assert m.tracking_rms_mm == pytest.approx(2 * 80 * math.sin(0.125), rel=1e-6)


def test_ball_lost_never_settles_and_is_reported():
    t = np.arange(0, 3, 0.01)
    m = compute_metrics(t, 0 * t + 1, 0 * t, 0, 0, ball_lost_at_s=3.0)
    assert m.ball_lost and m.ball_lost_at_s == 3.0 and m.settling_time_s is None


def test_too_short_a_trace_is_refused():
    with pytest.raises(ValueError, match="two samples"):
        compute_metrics([0.0], [1.0], [1.0], 0, 0)


# -- scripted runs on the simulator (ideal sensor, the PID baseline) ----------------------------

from stewart_gui.core.control import PIDController, make_estimator  # noqa: E402
from stewart_gui.core.experiment import (  # noqa: E402
    ExperimentConfig,
    Push,
    circle,
    corner_starts,
    run_experiment,
    summarise,
)


def _pid(**gains) -> PIDController:
    """A brisk PD (the defaults are a gentle starting point)."""
    return PIDController(**{"kp": 0.1, "ki": 0.0, "kd": 0.05, **gains})


def _cfg(**kw):
    return ExperimentConfig(camera="ideal", duration_s=kw.pop("duration_s", 8.0), **kw)


def test_corners_are_inside_the_rim():
    for x, y in corner_starts(300.0, 20.0):
        assert abs(x) == abs(y) == 120.0


def test_run_from_a_corner_settles_and_reports_metrics():
    r = run_experiment(_pid, (120.0, 120.0), _cfg(), estimator=make_estimator("lowpass"))
    assert r.state == "idle" and r.metrics.settled and not r.metrics.ball_lost
    assert r.trace["x_mm"][0] == pytest.approx(120.0, abs=1.0)
    assert r.metrics.band_peak_mm <= 10.0
    assert summarise([r])["settled"] == 1


def test_push_disturbance_moves_the_ball_mid_run():
    r = run_experiment(
        _pid,
        (0.0, 0.0),
        _cfg(duration_s=4.0),
        push=Push(1.0, 400.0, 0.0),
        estimator=make_estimator("lowpass"),
    )
    t, x = r.trace["t_s"], r.trace["x_mm"]
    assert np.abs(x[t < 0.99]).max() < 1.0
    assert x[(t > 1.0) & (t < 2.0)].max() > 20.0


def test_circle_tracking_error_is_measured():
    path = circle()
    r = run_experiment(
        _pid,
        path.position(0.0),
        _cfg(duration_s=10.0),
        trajectory=path,
        estimator=make_estimator("lowpass"),
    )
    assert r.metrics.tracking_rms_mm is not None and 0.0 < r.metrics.tracking_rms_mm < 80.0


def test_ball_flung_off_a_plate_without_rim_is_lost():
    from stewart_gui.core.experiment import build_sim_loop

    cfg = _cfg(rim=False, duration_s=3.0)
    r = run_experiment(
        lambda: _pid(kp=0.0, kd=0.0),
        (135.0, 0.0),
        cfg,
        estimator=make_estimator("lowpass"),
        push=Push(0.1, 1000.0, 0.0),
    )
    assert r.metrics.ball_lost and r.state == "fault" and "ball lost" in r.reason
    assert not r.metrics.settled
    _, rig = build_sim_loop(_pid(), cfg, estimator=make_estimator("lowpass"))
    assert rig.plant.config.rim is False


def test_bad_experiment_config_is_refused():
    with pytest.raises(ValueError, match="camera"):
        ExperimentConfig(camera="thermal")


# -- tuning parameters on a small PD rule set ---------------------------------------------------

from stewart_gui.core.experiment import apply_tuning, base_tuning  # noqa: E402


def _pd_dict():
    tri = lambda n, a, b, c: {"name": n, "shape": "triangle", "params": [a, b, c]}  # noqa: E731
    return {
        "name": "pd",
        "inputs": [
            {
                "name": "e",
                "range": [-100, 100],
                "terms": [tri("N", -200, -100, 0), tri("Z", -50, 0, 50), tri("P", 0, 100, 200)],
            },
            {
                "name": "r",
                "range": [-400, 400],
                "terms": [tri("N", -800, -400, 0), tri("Z", -200, 0, 200), tri("P", 0, 400, 800)],
            },
        ],
        "outputs": [
            {
                "name": "roll",
                "range": [-5, 5],
                "terms": [tri("N", -10, -5, 0), tri("Z", -5, 0, 5), tri("P", 0, 5, 10)],
            }
        ],
        "binding": {
            "mode": "per-axis",
            "inputs": {"e": {"signal": "error", "gain": 1.5}, "r": {"signal": "rate", "gain": 2.0}},
        },
    }


def test_base_tuning_reproduces_the_rule_set():
    d = _pd_dict()
    assert list(base_tuning(d)) == [1.5, 2.0, 5.0, 1.0, 1.0]
    assert apply_tuning(d, base_tuning(d)) == d


def test_tuning_scales_output_and_warps_terms_keeping_their_order():
    d = apply_tuning(_pd_dict(), [3.0, 0.5, 8.0, 0.5, 2.0])
    assert d["binding"]["inputs"]["e"]["gain"] == 3.0
    assert d["outputs"][0]["range"] == [-8.0, 8.0]
    assert d["outputs"][0]["terms"][2]["params"] == [0.0, 8.0, 16.0]
    # Warp 0.5 on e: 50 -> 100·(0.5)^0.5 = 70.7; the range ends and zero stay put.
    z = d["inputs"][0]["terms"][1]["params"]
    assert z == pytest.approx([-70.71, 0.0, 70.71], abs=0.01)
    assert d["inputs"][0]["terms"][2]["params"] == [0.0, 100.0, 200.0]
    # Warp 2 on r: 200 -> 400·(0.5)² = 100.
    assert d["inputs"][1]["terms"][1]["params"] == pytest.approx([-100.0, 0.0, 100.0])


def test_tuning_refuses_non_positive_parameters_and_non_pd_sets():
    with pytest.raises(ValueError, match="positive"):
        apply_tuning(_pd_dict(), [1, 1, 0, 1, 1])
    d = _pd_dict()
    d["binding"]["inputs"]["r"]["signal"] = "position"
    with pytest.raises(ValueError, match="PD"):
        base_tuning(d)


def test_the_seed_decides_a_noisy_virtual_camera_run():
    """Same seed, same run to the bit; another seed, another sensor noise and so another run."""
    from stewart_gui.core.experiment import ExperimentConfig, controller_factory, run_experiment

    def trace(seed):
        config = ExperimentConfig(duration_s=1.5, seed=seed, camera="virtual", noise_sigma=6.0)
        result = run_experiment(controller_factory("fuzzy-pd"), (100.0, -80.0), config)
        return np.column_stack(
            [result.trace[k] for k in sorted(result.trace) if np.ndim(result.trace[k]) == 1]
        )

    first, again, other = trace(3), trace(3), trace(4)
    np.testing.assert_array_equal(first, again)
    assert first.shape == other.shape and not np.array_equal(first, other)
