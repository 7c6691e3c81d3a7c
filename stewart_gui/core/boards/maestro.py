"""Pololu Maestro driver, Compact protocol (Pololu Maestro User's Guide, section 5.e).

Set Multiple Targets ``0x9F, count, first channel, (target & 0x7F, target >> 7 & 0x7F)...``
with targets in quarter-µs (Mini Maestro 12/18/24); the Micro Maestro 6 lacks it, so
``set_multiple=False`` sends six Set Target ``0x84, channel, low 7 bits, high 7 bits`` instead.
Get Errors ``0xA1`` answers two bytes (error register, low byte first) and clears them.

The failsafe is the Maestro's own *serial timeout* (Control Center, Serial Settings, e.g.
0.25 s) with each servo's "On startup or error" set to Go to a neutral home: when the host goes
quiet the Maestro sets error bit 5 and sends the servos home. This driver keeps the line busy
(a Get Errors every ``health_interval_s``) and treats no answer as a lost link. The Maestro also
clamps targets to each channel's Min/Max from the Control Center; this driver clamps to
``limits`` before that, so set both.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

from stewart_gui.core.boards.base import BoardError, BoardInfo, SerialBoard

SET_TARGET = 0x84
SET_MULTIPLE_TARGETS = 0x9F
GET_ERRORS = 0xA1
ERROR_BITS = (
    "serial signal",
    "serial overrun",
    "serial RX buffer full",
    "serial CRC",
    "serial protocol",
    "serial timeout",
    "script stack",
    "script call stack",
    "script program counter",
)
_MAX_TARGET = 0x3FFF  # 14 bits of quarter-µs: 4095.75 µs


def _target(pulse_us: float) -> int:
    if math.isnan(pulse_us) or not 0 <= pulse_us * 4 <= _MAX_TARGET:
        raise ValueError(f"pulse {pulse_us} µs does not fit a Maestro target (0..4095.75 µs)")
    return round(pulse_us * 4)


def encode_pulses(
    pulses_us: Sequence[float], first_channel: int = 0, set_multiple: bool = True
) -> bytes:
    """Compact-protocol bytes for consecutive channels from ``first_channel``.

    >>> encode_pulses([0, 1500], first_channel=3).hex(" ")  # the User's Guide example
    '9f 02 03 00 00 70 2e'
    """
    targets = [_target(v) for v in pulses_us]
    if first_channel < 0 or first_channel + len(targets) > 24:
        raise ValueError("Maestro channels are 0..23")
    if set_multiple:
        out = bytearray((SET_MULTIPLE_TARGETS, len(targets), first_channel))
        for t in targets:
            out += bytes((t & 0x7F, (t >> 7) & 0x7F))
        return bytes(out)
    return b"".join(
        bytes((SET_TARGET, first_channel + i, t & 0x7F, (t >> 7) & 0x7F))
        for i, t in enumerate(targets)
    )


def decode_errors(reply: bytes) -> list[str]:
    """Names of the bits set in a Get Errors reply (two bytes, low byte first)."""
    value = reply[0] | (reply[1] << 8)
    return [name for bit, name in enumerate(ERROR_BITS) if value & (1 << bit)]


class MaestroBoard(SerialBoard):
    """A Pololu Maestro on its command port (USB Dual Port mode) or TTL serial."""

    kind = "maestro"
    default_baud = 115200  # the USB command port ignores it; on TTL use the Maestro's setting

    def __init__(
        self,
        port: str,
        baud: int | None = None,
        *,
        first_channel: int = 0,
        set_multiple: bool = True,
        health_interval_s: float = 0.25,
        **kwargs,
    ) -> None:
        super().__init__(port, baud, **kwargs)
        self.first_channel = first_channel
        self.set_multiple = set_multiple
        self.health_interval_s = health_interval_s
        self.error_counts: dict[str, int] = dict.fromkeys(ERROR_BITS, 0)
        self._rx = bytearray()
        self._query_sent_s: float | None = None
        self._last_query_s = 0.0

    def _encode(self, pulses_us: Sequence[float]) -> bytes:
        return encode_pulses(pulses_us, self.first_channel, self.set_multiple)

    def _handshake(self, timeout_s: float) -> BoardInfo:
        self._rx.clear()
        self._query_sent_s = None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._write(bytes((GET_ERRORS,)))
            if self._read_for(min(0.25, max(0.0, deadline - time.monotonic())), self._got_two):
                self._note_errors(bytes(self._rx[:2]))
                del self._rx[:2]
                return BoardInfo(self.kind, self.port, "Pololu Maestro", None, 6, self.limits)
        raise BoardError(
            f"{self.port}: no answer to Get Errors in {timeout_s:g} s "
            "(is it the Maestro's command port, and in USB Dual Port mode?)"
        )

    def _got_two(self, data: bytes) -> bool:
        self._rx += data
        return len(self._rx) >= 2

    def _note_errors(self, reply: bytes) -> None:
        names = decode_errors(reply)
        for name in names:
            self.error_counts[name] += 1
        self.counters.errors += len(names)
        self.counters.acknowledged += 1  # a Get Errors answer confirms the link

    def _after_write(self) -> None:
        self._rx += self._read_available()
        while len(self._rx) >= 2 and self._query_sent_s is not None:
            self._note_errors(bytes(self._rx[:2]))
            del self._rx[:2]
            self._query_sent_s = None
        now = time.monotonic()
        if self._query_sent_s is not None:
            if now - self._query_sent_s > self.silence_timeout_s:
                raise self._lost(f"no answer to Get Errors for {self.silence_timeout_s:g} s")
        elif now - self._last_query_s >= self.health_interval_s:
            self._write(bytes((GET_ERRORS,)))
            self._query_sent_s = self._last_query_s = now

    def _query_status(self) -> tuple[dict, tuple[int, ...] | None]:
        if self._query_sent_s is None:
            self._write(bytes((GET_ERRORS,)))
            self._query_sent_s = time.monotonic()
        if not self._read_for(0.5, self._got_two):
            raise BoardError(f"{self.port}: no answer to Get Errors")
        self._note_errors(bytes(self._rx[:2]))
        del self._rx[:2]
        self._query_sent_s = None
        return {f"error: {k}": v for k, v in self.error_counts.items()}, None

    def _before_close(self) -> None:
        self._send_pulses(self.limits.neutral_us)
