"""``stewart-gui ik``: servo angles and pulses for one pose of the plate."""

from __future__ import annotations

import argparse

from stewart_gui.commands._args import add_alias, add_command, number
from stewart_gui.commands._common import add_geometry_option, load_geometry, print_json

# (option, unit, bound): translations in mm, rotations in degrees; far past any platform's reach
# but small enough that the kinematics stays finite.
POSE_OPTIONS = (
    ("x", "mm", 1000.0),
    ("y", "mm", 1000.0),
    ("z", "mm", 1000.0),
    ("roll", "deg", 180.0),
    ("pitch", "deg", 180.0),
    ("yaw", "deg", 180.0),
)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "ik",
        help="servo angles and pulses for a pose (inverse kinematics)",
        description="Inverse kinematics: the six servo angles and pulses that put the plate in "
        "the given pose, and whether the pose is reachable. A servo with no solution shows no "
        "pulse. Exit status 1 when the pose is unreachable.",
        examples=[
            "stewart-gui ik --roll-deg 3 --pitch-deg -2",
            "stewart-gui ik --z-mm 5 --json",
        ],
    )
    for name, unit, bound in POSE_OPTIONS:
        kind = number(-bound, bound, unit=unit)
        parser.add_argument(
            f"--{name}-{unit}",
            dest=name,
            type=kind,
            default=0.0,
            metavar=unit.upper(),
            help=f"{name} in {unit} (default 0)",
        )
        add_alias(parser, f"--{name}", name, type=kind)
    add_geometry_option(parser)
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    import math

    from stewart_gui.core.geometry import Pose
    from stewart_gui.core.kinematics import inverse_kinematics
    from stewart_gui.core.servo import ServoCalibrationSet

    geometry = load_geometry(args)
    pose = Pose(args.x, args.y, args.z, args.roll, args.pitch, args.yaw)
    result = inverse_kinematics(geometry, pose)
    pulses = ServoCalibrationSet.for_geometry(geometry).angles_to_pulses(result.servo_angles_deg)
    # A servo with no solution has no pulse to show: the calibration's stand-in (its neutral)
    # would read as safe to send.
    failed = {f.leg for f in result.failures}
    solved = [math.isfinite(a) and i not in failed for i, a in enumerate(result.servo_angles_deg)]
    if args.json:
        print_json(
            {
                "pose": vars(pose),
                "reachable": result.reachable,
                "servos": [
                    {
                        "servo": i + 1,
                        "angle_deg": float(a) if math.isfinite(a) else None,
                        "pulse_us": float(p) if solved[i] else None,
                        "clamped": bool(c) and solved[i],
                        "solved": solved[i],
                    }
                    for i, (a, p, c) in enumerate(
                        zip(result.servo_angles_deg, pulses.pulses_us, pulses.clamped)
                    )
                ],
                "servo_angles_deg": [float(a) for a in result.servo_angles_deg],
                "pulses_us": [float(p) if ok else None for p, ok in zip(pulses.pulses_us, solved)],
                "pulses_clamped": [bool(c) and ok for c, ok in zip(pulses.clamped, solved)],
                "failures": [
                    {"servo": f.leg + 1, "reason": f.reason, "angle_deg": f.angle_deg}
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
        reasons = {f.leg: f.reason for f in result.failures}
        for i, (angle, pulse, clamped) in enumerate(
            zip(result.servo_angles_deg, pulses.pulses_us, pulses.clamped)
        ):
            if not solved[i]:
                shown = f"{angle:>10.3f}" if math.isfinite(angle) else f"{'-':>10}"
                why = reasons.get(i, "unreachable")
                print(f"{i + 1:>5} {shown} {'-':>9}  no pulse: {why}")
                continue
            note = "  clamped" if clamped else ""
            print(f"{i + 1:>5} {angle:>10.3f} {pulse:>9.1f}{note}")
        print(_message(result))
    return 0 if result.reachable else 1


def _message(result) -> str:
    """The kinematics' verdict with servos numbered 1..6."""
    if result.reachable:
        return result.message()
    parts = []
    for f in result.failures:
        angle = "" if f.angle_deg is None else f" ({f.angle_deg:.2f}°)"
        parts.append(f"servo {f.leg + 1}: {f.reason}{angle}")
    return "unreachable: " + "; ".join(parts)
