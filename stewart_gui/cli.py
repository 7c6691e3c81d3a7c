"""``stewart-gui`` and its subcommands.

Each subcommand lives in its own module under :mod:`stewart_gui.commands` and exposes
``register(subparsers)``, which adds a parser whose ``func`` default handles the parsed
arguments and returns the exit status. Modules are discovered, so adding a command never
touches this file. Heavy imports (Qt, OpenCV, scikit-fuzzy) happen inside the handlers.
"""

from __future__ import annotations

import argparse
import importlib
import os
import pkgutil
import sys
from collections.abc import Sequence

from stewart_gui import __version__, commands


class CommandError(Exception):
    """Bad input to a subcommand: printed as one line, exit status 2."""


class _Parser(argparse.ArgumentParser):
    """Bad arguments are one line (what is wrong and where to look), exit status 2."""

    def error(self, message: str):  # type: ignore[override]
        self.exit(2, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="stewart-gui",
        description="See, tune, drive and simulate a ball-balancing Stewart platform. "
        "With no subcommand, the desktop application starts.",
    )
    parser.add_argument("--version", action="version", version=f"stewart-gui {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):  # shared helpers, not commands
            continue
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        module.register(subparsers)
    for action in subparsers._choices_actions:  # a description at least as good as the help
        sub = subparsers.choices[action.dest]
        if not sub.description:
            sub.description = action.help
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    # No subcommand (or only the GUI's options, e.g. --config DIR): the desktop application.
    if not argv or (argv[0].startswith("-") and argv[0] not in ("-h", "--help", "--version")):
        argv = ["gui", *argv]
    args = parser.parse_args(argv)
    name = f"stewart-gui {args.command}"
    try:
        status = int(args.func(args) or 0)
        sys.stdout.flush()  # a closed pipe shows here, inside the handling, not at exit
        return status
    except CommandError as exc:
        _say(f"{name}: {exc}")
        return 2
    except BrokenPipeError:
        # The reader went away (`stewart-gui track ... | head -2`): stop quietly. Point stdout
        # at devnull so the interpreter's final flush does not complain either.
        _silence_stdout()
        return 0
    except (OSError, ValueError) as exc:
        # Bad files and bad values are the user's to fix: one line, no traceback.
        _say(f"{name}: {exc}")
        return 2
    except KeyboardInterrupt:
        _say(f"{name}: interrupted")
        return 130
    except Exception as exc:  # a bug of ours: still one line, the traceback on request
        if os.environ.get("STEWART_GUI_TRACEBACK"):
            raise
        _say(
            f"{name}: internal error: {type(exc).__name__}: {exc} "
            "(set STEWART_GUI_TRACEBACK=1 to see where; please report it)"
        )
        return 70


def _say(text: str) -> None:
    try:
        print(text, file=sys.stderr)
    except (BrokenPipeError, ValueError):
        pass


def _silence_stdout() -> None:
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
