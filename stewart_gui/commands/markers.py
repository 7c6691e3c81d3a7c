"""``stewart-gui markers``: write the printable sheet of ArUco corner markers."""

from __future__ import annotations

import argparse

from stewart_gui.commands._args import add_alias, add_command, number, output_file, wrote


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "markers",
        help="write the printable sheet of four ArUco corner markers (PDF or PNG, true size)",
        description="Write an A4 sheet with the four ArUco markers (4x4_50, ids 0-3) that go "
        "inside the plate's top-left, top-right, bottom-right and bottom-left corners; "
        "'stewart-gui track --markers-mm MM' and the GUI's marker mode find the plate from them.",
        examples=[
            "stewart-gui markers sheet.pdf",
            "stewart-gui markers sheet.png --size-mm 40 --dpi 600",
        ],
    )
    parser.add_argument(
        "out",
        metavar="OUT",
        type=output_file(".pdf", ".png"),
        help="the sheet to write: a .pdf or a .png file",
    )
    size = number(5.0, 200.0, unit="mm")
    parser.add_argument(
        "--size-mm",
        dest="size",
        metavar="MM",
        type=size,
        default=30.0,
        help="marker side (default 30 mm)",
    )
    add_alias(parser, "--size", "size", type=size)
    parser.add_argument(
        "--dpi",
        type=number(72, 1200, integer=True),
        default=300,
        help="resolution of the sheet's image, 72..1200 (default 300)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.cli import CommandError
    from stewart_gui.core.vision.markers import MarkerLayout, write_marker_sheet

    try:
        layout = MarkerLayout(marker_mm=args.size)
        path = write_marker_sheet(args.out, layout, args.dpi)
    except (ValueError, OSError) as exc:
        raise CommandError(f"marker sheet: {exc}") from None
    wrote(path)
    print(f"print it at 100% (no scaling); each marker is {args.size:g} mm")
    return 0
