"""The station's bench group runs and reports its three targets (the figures go to
docs/performance.md; speed is never asserted in a test)."""

from __future__ import annotations

import json

import pytest

from tests.support import run_cli


@pytest.mark.slow
def test_bench_station_quick_reports_rate_tick_period_and_gui_work():
    result = run_cli("bench", "station", "--quick", "--json", timeout_s=300)
    assert result.returncode == 0, result.stderr[-2000:]
    rows = {r["name"]: r for r in json.loads(result.stdout)["rows"]}
    for name in (
        "loop rate, headless",
        "tick period p99, headless",
        "loop rate, window + experiment",
        "tick period p99, window + experiment",
        "GUI work per refresh p95, + experiment",
    ):
        assert rows[name]["group"] == "station" and rows[name]["ours_us"] > 0
    # The experiment really ran beside the live loop for the whole measurement.
    assert rows["loop rate, window + experiment"]["extra"]["experiment running throughout"]
    # The loop, the experiment and the window: three processes.
    assert rows["loop rate, window + experiment"]["extra"]["processes"] == 3
    # Nominal period: one tick per 60 fps camera frame.
    assert rows["tick period p99, headless"]["reference_us"] == pytest.approx(1e6 / 60)
