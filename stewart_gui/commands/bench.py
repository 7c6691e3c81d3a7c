"""``stewart-gui bench``: our speed beside the reference, measured in one run."""

from __future__ import annotations

import argparse
import importlib
import math
import pkgutil
import platform
import sys

from stewart_gui.commands._args import add_command


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "bench",
        help="time our code beside its reference (scikit-fuzzy, bare OpenCV, ...)",
        description="Times each case of our code beside its reference in the same run "
        "(scikit-fuzzy, bare OpenCV, the wire time, real time) and says how many times faster "
        "or slower than the reference we are. Times are medians; a group that cannot run here "
        "(no g++, no display) is reported, not fatal. Figures: docs/performance.md.",
        examples=[
            "stewart-gui bench",
            "stewart-gui bench --quick fuzzy vision",
            "stewart-gui bench --quick --json > bench.json",
        ],
    )
    parser.add_argument("groups", nargs="*", help="only these groups (default: all)")
    parser.add_argument("--quick", action="store_true", help="fewer repetitions (smoke run)")
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def _machine() -> dict:
    import os

    return {
        "python": platform.python_version(),
        "machine": platform.machine(),
        "processor": platform.processor() or platform.machine(),
        "cpus": os.cpu_count(),
        "system": platform.system(),
    }


def group_names() -> list[str]:
    from stewart_gui import benchmarks

    return sorted(m.name for m in pkgutil.iter_modules(benchmarks.__path__))


def format_time(us: float | None) -> str:
    """A duration in the unit that reads best: 850 ns, 12.3 µs, 4.56 ms, 1.41 s."""
    if us is None or not math.isfinite(us):
        return "–"
    if us < 1.0:
        return f"{us * 1e3:.0f} ns"
    if us < 1e3:
        return f"{us:.3g} µs" if us < 100 else f"{us:.0f} µs"
    if us < 1e6:
        return f"{us / 1e3:.3g} ms" if us < 1e5 else f"{us / 1e3:.0f} ms"
    return f"{us / 1e6:.3g} s"


def format_speed(ratio: float | None) -> str:
    """reference / ours as one reading: "3.2× faster" or "1.5× slower" than the reference."""
    if ratio is None or not math.isfinite(ratio) or ratio <= 0:
        return "–"
    if ratio >= 1:
        return f"{ratio:.3g}× faster" if ratio < 1000 else f"{ratio:.0f}× faster"
    return f"{1 / ratio:.3g}× slower"


def run(args: argparse.Namespace) -> int:
    from stewart_gui.cli import CommandError
    from stewart_gui.commands._common import print_json

    known = group_names()
    unknown = [g for g in args.groups if g not in known]
    if unknown:
        raise CommandError(f"unknown group {', '.join(unknown)}; known: {', '.join(known)}")
    rows = []
    failed: dict[str, str] = {}
    for name in known:
        if args.groups and name not in args.groups:
            continue
        if sys.stderr.isatty() and not args.json:
            print(f"[{name}] running...", file=sys.stderr, flush=True)
        try:
            module = importlib.import_module(f"stewart_gui.benchmarks.{name}")
            rows.extend(module.run(quick=args.quick))
        except KeyboardInterrupt:
            raise
        except Exception as exc:  # one group that cannot run here does not stop the others
            failed[name] = _reason(exc)
    if args.json:
        print_json(
            {
                "machine": _machine(),
                "rows": [_row_dict(r) for r in rows],
                "failed": [{"group": g, "reason": why} for g, why in failed.items()],
            }
        )
        return 1 if failed else 0
    print(f"machine: {_machine()}")
    print(f"{'group':<8} {'case':<42} {'ours':>9} {'reference':>10} {'vs reference':>15}  target")
    for r in rows:
        print(
            f"{r.group:<8} {r.name:<42} {format_time(r.ours_us):>9} "
            f"{format_time(r.reference_us):>10} {format_speed(_ratio(r)):>15}  {r.target}"
        )
        if r.reference_name:
            print(f"{'':<8}   reference: {r.reference_name}")
        for key, value in r.extra.items():
            print(f"{'':<8}   {key}: {value}")
    for group, why in failed.items():
        print(f"{group:<8} FAILED: {why}")
    return 1 if failed else 0


def _ratio(row) -> float | None:
    ratio = row.ratio
    if ratio is None or not math.isfinite(ratio) or not math.isfinite(row.ours_us):
        return None
    return ratio


def _row_dict(row) -> dict:
    d = row.to_dict()
    d["ratio"] = _ratio(row)  # reference / ours: above 1 we are faster
    d["speed"] = format_speed(_ratio(row))
    return d


def _reason(exc: BaseException) -> str:
    import subprocess

    if isinstance(exc, subprocess.CalledProcessError):
        tail = exc.stderr or b""
        if isinstance(tail, bytes):
            tail = tail.decode("utf-8", "replace")
        last = tail.strip().splitlines()[-1:] or [""]
        cmd = " ".join(str(c) for c in exc.cmd[:2]) if isinstance(exc.cmd, list) else exc.cmd
        return f"{cmd} failed (status {exc.returncode}) {last[0]}".strip()
    return f"{type(exc).__name__}: {exc}"
