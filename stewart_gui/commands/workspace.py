"""``stewart-gui workspace``: the largest tilt the platform reaches."""

from __future__ import annotations

import argparse

from stewart_gui.commands._common import (
    add_geometry_option,
    load_geometry,
    print_json,
    require_finite,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser("workspace", help="largest reachable roll and pitch")
    parser.add_argument("--z", type=float, default=0.0, help="height above home, mm (default 0)")
    parser.add_argument(
        "--directions",
        type=int,
        default=12,
        help="also list the limit in this many tilt directions (default 12)",
    )
    add_geometry_option(parser)
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from stewart_gui.cli import CommandError
    from stewart_gui.core.geometry import Pose
    from stewart_gui.core.kinematics import inverse_kinematics, max_tilt_deg, tilt_limits

    if args.directions < 1:
        raise ValueError("--directions must be at least 1")
    require_finite(args.z, "--z")
    geometry = load_geometry(args)
    if not inverse_kinematics(geometry, Pose(z=args.z)).reachable:
        # Every tilt limit would read 0: say why instead.
        raise CommandError(
            f"nothing is reachable at z = {args.z:g} mm: even the level plate is "
            f"out of reach ({geometry.name})"
        )
    limits = tilt_limits(geometry, args.z)
    directions = np.linspace(0.0, 360.0, args.directions, endpoint=False)
    by_direction = np.atleast_1d(max_tilt_deg(geometry, directions, args.z))
    if args.json:
        print_json(
            {
                "z": args.z,
                "roll_deg": limits.roll_deg,
                "pitch_deg": limits.pitch_deg,
                "by_direction": [
                    {"direction_deg": float(d), "max_tilt_deg": float(t)}
                    for d, t in zip(directions, by_direction)
                ],
            }
        )
        return 0
    print(f"{geometry.name}, z = {args.z:g} mm (home height {geometry.home_height:.2f} mm)")
    print(f"max roll  ±{limits.roll_deg:.2f} deg (pitch 0)")
    print(f"max pitch ±{limits.pitch_deg:.2f} deg (roll 0)")
    print("direction (0 = pure +roll, 90 = pure +pitch): max tilt")
    for d, t in zip(directions, by_direction):
        print(f"  {d:6.1f} deg: {t:6.2f} deg")
    return 0
