"""``stewart-gui workspace``: the largest tilt the platform reaches, each way of each axis."""

from __future__ import annotations

import argparse

from stewart_gui.commands._args import add_alias, add_command, number
from stewart_gui.commands._common import add_geometry_option, load_geometry, print_json

#: More directions than this is finer than a tenth of a degree: nothing more to learn.
MAX_DIRECTIONS = 3600
_CHUNK = 32  # directions per step of the progress bar


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "workspace",
        help="largest reachable roll and pitch, both ways",
        description="The largest roll and pitch the platform reaches from level, in each "
        "direction of each axis (+roll and -roll differ on most platforms), and the largest "
        "tilt in a number of directions around the plate.",
        examples=[
            "stewart-gui workspace",
            "stewart-gui workspace --z-mm 10 --directions 36 --json",
        ],
    )
    z = number(-1000.0, 1000.0, unit="mm")
    parser.add_argument(
        "--z-mm", dest="z", type=z, default=0.0, metavar="MM", help="height above home (default 0)"
    )
    add_alias(parser, "--z", "z", type=z)
    parser.add_argument(
        "--directions",
        type=number(1, MAX_DIRECTIONS, integer=True),
        default=12,
        metavar="N",
        help=f"also list the limit in N tilt directions, 1..{MAX_DIRECTIONS} (default 12)",
    )
    add_geometry_option(parser)
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from stewart_gui.cli import CommandError
    from stewart_gui.commands._args import progress
    from stewart_gui.core.geometry import Pose
    from stewart_gui.core.kinematics import inverse_kinematics, max_tilt_deg

    geometry = load_geometry(args)
    if not inverse_kinematics(geometry, Pose(z=args.z)).reachable:
        # Every tilt limit would read 0: say why instead.
        raise CommandError(
            f"nothing is reachable at z = {args.z:g} mm: even the level plate is "
            f"out of reach ({geometry.name})"
        )
    # +roll, +pitch, -roll, -pitch: direction 0 is pure +roll, 90 pure +pitch.
    pos_roll, pos_pitch, neg_roll, neg_pitch = (
        float(t)
        for t in np.atleast_1d(max_tilt_deg(geometry, np.array([0, 90, 180, 270.0]), args.z))
    )
    directions = np.linspace(0.0, 360.0, args.directions, endpoint=False)
    by_direction = np.zeros(len(directions))
    chunks = range(0, len(directions), _CHUNK)
    bar = progress(total=len(directions), desc="directions", unit="dir", enabled=not args.json)
    with bar:
        for start in chunks:
            part = directions[start : start + _CHUNK]
            by_direction[start : start + len(part)] = np.atleast_1d(
                max_tilt_deg(geometry, part, args.z)
            )
            bar.update(len(part))
    axes = {
        "roll": {"positive_deg": pos_roll, "negative_deg": neg_roll},
        "pitch": {"positive_deg": pos_pitch, "negative_deg": neg_pitch},
    }
    if args.json:
        print_json(
            {
                "z": args.z,
                "z_mm": args.z,
                "axes": axes,
                # reachable both ways: the smaller side of each axis
                "roll_deg": min(pos_roll, neg_roll),
                "pitch_deg": min(pos_pitch, neg_pitch),
                "by_direction": [
                    {"direction_deg": float(d), "max_tilt_deg": float(t)}
                    for d, t in zip(directions, by_direction)
                ],
            }
        )
        return 0
    print(f"{geometry.name}, z = {args.z:g} mm (home height {geometry.home_height:.2f} mm)")
    print(f"roll   from {-neg_roll:+.2f} to {pos_roll:+.2f} deg (pitch 0)")
    print(f"pitch  from {-neg_pitch:+.2f} to {pos_pitch:+.2f} deg (roll 0)")
    print("direction (0 = pure +roll, 90 = pure +pitch): max tilt")
    for d, t in zip(directions, by_direction):
        print(f"  {d:6.1f} deg: {t:6.2f} deg")
    return 0
