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


# -- what the controller is told of its rig (issue 14): one place, the same facts everywhere ---


def _told(controller):
    from stewart_gui.core.control import RigFacts

    facts = controller.rig_facts
    assert isinstance(facts, RigFacts)
    return facts


def test_the_cli_the_gui_job_and_the_live_loop_tell_the_controller_the_same_rig():
    from stewart_gui.core.experiment import build_sim_loop
    from stewart_gui.core.experiment_process import _WatchedController
    from stewart_gui.core.sim.profiles import load_rig_profile

    make = controller_factory({"kind": "fuzzy", "name": "tuned-pd", **_tuned_spec()})
    config = ExperimentConfig(duration_s=1.0, rig=load_rig_profile("default"))
    cli = make()
    build_sim_loop(cli, config)
    gui = make()
    build_sim_loop(_WatchedController(gui, threading.Event(), lambda _t: None), config)
    station = Station(Settings())
    station.prepare()
    try:
        station.set_controller("tuned-pd")
        live = station.loop.controller
        facts = {_told(cli), _told(gui), _told(live)}
    finally:
        station.shutdown()
    assert len(facts) == 1
    (told,) = facts
    # The default twin: one frame at 60 fps stamped at capture, half a frame of waiting for the
    # tick, 20 ms of servo lag; 0.2° dead band, no backlash, 60° in 0.17 s, level.
    assert told.delay_s == pytest.approx(1 / 60 + 0.5 / 60 + 0.02)
    assert told.stamp_lag_s == 0.0
    assert (told.servo_dead_band_deg, told.servo_backlash_deg) == (0.2, 0.0)
    assert told.servo_rate_deg_s == pytest.approx(60.0 / 0.17)
    assert (told.level_roll_deg, told.level_pitch_deg) == (0.0, 0.0)


def _tuned_spec() -> dict:
    from stewart_gui.core.fuzzy import load_ruleset

    return {"ruleset_json": load_ruleset("tuned-pd").to_json()}


def test_a_gui_job_on_the_webcam_rig_runs_the_controller_the_cli_runs():
    # The job wraps the controller (to cancel it): the wrapper must pass on every fact, the
    # servos' play and rate too, or the job's numbers differ from the CLI's.
    from stewart_gui.core.control import RigFacts
    from stewart_gui.core.experiment import build_sim_loop
    from stewart_gui.core.sim.profiles import load_rig_profile

    spec = {"kind": "fuzzy", "name": "tuned-pd", **_tuned_spec()}
    profile = load_rig_profile("real-webcam")
    config = ExperimentConfig(duration_s=2.0, rig=profile, band_mm=5.0)
    plan = ExperimentPlan(
        controller=spec, config=dataclasses.asdict(config), starts=[[100.0, -80.0]]
    )
    job = ExperimentJob(plan)
    try:
        _wait_done(job)
    finally:
        job.close()
    (row,) = job.rows
    direct = run_experiment(controller_factory(spec), (100.0, -80.0), config).to_dict()
    for key in ("settling_time_s", "band_peak_mm", "band_rms_mm", "overshoot_pct"):
        assert row[key] == pytest.approx(direct[key])
    cli = controller_factory(spec)()
    build_sim_loop(cli, config)
    told = _told(cli)
    # the profile's own account of its delay, and its servos and plate as the file gives them
    assert told == RigFacts.from_profile(profile)
    # the webcam's 80 ms, half of a 30 fps frame waiting for the tick, and the servos' lag
    assert told.delay_s == pytest.approx(0.080 + 0.5 / 30.0 + profile.servo_lag_ms / 1000.0)
    assert told.stamp_lag_s == pytest.approx(0.080)
    assert (told.servo_backlash_deg, told.servo_dead_band_deg) == (0.5, 0.25)
    assert told.servo_rate_deg_s == pytest.approx(60.0 / 0.17 * (1.0 - 0.5 * 0.3))
    assert (told.level_roll_deg, told.level_pitch_deg) == (0.212, -0.212)


def test_a_hardware_rig_is_told_what_its_camera_says_and_a_real_board_no_play():
    from stewart_gui.core.rig import HardwareRig, controller_facts, make_simulator, sim_config

    sim = make_simulator(sim_config())
    try:
        kw = {"geometry": sim.geometry, "calibration": sim.calibration, "simulator": sim}
        camera_real = HardwareRig(object(), sim, frame_rate_hz=30.0, **kw)
        board_real = HardwareRig(sim, object(), **kw)
        a, b = controller_facts(camera_real), controller_facts(board_real)
    finally:
        sim.close()
    # a real camera (latency unknown here: 0) stamped on arrival, the twin's servos
    assert a.delay_s == pytest.approx(0.5 / 30 + 0.02) and a.stamp_lag_s == 0.0
    assert (a.servo_dead_band_deg, a.servo_rate_deg_s) == (0.2, pytest.approx(60 / 0.17))
    # the twin's camera (one frame at 60 fps, stamped at capture), a real board: no play known
    assert b.delay_s == pytest.approx(1 / 60 + 0.5 / 60 + 0.02) and b.stamp_lag_s == 0.0
    assert b.servo_dead_band_deg == b.servo_backlash_deg == b.servo_rate_deg_s == 0.0


@pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="Linux scheduling classes")
def test_the_job_yields_to_the_live_loop_in_the_idle_class():
    job = ExperimentJob(_plan(duration_s=600.0))
    try:
        end = time.monotonic() + 60.0
        while not job.poll() and not job.finished and time.monotonic() < end:
            time.sleep(0.02)  # the first progress message: the job's own code is running
        assert os.sched_getscheduler(job.pid) == os.SCHED_IDLE
        assert os.sched_getscheduler(0) == os.SCHED_OTHER  # the caller keeps its class
    finally:
        job.cancel()
        _wait_done(job)
        job.close()
