"""The window with the live loop in its own process (settings.loop_process, on by default)."""

from __future__ import annotations

import multiprocessing
import os
import signal

import pytest
from PySide6.QtCore import QCoreApplication

from stewart_gui import settings as settings_io
from stewart_gui.settings import Settings


@pytest.fixture
def hosted_window(qtbot, config_dir):
    """The main window as ``stewart-gui`` shows it, its loop in another process."""
    from stewart_gui.app import show_window

    config_dir.mkdir(parents=True, exist_ok=True)
    settings_io.save_settings(config_dir, Settings(welcome_dismissed=True))
    win = show_window(str(config_dir))
    qtbot.addWidget(win)
    QCoreApplication.processEvents()  # the devices are asked for once the window is shown
    win.state_when_shown = (win.isVisible(), win.session.state, win.session.reason)
    qtbot.waitExposed(win)
    yield win
    win.close()  # the leak guard checks that its process ended


def _ready(window, qtbot) -> None:
    """Start is offered once the loop's process has opened the devices."""
    qtbot.waitUntil(window.action_start.isEnabled, timeout=20000)


def _host_pid(window) -> int:
    return window.session.station._host.pid


def test_the_window_is_shown_before_the_loop_process_is_ready(hosted_window, qtbot):
    session = hosted_window.session
    # shown, and the loop's process asked for without waiting for it to start
    assert hosted_window.state_when_shown == (True, "UNAVAILABLE", "starting the loop's process")
    _ready(hosted_window, qtbot)
    assert session.available and _host_pid(hosted_window) != os.getpid()
    assert hosted_window.state_label.text() == "IDLE"


def test_start_runs_the_loop_elsewhere_and_estop_stops_it_at_once(hosted_window, qtbot):
    session = hosted_window.session
    _ready(hosted_window, qtbot)
    session.place_ball(90.0, -70.0)
    hosted_window.action_start.trigger()
    qtbot.waitUntil(lambda: session.running and session.loop.ticks > 30, timeout=10000)
    qtbot.waitUntil(lambda: hosted_window.rate_label.text() != "loop — Hz", timeout=3000)
    hosted_window.estop_guard.trigger("test")
    assert hosted_window.state_label.text() == "E-STOP"  # before any event came back
    ticks = session.loop.ticks
    qtbot.wait(300)
    assert session.loop.ticks <= ticks + 1 and session.state == "E-STOP"


def test_a_dead_loop_process_is_a_fault_in_the_status_bar_not_a_traceback(hosted_window, qtbot):
    session = hosted_window.session
    _ready(hosted_window, qtbot)
    hosted_window.action_start.trigger()
    qtbot.waitUntil(lambda: session.running, timeout=10000)
    os.kill(_host_pid(hosted_window), signal.SIGKILL)
    qtbot.waitUntil(lambda: hosted_window.state_label.text() == "FAULT", timeout=5000)
    text = hosted_window.reason_label.text()
    assert "loop's process ended" in text and "Traceback" not in text
    _ready(hosted_window, qtbot)
    hosted_window.action_start.trigger()  # a new process, and the loop runs again
    qtbot.waitUntil(lambda: session.running, timeout=20000)


def test_a_settings_file_may_put_the_loop_back_on_a_thread_of_the_window(
    qtbot, make_window, config_dir
):
    config_dir.mkdir(parents=True, exist_ok=True)
    (config_dir / settings_io.SETTINGS_FILE).write_text('{"loop_process": false}')
    win = make_window(config_dir)
    session = win.session
    assert session.station._host is None and not multiprocessing.active_children()
    win.action_start.trigger()
    qtbot.waitUntil(lambda: session.running, timeout=10000)
    assert session.loop._thread.is_alive()  # the loop is a thread of this process
    assert not multiprocessing.active_children()
    session.stop()
