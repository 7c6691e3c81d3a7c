"""What every servo board offers, and the serial link they share.

:class:`ServoBoard` is the contract the loop and the GUI use. :class:`SerialBoard` holds what our
firmware, the Maestro and the SSC-32 drivers share: opening a port or a pyserial URL, clamping to
the limits before anything is encoded, pacing writes to what the baud rate can carry, turning an
unplugged cable (``SerialException``/``OSError``) into :class:`BoardDisconnected`, reconnecting to
the same device (re-enumerated: it may come back under another name), and counting everything.
"""

from __future__ import annotations

import itertools
import math
import numbers
import threading
import time
from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol, runtime_checkable

import numpy as np
import serial
from psygnal import Signal

from stewart_gui.core.boards import ports

CHANNELS = 6
_POLL_S = 0.02  # longest a single read blocks while waiting for a reply


class BoardError(Exception):
    """The board did something unexpected (no reply, wrong protocol, refused a setting)."""


class PulseError(BoardError, ValueError):
    """Pulses that are not six numbers (a dict, a string, five values, inf...): refused before
    anything is encoded or sent. Also a ValueError, as it always was."""


def check_pulses(pulses_us: Iterable[float], count: int = CHANNELS) -> list[float]:
    """``pulses_us`` as ``count`` floats, or :class:`PulseError` saying what is wrong.

    Accepts a list, tuple or numpy array of real numbers; NaN is kept (the limits turn it into
    neutral); refuses strings, mappings, sets, booleans, infinities and the wrong length.
    """
    if isinstance(pulses_us, (str, bytes, bytearray, Mapping, set, frozenset)):
        raise PulseError(f"pulses must be {count} numbers, not a {type(pulses_us).__name__}")
    try:
        values = list(itertools.islice(iter(pulses_us), count + 1))
    except TypeError:
        raise PulseError(
            f"pulses must be {count} numbers, not a {type(pulses_us).__name__}"
        ) from None
    if len(values) != count:
        got = f"more than {count}" if len(values) > count else str(len(values))
        raise PulseError(f"expected {count} pulse widths, got {got}")
    out: list[float] = []
    for ch, v in enumerate(values):
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, numbers.Real):
            raise PulseError(f"pulse {ch} is {v!r}, not a number of µs")
        f = float(v)
        if math.isinf(f):
            raise PulseError(f"pulse {ch} is {f} µs")
        out.append(f)
    return out


class BoardDisconnected(BoardError):
    """The link is gone (unplugged, port vanished, silent for too long). Nothing more is sent
    until :meth:`ServoBoard.reconnect` (or ``connect``) succeeds."""


@dataclass(frozen=True)
class PulseLimits:
    """Per-servo pulse limits in µs; nothing past ``min_us``..``max_us`` is ever sent."""

    min_us: tuple[float, ...] = (1000.0,) * CHANNELS
    neutral_us: tuple[float, ...] = (1500.0,) * CHANNELS
    max_us: tuple[float, ...] = (2000.0,) * CHANNELS

    def __post_init__(self) -> None:
        for name in ("min_us", "neutral_us", "max_us"):
            try:
                values = tuple(check_pulses(getattr(self, name)))
            except PulseError as exc:
                raise ValueError(f"{name}: {exc}") from None
            object.__setattr__(self, name, values)
        for ch, (lo, mid, hi) in enumerate(zip(self.min_us, self.neutral_us, self.max_us)):
            if not (lo <= mid <= hi) or any(math.isnan(v) for v in (lo, mid, hi)):
                raise ValueError(
                    f"servo {ch}: limits need min <= neutral <= max, got {lo}, {mid}, {hi} µs"
                )

    @classmethod
    def uniform(
        cls, min_us: float = 1000, neutral_us: float = 1500, max_us: float = 2000
    ) -> PulseLimits:
        """The same limits for all six servos."""
        return cls((min_us,) * CHANNELS, (neutral_us,) * CHANNELS, (max_us,) * CHANNELS)

    @classmethod
    def from_calibration(cls, calibration) -> PulseLimits:
        """The limits of a :class:`stewart_gui.core.servo.ServoCalibrationSet`."""
        servos = calibration.servos
        return cls(
            tuple(s.min_us for s in servos),
            tuple(s.neutral_us for s in servos),
            tuple(s.max_us for s in servos),
        )

    def clamp(self, pulses_us: Sequence[float]) -> tuple[list[float], int]:
        """``(pulses within the limits, how many had to be clamped)``; NaN goes to neutral.

        Raises :class:`PulseError` (a BoardError and a ValueError) unless there are exactly
        six numbers (see :func:`check_pulses`).
        """
        values = check_pulses(pulses_us)
        out, clamped = [], 0
        for v, lo, mid, hi in zip(values, self.min_us, self.neutral_us, self.max_us):
            if math.isnan(v):
                v, clamped = mid, clamped + 1
            elif v < lo or v > hi:
                v, clamped = min(max(v, lo), hi), clamped + 1
            out.append(v)
        return out, clamped


