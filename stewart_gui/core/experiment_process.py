"""Experiments and tuning in a separate process, reporting row by row; Cancel ends them.

The live loop shares nothing with them: a job is plain data (the controller as
:meth:`Station.controller_spec` gives it, the experiment's conditions, the starts), sent to a
fresh interpreter started with the ``spawn`` method (the same on Linux, Windows and macOS), which
builds its own simulator and controller, runs as fast as its CPU allows at a lower priority, and
sends back plain dicts on a queue: a progress fraction now and then, one row as each run (or tuning
evaluation) ends, and a last "done". Cancel sets a shared event that the job's controller checks
every few ticks, so a run ends within a few ticks and the rows already done are kept.

Only our own plain data (dicts, lists, floats, strings) crosses the process boundary.
"""

from __future__ import annotations

import dataclasses
import math
import multiprocessing
import queue as queue_module
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from stewart_gui.core.priority import lower_priority, share_the_loops_core

#: Seconds of wall time between two progress messages from the job.
PROGRESS_EVERY_S = 0.2
#: The job's controller looks at the cancel event once every this many ticks.
CANCEL_CHECK_TICKS = 8


@dataclass
class ExperimentPlan:
    """What to run: plain data only (it is sent to another process).

    controller: ``{"kind": "pid", "gains": {...}}`` or ``{"kind": "fuzzy", "ruleset_json": ...}``.
    config: :class:`~stewart_gui.core.experiment.ExperimentConfig` fields. starts: ball starts in
    mm. trajectory: None (hold the centre) or ``{"kind": "circle", "size_mm": 80, "period_s": 8}``.
    tune: None for experiments, or ``{"maxiter": 20, "track": False}`` to tune the controller's
    rule set (the rows are then the tuner's evaluations).
    """

    controller: dict
    config: dict
    starts: list = field(default_factory=list)
    trajectory: dict | None = None
    tune: dict | None = None

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


class Cancelled(Exception):
    """Raised inside a job's controller to end its run when the user cancels."""

    def __str__(self) -> str:
        return "cancelled"


class _WatchedController:
    """A controller that reports the simulated time and ends its run when cancelled (the loop
    turns the exception into a fault, which ends ``run_experiment`` at once)."""

    def __init__(self, inner, cancel, on_time) -> None:
        self._inner, self._cancel, self._on_time = inner, cancel, on_time
        self._ticks = 0

    @property
    def output_limit_deg(self):
        return self._inner.output_limit_deg

    @output_limit_deg.setter
    def output_limit_deg(self, value) -> None:
        self._inner.output_limit_deg = value

    def reset(self) -> None:
        self._inner.reset()

    def set_rig(self, facts) -> None:
        """Pass the rig's facts on to a compensating controller (:func:`tell_rig`)."""
        from stewart_gui.core.control import tell_rig

        tell_rig(self._inner, facts)

    def update(self, state, setpoint_mm, dt_s):
        self._ticks += 1
        if self._ticks % CANCEL_CHECK_TICKS == 0:
            if self._cancel.is_set():
                raise Cancelled
            self._on_time(state.t_s)
        return self._inner.update(state, setpoint_mm, dt_s)


def controller_factory(spec: dict):
    """Fresh controllers from a controller spec (plain data); ValueError when it is not one."""
    from stewart_gui.core.control import FuzzyController, make_controller
    from stewart_gui.core.fuzzy import RuleSet

    kind = spec.get("kind") if isinstance(spec, dict) else None
    if kind == "pid":
        gains = dict(spec.get("gains") or {})
        make_controller("pid", **gains)  # refuse bad gains now, with the message
        return lambda: make_controller("pid", **gains)
    if kind == "fuzzy":
        from stewart_gui.core.control import with_compensation

        ruleset = RuleSet.from_json(str(spec.get("ruleset_json", "")))
        FuzzyController(ruleset)
        name = str(spec.get("name", ""))  # tuned-pd comes with its compensation (issue 14)
        return lambda: with_compensation(FuzzyController(ruleset), name)
    raise ValueError(f"not a controller spec: {spec!r}")


def _metrics_row(index: int, result) -> dict:
    row = result.to_dict()
    row["index"] = index
    return row


def run_plan(plan: dict, send, cancel) -> None:
    """Run a plan (a dict from :meth:`ExperimentPlan.to_dict`), calling ``send(message)`` with
    plain dicts: ``{"type": "progress", "fraction": f}``, ``{"type": "row", ...}``, and last
    ``{"type": "done", "cancelled": bool, "error": str, ...}``. Runs in the caller's process (the
    job's child calls it; tests may too)."""
    from stewart_gui.core.experiment import ExperimentConfig, run_experiment, trajectory

    done: dict[str, Any] = {"type": "done", "cancelled": False, "error": ""}
    try:
        config = ExperimentConfig(**plan["config"])
        make_inner = controller_factory(plan["controller"])
        starts = [tuple(map(float, s)) for s in plan.get("starts") or []]
        path = None
        if plan.get("trajectory"):
            t = plan["trajectory"]
            path = trajectory(t.get("kind", "circle"), t["size_mm"], t["period_s"], config)
        last_sent = [0.0]
        total = max(1, len(starts))
        current = [0]

        def on_time(t_s: float) -> None:
            now = time.monotonic()
            if now - last_sent[0] >= PROGRESS_EVERY_S:
                last_sent[0] = now
                fraction = (current[0] + min(1.0, t_s / config.duration_s)) / total
                send({"type": "progress", "fraction": fraction})

        def make():
            return _WatchedController(make_inner(), cancel, on_time)

        if plan.get("tune") is not None:
            done.update(_tune(plan, config, cancel, send, on_time))
        else:
            for i, start in enumerate(starts):
                if cancel.is_set():
                    break
                current[0] = i
                result = run_experiment(make, start, config, trajectory=path)
                if cancel.is_set():
                    break
                send({"type": "row", **_metrics_row(i, result)})
        done["cancelled"] = cancel.is_set()
    except Cancelled:
        done["cancelled"] = True
    except Exception as exc:  # reported to the GUI as text, never a traceback there
        done["error"] = f"{type(exc).__name__}: {exc}" if not str(exc) else str(exc)
    send(done)


