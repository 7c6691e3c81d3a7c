"""The CLI's conventions in one place, for every subcommand (see CONTRIBUTING.md, "Command line").

- :func:`add_command`: a subcommand with a one-line ``help``, a ``description`` and at least one
  example in its ``--help``.
- Validated argument types: :func:`number` (finite, within bounds), :func:`numbers` (``X,Y,...``),
  :func:`name_in` (one of a list, refused with the list), :func:`output_file` (the folder exists
  and is writable, checked while parsing, i.e. before any work). argparse prints the message
  with the usage line and exits with status 2: no traceback.
- Units are in the option names (``--duration-s``, ``--size-mm``, ``--payload-kg``); an old
  name without its unit stays as a hidden alias (:func:`add_alias`).
- Servos are numbered 1..6 everywhere the user sees them (as the GUI's s1..s6).
- :func:`progress`: a progress bar on stderr, only when stderr is a terminal.
- :func:`wrote`: one ``wrote FILE`` line on stderr for each file written (stdout stays the
  command's data).
"""

from __future__ import annotations

import argparse
import math
import os
import shutil
import sys
import textwrap
from collections.abc import Callable, Iterable, Sequence
from pathlib import Path
from typing import Any

#: Servo numbers as the user sees them (the GUI's s1..s6); index = number - 1.
SERVO_NUMBERS = range(1, 7)


class HelpFormatter(argparse.RawDescriptionHelpFormatter):
    """Keeps the description's and examples' line breaks."""


def add_command(
    subparsers: argparse._SubParsersAction,
    name: str,
    *,
    help: str,
    description: str,
    examples: Sequence[str],
    formatter_class: type[argparse.HelpFormatter] = HelpFormatter,
    **kwargs: Any,
) -> argparse.ArgumentParser:
    """A subcommand whose ``--help`` has a description and examples (``stewart-gui ...`` lines)."""
    if not examples:
        raise ValueError(f"{name}: every subcommand shows at least one example")
    epilog = "examples:\n" + "\n".join(f"  {e}" for e in examples)
    width = min(100, shutil.get_terminal_size((100, 24)).columns) - 2
    text = "\n\n".join(textwrap.fill(part, width) for part in description.split("\n\n"))
    return subparsers.add_parser(
        name,
        help=help,
        description=text,
        epilog=epilog,
        formatter_class=formatter_class,
        **kwargs,
    )


def add_alias(parser: argparse.ArgumentParser, old: str, dest: str, **kwargs: Any) -> None:
    """``old`` (a name without its unit) still works, hidden from ``--help``."""
    parser.add_argument(old, dest=dest, help=argparse.SUPPRESS, default=argparse.SUPPRESS, **kwargs)


def _bounds_text(lo: float | None, hi: float | None, unit: str, above: bool = False) -> str:
    u = f" {unit}" if unit else ""
    if above and lo is not None:
        return f"more than {lo:g}" + (f" and at most {hi:g}{u}" if hi is not None else u)
    if lo is not None and hi is not None:
        return f"between {lo:g} and {hi:g}{u}"
    if lo is not None:
        return f"at least {lo:g}{u}"
    if hi is not None:
        return f"at most {hi:g}{u}"
    return "a finite number"


def number(
    lo: float | None = None,
    hi: float | None = None,
    *,
    integer: bool = False,
    unit: str = "",
    above: bool = False,
) -> Callable[[str], Any]:
    """An argparse ``type``: a finite number in ``[lo, hi]`` (``(lo, hi]`` with ``above``).

    ``integer`` accepts only whole numbers and returns an int.
    """

    def parse(text: str) -> float | int:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
        want = ("a whole number " if integer else "") + _bounds_text(lo, hi, unit, above)
        if not math.isfinite(value):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text}")
        if integer and value != int(value):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text}")
        too_low = lo is not None and (value <= lo if above else value < lo)
        if too_low or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"must be {want}, got {text}")
        return int(value) if integer else value

    parse.__name__ = "integer" if integer else "number"  # argparse names the type in errors
    return parse


def numbers(
    count: int, lo: float | None = None, hi: float | None = None, *, unit: str = ""
) -> Callable[[str], tuple[float, ...]]:
    """An argparse ``type``: ``count`` comma-separated finite numbers, each in ``[lo, hi]``."""
    one = number(lo, hi, unit=unit)

    def parse(text: str) -> tuple[float, ...]:
        parts = text.replace(" ", "").split(",")
        if len(parts) != count:
            raise argparse.ArgumentTypeError(f"needs {count} comma-separated numbers, got {text!r}")
        return tuple(float(one(p)) for p in parts)

    parse.__name__ = "numbers"
    return parse


def name_in(names: Iterable[str], what: str = "name") -> Callable[[str], str]:
    """An argparse ``type``: one of ``names`` (case-insensitive), else refused with the list."""
    known = list(names)
    by_lower = {n.lower(): n for n in known}

    def parse(text: str) -> str:
        found = by_lower.get(text.lower())
        if found is None:
            raise argparse.ArgumentTypeError(f"unknown {what} {text!r}; known: {', '.join(known)}")
        return found

    parse.__name__ = what
    return parse


def check_output_file(path: str | Path, suffixes: Sequence[str] = ()) -> Path:
    """``path`` if a file can be written there (its folder exists and is writable, it is not a
    folder, its suffix is one of ``suffixes`` when given); else ValueError saying why."""
    p = Path(path)
    if suffixes and p.suffix.lower() not in suffixes:
        raise ValueError(f"{p}: must end in {' or '.join(suffixes)}")
    if p.is_dir():
        raise ValueError(f"{p} is a folder, not a file")
    folder = p.parent if str(p.parent) else Path(".")
    if not folder.is_dir():
        raise ValueError(f"{p}: no folder {folder}")
    if not os.access(folder, os.W_OK) or (p.exists() and not os.access(p, os.W_OK)):
        raise ValueError(f"{p}: not writable")
    return p


def output_file(*suffixes: str) -> Callable[[str], Path]:
    """An argparse ``type``: a file path that can be written (see :func:`check_output_file`),
    checked while parsing, before any work."""

    def parse(text: str) -> Path:
        try:
            return check_output_file(text, suffixes)
        except ValueError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = "output file"
    return parse


def config_folder(text: str) -> str:
    """An argparse ``type``: a folder for the settings (``--config DIR``): an existing folder,
    or one that can be made (not a file)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file; --config takes a folder")
    parent = next((p for p in path.absolute().parents if p.exists()), None)
    if not path.exists() and (parent is None or not parent.is_dir()):
        raise argparse.ArgumentTypeError(f"cannot make a folder at {text}")
    return text


def progress(
    iterable: Iterable | None = None,
    *,
    total: int | None = None,
    desc: str = "",
    unit: str = "it",
    enabled: bool = True,
) -> Any:
    """A tqdm bar on stderr when stderr is a terminal (never into a redirected log or a pipe)."""
    from tqdm import tqdm

    show = enabled and sys.stderr.isatty()
    return tqdm(
        iterable, total=total, desc=desc, unit=unit, disable=not show, file=sys.stderr, leave=False
    )


def wrote(path: str | Path, *, json_output: bool = False) -> None:
    """Say that ``path`` was written: on stderr, so stdout stays the command's data (a table,
    one line per frame, a JSON document) whatever is written beside it."""
    print(f"wrote {path}", file=sys.stderr)
