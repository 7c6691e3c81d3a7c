"""The firmware's C++ core on the host: its own checks, the fuzzer, and round trips with the
Python encoder/decoder through the harness (built with -fsanitize=address,undefined)."""

from __future__ import annotations

import struct
import subprocess

from stewart_gui.core.boards import protocol as p


def run_harness(build, data: bytes, ms_per_byte: int = 0):
    result = subprocess.run(
        [str(build / "harness"), str(ms_per_byte)],
        input=data,
        capture_output=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 0, result.stderr.decode()
    lines = result.stdout.decode().splitlines()
    replies = [p.decode_all(bytes.fromhex(line[3:])) for line in lines if line.startswith("TX ")]
    state = dict(kv.split("=", 1) for kv in lines[-1].split()[1:])
    return [m for frames in replies for m in frames], state


def test_core_unit_checks(firmware_build):
    result = subprocess.run(
        [str(firmware_build / "core_test")], capture_output=True, text=True, timeout=60, check=False
    )
    assert result.returncode == 0, result.stdout + result.stderr
    assert "all checks passed" in result.stdout


def test_fuzz_100k_frames_under_sanitizers(firmware_build):
    result = subprocess.run(
        [str(firmware_build / "fuzz"), "100000", "1"],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    assert "iterations=100000" in result.stdout and "violations=0" in result.stdout


def test_crc_matches_the_catalogue_check_value():
    # CRC-16/CCITT-FALSE check value (reveng catalogue): the C++ twin is checked in core_test.
    assert p.crc16(b"123456789") == 0x29B1


def test_python_frames_decoded_by_the_firmware(firmware_build):
    limits = ([1100] * 6, [1450] * 6, [1900] * 6)
    stream = (
        p.encode_hello(1)
        + p.encode_set_limits(*limits, seq=2)
        + p.encode_pulses([1000, 1200, 1450, 1700, 1899, 2400], seq=3)
    )
    replies, state = run_harness(firmware_build, stream)
    # Clamping to [1100, 1900], derived here from the limits we sent.
    assert state["outputs"] == "1100,1200,1450,1700,1899,1900"
    assert state["armed"] == "1" and state["driving"] == "1"
    assert state["limits"] == ",".join(["1100:1450:1900"] * 6)
    assert state["good"] == "3" and state["bad_crc"] == "0" and state["bad"] == "0"
    hello, ack_limits, ack_pulses = replies
    assert hello.msg_type == p.MSG_HELLO_REPLY and hello.seq == 1
    info = p.parse_hello_reply(hello.payload)
    assert info.protocol == p.PROTOCOL_VERSION and info.channels == 6
    assert info.min_us == (1000,) * 6 and info.max_us == (2000,) * 6  # defaults before limits
    assert (ack_limits.seq, p.parse_ack(ack_limits.payload).errors) == (2, 0)
    ack = p.parse_ack(ack_pulses.payload)
    assert ack_pulses.seq == 3 and ack.acked_type == p.MSG_SET_PULSES
    assert ack.errors == p.ERR_CLAMPED and ack.clamped_mask == 0b100001


def test_random_python_frames_clamped_by_the_firmware_as_python_clamps_them(firmware_build):
    import random

    from stewart_gui.core.boards import PulseLimits

    rng = random.Random(5)
    lo = [rng.randint(600, 1400) for _ in range(6)]
    hi = [rng.randint(1600, 2400) for _ in range(6)]
    mid = [(a + b) // 2 for a, b in zip(lo, hi)]
    limits = PulseLimits(lo, mid, hi)
    commands = [[rng.randint(500, 2500) for _ in range(6)] for _ in range(300)]
    stream = (
        p.encode_hello(1)
        + p.encode_set_limits(lo, mid, hi, seq=2)
        + b"".join(p.encode_pulses(c, seq=(3 + k) % 255 + 1) for k, c in enumerate(commands))
    )
    result = subprocess.run(
        [str(firmware_build / "harness")],
        input=stream,
        capture_output=True,
        timeout=60,
        check=False,
    )
    assert result.returncode == 0, result.stderr.decode()
    outs = [
        tuple(map(int, line[4:].split(",")))
        for line in result.stdout.decode().splitlines()
        if line.startswith("OUT ")
    ]
    expected = []
    for c in commands:  # one OUT line per command that changed something
        out = tuple(int(v) for v in limits.clamp(c)[0])
        if not expected or expected[-1] != out:
            expected.append(out)
    assert outs == expected
    acks = [
        p.parse_ack(m.payload)
        for m in p.decode_all(
            b"".join(
                bytes.fromhex(line[3:])
                for line in result.stdout.decode().splitlines()
                if line.startswith("TX ")
            )
        )[2:]
    ]
    assert [a.clamped_mask for a in acks] == [
        sum(1 << i for i, v in enumerate(c) if not lo[i] <= v <= hi[i]) for c in commands
    ]


def test_no_motion_before_hello_and_status_round_trip(firmware_build):
    stream = p.encode_pulses([1600] * 6, seq=7) + p.encode_get_status(8)
    replies, state = run_harness(firmware_build, stream)
    assert state["driving"] == "0"
    ack, status = replies
    assert p.parse_ack(ack.payload).errors == p.ERR_NOT_ARMED
    s = p.parse_status(status.payload)
    assert s.frames_good == 2 and s.flags == 0 and s.watchdog_ms == 250


def test_corrupt_python_frame_rejected_then_resync(firmware_build):
    good = p.encode_pulses([1300] * 6, seq=5)
    bad = bytearray(p.encode_pulses([1700] * 6, seq=4))
    bad[5] ^= 0x10  # one flipped bit inside a pulse value
    replies, state = run_harness(
        firmware_build, p.encode_hello(1) + b"\x13\x37garbage" + bytes(bad) + good
    )
    assert state["outputs"] == "1300,1300,1300,1300,1300,1300"
    assert state["bad_crc"] == "1"
    assert [m.seq for m in replies] == [1, 5]


def test_watchdog_eases_to_neutral_in_simulated_time(firmware_build):
    # 10 ms per byte: the 19-byte frame "arrives" over 190 ms, then 600 bytes of empty frames
    # (delimiters only) let 6 s pass with no valid command.
    stream = p.encode_hello(1) + p.encode_pulses([1000, 2000, 1500, 1250, 1750, 1500], seq=2)
    _, state = run_harness(firmware_build, stream + b"\x00" * 600, ms_per_byte=10)
    assert state["tripped"] == "1" and state["trips"] == "1"
    assert state["outputs"] == "1500,1500,1500,1500,1500,1500"


def test_bad_length_and_unknown_type_refused(firmware_build):
    short = p.encode_frame(p.MSG_SET_PULSES, 3, struct.pack("<5H", *[1500] * 5))
    unknown = p.encode_frame(0x42, 4, b"")
    replies, state = run_harness(firmware_build, p.encode_hello(1) + short + unknown)
    assert [p.parse_ack(m.payload).errors for m in replies[1:]] == [
        p.ERR_BAD_LENGTH,
        p.ERR_UNKNOWN_TYPE,
    ]
    assert state["driving"] == "0" and state["accepted"] == "1"
