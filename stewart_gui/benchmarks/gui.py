"""Bench cases for the desktop application, driven offscreen.

- launch: from spawning ``python`` to the main window shown (imports included), beside a bare
  PySide6 window measured the same way;
- the GUI thread's work per display refresh with the loop running on the simulator and every
  pane visible, at the 95th percentile: one refresh is the run of pane timer callbacks that the
  event loop executes back to back (pauses under 0.5 ms between them count as one block);
- how often the plots redraw;
- the loop's rate with the window open beside the same session's loop headless;
- idle cost: the CPU the window takes with the loop stopped (the camera preview live, nothing
  moving), shown and minimised, against the issue's budget of 15 % of a core.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from stewart_gui.benchmarks import BenchRow

_LAUNCH_OURS = """
import sys, time
from PySide6.QtWidgets import QApplication
app = QApplication([])
from stewart_gui.app import dispose, show_window
w = show_window(sys.argv[1]); app.processEvents()
print(time.time()); app.processEvents(); w.close(); dispose(w)
"""
_IDLE = """
import os, sys, time
from PySide6.QtWidgets import QApplication
app = QApplication([])
from stewart_gui.app import dispose, show_window
hosted = sys.argv[4] == "hosted"
w = show_window(sys.argv[1], loop_process=hosted)
def spin(seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        app.processEvents()
        time.sleep(0.002)
def host_cpu_s():
    # the loop's own process, when it has one (Linux: /proc), counted with the window's
    host = w.session.station._host
    if host is None:
        return 0.0
    with open(f"/proc/{host.pid}/stat") as f:
        fields = f.read().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")
spin(3.0)  # devices open, the preview starts and settles
while hosted and not w.session.available:
    spin(0.1)
spin(3.0 if hosted else 0.0)
if sys.argv[2] == "minimised":
    w.showMinimized()
    spin(0.5)
c0, h0, t0 = time.process_time(), host_cpu_s(), time.perf_counter()
spin(float(sys.argv[3]))
print((time.process_time() - c0 + host_cpu_s() - h0) / (time.perf_counter() - t0))
w.close(); dispose(w)
"""
_LAUNCH_BARE = """
import time
from PySide6.QtWidgets import QApplication, QLabel, QMainWindow
app = QApplication([])
w = QMainWindow(); w.setCentralWidget(QLabel("hello")); w.resize(1500, 950); w.show()
app.processEvents(); print(time.time()); w.close()
"""


def _env() -> dict:
    env = dict(os.environ)
    env.setdefault("QT_QPA_PLATFORM", "offscreen")
    root = str(Path(__file__).resolve().parents[2])
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    return env


def _launch_s(script: str, config: str) -> float:
    start = time.time()
    out = subprocess.run(
        [sys.executable, "-c", script, config],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=120,
        check=True,
    ).stdout
    return float(out.strip().splitlines()[-1]) - start


def _idle_cpu_fraction(config: str, state: str, seconds: float, loop: str = "thread") -> float:
    """CPU time per second of wall time of a window left alone (``state``: "shown" or
    "minimised"), in its own process so nothing else is counted; with ``loop="hosted"`` the loop
    runs in its own process (settings.loop_process), whose CPU is counted too."""
    out = subprocess.run(
        [sys.executable, "-c", _IDLE, config, state, str(seconds), loop],
        capture_output=True,
        text=True,
        env=_env(),
        timeout=120,
        check=True,
    ).stdout
    return float(out.strip().splitlines()[-1])


def _app():
    os.environ.setdefault("QT_QPA_PLATFORM", "offscreen")
    from PySide6.QtWidgets import QApplication

    return QApplication.instance() or QApplication([])


def _spin(app, seconds: float) -> None:
    end = time.perf_counter() + seconds
    while time.perf_counter() < end:
        app.processEvents()
        time.sleep(0.001)


def _loop_rate(session, app, seconds: float) -> float:
    while not session.available:  # the loop's process opens the devices
        _spin(app, 0.1)
    session.place_ball(100.0, 80.0)
    session.start()
    while not session.running:
        _spin(app, 0.1)
    _spin(app, 1.0)  # warm up: the first frames search the whole image for the plate
    ticks0, t0 = session.loop.ticks, time.perf_counter()
    _spin(app, seconds)
    rate = (session.loop.ticks - ticks0) / (time.perf_counter() - t0)
    session.stop()
    return rate


def _timed_callbacks(record: list):
    """Wrap every pane's timer slot so each call is recorded as (start_s, end_s)."""
    from stewart_gui.widgets import (
        camera_pane,
        controller_pane,
        hardware_pane,
        hsv_pane,
        main_window,
        platform_pane,
        plots_pane,
        simulator_pane,
    )

    slots = [
        (camera_pane.CameraPane, "_on_refresh"),
        (plots_pane.PlotsPane, "_on_refresh"),
        (platform_pane.PlatformPane, "_on_refresh"),
        (controller_pane.ControllerPane, "_on_refresh"),
        (hsv_pane.HsvPane, "_on_refresh"),
        (hardware_pane.HardwarePane, "_on_refresh"),
        (simulator_pane.SimulatorPane, "_on_refresh"),
        (main_window.MainWindow, "_on_status_tick"),
    ]
    originals = []
    for cls, name in slots:
        original = getattr(cls, name)
        originals.append((cls, name, original))

        @functools.wraps(original)
        def timed(self, *args, _original=original):
            t = time.perf_counter()
            _original(self, *args)
            end = time.perf_counter()
            record.append((t, end))

        setattr(cls, name, timed)
    return originals


def run(quick: bool) -> list[BenchRow]:
    from stewart_gui.app import dispose
    from stewart_gui.settings import Settings
    from stewart_gui.widgets.plots_pane import PlotsPane
    from stewart_gui.widgets.session import Session

    seconds = 4.0 if quick else 15.0
    repeat = 1 if quick else 3
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        ours = [_launch_s(_LAUNCH_OURS, str(Path(tmp) / f"launch{i}")) for i in range(repeat)]
        bare = [_launch_s(_LAUNCH_BARE, tmp) for _ in range(repeat)]
    rows.append(
        BenchRow(
            "gui",
            "launch to main window shown",
            float(np.median(ours)) * 1e6,
            reference_us=float(np.median(bare)) * 1e6,
            reference_name="a bare PySide6 window, launched the same way",
            target="≤ 2 s",
            extra={"runs": repeat},
        )
    )

    with tempfile.TemporaryDirectory() as tmp:
        for state, loop in (("shown", "thread"), ("minimised", "thread"), ("shown", "hosted")):
            folder = str(Path(tmp) / f"{state}-{loop}")
            fraction = _idle_cpu_fraction(folder, state, 4.0 if quick else 10.0, loop)
            where = ", + the loop's process (settings.loop_process)" if loop == "hosted" else ""
            rows.append(
                BenchRow(
                    "gui",
                    f"idle CPU per second, window {state}{where}",
                    fraction * 1e6,
                    reference_us=0.15e6,
                    reference_name="the issue's budget: 15 % of a core",
                    target="≤ 15 % of a core (ratio ≥ 1), loop stopped, preview live",
                    extra={"% of a core": round(100 * fraction, 1)},
                )
            )

    app = _app()
    with tempfile.TemporaryDirectory() as tmp:
        headless = Session(settings=Settings(), config_dir=Path(tmp))
        headless.prepare()
        headless_hz = _loop_rate(headless, app, seconds)
        headless.shutdown()

    record: list = []
    originals = _timed_callbacks(record)
    draws = []
    plots_refresh = PlotsPane.refresh

    def counted(self):
        drew = plots_refresh(self)
        if drew:
            draws.append(time.perf_counter())
        return drew

    PlotsPane.refresh = counted
    try:
        with tempfile.TemporaryDirectory() as tmp:
            window = window_with_every_pane(tmp)
            _spin(app, 0.5)
            record.clear()
            draws.clear()
            t_start = time.perf_counter()
            gui_hz = _loop_rate(window.session, app, seconds)
            t_end = time.perf_counter()
            window.close()
            dispose(window)
    finally:
        PlotsPane.refresh = plots_refresh
        for cls, name, original in originals:
            setattr(cls, name, original)

    calls = sorted((a, b) for a, b in record if t_start + 1.0 <= a and b <= t_end)
    rows.append(
        refresh_work_row(
            "gui",
            "GUI thread work per refresh (p95)",
            "≤ 8 ms at p95, loop on the simulator, all panes visible",
            calls,
        )
    )
    span = (draws[-1] - draws[0]) if len(draws) > 1 else 0.0
    plot_hz = (len(draws) - 1) / span if span > 0 else 0.0
    rows.append(
        BenchRow(
            "gui",
            "plot redraw period",
            1e6 / plot_hz if plot_hz else float("inf"),
            reference_us=1e6 / 30,
            reference_name="30 Hz",
            target="plots at ≥ 30 Hz (ratio ≥ 1)",
            extra={"plots Hz": round(plot_hz, 1)},
        )
    )
    rows.append(
        BenchRow(
            "gui",
            "loop tick period with the window open",
            1e6 / gui_hz,
            reference_us=1e6 / headless_hz,
            reference_name="the same loop, headless (no window)",
            target="loop rate within 5% of headless (ratio ≥ 0.95)",
            extra={"with GUI Hz": round(gui_hz, 1), "headless Hz": round(headless_hz, 1)},
        )
    )
    return rows


def window_with_every_pane(config_dir: str):
    """The main window at 1600×1000 with every pane shown, none tabbed away (the worst case)."""
    from stewart_gui.app import build_window

    window = build_window(config_dir)
    window.resize(1600, 1000)
    window.show()
    for dock in window.docks.values():
        dock.setFloating(True)
        dock.show()
    return window


def refresh_work_row(
    group: str, label: str, target: str, calls: list[tuple[float, float]]
) -> BenchRow:
    """The bench row of the GUI work per refresh (p95) against the issue's 8 ms budget."""
    blocks = refresh_blocks(calls)
    work_s = np.array([work for _a, _b, work in blocks]) if blocks else np.zeros(1)
    return BenchRow(
        group,
        label,
        float(np.percentile(work_s, 95)) * 1e6,
        reference_us=8000.0,
        reference_name="the issue's budget: 8 ms",
        target=target,
        extra={
            "median ms": round(float(np.median(work_s)) * 1e3, 2),
            "worst ms": round(float(work_s.max()) * 1e3, 2),
            "callbacks": len(calls),
            "refreshes": len(blocks),
        },
    )


def refresh_blocks(calls: list[tuple[float, float]]) -> list[list[float]]:
    """Timed GUI callbacks ``(start_s, end_s)``, sorted, grouped into refreshes: callbacks less
    than 0.5 ms apart belong to one refresh. Each block is ``[start_s, end_s, work_s]``."""
    blocks: list[list[float]] = []
    for a, b in calls:
        if blocks and a - blocks[-1][1] < 0.5e-3:
            blocks[-1][1] = b
            blocks[-1][2] += b - a
        else:
            blocks.append([a, b, b - a])
    return blocks
