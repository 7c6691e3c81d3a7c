"""Servo link: six-servo updates per second to the virtual board (the firmware's real core
behind a pty, consuming input no faster than a 115200-baud UART), every one acknowledged;
and what encoding a frame costs beside the wire time it buys."""

from __future__ import annotations

import shutil
import struct
import subprocess
import tempfile
import time
from pathlib import Path

from stewart_gui.benchmarks import BenchRow, median_time_us

BAUD = 115200
_FIRMWARE = Path(__file__).resolve().parents[2] / "firmware"


def _wire_us(n_bytes: int, baud: int = BAUD) -> float:
    return n_bytes * 10 / baud * 1e6  # 8N1: ten bits a byte


def _link_rows(quick: bool) -> list[BenchRow]:
    from stewart_gui.core.boards import protocol as p

    frame_len = len(p.encode_pulses([1500] * 6))
    target = "≥ 300 updates/s at 115200 baud, every one acknowledged"
    if shutil.which("g++") is None or shutil.which("make") is None or not _FIRMWARE.is_dir():
        return [
            BenchRow(
                "board",
                "firmware update via virtual board",
                float("nan"),
                target=target,
                extra={"skipped": "needs g++, make and firmware/"},
            )
        ]
    n = 600 if quick else 3000
    with tempfile.TemporaryDirectory() as tmp:
        # No sanitizers here: this measures the link, not ASan's overhead.
        subprocess.run(
            ["make", f"BUILD_DIR={tmp}", "SANITIZE=", f"{tmp}/virtual_board"],
            cwd=_FIRMWARE,
            check=True,
            capture_output=True,
            timeout=300,
        )
        rows = []
        for name, baud, emulate in [
            ("firmware update via virtual board", BAUD, True),
            ("same, pty at full speed (host ceiling)", 2_000_000, False),
        ]:
            rows.append(_measure(Path(tmp), name, baud, emulate, n, frame_len, target))
    return rows


def _measure(
    build: Path, name: str, baud: int, emulate: bool, n: int, frame_len: int, target: str
) -> BenchRow:
    from stewart_gui.core.boards import FirmwareBoard

    link = build / "ttyVIRTUAL"
    args = [str(build / "virtual_board"), "--link", str(link)]
    if emulate:
        args += ["--baud", str(baud)]
    proc = subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.DEVNULL, text=True)
    try:
        proc.stdout.readline()
        board = FirmwareBoard(str(link), baud)
        board.connect()
        start = time.perf_counter()
        for k in range(n):
            board.write_pulses([1200 + k % 600, 1300, 1400, 1500, 1600, 1700])
        all_acked = board.flush(timeout_s=2.0)
        elapsed = time.perf_counter() - start
        counters = board.counters
        board.close()
    finally:
        proc.terminate()
        proc.wait(timeout=10)
    if emulate:
        reference = {
            "reference_us": _wire_us(frame_len, baud),
            "target": target,
            "reference_name": f"wire time of one {frame_len}-byte frame at {baud} "
            f"baud (the link's limit, {baud / 10 / frame_len:.0f}/s)",
        }
    else:
        reference = {"target": "(no UART: what the Python side can drive)"}
    return BenchRow(
        "board",
        name,
        elapsed / n * 1e6,
        **reference,
        extra={
            "updates_per_s": round(n / elapsed),
            "sent": counters.sent,
            "acknowledged": counters.acknowledged,
            "all_acknowledged": all_acked,
            "errors": counters.errors,
        },
    )


def _encode_rows(quick: bool) -> list[BenchRow]:
    from stewart_gui.core.boards import maestro, protocol, ssc32

    repeat, inner = (5, 200) if quick else (15, 2000)
    pulses = [1234.5, 1500, 1600, 1700, 1800, 1900]
    rows = []
    for name, encode, baud in [
        ("encode firmware frame", lambda: protocol.encode_pulses(pulses, 7), BAUD),
        ("encode Maestro 0x9F", lambda: maestro.encode_pulses(pulses), BAUD),
        ("encode SSC-32 group move", lambda: ssc32.encode_pulses(pulses), BAUD),
    ]:
        n_bytes = len(encode())
        rows.append(
            BenchRow(
                "board",
                name,
                median_time_us(encode, repeat=repeat, inner=inner),
                reference_us=_wire_us(n_bytes, baud),
                reference_name=f"wire time of its {n_bytes} bytes at {baud} baud",
                target="far below the wire time",
            )
        )
    floor = median_time_us(
        lambda: struct.pack("<6H", *[int(v) for v in pulses]), repeat=repeat, inner=inner
    )
    rows[0].extra["struct.pack floor (µs)"] = round(floor, 2)
    return rows


def run(quick: bool) -> list[BenchRow]:
    return [*_link_rows(quick), *_encode_rows(quick)]
