"""Driver for our own firmware (``firmware/``): binary frames, CRC-16, every command acknowledged.

The board arms only after our HELLO, clamps every pulse to its limits itself, and eases the
servos to neutral when no command arrives for its watchdog time (250 ms by default), so the host
stopping (or crashing) is safe. Up to ``window`` commands may wait for their ACK at once; acks
are collected without blocking after each write.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from collections.abc import Sequence

from stewart_gui.core.boards import protocol as p
from stewart_gui.core.boards.base import (
    BoardDisconnected,
    BoardError,
    BoardInfo,
    PulseLimits,
    SerialBoard,
)


class FirmwareBoard(SerialBoard):
    """Our Arduino firmware (PCA9685 or Servo pins), or the virtual board over a pty.

    Parameters (beyond :class:`SerialBoard`'s)
    ----------
    watchdog_ms : int, optional
        Sent to the board at connect; default: keep the board's (250 ms).
    window : int
        Commands allowed in flight without an ACK before a write waits for one.
    ack_timeout_s : float
        How long a write waits for an ACK when the window is full.
    """

    kind = "firmware"
    default_baud = 115200

    def __init__(
        self,
        port: str,
        baud: int | None = None,
        *,
        watchdog_ms: int | None = None,
        window: int = 8,
        ack_timeout_s: float = 0.2,
        **kwargs,
    ) -> None:
        super().__init__(port, baud, **kwargs)
        self.watchdog_ms = watchdog_ms
        self.window = window
        self.ack_timeout_s = ack_timeout_s
        self.board_errors: dict[str, int] = {
            "clamped": 0,
            "not_armed": 0,
            "refused": 0,
            "board_resets": 0,
            "bad_crc_in": 0,
            "bad_in": 0,
            "driver_faults": 0,
        }
        self._decoder = p.FrameDecoder()
        self._seq = 0
        self._pending: OrderedDict[int, float] = OrderedDict()  # seq -> time sent
        self._rearm = False
        self._in_handshake = False
        self._driver_fault = False  # an ACK said the servo driver did not take the pulses

    # -- encoding ---------------------------------------------------------------------------

    def _encode(self, pulses_us: Sequence[float]) -> bytes:
        return p.encode_pulses(pulses_us, self._peek_seq())

    def _peek_seq(self) -> int:
        # 1..255: seq 0 is the board's own (its boot announcement).
        return self._seq % 255 + 1

    def _next_seq(self) -> int:
        self._seq = self._peek_seq()
        return self._seq

    # -- handshake --------------------------------------------------------------------------

    def _handshake(self, timeout_s: float) -> BoardInfo:
        self._in_handshake = True
        try:
            return self._hello(timeout_s)
        finally:
            self._in_handshake = False

    def _hello(self, timeout_s: float) -> BoardInfo:
        """HELLO until the board answers (an Arduino sits in its bootloader for a while after
        the port opens), then push our limits and watchdog if we have them."""
        self._decoder = p.FrameDecoder()
        self._pending.clear()
        deadline = time.monotonic() + timeout_s
        reply = None
        while reply is None:
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                raise BoardError(
                    f"{self.port}: no HELLO from the board in {timeout_s:g} s "
                    f"(wrong port, wrong baud, or not our firmware?)"
                )
            seq = self._next_seq()
            self._write(p.encode_hello(seq))
            msg = self._wait_reply(p.MSG_HELLO_REPLY, seq, min(remaining, 0.25))
            if msg is not None:
                reply = self._parse_hello(msg.payload)
        faults = p.describe_faults(reply.flags)
        if faults:
            raise BoardError(f"{self.port}: {faults}: check its wiring and power")
        self._driver_fault = False
        if self._user_limits:
            try:
                frame = p.encode_set_limits(
                    self.limits.min_us, self.limits.neutral_us, self.limits.max_us, self._next_seq()
                )
            except ValueError as exc:
                raise BoardError(f"{self.port}: limits the firmware cannot take: {exc}") from None
            self._command(frame, "limits")
        else:
            self.limits = PulseLimits(reply.min_us, reply.neutral_us, reply.max_us)
        watchdog_ms = reply.watchdog_ms
        if self.watchdog_ms is not None and self.watchdog_ms != reply.watchdog_ms:
            self._command(p.encode_set_watchdog(self.watchdog_ms, self._next_seq()), "watchdog")
            watchdog_ms = self.watchdog_ms
        self._rearm = False
        return BoardInfo(
            self.kind,
            self.port,
            f"stewart-servo {reply.firmware}",
            reply.protocol,
            reply.channels,
            self.limits,
            watchdog_ms,
        )

    def _parse_hello(self, payload: bytes) -> p.HelloReply:
        if payload and payload[0] != p.PROTOCOL_VERSION:
            raise BoardError(
                f"{self.port}: firmware speaks protocol {payload[0]}, "
                f"this program {p.PROTOCOL_VERSION}: reflash the firmware (stewart-gui flash)"
            )
        try:
            return p.parse_hello_reply(payload)
        except p.MalformedReply as exc:
            raise BoardError(f"{self.port}: malformed reply from the board: {exc}") from None

    def _command(self, frame: bytes, what: str) -> None:
        """Send a setting and insist on a clean ACK."""
        seq = frame_seq(frame)
        self._write(frame)
        msg = self._wait_reply(p.MSG_ACK, seq, self.ack_timeout_s * 5)
        if msg is None:
            raise BoardError(f"{self.port}: no ACK for the {what} setting")
        try:
            ack = p.parse_ack(msg.payload)
        except p.MalformedReply as exc:
            raise BoardError(f"{self.port}: malformed reply from the board: {exc}") from None
        if ack.errors & ~p.ERR_CLAMPED:
            self.board_errors["refused"] += 1
            raise BoardError(
                f"{self.port}: the board refused the {what} setting (error bits 0x{ack.errors:02x})"
            )

    # -- replies ----------------------------------------------------------------------------

    def _take(self, data: bytes) -> list[p.Message]:
        """Decode, handle ACKs and resets; return the other messages."""
        before = (self._decoder.bad_crc, self._decoder.bad_frames)
        msgs = self._decoder.feed(data)
        self.board_errors["bad_crc_in"] = self._decoder.bad_crc
        self.board_errors["bad_in"] = self._decoder.bad_frames
        self.counters.errors += (self._decoder.bad_crc - before[0]) + (
            self._decoder.bad_frames - before[1]
        )
        others = []
        for msg in msgs:
            if msg.msg_type == p.MSG_ACK and len(msg.payload) == p.ACK_LEN:
                ack = p.parse_ack(msg.payload)
                if ack.acked_type == p.MSG_SET_PULSES and msg.seq in self._pending:
                    del self._pending[msg.seq]
                    if ack.errors & p.ERR_NOT_ARMED:
                        # The board restarted (a brown-out, a reset): it must hear HELLO again.
                        self.board_errors["not_armed"] += 1
                        self.counters.errors += 1
                        self._rearm = True
                    else:
                        self.counters.acknowledged += 1
                    if ack.errors & p.ERR_CLAMPED:
                        self.board_errors["clamped"] += ack.clamped_mask.bit_count()
                    if ack.errors & p.ERR_DRIVER:
                        self.board_errors["driver_faults"] += 1
                        self._driver_fault = True
                    continue
            elif msg.msg_type == p.MSG_HELLO_REPLY and msg.seq == 0 and not self._in_handshake:
                # Its boot announcement: expected while we handshake (opening the port resets
                # an Arduino: the handshake then says HELLO at once), a reset (brown-out?)
                # if it comes later.
                self.board_errors["board_resets"] += 1
                self._rearm = True
                continue
            others.append(msg)
        return others

    def _wait_reply(self, msg_type: int, seq: int, timeout_s: float) -> p.Message | None:
        """The reply ``(msg_type, seq)``, or None after ``timeout_s`` or a boot announcement."""
        found: list[p.Message] = []
        announced = False

        def done(data: bytes) -> bool:
            nonlocal announced
            for msg in self._take(data):
                if msg.msg_type == msg_type and msg.seq == seq:
                    found.append(msg)
                announced = announced or (msg.msg_type == p.MSG_HELLO_REPLY and msg.seq == 0)
            return bool(found) or announced

        self._read_for(timeout_s, done)
        return found[0] if found else None

    def _collect_acks(self, block_s: float) -> None:
        if block_s > 0:
            self._read_for(block_s, lambda data: (self._take(data), not self._full())[1])
        else:
            self._take(self._read_available())

    def _full(self) -> bool:
        return len(self._pending) >= self.window

    # -- sending ----------------------------------------------------------------------------

    def _send_pulses(self, pulses_us: Sequence[float]) -> None:
        if self._driver_fault:
            # The board itself is fine, but nothing reaches the servos: as good as no link.
            # reconnect() succeeds once the board reports the driver healthy again.
            self._driver_fault = False
            raise self._lost(
                f"the servo driver stopped taking pulses (not found on I2C at "
                f"0x{p.PCA9685_ADDRESS:02x}, or its bus is stuck): check its wiring and power"
            )
        if self._rearm:
            try:
                self.info = self._handshake(self.ack_timeout_s * 5)
            except BoardDisconnected:
                raise
            except BoardError as exc:
                raise self._lost(f"board reset and did not answer again: {exc}") from exc
            self._send_one(self.limits.neutral_us)  # after a reset: neutral before anything else
        self._send_one(pulses_us)

    def _send_one(self, pulses_us: Sequence[float]) -> None:
        self._collect_acks(0)
        if self._full():
            self._collect_acks(self.ack_timeout_s)
            if self._full():
                # The board is not answering: count the oldest as lost and carry on, unless
                # it has been silent long enough to call the link dead.
                self._check_silence()
                self._pending.popitem(last=False)
                self.counters.errors += 1
        super()._send_pulses(pulses_us)
        seq = self._next_seq()  # the one _encode just used
        self._pending[seq] = time.monotonic()
        self._pending.move_to_end(seq)

    def _pace(self, frame_len: int) -> None:
        """Keep to the wire's rate on average, but catch up after a late wake-up (a loaded
        host oversleeps): up to a window of frames may go at once, since the ACK window, not
        the pacing, is what bounds the frames the board has not yet answered. With
        ``max_rate_hz`` set, the plain cap applies."""
        if self.max_rate_hz:
            super()._pace(frame_len)
            return
        interval = frame_len * 10 / self.baud
        now = time.monotonic()
        self._next_send_s = max(self._next_send_s, now - self.window * interval)
        wait = self._next_send_s - now
        if wait > 0:
            time.sleep(wait)
        self._next_send_s += interval

    def flush(self, timeout_s: float = 0.5) -> bool:
        """Wait until every command sent so far is acknowledged; True if they all were."""
        with self._lock:
            self._require_link()
            if self._pending:
                self._read_for(timeout_s, lambda data: (self._take(data), not self._pending)[1])
            return not self._pending

    def _query_status(self) -> tuple[dict, tuple[int, ...] | None]:
        seq = self._next_seq()
        self._write(p.encode_get_status(seq))
        msg = self._wait_reply(p.MSG_STATUS, seq, self.ack_timeout_s * 2)
        if msg is None:
            raise BoardError(f"{self.port}: no STATUS reply")
        try:
            s = p.parse_status(msg.payload)
        except p.MalformedReply as exc:
            raise BoardError(f"{self.port}: malformed reply from the board: {exc}") from None
        board = {
            "frames_good": s.frames_good,
            "frames_bad_crc": s.frames_bad_crc,
            "frames_bad": s.frames_bad,
            "clamped": s.clamped,
            "watchdog_trips": s.watchdog_trips,
            "uptime_ms": s.uptime_ms,
            "watchdog_ms": s.watchdog_ms,
            "armed": bool(s.flags & p.FLAG_ARMED),
            "driving": bool(s.flags & p.FLAG_DRIVING),
            "watchdog_tripped": bool(s.flags & p.FLAG_WATCHDOG),
            "driver_missing": bool(s.flags & p.FLAG_DRIVER_MISSING),
            "bus_timeout": bool(s.flags & p.FLAG_BUS_TIMEOUT),
            "faults": p.describe_faults(s.flags),
            **{f"host_{k}": v for k, v in self.board_errors.items()},
        }
        return board, tuple(s.outputs_us)

    # _before_close: nothing; the board's watchdog eases the servos to neutral by itself.


def frame_seq(frame: bytes) -> int:
    """The sequence number inside a wire frame we built."""
    return p.decode_all(frame)[0].seq
