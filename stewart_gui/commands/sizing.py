"""``stewart-gui sizing``: the torque each servo needs for a payload, against a servo's rating."""

from __future__ import annotations

import argparse

from stewart_gui.cli import CommandError
from stewart_gui.commands._args import add_alias, add_command, number, numbers
from stewart_gui.commands._common import add_geometry_option, load_geometry, print_json


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "sizing",
        help="worst-case servo torque for a payload",
        description="The torque each servo needs to hold and accelerate a payload anywhere in "
        "the tilt workspace, against a servo's rated torque (margin = rated / needed). "
        "--list-servos lists the servos it knows.",
        examples=[
            "stewart-gui sizing --payload-kg 0.5 --servo MG996R",
            "stewart-gui sizing --payload-kg 0.3 --com-mm 10,0,20 --plate-mm 200 --json",
            "stewart-gui sizing --list-servos",
        ],
    )
    parser.add_argument(
        "--payload-kg",
        type=number(0.0, 100.0, unit="kg", above=True),
        metavar="KG",
        help="payload mass, more than 0 up to 100 kg (required unless --list-servos)",
    )
    com = numbers(3, -1000.0, 1000.0, unit="mm")
    parser.add_argument(
        "--com-mm",
        dest="com",
        type=com,
        default=(0.0, 0.0, 0.0),
        metavar="X,Y,Z",
        help="payload centre of mass in the platform frame (default 0,0,0)",
    )
    add_alias(parser, "--com", "com", type=com)
    parser.add_argument(
        "--plate-mm",
        type=number(0.0, 2000.0, unit="mm", above=True),
        default=None,
        metavar="MM",
        help="treat the payload as a square plate of this side (adds its inertia)",
    )
    mass = number(0.0, 10.0, unit="kg")
    parser.add_argument(
        "--horn-kg", type=mass, default=0.006, metavar="KG", help="mass of one horn (default 0.006)"
    )
    parser.add_argument(
        "--rod-kg", type=mass, default=0.012, metavar="KG", help="mass of one rod (default 0.012)"
    )
    parser.add_argument(
        "--accel-deg-s2",
        type=number(0.0, 1e6, unit="deg/s²"),
        default=1000.0,
        metavar="DEG_S2",
        help="angular acceleration of the plate to allow for (default 1000)",
    )
    parser.add_argument(
        "--servo", default="MG996R", help="servo to compare against (default MG996R)"
    )
    parser.add_argument("--list-servos", action="store_true", help="list the known servos and exit")
    add_geometry_option(parser)
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.core.sizing import LinkMasses, Payload, load_servo_specs, size_servos

    specs = load_servo_specs()
    if args.list_servos:
        if args.json:
            print_json(
                [
                    {
                        "name": spec.name,
                        "torque_kgcm": spec.torque_kgcm,
                        "torque_nm": spec.torque_nm,
                        "voltage_v": spec.voltage_v,
                        "speed_s_per_60deg": spec.speed_s_per_60deg,
                        "maker": spec.maker,
                        "source": spec.source,
                    }
                    for spec in specs.values()
                ]
            )
            return 0
        for spec in specs.values():
            print(
                f"{spec.name:<10} {spec.torque_kgcm:5.1f} kg·cm ({spec.torque_nm:.3f} N·m) at "
                f"{spec.voltage_v:g} V, {spec.speed_s_per_60deg:g} s/60°  [{spec.source}]"
            )
        return 0
    if args.payload_kg is None:
        raise CommandError("--payload-kg KG is needed (or --list-servos)")
    servo = specs.get(args.servo.lower())
    if servo is None:
        raise CommandError(
            f"unknown servo {args.servo!r}; known: {', '.join(s.name for s in specs.values())}"
        )
    com = args.com
    if args.plate_mm:
        plate = Payload.plate(args.payload_kg, args.plate_mm)
        payload = Payload(args.payload_kg, com, plate.inertia_kgm2)
    else:
        payload = Payload(args.payload_kg, com)
    report = size_servos(
        load_geometry(args),
        payload,
        LinkMasses(args.horn_kg, args.rod_kg),
        angular_accel_deg_s2=args.accel_deg_s2,
        servo=servo,
    )
    if args.json:
        print_json(report.to_dict())
        return 0
    print(
        f"payload {args.payload_kg:g} kg at {com} mm; {report.poses_checked} poses over the tilt "
        f"workspace; accelerating at {args.accel_deg_s2:g} deg/s²"
    )
    print(f"{'servo':>5} {'hold N·m':>9} {'+accel N·m':>11}   worst pose (roll, pitch)")
    for i in range(6):
        pose = report.dynamic_pose[i]
        print(
            f"{i + 1:>5} {report.static_nm[i]:>9.3f} {report.dynamic_nm[i]:>11.3f}   "
            f"({pose.roll:+.1f}, {pose.pitch:+.1f})"
        )
    verdict = (
        "comfortable" if report.margin >= 2 else ("tight" if report.margin >= 1 else "TOO WEAK")
    )
    print(
        f"{servo.name}: rated {servo.torque_nm:.3f} N·m ({servo.torque_kgcm:g} kg·cm at "
        f"{servo.voltage_v:g} V): margin {report.margin:.1f}x, {verdict}"
    )
    return 0
