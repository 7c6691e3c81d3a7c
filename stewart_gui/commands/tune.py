"""``stewart-gui tune``: tune a fuzzy PD's gains and term placement on the simulator."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from stewart_gui.commands._args import add_alias, add_command, number, output_file, progress, wrote
from stewart_gui.commands._common import print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "tune",
        help="optimise a fuzzy PD (gains, output limit, term placement) on seeded "
        "simulated runs from the four corners",
        description="Tunes a fuzzy PD rule set's input gains, output limit and term placement "
        "on seeded simulated runs (from the four corners, plus an 80 mm circle unless "
        "--no-track) and prints the best parameters; --out saves the tuned rule set. Ctrl-C "
        "stops early and keeps the best found so far.",
        examples=[
            "stewart-gui tune --maxiter 40 --out tuned.json",
            "stewart-gui tune --camera ideal --duration-s 4 --maxiter 10 --json",
        ],
    )
    p.add_argument(
        "--controller",
        default="fuzzy-pd",
        metavar="NAME_OR_FILE",
        help="the rule set to start from: preset name or JSON file (default fuzzy-pd)",
    )
    p.add_argument("--camera", choices=("ideal", "virtual"), default="virtual")
    duration = number(0.5, 600.0, unit="s")
    p.add_argument(
        "--duration-s",
        dest="duration",
        type=duration,
        default=6.0,
        metavar="S",
        help="seconds per run (default 6)",
    )
    add_alias(p, "--duration", "duration", type=duration)
    p.add_argument(
        "--seed",
        type=number(0, 2**32 - 1, integer=True),
        default=0,
        help="seed of the simulated runs (default 0)",
    )
    p.add_argument(
        "--maxiter",
        type=number(1, 10000, integer=True),
        default=60,
        metavar="N",
        help="evaluations, 1..10000 (default 60)",
    )
    p.add_argument(
        "--x0",
        metavar="G_E,G_R,LIMIT,WARP_E,WARP_R",
        help="start from these parameters instead of the rule set's own",
    )
    p.add_argument("--no-track", action="store_true", help="leave circle tracking out of the cost")
    p.add_argument(
        "--out", metavar="JSON", type=output_file(".json"), help="write the tuned rule set here"
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def load_ruleset_dict(spec: str) -> dict:
    """A preset name or a JSON file, as the rule set's plain dict."""
    path = Path(spec)
    if path.suffix.lower() == ".json":
        try:
            return json.loads(path.read_text(encoding="utf-8"))
        except json.JSONDecodeError as exc:
            raise ValueError(f"{path}: not valid JSON ({exc})") from None
    from stewart_gui.core.fuzzy import PRESET_NAMES, load_preset

    if spec not in PRESET_NAMES:
        raise ValueError(
            f"tune starts from a fuzzy PD preset ({', '.join(PRESET_NAMES)}) "
            f"or a rule-set .json, not {spec!r}"
        )
    return json.loads(load_preset(spec).to_json())


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from stewart_gui.core import experiment as ex

    base = load_ruleset_dict(args.controller)
    config = ex.ExperimentConfig(duration_s=args.duration, seed=args.seed, camera=args.camera)
    x0 = None
    if args.x0:
        from stewart_gui.commands._common import parse_numbers

        x0 = parse_numbers(args.x0, len(ex.TUNE_PARAMS), "--x0")
        if not all(0 < v <= 1e4 for v in x0):  # the tuner searches in log space
            raise ValueError(f"--x0 values must be more than 0 and at most 10000, got {args.x0}")
    bar = progress(total=args.maxiter, desc="tuning", unit="eval", enabled=not args.json)
    seen: dict = {"best": None, "cost": float("inf"), "n": 0}

    def on_eval(n, params, cost):
        seen["n"] += 1
        if cost < seen["cost"]:  # the best so far, kept for a Ctrl-C
            seen["best"], seen["cost"] = np.array(params, dtype=float), float(cost)
        bar.update(1)
        bar.set_postfix_str(f"cost {cost:.3f} at " + ",".join(f"{p:.3g}" for p in params))

    try:
        best, cost, history = ex.tune(
            base, config, x0=x0, maxiter=args.maxiter, track=not args.no_track, progress=on_eval
        )
        evaluations, interrupted = len(history), False
    except KeyboardInterrupt:
        bar.close()
        if seen["best"] is None:
            print("stewart-gui tune: interrupted before the first evaluation", file=sys.stderr)
            return 130
        best, cost, evaluations, interrupted = seen["best"], seen["cost"], seen["n"], True
        print(
            f"stewart-gui tune: interrupted after {evaluations} evaluations; "
            "keeping the best so far",
            file=sys.stderr,
        )
    bar.close()
    tuned = ex.apply_tuning(base, best, name=f"{base.get('name', 'fuzzy')} (tuned)")
    tuned["description"] = (
        f"{base.get('name', 'The rule set')} tuned by `stewart-gui tune` on the simulator "
        f"({args.camera} camera, {args.duration:g} s runs from the four corners"
        f"{'' if args.no_track else ' and an 80 mm circle'}, seed {args.seed}"
        f"{', stopped early' if interrupted else ''}): "
        + ", ".join(f"{n} {v:.4g}" for n, v in zip(ex.TUNE_PARAMS, best))
        + ". "
        + base.get("description", "")
    )
    if args.out:
        Path(args.out).write_text(json.dumps(tuned, indent=2) + "\n", encoding="utf-8")
    result = {
        "params": dict(zip(ex.TUNE_PARAMS, np.asarray(best).tolist())),
        "cost": cost,
        "evaluations": evaluations,
        "interrupted": interrupted,
        "out": str(args.out) if args.out else None,
    }
    if args.json:
        print_json(result)
    else:
        print(f"best cost {cost:.3f} after {evaluations} evaluations")
        for n, v in result["params"].items():
            print(f"  {n:<18} {v:.4g}")
    if args.out:
        wrote(args.out, json_output=args.json)
    return 130 if interrupted else 0
