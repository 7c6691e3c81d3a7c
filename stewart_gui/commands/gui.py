"""``stewart-gui gui``: the desktop application (also what runs with no subcommand)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from stewart_gui.commands._args import add_command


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
        type=_config_dir,
        help="settings folder (default: the platform's)",
    )
    parser.set_defaults(func=run)


def _config_dir(text: str) -> str:
    """A folder for the settings: an existing folder, or one that can be made (not a file)."""
    path = Path(text)
    if path.exists() and not path.is_dir():
        raise argparse.ArgumentTypeError(f"{text} is a file; --config takes a folder")
    parent = next((p for p in path.absolute().parents if p.exists()), None)
    if not path.exists() and (parent is None or not parent.is_dir()):
        raise argparse.ArgumentTypeError(f"cannot make a folder at {text}")
    return text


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
