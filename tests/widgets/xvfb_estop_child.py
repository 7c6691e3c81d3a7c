"""Run by test_estop_xvfb.py in a child process on a real X server (Xvfb): the main window on
the simulator with the loop running (in its own process, as the app runs it), a file dialog open,
then real X input through the XTEST extension (what xdotool uses): Esc, then a click on the main
window's E-STOP button. Prints one JSON line of what happened and how long each step took."""

from __future__ import annotations

import ctypes
import ctypes.util
import json
import subprocess
import sys
import time

XK_ESCAPE = 0xFF1B
XK_F9 = 0xFFC6  # a key that types nothing and does nothing in the dialog


class Xtest:
    """Real X input events through libXtst (the XTEST extension), timed to the microsecond."""

    def __init__(self) -> None:
        self.x11 = ctypes.CDLL(ctypes.util.find_library("X11") or "libX11.so.6")
        self.xtst = ctypes.CDLL(ctypes.util.find_library("Xtst") or "libXtst.so.6")
        self.x11.XOpenDisplay.restype = ctypes.c_void_p
        self.x11.XOpenDisplay.argtypes = [ctypes.c_char_p]
        self.x11.XKeysymToKeycode.argtypes = [ctypes.c_void_p, ctypes.c_ulong]
        self.x11.XFlush.argtypes = [ctypes.c_void_p]
        self.x11.XSync.argtypes = [ctypes.c_void_p, ctypes.c_int]
        self.xtst.XTestFakeKeyEvent.argtypes = [
            ctypes.c_void_p,
            ctypes.c_uint,
            ctypes.c_int,
            ctypes.c_ulong,
        ]
        self.xtst.XTestFakeButtonEvent.argtypes = [
            ctypes.c_void_p,
            ctypes.c_uint,
            ctypes.c_int,
            ctypes.c_ulong,
        ]
        self.dpy = self.x11.XOpenDisplay(None)
        if not self.dpy:
            raise OSError("cannot open the X display")

    def key(self, keysym: int) -> None:
        code = self.x11.XKeysymToKeycode(self.dpy, keysym)
        self.xtst.XTestFakeKeyEvent(self.dpy, code, 1, 0)
        self.xtst.XTestFakeKeyEvent(self.dpy, code, 0, 0)
        self.x11.XSync(self.dpy, 0)

    def click(self, button: int = 1) -> None:
        self.xtst.XTestFakeButtonEvent(self.dpy, button, 1, 0)
        self.xtst.XTestFakeButtonEvent(self.dpy, button, 0, 0)
        self.x11.XSync(self.dpy, 0)


def _KeySpy(seen):  # noqa: N802 (a class made on demand: Qt is imported in main)
    from PySide6.QtCore import QEvent, QObject

    class Spy(QObject):
        def eventFilter(self, obj, event):  # noqa: N802
            if event.type() == QEvent.Type.KeyPress and not seen:
                seen.append(time.perf_counter())
            return False

    return Spy()


def main() -> int:
    from PySide6.QtCore import QTimer
    from PySide6.QtWidgets import QApplication, QWidget

    app = QApplication(sys.argv[:1])
    from stewart_gui.app import build_window
    from stewart_gui.widgets import dialogs

    win = build_window(None)
    win.show()
    session = win.session
    guard = win.estop_guard
    x = Xtest()
    out: dict = {"platform": app.platformName(), "gestures": []}

    def wait(cond, timeout_s=20.0):
        end = time.monotonic() + timeout_s
        while not cond() and time.monotonic() < end:
            app.processEvents()
            time.sleep(0.002)
        return cond()

    def estop_flag() -> bool:  # what the loop's process reads before each tick
        return bool(session.station._host.estop_pressed)

    def start_running() -> bool:
        # Start is offered once the loop's process has opened the devices.
        wait(win.action_start.isEnabled, timeout_s=60.0)
        session.place_ball(90.0, -70.0)
        win.action_start.trigger()
        return wait(lambda: session.running) and wait(
            lambda: len(session.telemetry(0.5).get("t_s", [])) > 5
        )

    def gesture(name, prepare, send):
        """Open the CSV export dialog; once it is up and active, the gesture; time to E-STOP."""
        record = {"gesture": name}

        def when_open(tries=[0]):  # noqa: B006 (a counter across retries)
            d = dialogs.current_dialog()
            tries[0] += 1
            if (d is None or not d.isActiveWindow()) and tries[0] < 200:
                QTimer.singleShot(20, when_open)
                return
            record["dialog_open"] = d is not None and d.isVisible()
            record["dialog_active"] = d is not None and d.isActiveWindow()
            record["state_before"] = session.state
            record["estop_flag_before"] = estop_flag()
            record["triggers_before"] = guard.triggered_count
            # Baseline: how long this GUI, as busy as it is now, takes to see a plain key.
            seen: list[float] = []
            spy = _KeySpy(seen)
            app.installEventFilter(spy)
            delays = []
            for _ in range(5):
                seen.clear()
                t = time.perf_counter()
                x.key(XK_F9)
                wait(lambda: bool(seen), timeout_s=2.0)
                if seen:
                    delays.append((seen[0] - t) * 1e3)
            app.removeEventFilter(spy)
            record["ms_plain_key_delivery"] = sorted(delays)
            prepare()
            t0 = time.perf_counter()
            send()
            t_sent = time.perf_counter()
            wait(lambda: guard.last_done_perf_s > t0, timeout_s=5.0)
            t1 = guard.last_done_perf_s if guard.last_done_perf_s > t0 else None
            record["state_after"] = session.state
            record["estop_flag_after"] = estop_flag()
            ticks = session.loop.ticks
            wait(lambda: False, timeout_s=0.3)
            record["ticks_after_estop"] = int(session.loop.ticks - ticks)
            record["triggers_after"] = [guard.triggered_count, guard.last_reason]
            if t1 is not None:
                record["ms_gesture_to_estop"] = (t1 - t0) * 1e3
                record["ms_sending"] = (t_sent - t0) * 1e3
                record["ms_delivery"] = (guard.last_trigger_perf_s - t0) * 1e3
            # (Still inside the dialog's own event loop: it is closed, not yet returned.)
            wait(lambda: not d.isVisible(), timeout_s=0.5)
            record["dialog_closed_by_gesture"] = not d.isVisible()
            if d.isVisible():
                d.reject()

        QTimer.singleShot(0, when_open)
        win.panes["dock_plots"]._on_csv_clicked()  # returns when the dialog closes
        out["gestures"].append(record)

    try:
        if not start_running():
            out["error"] = "the loop did not start"
        else:
            for _ in range(3):
                gesture("Esc", lambda: None, lambda: x.key(XK_ESCAPE))
                if not start_running():
                    out["error"] = "the loop did not start again"
                    break
            if "error" in out:
                pass
            elif not start_running():
                out["error"] = "the loop did not start again"
            else:
                button = win.findChild(QWidget, "button_estop")
                centre = button.mapToGlobal(button.rect().center())
                move = ["xdotool", "mousemove", "--sync", str(centre.x()), str(centre.y())]
                gesture(
                    "click E-STOP",
                    lambda: subprocess.run(move, check=True, timeout=10),
                    x.click,
                )
    finally:
        print(json.dumps(out), flush=True)
        win.close()
        app.processEvents()
    return 0


if __name__ == "__main__":
    sys.exit(main())
