"""``stewart-gui gui``: the desktop application (also what runs with no subcommand)."""

from __future__ import annotations

import argparse
import sys


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("gui", help="start the desktop application")
    parser.add_argument("--config", metavar="DIR", help="settings folder (default: the platform's)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    try:
        import PySide6  # noqa: F401  (a missing Qt binding is explained; other errors are not)
    except ImportError:
        print(
            "stewart-gui: PySide6 is missing; install it (pip install PySide6-Essentials) "
            "to use the desktop application.",
            file=sys.stderr,
        )
        return 1
    from stewart_gui.app import run_app

    return run_app(args)
