"""Our driver talking to the real firmware core through a real serial device (a pty)."""

from __future__ import annotations

import signal
import time

import pytest
import serial

from stewart_gui.core.boards import (
    BoardDisconnected,
    BoardError,
    FirmwareBoard,
    PulseLimits,
    open_board,
)
from stewart_gui.core.boards import protocol as p


def wait_for(predicate, timeout_s=5.0):
    """Poll until predicate() is truthy (not a timing assertion: a bound on waiting)."""
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        value = predicate()
        if value:
            return value
        time.sleep(0.01)
    raise AssertionError("condition not reached")


def test_handshake_updates_every_one_acknowledged(start_virtual_board):
    vb = start_virtual_board()
    board = open_board("firmware", str(vb.link), 115200)
    info = board.connect()
    assert info.firmware == "stewart-servo 2.0" and info.protocol == p.PROTOCOL_VERSION
    assert info.channels == 6 and info.watchdog_ms == 250
    assert board.limits == PulseLimits.uniform(1000, 1500, 2000)  # what the board reported
    for i in range(300):
        board.write_pulses([1200 + i, 1300, 1400, 1500, 1600, 1700])
    assert board.flush()
    assert board.counters.sent == 300 and board.counters.acknowledged == 300
    assert board.counters.errors == 0
    status = board.read_status()
    assert status.connected and status.outputs_us == (1499, 1300, 1400, 1500, 1600, 1700)
    assert status.board["frames_good"] == 1 + 300 + 1  # HELLO, the updates, this GET_STATUS
    assert status.board["frames_bad_crc"] == 0 and status.board["driving"]
    board.close()
    assert not board.connected


def test_host_clamps_to_limits_and_pushes_them_to_the_board(start_virtual_board):
    vb = start_virtual_board()
    limits = PulseLimits((1100,) * 6, (1400,) * 6, (1800,) * 6)
    with FirmwareBoard(str(vb.link), limits=limits) as board:
        assert board.encode_pulses([900, 1900, 1500, 1500, 1500, 1500]) == p.encode_pulses(
            [1100, 1800, 1500, 1500, 1500, 1500], seq=board._peek_seq()
        )
        board.write_pulses([900, 1900, 1500, 1500, 1500, 1500])
        board.flush()
        status = board.read_status()
        assert status.outputs_us == (1100, 1800, 1500, 1500, 1500, 1500)
        assert board.counters.clamped == 2
        assert status.board["clamped"] == 0  # nothing past its limits ever reached the board
        board.neutral()
        assert board.read_status().outputs_us == (1400,) * 6


def test_limits_the_firmware_cannot_take_are_a_clear_error(start_virtual_board):
    vb = start_virtual_board()
    board = FirmwareBoard(str(vb.link), limits=PulseLimits.uniform(400, 1500, 2000))
    with pytest.raises(BoardError, match="limits the firmware cannot take"):
        board.connect()
    assert not board.connected


def test_firmware_clamps_out_of_range_frames_itself(start_virtual_board):
    vb = start_virtual_board()
    with serial.serial_for_url(str(vb.link), 115200, timeout=2) as raw:
        raw.write(
            p.encode_hello(1)
            + p.encode_pulses([500, 2500, 1000, 2000, 999, 2001], seq=2)
            + p.encode_get_status(3)
        )
        dec = p.FrameDecoder()
        msgs = []
        while len(msgs) < 3:
            msgs += dec.feed(raw.read(1))
    _hello, ack, status = msgs
    assert p.parse_ack(ack.payload).clamped_mask == 0b110011
    s = p.parse_status(status.payload)
    assert s.outputs_us == (1000, 2000, 1000, 2000, 1000, 2000) and s.clamped == 4


def test_watchdog_trips_after_silence_and_servos_go_neutral(start_virtual_board):
    vb = start_virtual_board()
    with FirmwareBoard(str(vb.link), watchdog_ms=50) as board:
        assert board.info.watchdog_ms == 50
        board.write_pulses([1000, 2000, 1200, 1800, 1000, 2000])
        board.flush()
        status = wait_for(
            lambda: (
                (s := board.read_status()).board["watchdog_tripped"]
                and s.outputs_us == (1500,) * 6
                and s
            )
        )
        assert status.board["watchdog_trips"] == 1
        board.write_pulses([1600] * 6)  # a new command resumes
        board.flush()
        status = board.read_status()
        assert not status.board["watchdog_tripped"] and status.outputs_us == (1600,) * 6


