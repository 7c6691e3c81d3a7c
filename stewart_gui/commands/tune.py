"""``stewart-gui tune``: tune a fuzzy PD (with its compensation) or the PID on seeded rigs."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from stewart_gui.commands._args import add_alias, add_command, number, output_file, progress, wrote
from stewart_gui.commands._common import print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "tune",
        help="optimise a fuzzy PD (gains, output limit, term placement, integral) or the PID "
        "on seeded simulated rigs, from the four corners and on a circle, on all cores",
        description="Tunes a fuzzy PD rule set (input gains, output limit, term placement and "
        "its compensation) or the PID's gains on seeded simulated rigs: runs from the four "
        "corners plus an 80 mm / 8 s circle, spread over every core. Prints the best "
        "parameters; --out saves the tuned controller. Ctrl-C stops early and keeps the best "
        "found so far.",
        examples=[
            "stewart-gui tune --budget 40 --out tuned.json",
            "stewart-gui tune --rig webcam --rig fast-camera --duration-s 4 --budget 10 --json",
            "stewart-gui tune --controller pid --out pid.json",
        ],
    )
    p.add_argument(
        "--controller",
        default="tuned-pd",
        metavar="NAME_OR_FILE",
        help="the rule set to start from (preset name or JSON file), or 'pid' (default tuned-pd)",
    )
    p.add_argument(
        "--rig",
        action="append",
        metavar="NAME_OR_FILE",
        help="rig profile to tune on: a shipped name (see `experiment --list-rigs`) or a .toml "
        "file, e.g. one `stewart-gui fit` wrote; repeat to tune on several (default: default)",
    )
    p.add_argument(
        "--rigs",
        type=number(1, 100, integer=True),
        default=3,
        metavar="N",
        help="tune over each rig and N-1 seeded variations of it (latency ±25 %%, up to 0.5° "
        "more backlash, up to 0.3° of level bias each way; default 3; 1: the rig alone)",
    )
    duration = number(0.5, 600.0, unit="s")
    p.add_argument(
        "--duration-s",
        dest="duration",
        type=duration,
        default=5.0,
        metavar="S",
        help="seconds per run (default 5)",
    )
    add_alias(p, "--duration", "duration", type=duration)
    p.add_argument(
        "--seed",
        type=number(0, 2**32 - 1, integer=True),
        default=0,
        help="seed of the simulated runs (default 0)",
    )
    budget = number(1, 10000, integer=True)
    p.add_argument(
        "--budget",
        type=budget,
        default=40,
        metavar="N",
        help="evaluations, 1..10000 (default 40)",
    )
    add_alias(p, "--maxiter", "budget", type=budget)
    p.add_argument(
        "--workers",
        type=number(1, 256, integer=True),
        default=None,
        help="processes (default: every core; 1: serial)",
    )
    p.add_argument("--x0", metavar="P1,P2,...", help="start from these parameters")
    p.add_argument(
        "--out",
        metavar="JSON",
        type=output_file(".json"),
        help="write the tuned rule set here (and its compensation beside it as "
        "NAME.control.toml); for the PID, its gains as JSON",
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
    from stewart_gui.core.fuzzy import load_preset, preset_names

    if spec not in preset_names():
        raise ValueError(
            f"tune starts from 'pid', a fuzzy PD preset ({', '.join(preset_names())}) "
            f"or a rule-set .json, not {spec!r}"
        )
    return json.loads(load_preset(spec).to_json())


def tunable_for(spec: str):
    """The :mod:`~stewart_gui.core.tuning` tunable for a --controller value."""
    from stewart_gui.core import tuning
    from stewart_gui.core.control import Compensation, compensation_path
    from stewart_gui.data_files import resources_dir

    if spec == "pid":
        return tuning.PIDTunable()
    path = Path(spec)
    extra = compensation_path(
        path if path.suffix.lower() == ".json" else resources_dir() / "presets" / f"{spec}.json"
    )
    comp = Compensation.from_toml(extra) if extra.is_file() else Compensation(integral_gain=0.02)
    return tuning.FuzzyTunable(load_ruleset_dict(spec), comp)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.commands._common import parse_numbers
    from stewart_gui.core import tuning
    from stewart_gui.core.sim.profiles import load_rig_profile

    tunable = tunable_for(args.controller)
    args.rig = args.rig or ["default"]
    rigs = [r for name in args.rig for r in tuning.seeded_rigs(load_rig_profile(name), args.rigs)]
    x0 = parse_numbers(args.x0, len(tunable.names), "--x0") if args.x0 else None
    if x0 is not None and not all(0 < v <= 1e4 for v in x0):  # the tuner searches in log space
        raise ValueError(f"--x0 values must be more than 0 and at most 10000, got {args.x0}")
    bar = progress(total=args.budget, desc="tuning", unit="eval", enabled=not args.json)

    def on_eval(n, params, cost, best):
        bar.update(1)
        bar.set_postfix_str(f"best {best:.3f}, last {cost:.3f}")

    # Ctrl-C: tune_controller stops its workers and returns the best so far (result.stopped).
    result = tuning.tune_controller(
        tunable,
        rigs,
        budget=args.budget,
        duration_s=args.duration,
        seed=args.seed,
        workers=args.workers,
        x0=x0,
        progress=on_eval,
    )
    bar.close()
    best = result.params
    if args.out and result.history:
        _write(Path(args.out), tunable, best, args, stopped=result.stopped)
    out = {
        "params": dict(zip(result.names, best.tolist())),
        "cost": result.cost,
        "evaluations": len(result.history),
        "stopped": result.stopped,
        "rigs": [r.name for r in rigs],
        "out": str(args.out) if args.out else None,
    }
    if args.json:
        print_json(out)
    else:
        what = "stopped: best so far" if result.stopped else "best"
        print(f"{what} cost {result.cost:.3f} after {len(result.history)} evaluations")
        for n, v in out["params"].items():
            print(f"  {n:<18} {v:.4g}")
    if args.out and result.history:
        wrote(args.out, json_output=args.json)
    return 130 if result.stopped else 0


def _write(path: Path, tunable, best, args, *, stopped: bool) -> None:
    from stewart_gui.core import tuning
    from stewart_gui.core.control import compensation_path

    note = (
        f"tuned by `stewart-gui tune` on rig {', '.join(args.rig)} ({args.rigs} seeded each), {args.duration:g} s "
        f"runs from the four corners and an 80 mm / 8 s circle, seed {args.seed}"
        f"{', stopped early' if stopped else ''}: "
        + ", ".join(f"{n} {v:.4g}" for n, v in zip(tunable.names, best))
    )
    if isinstance(tunable, tuning.PIDTunable):
        gains = dict(zip(tunable.names, best.tolist()))
        path.write_text(json.dumps({**gains, "description": note}, indent=2) + "\n", "utf-8")
        return
    base = tunable.ruleset
    tuned = tunable.tuned_ruleset(best, name=base.get("name", "fuzzy"))
    original = base.get("description", "")
    if "The paper's" in original:  # a tuned set's description: keep the original's part
        original = original[original.index("The paper's") :]
    tuned["description"] = f"{base.get('name', 'The rule set')} {note}. {original}"
    path.write_text(json.dumps(tuned, indent=2) + "\n", encoding="utf-8")
    compensation_path(path).write_text(tunable.tuned_compensation(best).to_toml(), "utf-8")
