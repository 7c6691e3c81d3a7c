"""E-STOP never blocked: with a file or text dialog, a popup, a menu or a message box open while
the loop runs, Esc and the E-STOP button stop the loop and level the platform at once.

"At once" is checked as: when the key or click event returns, the window says E-STOP and the flag
its loop's process reads every tick is set (the E-STOP runs inside the event's handler, no queue in
between); the time that took is printed. Level: the loop's process stops ticking and the simulated
plate comes level. The window's loop runs in its own process, as ``stewart-gui`` runs it; the tests
that reach into the loop on a thread are marked ``loop_in_process``."""

from __future__ import annotations

import os
import signal
import time

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt, QTimer
from PySide6.QtWidgets import QApplication, QMessageBox, QWidget

from stewart_gui.core.loop import LoopState
from stewart_gui.widgets import dialogs


def _level_angles(session):
    from stewart_gui.core.geometry import Pose
    from stewart_gui.core.kinematics import inverse_kinematics

    angles = inverse_kinematics(session.geometry, Pose()).servo_angles_deg
    cal = session.calibration
    return cal.pulses_to_angles(cal.angles_to_pulses(angles).pulses_us)


@pytest.fixture
def running(window, qtbot):
    session = window.session
    session.place_ball(90.0, -70.0)
    window.action_start.trigger()
    qtbot.waitUntil(lambda: session.running, timeout=20000)
    qtbot.waitUntil(lambda: len(session.telemetry().get("t_s", [])) >= 5, timeout=10000)
    return window


#: Servo dead band 0.2 degrees (the default simulator's): the plate stops within this of level.
LEVEL_DEG = 0.5


def _estopped(session) -> bool:
    """E-STOP shown, and the flag the loop's process reads before each tick and board write."""
    return session.state == "E-STOP" and session.station._host.estop_pressed


def _assert_estopped_and_level(session, qtbot):
    assert _estopped(session)
    ticks = [session.loop.ticks]

    def still():
        now = session.loop.ticks
        stopped, ticks[0] = now == ticks[0], now
        return stopped

    qtbot.waitUntil(lambda: qtbot.wait(100) or still(), timeout=3000)  # no tick after it
    qtbot.waitUntil(lambda: _level(session.rig.actual_pose()), timeout=5000)
    assert session.state == "E-STOP"


def _level(pose) -> bool:
    return pose is not None and max(abs(pose.roll), abs(pose.pitch)) < LEVEL_DEG


def _while_open(find, action, qtbot, results):
    """Once ``find()`` gives the open widget, ``action(widget)``; its outcome into ``results``."""

    def step():
        widget = find()
        if widget is None or not widget.isVisible():
            QTimer.singleShot(20, step)
            return
        try:
            results.append(action(widget))
        except BaseException as exc:  # noqa: BLE001 (reported by the test, not lost in Qt)
            results.append(exc)
        finally:
            still = find()
            if still is not None and still.isVisible():
                still.close()  # never leave the dialog (and its local event loop) open

    QTimer.singleShot(0, step)


def _timed(session, gesture):
    t0 = time.perf_counter()
    gesture()
    estopped = _estopped(session)  # read right after the event returned
    return estopped, (time.perf_counter() - t0) * 1e3


@pytest.mark.parametrize(
    ("dock", "handler"),
    [
        ("dock_plots", "_on_csv_clicked"),
        ("dock_controller", "_on_open_clicked"),
        ("dock_controller", "_on_export_clicked"),
        ("dock_platform", "_on_save_clicked"),
    ],
)
def test_escape_in_a_file_dialog_estops_the_running_loop(running, qtbot, dock, handler):
    session = running.session
    results = []

    def press_escape(dialog):
        focus = dialog.focusWidget() or dialog
        assert focus.window() is dialog
        return _timed(session, lambda: qtbot.keyClick(focus, Qt.Key.Key_Escape))

    _while_open(dialogs.current_dialog, press_escape, qtbot, results)
    getattr(running.panes[dock], handler)()  # returns when the dialog is closed
    estopped, ms = results[0]
    print(f"\nEsc in the {handler} dialog: E-STOP in {ms:.1f} ms")
    assert estopped and ms < 100.0
    assert dialogs.current_dialog() is None  # Esc also closed the dialog, as users expect
    _assert_estopped_and_level(session, qtbot)


def test_the_estop_buttons_work_with_a_file_dialog_open(running, qtbot):
    session = running.session
    results = []

    def click_main_estop(dialog):
        estop = running.findChild(QWidget, "button_estop")
        return _timed(session, lambda: qtbot.mouseClick(estop, Qt.MouseButton.LeftButton))

    _while_open(dialogs.current_dialog, click_main_estop, qtbot, results)
    running.panes["dock_plots"]._on_png_clicked()
    estopped, ms = results[0]
    print(f"\nmain E-STOP button with a dialog open: {ms:.1f} ms")
    assert estopped and ms < 100.0
    _assert_estopped_and_level(session, qtbot)

    # Again, with the dialog's own E-STOP button (for a dialog that covers the main one).
    running.action_start.trigger()
    qtbot.waitUntil(lambda: session.running, timeout=10000)
    results.clear()

    def click_dialog_estop(dialog):
        own = dialog.findChild(QWidget, "dialog_estop")
        return _timed(session, lambda: qtbot.mouseClick(own, Qt.MouseButton.LeftButton))

    _while_open(dialogs.current_dialog, click_dialog_estop, qtbot, results)
    running.panes["dock_plots"]._on_csv_clicked()
    estopped, ms = results[0]
    assert estopped and ms < 100.0
    _assert_estopped_and_level(session, qtbot)


