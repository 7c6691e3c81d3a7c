"""An E-STOP that nothing in the GUI can block, the GUI's heartbeat, and Ctrl-C / SIGTERM.

:class:`EstopGuard` is an application-wide event filter installed by the main window:

- **Esc** in any dialog, message box, popup or menu stops the loop and levels the platform at
  once, while the loop runs (in the main window itself the E-STOP action's application
  shortcut does it). The Esc still closes the dialog or popup, as the user expects.
- A click on the **E-STOP button** while a popup or menu is open (which would otherwise eat the
  click to close itself) stops the loop too.
- A **modal** window that blocks the main window while the loop runs (a message box, a dialog
  not opened through :mod:`stewart_gui.widgets.dialogs`) E-STOPs the loop first: a running loop
  is never left unattended behind a dialog whose modality would block the E-STOP button.
  The app's own file and text dialogs (:mod:`~stewart_gui.widgets.dialogs`) are not modal and
  carry an E-STOP button of their own, so a run can go on while a file is chosen.
- A **heartbeat**: a QTimer calls ``heartbeat()`` every 100 ms; the loop (watching it while it
  drives hardware) levels and holds the plate on its own if the GUI thread stops for 0.5 s.

:func:`install_signal_handlers` makes Ctrl-C and SIGTERM stop the loop, level the platform, save
the settings and quit with status 0 (the handler runs through a wakeup socket watched by a
QSocketNotifier, so it runs at once even while Qt's event loop is in C++).
"""

from __future__ import annotations

import signal
import socket
import time
from collections.abc import Callable

from PySide6.QtCore import QEvent, QObject, QSocketNotifier, Qt, QTimer
from PySide6.QtGui import QKeyEvent, QWindow
from PySide6.QtWidgets import QApplication, QPushButton, QWidget

from stewart_gui.widgets.style import ESTOP_STYLE

HEARTBEAT_MS = 100
#: the loop levels and holds when the GUI is silent this long (while it drives hardware)
HEARTBEAT_TIMEOUT_S = 0.5

_current: EstopGuard | None = None


def current_guard() -> EstopGuard | None:
    """The guard of the open main window, if there is one."""
    return _current


class EstopGuard(QObject):
    """Application event filter that keeps the E-STOP reachable (see the module's text).

    Parameters
    ----------
    window : QWidget
        The main window (its own Esc is its E-STOP action's shortcut; the guard handles the
        other windows).
    estop : callable
        Stops the loop and levels the platform (``session.estop``).
    is_running : callable
        True while the loop drives the platform.
    button : callable, optional
        Returns the E-STOP button (for clicks while a popup is open).
    heartbeat : callable, optional
        Called every :data:`HEARTBEAT_MS` from the GUI thread (``loop.heartbeat``).
    """

    def __init__(
        self,
        window: QWidget,
        *,
        estop: Callable[[], None],
        is_running: Callable[[], bool],
        button: Callable[[], QWidget | None] | None = None,
        heartbeat: Callable[[], None] | None = None,
    ) -> None:
        super().__init__(window)
        self.setObjectName("estop_guard")
        self._window = window
        self._estop = estop
        self._is_running = is_running
        self._button = button or (lambda: None)
        self._heartbeat = heartbeat
        self._last_key: tuple[int, int] | None = None  # (timestamp, type) of the press obeyed
        self.triggered_count = 0
        self.last_reason = ""
        self.last_trigger_perf_s = 0.0  # when the last E-STOP began (perf_counter)
        self.last_done_perf_s = 0.0  # ... and when the loop was stopped and the plate levelled
        app = QApplication.instance()
        if app is not None:
            app.installEventFilter(self)
        self._beat = QTimer(self)
        self._beat.setObjectName("heartbeat_timer")
        self._beat.timeout.connect(self._on_beat)
        self._beat.start(HEARTBEAT_MS)
        global _current
        _current = self
        self.destroyed.connect(_forget)

    # -- the one way in --------------------------------------------------------------------------
    def trigger(self, reason: str = "E-STOP") -> None:
        """E-STOP now: every call is obeyed (an E-STOP is never merged with an earlier one)."""
        self.last_trigger_perf_s = time.perf_counter()
        self.triggered_count += 1
        self.last_reason = reason
        try:
            self._estop()
        except Exception:  # noqa: BLE001 (an E-STOP that fails must still not crash the GUI)
            import traceback

            traceback.print_exc()
        self.last_done_perf_s = time.perf_counter()

    def remove(self) -> None:
        """Stop filtering (the window is closing)."""
        self._beat.stop()
        app = QApplication.instance()
        if app is not None:
            app.removeEventFilter(self)

    def _on_beat(self) -> None:
        if self._heartbeat is not None:
            try:
                self._heartbeat()
            except Exception:  # noqa: BLE001 (no loop yet, or it is being rebuilt)
                pass

    # -- the filter ------------------------------------------------------------------------------
    def eventFilter(self, obj: QObject, event: QEvent) -> bool:  # noqa: N802 (Qt's name)
        kind = event.type()
        if kind in (QEvent.Type.ShortcutOverride, QEvent.Type.KeyPress):
            return self._on_key(obj, event)
        if kind == QEvent.Type.MouseButtonPress and QApplication.activePopupWidget() is not None:
            self._on_popup_click(event)
        elif kind == QEvent.Type.WindowBlocked and obj is self._window:
            if self._safe_running():
                self.trigger("a modal window opened over the running loop")
        return False

    def _on_key(self, obj: QObject, event: QEvent) -> bool:
        if not isinstance(event, QKeyEvent) or event.key() != Qt.Key.Key_Escape:
            return False
        if event.modifiers() & ~Qt.KeyboardModifier.KeypadModifier:
            return False
        if not self._outside_main_window(obj):
            return False  # the main window: its E-STOP action's shortcut
        # One press reaches the window, then its focus widget, as ShortcutOverride then KeyPress:
        # obey it once. (Each press has its own timestamp.)
        stamp = event.timestamp()
        if self._last_key is None or self._last_key[0] != stamp:
            self._last_key = (stamp, int(event.type().value))
            if self._safe_running():
                self.trigger("Esc")
        if event.type() == QEvent.Type.ShortcutOverride:
            # Esc stays the dialog's or popup's own key (it closes it), not the main window's
            # E-STOP shortcut: with the loop stopped, Esc in a dialog only closes the dialog.
            event.accept()
            return True
        return False

    def _outside_main_window(self, obj: QObject) -> bool:
        """A popup is open, or ``obj`` (a widget or a window) is not the main window's."""
        if QApplication.activePopupWidget() is not None:
            return True
        if isinstance(obj, QWidget):
            return obj.window() is not self._window
        if isinstance(obj, QWindow):  # key events reach a window before its focus widget
            return obj is not self._window.windowHandle()
        return False

    def _on_popup_click(self, event: QEvent) -> None:
        button = self._button()
        if button is None or not button.isVisible():
            return
        pos = event.globalPosition().toPoint()  # type: ignore[attr-defined]
        local = button.mapFromGlobal(pos)
        if button.rect().contains(local):
            self.trigger("E-STOP button")

    def _safe_running(self) -> bool:
        try:
            return bool(self._is_running())
        except Exception:  # noqa: BLE001
            return False


