"""Experiment settings are checked before the simulator sees them."""

from __future__ import annotations

import math

import pytest

from stewart_gui.core.experiment import (
    ExperimentConfig,
    Push,
    check_start,
    controller_factory,
    run_experiment,
    trajectory,
)
from stewart_gui.core.loop import Recorder


@pytest.mark.parametrize(
    "field, value",
    [
        ("fps", 0.0),
        ("fps", math.nan),
        ("fps", math.inf),
        ("latency_frames", -1),
        ("latency_frames", 1.5),
        ("latency_frames", True),
        ("servo_speed_s_per_60deg", 0.0),
        ("band_mm", -5.0),
        ("control_period_s", 0.0),
        ("duration_s", math.inf),
        ("noise_sigma", -1.0),
    ],
)
def test_config_refuses_values_the_simulator_cannot_use(field, value):
    with pytest.raises(ValueError):
        ExperimentConfig(**{field: value})


def test_start_must_be_finite_and_leave_the_ball_on_the_plate():
    # A 40 mm ping-pong ball on the 300 mm plate: its centre can be 150 - 20 = 130 mm out.
    assert check_start((130, -130)) == (130.0, -130.0)
    for start in ((130.5, 0), (0, -131), (math.nan, 0), (0, math.inf)):
        with pytest.raises(ValueError):
            check_start(start)
    # Without the rim the ball stays on while its centre is over the plate.
    no_rim = ExperimentConfig(rim=False)
    assert check_start((150, 0), no_rim) == (150.0, 0.0)
    with pytest.raises(ValueError):
        check_start((150.5, 0), no_rim)


def test_trajectories_reach_their_size_and_refuse_bad_ones():
    circle = trajectory("circle", 50, 4)
    assert circle.position(1.0) == pytest.approx((0.0, 50.0))  # a quarter turn, CCW
    square = trajectory("square", 50, 4)
    assert square.position(1.0) == pytest.approx((50.0, -50.0))  # one side of 100 mm
    eight = trajectory("eight", 50, 4)
    assert eight.position(1.0) == pytest.approx((50.0, 0.0))  # widest point, back at y = 0
    for args in (
        ("circle", 50, 0),
        ("eight", -1, 4),
        ("square", 131, 4),
        ("spiral", 50, 4),
        ("circle", math.nan, 4),
    ):
        with pytest.raises(ValueError):
            trajectory(*args)


def test_a_push_outside_the_run_is_refused():
    config = ExperimentConfig(duration_s=1.0, camera="ideal")
    with pytest.raises(ValueError, match="during the run"):
        run_experiment(controller_factory("pid"), (50, 50), config, push=Push(2.0, 10, 0))


def test_a_failed_recorder_is_reported_in_the_result(tmp_path):
    recorder = Recorder(None, video_path=tmp_path / "frames.txt", fps=60)  # no codec for .txt
    try:
        result = run_experiment(
            controller_factory("pid"), (40, 40), ExperimentConfig(duration_s=0.5), recorder=recorder
        )
    finally:
        recorder.close()
    assert "cannot write video" in result.recorder_error
    assert result.state == "idle"  # the run itself went on
