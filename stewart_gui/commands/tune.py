"""``stewart-gui tune``: tune a fuzzy PD's gains and term placement on the simulator."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "tune",
        help="optimise a fuzzy PD (gains, output limit, term placement) on seeded "
        "simulated runs from the four corners",
    )
    p.add_argument(
        "--controller",
        default="fuzzy-pd",
        metavar="NAME_OR_FILE",
        help="the rule set to start from: preset name or JSON file (default fuzzy-pd)",
    )
    p.add_argument("--camera", choices=("ideal", "virtual"), default="virtual")
    p.add_argument(
        "--duration", type=float, default=6.0, metavar="S", help="seconds per run (default 6)"
    )
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--maxiter", type=int, default=60, help="evaluations (default 60)")
    p.add_argument(
        "--x0",
        metavar="G_E,G_R,LIMIT,WARP_E,WARP_R",
        help="start from these parameters instead of the rule set's own",
    )
    p.add_argument("--no-track", action="store_true", help="leave circle tracking out of the cost")
    p.add_argument("--out", metavar="JSON", help="write the tuned rule set here")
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
    from tqdm import tqdm

    from stewart_gui.core import experiment as ex

    base = load_ruleset_dict(args.controller)
    config = ex.ExperimentConfig(duration_s=args.duration, seed=args.seed, camera=args.camera)
    x0 = None
    if args.x0:
        from stewart_gui.commands._common import parse_numbers

        x0 = parse_numbers(args.x0, len(ex.TUNE_PARAMS), "--x0")
    bar = tqdm(total=args.maxiter, desc="tuning", unit="eval", disable=args.json, file=sys.stderr)

    def progress(n, params, cost):
        bar.update(1)
        bar.set_postfix_str(f"cost {cost:.3f} at " + ",".join(f"{p:.3g}" for p in params))

    best, cost, history = ex.tune(
        base, config, x0=x0, maxiter=args.maxiter, track=not args.no_track, progress=progress
    )
    bar.close()
    tuned = ex.apply_tuning(base, best, name=f"{base.get('name', 'fuzzy')} (tuned)")
    tuned["description"] = (
        f"{base.get('name', 'The rule set')} tuned by `stewart-gui tune` on the simulator "
        f"({args.camera} camera, {args.duration:g} s runs from the four corners"
        f"{'' if args.no_track else ' and an 80 mm circle'}, seed {args.seed}): "
        + ", ".join(f"{n} {v:.4g}" for n, v in zip(ex.TUNE_PARAMS, best))
        + ". "
        + base.get("description", "")
    )
    if args.out:
        Path(args.out).write_text(json.dumps(tuned, indent=2) + "\n", encoding="utf-8")
    result = {
        "params": dict(zip(ex.TUNE_PARAMS, best.tolist())),
        "cost": cost,
        "evaluations": len(history),
        "out": args.out,
    }
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        print(f"best cost {cost:.3f} after {len(history)} evaluations")
        for n, v in result["params"].items():
            print(f"  {n:<18} {v:.4g}")
        if args.out:
            print(f"wrote {args.out}")
    return 0
