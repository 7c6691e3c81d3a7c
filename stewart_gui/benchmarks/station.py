"""Bench cases for the station: the live loop with the window open and an experiment running.

The issue's target: the loop on the simulator, every pane visible, an experiment running (in its
own process, as the Simulator pane runs it): loop rate ≥ 95 % of the same loop headless (a
:class:`~stewart_gui.core.station.Station` with no window and no experiment), tick period p99
within 3 ms of the nominal period, and the GUI thread's work per refresh p95 ≤ 8 ms (one refresh
is the run of pane timer callbacks the event loop executes back to back, as in the ``gui`` group).

Tick periods are the wall-clock gaps between the loop's ``tick_done`` events. The window is also
measured before the experiment starts, so what the experiment costs the loop is its own row; and
after, with the same experiment on a thread of the GUI's process, as the Simulator pane ran it
before (the reference for what the separate process buys).
"""

from __future__ import annotations

import os
import tempfile
import threading
import time

import numpy as np

from stewart_gui.benchmarks import BenchRow
from stewart_gui.benchmarks.gui import (
    _app,
    _spin,
    _timed_callbacks,
    refresh_work_row,
    window_with_every_pane,
)
from stewart_gui.core.experiment_process import run_plan

#: The experiment kept running beside the live loop: four corners of this many simulated seconds.
EXPERIMENT_S = 120.0


def _measure(station, seconds: float, spin) -> tuple[float, np.ndarray]:
    """(ticks per second, tick periods in s) of ``station``'s running loop over ``seconds``."""
    stamps: list[float] = []

    def stamp(_index: int) -> None:
        stamps.append(time.perf_counter())

    station.loop.tick_done.connect(stamp)
    ticks0, t0 = station.loop.ticks, time.perf_counter()
    spin(seconds)
    rate = (station.loop.ticks - ticks0) / (time.perf_counter() - t0)
    station.loop.tick_done.disconnect(stamp)
    return rate, np.diff(np.asarray(stamps))


def _start(station, spin) -> None:
    station.place_ball(100.0, 80.0)
    station.start()
    spin(1.0)  # warm up: the first frames search the whole image for the plate


def _headless(seconds: float) -> tuple[float, np.ndarray, float]:
    from stewart_gui.core.station import Station
    from stewart_gui.settings import Settings

    station = Station(Settings())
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


def run(quick: bool) -> list[BenchRow]:
    from stewart_gui.app import dispose

    seconds = 4.0 if quick else 15.0
    headless_hz, headless_periods, nominal = _headless(seconds)
    rows = _row("headless", headless_hz, headless_periods, nominal, headless_hz, {})

    app = _app()
    record: list = []
    originals = _timed_callbacks(record)
    try:
        with tempfile.TemporaryDirectory() as tmp:
            window = window_with_every_pane(tmp)

            def spin(s: float) -> None:
                _spin(app, s)

            spin(0.5)
            station = window.session.station
            pane = window.panes["dock_simulator"]
            pane.start_combo.setCurrentIndex(0)  # four corners
            pane.duration.setValue(EXPERIMENT_S)
            _start(station, spin)
            alone_hz, alone_periods = _measure(station, seconds, spin)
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
            rate, periods = _measure(station, seconds, spin)
            t_end = time.perf_counter()
            job = station.job
            still_running = job is not None and not job.finished
            rows_done = len(job.rows) if job is not None else 0
            pane.cancel_experiment()
            spin(0.5)
            # As it was before: the same experiment on a thread of the GUI's own process.
            cancel = threading.Event()
            plan = station.experiment_plan(job.plan.starts, duration_s=EXPERIMENT_S).to_dict()
            worker = threading.Thread(
                target=run_plan, args=(plan, lambda _m: None, cancel), daemon=True
            )
            worker.start()
            spin(0.5)
            thread_hz, thread_periods = _measure(station, seconds, spin)
            cancel.set()
            worker.join(5.0)
            window.close()
            dispose(window)
    finally:
        for cls, name, original in originals:
            setattr(cls, name, original)
    extra = {
        "experiment running throughout": still_running,
        "experiment runs done": rows_done,
        "load average (1 min)": round(os.getloadavg()[0], 2) if hasattr(os, "getloadavg") else None,
    }
    rows += _row("window, no experiment", alone_hz, alone_periods, nominal, headless_hz, {})
    rows += _row("window + experiment", rate, periods, nominal, headless_hz, extra)
    rows += _row(
        "window + experiment on a thread (before)",
        thread_hz,
        thread_periods,
        nominal,
        headless_hz,
        {},
    )

    calls = sorted((a, b) for a, b in record if t_start <= a and b <= t_end)
    rows.append(
        refresh_work_row(
            "station",
            "GUI work per refresh p95, + experiment",
            "≤ 8 ms at p95, all panes visible, an experiment running",
            calls,
        )
    )
    return rows