def _forget() -> None:
    global _current
    _current = None


def estop_button(parent: QWidget, guard: EstopGuard | None = None) -> QPushButton:
    """A red E-STOP button for a dialog that covers the main window's."""
    button = QPushButton("E-STOP (Esc)", parent)
    button.setObjectName("dialog_estop")
    button.setStyleSheet(ESTOP_STYLE)
    button.setAutoDefault(False)
    button.setDefault(False)
    button.setFocusPolicy(Qt.FocusPolicy.NoFocus)
    button.setToolTip("Emergency stop: level the platform and stop the loop")

    def press() -> None:
        target = guard or current_guard()
        if target is not None:
            target.trigger("dialog E-STOP button")

    button.clicked.connect(press)
    return button


# -- Ctrl-C and SIGTERM ---------------------------------------------------------------------------


class _SignalRelay(QObject):
    """Turns SIGINT/SIGTERM into a call on the Qt thread, at once."""

    def __init__(self, on_signal: Callable[[int], None], parent: QObject | None = None) -> None:
        super().__init__(parent)
        self.received: list[int] = []
        self._on_signal = on_signal
        self._read, self._write = socket.socketpair()
        self._read.setblocking(False)
        self._write.setblocking(False)
        self._old_fd = signal.set_wakeup_fd(self._write.fileno())
        self._old = {}
        for sig in (signal.SIGINT, signal.SIGTERM):
            self._old[sig] = signal.signal(sig, self._handler)
        self._notifier = QSocketNotifier(self._read.fileno(), QSocketNotifier.Type.Read, self)
        self._notifier.activated.connect(self._on_wakeup)
        # The notifier wakes Qt; this timer is the fallback that gives Python a moment anyway.
        self._timer = QTimer(self)
        self._timer.timeout.connect(self._dispatch)
        self._timer.start(250)

    def _handler(self, signum, _frame) -> None:  # runs in the main thread, between bytecodes
        self.received.append(signum)

    def _on_wakeup(self) -> None:
        try:
            while self._read.recv(64):
                pass
        except OSError:
            pass  # drained
        self._dispatch()

    def _dispatch(self) -> None:
        while self.received:
            self._on_signal(self.received.pop(0))

    def restore(self) -> None:
        """Put the previous handlers back."""
        self._timer.stop()
        self._notifier.setEnabled(False)
        for sig, old in self._old.items():
            signal.signal(sig, old)
        signal.set_wakeup_fd(self._old_fd)
        self._read.close()
        self._write.close()


def install_signal_handlers(
    window, *, estop: Callable[[], None], quit_app: bool = True
) -> _SignalRelay | None:
    """Ctrl-C and SIGTERM: E-STOP (level, stop), then close the window (which saves the
    settings and layout and releases the devices); the application then exits with status 0
    (``quit_app=False`` leaves that to the caller: ``QApplication.exit`` outside ``exec`` would
    make every later local event loop return at once).

    Returns the relay (``restore()`` undoes it), or None off the main thread.
    """
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    def on_signal(signum: int) -> None:
        name = signal.Signals(signum).name
        print(f"stewart-gui: {name}: levelling the platform, saving settings, quitting")
        try:
            estop()
        except Exception:  # noqa: BLE001 (quit anyway; the devices close on the way out)
            import traceback

            traceback.print_exc()
        window.close()
        app = QApplication.instance()
        if app is not None and quit_app:
            app.exit(0)

    return _SignalRelay(on_signal, window)
