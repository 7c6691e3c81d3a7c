"""open_board knows every kind, the simulator included, without importing it up front."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from stewart_gui.core.boards import board_kinds, open_board
from stewart_gui.core.kinematics import forward_kinematics
from tests.support import REPO_ROOT


def test_every_kind_is_listed():
    assert set(board_kinds()) >= {"firmware", "maestro", "ssc32", "sim"}


def test_sim_board_opens_by_kind_and_moves():
    board = open_board("sim", "sim://")
    board.connect()
    try:
        board.write_pulses(np.full(6, 1500.0))
        assert board.connected
    finally:
        board.close()


def test_sim_board_takes_the_options_serial_boards_take():
    from stewart_gui.core.boards import PulseLimits

    # A serial port, a baud and pulse limits mean nothing to the simulator: it opens anyway,
    # reports its calibration's limits (not the ones passed) and goes level on neutral().
    passed = PulseLimits.uniform(min_us=1200.0, neutral_us=1500.0, max_us=1800.0)
    board = open_board("sim", "COM3", 115200, limits=passed)
    info = board.connect()
    try:
        assert board.connected
        cal = board.calibration
        assert info.limits.min_us == tuple(s.min_us for s in cal.servos)
        assert info.limits.max_us == tuple(s.max_us for s in cal.servos)
        assert info.limits != passed
        board.neutral()
        # neutral() commands the level pose: the forward kinematics of the commanded horn
        # angles is a plate with no roll and no pitch
        pose = forward_kinematics(board.geometry, np.asarray(board.servos.command_deg))
        assert abs(pose.roll) < 1e-6 and abs(pose.pitch) < 1e-6
    finally:
        board.close()
    assert not board.connected


def test_unknown_kind_names_the_known_ones():
    with pytest.raises(ValueError, match="known: .*sim"):
        open_board("arduino-mega", "COM3")


def test_serial_only_use_does_not_import_the_simulator():
    code = (
        "import sys; import stewart_gui.core.boards as b; b.board_kinds(); "
        "print('pymunk' in sys.modules)"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, cwd=REPO_ROOT, check=True
    )
    assert out.stdout.strip() == "False"
