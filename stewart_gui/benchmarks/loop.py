"""Bench cases for the loop and the simulator: speed against real time, and the loop's own work.

Each case runs a seeded simulated experiment through the whole :class:`ControlLoop` (the same
code as the GUI and ``stewart-gui experiment``) and reports the wall time per tick beside the
tick's real-time period, so the ratio is "times faster than real time".
"""

from __future__ import annotations

import statistics
import time

import numpy as np

from stewart_gui.benchmarks import BenchRow

CONTROLLER = "fuzzy-pd"


def _build(camera: str, seconds: float, controller: str = CONTROLLER, **controller_options):
    from stewart_gui.core.control import make_controller
    from stewart_gui.core.experiment import ExperimentConfig, build_sim_loop

    cfg = ExperimentConfig(camera=camera, duration_s=seconds, seed=0)
    loop, rig = build_sim_loop(make_controller(controller, **controller_options), cfg)
    rig.place_ball(120.0, 120.0)
    loop.run(0.5)  # warm up (first frames do a full plate search)
    return loop


def _run(camera: str, seconds: float, controller: str = CONTROLLER, **controller_options):
    loop = _build(camera, seconds, controller, **controller_options)
    start, cpu = time.perf_counter(), time.thread_time()
    loop.run(seconds)
    wall, cpu = time.perf_counter() - start, time.thread_time() - cpu
    return loop, wall, cpu


def _interleaved(loops: list, seconds: float, chunks: int) -> list[tuple[float, float, float]]:
    """(median wall µs per tick over the chunks, total wall s, total CPU s) per loop, running
    the loops ``seconds / chunks`` of simulated time each in turn so that all see the same
    load (the machine is shared)."""
    per_tick: list[list[float]] = [[] for _ in loops]
    wall = [0.0] * len(loops)
    cpu = [0.0] * len(loops)
    for _ in range(chunks):
        for j, loop in enumerate(loops):
            ticks = loop.ticks
            w0, c0 = time.perf_counter(), time.thread_time()
            loop.run(seconds / chunks, resume=True)
            w, c = time.perf_counter() - w0, time.thread_time() - c0
            per_tick[j].append(w / max(1, loop.ticks - ticks) * 1e6)
            wall[j] += w
            cpu[j] += c
    return [(statistics.median(p), w, c) for p, w, c in zip(per_tick, wall, cpu)]


def run(quick: bool) -> list[BenchRow]:
    seconds = 5.0 if quick else 30.0
    rows = []

    cases = (
        ("", {}),
        (", fuzzy table mode", {"table": True}),
        (", PID (the loop and simulator alone)", {"controller": "pid"}),
    )
    loops = [_build("ideal", seconds, **options) for _, options in cases]
    results = _interleaved(loops, seconds, 5 if quick else 15)
    for (label, _), loop, (per_tick, wall, cpu) in zip(cases, loops, results):
        rows.append(
            BenchRow(
                "loop",
                f"sim ideal sensor, 100 Hz{label} (per tick)",
                per_tick,
                reference_us=loop.config.period_s * 1e6,
                reference_name="real time: the 10 ms control period (ratio = × real time; "
                "median of chunks, the cases interleaved)",
                target="≥ 100× real time",
                extra={
                    "simulated_s": seconds,
                    "wall_s": round(wall, 3),
                    "× real time on CPU time": round(seconds / cpu, 1),
                    "controller median ms": _median(loop, "control_ms"),
                },
            )
        )

    loop, wall, cpu = _run("virtual", seconds)
    per_tick = wall / max(1, loop.ticks) * 1e6
    tel = loop.telemetry.latest()
    own = (
        tel["vision_ms"]
        + tel["estimate_ms"]
        + tel["control_ms"]
        + tel["kinematics_ms"]
        + tel["board_ms"]
    )
    rows.append(
        BenchRow(
            "loop",
            "sim virtual camera 60 fps + vision (per frame)",
            per_tick,
            reference_us=loop.config.period_s * 1e6,
            reference_name="real time: the 16.7 ms frame period (ratio = × real time)",
            target="≥ 10× real time",
            extra={
                "simulated_s": seconds,
                "wall_s": round(wall, 3),
                "× real time on CPU time": round(seconds / cpu, 1),
                "render+physics median ms": round(
                    float(np.median(tel["sense_ms"] - tel["vision_ms"])), 3
                ),
            },
        )
    )
    rows.append(
        BenchRow(
            "loop",
            "loop's own work per tick, vision 640x480",
            float(np.median(own)) * 1e3,
            reference_us=3000.0,
            reference_name="the issue's budget: 3 ms",
            target="≤ 3 ms median (ratio ≥ 1)",
            extra={
                "vision median ms": round(float(np.median(tel["vision_ms"])), 3),
                "control median ms": round(float(np.median(tel["control_ms"])), 3),
                "kinematics median ms": round(float(np.median(tel["kinematics_ms"])), 3),
            },
        )
    )
    return rows


def _median(loop, field: str) -> float:
    return round(float(np.median(loop.telemetry.series(field))), 3)
