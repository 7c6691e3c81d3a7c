"""The comparison table: every controller on every rig profile, beside the physical bound.

Each cell runs the controller from all four corners (5 s each: the worst settling time into
the 5 mm band, the largest overshoot, the largest steady band) and along the 80 mm / 8 s circle
(12 s: RMS error after the first 2 s), seed 0, the runs spread over ``--workers`` processes
(default: all cores). The last row is :func:`physical_bound.bound_s` for each rig. Writes a
Markdown table (with the date, the machine and its load) to stdout or ``--out FILE``, for
docs/paper-reproduction.md and docs/performance.md; ``--lost N`` also counts lost balls in N
seeded runs per rig.

    nice python scripts/compare_rigs.py --workers 2 --out table.md
    python scripts/compare_rigs.py [--rig NAME ...] [--controller NAME ...] [--lost 100]
"""

from __future__ import annotations

import argparse
import sys
import time
from dataclasses import dataclass
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
sys.path.insert(0, str(Path(__file__).resolve().parent))

CONTROLLERS = ("fuzzy1", "fuzzy2", "fuzzy3", "fuzzy-pd", "tuned-pd", "pid", "pd")
RIGS = (
    "ideal",
    "default",
    "fast-camera",
    "webcam",
    "servo",
    "bias",
    "drag",
    "rolling",
    "plate-motion",
    "real-webcam",
)


@dataclass(frozen=True)
class NamedController:
    """A picklable controller factory by name ("pd": the PID without its integral)."""

    name: str

    def __call__(self):
        from stewart_gui.core.control import PIDController, make_controller

        if self.name == "pd":
            return PIDController(ki=0.0)
        return make_controller(self.name)


@dataclass(frozen=True)
class Run:
    controller: str
    rig: str
    start_mm: tuple[float, float] | None  # None: the circle
    seed: int = 0
    duration_s: float = 6.0


def run_one(job: Run) -> tuple[Run, dict]:
    from stewart_gui.core import experiment as ex
    from stewart_gui.core.sim.profiles import load_rig_profile

    config = ex.ExperimentConfig(
        duration_s=job.duration_s, seed=job.seed, band_mm=5.0, rig=load_rig_profile(job.rig)
    )
    factory = NamedController(job.controller)
    if job.start_mm is None:
        path = ex.circle()
        result = ex.run_experiment(factory, path.position(0.0), config, trajectory=path)
    else:
        result = ex.run_experiment(factory, job.start_mm, config)
    return job, result.metrics.to_dict()


def _cell(corners: list[dict], circle: dict | None) -> str:
    settle = [m["settling_time_s"] for m in corners]
    lost = sum(m["ball_lost"] for m in corners + ([circle] if circle else []))
    if lost:
        return f"lost {lost}"
    text = (
        f"{max(settle):.2f} s"
        if all(s is not None for s in settle)
        else f"{sum(s is not None for s in settle)}/{len(settle)} settled"
    )
    text += f", {max(m['overshoot_pct'] for m in corners):.0f} %"
    text += f", ±{max(m['band_peak_mm'] for m in corners):.1f}"
    if circle is not None and circle["tracking_rms_mm"] is not None:
        text += f", ○ {circle['tracking_rms_mm']:.1f}"
    return text


def main(argv=None) -> int:
    from concurrent.futures import ProcessPoolExecutor
    from multiprocessing import get_context

    from physical_bound import bound_s

    from stewart_gui.core import experiment as ex
    from stewart_gui.core.sim.profiles import load_rig_profile

    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rig", action="append")
    p.add_argument("--controller", action="append")
    p.add_argument("--lost", type=int, default=0, metavar="N", help="seeded runs per rig")
    p.add_argument("--workers", type=int, default=None, help="processes (default: all cores)")
    p.add_argument("--out", type=Path, help="write the table here (default: stdout)")
    p.add_argument(
        "--corners", type=int, default=4, choices=(1, 2, 4), help="corners per cell (default 4)"
    )
    args = p.parse_args(argv)
    rigs = args.rig or list(RIGS)
    controllers = args.controller or list(CONTROLLERS)
    corners = ex.corner_starts()[:: 4 // args.corners]
    load_before = _load()
    jobs = [
        Run(c, r, s, 0, 12.0 if s is None else 5.0)
        for c in controllers
        for r in rigs
        for s in [None, *corners]
    ]
    started = time.time()
    with ProcessPoolExecutor(args.workers, mp_context=get_context("spawn")) as pool:
        results = list(pool.map(run_one, jobs, chunksize=1))
        lost_jobs = []
        if args.lost:
            import numpy as np

            rng = np.random.default_rng(14)
            for r in rigs:
                for seed in range(args.lost):
                    x, y = rng.uniform(-110, 110, 2)
                    lost_jobs.append(Run("tuned-pd", r, (float(x), float(y)), seed, 6.0))
            lost_results = list(pool.map(run_one, lost_jobs, chunksize=4))
    elapsed = time.time() - started
    table: dict[tuple[str, str], dict] = {}
    for job, m in results:
        cell = table.setdefault((job.controller, job.rig), {"corners": [], "circle": None})
        if job.start_mm is None:
            cell["circle"] = m
        else:
            cell["corners"].append(m)
    lines = [
        f"{_provenance(load_before, len(corners), len(jobs), elapsed, args.workers)}",
        "",
        "| controller | " + " | ".join(rigs) + " |",
        "|---|" + "---|" * len(rigs),
    ]
    for c in controllers:
        cells = [_cell(table[c, r]["corners"], table[c, r]["circle"]) for r in rigs]
        lines.append(f"| {c} | " + " | ".join(cells) + " |")
    bounds = [f"{bound_s(load_rig_profile(r), 10.0):.2f} s" for r in rigs]
    lines.append("| physical bound (10° tilt) | " + " | ".join(bounds) + " |")
    if args.lost:
        lines.append("")
        for r in rigs:
            ms = [m for job, m in lost_results if job.rig == r]
            lost = sum(m["ball_lost"] for m in ms)
            settled = [m["settling_time_s"] for m in ms if m["settling_time_s"] is not None]
            lines.append(
                f"- {r}: tuned-pd from {len(ms)} seeded random starts: {lost} balls lost, "
                f"{len(settled)} settled (worst {max(settled):.2f} s)"
            )
    text = "\n".join(lines) + "\n"
    if args.out:
        args.out.write_text(text, encoding="utf-8")
        print(f"wrote {args.out}")
    else:
        print(text, end="")
    return 0


def _provenance(load_before: str, corners: int, runs: int, elapsed_s: float, workers) -> str:
    """When, where and under what load the table was made (for the docs)."""
    import datetime
    import os
    import platform

    now = datetime.datetime.now(datetime.timezone.utc).strftime("%Y-%m-%d %H:%M UTC")
    cpu = platform.processor() or platform.machine()
    return (
        f"`python scripts/compare_rigs.py` ({corners} corners per cell, seed 0, {runs} runs in "
        f"{elapsed_s / 60:.1f} min over {workers or os.cpu_count()} processes), {now}, "
        f"{platform.node()} ({cpu}, {os.cpu_count()} cores, Python {platform.python_version()}), "
        f"load average {load_before} before, {_load()} after."
    )


def _load() -> str:
    import os

    try:
        return " / ".join(f"{v:.1f}" for v in os.getloadavg())
    except OSError:  # not on every OS
        return "unknown"


if __name__ == "__main__":
    raise SystemExit(main())