def test_escape_in_a_text_dialog_estops(running, qtbot):
    results = []
    hsv = running.panes["dock_hsv"]

    def press_escape(dialog):
        focus = dialog.focusWidget() or dialog
        return _timed(running.session, lambda: qtbot.keyClick(focus, Qt.Key.Key_Escape))

    _while_open(dialogs.current_dialog, press_escape, qtbot, results)
    hsv._on_save_clicked()
    assert results[0][0]
    _assert_estopped_and_level(running.session, qtbot)


def test_one_escape_with_a_combo_popup_open_estops(running, qtbot):
    combo = running.source_combo
    combo.showPopup()
    qtbot.waitUntil(lambda: QApplication.activePopupWidget() is not None, timeout=2000)
    popup = QApplication.activePopupWidget()
    estopped, ms = _timed(running.session, lambda: qtbot.keyClick(popup, Qt.Key.Key_Escape))
    print(f"\nEsc with a combo popup open: {ms:.1f} ms")
    assert estopped
    _assert_estopped_and_level(running.session, qtbot)
    qtbot.waitUntil(lambda: QApplication.activePopupWidget() is None, timeout=2000)


def test_the_estop_button_under_an_open_menu_estops(running, qtbot):
    menu = running.menuBar().actions()[0].menu()
    menu.popup(running.mapToGlobal(QPoint(300, 300)))
    qtbot.waitUntil(lambda: QApplication.activePopupWidget() is menu, timeout=2000)
    button = running.findChild(QWidget, "button_estop")
    # The click lands on the menu (it has the mouse grab), over the E-STOP button.
    where = menu.mapFromGlobal(button.mapToGlobal(button.rect().center()))
    estopped, _ms = _timed(
        running.session, lambda: qtbot.mouseClick(menu, Qt.MouseButton.LeftButton, pos=where)
    )
    assert estopped
    _assert_estopped_and_level(running.session, qtbot)
    menu.close()


def test_a_modal_message_box_never_hides_a_running_loop(running, qtbot):
    results = []
    box = QMessageBox(QMessageBox.Icon.Information, "Hello", "A modal box", parent=running)

    def look(widget):
        return _estopped(running.session)

    _while_open(lambda: box if box.isVisible() else None, look, qtbot, results)
    box.exec()  # modal: the main window is blocked, so the guard E-STOPs the loop first
    assert results[0]
    _assert_estopped_and_level(running.session, qtbot)
    box.deleteLater()


def test_escape_in_a_dialog_with_the_loop_stopped_only_closes_it(window, qtbot):
    results = []

    def press_escape(dialog):
        focus = dialog.focusWidget() or dialog
        qtbot.keyClick(focus, Qt.Key.Key_Escape)
        return window.session.state

    _while_open(dialogs.current_dialog, press_escape, qtbot, results)
    assert window.panes["dock_plots"]._on_csv_clicked() is None
    assert results[0] == "IDLE" and dialogs.current_dialog() is None
    assert not window.session.station._host.estop_pressed


@pytest.mark.loop_in_process
def test_the_gui_feeds_the_loop_heartbeat(running, qtbot):
    loop = running.session.loop
    before = loop._last_heartbeat_s
    qtbot.waitUntil(lambda: loop._last_heartbeat_s > before + 0.15, timeout=2000)
    assert loop._heartbeat_timeout_s is None  # on the simulator: nothing to guard


@pytest.mark.skipif(os.name == "nt", reason="POSIX signals")
def test_sigterm_while_running_levels_the_platform_saves_and_closes(running, qtbot, config_dir):
    from stewart_gui.widgets.estop import install_signal_handlers

    session = running.session
    host = session.station._host
    qtbot.waitUntil(lambda: not _level(session.rig.actual_pose()), timeout=5000)  # tilting
    shown = []
    session.state_changed.connect(lambda state, _reason: shown.append(state))
    relay = install_signal_handlers(running, estop=running.estop_guard.trigger, quit_app=False)
    try:
        os.kill(os.getpid(), signal.SIGTERM)
        qtbot.waitUntil(lambda: not running.isVisible(), timeout=5000)
    finally:
        relay.restore()
    # E-STOP first, then the window closed, which ended the loop's process the orderly way
    # (its station levels and closes the devices), not by being killed.
    assert shown[:1] == ["E-STOP"]
    assert not host.alive and host._process.exitcode == 0
    assert (config_dir / "settings.json").exists() and (config_dir / "layout.json").exists()


@pytest.mark.loop_in_process
def test_a_frozen_gui_thread_makes_the_loop_level_and_hold(running, qtbot):
    loop = running.session.loop
    loop.watch_heartbeat(0.5)  # as on hardware
    qtbot.wait(300)
    assert loop.state is LoopState.RUNNING  # the GUI's heartbeat keeps it going
    time.sleep(0.8)  # the GUI thread hangs: no heartbeat
    assert loop.state is LoopState.FAULT and loop.reason.startswith("GUI not responding")
    np.testing.assert_allclose(
        running.session.simulator.servos.command_deg,
        _level_angles(running.session),
        atol=1e-6,
    )


def test_an_estop_right_after_another_is_obeyed(running, qtbot):
    session, guard = running.session, running.estop_guard
    guard.trigger("first")
    assert _estopped(session)
    ticks = session.loop.ticks
    session.start()
    qtbot.waitUntil(lambda: session.running and session.loop.ticks > ticks, timeout=5000)
    guard.trigger("second")  # moments after the first: never merged with it
    assert _estopped(session)
    assert guard.triggered_count == 2
