"""Status that is the station's behaviour, seen in the window: E-STOP restart, board changes."""

from __future__ import annotations

import pytest


def _start(window, qtbot):
    window.action_start.trigger()
    qtbot.waitUntil(lambda: window.session.running, timeout=5000)


def test_after_a_restart_from_estop_the_window_says_running_not_estop(window, qtbot):
    _start(window, qtbot)
    window.action_estop.trigger()
    qtbot.waitUntil(lambda: window.state_label.text() == "E-STOP", timeout=3000)
    assert "E-STOP" in window.statusBar().currentMessage()
    _start(window, qtbot)
    qtbot.waitUntil(lambda: window.state_label.text() == "RUNNING", timeout=3000)
    assert "E-STOP" not in window.statusBar().currentMessage()
    assert "Running again" in window.statusBar().currentMessage()
    assert window.reason_label.text() == ""
    window.session.stop()


def test_connecting_a_board_while_running_is_refused_and_never_claims_a_connection(window, qtbot):
    hardware = window.panes["dock_hardware"]
    _start(window, qtbot)
    hardware.board_kind.setCurrentIndex(hardware.board_kind.findData("maestro"))
    hardware.port_combo.setCurrentText("loop://")
    hardware.connect_button.click()
    assert "Stop the loop" in hardware.message.text()
    assert "Board connected" not in hardware.message.text()
    assert "Board connected" not in window.statusBar().currentMessage()
    assert window.session.settings.board.kind == "sim"  # nothing changed
    assert window.session.board is window.session.simulator and window.session.running
    window.session.stop()


def test_a_failed_connect_keeps_the_chosen_kind_and_the_simulators_state(window, tmp_path):
    hardware = window.panes["dock_hardware"]
    sim = window.session.simulator
    window.panes["dock_simulator"].place_ball(-70.0, 45.0)
    hardware.board_kind.setCurrentIndex(hardware.board_kind.findData("ssc32"))
    hardware.port_combo.setCurrentText(str(tmp_path / "ttyUSB3"))  # no such device
    hardware.connect_button.click()
    assert hardware.board_kind.currentData() == "ssc32"  # the choice stays, to try again
    assert "board not connected" in hardware.board_kind.toolTip()
    assert window.session.simulator is sim  # not rebuilt: the ball is where it was put
    assert sim.ball_mm == pytest.approx((-70.0, 45.0), abs=0.5)
    assert "Board connected" not in hardware.message.text()
