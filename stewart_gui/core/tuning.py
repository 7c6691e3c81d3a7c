"""Robust tuning in parallel: one controller's parameters against a set of seeded rigs.

A :class:`Tunable` says what is tuned (a fuzzy PD with its compensation, or the PID) and builds
fresh controllers from a parameter vector. One evaluation runs every rig of the set from the
four corners and along the 80 mm / 8 s circle; the runs of an evaluation go to a
``concurrent.futures.ProcessPoolExecutor`` (spawn context: the same on every platform, no
forked threads) so all cores work; Nelder–Mead (scipy) picks the next vector in log space.

:func:`tune_controller` is the one entry point, for the CLI and for the GUI (which runs it in
its own process): it returns a :class:`TuneResult` with the best vector found so far, also when
it is stopped (``should_stop()`` returning True, or Ctrl-C, which the workers ignore so the
parent keeps and returns the best).
"""

from __future__ import annotations

import math
import os
import signal
from collections.abc import Callable, Sequence
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass, field
from multiprocessing import get_context
from typing import Any

import numpy as np

from stewart_gui.core import experiment as ex
from stewart_gui.core.control import (
    CompensatedController,
    Compensation,
    FuzzyController,
    PIDController,
)
from stewart_gui.core.priority import app_cpus, lower_priority, use_cpus
from stewart_gui.core.sim.profiles import RigProfile, randomised


@dataclass
class TuneTargets:
    """What a tuned controller should reach (issue 14's targets on the default twin)."""

    band_mm: float = 5.0
    settle_s: float = 1.1
    steady_band_mm: float = 2.0
    overshoot_pct: float = 5.0
    tracking_rms_mm: float = 1.0
    max_tilt_deg: float = 10.0


@dataclass
class FuzzyTunable:
    """A fuzzy PD rule set (its dict) with latency compensation, feedforward and integral.

    Parameters: the rule set's :data:`~stewart_gui.core.experiment.TUNE_PARAMS` and the
    integral gain (deg/(mm·s)).
    """

    ruleset: dict
    compensation: Compensation = field(default_factory=lambda: Compensation(integral_gain=0.02))
    names: tuple[str, ...] = (*ex.TUNE_PARAMS, "integral_gain")

    def x0(self) -> np.ndarray:
        return np.append(ex.base_tuning(self.ruleset), self.compensation.integral_gain)

    def limit_deg(self, params) -> float:
        return float(params[2])

    def tuned_ruleset(self, params, name: str | None = None) -> dict:
        return ex.apply_tuning(self.ruleset, params[:5], name=name)

    def tuned_compensation(self, params) -> Compensation:
        from dataclasses import replace

        return replace(self.compensation, integral_gain=float(params[5]))

    def factory(self, params) -> Callable[[], Any]:
        from stewart_gui.core.fuzzy import RuleSet

        rs = RuleSet.from_dict(self.tuned_ruleset(params))
        FuzzyController(rs)  # refuse an invalid set now
        comp = self.tuned_compensation(params)
        return lambda: CompensatedController(FuzzyController(rs), comp)


@dataclass
class PIDTunable:
    """The PID baseline: kp, ki, kd and its output limit (no compensation: the plain loop)."""

    start: tuple[float, float, float, float] = (0.24, 0.05, 0.078, 8.0)
    names: tuple[str, ...] = ("kp", "ki", "kd", "output_limit_deg")

    def x0(self) -> np.ndarray:
        return np.array(self.start, float)

    def limit_deg(self, params) -> float:
        return float(params[3])

    def factory(self, params) -> Callable[[], Any]:
        kp, ki, kd, limit = (float(v) for v in params)
        return lambda: PIDController(kp, ki, kd, output_limit_deg=limit)


Tunable = FuzzyTunable | PIDTunable


@dataclass(frozen=True)
class Job:
    """One run of an evaluation (picklable: it crosses to a worker process)."""

    tunable: Any
    params: tuple[float, ...]
    rig: RigProfile
    seed: int
    start_mm: tuple[float, float] | None  # None: the circle
    duration_s: float


def run_job(job: Job) -> dict:
    """A worker's part: run one job, return its metrics as a dict."""
    config = ex.ExperimentConfig(duration_s=job.duration_s, seed=job.seed, band_mm=5.0, rig=job.rig)
    factory = job.tunable.factory(np.asarray(job.params))
    if job.start_mm is None:
        path = ex.circle()
        result = ex.run_experiment(factory, path.position(0.0), config, trajectory=path)
    else:
        result = ex.run_experiment(factory, job.start_mm, config)
    out = result.metrics.to_dict()
    out["circle"] = job.start_mm is None
    return out


def jobs_for(
    tunable, params, rigs: Sequence[RigProfile], *, duration_s: float = 5.0, seed: int = 0
) -> list[Job]:
    """The runs of one evaluation, the long ones (circles: two periods) first."""
    p = tuple(float(v) for v in params)
    circles = [Job(tunable, p, r, seed + i, None, 16.0) for i, r in enumerate(rigs)]
    corners = [
        Job(tunable, p, r, seed + i, s, duration_s)
        for i, r in enumerate(rigs)
        for s in ex.corner_starts()
    ]
    return circles + corners