def test_boot_announcement_during_connect_is_not_a_reset(start_virtual_board):
    vb = start_virtual_board("--announce")
    with FirmwareBoard(str(vb.link)) as board:
        board.write_pulses([1500] * 6)
        assert board.flush()
        assert board.board_errors["board_resets"] == 0


def test_connect_waits_through_the_reset_that_opening_the_port_causes(start_virtual_board):
    # Like an Uno: opening the port resets it, its bootloader ignores the first 500 ms of
    # input, then the sketch announces itself. connect() keeps saying HELLO until it answers.
    vb = start_virtual_board("--reset-on-open", "500")
    with FirmwareBoard(str(vb.link), hello_timeout_s=3.0) as board:
        board.write_pulses([1600] * 6)
        assert board.flush()
        status = board.read_status()
        assert status.board["uptime_ms"] >= 500  # it really was rebooting while we waited
        assert status.board["armed"] and status.outputs_us == (1600,) * 6
        assert board.board_errors["board_resets"] == 0  # the expected reset is not an error


def test_board_reset_mid_session_rearms_and_sends_neutral_first(start_virtual_board):
    vb = start_virtual_board()
    with FirmwareBoard(str(vb.link)) as board:
        board.write_pulses([1700] * 6)
        board.flush()
        vb.proc.send_signal(signal.SIGUSR1)  # a brown-out: disarmed, announces itself
        wait_for(lambda: board.read_status().board["host_board_resets"] == 1)
        sent = board.counters.sent
        board.write_pulses([1300] * 6)  # re-HELLO, neutral, then this
        assert board.flush()
        assert board.counters.sent == sent + 2  # neutral went first
        assert board.counters.acknowledged == board.counters.sent
        status = board.read_status()
        assert status.board["armed"] and status.outputs_us == (1300,) * 6


def test_reconnect_after_the_board_is_killed_and_restarted(start_virtual_board):
    vb = start_virtual_board()
    board = FirmwareBoard(str(vb.link), hello_timeout_s=2.0)
    lost = []
    board.link_lost.connect(lost.append)
    board.connect()
    board.write_pulses([1700] * 6)
    board.flush()
    vb.stop()
    with pytest.raises(BoardDisconnected):
        for _ in range(50):  # the first write after the loss already fails on Linux
            board.write_pulses([1700] * 6)
            time.sleep(0.01)
    assert not board.connected and lost
    with pytest.raises(BoardDisconnected):  # stop sending: no I/O until reconnected
        board.write_pulses([1700] * 6)
    with pytest.raises(BoardDisconnected):  # the device is not back yet (bounded)
        board.reconnect(timeout_s=0.3)

    vb2 = start_virtual_board()  # a new pts behind the same name
    assert vb2.pts != "" and vb2.link == vb.link
    info = board.reconnect(timeout_s=2.0)
    assert info.protocol == p.PROTOCOL_VERSION and board.connected
    assert board.counters.reconnects == 1 and board.counters.disconnects == 1
    status = board.read_status()
    assert status.outputs_us == (1500,) * 6  # neutral came first
    assert status.board["frames_good"] == 1 + 1 + 1  # HELLO, neutral, GET_STATUS
    board.write_pulses([1650] * 6)
    assert board.flush()
    board.close()


def test_reconnect_finds_the_device_under_a_new_name_by_usb_identity(
    start_virtual_board, monkeypatch
):
    # The system's port list is faked (ptys have no USB identity); the ports are real.
    from serial.tools import list_ports
    from serial.tools.list_ports_common import ListPortInfo

    listed: list[ListPortInfo] = []
    monkeypatch.setattr(list_ports, "comports", lambda *a, **k: list(listed))

    def as_usb(device: str) -> ListPortInfo:
        info = ListPortInfo(device, skip_link_detection=True)
        info.vid, info.pid, info.serial_number = 0x2341, 0x0043, "95530343"
        return info

    vb1 = start_virtual_board()
    listed.append(as_usb(vb1.pts))
    board = FirmwareBoard(vb1.pts)
    board.connect()
    vb2 = start_virtual_board()  # started first, so it surely gets another pts
    assert vb2.pts != vb1.pts
    vb1.stop()
    listed.clear()  # unplugged
    with pytest.raises(BoardDisconnected):
        for _ in range(50):
            board.write_pulses([1700] * 6)
            time.sleep(0.01)
    with pytest.raises(BoardDisconnected, match="not plugged in"):
        board.reconnect(timeout_s=0.3)
    listed.append(as_usb(vb2.pts))  # back, under another name
    board.reconnect(timeout_s=2.0)
    assert board.port == vb2.pts and board.connected
    assert board.read_status().outputs_us == (1500,) * 6  # neutral first
    board.close()
