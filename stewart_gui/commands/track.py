"""``stewart-gui track``: find the plate and ball in every frame of a recording."""

from __future__ import annotations

import argparse
import math
import sys

from stewart_gui.commands._args import add_alias, add_command, number, output_file, wrote
from stewart_gui.commands._common import parse_numbers


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "track",
        help="print the ball (px and mm) and plate corners in each frame of a video or folder",
        description="Run the vision pipeline over a recorded run and print, for each frame, the "
        "ball position in pixels and in plate millimetres (+x right, +y up, origin at the plate "
        "centre), or none, and the plate's corners. Without a plate found the ball is still "
        "given in pixels; draw the outline (--plate-corners) or use --markers-mm.",
        examples=[
            "stewart-gui track run.mp4 --click 320,240 --csv out.csv",
            "stewart-gui track frames/ --hsv 5,120,120,20,255,255 --json",
        ],
    )
    parser.add_argument(
        "source",
        metavar="VIDEO_OR_FOLDER",
        help="a video file or a folder of images (a camera index or URL also works)",
    )
    parser.add_argument(
        "--click",
        metavar="X,Y",
        action="append",
        default=[],
        help="learn the ball's colour from this pixel of the first frame "
        "(repeat to add more samples)",
    )
    parser.add_argument(
        "--hsv",
        metavar="h1,s1,v1,h2,s2,v2",
        help="the ball's HSV range (OpenCV: hue 0-179; h1 > h2 wraps through "
        "red; 0 and 179 ignore hue for a white ball)",
    )
    parser.add_argument(
        "--plate-size",
        metavar="WxH",
        default="300x300",
        help="the plate's size in mm (default 300x300; a round plate: DxD)",
    )
    parser.add_argument("--round", action="store_true", help="the plate is round")
    parser.add_argument(
        "--plate",
        choices=("auto", "dark", "light"),
        default="auto",
        help="the plate is darker or lighter than its table (default: either)",
    )
    marker_mm = number(1.0, 1000.0, unit="mm")
    parser.add_argument(
        "--markers-mm",
        dest="markers",
        metavar="MM",
        type=marker_mm,
        nargs="?",
        const=30.0,
        help="find the plate from ArUco corner markers of this size (default 30 mm; "
        "print them with 'stewart-gui markers')",
    )
    add_alias(parser, "--markers", "markers", type=marker_mm, nargs="?", const=30.0)
    inset_mm = number(0.0, 1000.0, unit="mm")
    parser.add_argument(
        "--marker-inset-mm",
        dest="marker_inset",
        metavar="MM",
        type=inset_mm,
        default=0.0,
        help="how far in from the plate's corners the markers' outer corners are (default 0)",
    )
    add_alias(parser, "--marker-inset", "marker_inset", type=inset_mm)
    parser.add_argument(
        "--lens", metavar="FILE", help="a lens file (from 'stewart-gui lens') to correct with"
    )
    parser.add_argument(
        "--rotation",
        type=int,
        choices=(0, 90, 180, 270),
        default=0,
        help="how the camera is turned relative to the platform, degrees (default 0)",
    )
    parser.add_argument(
        "--mirror", action="store_true", help="the camera's image is mirrored (x flipped)"
    )
    parser.add_argument(
        "--plate-corners",
        metavar="x1,y1,...,x4,y4",
        help="a fixed plate outline in pixels instead of detecting it",
    )
    diameter = number(1.0, 1000.0, unit="mm")
    parser.add_argument(
        "--ball-diameter-mm",
        dest="ball_diameter",
        metavar="MM",
        type=diameter,
        default=40.0,
        help="the ball's diameter (default 40)",
    )
    add_alias(parser, "--ball-diameter", "ball_diameter", type=diameter)
    parser.add_argument(
        "--focal-px",
        metavar="F",
        type=number(1.0, 1e6, unit="px"),
        help="the camera's focal length in pixels, to correct the ball's parallax",
    )
    parser.add_argument(
        "--fps",
        type=number(0.1, 10000.0, unit="fps"),
        default=30.0,
        help="frame rate of an image folder (default 30)",
    )
    parser.add_argument(
        "--csv", metavar="OUT", type=output_file(), help="also write one CSV row per frame to OUT"
    )
    parser.add_argument("--json", action="store_true", help="print JSON instead of text")
    parser.set_defaults(func=run)


def _plate_size(text: str) -> tuple[float, float]:
    from stewart_gui.cli import CommandError

    parts = text.lower().split("x")
    try:
        w, h = (float(p) for p in parts)
    except ValueError:
        raise CommandError(f"--plate-size must look like 300x300 (mm), got {text!r}") from None
    if not all(math.isfinite(v) and v > 0 for v in (w, h)):
        raise CommandError(f"--plate-size must be positive and finite, got {text!r}")
    return w, h


PLATE_NOT_FOUND = "plate not found: draw its outline or use markers"

CSV_COLUMNS = [
    "index",
    "timestamp_s",
    "status",
    "ball_x_px",
    "ball_y_px",
    "ball_x_mm",
    "ball_y_mm",
    "ball_radius_px",
    "confidence",
    *(f"corner{i}_{axis}_px" for i in range(4) for axis in "xy"),
]


def _record(frame, det) -> dict:
    return {"index": frame.index, "timestamp_s": round(frame.timestamp_s, 6), **det.to_dict()}


