"""open_board knows every kind, the simulator included, without importing it up front."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest

from stewart_gui.core.boards import board_kinds, open_board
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

    board = open_board("sim", "COM3", 115200, limits=PulseLimits.uniform())
    board.connect()
    board.neutral()
    board.close()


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
