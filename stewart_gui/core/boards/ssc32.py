"""Lynxmotion SSC-32 / SSC-32U driver (ASCII, SSC-32 manual "Servo Move or Group Move").

A group move is ``#<ch>P<µs>`` for each servo then ``T<ms>`` and a carriage return: all servos
arrive together after T ms. ``VER\\r`` answers the firmware version; ``Q\\r`` answers ``.`` when
the last move is done and ``+`` while it is still moving. Pulses are 500..2500 µs, whole µs.
The SSC-32 has no failsafe of its own: it holds the last pulse forever, so :meth:`close` eases
to neutral and the host's link checks (a Q every ``health_interval_s``) find a lost board.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence

from stewart_gui.core.boards.base import BoardError, BoardInfo, SerialBoard

MIN_US = 500
MAX_US = 2500


def encode_pulses(
    pulses_us: Sequence[float], channels: Sequence[int] = range(6), time_ms: int | None = 20
) -> bytes:
    """ASCII group move, e.g. ``b"#0P1500#1P1500#2P1500#3P1500#4P1500#5P1500T20\\r"``.

    ``time_ms=None`` leaves out the T (full speed). Raises ValueError for pulses outside
    500..2500 µs or a channel outside 0..31.
    """
    values = list(pulses_us)
    chans = list(channels)
    if len(values) != len(chans):
        raise ValueError(f"{len(values)} pulses for {len(chans)} channels")
    parts = []
    for ch, v in zip(chans, values):
        if not 0 <= ch <= 31:
            raise ValueError(f"SSC-32 channel {ch} is outside 0..31")
        if math.isnan(v) or not MIN_US <= v <= MAX_US:
            raise ValueError(f"pulse {v} µs is outside the SSC-32's {MIN_US}..{MAX_US} µs")
        parts.append(f"#{ch}P{round(v)}")
    if time_ms is not None:
        if not 0 <= time_ms <= 65535:
            raise ValueError(f"move time {time_ms} ms is outside 0..65535 ms")
        parts.append(f"T{int(time_ms)}")
    return ("".join(parts) + "\r").encode("ascii")


class Ssc32Board(SerialBoard):
    """A Lynxmotion SSC-32 or SSC-32U (factory baud 9600: about 21 six-servo moves per second;
    set 115200 on the board for about 250)."""

    kind = "ssc32"
    default_baud = 9600

    def __init__(
        self,
        port: str,
        baud: int | None = None,
        *,
        channels: Sequence[int] = range(6),
        move_time_ms: int | None = 20,
        close_time_ms: int = 1000,
        health_interval_s: float = 0.25,
        **kwargs,
    ) -> None:
        super().__init__(port, baud, **kwargs)
        self.channels = tuple(channels)
        self.move_time_ms = move_time_ms
        self.close_time_ms = close_time_ms
        self.health_interval_s = health_interval_s
        self.moving_replies = {".": 0, "+": 0}
        self._rx = bytearray()
        self._query_sent_s: float | None = None
        self._last_query_s = 0.0

    def _encode(self, pulses_us: Sequence[float]) -> bytes:
        return encode_pulses(pulses_us, self.channels, self.move_time_ms)

    def _handshake(self, timeout_s: float) -> BoardInfo:
        self._rx.clear()
        self._query_sent_s = None
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            self._write(b"VER\r")
            if self._read_for(min(0.5, max(0.0, deadline - time.monotonic())), self._got_line):
                line, _, rest = bytes(self._rx).partition(b"\r")
                self._rx = bytearray(rest)
                version = line.decode("ascii", "replace").strip()
                return BoardInfo(
                    self.kind, self.port, version, None, len(self.channels), self.limits
                )
        raise BoardError(
            f"{self.port}: no answer to VER in {timeout_s:g} s "
            f"(wrong port, or the board is not at {self.baud} baud?)"
        )

    def _got_line(self, data: bytes) -> bool:
        self._rx += data
        return b"\r" in self._rx

    def _take_q(self) -> bool:
        """Consume one Q answer if there is one."""
        for i, b in enumerate(self._rx):
            ch = chr(b)
            if ch in self.moving_replies:
                self.moving_replies[ch] += 1
                self.counters.acknowledged += 1
                del self._rx[: i + 1]
                return True
        if len(self._rx) > 64:  # noise: keep the buffer bounded
            self.counters.errors += 1
            self._rx.clear()
        return False

    def _after_write(self) -> None:
        self._rx += self._read_available()
        if self._query_sent_s is not None and self._take_q():
            self._query_sent_s = None
        now = time.monotonic()
        if self._query_sent_s is not None:
            if now - self._query_sent_s > self.silence_timeout_s:
                raise self._lost(f"no answer to Q for {self.silence_timeout_s:g} s")
        elif now - self._last_query_s >= self.health_interval_s:
            self._write(b"Q\r")
            self._query_sent_s = self._last_query_s = now

    def _query_status(self) -> tuple[dict, tuple[int, ...] | None]:
        if self._query_sent_s is None:
            self._write(b"Q\r")
            self._query_sent_s = time.monotonic()

        def take(data: bytes) -> bool:
            self._rx.extend(data)
            return self._take_q()

        if not self._read_for(0.5, take):
            raise BoardError(f"{self.port}: no answer to Q")
        self._query_sent_s = None
        return {
            "moves_done": self.moving_replies["."],
            "moves_in_progress": self.moving_replies["+"],
        }, None

    def _before_close(self) -> None:
        clamped, _ = self.limits.clamp(self.limits.neutral_us)
        self._write(encode_pulses(clamped, self.channels, self.close_time_ms))
