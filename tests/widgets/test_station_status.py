"""Status that is the station's behaviour, seen in the window: E-STOP restart, board changes."""

from __future__ import annotations

import pytest


def _start(window, qtbot):
    window.action_start.trigger()
    qtbot.waitUntil(lambda: window.session.running, timeout=20000)


def test_after_a_restart_from_estop_the_window_says_running_not_estop(window, qtbot):
    _start(window, qtbot)
    window.action_estop.trigger()
    qtbot.waitUntil(lambda: window.state_label.text() == "E-STOP", timeout=3000)
    assert "E-STOP" in window.statusBar().currentMessage()
    _start(window, qtbot)
    qtbot.waitUntil(lambda: window.state_label.text() == "RUNNING", timeout=3000)
    assert "E-STOP" not in window.statusBar().currentMessage()  # not while it runs
    qtbot.waitUntil(lambda: "Running again" in window.statusBar().currentMessage(), timeout=3000)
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


def test_a_failed_connect_keeps_the_chosen_kind_and_the_simulators_state(window, qtbot, tmp_path):
    hardware = window.panes["dock_hardware"]
    session = window.session
    window.panes["dock_simulator"].place_ball(-70.0, 45.0)
    qtbot.waitUntil(lambda: session.simulator.ball_mm == pytest.approx((-70.0, 45.0), abs=0.5))
    hardware.board_kind.setCurrentIndex(hardware.board_kind.findData("ssc32"))
    hardware.port_combo.setCurrentText(str(tmp_path / "ttyUSB3"))  # no such device
    hardware.connect_button.click()  # returns once the loop's process has tried it
    assert "Board connected" not in hardware.message.text()
    assert "board not connected" in hardware.message.text().lower()
    assert "board not connected" in session.fallbacks["board"]
    qtbot.waitUntil(lambda: "board not connected" in hardware.board_kind.toolTip())
    assert hardware.board_kind.currentData() == "ssc32"  # the choice stays, to try again
    assert session.board is session.simulator
    # Not rebuilt: the ball is where it was put (a new simulator starts it elsewhere), in the
    # status the loop's process shares a few times a second.
    qtbot.wait(300)
    assert session.simulator.ball_mm == pytest.approx((-70.0, 45.0), abs=0.5)
    assert "Board connected" not in window.statusBar().currentMessage()
