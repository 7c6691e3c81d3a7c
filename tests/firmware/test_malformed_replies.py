"""Replies whose CRC is right but whose payload is not: a clear BoardError, never a ValueError
or a traceback. The far end is a small responder on a real pseudo-terminal."""

from __future__ import annotations

import os
import select
import struct
import threading
import tty

import pytest

from stewart_gui.core.boards import BoardError, FirmwareBoard
from stewart_gui.core.boards import protocol as p


def hello_payload(version: int = p.PROTOCOL_VERSION, flags: int = 0) -> bytes:
    limits = struct.pack("<18H", *[1000, 1500, 2000] * 6)
    body = bytes((version, 2, 0, 6)) + struct.pack("<H", 250) + limits
    return body + bytes((flags,)) if version == p.PROTOCOL_VERSION else body


class Responder:
    """Answers each frame the host sends with ``answer(msg) -> payload | None``."""

    def __init__(self, answer) -> None:
        self.answer = answer
        self.master, slave = os.openpty()
        tty.setraw(slave)
        self.port = os.ttyname(slave)
        self._slave = slave
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._serve, daemon=True)
        self._thread.start()

    def _serve(self) -> None:
        dec = p.FrameDecoder()
        while not self._stop.is_set():
            if not select.select([self.master], [], [], 0.01)[0]:
                continue
            try:
                data = os.read(self.master, 4096)
            except OSError:
                return
            for msg in dec.feed(data):
                reply = self.answer(msg)
                if reply is not None:
                    os.write(self.master, p.encode_frame(reply[0], msg.seq, reply[1]))

    def close(self) -> None:
        self._stop.set()
        self._thread.join(1)
        os.close(self.master)
        os.close(self._slave)


@pytest.fixture
def responder():
    made: list[Responder] = []

    def make(answer) -> Responder:
        made.append(Responder(answer))
        return made[-1]

    yield make
    for r in made:
        r.close()


def test_short_hello_reply_is_a_board_error(responder):
    r = responder(lambda m: (p.MSG_HELLO_REPLY, hello_payload()[:10]))
    with pytest.raises(BoardError, match="malformed reply .* HELLO reply of 10 bytes"):
        FirmwareBoard(r.port, hello_timeout_s=1).connect()


def test_empty_hello_reply_is_a_board_error(responder):
    r = responder(lambda m: (p.MSG_HELLO_REPLY, b""))
    with pytest.raises(BoardError, match="malformed"):
        FirmwareBoard(r.port, hello_timeout_s=1).connect()


def test_older_firmware_is_told_to_reflash_not_misparsed(responder):
    r = responder(lambda m: (p.MSG_HELLO_REPLY, hello_payload(version=1)))
    with pytest.raises(BoardError, match="protocol 1, this program 2: reflash"):
        FirmwareBoard(r.port, hello_timeout_s=1).connect()


def test_short_status_reply_is_a_board_error_in_the_status(responder):
    def answer(msg):
        if msg.msg_type == p.MSG_HELLO:
            return p.MSG_HELLO_REPLY, hello_payload()
        if msg.msg_type == p.MSG_GET_STATUS:
            return p.MSG_STATUS, b"\x01\x02\x03"
        return None

    r = responder(answer)
    board = FirmwareBoard(r.port, hello_timeout_s=1)
    board.connect()
    with pytest.raises(BoardError, match="malformed reply .* STATUS of 3 bytes"):
        board._query_status()
    status = board.read_status()  # the public call reports it and does not raise
    assert "STATUS of 3 bytes" in status.last_error and status.board == {}
    board.close()


def test_driver_fault_in_hello_refuses_the_connection(responder):
    r = responder(lambda m: (p.MSG_HELLO_REPLY, hello_payload(flags=p.FLAG_DRIVER_MISSING)))
    board = FirmwareBoard(r.port, hello_timeout_s=1)
    with pytest.raises(BoardError, match="servo driver not found on I2C at 0x40"):
        board.connect()
    assert not board.connected
