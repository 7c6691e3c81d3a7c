"""The frame format of our firmware (host side), byte for byte as ``firmware/README.md`` says.

A wire frame is ``0x00, COBS([type][seq][payload...][crc16 lo][crc16 hi]), 0x00``: CRC-16/
CCITT-FALSE (poly 0x1021, init 0xFFFF) over type, seq and payload; all fields little-endian.
The leading 0x00 ends any garbage on the line, so it never glues onto the frame. Everything here
is pure (no I/O); the C++ twin is ``firmware/stewart_servo/src/servo_protocol.cpp``.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from cobs import cobs
from crc import Calculator, Crc16

PROTOCOL_VERSION = 2  # 2: HELLO REPLY ends with the flags byte (servo driver faults)
CHANNELS = 6

MSG_HELLO = 0x01
MSG_SET_PULSES = 0x02
MSG_SET_LIMITS = 0x03
MSG_GET_STATUS = 0x04
MSG_SET_WATCHDOG = 0x05
MSG_HELLO_REPLY = 0x81
MSG_ACK = 0x82
MSG_STATUS = 0x84

# ACK error bits.
ERR_BAD_LENGTH = 0x01
ERR_UNKNOWN_TYPE = 0x02
ERR_NOT_ARMED = 0x04
ERR_BAD_VALUE = 0x08
ERR_CLAMPED = 0x10
ERR_DRIVER = 0x20  # taken, but the servo driver is missing or its I2C bus is stuck

# STATUS flag bits.
FLAG_ARMED = 0x01
FLAG_DRIVING = 0x02
FLAG_WATCHDOG = 0x04
FLAG_DRIVER_MISSING = 0x08  # the PCA9685 did not answer on I2C
FLAG_BUS_TIMEOUT = 0x10  # an I2C transfer stalled (a stuck bus) and was abandoned
FAULT_FLAGS = FLAG_DRIVER_MISSING | FLAG_BUS_TIMEOUT
PCA9685_ADDRESS = 0x40  # the firmware's default (stewart_servo.ino)

HELLO_REPLY_LEN = 6 + 6 * CHANNELS + 1
STATUS_LEN = 27 + 2 * CHANNELS
ACK_LEN = 3

# The firmware's absolute pulse band and watchdog floor (servo_core.h).
ABS_MIN_US = 500
ABS_MAX_US = 2500
MIN_WATCHDOG_MS = 20
MAX_DECODED = 64

_CRC = Calculator(Crc16.IBM_3740.value, optimized=True)  # IBM-3740 is CCITT-FALSE's catalogue name


def crc16(data: bytes) -> int:
    """CRC-16/CCITT-FALSE of ``data`` (``b"123456789"`` -> 0x29B1)."""
    return _CRC.checksum(data)


def encode_frame(msg_type: int, seq: int, payload: bytes = b"") -> bytes:
    """Wire bytes of one frame (both delimiters included)."""
    if not 0 <= msg_type <= 255 or not 0 <= seq <= 255:
        raise ValueError("message type and sequence number are bytes (0..255)")
    raw = bytes((msg_type, seq)) + payload
    if len(raw) + 2 > MAX_DECODED:
        raise ValueError(f"payload of {len(payload)} bytes is too long for a frame")
    raw += struct.pack("<H", crc16(raw))
    return b"\x00" + cobs.encode(raw) + b"\x00"


def _u16_pulses(pulses_us: Sequence[float], what: str = "pulse") -> list[int]:
    values = list(pulses_us)
    if len(values) != CHANNELS:
        raise ValueError(f"expected {CHANNELS} {what} values, got {len(values)}")
    out = []
    for v in values:
        if math.isnan(v) or not ABS_MIN_US <= v <= ABS_MAX_US:  # v != v: NaN
            raise ValueError(f"{what} {v} µs is outside {ABS_MIN_US}..{ABS_MAX_US} µs")
        out.append(round(v))
    return out


def encode_pulses(pulses_us: Sequence[float], seq: int = 0) -> bytes:
    """SET PULSES frame for six pulse widths in µs (rounded to whole µs).

    Raises ValueError if there are not six values or one is outside 500..2500 µs (the band the
    firmware accepts at all; drivers clamp to each servo's own limits before this).
    """
    return encode_frame(MSG_SET_PULSES, seq, struct.pack("<6H", *_u16_pulses(pulses_us)))


def encode_hello(seq: int, version: int = PROTOCOL_VERSION) -> bytes:
    return encode_frame(MSG_HELLO, seq, bytes((version,)))


def encode_get_status(seq: int) -> bytes:
    return encode_frame(MSG_GET_STATUS, seq)


def encode_set_watchdog(timeout_ms: int, seq: int) -> bytes:
    if not MIN_WATCHDOG_MS <= timeout_ms <= 0xFFFF:
        raise ValueError(f"watchdog {timeout_ms} ms is outside {MIN_WATCHDOG_MS}..65535 ms")
    return encode_frame(MSG_SET_WATCHDOG, seq, struct.pack("<H", timeout_ms))


def encode_set_limits(
    min_us: Sequence[float], neutral_us: Sequence[float], max_us: Sequence[float], seq: int
) -> bytes:
    lo, mid, hi = (
        _u16_pulses(v, name)
        for v, name in ((min_us, "min"), (neutral_us, "neutral"), (max_us, "max"))
    )
    fields = [x for ch in range(CHANNELS) for x in (lo[ch], mid[ch], hi[ch])]
    return encode_frame(MSG_SET_LIMITS, seq, struct.pack("<18H", *fields))


class MalformedReply(ValueError):
    """A CRC-valid reply whose payload does not have the layout its type promises."""


@dataclass(frozen=True)
class Message:
    """One decoded frame: its type, sequence number and payload (CRC already checked)."""

    msg_type: int
    seq: int
    payload: bytes


@dataclass(frozen=True)
class HelloReply:
    protocol: int
    firmware: str
    channels: int
    watchdog_ms: int
    min_us: tuple[int, ...]
    neutral_us: tuple[int, ...]
    max_us: tuple[int, ...]
    flags: int = 0


@dataclass(frozen=True)
class Ack:
    acked_type: int
    errors: int
    clamped_mask: int


@dataclass(frozen=True)
class Status:
    frames_good: int
    frames_bad_crc: int
    frames_bad: int
    clamped: int
    watchdog_trips: int
    uptime_ms: int
    flags: int
    watchdog_ms: int
    outputs_us: tuple[int, ...]


def parse_hello_reply(payload: bytes) -> HelloReply:
    """HELLO REPLY of this protocol version. Raises MalformedReply for any other length (a
    board of another version: check ``payload[0]`` against PROTOCOL_VERSION first)."""
    if len(payload) != HELLO_REPLY_LEN:
        raise MalformedReply(f"HELLO reply of {len(payload)} bytes, expected {HELLO_REPLY_LEN}")
    proto, major, minor, channels, watchdog_ms = struct.unpack_from("<4BH", payload)
    lim = struct.unpack_from("<18H", payload, 6)
    return HelloReply(
        proto,
        f"{major}.{minor}",
        channels,
        watchdog_ms,
        lim[0::3],
        lim[1::3],
        lim[2::3],
        payload[HELLO_REPLY_LEN - 1],
    )


def parse_ack(payload: bytes) -> Ack:
    if len(payload) != ACK_LEN:
        raise MalformedReply(f"ACK of {len(payload)} bytes, expected {ACK_LEN}")
    return Ack(*payload)


def parse_status(payload: bytes) -> Status:
    if len(payload) != STATUS_LEN:
        raise MalformedReply(f"STATUS of {len(payload)} bytes, expected {STATUS_LEN}")
    good, bad_crc, bad, clamped, trips, uptime, flags, watchdog = struct.unpack_from(
        "<6IBH", payload
    )
    outputs = struct.unpack_from("<6H", payload, 27)
    return Status(good, bad_crc, bad, clamped, trips, uptime, flags, watchdog, outputs)


def describe_faults(flags: int, address: int = PCA9685_ADDRESS) -> str:
    """What the board's fault flags mean, for a person ("" when there are none)."""
    parts = []
    if flags & FLAG_DRIVER_MISSING:
        parts.append(f"servo driver not found on I2C at 0x{address:02x}")
    if flags & FLAG_BUS_TIMEOUT:
        parts.append(f"I2C bus to the servo driver at 0x{address:02x} timed out (stuck bus?)")
    return "; ".join(parts)


class FrameDecoder:
    """Turns a byte stream into messages; bad frames are counted and skipped.

    ``bad_crc`` counts well-framed frames whose CRC did not match, ``bad_frames`` malformed ones
    (COBS errors, too short, too long).
    """

    def __init__(self) -> None:
        self._buf = bytearray()
        self._overflow = False
        self.bad_crc = 0
        self.bad_frames = 0

    def feed(self, data: bytes) -> list[Message]:
        out: list[Message] = []
        *chunks, rest = (bytes(self._buf) + data).split(b"\x00")
        for chunk in chunks:
            if self._overflow:  # the tail of an over-long run: junk, like the firmware says
                self._overflow = False
                self.bad_frames += 1
            elif chunk:
                msg = self._decode(chunk)
                if msg is not None:
                    out.append(msg)
        if len(rest) > MAX_DECODED + 2:  # bounded: garbage without zeros can't grow it forever
            self._overflow, rest = True, b""
        self._buf = bytearray(rest)
        return out

    def _decode(self, chunk: bytes) -> Message | None:
        if len(chunk) > MAX_DECODED + 2:
            self.bad_frames += 1
            return None
        try:
            raw = cobs.decode(chunk)
        except cobs.DecodeError:
            self.bad_frames += 1
            return None
        if len(raw) < 4:
            self.bad_frames += 1
            return None
        if crc16(raw[:-2]) != struct.unpack_from("<H", raw, len(raw) - 2)[0]:
            self.bad_crc += 1
            return None
        return Message(raw[0], raw[1], raw[2:-2])


def decode_all(data: bytes | Iterable[int]) -> list[Message]:
    """Every valid message in ``data`` (a convenience for tests and tools)."""
    return FrameDecoder().feed(bytes(data))
