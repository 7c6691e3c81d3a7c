"""``stewart-gui fuzzy``: check, evaluate, bind and convert rule sets (.json and MATLAB .fis).

Binding options (``check``, ``eval`` and ``convert``) say how a system from elsewhere connects
to the platform, as the GUI's binding dialog does; ``convert`` to .fis keeps the binding in the
file's ``% stewart-gui binding`` line:

- ``--mode per-axis|two-axis``
- ``--bind INPUT=SIGNAL[:AXIS][*GAIN]`` (SIGNAL error, rate or position; AXIS x or y), e.g.
  ``--bind service=error*0.05 --bind food=rate*0.02``
- ``--out OUTPUT=roll|pitch[*SCALE]``, or ``--out OUTPUT=*SCALE`` for a per-axis output
- ``--limit DEG``: the controller's output limit
"""

from __future__ import annotations

import argparse
import json
import math
import re
import sys
import warnings

from stewart_gui.commands._args import add_alias, add_command, number
from stewart_gui.core.fuzzy.model import SIGNALS

_BIND = re.compile(r"^([^=]+)=([a-z]+)(?::([xy]))?(?:\*(.+))?$")
_OUT = re.compile(r"^([^=]+)=(roll|pitch)?(?:\*(.+))?$")


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "fuzzy",
        help="check, evaluate, bind or convert a fuzzy rule set (preset, .json or .fis)",
        description="Works on a rule set: a shipped preset's name, a rule-set .json or a MATLAB/"
        "Octave .fis (Mamdani or Sugeno). check validates it and lists its variables with their "
        "ranges; eval gives its outputs at one point; convert writes .json or .fis. The binding "
        "options say how a foreign system's inputs and outputs connect to the platform.",
        examples=[
            "stewart-gui fuzzy check fuzzy-pd --json",
            "stewart-gui fuzzy eval fuzzy-pd x=40 dx=-100",
            "stewart-gui fuzzy convert ballbeam.fis ballbeam.json --bind e=error:x "
            "--out u=pitch*2 --limit-deg 8",
        ],
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    check = actions.add_parser(
        "check", help="validate a rule set (coverage gaps included); list its variables"
    )
    check.add_argument(
        "source",
        help="a shipped preset's name (fuzzy1, fuzzy2, fuzzy3, fuzzy-pd, sugeno-pd, "
        "or any other file stem in resources/presets) or a .json or .fis file",
    )
    check.set_defaults(func=_check)
    ev = actions.add_parser("eval", help="evaluate a rule set at one point")
    ev.add_argument("source")
    ev.add_argument("values", nargs="+", metavar="NAME=VALUE")
    ev.set_defaults(func=_eval)
    conv = actions.add_parser("convert", help="convert between .json and .fis (by suffix)")
    conv.add_argument("source")
    conv.add_argument("target", help="output file: .json or .fis")
    conv.set_defaults(func=_convert)
    for p in (check, ev, conv):
        p.add_argument("--json", action="store_true", help="machine-readable output")
        group = p.add_argument_group("binding (how the rule set connects to the platform)")
        group.add_argument("--mode", choices=("per-axis", "two-axis"), help="binding mode")
        group.add_argument(
            "--bind",
            action="append",
            default=[],
            metavar="INPUT=SIGNAL[:AXIS][*GAIN]",
            help=f"what feeds an input: SIGNAL one of {', '.join(SIGNALS)}; AXIS x or y",
        )
        group.add_argument(
            "--out",
            action="append",
            default=[],
            metavar="OUTPUT=roll|pitch[*SCALE]",
            help="what an output drives, and its scale factor",
        )
        limit = number(0.0, 90.0, above=True, unit="°")
        group.add_argument(
            "--limit-deg", dest="limit", type=limit, metavar="DEG", help="output limit in degrees"
        )
        add_alias(group, "--limit", "limit", type=limit)


def _number(text: str, what: str) -> float:
    from stewart_gui.cli import CommandError

    try:
        value = float(text)
    except ValueError:
        raise CommandError(f"{what}: expected a number, got {text!r}") from None
    if not math.isfinite(value):
        raise CommandError(f"{what}: expected a finite number, got {text!r}")
    return value


def _load(args: argparse.Namespace):
    """The rule set, with the binding options applied (refused with the reason)."""
    from stewart_gui.cli import CommandError
    from stewart_gui.core.fuzzy import Binding, EditRefused, FisWarning, InputBinding, load_ruleset
    from stewart_gui.core.fuzzy.edits import SetBinding

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", FisWarning)
        rs = load_ruleset(args.source)
    for w in caught:
        if issubclass(w.category, FisWarning):
            print(f"warning: {w.message}", file=sys.stderr)
    if not (args.mode or args.bind or args.out or args.limit is not None):
        return rs
    base = rs.binding
    if base is None:
        from stewart_gui.core.control import default_binding

        try:
            base = default_binding(rs)
        except ValueError:
            base = Binding(args.mode or "per-axis", {})
    inputs = {k: InputBinding(b.signal, b.axis, b.gain) for k, b in base.inputs.items()}
    outputs, gains = dict(base.outputs), dict(base.output_gains)
    names_in = [v.name for v in rs.inputs]
    names_out = [v.name for v in rs.outputs]
    for item in args.bind:
        m = _BIND.match(item)
        if not m or m.group(2) not in SIGNALS:
            raise CommandError(
                f"--bind {item!r}: expected INPUT=SIGNAL[:AXIS][*GAIN] with SIGNAL one of "
                f"{', '.join(SIGNALS)}"
            )
        name = m.group(1)
        if name not in names_in:
            raise CommandError(f"--bind: no input {name!r} (inputs: {', '.join(names_in)})")
        gain = _number(m.group(4), f"--bind {name} gain") if m.group(4) else 1.0
        inputs[name] = InputBinding(m.group(2), m.group(3), gain)
    for item in args.out:
        m = _OUT.match(item)
        if not m or not (m.group(2) or m.group(3)):
            raise CommandError(f"--out {item!r}: expected OUTPUT=roll|pitch[*SCALE]")
        name = m.group(1)
        if name not in names_out:
            raise CommandError(f"--out: no output {name!r} (outputs: {', '.join(names_out)})")
        if m.group(2):
            outputs[name] = m.group(2)
        if m.group(3):
            gains[name] = _number(m.group(3), f"--out {name} scale")
    limit = base.output_limit_deg
    if args.limit is not None:
        limit = _number(str(args.limit), "--limit") or None
    binding = Binding(args.mode or base.mode, inputs, outputs, gains, limit)
    try:
        SetBinding(binding).apply(rs)
    except EditRefused as exc:
        raise CommandError(str(exc)) from None
    return rs


