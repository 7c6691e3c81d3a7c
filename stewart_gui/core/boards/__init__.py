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
from stewart_gui.core.registry import BOARDS

# kind -> factory(port_or_url, baud, **options) returning an unconnected ServoBoard: the one
# table of board kinds (core.registry.BOARDS), in the order the GUI lists them. The simulator is
# registered by its package when imported, on first use (it brings pymunk, which a serial-only
# user need not import).
BoardFactory = Callable[..., ServoBoard]
BOARDS.register("sim", "Simulator", module="stewart_gui.core.sim", description="no hardware")
BOARDS.register(
    "firmware", "Our firmware", FirmwareBoard, description="an Arduino with firmware/stewart_servo"
)
BOARDS.register("maestro", "Pololu Maestro", MaestroBoard, description="Pololu Mini Maestro")
BOARDS.register("ssc32", "Lynxmotion SSC-32", Ssc32Board, description="Lynxmotion SSC-32(U)")


def register_board(kind: str, factory: BoardFactory, label: str | None = None) -> None:
    """Make ``open_board(kind, ...)`` call ``factory(port_or_url, baud, **options)`` (and the GUI
    list it as ``label``)."""
    BOARDS.register(kind, label, factory)


def board_kinds() -> list[str]:
    """The kinds :func:`open_board` knows, sorted."""
    return sorted(BOARDS.names())


def open_board(kind: str, port_or_url: str, baud: int | None = None, **options) -> ServoBoard:
    """Build the driver for ``kind`` on a port or pyserial URL (``loop://``, ``spy://...``).

    The board is not connected yet: call ``connect()`` (it opens the port and waits for the
    board). ``baud=None`` means the driver's default (firmware and Maestro 115200, SSC-32 9600).
    Raises ValueError for an unknown kind.
    """
    try:
        factory = BOARDS.factory(kind)
    except ValueError:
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