def cost_of(results: Sequence[dict], targets: TuneTargets, duration_s: float) -> float:
    """Lower is better: mean settling time (twice the run if it never settled), penalties past
    each target, 50 for a lost ball, and the circle's RMS error against its target."""
    cost = 0.0
    corners = [m for m in results if not m["circle"]]
    for m in corners:
        settle = m["settling_time_s"]
        cost += settle if settle is not None else 2.0 * duration_s
        cost += 3.0 * max(0.0, settle - targets.settle_s) if settle is not None else 0.0
        cost += 0.05 * max(0.0, m["overshoot_pct"] - 0.6 * targets.overshoot_pct)
        cost += 1.0 * max(0.0, m["band_peak_mm"] - 0.6 * targets.steady_band_mm)
        cost += 50.0 if m["ball_lost"] else 0.0
    cost /= max(1, len(corners))
    circles = [m for m in results if m["circle"]]
    for m in circles:
        rms = m["tracking_rms_mm"] if m["tracking_rms_mm"] is not None else 100.0
        cost += 0.3 * rms / len(circles) + (50.0 if m["ball_lost"] else 0.0) / len(circles)
        cost += 0.5 * max(0.0, rms - targets.tracking_rms_mm) / len(circles)
    return cost


@dataclass
class TuneResult:
    """The best parameters found, their cost, every evaluation, and whether it was stopped."""

    names: tuple[str, ...]
    params: np.ndarray
    cost: float
    history: list[tuple[list[float], float]]
    stopped: bool = False


def seeded_rigs(base: RigProfile, count: int) -> list[RigProfile]:
    """``base`` and ``count - 1`` randomised neighbours (latency, backlash, level bias)."""
    return [randomised(base, seed) for seed in range(max(1, count))]


def _worker_init(cpus: set[int] | None) -> None:
    """Ctrl-C is the parent's to handle; the live loop and the GUI come first; every core the
    tuning job had (it may keep to the loop's core itself: core.priority)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    lower_priority()
    use_cpus(cpus)


def make_pool(workers: int | None = None) -> ProcessPoolExecutor:
    """A pool of ``workers`` processes (default: every core), spawn context."""
    n = workers or os.cpu_count() or 1
    return ProcessPoolExecutor(
        n,
        mp_context=get_context("spawn"),
        initializer=_worker_init,
        initargs=(app_cpus(),),
    )


def evaluate(pool: Executor | None, jobs: Sequence[Job]) -> list[dict]:
    """Run ``jobs`` on ``pool`` (None: here, one after another)."""
    if pool is None:
        return [run_job(j) for j in jobs]
    return list(pool.map(run_job, jobs, chunksize=1))


def tune_controller(
    tunable,
    rigs: Sequence[RigProfile],
    *,
    budget: int = 40,
    targets: TuneTargets | None = None,
    duration_s: float = 5.0,
    seed: int = 0,
    workers: int | None = None,
    x0=None,
    progress: Callable[[int, np.ndarray, float, float], None] | None = None,
    should_stop: Callable[[], bool] | None = None,
) -> TuneResult:
    """Nelder–Mead over ``tunable``'s parameters (log space), ``budget`` evaluations, each
    every rig of ``rigs`` from the four corners and on the circle, run on ``workers``
    processes (1: in this process). ``progress(n, params, cost, best_cost)`` after each
    evaluation. Stopped by ``should_stop()`` or Ctrl-C, it returns the best so far."""
    from scipy.optimize import minimize

    targets = targets or TuneTargets()
    start = np.asarray(x0 if x0 is not None else tunable.x0(), float)
    if start.shape != (len(tunable.names),) or not np.all(start > 0):
        raise ValueError(f"start parameters must be {len(tunable.names)} positive numbers")
    history: list[tuple[list[float], float]] = []
    best_params, best_cost = start, math.inf

    class _Stop(Exception):
        pass

    pool = make_pool(workers) if (workers or os.cpu_count() or 1) > 1 else None

    def cost(z: np.ndarray) -> float:
        nonlocal best_params, best_cost
        if should_stop is not None and should_stop():
            raise _Stop
        params = np.exp(z)
        limit = tunable.limit_deg(params)
        if limit > targets.max_tilt_deg:  # outside the allowed tilt: steer back
            c = 1e3 * limit / targets.max_tilt_deg
        else:
            try:
                tunable.factory(params)
            except ValueError:  # the parameters make an invalid controller
                c = 1e3
            else:
                jobs = jobs_for(tunable, params, rigs, duration_s=duration_s, seed=seed)
                c = cost_of(evaluate(pool, jobs), targets, duration_s)
        history.append((params.tolist(), c))
        if c < best_cost:
            best_params, best_cost = params, c
        if progress is not None:
            progress(len(history), params, c, best_cost)
        return c

    stopped = False
    try:
        z0 = np.log(start)
        minimize(
            cost,
            z0,
            method="Nelder-Mead",
            options={
                "maxfev": budget,
                "xatol": 1e-3,
                "fatol": 1e-3,
                "initial_simplex": np.vstack([z0, z0 + np.eye(len(z0)) * math.log(1.3)]),
            },
        )
    except (_Stop, KeyboardInterrupt):
        stopped = True
    finally:
        if pool is not None:
            pool.shutdown(wait=not stopped, cancel_futures=True)
    return TuneResult(tunable.names, np.asarray(best_params), best_cost, history, stopped)