def _variables(rs) -> list[dict]:
    def one(v, kind):
        return {
            "name": v.name,
            "kind": kind,
            "range": list(v.range),
            "unit": v.unit,
            "terms": [{"name": t.name, "shape": t.shape, "params": t.params} for t in v.terms],
        }

    return [one(v, "input") for v in rs.inputs] + [one(v, "output") for v in rs.outputs]


def _check(args: argparse.Namespace) -> int:
    rs = _load(args)
    issues = rs.validate()
    failed = any(i.severity == "error" for i in issues)
    if args.json:
        print(
            json.dumps(
                {
                    "name": rs.name,
                    "kind": rs.settings.kind,
                    "semantics": rs.settings.semantics,
                    "rules": len(rs.rules),
                    "variables": _variables(rs),
                    "binding": rs.binding.to_dict() if rs.binding else None,
                    "issues": [vars(i) for i in issues],
                },
                indent=2,
            )
        )
        return 1 if failed else 0
    print(
        f"{rs.name}: {rs.settings.kind}, {len(rs.inputs)} inputs, {len(rs.outputs)} outputs, "
        f"{len(rs.rules)} rules, semantics {rs.settings.semantics}"
    )
    for v in _variables(rs):
        unit = f" {v['unit']}" if v["unit"] else ""
        lo, hi = v["range"]
        terms = ", ".join(t["name"] for t in v["terms"])
        print(f"  {v['kind']} {v['name']} in [{lo:g}, {hi:g}]{unit}: {terms}")
    if rs.binding is not None:
        print(f"  binding: {json.dumps(rs.binding.to_dict())}")
    for issue in issues:
        print(f"  {issue}")
    if not issues:
        print("  no problems found")
    return 1 if failed else 0


def _eval(args: argparse.Namespace) -> int:
    from stewart_gui.cli import CommandError
    from stewart_gui.core.fuzzy import compile_ruleset

    rs = _load(args)
    names = [v.name for v in rs.inputs]
    inputs = {}
    for item in args.values:
        name, sep, value = item.partition("=")
        if not sep:
            raise CommandError(f"expected NAME=NUMBER, got {item!r}")
        if name not in names:
            raise CommandError(f"no input {name!r} (inputs: {', '.join(names)})")
        inputs[name] = _number(value, name)
    missing = [n for n in names if n not in inputs]
    if missing:
        raise CommandError(f"missing input(s) {', '.join(missing)} (inputs: {', '.join(names)})")
    try:
        result = compile_ruleset(rs).infer(inputs)
    except ValueError as exc:
        raise CommandError(str(exc)) from None
    if args.json:
        print(
            json.dumps(
                {"inputs": inputs, "outputs": result.outputs, "defaulted": list(result.defaulted)}
            )
        )
        return 0
    for name, value in result.outputs.items():
        note = "  (no rule fired: default)" if name in result.defaulted else ""
        print(f"{name} = {value:.6g}{note}")
    return 0


def _convert(args: argparse.Namespace) -> int:
    from pathlib import Path

    from stewart_gui.cli import CommandError
    from stewart_gui.core.fuzzy import write_fis

    target = Path(args.target)
    if target.suffix.lower() not in (".fis", ".json"):
        raise CommandError(f"target must end in .json or .fis, got {target.name!r}")
    if not target.parent.is_dir():
        raise CommandError(f"no folder {str(target.parent)!r} for {target.name!r}")
    from stewart_gui.core.control import copy_compensation

    rs = _load(args)
    try:
        if target.suffix.lower() == ".fis":
            write_fis(rs, target)
        else:
            rs.save(target)
        # A .fis (or the rule set alone) cannot hold the controller's compensation (latency
        # prediction, feedforward, integral): it goes beside it, where loading looks for it.
        extra = copy_compensation(args.source, target)
    except ValueError as exc:  # what .fis cannot hold
        raise CommandError(str(exc)) from None
    except OSError as exc:
        raise CommandError(f"cannot write {target}: {exc.strerror or exc}") from None
    if args.json:
        print(json.dumps({"wrote": str(target), "compensation": str(extra) if extra else None}))
        return 0
    print(f"wrote {target}")
    if extra is not None:
        print(
            f"note: {target.name} holds the fuzzy rules only; the controller's compensation "
            f"(latency prediction, feedforward, integral) is in {extra} beside it, which "
            f"stewart-gui loads with {target.name} (MATLAB ignores it)"
        )
    return 0
