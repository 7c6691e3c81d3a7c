"""The physical bound on settling from a corner: the fastest any controller could do it.

The ball starts at rest at (120, 120) mm; both axes are driven alike (the corner is on the
diagonal). The best possible command is bang-bang on the tilt: full tilt toward the centre,
full tilt back, then level, timed so that the ball stops at the centre. The plate follows the
command as the twin's servos let it (the rate limit of the busiest servo for this diagonal move,
its first-order lag: :class:`~stewart_gui.core.sim.servos.ServoBank` in tilt space), the ball
rolls by a = k·g·sin(tilt), and the controller sees the ball only one frame of latency after it
was released. The bound is the time at which the ball enters the 5 mm band for good.

    python scripts/physical_bound.py [--rig NAME] [--max-tilt DEG ...]

Prints one line per tilt limit, and :func:`bound_s` gives the same figure to other scripts.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np
from scipy.optimize import brentq

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from stewart_gui.core.geometry import PlatformGeometry
from stewart_gui.core.loop import PoseSolver
from stewart_gui.core.sim.plant import G_MM_S2, ball_spec
from stewart_gui.core.sim.profiles import RigProfile, load_rig_profile
from stewart_gui.core.sim.servos import ServoBank, ServoSpec

STEP_S = 0.001


def diagonal_ratio(geometry: PlatformGeometry | None = None) -> float:
    """Degrees the busiest servo turns per degree of roll and of −pitch together (the move
    that brings a ball from (+x, +y) to the centre)."""
    solver = PoseSolver(geometry or PlatformGeometry.default())
    home = np.asarray(solver.angles_deg(0.0, 0.0))
    return float(np.abs(np.asarray(solver.angles_deg(1.0, -1.0)) - home).max())


def _run(t1: float, t2: float, rig: RigProfile, theta_max: float, x0: float, k: float):
    """Per axis: (times, positions, speeds) for full tilt to t1, full back to t2, then level."""
    if rig.ideal_servos:
        spec = ServoSpec(1e-6, 0.0, 0.0, 0.0)
    else:
        spec = ServoSpec(rig.servo_speed_s_per_60deg * diagonal_ratio(), rig.servo_lag_ms / 1e3)
        spec = ServoSpec(spec.speed_s_per_60deg, spec.lag_s, 0.0, 0.0)
    bank = ServoBank(spec, [-90.0], [90.0], [0.0])
    x, v = x0, 0.0
    ts, xs, vs = [], [], []
    t = 0.0
    end = t2 + 0.4
    while t < end:
        bank.command([theta_max if t < t1 else -theta_max if t < t2 else 0.0])
        tilt = float(bank.step(STEP_S)[0])
        a = -k * G_MM_S2 * math.sin(math.radians(tilt))  # tilt toward the centre
        v += a * STEP_S
        x += v * STEP_S
        t += STEP_S
        ts.append(t)
        xs.append(x)
        vs.append(v)
    return np.array(ts), np.array(xs), np.array(vs)


def bound_s(
    rig: RigProfile | None = None,
    theta_max: float = 10.0,
    start_mm: float = 120.0,
    band_mm: float = 5.0,
    ball: str = "ping-pong",
) -> float:
    """The earliest time a ball released at (start, start) can be inside the band for good."""
    rig = rig or RigProfile()
    k = ball_spec(ball).rolling_factor
    a = k * G_MM_S2 * math.sin(math.radians(theta_max))
    t_half = math.sqrt(start_mm / a)  # ideal bang-bang: half-way at full acceleration

    def end(t1: float, t2: float):  # where the ball is, and how fast, once level again
        _, xs, vs = _run(t1, t2, rig, theta_max, start_mm, k)
        return xs[-1], vs[-1]

    def stop_at(t1: float) -> float:  # the reversal's end that leaves the ball at rest
        return brentq(lambda t2: end(t1, t2)[1], t1, 4 * t1 + 0.5, xtol=1e-5)

    t1 = brentq(lambda t: end(t, stop_at(t))[0], 0.3 * t_half, 1.5 * t_half, xtol=1e-5)
    t2 = stop_at(t1)
    ts, xs, _ = _run(t1, t2, rig, theta_max, start_mm, k)
    dist = math.sqrt(2.0) * np.abs(xs)  # both axes alike: the distance from the centre
    outside = np.flatnonzero(dist > band_mm)
    entered = ts[min(outside[-1] + 1, len(ts) - 1)] if outside.size else 0.0
    return float(entered + rig.latency_s + (0.0 if rig.sensor == "true" else 0.5 / rig.fps))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--rig", action="append", help="rig profile(s) (default: default)")
    p.add_argument("--max-tilt", type=float, action="append", help="tilt limit(s), degrees")
    args = p.parse_args(argv)
    for name in args.rig or ["default"]:
        rig = load_rig_profile(name)
        for tilt in args.max_tilt or [8.0, 10.0, 14.8]:
            print(f"{name:<14} max tilt {tilt:5.1f}°: settle ≥ {bound_s(rig, tilt):.3f} s")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
