"""Limits everywhere: every driver refuses pulses that are not six numbers before anything is
sent, a calibration refuses pulses outside the absolute band, a port setting cannot be a
file-writing pyserial URL."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stewart_gui.core.boards import (
    BoardError,
    MaestroBoard,
    PulseError,
    Ssc32Board,
    check_port,
    check_pulses,
    open_board,
)
from stewart_gui.core.loop import SimClock
from stewart_gui.core.servo import CalibrationError, ServoCalibration, ServoCalibrationSet
from stewart_gui.core.sim.rig import SimRig
from tests.core.boards.test_boards_drivers import maestro_like, ssc32_like

BAD_PULSES = [
    {str(i): 1500 for i in range(6)},  # a dict (its keys would have been six "numbers")
    "150000",  # six characters, each float()-able
    b"\x05\xdc" * 3,
    [1500] * 5,
    [1500] * 7,
    [1500] * 5 + [math.inf],
    [1500] * 5 + ["1500"],
    [1500] * 5 + [None],
    [True] * 6,
    [[1500]] * 6,
    {1500.0},
    1500,
    None,
    np.full((2, 6), 1500.0),
    iter(range(10**9)),  # endless: only seven values are looked at
]


@pytest.mark.parametrize("bad", BAD_PULSES, ids=lambda b: type(b).__name__)
def test_check_pulses_refuses_anything_but_six_numbers(bad):
    with pytest.raises(PulseError) as info:
        check_pulses(bad)
    assert isinstance(info.value, BoardError) and isinstance(info.value, ValueError)


def test_check_pulses_accepts_numbers_of_any_real_type():
    got = check_pulses(np.array([1000, 1200, 1400, 1600, 1800, math.nan]))
    assert got[:5] == [1000.0, 1200.0, 1400.0, 1600.0, 1800.0] and math.isnan(got[5])
    assert check_pulses((np.int16(1500),) * 6) == [1500.0] * 6


@pytest.mark.parametrize(
    ("make", "respond"),
    [(MaestroBoard, maestro_like()), (Ssc32Board, ssc32_like)],
    ids=["maestro", "ssc32"],
)
def test_serial_drivers_send_nothing_for_bad_pulses(pty_device, make, respond):
    dev = pty_device(respond)
    board = make(dev.port, 115200)
    board.connect()
    sent, out = board.counters.sent, board.counters.bytes_out
    for bad in BAD_PULSES[:10]:
        with pytest.raises(PulseError):
            board.write_pulses(bad)
        with pytest.raises(PulseError):
            board.encode_pulses(bad)
    assert (board.counters.sent, board.counters.bytes_out) == (sent, out)
    board.write_pulses([1500] * 6)  # and the link is still fine
    assert board.counters.sent == sent + 1
    board.close()


def test_firmware_and_sim_drivers_refuse_bad_pulses_too():
    firmware = open_board("firmware", "loop://")  # not connected: refused before the link
    rig = SimRig(clock=SimClock())
    rig.connect()
    before = rig.servos.command_deg.copy()
    for bad in BAD_PULSES[:10]:
        with pytest.raises(PulseError):
            firmware.write_pulses(bad)
        with pytest.raises(PulseError):
            rig.write_pulses(bad)
    np.testing.assert_array_equal(rig.servos.command_deg, before)


@pytest.mark.parametrize(
    "changes",
    [
        {"max_us": 4000.0},
        {"max_us": math.inf},
        {"min_us": 400.0},
        {"min_us": -math.inf},
        {"neutral_us": math.nan},
        {"us_per_deg": 1e12},
        {"trim_deg": 1e6},
        {"direction": True},
    ],
)
def test_calibration_refuses_pulses_outside_the_absolute_band(changes):
    with pytest.raises(CalibrationError):
        ServoCalibration(**changes)


def test_widening_the_band_is_on_purpose_and_kept():
    with pytest.raises(CalibrationError, match="widen range_us"):
        ServoCalibrationSet.from_dict({"max_us": [2600.0] * 6})
    wide = ServoCalibrationSet.from_dict({"max_us": [2600.0] * 6, "range_us": [400, 2700]})
    assert wide.servos[0].max_us == 2600.0
    again = ServoCalibrationSet.from_dict(wide.to_dict())  # the widening survives a save
    assert again.servos[3].range_us == (400.0, 2700.0)
    with pytest.raises(CalibrationError, match="range_us"):
        ServoCalibrationSet.from_dict({"range_us": [0, 1e9]})
    # And the widest pulse the set can produce stays inside its own band.
    pulses = wide.angles_to_pulses(np.full(6, 1e6)).pulses_us
    assert np.all(pulses <= 2600.0)


def test_the_default_calibration_stays_in_the_band():
    cal = ServoCalibrationSet()
    assert ServoCalibrationSet.from_dict(cal.to_dict()).to_dict() == cal.to_dict()
    assert "range_us" not in cal.to_dict()


@pytest.mark.parametrize(
    "port",
    ["/dev/ttyACM0", "COM3", r"\\.\COM10", "loop://", "socket://localhost:7777", "rfc2217://h:1"],
)
def test_device_names_and_network_urls_are_ports(port):
    assert check_port(port) == port


@pytest.mark.parametrize(
    "port",
    [
        "spy://loop://?file=/tmp/victim",
        "SPY://loop://",
        "alt:///dev/ttyS0?class=PosixPollSerial",
        "hwgrep://.*",
        "cp2110://0001:0002:00",
        "/dev/ttyS0?file=x",
        "COM3\nspy://",
        "",
        "x" * 300,
    ],
)
def test_file_writing_and_odd_urls_are_not_ports(port, tmp_path):
    with pytest.raises(ValueError):
        check_port(port)
