"""Experiments and tuning as plain-data plans, in this process and in a spawned one."""

from __future__ import annotations

import dataclasses
import os
import threading
import time

import pytest

from stewart_gui.core.experiment import ExperimentConfig, run_experiment
from stewart_gui.core.experiment_process import (
    ExperimentJob,
    ExperimentPlan,
    controller_factory,
    run_plan,
)
from stewart_gui.core.station import Station
from stewart_gui.settings import Settings


def _plan(duration_s=1.0, starts=((100.0, 80.0), (-90.0, 60.0)), **kw) -> ExperimentPlan:
    spec = Station(Settings()).controller_spec()
    config = dataclasses.asdict(ExperimentConfig(duration_s=duration_s))
    return ExperimentPlan(controller=spec, config=config, starts=[list(s) for s in starts], **kw)


def _wait_done(job, timeout_s=60.0):
    end = time.monotonic() + timeout_s
    messages = []
    while not job.finished and time.monotonic() < end:
        messages += job.poll()
        time.sleep(0.02)
    return messages


def test_a_plan_reproduces_the_runs_made_directly():
    plan = _plan()
    sent: list[dict] = []
    run_plan(plan.to_dict(), sent.append, threading.Event())
    rows = [m for m in sent if m["type"] == "row"]
    assert [m["type"] for m in sent][-1] == "done" and not sent[-1]["error"]
    assert len(rows) == 2
    # The same controller and conditions run here, directly: the same (seeded) numbers.
    make = controller_factory(plan.controller)
    for row, start in zip(rows, plan.starts):
        direct = run_experiment(make, start, ExperimentConfig(**plan.config)).to_dict()
        for key in ("settling_time_s", "band_peak_mm", "band_rms_mm", "overshoot_pct"):
            assert row[key] == pytest.approx(direct[key])
        assert row["start_mm"] == list(start)


def test_a_bad_plan_is_a_message_not_a_traceback():
    sent: list[dict] = []
    plan = _plan().to_dict()
    plan["controller"] = {"kind": "fuzzy", "ruleset_json": "{not json"}
    run_plan(plan, sent.append, threading.Event())
    assert sent[-1]["type"] == "done" and sent[-1]["error"]
    assert "Traceback" not in sent[-1]["error"]


def test_a_job_runs_in_its_own_process_and_reports_row_by_row():
    job = ExperimentJob(_plan())
    try:
        assert job.pid is not None and job.pid != os.getpid()
        messages = _wait_done(job)
    finally:
        job.close()
    kinds = [m["type"] for m in messages]
    assert kinds.count("row") == 2 and kinds[-1] == "done"
    assert kinds.index("row") < kinds.index("done")
    assert job.result["cancelled"] is False and not job.result["error"]
    assert [r["index"] for r in job.rows] == [0, 1]
    assert job.fraction == 1.0


def test_cancel_ends_a_job_within_its_run_and_keeps_the_rows_done():
    job = ExperimentJob(_plan(duration_s=600.0))  # far longer than the test waits
    try:
        end = time.monotonic() + 30.0
        while job.fraction == 0.0 and time.monotonic() < end:
            job.poll()
            time.sleep(0.02)
        assert 0.0 < job.fraction < 0.5  # inside the first run
        job.cancel()
        _wait_done(job, timeout_s=10.0)
    finally:
        job.close()
    assert job.result["cancelled"] is True
    assert job.rows == []


def test_tuning_reports_each_evaluation_and_gives_a_loadable_rule_set():
    from stewart_gui.core.experiment import TUNE_PARAMS
    from stewart_gui.core.fuzzy import RuleSet

    sent: list[dict] = []
    plan = _plan(duration_s=1.0, tune={"maxiter": 2, "track": False})
    run_plan(plan.to_dict(), sent.append, threading.Event())
    rows = [m for m in sent if m["type"] == "row"]
    done = sent[-1]
    assert not done["error"], done["error"]
    assert [r["evaluation"] for r in rows] == list(range(1, len(rows) + 1)) and rows
    assert all(len(r["params"]) == len(TUNE_PARAMS) for r in rows)
    assert done["best_cost"] == pytest.approx(min(r["cost"] for r in rows))
    RuleSet.from_dict(done["ruleset"])  # a valid rule set, ready for the live loop
