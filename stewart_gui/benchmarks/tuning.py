"""Bench case for the tuner: one evaluation's runs on every core against one process.

The runs are what one robust-tuning evaluation does (rigs × four corners + a circle); the pool
is started and warmed before timing (spawning workers costs the same whatever the budget).
"""

from __future__ import annotations

import os
import time

from stewart_gui.benchmarks import BenchRow


def run(quick: bool) -> list[BenchRow]:
    from stewart_gui.commands.tune import tunable_for
    from stewart_gui.core import tuning
    from stewart_gui.core.sim.profiles import load_rig_profile

    tunable = tunable_for("tuned-pd")
    rigs = tuning.seeded_rigs(load_rig_profile("default"), 2 if quick else 4)
    duration = 2.0 if quick else 4.0
    jobs = [
        j
        for j in tuning.jobs_for(tunable, tunable.x0(), rigs, duration_s=duration)
        if j.start_mm is not None  # corners only: equal lengths, so the cores share evenly
    ]
    cores = os.cpu_count() or 1
    start = time.perf_counter()
    tuning.evaluate(None, jobs)
    one = time.perf_counter() - start
    with tuning.make_pool(cores) as pool:
        tuning.evaluate(pool, jobs[:cores])  # warm: workers imported and started
        start = time.perf_counter()
        tuning.evaluate(pool, jobs)
        many = time.perf_counter() - start
    return [
        BenchRow(
            "tuning",
            f"{len(jobs)} tuning runs on {cores} processes",
            many / len(jobs) * 1e6,
            one / len(jobs) * 1e6,
            "the same runs in one process",
            "≥ 1.8× faster on 2 cores than on 1",
            {"cores": cores, "one_process_s": one, "pool_s": many},
        )
    ]
