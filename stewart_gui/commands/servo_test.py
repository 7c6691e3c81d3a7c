"""``stewart-gui servo-test``: move each servo gently, one at a time, within its limits."""

from __future__ import annotations

import argparse
import math
import sys
import time

from stewart_gui.commands._args import HelpFormatter, add_command, number
from stewart_gui.commands._common import add_geometry_option


class _HelpFormatter(HelpFormatter):
    """Lists the board kinds only when help is shown: importing the boards (pyserial, psygnal)
    to build the parser would slow every command down by a tenth of a second."""

    def _expand_help(self, action: argparse.Action) -> str:
        if action.dest == "board":
            from stewart_gui.core.boards import board_kinds

            return "board kind: " + ", ".join(board_kinds())
        return super()._expand_help(action)


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "servo-test",
        help="sweep each servo gently within its calibrated limits (asks first)",
        description="Moves each servo in turn from neutral part of the way to each of its "
        "calibrated limits and back (a raised-cosine sweep), one at a time, then returns all "
        "to neutral and prints the link's counters. Asks before anything moves (--yes skips "
        "the question). Servos are numbered 1..6, as in the GUI.",
        examples=[
            "stewart-gui servo-test --board firmware --port /dev/ttyACM0",
            "stewart-gui servo-test --board maestro --port COM3 --servo 1 --fraction 0.3 --yes",
        ],
        formatter_class=_HelpFormatter,
    )
    parser.add_argument(
        "--board", required=True, metavar="KIND", help="board kind (listed by --help)"
    )
    parser.add_argument(
        "--port", required=True, help="serial port or pyserial URL (see `stewart-gui ports`)"
    )
    parser.add_argument(
        "--baud", type=number(300, 4_000_000, integer=True), help="default: the board's usual rate"
    )
    add_geometry_option(parser)  # its [calibration] table holds the pulse limits
    parser.add_argument(
        "--servo",
        type=number(1, 6, integer=True),
        action="append",
        metavar="N",
        help="only this servo (1..6; repeatable; default all)",
    )
    parser.add_argument(
        "--fraction",
        type=number(0.0, 1.0, above=True),
        default=0.5,
        help="how far toward each limit to go, more than 0 up to 1 (default 0.5)",
    )
    parser.add_argument(
        "--period-s",
        type=number(0.05, 600.0, unit="s"),
        default=3.0,
        metavar="S",
        help="duration of one servo's sweep (default 3)",
    )
    parser.add_argument(
        "--rate-hz",
        type=number(1.0, 1000.0, unit="Hz"),
        default=50.0,
        metavar="HZ",
        help="pulse updates per second (default 50)",
    )
    parser.add_argument("--yes", action="store_true", help="do not ask for confirmation")
    parser.add_argument(
        "--json", action="store_true", help="the link's counters as JSON on stdout at the end"
    )
    parser.set_defaults(func=run)


def sweep_pulses(
    neutral_us: float, min_us: float, max_us: float, fraction: float, phase: float
) -> float:
    """Pulse at ``phase`` (0..1) of a sweep neutral -> up -> neutral -> down -> neutral.

    A raised cosine in each half, so the servo starts and stops without a jolt.
    """
    up = neutral_us + fraction * (max_us - neutral_us)
    down = neutral_us - fraction * (neutral_us - min_us)
    if phase < 0.5:
        return neutral_us + (up - neutral_us) * (1 - math.cos(4 * math.pi * phase)) / 2
    return neutral_us + (down - neutral_us) * (1 - math.cos(4 * math.pi * (phase - 0.5))) / 2


def run(args: argparse.Namespace) -> int:
    from stewart_gui.cli import CommandError
    from stewart_gui.commands._common import load_geometry
    from stewart_gui.core.boards import BoardError, PulseLimits, open_board
    from stewart_gui.core.servo import ServoCalibrationSet

    # Numbered 1..6 for the user (the GUI's s1..s6), indices 0..5 for the board.
    servos = [n - 1 for n in sorted(set(args.servo))] if args.servo else list(range(6))
    # With --json, stdout is one JSON document: the chatter goes to stderr.
    out = sys.stderr if args.json else sys.stdout

    def say(*parts, **kwargs) -> None:
        print(*parts, file=out, **kwargs)

    limits = PulseLimits.from_calibration(
        ServoCalibrationSet.from_dict(load_geometry(args).calibration)
    )
    try:
        board = open_board(args.board, args.port, args.baud, limits=limits)
    except ValueError as exc:
        raise CommandError(str(exc)) from None

    numbers = ", ".join(str(s + 1) for s in servos)
    say(
        f"servo-test: {args.board} board on {args.port}; servos {numbers}, one at a time, "
        f"{args.fraction:.0%} of the way to each limit, {args.period_s:g} s each:"
    )
    for s in servos:
        lo, mid, hi = limits.min_us[s], limits.neutral_us[s], limits.max_us[s]
        say(
            f"  servo {s + 1}: {sweep_pulses(mid, lo, hi, args.fraction, 0.75):.0f} .. "
            f"{sweep_pulses(mid, lo, hi, args.fraction, 0.25):.0f} µs "
            f"(limits {lo:.0f}..{hi:.0f}, neutral {mid:.0f})"
        )
    say("Servos on their own supply, horns clear of the platform's linkages?")
    if not args.yes:
        try:
            say("Move the servos? [y/N] ", end="", flush=True)
            answer = input()
        except EOFError:
            answer = ""
        if answer.strip().lower() not in ("y", "yes"):
            say("servo-test: nothing moved")
            return 1
    try:
        info = board.connect()
        say(f"connected: {info.firmware or info.kind} on {info.port}")
        board.neutral()
        steps = max(2, round(args.period_s * args.rate_hz))
        for s in servos:
            say(f"  servo {s + 1} ...", end="", flush=True)
            for k in range(steps + 1):
                pulses = list(limits.neutral_us)
                pulses[s] = sweep_pulses(
                    limits.neutral_us[s],
                    limits.min_us[s],
                    limits.max_us[s],
                    args.fraction,
                    k / steps,
                )
                board.write_pulses(pulses)
                time.sleep(1.0 / args.rate_hz)
            say(" done")
        board.neutral()
        status = board.read_status()
    except BoardError as exc:
        board.close()
        raise CommandError(str(exc)) from None
    except KeyboardInterrupt:
        try:
            board.neutral()
        except BoardError:
            pass
        board.close()
        print("\nservo-test: interrupted; servos sent to neutral", file=sys.stderr)
        return 130
    board.close()
    c = status.counters
    if args.json:
        from dataclasses import asdict

        from stewart_gui.commands._common import print_json

        print_json(
            {"servos": [s + 1 for s in servos], "counters": asdict(c), "board": status.board}
        )
    say(f"sent {c.sent}, acknowledged {c.acknowledged}, errors {c.errors}, clamped {c.clamped}")
    if status.board:
        say("board: " + ", ".join(f"{k}={v}" for k, v in status.board.items()))
    return 0
