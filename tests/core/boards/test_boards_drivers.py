"""Maestro and SSC-32 drivers on a real pty whose far end answers as the board would; the
firmware driver against the real firmware lives in tests/firmware."""

from __future__ import annotations

import time

import pytest
import serial

from stewart_gui.core.boards import (
    BoardDisconnected,
    BoardError,
    MaestroBoard,
    PulseLimits,
    Ssc32Board,
    maestro,
    open_board,
    ssc32,
)


def maestro_like(errors=b"\x00\x00"):
    """Answers each Get Errors (0xA1) with two bytes; ignores everything else."""

    def respond(data: bytes) -> bytes:
        # Only a 0xA1 in command position counts (data bytes of targets are < 0x80).
        return errors * data.count(bytes([maestro.GET_ERRORS]))

    return respond


def ssc32_like(data: bytes) -> bytes:
    out = b""
    for line in data.split(b"\r")[:-1]:
        if line.endswith(b"VER"):
            out += b"SSC32-V2.50USB\r"
        elif line.endswith(b"Q"):
            out += b"."
    return out


def wait_for(predicate, timeout_s=5.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.01)
    raise AssertionError("condition not reached")


def test_maestro_connects_and_sends_exact_bytes(pty_device):
    dev = pty_device(maestro_like())
    board = MaestroBoard(dev.port, limits=PulseLimits.uniform(1000, 1500, 2000))
    info = board.connect()
    assert info.kind == "maestro" and board.connected
    board.write_pulses([900, 1250, 1500, 1750, 2000, 2100])
    expected = maestro.encode_pulses([1000, 1250, 1500, 1750, 2000, 2000])
    wait_for(lambda: expected in dev.received)
    assert dev.received.startswith(bytes([maestro.GET_ERRORS]))  # the handshake
    assert board.counters.sent == 1 and board.counters.clamped == 2
    board.close()  # sends neutral: the Maestro holds its last target otherwise
    wait_for(lambda: dev.received.endswith(maestro.encode_pulses([1500] * 6)))


def test_maestro_micro_six_uses_single_targets(pty_device):
    dev = pty_device(maestro_like())
    with MaestroBoard(dev.port, set_multiple=False) as board:
        board.write_pulses([1500] * 6)
        wait_for(lambda: bytes([0x84, 0x05, 0x70, 0x2E]) in dev.received)


def test_maestro_error_bits_are_counted(pty_device):
    dev = pty_device(maestro_like(errors=bytes([0x20, 0x00])))  # serial timeout
    with MaestroBoard(dev.port) as board:
        status = board.read_status()
        assert status.board["error: serial timeout"] >= 2  # handshake + this query
        assert status.counters.errors >= 2


def test_maestro_that_never_answers_is_reported(pty_device):
    dev = pty_device(lambda data: b"")
    board = MaestroBoard(dev.port, hello_timeout_s=0.3)
    with pytest.raises(BoardError, match="no answer to Get Errors"):
        board.connect()
    assert not board.connected


def test_ssc32_connects_and_sends_group_moves(pty_device):
    dev = pty_device(ssc32_like)
    board = open_board("ssc32", dev.port, 115200, channels=[0, 4, 8, 12, 16, 20])
    info = board.connect()
    assert info.firmware == "SSC32-V2.50USB"
    board.write_pulses([1500, 1600, 1700, 1800, 1900, 2000])
    wait_for(lambda: b"#0P1500#4P1600#8P1700#12P1800#16P1900#20P2000T20\r" in dev.received)
    assert board.read_status().board["moves_done"] >= 1
    board.close()  # no failsafe on the SSC-32: ease to neutral over a second
    wait_for(lambda: dev.received.endswith(b"#0P1500#4P1500#8P1500#12P1500#16P1500#20P1500T1000\r"))


@pytest.mark.parametrize(
    "make",
    [
        lambda port: MaestroBoard(port, silence_timeout_s=0.2),
        lambda port: Ssc32Board(port, silence_timeout_s=0.2),
    ],
)
def test_unplugged_board_raises_disconnected_and_stops_sending(pty_device, make):
    dev = pty_device(maestro_like() if "Maestro" in repr(make(".")) else ssc32_like)
    board = make(dev.port)
    board.connect()
    board.write_pulses([1500] * 6)
    dev.unplug()
    with pytest.raises(BoardDisconnected):
        for _ in range(200):
            board.write_pulses([1500] * 6)
            time.sleep(0.01)
    assert not board.connected and board.counters.disconnects == 1
    status = board.read_status()  # never raises: says so
    assert not status.connected and status.last_error
    with pytest.raises(BoardDisconnected):
        board.reconnect(timeout_s=0.2)  # the pty is gone for good


