"""Sugeno systems as loop controllers (FuzzyController), checked by hand and in a closed loop."""

from __future__ import annotations

from pathlib import Path

import pytest

from stewart_gui.core.control import BallState, FuzzyController, make_controller, make_estimator
from stewart_gui.core.fuzzy import load_preset, read_fis

DATA = Path(__file__).parent / "data"


def _state(x=0.0, y=0.0, vx=0.0, vy=0.0) -> BallState:
    return BallState(0.0, x, y, vx, vy)


def test_sugeno_pd_per_axis_by_hand():
    # the ball at +60 mm in y, at rest: x is EPP fully, dx Z fully; only (EPP, Z) fires, whose
    # constant is PPP's peak, 5/3 deg; roll pushes the ball back toward -y (positive roll)
    c = make_controller("sugeno-pd")
    assert isinstance(c, FuzzyController) and c.evaluator.sugeno
    cmd = c.update(_state(y=60.0), (0.0, 0.0), 0.01)
    assert cmd.roll_deg == pytest.approx(5.0 / 3.0, abs=1e-12)
    assert cmd.pitch_deg == pytest.approx(0.0, abs=1e-12)
    cmd = c.update(_state(x=60.0), (0.0, 0.0), 0.01)
    assert cmd.pitch_deg == pytest.approx(-5.0 / 3.0, abs=1e-12)  # +x needs negative pitch


def test_a_two_axis_first_order_sugeno_with_output_scales_and_limit():
    from stewart_gui.core.fuzzy import Binding, InputBinding

    rs = read_fis(DATA / "sugeno" / "first_order.fis")
    rs.binding = Binding(
        "two-axis",
        {"x": InputBinding("error", "x", 0.01), "dx": InputBinding("rate", "x", 0.01)},
        {"roll": "roll", "pitch": "pitch"},
        {"roll": 2.0},
        0.5,
    )
    c = FuzzyController(rs)
    raw = c.evaluator.evaluate({"x": 0.0, "dx": 0.0})
    cmd = c.update(_state(), (0.0, 0.0), 0.01)
    assert cmd.roll_deg == pytest.approx(min(0.5, 2.0 * raw["roll"]), abs=1e-12)
    assert cmd.pitch_deg == pytest.approx(max(-0.5, min(0.5, raw["pitch"])), abs=1e-12)


@pytest.mark.parametrize("table", [False, True])
def test_sugeno_pd_brings_the_ball_in_from_a_corner(table):
    from stewart_gui.core.experiment import ExperimentConfig, run_experiment

    r = run_experiment(
        lambda: FuzzyController(load_preset("sugeno-pd"), table=table),
        (120.0, 120.0),
        ExperimentConfig(camera="ideal", duration_s=8.0),
        estimator=make_estimator("lowpass"),
    )
    assert not r.metrics.ball_lost
    x, y = r.trace["x_mm"], r.trace["y_mm"]
    assert abs(x[-1]) < 20.0 and abs(y[-1]) < 20.0
