"""Soak: an hour of simulated time through the whole loop (fast mode, virtual camera + vision).

Prints, every simulated minute, the process's resident memory and the wall and CPU time per
tick, and at the end whether memory stayed within 10 MB of where it started and the tick time
stayed steady: the CPU time per tick of the last tenth of the run within 25 % of the first
tenth's (CPU, not wall, time: on a shared machine wall time mostly measures the neighbours).
Run from a checkout:  python scripts/soak.py [--minutes 60] [--controller NAME]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))


def rss_mb() -> float:
    """Resident memory of this process in MB (Linux /proc; elsewhere the peak from getrusage)."""
    try:
        pages = int(Path("/proc/self/statm").read_text().split()[1])
        import os

        return pages * os.sysconf("SC_PAGE_SIZE") / 1e6
    except (OSError, ValueError, IndexError):
        import resource

        peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
        return peak / 1e6 if sys.platform == "darwin" else peak / 1e3


def main(argv=None) -> int:
    import numpy as np

    from stewart_gui.core.experiment import (
        ExperimentConfig,
        Push,
        build_sim_loop,
        controller_factory,
    )

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--minutes", type=float, default=60.0, help="simulated minutes (default 60)")
    ap.add_argument("--controller", default="tuned-pd")
    ap.add_argument("--camera", choices=("virtual", "ideal"), default="virtual")
    args = ap.parse_args(argv)

    cfg = ExperimentConfig(camera=args.camera, duration_s=60.0, seed=0)
    loop, rig = build_sim_loop(controller_factory(args.controller)(), cfg)
    rng = np.random.default_rng(0)
    rig.place_ball(120.0, 120.0)
    loop.run(5.0)  # warm up: caches, first full plate search
    start_mb = rss_mb()
    medians = []
    print(f"{'minute':>6} {'rss MB':>8} {'wall ms':>8} {'cpu ms':>8} {'ball mm':>8}  state")
    resume = True
    for minute in range(int(args.minutes)):
        # Each simulated minute: a push at a random time, so the loop keeps working.
        push = Push(float(rng.uniform(5, 50)), *rng.uniform(-300, 300, 2))
        t0, c0 = time.perf_counter(), time.thread_time()
        ticks0 = loop.ticks
        state = loop.run(push.t_s, resume=resume)
        rig.push(push.dvx_mm_s, push.dvy_mm_s)
        state = loop.run(60.0 - push.t_s, resume=True)
        n = max(1, loop.ticks - ticks0)
        ms = (time.perf_counter() - t0) / n * 1e3
        cpu_ms = (time.thread_time() - c0) / n * 1e3
        medians.append(cpu_ms)
        x, y = rig.ball_mm
        print(
            f"{minute + 1:>6} {rss_mb():>8.1f} {ms:>8.3f} {cpu_ms:>8.3f} {np.hypot(x, y):>8.1f}  "
            f"{state.value}",
            flush=True,
        )
        if state.value == "fault":
            print(f"fault: {loop.reason}; placing the ball again")
            loop.reset()
            rig.place_ball(0.0, 0.0)
        resume = state.value != "fault"  # after a fault the next minute starts fresh
    grown = rss_mb() - start_mb
    # Steady = no drift: the last tenth of the run ticks as fast as the first (within 25 %).
    k = max(1, len(medians) // 10)
    drift = float(np.median(medians[-k:])) / float(np.median(medians[:k])) - 1.0
    steady = abs(drift) <= 0.25
    print(
        f"memory grew {grown:+.1f} MB ({'ok' if abs(grown) <= 10 else 'TOO MUCH'}, limit 10 MB); "
        f"CPU time per tick {min(medians):.3f}-{max(medians):.3f} ms, first to last tenth "
        f"{drift:+.0%} ({'steady' if steady else 'NOT steady'}, limit ±25 %)"
    )
    return 0 if abs(grown) <= 10 and steady else 1


if __name__ == "__main__":
    raise SystemExit(main())
