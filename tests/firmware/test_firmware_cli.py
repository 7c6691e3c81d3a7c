"""`stewart-gui servo-test` against the virtual board (real firmware core behind a pty)."""

from __future__ import annotations

import re

from stewart_gui.core.boards import FirmwareBoard


def test_servo_test_sweeps_every_servo_and_every_update_is_acknowledged(start_virtual_board, cli):
    vb = start_virtual_board()
    result = cli(
        "servo-test",
        "--board",
        "firmware",
        "--port",
        str(vb.link),
        "--yes",
        "--period-s",
        "0.2",
        "--rate-hz",
        "100",
    )
    assert result.returncode == 0, result.stdout + result.stderr
    sent, acked, errors, clamped = map(
        int,
        re.search(
            r"sent (\d+), acknowledged (\d+), errors (\d+), clamped (\d+)", result.stdout
        ).groups(),
    )
    # neutral + 6 servos × 21 steps + neutral
    assert sent == 1 + 6 * 21 + 1 and acked == sent and errors == 0 and clamped == 0
    assert "watchdog_trips=0" in result.stdout and "frames_bad_crc=0" in result.stdout
    for s in range(1, 7):  # numbered as in the GUI (s1..s6)
        assert f"servo {s}: 1100 .. 1900 µs (limits 700..2300, neutral 1500)" in result.stdout


def test_servo_test_moves_nothing_unless_confirmed(start_virtual_board, cli):
    vb = start_virtual_board()
    result = cli("servo-test", "--board", "firmware", "--port", str(vb.link), input="n\n")
    assert result.returncode == 1 and "nothing moved" in result.stdout
    with FirmwareBoard(str(vb.link)) as board:
        status = board.read_status()
    assert status.board["frames_good"] == 2  # only this check's HELLO and GET_STATUS
    assert not status.board["driving"]


def test_servo_test_with_no_board_is_one_line(tmp_path, cli):
    result = cli("servo-test", "--board", "firmware", "--port", str(tmp_path / "none"), "--yes")
    assert result.returncode == 2
    assert result.stderr.count("\n") == 1 and "cannot open" in result.stderr
