"""``stewart-gui ports``: the serial ports on this machine and which look like servo boards."""

from __future__ import annotations

import argparse

from stewart_gui.commands._args import add_command


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "ports",
        help="list serial ports, marking likely boards (Arduino, CH340, FTDI, CP210x, Pololu)",
        description="The serial ports this machine lists, likely servo boards first, with "
        "their USB id, what they look like and the --board kind to use with them.",
        examples=["stewart-gui ports", "stewart-gui ports --likely --json"],
    )
    parser.add_argument("--likely", action="store_true", help="only ports that look like boards")
    parser.add_argument("--json", action="store_true", help="machine-readable output")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from dataclasses import asdict

    from stewart_gui.commands._common import print_json
    from stewart_gui.core.boards.ports import list_serial_ports

    found = list_serial_ports(only_likely=args.likely)
    if args.json:
        print_json([{**asdict(p), "usb_id": p.usb_id} for p in found])
        return 0
    if not found:
        print(
            "no serial ports found"
            + (" that look like boards" if args.likely else "")
            + " (plug the board in, then run this again)"
        )
        return 0
    rows = [("PORT", "USB ID", "LOOKS LIKE", "--board", "DESCRIPTION")]
    rows += [
        (p.device, p.usb_id or "-", p.likely or "-", p.suggested_kind or "-", p.description or "-")
        for p in found
    ]
    widths = [max(len(r[i]) for r in rows) for i in range(4)]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r, widths)) + "  " + r[4])
    return 0
