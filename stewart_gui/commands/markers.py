"""``stewart-gui markers``: write the printable sheet of ArUco corner markers."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "markers",
        help="write the printable sheet of four ArUco corner markers (PDF or PNG, true size)",
        description="Write an A4 sheet with the four ArUco markers (4x4_50, ids 0-3) that go "
        "inside the plate's top-left, top-right, bottom-right and bottom-left corners; "
        "'stewart-gui track --markers MM' and the GUI's marker mode find the plate from them.",
    )
    parser.add_argument("out", metavar="OUT", help="the sheet to write: a .pdf or a .png file")
    parser.add_argument(
        "--size", metavar="MM", type=float, default=30.0, help="marker side (default 30 mm)"
    )
    parser.add_argument(
        "--dpi", type=int, default=300, help="resolution of the sheet's image (default 300)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.cli import CommandError
    from stewart_gui.core.vision.markers import MarkerLayout, write_marker_sheet

    if not 72 <= args.dpi <= 1200:
        raise CommandError(f"--dpi must be within 72-1200, got {args.dpi}")
    try:
        layout = MarkerLayout(marker_mm=args.size)
        path = write_marker_sheet(args.out, layout, args.dpi)
    except (ValueError, OSError) as exc:
        raise CommandError(f"marker sheet: {exc}") from None
    print(f"wrote {path}: print it at 100% (no scaling); each marker is {args.size:g} mm")
    return 0
