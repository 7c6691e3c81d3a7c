"""Bench cases for the station: the live loop with the window open and an experiment running.

The issue's target: the loop on the simulator, every pane visible, an experiment running (in its
own process, as the Simulator pane runs it): loop rate ≥ 95 % of the same loop headless (a
:class:`~stewart_gui.core.station.Station` with no window and no experiment), tick period p99
within 3 ms of the nominal period, and the GUI thread's work per refresh p95 ≤ 8 ms (one refresh
is the run of pane timer callbacks the event loop executes back to back, as in the ``gui`` group).

The loop runs in its own process (``settings.loop_process``, :mod:`stewart_gui.core.loop_host`):
tick periods are the gaps between the host's own tick stamps (taken in its process, after each
tick), headless, with the window, and with the window and an experiment, in one run. The last
rows are the reference: the same window and experiment with the loop on a thread of the GUI's
process (the default), its periods from the loop's ``tick_done`` events.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import numpy as np

from stewart_gui.benchmarks import BenchRow
from stewart_gui.benchmarks.gui import (
    _app,
    _spin,
    _timed_callbacks,
    refresh_work_row,
    window_with_every_pane,
)

#: The experiment kept running beside the live loop: four corners of this many simulated seconds.
EXPERIMENT_S = 120.0


def _measure(station, seconds: float, spin) -> tuple[float, np.ndarray]:
    """(ticks per second, tick periods in s) of ``station``'s running loop over ``seconds``."""
    if station.loop_process:
        t0 = time.monotonic()
        spin(seconds)
        stamps = station.loop.tick_stamps()
        stamps = stamps[stamps >= t0]
    else:
        got: list[float] = []

        def stamp(_index: int) -> None:
            got.append(time.monotonic())

        station.loop.tick_done.connect(stamp)
        spin(seconds)
        station.loop.tick_done.disconnect(stamp)
        stamps = np.asarray(got)
    if len(stamps) < 2:
        return 0.0, np.full(1, np.inf)
    return (len(stamps) - 1) / float(stamps[-1] - stamps[0]), np.diff(stamps)


def _start(station, spin) -> None:
    deadline = time.monotonic() + 30.0
    while not station.available and time.monotonic() < deadline:
        spin(0.05)  # the loop's process starts beside the window
    station.place_ball(100.0, 80.0)
    station.start()
    spin(1.0)  # warm up: the first frames search the whole image for the plate
    if not station.running:
        raise RuntimeError(f"the loop did not start: {station.reason}")


def _headless(seconds: float) -> tuple[float, np.ndarray, float]:
    from stewart_gui.core.station import Station
    from stewart_gui.settings import Settings

    station = Station(Settings(), loop_process=True)
    station.prepare()
    try:
        _start(station, time.sleep)
        rate, periods = _measure(station, seconds, time.sleep)
        nominal = station.loop.config.period_s
    finally:
        station.shutdown()
    return rate, periods, nominal


def _row(name, rate, periods, nominal, headless_hz, extra) -> list[BenchRow]:
    p99 = float(np.percentile(periods, 99)) if periods.size else float("inf")
    return [
        BenchRow(
            "station",
            f"loop rate, {name}",
            1e6 / rate,
            reference_us=1e6 / headless_hz,
            reference_name="the same station's loop headless (no window, no experiment)",
            target="ratio ≥ 0.95 (loop rate ≥ 95 % of headless)",
            extra={"Hz": round(rate, 1), "headless Hz": round(headless_hz, 1), **extra},
        ),
        BenchRow(
            "station",
            f"tick period p99, {name}",
            p99 * 1e6,
            reference_us=nominal * 1e6,
            reference_name="the nominal period (one tick per camera frame)",
            target=f"≤ nominal + 3 ms ({(nominal + 0.003) * 1e3:.2f} ms)",
            extra={
                "median ms": round(float(np.median(periods)) * 1e3, 2),
                "p99 - nominal ms": round((p99 - nominal) * 1e3, 2),
                "worst ms": round(float(periods.max()) * 1e3, 2),
                "ticks": int(periods.size + 1),
            },
        ),
    ]


def _window_run(app, seconds: float, *, loop_process: bool, record: list):
    """The window with every pane: (alone, with an experiment) measurements and what ran."""
    from stewart_gui import settings as settings_io
    from stewart_gui.app import dispose
    from stewart_gui.settings import Settings

    with tempfile.TemporaryDirectory() as tmp:
        settings_io.save_settings(Path(tmp), Settings(loop_process=loop_process))
        window = window_with_every_pane(tmp)

        def spin(s: float) -> None:
            _spin(app, s)

        try:
            spin(0.5)
            station = window.session.station
            pane = window.panes["dock_simulator"]
            pane.start_combo.setCurrentIndex(0)  # four corners
            pane.duration.setValue(EXPERIMENT_S)
            _start(station, spin)
            alone = _measure(station, seconds, spin)
            if not pane.run_experiment():
                raise RuntimeError("the experiment did not start: " + pane.message.text())
            # Measured once the job runs (its interpreter's start and imports are not the
            # experiment's steady cost): its first progress message, read by the pane's timer.
            job = station.job
            deadline = time.perf_counter() + 30.0
            while job.fraction == 0.0 and not job.finished and time.perf_counter() < deadline:
                spin(0.1)
            record.clear()
            t_start = time.perf_counter()
            loaded = _measure(station, seconds, spin)
            t_end = time.perf_counter()
            extra = {
                "experiment running throughout": not station.job.finished,
                "experiment runs done": len(station.job.rows),
                "processes": len(
                    {os.getpid(), job.pid, getattr(station._host, "pid", os.getpid())}
                ),
                "load average (1 min)": round(os.getloadavg()[0], 2)
                if hasattr(os, "getloadavg")
                else None,
            }
            pane.cancel_experiment()
            spin(0.5)
            calls = sorted((a, b) for a, b in record if t_start <= a and b <= t_end)
        finally:
            window.close()
            dispose(window)
    return alone, loaded, extra, calls


def run(quick: bool) -> list[BenchRow]:
    seconds = 4.0 if quick else 15.0
    headless_hz, headless_periods, nominal = _headless(seconds)
    rows = _row("headless", headless_hz, headless_periods, nominal, headless_hz, {})

    app = _app()
    record: list = []
    originals = _timed_callbacks(record)
    try:
        alone, loaded, extra, calls = _window_run(app, seconds, loop_process=True, record=record)
        _before_alone, before, before_extra, _calls = _window_run(
            app, seconds, loop_process=False, record=record
        )
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)
    rows += _row("window, no experiment", *alone, nominal, headless_hz, {})
    rows += _row("window + experiment", *loaded, nominal, headless_hz, extra)
    rows += _row(
        "window + experiment, loop in the GUI's process (before)",
        *before,
        nominal,
        headless_hz,
        before_extra,
    )
    rows.append(
        refresh_work_row(
            "station",
            "GUI work per refresh p95, + experiment",
            "≤ 8 ms at p95, all panes visible, an experiment running",
            calls,
        )
    )
    return rows
