"""Servo boards: the :class:`ServoBoard` contract, our firmware, Pololu Maestro and SSC-32
drivers, port discovery, and :func:`open_board` to pick one by name.

Typical use (the control loop)::

    board = open_board("firmware", "/dev/ttyACM0")   # or "maestro", "ssc32", "loop://", ...
    info = board.connect()                           # waits for the board's HELLO (bounded)
    board.write_pulses([1500] * 6)                   # every tick; clamped to board.limits
    ...
    except BoardDisconnected:                        # unplugged: nothing more is sent
        board.reconnect(timeout_s=0.5)               # bounded; raises until it is back

For the GUI: :func:`list_serial_ports` (refresh by calling it again), ``board.counters``
(sent, acknowledged, errors, clamped, reconnects, disconnects, bytes; plain reads, no I/O),
``board.last_error``, the psygnal events ``board.link_lost(str)`` and
``board.link_restored(BoardInfo)``, and ``read_status()`` (one round trip to the board: call it
from a worker, or at a slow rate). Other kinds (the simulator) plug in with
:func:`register_board`.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable

from stewart_gui.core.boards.base import (
    BoardDisconnected,
    BoardError,
    BoardInfo,
    BoardStatus,
    LinkCounters,
    PulseLimits,
    SerialBoard,
    ServoBoard,
)
from stewart_gui.core.boards.firmware import FirmwareBoard
from stewart_gui.core.boards.maestro import MaestroBoard
from stewart_gui.core.boards.ports import PortInfo, list_serial_ports
from stewart_gui.core.boards.ssc32 import Ssc32Board

# kind -> factory(port_or_url, baud, **options) returning an unconnected ServoBoard.
BoardFactory = Callable[..., ServoBoard]
_KINDS: dict[str, BoardFactory] = {
    "firmware": FirmwareBoard,
    "maestro": MaestroBoard,
    "ssc32": Ssc32Board,
}


# Kinds whose package registers them when imported, loaded on first use (the simulator brings
# pymunk, which a serial-only user need not import).
_LAZY_KINDS = {"sim": "stewart_gui.core.sim"}


def register_board(kind: str, factory: BoardFactory) -> None:
    """Make ``open_board(kind, ...)`` call ``factory(port_or_url, baud, **options)``."""
    _KINDS[kind] = factory


def board_kinds() -> list[str]:
    """The kinds :func:`open_board` knows, sorted."""
    return sorted(set(_KINDS) | set(_LAZY_KINDS))


def open_board(kind: str, port_or_url: str, baud: int | None = None, **options) -> ServoBoard:
    """Build the driver for ``kind`` on a port or pyserial URL (``loop://``, ``spy://...``).

    The board is not connected yet: call ``connect()`` (it opens the port and waits for the
    board). ``baud=None`` means the driver's default (firmware and Maestro 115200, SSC-32 9600).
    Raises ValueError for an unknown kind.
    """
    if kind not in _KINDS and kind in _LAZY_KINDS:
        importlib.import_module(_LAZY_KINDS[kind])
    try:
        factory = _KINDS[kind]
    except KeyError:
        raise ValueError(
            f"unknown board kind {kind!r}; known: {', '.join(board_kinds())}"
        ) from None
    return factory(port_or_url, baud, **options)


__all__ = [
    "BoardDisconnected",
    "BoardError",
    "BoardInfo",
    "BoardStatus",
    "FirmwareBoard",
    "LinkCounters",
    "MaestroBoard",
    "PortInfo",
    "PulseLimits",
    "SerialBoard",
    "ServoBoard",
    "Ssc32Board",
    "board_kinds",
    "list_serial_ports",
    "open_board",
    "register_board",
]