@dataclass(frozen=True)
class BoardInfo:
    """What :meth:`ServoBoard.connect` learned about the board."""

    kind: str
    port: str
    firmware: str = ""
    protocol: int | None = None
    channels: int = CHANNELS
    limits: PulseLimits = field(default_factory=PulseLimits)
    watchdog_ms: int | None = None


@dataclass
class LinkCounters:
    """Host-side counts of one board's link, cumulative over reconnects."""

    sent: int = 0  # pulse commands written
    acknowledged: int = 0  # ... that the board confirmed (our firmware only)
    errors: int = 0  # bad replies, error bits, missing acks, link losses
    clamped: int = 0  # pulse values the host clamped before sending
    reconnects: int = 0
    disconnects: int = 0
    bytes_out: int = 0
    bytes_in: int = 0


@dataclass(frozen=True)
class BoardStatus:
    """A snapshot for the GUI: the link, the host's counters and what the board reports."""

    kind: str
    port: str
    connected: bool
    counters: LinkCounters
    board: dict = field(default_factory=dict)  # the board's own counters and flags, by name
    outputs_us: tuple[int, ...] | None = None  # what the board drives now, if it can tell
    last_error: str = ""


@runtime_checkable
class ServoBoard(Protocol):
    """A board that drives six servos. Pulses are µs; a lost link raises BoardDisconnected.

    The serial drivers (:class:`SerialBoard`) add ``reconnect(timeout_s)``, a pure
    ``encode_pulses(pulses_us) -> bytes``, ``counters`` and the ``link_lost`` /
    ``link_restored`` events.
    """

    @property
    def connected(self) -> bool: ...

    def connect(self) -> BoardInfo: ...
    def write_pulses(self, pulses_us: Sequence[float]) -> None: ...
    def read_status(self) -> BoardStatus: ...
    def neutral(self) -> None: ...
    def close(self) -> None: ...


SerialFactory = Callable[..., serial.SerialBase]