def _tune(plan: dict, config, cancel, send, on_time) -> dict:
    """Tune the plan's fuzzy rule set: one row per evaluation; the best rule set at the end."""
    import json

    spec = plan["controller"]
    if spec.get("kind") != "fuzzy":
        raise ValueError("tuning needs a fuzzy PD controller (PID has no rule set to tune)")
    base = json.loads(spec["ruleset_json"])
    options = plan["tune"] or {}
    maxiter = int(options.get("maxiter", 20))

    def progress(n, params, cost):
        send(
            {
                "type": "row",
                "index": n - 1,
                "evaluation": n,
                # the rule set's parameters (TUNE_PARAMS; the integral gain is the 6th)
                "params": [float(p) for p in params][:5],
                "cost": float(cost),
            }
        )
        send({"type": "progress", "fraction": min(1.0, n / maxiter)})
        if cancel.is_set():
            raise Cancelled

    # The tuner (core.tuning, issue 14) builds its controllers itself: a cancel is seen
    # between evaluations. One process: this job is a daemon, which may not start a pool.
    from stewart_gui.core import tuning
    from stewart_gui.core.control import Compensation, compensation_path
    from stewart_gui.data_files import resources_dir

    name = str(spec.get("name", ""))
    extra = compensation_path(
        Path(name)
        if name.lower().endswith(".json")
        else resources_dir() / "presets" / f"{name}.json"
    )
    comp = (
        Compensation.from_toml(extra)
        if name and extra.is_file()
        else Compensation(integral_gain=0.02)
    )
    tunable = tuning.FuzzyTunable(base, comp)
    result = tuning.tune_controller(
        tunable,
        [config.profile()],
        budget=maxiter,
        duration_s=config.duration_s,
        seed=config.seed,
        workers=1,
        progress=lambda n, params, cost, _best: progress(n, params, cost),
    )
    best, cost = result.params, result.cost
    tuned = tunable.tuned_ruleset(best, name=f"{base.get('name', 'fuzzy')} (tuned)")
    return {"best_params": [float(p) for p in best], "best_cost": float(cost), "ruleset": tuned}


def _child(plan: dict, results, cancel) -> None:
    """The job process's entry point (module level: the spawn method imports it by name)."""
    lower_priority()
    share_the_loops_core()
    run_plan(plan, results.put, cancel)


class ExperimentJob:
    """An experiment or tuning plan running in its own process.

    Call :meth:`poll` from the GUI's timer: it returns the messages that came since the last
    call, never blocks. :meth:`cancel` asks the job to stop; :meth:`close` waits a moment and
    then ends the process if it is still there.
    """

    def __init__(self, plan: ExperimentPlan) -> None:
        ctx = multiprocessing.get_context("spawn")
        self.plan = plan
        self.rows: list[dict] = []
        self.fraction = 0.0
        self.result: dict | None = None  # the "done" message
        self._queue = ctx.Queue()
        self._cancel = ctx.Event()
        self._process = ctx.Process(
            target=_child,
            args=(plan.to_dict(), self._queue, self._cancel),
            name="stewart-gui experiment",
            daemon=True,
        )
        self._process.start()

    @property
    def pid(self) -> int | None:
        return self._process.pid

    @property
    def alive(self) -> bool:
        """The job's process is still there."""
        return self._process.is_alive()

    @property
    def finished(self) -> bool:
        return self.result is not None

    @property
    def cancelled(self) -> bool:
        return self._cancel.is_set()

    def poll(self) -> list[dict]:
        """The messages that arrived since the last call (rows are also kept in :attr:`rows`)."""
        got: list[dict] = []
        while True:
            try:
                message = self._queue.get_nowait()
            except queue_module.Empty:
                break
            got.append(message)
            kind = message.get("type")
            if kind == "row":
                self.rows.append(message)
                self.fraction = max(self.fraction, len(self.rows) / max(1, self._planned()))
            elif kind == "progress":
                self.fraction = max(self.fraction, float(message["fraction"]))
            elif kind == "done":
                self.result = message
                self.fraction = 1.0 if not message.get("cancelled") else self.fraction
        if self.result is None and not self._process.is_alive():
            # Gone without its last message (killed, crashed): say so once.
            time.sleep(0.05)  # a last message may still be in the pipe
            if self._queue.empty():
                code = self._process.exitcode
                self.result = {
                    "type": "done",
                    "cancelled": self.cancelled,
                    "error": "" if self.cancelled else f"the experiment process ended ({code})",
                }
                got.append(self.result)
            else:
                got.extend(self.poll())
        return got

    def _planned(self) -> int:
        if self.plan.tune is not None:
            return int(self.plan.tune.get("maxiter", 20))
        return len(self.plan.starts)

    def cancel(self) -> None:
        """Ask the job to stop: it ends within a few ticks; the rows done are kept."""
        self._cancel.set()

    def close(self, timeout_s: float = 2.0) -> None:
        """Cancel if still running, wait up to ``timeout_s``, then end the process."""
        if self._process.is_alive():
            self._cancel.set()
            self._process.join(timeout_s)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(1.0)
        self._queue.close()
        self._queue.join_thread()


def finite_or_none(value):
    """A metric for display: None for missing or infinite values."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value
