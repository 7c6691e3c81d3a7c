"""``stewart-gui experiment``: the seed's protocol on the simulator, with metrics and plots."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from stewart_gui.commands._args import add_alias, add_command, number, output_file, progress, wrote
from stewart_gui.commands._common import parse_numbers

#: Longest simulated run: an hour (a run's telemetry is kept in memory).
MAX_DURATION_S = 3600.0

PAPER_CONTROLLERS = ("fuzzy1", "fuzzy2", "fuzzy3", "fuzzy-pd", "pid")


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "experiment",
        help="run a controller on the simulator from the corners (or --paper)",
        description="Runs a controller on the simulated rig (virtual camera and the real vision "
        "by default) from the plate's four corners, or from one point, or along a trajectory, "
        "and prints settling time, band, overshoot and tracking error per run; --paper runs the "
        "seed paper's five controllers beside its figures.",
        examples=[
            "stewart-gui experiment --paper",
            "stewart-gui experiment --controller tuned-pd --trajectory eight --size-mm 80 "
            "--period-s 8",
            "stewart-gui experiment --controller pid --duration-s 10 --json --plot runs.png",
        ],
    )
    p.add_argument(
        "--controller",
        default="fuzzy-pd",
        metavar="NAME_OR_FILE",
        help="preset name, rule-set JSON, .fis file or 'pid' (default: fuzzy-pd)",
    )
    p.add_argument(
        "--paper",
        action="store_true",
        help="Fuzzy 1, 2, 3, Fuzzy PD and PID from all four corners, beside the paper",
    )
    p.add_argument(
        "--start",
        default="corners",
        metavar="corners|X,Y",
        help="the four corners (default) or one point in mm",
    )
    duration = number(0.1, MAX_DURATION_S, unit="s")
    p.add_argument(
        "--duration-s",
        dest="duration",
        type=duration,
        default=None,
        metavar="S",
        help=f"seconds of simulated time per run, up to {MAX_DURATION_S:g} "
        "(default 30; 60 with --paper)",
    )
    add_alias(p, "--duration", "duration", type=duration)
    p.add_argument(
        "--seed",
        type=number(0, 2**32 - 1, integer=True),
        default=0,
        help="seed of the simulated noise (default 0)",
    )
    p.add_argument(
        "--camera",
        choices=("ideal", "virtual"),
        default="virtual",
        help="virtual camera + real vision (default) or the true position",
    )
    p.add_argument(
        "--fps",
        type=number(1.0, 1000.0, unit="fps"),
        default=60.0,
        help="virtual camera frame rate, 1..1000 (default 60)",
    )
    latency = number(0, 100, integer=True, unit="frames")
    p.add_argument(
        "--latency-frames",
        dest="latency",
        type=latency,
        default=1,
        metavar="N",
        help="camera latency in frames, 0..100 (default 1)",
    )
    add_alias(p, "--latency", "latency", type=latency)
    speed = number(0.01, 10.0, unit="s/60°")
    p.add_argument(
        "--servo-speed-s-per-60deg",
        dest="servo_speed",
        type=speed,
        default=0.17,
        metavar="S_PER_60DEG",
        help="servo speed rating, seconds per 60° (default 0.17)",
    )
    add_alias(p, "--servo-speed", "servo_speed", type=speed)
    p.add_argument(
        "--rig",
        metavar="NAME_OR_FILE",
        help="rig profile: a shipped name (--list-rigs) or a .toml file such as `stewart-gui "
        "fit` writes; it replaces --camera, --fps, --latency and --servo-speed",
    )
    p.add_argument("--list-rigs", action="store_true", help="list the shipped rig profiles")
    p.add_argument(
        "--estimator",
        default="lowpass",
        choices=("raw", "lowpass", "kalman"),
        help="position/velocity estimator (default lowpass; raw is the paper's)",
    )
    band = number(0.1, 1000.0, unit="mm")
    p.add_argument(
        "--band-mm",
        dest="band",
        type=band,
        default=10.0,
        metavar="MM",
        help="settling band (default 10)",
    )
    add_alias(p, "--band", "band", type=band)
    p.add_argument(
        "--push", metavar="T,DVX,DVY", help="at T s add (DVX, DVY) mm/s to the ball's velocity"
    )
    p.add_argument(
        "--trajectory",
        choices=("circle", "eight", "square"),
        help="track this path instead of holding the centre: a circle of radius "
        "--size-mm, a figure eight or a square reaching --size-mm either side",
    )
    size = number(1.0, 1000.0, unit="mm")
    p.add_argument(
        "--size-mm",
        dest="size",
        type=size,
        default=80.0,
        metavar="MM",
        help="how far the trajectory reaches from the centre (default 80)",
    )
    add_alias(p, "--size", "size", type=size)
    period = number(0.1, MAX_DURATION_S, unit="s")
    p.add_argument(
        "--period-s",
        dest="period",
        type=period,
        default=8.0,
        metavar="S",
        help="seconds once round the trajectory (default 8)",
    )
    add_alias(p, "--period", "period", type=period)
    p.add_argument(
        "--circle",
        metavar="R,PERIOD",
        help="short for --trajectory circle --size-mm R --period-s PERIOD",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.add_argument(
        "--csv",
        metavar="OUT",
        type=output_file(".csv"),
        help="write the traces (one row per tick) here",
    )
    p.add_argument(
        "--plot",
        metavar="PNG",
        type=output_file(".png", ".svg", ".pdf"),
        help="save trajectory and error plots here (one file per controller with --paper)",
    )
    p.add_argument(
        "--video",
        metavar="AVI_OR_MP4",
        type=output_file(".avi", ".mp4"),
        help="save the first run's camera frames (virtual camera) as a video",
    )
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.core import experiment as ex
    from stewart_gui.core.loop import Recorder

    if args.list_rigs:
        from stewart_gui.core.sim.profiles import load_rig_profile, rig_profile_names

        for name in rig_profile_names():
            p = load_rig_profile(name)
            print(f"{name:<14} {p.label}: {p.description}")
        return 0
    rig = None
    if args.rig:
        from stewart_gui.core.sim.profiles import load_rig_profile

        rig = load_rig_profile(args.rig)
    duration = args.duration if args.duration is not None else (60.0 if args.paper else 30.0)
    config = ex.ExperimentConfig(
        rig=rig,
        duration_s=duration,
        seed=args.seed,
        camera=args.camera,
        band_mm=args.band,
        estimator=args.estimator,
        fps=args.fps,
        latency_frames=args.latency,
        servo_speed_s_per_60deg=args.servo_speed,
    )
    starts = (
        ex.corner_starts()
        if args.start == "corners"
        else [ex.check_start(parse_numbers(args.start, 2, "--start"), config)]
    )
    push = (
        ex.check_push(ex.Push(*parse_numbers(args.push, 3, "--push")), config)
        if args.push
        else None
    )
    trajectory = _trajectory(args, config)
    if trajectory is not None and args.start == "corners":
        starts = [trajectory.position(0.0)]
    names = PAPER_CONTROLLERS if args.paper else (args.controller,)
    factories = {name: ex.controller_factory(name) for name in names}

    if args.video:
        if config.profile().sensor != "camera":
            raise ValueError("--video needs the virtual camera (--camera virtual)")
        _check_video(Path(args.video), config.profile().fps)
    jobs = [(name, start) for name in names for start in starts]
    results: dict[str, list] = {name: [] for name in names}
    bar = progress(jobs, desc="runs", unit="run", enabled=not args.json and len(jobs) > 1)
    for i, (name, start) in enumerate(bar):
        bar.set_postfix_str(f"{name} from {start[0]:.0f},{start[1]:.0f}")
        recorder = (
            Recorder(None, video_path=args.video, fps=config.profile().fps)
            if args.video and i == 0
            else None
        )
        try:
            results[name].append(
                ex.run_experiment(
                    factories[name],
                    start,
                    config,
                    push=push,
                    trajectory=trajectory,
                    recorder=recorder,
                )
            )
        finally:
            if recorder is not None:
                recorder.close()

    written = []
    if args.csv:
        _write_csv(Path(args.csv), results)
        written.append(args.csv)
    if args.plot:
        for name, runs in results.items():
            path = Path(args.plot)
            if len(results) > 1:
                path = path.with_name(f"{path.stem}-{name}{path.suffix}")
            ex.save_plots(runs, path, title=f"{name}, {args.camera} camera, seed {args.seed}")
            written.append(path)
    if args.video and Path(args.video).is_file():
        written.append(args.video)

    if args.json:
        out = {
            "config": {**vars(config), "rig": config.profile().to_dict()},
            "controllers": {
                name: {
                    "summary": ex.summarise(runs),
                    "runs": [r.to_dict() for r in runs],
                    "paper": ex.PAPER_RESULTS.get(name),
                }
                for name, runs in results.items()
            },
        }
        from stewart_gui.commands._common import print_json

        print_json(out)
    else:
        _print_table(results, config, ex, tracking=trajectory is not None)
    for path in written:
        wrote(path, json_output=args.json)
    errors = {r.recorder_error for runs in results.values() for r in runs if r.recorder_error}
    for error in sorted(errors):
        print(f"stewart-gui experiment: --video: {error}", file=sys.stderr)
    return 1 if errors else 0


def _trajectory(args, config):
    """The set point to track from --trajectory or --circle, or None (hold the centre)."""
    from stewart_gui.core import experiment as ex

    if args.circle and args.trajectory:
        raise ValueError("give --trajectory or --circle, not both")
    if args.circle:
        return ex.trajectory("circle", *parse_numbers(args.circle, 2, "--circle"), config)
    if args.trajectory:
        return ex.trajectory(args.trajectory, args.size, args.period, config)
    return None


#: Video containers the loop's Recorder writes, and the codec it picks for each.
VIDEO_CODECS = {".avi": "MJPG", ".mp4": "mp4v"}


def _check_video(path: Path, fps: float) -> None:
    """Refuse now a video the recorder could not write (it would only fail during the run)."""
    import cv2

    from stewart_gui.cli import CommandError

    code = VIDEO_CODECS.get(path.suffix.lower())
    if code is None:
        raise CommandError(f"--video must end in {' or '.join(VIDEO_CODECS)}, got {path.name!r}")
    if not path.parent.is_dir():
        raise CommandError(f"--video: no folder {path.parent}")
    log = cv2.utils.logging
    level = log.getLogLevel()
    log.setLogLevel(log.LOG_LEVEL_SILENT)  # OpenCV's own warnings would bury our one line
    try:
        writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*code), fps, (64, 48))
        opened = writer.isOpened()
        writer.release()
    finally:
        log.setLogLevel(level)
    if not opened:
        raise CommandError(f"--video: cannot write {path} ({code})")
    path.unlink(missing_ok=True)  # the recorder writes it afresh


def _fmt(v, unit="", none="never") -> str:
    return none if v is None else f"{v:.1f}{unit}"


def _print_table(results, config, ex, *, tracking: bool) -> None:
    rig = config.profile()
    camera = (
        "true position"
        if rig.sensor == "true"
        else f"camera {rig.fps:g} fps, {rig.latency_s * 1000:.0f} ms latency"
    )
    print(
        f"rig {rig.name} ({camera}, servos {rig.servo_speed_s_per_60deg:g} s/60°), "
        f"{config.duration_s:g} s per run, seed {config.seed}, band {config.band_mm:g} mm"
    )
    print(
        f"{'controller':<12} {'start':>12} {'settled':>9} {'band pk':>9} {'band rms':>9} "
        f"{'overshoot':>9} {'to centre':>9} {'track rms':>9}  outcome"
    )
    for name, runs in results.items():
        for r in runs:
            m = r.metrics
            if tracking:  # no fixed point to settle on, overshoot or reach: a dash
                settled = overshoot = to_centre = "–"
                outcome = "ball lost" if m.ball_lost else (r.reason or "tracked")
            else:
                settled = _fmt(m.settling_time_s, " s")
                overshoot = f"{m.overshoot_pct:.0f}%"
                to_centre = _fmt(m.time_to_centre_s, " s")
                outcome = "ball lost" if m.ball_lost else ("settled" if m.settled else r.reason)
            print(
                f"{name:<12} {r.start_mm[0]:>5.0f},{r.start_mm[1]:>5.0f} "
                f"{settled:>9} {m.band_peak_mm:>7.1f}mm {m.band_rms_mm:>7.1f}mm "
                f"{overshoot:>9} {to_centre:>9} {_fmt(m.tracking_rms_mm, 'mm', '-'):>9}  "
                f"{outcome}"
            )
        if not tracking and (len(results) > 1 or len(runs) > 1):  # the paper's is centring
            s = ex.summarise(runs)
            print(
                f"{'':<12} {'summary':>12} {s['settled']}/{s['runs']} settled, worst band "
                f"{s['band_peak_mm_max']:.1f} mm; paper: {ex.PAPER_RESULTS.get(name, '-')}"
            )


def _write_csv(path: Path, results) -> None:
    import csv

    with path.open("w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(
            [
                "controller",
                "start_x_mm",
                "start_y_mm",
                "t_s",
                "x_mm",
                "y_mm",
                "setpoint_x_mm",
                "setpoint_y_mm",
            ]
        )
        for name, runs in results.items():
            for r in runs:
                tr = r.trace
                for i in range(len(tr["t_s"])):
                    w.writerow(
                        [
                            name,
                            r.start_mm[0],
                            r.start_mm[1],
                            *(
                                f"{tr[k][i]:.6g}"
                                for k in ("t_s", "x_mm", "y_mm", "setpoint_x_mm", "setpoint_y_mm")
                            ),
                        ]
                    )