def test_silent_board_is_a_lost_link(pty_device):
    answering = [True]
    dev = pty_device(lambda data: ssc32_like(data) if answering[0] else b"")
    board = Ssc32Board(dev.port, 115200, silence_timeout_s=0.2, health_interval_s=0.05)
    board.connect()
    answering[0] = False
    with pytest.raises(BoardDisconnected, match="no answer to Q"):
        for _ in range(200):
            board.write_pulses([1500] * 6)
            time.sleep(0.01)


def test_pyserial_urls_are_accepted(tmp_path, pty_device):
    dev = pty_device(ssc32_like)
    log = tmp_path / "spy.txt"
    board = open_board("ssc32", f"spy://{dev.port}?file={log}", 115200)
    assert board.connect().firmware == "SSC32-V2.50USB"
    board.write_pulses([1500] * 6)
    board.close()
    tx, rx = spy_bytes(log.read_text())  # what spy:// saw go each way
    assert rx.startswith(b"SSC32-V2.50USB\r")
    assert tx.startswith(b"VER\r" + ssc32.encode_pulses([1500] * 6))


def spy_bytes(dump: str) -> tuple[bytes, bytes]:
    """Bytes sent and received from pyserial's spy:// hex dump ("ts TX   0000  56 45 ...")."""
    out = {"TX": bytearray(), "RX": bytearray()}
    for line in dump.splitlines():
        label, row = line[11:15].strip(), line[22:]
        if label in out:
            out[label] += bytes.fromhex(row[:49])
    return bytes(out["TX"]), bytes(out["RX"])


def test_reconnect_keeps_a_silent_port_open_between_attempts(pty_device):
    # Reopening resets an Arduino into its bootloader: a reconnect whose board has not
    # answered yet must not close and reopen the port on the next attempt.
    answering = [True]
    dev = pty_device(lambda data: maestro_like()(data) if answering[0] else b"")
    opened = []

    def counting_factory(port, **kwargs):
        opened.append(port)
        return serial.serial_for_url(port, **kwargs)

    board = MaestroBoard(dev.port, serial_factory=counting_factory, silence_timeout_s=0.2)
    board.connect()
    answering[0] = False
    with pytest.raises(BoardDisconnected):
        for _ in range(200):
            board.write_pulses([1600] * 6)
            time.sleep(0.01)
    with pytest.raises(BoardDisconnected, match="no answer"):
        board.reconnect(timeout_s=0.2)
    with pytest.raises(BoardDisconnected, match="no answer"):
        board.reconnect(timeout_s=0.2)
    answering[0] = True
    board.reconnect(timeout_s=1.0)
    assert board.connected and len(opened) == 2  # connect, then one reopen for all attempts
    assert board.counters.reconnects == 1 and board.counters.disconnects == 1
    last_before = dev.received.rfind(maestro.encode_pulses([1600] * 6))
    wait_for(lambda: maestro.encode_pulses([1500] * 6) in dev.received[last_before:])
    board.close()


def test_drivers_satisfy_the_servo_board_protocol():
    from stewart_gui.core.boards import FirmwareBoard, ServoBoard

    for cls in (FirmwareBoard, MaestroBoard, Ssc32Board):
        assert isinstance(cls("loop://"), ServoBoard)


def test_write_that_cannot_finish_is_a_lost_link(pty_device):
    dev = pty_device(maestro_like())
    board = MaestroBoard(
        dev.port, 4_000_000, write_timeout_s=0.2, silence_timeout_s=60, health_interval_s=60
    )
    board.connect()
    dev.reading.clear()  # the far end hangs: the tty's buffer fills, then writes block
    with pytest.raises(BoardDisconnected, match="write failed"):
        for _ in range(100_000):
            board.write_pulses([1500] * 6)
    assert not board.connected


def test_firmware_of_another_protocol_version_is_refused(pty_device):
    import struct

    from stewart_gui.core.boards import FirmwareBoard
    from stewart_gui.core.boards import protocol as p

    def newer_firmware(data: bytes) -> bytes:
        out = b""
        for msg in p.decode_all(data):
            if msg.msg_type == p.MSG_HELLO:
                payload = struct.pack("<4BH", 3, 3, 0, 6, 250) + struct.pack(
                    "<18H", *[1000, 1500, 2000] * 6
                )
                out += p.encode_frame(p.MSG_HELLO_REPLY, msg.seq, payload)
        return out

    dev = pty_device(newer_firmware)
    board = FirmwareBoard(dev.port, hello_timeout_s=1.0)
    with pytest.raises(BoardError, match="protocol 3.*reflash"):
        board.connect()
    assert not board.connected
