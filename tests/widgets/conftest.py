"""Widget-test fixtures: a leak guard on every test, and a main window built on tmp settings.

The window runs its live loop in its own process, as ``stewart-gui`` does. A test that needs the
loop's internals in this process (the simulator object, the loop's thread, the rig's class) is
marked ``@pytest.mark.loop_in_process`` (or a module sets ``pytestmark``): the ``window`` and
``make_window`` fixtures then build it with ``loop_process=False``.
"""

from __future__ import annotations

import gc
import multiprocessing
import os
import threading
from pathlib import Path

# Offscreen, on one 1920x1200 screen (the plugin's default 800x600 would clamp restored windows).
if os.environ.get("QT_QPA_PLATFORM", "offscreen") == "offscreen":
    os.environ["QT_QPA_PLATFORM"] = (
        f"offscreen:configfile={Path(__file__).with_name('offscreen_screen.json')}"
    )

import pytest  # noqa: E402


def pytest_configure(config):
    config.addinivalue_line(
        "markers",
        "loop_in_process: the window's loop on a thread of the test's process "
        "(settings.loop_process off), for tests that reach into the loop or the simulator",
    )


def _qt_objects(kind):
    return [o for o in gc.get_objects() if isinstance(o, kind)]


@pytest.fixture(autouse=True)
def leak_guard(qapp):
    """Fail a test that leaves a thread, a running timer or thread, or a visible window behind.

    Autouse fixtures are set up first and torn down last, so this runs after qtbot has closed
    the widgets it was given.
    """
    from PySide6.QtCore import QCoreApplication, QEvent, QThread, QTimer

    threads_before = set(threading.enumerate())
    children_before = set(multiprocessing.active_children())
    windows_before = {id(w) for w in qapp.topLevelWidgets() if w.isVisible()}
    timers_before = {id(t) for t in _qt_objects(QTimer) if _alive(t) and t.isActive()}
    yield
    # Let deleteLater() and queued cross-thread signals run before looking.
    for _ in range(3):
        QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
        qapp.processEvents()
    leaked_threads = []
    for thread in set(threading.enumerate()) - threads_before:
        thread.join(timeout=2.0)  # a stopping thread is given a moment; a running one is a leak
        if thread.is_alive() and not thread.daemon:
            leaked_threads.append(thread.name)
        elif thread.is_alive():
            leaked_threads.append(thread.name + " (daemon)")
    children = _children_left(children_before)
    gc.collect()
    windows = [w for w in qapp.topLevelWidgets() if w.isVisible() and id(w) not in windows_before]
    timers = [
        t for t in _qt_objects(QTimer) if _alive(t) and t.isActive() and id(t) not in timers_before
    ]
    qthreads = [t for t in _qt_objects(QThread) if _alive(t) and t.isRunning()]
    problems = []
    if leaked_threads:
        problems.append(f"threads left running: {leaked_threads}")
    if children:
        problems.append(f"child processes left running: {children}")
    if windows:
        names = [w.objectName() or type(w).__name__ for w in windows]
        problems.append(f"windows left open: {names}")
        for w in windows:
            w.close()
    if timers:
        problems.append(f"timers left running: {[t.objectName() or repr(t) for t in timers]}")
        for t in timers:
            t.stop()
    if qthreads:
        problems.append(f"QThreads left running: {len(qthreads)}")
    assert not problems, "; ".join(problems)


def _children_left(before, timeout_s: float = 10.0) -> list[str]:
    """The multiprocessing children this test started that are still alive after ``timeout_s``
    (a closing window's loop process is given that long to level and end); they are killed."""
    import time

    deadline = time.monotonic() + timeout_s
    while True:
        left = [c for c in multiprocessing.active_children() if c not in before]
        if not left or time.monotonic() > deadline:
            break
        time.sleep(0.05)
    for child in left:
        child.kill()
        child.join(2.0)
    return [f"{c.name} (pid {c.pid})" for c in left]


def _alive(obj) -> bool:
    import shiboken6

    return shiboken6.isValid(obj)


@pytest.fixture
def config_dir(tmp_path):
    """The settings folder the autouse fixture in tests/conftest.py points the app at."""
    return tmp_path / "config"


@pytest.fixture
def loop_process(request) -> bool | None:
    """False for a test marked ``loop_in_process``; else None: as the settings say (the loop in
    its own process unless the test's settings file turns it off), as the app does."""
    return False if request.node.get_closest_marker("loop_in_process") else None


@pytest.fixture
def make_window(qtbot, loop_process):
    """Build, show and wait for a main window on the settings in a folder: it returns once Start
    is offered (the loop's process, if any, has opened the devices and the window has heard of
    it); closed after the test."""
    from stewart_gui.app import build_window

    made = []

    def make(folder, size=None):
        win = build_window(str(folder), loop_process=loop_process)
        made.append(win)
        qtbot.addWidget(win)
        if size is not None:
            win.resize(*size)
        win.show()
        qtbot.waitExposed(win)
        qtbot.waitUntil(win.action_start.isEnabled, timeout=30000)
        return win

    yield make
    for win in made:
        win.close()


@pytest.fixture
def window(make_window, config_dir):
    """The real main window on settings in tmp_path, shown offscreen, closed after the test."""
    return make_window(config_dir)
