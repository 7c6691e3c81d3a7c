"""``stewart-gui fit``: fit the twin to a recorded run and write a rig profile."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from stewart_gui.commands._args import (
    add_alias,
    add_command,
    config_folder,
    number,
    output_file,
    wrote,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    p = add_command(
        subparsers,
        "fit",
        help="estimate latency, servo speed and play, rolling gain, level bias and noise from a "
        "run the loop recorded with the test tilts, and write a rig profile",
        description="Reads a run the loop's recorder wrote on hardware (best with the few "
        "seconds of small test tilts the app can run for it), fits the twin's latency, servo "
        "speed and play, rolling gain, level bias and noise to it, and writes a rig profile that "
        "`experiment --rig` and `tune --rig` take.",
        examples=[
            "stewart-gui fit run.csv",
            "stewart-gui fit run.csv --out my-rig.toml --servo-lag-ms 15 --json",
            "stewart-gui fit run.csv --apply      # the app's hardware rig takes the latency",
        ],
    )
    p.add_argument("recording", metavar="RUN.csv", help="a CSV the loop's recorder wrote")
    p.add_argument(
        "--out",
        metavar="TOML",
        type=output_file(".toml"),
        help="write the rig profile here (default: RUN.rig.toml beside the recording)",
    )
    lag = number(0.0, 500.0, unit="ms")
    p.add_argument(
        "--servo-lag-ms",
        dest="servo_lag",
        type=lag,
        default=20.0,
        metavar="MS",
        help="the servos' rated lag, assumed (default 20 ms; at camera rates it cannot be told "
        "from latency)",
    )
    add_alias(p, "--servo-lag", "servo_lag", type=lag)
    dead_band = number(0.0, 5.0, unit="°")
    p.add_argument(
        "--dead-band-deg",
        dest="dead_band",
        type=dead_band,
        default=0.2,
        metavar="DEG",
        help="servo dead band (default 0.2°)",
    )
    add_alias(p, "--dead-band", "dead_band", type=dead_band)
    p.add_argument(
        "--backlash-deg",
        dest="backlash",
        type=number(0.0, 5.0, unit="°"),
        metavar="DEG",
        help="the servos' gear play, if known (default: fitted, 0 to 2°; unfitted, at each "
        "reversal it reads as more latency)",
    )
    p.add_argument(
        "--load-slowdown",
        type=number(0.0, 0.9),
        metavar="FRACTION",
        help="the servos' speed lost lifting the plate, assumed (default: fitted, 0 to 0.5)",
    )
    p.add_argument(
        "--apply",
        action="store_true",
        help="also keep the fitted camera latency in the app's settings, so the hardware rig's "
        "latency compensation uses it",
    )
    p.add_argument(
        "--config",
        metavar="DIR",
        type=config_folder,
        help="with --apply: the settings folder (default: the platform's)",
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.commands._common import print_json
    from stewart_gui.core import rigfit

    lag, dead_band = args.servo_lag, args.dead_band
    path = Path(args.recording)
    rec = rigfit.read_recording(path)
    fit = rigfit.fit_recording(
        rec,
        servo_lag_ms=lag,
        dead_band_deg=dead_band,
        backlash_deg=args.backlash,
        load_slowdown=args.load_slowdown,
    )
    out = Path(args.out) if args.out else path.with_suffix(".rig.toml")
    profile = rigfit.profile_from_fit(fit, name=out.name.split(".")[0] or "fitted")
    out.write_text(profile.to_toml(), encoding="utf-8")
    wrote(out, json_output=args.json)
    applied = _apply(fit, args.config) if args.apply else None
    if args.json:
        print_json({"fit": fit.to_dict(), "profile": str(out), "settings": applied})
        return 0
    print(f"fitted {path.name} ({len(rec.t_s)} rows):")
    print(f"  frame rate       {fit.fps:.1f} fps")
    print(f"  latency          {fit.latency_ms:.0f} ms (servo lag {fit.servo_lag_ms:g} ms assumed)")
    print(
        f"  servo speed      {fit.servo_speed_s_per_60deg:.3f} s/60° "
        f"({fit.load_slowdown:.0%} of it lost lifting)"
    )
    print(f"  servo play       {fit.servo_backlash_deg:.2f}°")
    print(f"  rolling gain     {fit.rolling_gain_mm_s2:.0f} mm/s² per unit sin(tilt)")
    print(f"  level bias       roll {fit.level_roll_deg:+.2f}°, pitch {fit.level_pitch_deg:+.2f}°")
    print(f"  noise            {fit.noise_mm:.2f} mm (misfit {fit.residual_mm:.2f} mm RMS)")
    print(f"use it with --rig {out}")
    if applied:
        print(
            f"camera latency {fit.latency_ms:.0f} ms kept in {applied} (the hardware rig uses it)"
        )
    return 0


def _apply(fit, config: str | None) -> str:
    """Keep the fitted latency in the app's settings; returns the settings file."""
    from stewart_gui.settings import SETTINGS_FILE, config_dir, load_settings, save_settings

    folder = config_dir(config)
    folder.mkdir(parents=True, exist_ok=True)
    settings, problem = load_settings(folder)
    if problem:
        print(f"stewart-gui fit: {problem}", file=sys.stderr)
    settings.camera.latency_ms = round(min(1000.0, fit.latency_ms), 1)
    save_settings(folder, settings)
    return str(folder / SETTINGS_FILE)
