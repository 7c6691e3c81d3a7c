"""Widget-test fixtures: a leak guard on every test, and a main window built on tmp settings."""

from __future__ import annotations

import gc
import os
import threading
from pathlib import Path

# Offscreen, on one 1920x1200 screen (the plugin's default 800x600 would clamp restored windows).
if os.environ.get("QT_QPA_PLATFORM", "offscreen") == "offscreen":
    os.environ["QT_QPA_PLATFORM"] = (
        f"offscreen:configfile={Path(__file__).with_name('offscreen_screen.json')}"
    )

import pytest  # noqa: E402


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
    gc.collect()
    windows = [w for w in qapp.topLevelWidgets() if w.isVisible() and id(w) not in windows_before]
    timers = [
        t for t in _qt_objects(QTimer) if _alive(t) and t.isActive() and id(t) not in timers_before
    ]
    qthreads = [t for t in _qt_objects(QThread) if _alive(t) and t.isRunning()]
    problems = []
    if leaked_threads:
        problems.append(f"threads left running: {leaked_threads}")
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


def _alive(obj) -> bool:
    import shiboken6

    return shiboken6.isValid(obj)


@pytest.fixture
def config_dir(tmp_path):
    """The settings folder the autouse fixture in tests/conftest.py points the app at."""
    return tmp_path / "config"


@pytest.fixture
def window(qtbot, config_dir):
    """The real main window on settings in tmp_path, shown offscreen, closed after the test."""
    from stewart_gui.app import build_window

    win = build_window(str(config_dir))
    qtbot.addWidget(win)
    win.show()
    qtbot.waitExposed(win)
    yield win
    win.close()
