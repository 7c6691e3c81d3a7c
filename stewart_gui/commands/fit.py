"""``stewart-gui fit``: fit the twin to a recorded run and write a rig profile."""

from __future__ import annotations

import argparse
from pathlib import Path


def register(subparsers: argparse._SubParsersAction) -> None:
    p = subparsers.add_parser(
        "fit",
        help="estimate latency, servo speed, rolling gain, level bias and noise from a run the "
        "loop recorded with the test tilts, and write a rig profile",
    )
    p.add_argument("recording", metavar="RUN.csv", help="a CSV the loop's recorder wrote")
    p.add_argument(
        "--out",
        metavar="TOML",
        help="write the rig profile here (default: RUN.rig.toml beside the recording)",
    )
    p.add_argument(
        "--servo-lag",
        type=float,
        default=20.0,
        metavar="MS",
        help="the servos' rated lag, assumed (default 20 ms; at camera rates it cannot be told "
        "from latency)",
    )
    p.add_argument(
        "--dead-band", type=float, default=0.2, metavar="DEG", help="servo dead band (0.2°)"
    )
    p.add_argument("--json", action="store_true", help="machine-readable output")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.commands._common import print_json, require_finite
    from stewart_gui.core import rigfit

    lag = require_finite(args.servo_lag, "--servo-lag")
    dead_band = require_finite(args.dead_band, "--dead-band")
    if not (0 <= lag <= 500 and 0 <= dead_band <= 5):
        raise ValueError("--servo-lag must be 0-500 ms and --dead-band 0-5°")
    path = Path(args.recording)
    rec = rigfit.read_recording(path)
    fit = rigfit.fit_recording(rec, servo_lag_ms=lag, dead_band_deg=dead_band)
    out = Path(args.out) if args.out else path.with_suffix(".rig.toml")
    profile = rigfit.profile_from_fit(fit, name=out.name.split(".")[0] or "fitted")
    out.write_text(profile.to_toml(), encoding="utf-8")
    if args.json:
        print_json({"fit": fit.to_dict(), "profile": str(out)})
        return 0
    print(f"fitted {path.name} ({len(rec.t_s)} rows):")
    print(f"  frame rate       {fit.fps:.1f} fps")
    print(f"  latency          {fit.latency_ms:.0f} ms (servo lag {fit.servo_lag_ms:g} ms assumed)")
    print(f"  servo speed      {fit.servo_speed_s_per_60deg:.3f} s/60°")
    print(f"  rolling gain     {fit.rolling_gain_mm_s2:.0f} mm/s² per unit sin(tilt)")
    print(f"  level bias       roll {fit.level_roll_deg:+.2f}°, pitch {fit.level_pitch_deg:+.2f}°")
    print(f"  noise            {fit.noise_mm:.2f} mm (misfit {fit.residual_mm:.2f} mm RMS)")
    print(f"wrote {out} (use it with --rig {out})")
    return 0