class SerialBoard:
    """Shared serial plumbing for the drivers (subclasses fill in the protocol).

    Parameters
    ----------
    port : str
        A device (``/dev/ttyACM0``, ``COM3``) or a pyserial URL (``loop://``, ``spy://...``).
    baud : int, optional
        Defaults to the driver's ``default_baud``.
    limits : PulseLimits, optional
        Per-servo limits (default 1000..2000 µs, neutral 1500 µs, or what the board reports).
    hello_timeout_s : float
        How long :meth:`connect` waits for the board to answer (opening resets most Arduinos).
    write_timeout_s : float
        A write that cannot finish in this time means the link is gone.
    silence_timeout_s : float
        No reply at all for this long while we keep sending means the link is gone.
    max_rate_hz : float, optional
        Cap on pulse updates per second (e.g. the servos' frame rate); the baud rate caps it too.
    """

    kind = "serial"
    default_baud = 115200
    link_lost = Signal(str)  # why (the GUI shows it)
    link_restored = Signal(object)  # the BoardInfo after a reconnect

    def __init__(
        self,
        port: str,
        baud: int | None = None,
        *,
        limits: PulseLimits | None = None,
        hello_timeout_s: float = 3.0,
        write_timeout_s: float = 0.5,
        silence_timeout_s: float = 1.0,
        max_rate_hz: float | None = None,
        serial_factory: SerialFactory = serial.serial_for_url,
    ) -> None:
        self.port = port
        self.baud = int(baud or self.default_baud)
        self.limits = limits or PulseLimits()
        self._user_limits = limits is not None
        self.hello_timeout_s = hello_timeout_s
        self.write_timeout_s = write_timeout_s
        self.silence_timeout_s = silence_timeout_s
        self.max_rate_hz = max_rate_hz
        self.counters = LinkCounters()
        self.last_error = ""
        self.info: BoardInfo | None = None
        self._serial_factory = serial_factory
        self._ser: serial.SerialBase | None = None
        self._ready = False  # the board answered on the open port
        self._identity: ports.PortIdentity | None = None
        self._lock = threading.RLock()
        self._next_send_s = 0.0
        self._last_rx_s = 0.0

    # -- the contract -------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        """True once the board has answered; False after a loss until a reconnect succeeds."""
        return self._ser is not None and self._ready

    def connect(self) -> BoardInfo:
        """Open the port, wait for the board to answer, and return what it said.

        Raises BoardDisconnected if the port cannot be opened, BoardError if the board does not
        answer in ``hello_timeout_s`` or speaks another protocol.
        """
        with self._lock:
            return self._open_and_handshake(self.port, self.hello_timeout_s)

    def reconnect(self, timeout_s: float = 1.0) -> BoardInfo:
        """Find the same device again (by USB identity: its name may have changed), reopen it
        and send neutral before anything else. Bounded by about ``timeout_s``; call it again
        while it raises (a port that opened but whose board has not answered yet stays open
        between calls, so an Arduino's bootloader is not reset over and over).

        Raises BoardDisconnected if it is not back yet.
        """
        with self._lock:
            if self._ser is None or self._ready:
                self._drop_port()
                port = ports.find_device(self._identity, self.port)
                if port is None:
                    raise BoardDisconnected(f"{self.port}: not plugged in")
                self._open(port)
                self.port = port
            try:
                info = self._handshake_open_port(timeout_s)
            except BoardDisconnected:
                raise
            except BoardError as exc:
                raise BoardDisconnected(f"{self.port}: {exc}") from exc  # port stays open
            self.counters.reconnects += 1
            self._send_pulses(self.limits.neutral_us)
        self.link_restored.emit(info)
        return info

    def write_pulses(self, pulses_us: Sequence[float]) -> None:
        """Send six pulse widths (µs), clamped to the limits first.

        Blocks at most one frame's wire time when called faster than the link carries.
        Raises BoardDisconnected if the link is gone, :class:`PulseError` (a BoardError) for
        anything but six numbers, before anything is sent.
        """
        values = check_pulses(pulses_us)  # refused before anything, even a re-handshake
        with self._lock:
            self._require_link()
            self._send_pulses(values)

    def neutral(self) -> None:
        """Every servo to its neutral pulse."""
        self.write_pulses(self.limits.neutral_us)

    def read_status(self) -> BoardStatus:
        """Counters and, where the board can tell, its own state. Never raises for a lost link:
        the status then says ``connected=False``."""
        with self._lock:
            board: dict = {}
            outputs = None
            if self.connected:
                try:
                    board, outputs = self._query_status()
                except BoardError as exc:
                    self.last_error = str(exc)
            return BoardStatus(
                self.kind,
                self.port,
                self.connected,
                replace(self.counters),
                board,
                outputs,
                self.last_error,
            )

    def close(self) -> None:
        """Stop sending and release the port (drivers whose board has no failsafe of its own
        send neutral first)."""
        with self._lock:
            if self.connected:
                try:
                    self._before_close()
                except BoardError:
                    pass
            self._drop_port()

    def encode_pulses(self, pulses_us: Sequence[float]) -> bytes:
        """The exact bytes :meth:`write_pulses` would send for these pulses (pure, no I/O)."""
        clamped, _ = self.limits.clamp(pulses_us)
        return self._encode(clamped)

    def __enter__(self) -> SerialBoard:
        self.connect()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- for subclasses ----------------------------------------------------------------------

    def _handshake(self, timeout_s: float) -> BoardInfo:
        raise NotImplementedError

    def _encode(self, pulses_us: Sequence[float]) -> bytes:
        raise NotImplementedError

    def _after_write(self) -> None:
        """Read whatever replies arrived (non-blocking) and check the link is alive."""

    def _query_status(self) -> tuple[dict, tuple[int, ...] | None]:
        return {}, None

    def _before_close(self) -> None:
        pass

    def _send_pulses(self, pulses_us: Sequence[float]) -> None:
        clamped, n = self.limits.clamp(pulses_us)
        frame = self._encode(clamped)
        self.counters.clamped += n
        self._pace(len(frame))
        self._write(frame)
        self.counters.sent += 1
        self._after_write()

    # -- plumbing ----------------------------------------------------------------------------

    def _open_and_handshake(self, port: str, timeout_s: float) -> BoardInfo:
        self._drop_port()
        self._open(port)
        try:
            return self._handshake_open_port(timeout_s)
        except BoardError:
            self._drop_port()
            raise

    def _open(self, port: str) -> None:
        try:
            self._ser = self._serial_factory(
                port, baudrate=self.baud, timeout=_POLL_S, write_timeout=self.write_timeout_s
            )
        except (serial.SerialException, OSError, ValueError) as exc:
            self._ser = None
            raise BoardDisconnected(f"cannot open {port}: {exc}") from exc
        self._identity = self._identity or ports.identify(port)
        self._drain()

    def _handshake_open_port(self, timeout_s: float) -> BoardInfo:
        self._last_rx_s = time.monotonic()
        info = self._handshake(timeout_s)
        self._ready = True
        self._last_rx_s = time.monotonic()
        self.info = info
        return info

    def _require_link(self) -> None:
        if not self.connected:
            raise BoardDisconnected(self.last_error or f"{self.port}: not connected")

    def _require_port(self) -> None:
        if self._ser is None:
            raise BoardDisconnected(self.last_error or f"{self.port}: not open")

    def _lost(self, why: str) -> BoardDisconnected:
        """Note the loss, release the port and return the exception for the caller to raise."""
        was_connected = self.connected
        self.last_error = f"{self.port}: {why}"
        self.counters.errors += 1
        self._drop_port()
        if was_connected:
            self.counters.disconnects += 1
            self.link_lost.emit(self.last_error)
        return BoardDisconnected(self.last_error)

    def _drop_port(self) -> None:
        ser, self._ser, self._ready = self._ser, None, False
        if ser is not None:
            try:
                ser.close()
            except (serial.SerialException, OSError):
                pass

    def _drain(self) -> None:
        """Throw away whatever is waiting (a bootloader's noise, stale replies)."""
        self._read_available()

    def _write(self, data: bytes) -> None:
        self._require_port()
        assert self._ser is not None
        try:
            self._ser.write(data)
        except (serial.SerialException, OSError) as exc:
            raise self._lost(f"write failed: {exc}") from exc
        self.counters.bytes_out += len(data)

    def _read_available(self) -> bytes:
        self._require_port()
        assert self._ser is not None
        try:
            waiting = self._ser.in_waiting
            data = self._ser.read(waiting) if waiting else b""
        except (serial.SerialException, OSError) as exc:
            raise self._lost(f"read failed: {exc}") from exc
        if data:
            self.counters.bytes_in += len(data)
            self._last_rx_s = time.monotonic()
        return data

    def _read_for(self, timeout_s: float, until: Callable[[bytes], bool]) -> bool:
        """Read replies for up to ``timeout_s`` until ``until(new_bytes)`` says done."""
        deadline = time.monotonic() + timeout_s
        while True:
            data = self._read_available()
            if data and until(data):
                return True
            remaining = deadline - time.monotonic()
            if remaining <= 0:
                return False
            # Wait for one byte without spinning (reads block up to _POLL_S).
            assert self._ser is not None  # _read_available() raised if the port closed
            try:
                first = self._ser.read(1)
            except (serial.SerialException, OSError) as exc:
                raise self._lost(f"read failed: {exc}") from exc
            if first:
                self.counters.bytes_in += 1
                self._last_rx_s = time.monotonic()
                if until(first):
                    return True

    def _check_silence(self) -> None:
        if time.monotonic() - self._last_rx_s > self.silence_timeout_s:
            raise self._lost(f"no reply for {self.silence_timeout_s:g} s")

    def _pace(self, frame_len: int) -> None:
        """Keep to what the wire carries (10 bits a byte) and to ``max_rate_hz``."""
        interval = frame_len * 10 / self.baud
        if self.max_rate_hz:
            interval = max(interval, 1.0 / self.max_rate_hz)
        now = time.monotonic()
        wait = self._next_send_s - now
        if wait > 0:
            time.sleep(wait)
            now += wait
        self._next_send_s = max(now, self._next_send_s) + interval
