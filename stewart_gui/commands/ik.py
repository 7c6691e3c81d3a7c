"""``stewart-gui ik``: servo angles and pulses for one pose of the plate."""

from __future__ import annotations

import argparse

from stewart_gui.commands._common import (
    add_geometry_option,
    load_geometry,
    print_json,
    require_finite,
)

POSE_OPTIONS = (
    ("x", "mm"),
    ("y", "mm"),
    ("z", "mm"),
    ("roll", "deg"),
    ("pitch", "deg"),
    ("yaw", "deg"),
)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "ik", help="servo angles and pulses for a pose (inverse kinematics)"
    )
    for name, unit in POSE_OPTIONS:
        parser.add_argument(
            f"--{name}", type=float, default=0.0, help=f"{name} in {unit} (default 0)"
        )
    add_geometry_option(parser)
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.core.geometry import Pose
    from stewart_gui.core.kinematics import inverse_kinematics
    from stewart_gui.core.servo import ServoCalibrationSet

    for name, _ in POSE_OPTIONS:
        require_finite(getattr(args, name), f"--{name}")
    geometry = load_geometry(args)
    pose = Pose(args.x, args.y, args.z, args.roll, args.pitch, args.yaw)
    result = inverse_kinematics(geometry, pose)
    pulses = ServoCalibrationSet.for_geometry(geometry).angles_to_pulses(result.servo_angles_deg)
    if args.json:
        print_json(
            {
                "pose": vars(pose),
                "reachable": result.reachable,
                "servo_angles_deg": [float(a) for a in result.servo_angles_deg],
                "pulses_us": [float(p) for p in pulses.pulses_us],
                "pulses_clamped": [bool(c) for c in pulses.clamped],
                "failures": [
                    {"leg": f.leg, "reason": f.reason, "angle_deg": f.angle_deg}
                    for f in result.failures
                ],
            }
        )
    else:
        print(
            f"pose: x={pose.x:g} y={pose.y:g} z={pose.z:g} mm, roll={pose.roll:g} "
            f"pitch={pose.pitch:g} yaw={pose.yaw:g} deg   ({geometry.name})"
        )
        print(f"{'servo':>5} {'angle deg':>10} {'pulse us':>9}")
        for i, (angle, pulse, clamped) in enumerate(
            zip(result.servo_angles_deg, pulses.pulses_us, pulses.clamped)
        ):
            note = "  clamped" if clamped else ""
            print(f"{i:>5} {angle:>10.3f} {pulse:>9.1f}{note}")
        print(result.message())
    return 0 if result.reachable else 1