def _csv_row(rec: dict) -> list:
    ball_px = rec["ball_px"] or ["", ""]
    ball_mm = rec["ball_mm"] or ["", ""]
    corners = rec["plate_corners_px"] or [["", ""]] * 4
    radius = "" if rec["ball_radius_px"] is None else rec["ball_radius_px"]
    return [
        rec["index"],
        rec["timestamp_s"],
        rec["status"],
        *ball_px,
        *ball_mm,
        radius,
        rec["confidence"],
        *(v for c in corners for v in c),
    ]


def _text_line(rec: dict) -> str:
    line = f"frame {rec['index']:5d}  t={rec['timestamp_s']:8.3f}s  "
    if rec["ball_px"] is None:
        line += f"ball none ({rec['status']})"
    elif rec["ball_mm"] is None:
        u, v = rec["ball_px"]
        line += f"ball px ({u:7.2f}, {v:7.2f})  mm none ({PLATE_NOT_FOUND})"
    else:
        (u, v), (x, y) = rec["ball_px"], rec["ball_mm"]
        line += (
            f"ball px ({u:7.2f}, {v:7.2f})  mm ({x:+7.2f}, {y:+7.2f})  conf {rec['confidence']:.2f}"
        )
    if rec["plate_corners_px"] is not None:
        line += "  plate " + " ".join(f"({x:.1f},{y:.1f})" for x, y in rec["plate_corners_px"])
    return line


def run(args: argparse.Namespace) -> int:
    import csv
    import json

    from stewart_gui.cli import CommandError
    from stewart_gui.core.sources import ImageFolderSource, SourceError, open_source
    from stewart_gui.core.vision import HsvRange, VisionConfig, VisionPipeline
    from stewart_gui.core.vision.hsv import hsv_range_from_click
    from stewart_gui.core.vision.lens import LensModel

    width, height = _plate_size(args.plate_size)
    ball = HsvRange.from_six(parse_numbers(args.hsv, 6, "--hsv")) if args.hsv else None
    corners = None
    if args.plate_corners:
        c = parse_numbers(args.plate_corners, 8, "--plate-corners")
        corners = tuple(zip(c[0::2], c[1::2]))
    clicks = [parse_numbers(c, 2, "--click") for c in args.click]
    if not (math.isfinite(args.fps) and args.fps > 0):
        raise CommandError(f"--fps must be positive and finite, got {args.fps}")
    lens = None
    if args.lens:
        try:
            lens = LensModel.load(args.lens)
        except ValueError as exc:
            raise CommandError(str(exc)) from None
    if args.markers is not None:
        from stewart_gui.core.vision.markers import MarkerLayout

        try:
            MarkerLayout(
                width,
                height,
                "round" if args.round else "rectangle",
                args.markers,
                args.marker_inset,
            )
        except ValueError as exc:
            raise CommandError(f"--markers {args.markers:g}: {exc}") from None
    try:
        source = open_source(args.source)
        if isinstance(source, ImageFolderSource):
            source.fps = args.fps
        source.open()
    except SourceError as exc:
        raise CommandError(str(exc)) from None

    out_csv = None
    records = []
    try:
        frame = _next_frame(source)
        if frame is None:
            raise CommandError(f"{source.name} has no frames")
        for x, y in clicks:
            ball = hsv_range_from_click(frame.image_bgr, x, y, previous=ball)
        if clicks:
            six = ",".join(str(v) for v in ball.six())
            print(f"ball colour learned: --hsv {six}", file=sys.stderr)
        try:
            config = VisionConfig(
                ball=ball or HsvRange(),
                ball_diameter_mm=args.ball_diameter,
                plate_width_mm=width,
                plate_height_mm=height,
                plate_shape="round" if args.round else "rectangle",
                plate_corners_px=corners,
                camera_focal_px=args.focal_px,
                plate_polarity=args.plate,
                markers=args.markers is not None,
                marker_mm=args.markers or 30.0,
                marker_inset_mm=args.marker_inset,
                camera_rotation_deg=args.rotation,
                camera_mirrored=args.mirror,
                lens=lens,
            )
        except ValueError as exc:
            raise CommandError(str(exc)) from None
        pipeline = VisionPipeline(config)
        if args.csv:
            out_csv = open(args.csv, "w", newline="", encoding="utf-8")  # noqa: SIM115
            writer = csv.writer(out_csv)
            writer.writerow(CSV_COLUMNS)
        while frame is not None:
            rec = _record(frame, pipeline.process(frame.image_bgr))
            if out_csv:
                writer.writerow(_csv_row(rec))
            if args.json:
                records.append(rec)
            else:
                print(_text_line(rec))
            frame = _next_frame(source)
    except SourceError as exc:
        raise CommandError(str(exc)) from None
    finally:
        source.close()
        if out_csv:
            out_csv.close()
    if args.json:
        json.dump(
            {"source": str(args.source), "config": config.to_dict(), "frames": records},
            sys.stdout,
            indent=1,
        )
        print()
    if args.csv:
        wrote(args.csv, json_output=args.json)
    return 0


def _next_frame(source):
    """The next frame; None at the end of a recording (a camera runs until Ctrl-C)."""
    import time

    while (frame := source.read()) is None:
        if getattr(source, "ended", False):
            return None
        time.sleep(0.002)
    return frame
