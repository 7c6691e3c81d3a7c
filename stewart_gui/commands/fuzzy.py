"""``stewart-gui fuzzy``: check, evaluate and convert rule sets (.json and MATLAB .fis)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "fuzzy", help="check, evaluate or convert a fuzzy rule set (preset, .json or .fis)"
    )
    actions = parser.add_subparsers(dest="action", metavar="ACTION", required=True)
    check = actions.add_parser("check", help="validate a rule set (coverage gaps included)")
    check.add_argument(
        "source",
        help="a shipped preset's name (fuzzy1, fuzzy2, fuzzy3, fuzzy-pd, "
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


def _check(args: argparse.Namespace) -> int:
    from stewart_gui.core.fuzzy import load_ruleset

    rs = load_ruleset(args.source)
    issues = rs.validate()
    print(
        f"{rs.name}: {len(rs.inputs)} inputs, {len(rs.outputs)} outputs, "
        f"{len(rs.rules)} rules, semantics {rs.settings.semantics}"
    )
    for issue in issues:
        print(f"  {issue}")
    if not issues:
        print("  no problems found")
    return 1 if any(i.severity == "error" for i in issues) else 0


def _eval(args: argparse.Namespace) -> int:
    from stewart_gui.cli import CommandError
    from stewart_gui.core.fuzzy import compile_ruleset, load_ruleset

    inputs = {}
    for item in args.values:
        name, sep, value = item.partition("=")
        try:
            inputs[name] = float(value) if sep else float("nan")
        except ValueError:
            raise CommandError(f"expected NAME=NUMBER, got {item!r}") from None
        if not sep:
            raise CommandError(f"expected NAME=NUMBER, got {item!r}")
    result = compile_ruleset(load_ruleset(args.source)).infer(inputs)
    for name, value in result.outputs.items():
        note = "  (no rule fired: default)" if name in result.defaulted else ""
        print(f"{name} = {value:.6g}{note}")
    return 0


def _convert(args: argparse.Namespace) -> int:
    from pathlib import Path

    from stewart_gui.cli import CommandError
    from stewart_gui.core.fuzzy import load_ruleset, write_fis

    rs = load_ruleset(args.source)
    target = Path(args.target)
    if target.suffix.lower() == ".fis":
        write_fis(rs, target)
    elif target.suffix.lower() == ".json":
        rs.save(target)
    else:
        raise CommandError(f"target must end in .json or .fis, got {target.name!r}")
    print(f"wrote {target}")
    return 0
