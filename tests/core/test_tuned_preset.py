"""The shipped tuned controller meets the issue's targets in a seeded experiment.

Virtual camera at 60 fps with one frame of latency and the real vision pipeline, servos rated
0.17 s/60°, a ping-pong ball on the 300 mm plate: from every corner it settles within 5 mm in
≤ 2.5 s, its steady band stays ≤ 3 mm, it overshoots ≤ 10 %, and it tracks an 80 mm circle of
period 8 s with RMS error ≤ 8 mm. (Paper's Fuzzy PD: a 10 mm band, settled after 40 s.)
"""

from __future__ import annotations

import json

import pytest

from stewart_gui.core.experiment import (
    ExperimentConfig,
    circle,
    controller_factory,
    corner_starts,
    run_experiment,
)
from stewart_gui.data_files import resource_path

CONFIG = ExperimentConfig(
    camera="virtual",
    fps=60.0,
    latency_frames=1,
    servo_speed_s_per_60deg=0.17,
    duration_s=6.0,
    band_mm=5.0,
    seed=0,
)


@pytest.fixture(scope="module")
def tuned():
    return controller_factory("tuned-pd")


@pytest.mark.parametrize("start", corner_starts())
def test_settles_within_5_mm_in_2_5_s_from_every_corner(tuned, start):
    m = run_experiment(tuned, start, CONFIG).metrics
    assert not m.ball_lost
    assert m.settled and m.settling_time_s <= 2.5
    assert m.band_peak_mm <= 3.0
    assert m.overshoot_pct <= 10.0


def test_tracks_an_80_mm_circle_of_period_8_s(tuned):
    path = circle(80.0, 8.0)
    cfg = ExperimentConfig(**{**vars(CONFIG), "duration_s": 16.0})
    m = run_experiment(tuned, path.position(0.0), cfg, trajectory=path).metrics
    assert m.tracking_rms_mm <= 8.0


def test_preset_is_a_rule_set_json_that_says_where_it_came_from():
    data = json.loads(resource_path("presets", "tuned-pd.json").read_text(encoding="utf-8"))
    assert data["schema_version"] >= 1
    assert "stewart-gui tune" in data["description"]
    assert {b["signal"] for b in data["binding"]["inputs"].values()} == {"error", "rate"}
