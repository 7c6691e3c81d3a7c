"""The vision bench group runs and reports the three figures the issue asks for."""

from __future__ import annotations

import json
import math

from tests.support import run_cli


def test_vision_bench_reports_floor_cold_and_tracking():
    result = run_cli("bench", "vision", "--quick", "--json")
    assert result.returncode == 0, result.stderr
    rows = {r["name"]: r for r in json.loads(result.stdout)["rows"]}
    names = " | ".join(rows)
    assert "floor" in names and "cold frame" in names and "tracking frame" in names
    for name, row in rows.items():
        if "added" in name:
            # A difference of two pipelines' times: near zero it can come out negative; the
            # lens's calls themselves take time
            assert math.isfinite(row["ours_us"])
            assert row["extra"]["its_calls_us_per_frame"] > 0
        else:
            assert row["ours_us"] > 0
    tracking = next(r for n, r in rows.items() if n.startswith("tracking"))
    assert tracking["extra"]["frames_tracked"] == "100%"  # the window was really used
