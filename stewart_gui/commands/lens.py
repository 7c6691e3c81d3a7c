"""``stewart-gui lens``: calibrate a camera's lens from photos of a printed checkerboard."""

from __future__ import annotations

import argparse

from stewart_gui.commands._args import add_alias, add_command, number, output_file, wrote


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "lens",
        help="calibrate a camera's lens from checkerboard photos; write the lens file",
        description="Find a checkerboard in each image of a folder, calibrate the camera "
        "(OpenCV calibrateCamera, or the fisheye model when it fits clearly better) and write "
        "the lens file that 'stewart-gui track --lens' and the GUI use.",
        examples=[
            "stewart-gui lens shots/ --out webcam.lens.json",
            "stewart-gui lens shots/ --board 7x5 --square-mm 30 --model fisheye --out wide.json",
        ],
    )
    parser.add_argument("folder", metavar="FOLDER", help="a folder of checkerboard images")
    parser.add_argument(
        "--board",
        metavar="COLSxROWS",
        default="9x6",
        help="the board's inner corners (default 9x6)",
    )
    square = number(0.1, 1000.0, unit="mm")
    parser.add_argument(
        "--square-mm",
        dest="square",
        metavar="MM",
        type=square,
        default=25.0,
        help="square size (default 25 mm)",
    )
    add_alias(parser, "--square", "square", type=square)
    parser.add_argument(
        "--model", choices=("auto", "standard", "fisheye"), default="auto", help="lens model"
    )
    parser.add_argument(
        "--out", metavar="FILE", type=output_file(), required=True, help="the lens file to write"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    import cv2

    from stewart_gui.cli import CommandError
    from stewart_gui.core.vision.lens import calibrate_lens, find_board

    try:
        cols, rows = (int(v) for v in args.board.lower().split("x"))
    except ValueError:
        raise CommandError(f"--board must look like 9x6, got {args.board!r}") from None
    folder = Path(args.folder)
    if not folder.is_dir():
        raise CommandError(f"{folder} is not a folder")
    images = sorted(p for p in folder.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg"))
    views, size, skipped = [], None, []
    for path in images:
        gray = cv2.imread(str(path), cv2.IMREAD_GRAYSCALE)
        if gray is None:
            skipped.append(f"{path.name} (unreadable)")
            continue
        if size not in (None, (gray.shape[1], gray.shape[0])):
            skipped.append(f"{path.name} (another size)")
            continue
        size = (gray.shape[1], gray.shape[0])
        corners = find_board(gray, cols, rows)
        if corners is None:
            skipped.append(f"{path.name} (no board)")
            continue
        views.append(corners)
    try:
        result = calibrate_lens(views, cols, rows, args.square, size or (0, 0), model=args.model)
    except ValueError as exc:
        raise CommandError(f"lens: {exc}") from None
    result.lens.save(args.out)
    lens = result.lens
    print(
        f"{len(views)} views, {lens.model} model: reprojection error {lens.rms_px:.3f} px; "
        f"f {lens.focal_px:.1f} px, k1 {lens.distortion[0]:+.4f}"
    )
    wrote(args.out)
    for name in skipped:
        print(f"skipped {name}")
    return 0
