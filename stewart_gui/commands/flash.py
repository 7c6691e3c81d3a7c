"""``stewart-gui flash``: upload our firmware to an Arduino with avrdude, then check it answers.

The image is ``firmware/build/avr/<board>-<backend>/stewart_servo.hex`` (``make -C firmware avr``
builds it, and this command does when the AVR toolchain is installed), or ``--hex FILE``.
"""

from __future__ import annotations

import argparse
import shutil
import subprocess
from pathlib import Path

from stewart_gui.commands._args import add_command, number

# avrdude's part and programmer for each board's bootloader (Arduino's boards.txt).
BOARDS = {
    "uno": {"part": "atmega328p", "programmer": "arduino", "baud": 115200},
    "mega": {"part": "atmega2560", "programmer": "wiring", "baud": 115200},
}
BACKENDS = ("pins", "pca9685")
FIRMWARE_DIR = Path(__file__).resolve().parents[2] / "firmware"


def register(subparsers: argparse._SubParsersAction) -> None:
    parser = add_command(
        subparsers,
        "flash",
        help="upload the servo firmware to an Arduino (avrdude), then check that it answers",
        description="Builds the firmware for the board and backend when the AVR toolchain is "
        "installed (or takes --hex FILE), uploads it with avrdude through the bootloader, then "
        "says HELLO to the board and prints the firmware's version. Without avrdude it says how "
        "to flash from the Arduino IDE or arduino-cli instead.",
        examples=[
            "stewart-gui flash --port /dev/ttyACM0",
            "stewart-gui flash --port COM3 --board mega --backend pins",
        ],
    )
    parser.add_argument("--port", required=True, help="the Arduino's serial port")
    parser.add_argument("--board", choices=sorted(BOARDS), default="uno", help="default: uno")
    parser.add_argument(
        "--backend",
        choices=BACKENDS,
        default="pca9685",
        help="servos on a PCA9685 board (default) or on six pins",
    )
    parser.add_argument("--hex", metavar="FILE", help="flash this image instead of the built one")
    parser.add_argument(
        "--upload-baud",
        type=number(300, 2_000_000, integer=True),
        help="the bootloader's baud rate (default 115200; 57600 for a Nano's old bootloader)",
    )
    parser.add_argument("--avrdude", metavar="PATH", help="the avrdude to use (default: PATH's)")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    from stewart_gui.cli import CommandError

    avrdude = shutil.which(args.avrdude or "avrdude")
    if avrdude is None:
        raise CommandError(
            "avrdude is not installed (Debian/Ubuntu: apt-get install avrdude; macOS: brew "
            "install avrdude; Windows: it comes with the Arduino IDE), or flash from the "
            "Arduino IDE or arduino-cli as firmware/README.md says"
        )
    image = Path(args.hex) if args.hex else built_image(args.board, args.backend)
    if not image.is_file():
        raise CommandError(f"no firmware image at {image}")
    board = BOARDS[args.board]
    command = [
        avrdude,
        "-p",
        str(board["part"]),
        "-c",
        str(board["programmer"]),
        "-P",
        args.port,
        "-b",
        str(args.upload_baud or board["baud"]),
        "-D",  # the bootloader erases page by page
        "-U",
        f"flash:w:{image}:i",
    ]
    print(f"flashing {image} ({args.board}, {args.backend} backend) to {args.port} ...")
    print(" ".join(command), flush=True)
    if subprocess.run(command, check=False).returncode != 0:
        print(
            "avrdude failed: check the port and the board (`stewart-gui ports`), close any "
            "program holding the port (the GUI, a serial monitor), and for an old Nano try "
            "--upload-baud 57600"
        )
        return 1
    return check_hello(args.port)


def built_image(board: str, backend: str) -> Path:
    """The .hex `make -C firmware avr` leaves, building it first if the toolchain is here."""
    from stewart_gui.cli import CommandError

    image = FIRMWARE_DIR / "build" / "avr" / f"{board}-{backend}" / "stewart_servo.hex"
    makefile = FIRMWARE_DIR / "Makefile"
    can_build = makefile.is_file() and all(shutil.which(t) for t in ("make", "avr-gcc"))
    if can_build:
        result = subprocess.run(
            ["make", "-s", "-C", str(FIRMWARE_DIR), "avr", f"BOARD={board}", f"BACKEND={backend}"],
            capture_output=True,
            text=True,
            check=False,
        )
        if result.returncode != 0:
            raise CommandError("building the firmware failed:\n" + result.stdout + result.stderr)
    if not image.is_file():
        raise CommandError(
            f"no firmware image for {board}/{backend}: install the AVR toolchain (apt-get "
            "install gcc-avr avr-libc binutils-avr arduino-core-avr) so this command can build "
            "it, pass --hex FILE, or flash from the Arduino IDE (firmware/README.md)"
        )
    return image


def check_hello(port: str) -> int:
    """Open the port (which resets the board), say HELLO and print what answers."""
    from stewart_gui.core.boards import BoardError, FirmwareBoard

    board = FirmwareBoard(port, hello_timeout_s=5.0)
    try:
        info = board.connect()
    except BoardError as exc:
        print(f"flashed, but the firmware's check failed: {exc}")
        return 1
    finally:
        board.close()
    print(
        f"{port}: {info.firmware} answers (protocol {info.protocol}, {info.channels} servos, "
        f"watchdog {info.watchdog_ms} ms)"
    )
    return 0
