"""The desktop application: :func:`run_app` is what ``stewart-gui`` runs."""

from __future__ import annotations

import argparse
import sys


def build_window(
    config: str | None = None, *, prepare: bool = True, loop_process: bool | None = None
):
    """Create the session and the main window from the settings in ``config`` (or the default).

    Returns the window (not shown). A settings file that cannot be read is set aside and the
    defaults are used; the window's status bar says so. ``prepare=False`` leaves opening the
    camera, board and simulator to the caller (``window.session.prepare()``). The live loop runs
    in its own process unless ``loop_process`` (default: ``settings.loop_process``, true) is off;
    the argument is not written into the settings.
    """
    from stewart_gui import settings as settings_io
    from stewart_gui.widgets.main_window import MainWindow
    from stewart_gui.widgets.session import Session

    folder = settings_io.config_dir(config)
    settings, problem = settings_io.load_settings(folder)
    session = Session(settings=settings, config_dir=folder, loop_process=loop_process)
    window = MainWindow(session=session)
    session.setParent(window)
    window.restore_layout()
    if prepare:
        session.prepare()
    if problem:
        _say_after_devices(session, problem)
    return window


def _say_after_devices(session, text: str) -> None:
    """Post ``text`` after what the opened devices say (with the loop in its own process, that
    comes a moment later and would hide it), as it comes when they open here."""
    if not session.station.loop_process or session.available:
        session.message_posted.emit(text, 15000)
        return

    def say() -> None:
        session.devices_changed.disconnect(say)
        session.message_posted.emit(text, 15000)

    session.devices_changed.connect(say)


def show_window(config: str | None = None, *, loop_process: bool | None = None):
    """Build and show the main window; the devices open just after it is on screen (with the
    loop in its own process, that process is asked for then, never waited for)."""
    from PySide6.QtCore import QTimer

    window = build_window(config, prepare=False, loop_process=loop_process)
    window.show()
    QTimer.singleShot(0, window.session.prepare)
    return window


def _report_errors_in(window) -> None:
    """An unexpected error in a slot becomes a status-bar message (the details go to stderr),
    never a dialog over the platform or a dead window."""
    import traceback

    def hook(kind, value, tb):
        traceback.print_exception(kind, value, tb)
        window.statusBar().showMessage(
            f"Internal error: {kind.__name__}: {value} (details on the console)", 15000
        )

    sys.excepthook = hook


def dispose(window) -> None:
    """Delete a closed window and its panes now, while Qt is still whole.

    Left to the interpreter's exit, Python may free Qt objects in an order that crashes.
    """
    import gc

    from PySide6.QtCore import QCoreApplication, QEvent

    window.deleteLater()
    QCoreApplication.sendPostedEvents(None, QEvent.Type.DeferredDelete)
    gc.collect()


def run_app(args: argparse.Namespace) -> int:
    """Start the Qt application with the main window; returns the exit status."""
    from PySide6.QtWidgets import QApplication

    app = QApplication.instance() or QApplication(sys.argv[:1])
    app.setApplicationName("Stewart GUI")
    app.setOrganizationName("stewart-gui")
    window = show_window(getattr(args, "config", None))
    _report_errors_in(window)
    from stewart_gui.widgets.estop import install_signal_handlers

    # Ctrl-C / SIGTERM: level the platform, stop the loop, save, exit 0 (no traceback).
    relay = install_signal_handlers(window, estop=window.session.estop)
    print(
        f"stewart-gui: window open; settings in {window.session.config_dir} "
        "(Ctrl-C quits: platform levelled, settings saved)",
        file=sys.stderr,
        flush=True,
    )
    status = app.exec()
    if relay is not None:
        relay.restore()
    dispose(window)
    return status
