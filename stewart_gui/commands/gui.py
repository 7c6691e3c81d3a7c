"""``stewart-gui gui``: the desktop application (also what runs with no subcommand)."""

from __future__ import annotations

import argparse
import sys

from stewart_gui.commands._args import add_command, config_folder


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "gui",
        help="start the desktop application",
        description="The desktop application (also what starts with no subcommand): camera, "
        "colour calibration, controller editor, plots, platform, hardware and simulator panes. "
        "--config DIR keeps the settings in DIR instead of the platform's settings folder.",
        examples=["stewart-gui", "stewart-gui gui --config ./my-rig-settings"],
    )
    parser.add_argument(
        "--config",
        metavar="DIR",
        type=config_folder,
        help="settings folder (default: the platform's)",
    )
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
