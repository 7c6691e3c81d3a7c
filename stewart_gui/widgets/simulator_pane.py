"""The Simulator pane: place and push the ball, set the rig's imperfections, run experiments.

Experiments run headless (their own simulator and clock, as fast as the CPU allows) on a worker
thread; the pane polls its progress on a timer and fills the metrics table when it is done. The
live rig is not touched by an experiment. Cancel (or closing the window) sets an event that the
experiment's controller checks on every tick, so a long run ends within one tick.
"""

from __future__ import annotations

import threading

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDoubleSpinBox,
    QGridLayout,
    QGroupBox,
    QHBoxLayout,
    QHeaderView,
    QLabel,
    QProgressBar,
    QPushButton,
    QSpinBox,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from stewart_gui.widgets.style import on_screen

METRIC_COLUMNS = [
    ("start", "Start mm"),
    ("state", "End"),
    ("settling_time_s", "Settled s"),
    ("band_peak_mm", "Peak mm"),
    ("band_rms_mm", "RMS mm"),
    ("overshoot_pct", "Overshoot %"),
    ("tracking_rms_mm", "Track RMS mm"),
]


class _Cancelled(Exception):
    """Raised inside a run's controller to end it when the user cancels."""

    def __str__(self) -> str:
        return "cancelled"


class _WatchedController:
    """A controller that reports the simulated time and stops its run when cancelled.

    The loop turns the exception into a fault, which ends ``run_experiment`` at once.
    """

    def __init__(self, inner, cancel: threading.Event, on_time) -> None:
        self._inner, self._cancel, self._on_time = inner, cancel, on_time

    @property
    def output_limit_deg(self):
        return self._inner.output_limit_deg

    @output_limit_deg.setter
    def output_limit_deg(self, value) -> None:
        self._inner.output_limit_deg = value

    def reset(self) -> None:
        self._inner.reset()

    def update(self, state, setpoint_mm, dt_s):
        if self._cancel.is_set():
            raise _Cancelled
        self._on_time(state.t_s)
        return self._inner.update(state, setpoint_mm, dt_s)


class PlateClicker(pg.PlotWidget):
    """A small top view of the plate: click to put the ball there."""

    def __init__(self, parent: QWidget | None, *, half_mm: float, on_click) -> None:
        super().__init__(parent, background=(30, 33, 38))
        self.setObjectName("plate_clicker")
        self.setMenuEnabled(False)
        self.hideButtons()
        self.setAspectLocked(True)
        self.getPlotItem().getViewBox().setMouseEnabled(False, False)
        self.hideAxis("left")
        self.hideAxis("bottom")
        self.plot(
            [-half_mm, half_mm, half_mm, -half_mm, -half_mm],
            [-half_mm, -half_mm, half_mm, half_mm, -half_mm],
            pen=pg.mkPen((0, 190, 240), width=2),
        )
        self.ball = self.plot(pen=None, symbol="o", symbolSize=12, symbolBrush=(255, 140, 0))
        self.setRange(xRange=(-half_mm, half_mm), yRange=(-half_mm, half_mm), padding=0.05)
        self.setFixedSize(170, 170)
        self._on_click = on_click
        self.scene().sigMouseClicked.connect(self._clicked)

    def _clicked(self, event) -> None:
        if event.button() == Qt.MouseButton.LeftButton:
            p = self.getPlotItem().getViewBox().mapSceneToView(event.scenePos())
            self._on_click(float(p.x()), float(p.y()))


class SimulatorPane(QWidget):
    """Ball placement, disturbances, rig settings and experiments."""

    def __init__(self, parent: QWidget | None = None, *, session) -> None:
        super().__init__(parent)
        self.setObjectName("simulator_pane")
        self.session = session
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)
        half = session.settings.plate_size_mm / 2
        corner = half - 30.0

        top = QHBoxLayout()
        place_box = QGroupBox("Ball", self)
        place = QGridLayout(place_box)
        self.clicker = PlateClicker(place_box, half_mm=half, on_click=self.place_ball)
        place.addWidget(self.clicker, 0, 0, 4, 1)
        for i, (label, x, y) in enumerate(
            (
                ("↖", -corner, corner),
                ("↗", corner, corner),
                ("↙", -corner, -corner),
                ("↘", corner, -corner),
            )
        ):
            b = QPushButton(label, place_box)
            b.setObjectName(f"button_corner_{i}")
            b.setToolTip(f"Put the ball at ({x:+.0f}, {y:+.0f}) mm")
            b.clicked.connect(lambda _c=False, x=x, y=y: self.place_ball(x, y))
            place.addWidget(b, i // 2, 1 + i % 2)
        centre = QPushButton("Centre", place_box)
        centre.setObjectName("button_centre")
        centre.clicked.connect(lambda: self.place_ball(0.0, 0.0))
        place.addWidget(centre, 2, 1, 1, 2)
        self.push_speed = QDoubleSpinBox(place_box)
        self.push_speed.setObjectName("spin_push_speed")
        self.push_speed.setRange(10, 2000)
        self.push_speed.setValue(300)
        self.push_speed.setSuffix(" mm/s")
        place.addWidget(self.push_speed, 3, 1, 1, 2)
        pushes = QHBoxLayout()
        for label, name, dx, dy in (
            ("←", "left", -1, 0),
            ("→", "right", 1, 0),
            ("↑", "up", 0, 1),
            ("↓", "down", 0, -1),
        ):
            b = QPushButton(f"Push {label}", place_box)
            b.setObjectName(f"button_push_{name}")
            b.clicked.connect(lambda _c=False, dx=dx, dy=dy: self.push(dx, dy))
            pushes.addWidget(b)
        place.addLayout(pushes, 4, 0, 1, 3)
        top.addWidget(place_box)

        rig_box = QGroupBox("Rig", self)
        rig = QGridLayout(rig_box)
        sim = session.settings.sim
        self.noise = self._spin(rig_box, "spin_noise", 0, 40, sim.noise_sigma, " grey")
        self.latency = QSpinBox(rig_box)
        self.latency.setObjectName("spin_latency")
        self.latency.setRange(0, 10)
        self.latency.setValue(sim.latency_frames)
        self.latency.setSuffix(" frames")
        self.servo_speed = self._spin(
            rig_box, "spin_servo_speed", 0.02, 1.0, sim.servo_s_per_60deg, " s/60°", 2
        )
        self.ball_combo = QComboBox(rig_box)
        self.ball_combo.setObjectName("combo_ball")
        from stewart_gui.core.sim import BALLS

        self.ball_combo.addItems(list(BALLS))
        self.ball_combo.setCurrentText(sim.ball)
        self.rim_box = QCheckBox("Rim", rig_box)
        self.rim_box.setObjectName("check_rim")
        self.rim_box.setChecked(sim.rim)
        for row, (label, widget) in enumerate(
            (
                ("Camera noise", self.noise),
                ("Latency", self.latency),
                ("Servo speed", self.servo_speed),
                ("Ball", self.ball_combo),
            )
        ):
            rig.addWidget(QLabel(label), row, 0)
            rig.addWidget(widget, row, 1)
        rig.addWidget(self.rim_box, 4, 1)
        self.noise.valueChanged.connect(self._on_rig_edited)
        self.latency.valueChanged.connect(self._on_rig_edited)
        self.servo_speed.valueChanged.connect(self._on_rig_edited)
        self.ball_combo.activated.connect(self._on_rig_edited)
        self.rim_box.toggled.connect(self._on_rig_edited)
        top.addWidget(rig_box, 1)
        layout.addLayout(top)

        exp_box = QGroupBox("Experiment (the paper's protocol, headless)", self)
        exp = QVBoxLayout(exp_box)
        row = QHBoxLayout()
        row.addWidget(QLabel("From"))
        self.start_combo = QComboBox(exp_box)
        self.start_combo.setObjectName("combo_experiment_start")
        self.start_combo.addItems(["four corners", "one corner", "circle (80 mm, 8 s)"])
        row.addWidget(self.start_combo)
        row.addWidget(QLabel("for"))
        self.duration = self._spin(exp_box, "spin_duration", 1, 120, 10, " s", 0)
        row.addWidget(self.duration)
        self.run_button = QPushButton("Run", exp_box)
        self.run_button.setObjectName("button_run_experiment")
        self.run_button.clicked.connect(self.run_experiment)
        row.addWidget(self.run_button)
        self.cancel_button = QPushButton("Cancel", exp_box)
        self.cancel_button.setObjectName("button_cancel_experiment")
        self.cancel_button.setEnabled(False)
        self.cancel_button.clicked.connect(self.cancel_experiment)
        row.addWidget(self.cancel_button)
        exp.addLayout(row)
        self.progress = QProgressBar(exp_box)
        self.progress.setObjectName("progress_experiment")
        exp.addWidget(self.progress)
        self.table = QTableWidget(0, len(METRIC_COLUMNS), exp_box)
        self.table.setObjectName("table_metrics")
        self.table.setHorizontalHeaderLabels([c[1] for c in METRIC_COLUMNS])
        self.table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        exp.addWidget(self.table, 1)
        self.message = QLabel(exp_box)
        self.message.setObjectName("label_simulator_message")
        self.message.setWordWrap(True)
        exp.addWidget(self.message)
        layout.addWidget(exp_box, 1)

        self._worker: threading.Thread | None = None
        self._results: list = []
        self._planned = 0
        self._error = ""
        self._cancel = threading.Event()
        self._run_fraction = 0.0  # of the current run's simulated time, set by the worker
        self._timer = QTimer(self)
        self._timer.setObjectName("simulator_timer")
        self._timer.timeout.connect(self._on_refresh)
        self._timer.start(100)

    @staticmethod
    def _spin(parent, name, lo, hi, value, suffix, decimals=1) -> QDoubleSpinBox:
        spin = QDoubleSpinBox(parent)
        spin.setObjectName(name)
        spin.setRange(lo, hi)
        spin.setDecimals(decimals)
        spin.setValue(value)
        spin.setSuffix(suffix)
        spin.setKeyboardTracking(False)
        return spin

    # ------------------------------------------------------------------ live rig
    def _no_simulator(self) -> bool:
        if self.session.simulator is None:
            self.message.setText("The simulator is not in use (a real camera and board are)")
            return True
        return False

    def place_ball(self, x_mm: float, y_mm: float) -> None:
        if not self._no_simulator() and self.session.place_ball(x_mm, y_mm):
            self.clicker.ball.setData([x_mm], [y_mm])

    def push(self, dx: float, dy: float) -> None:
        if not self._no_simulator():
            speed = self.push_speed.value()
            self.session.push_ball(dx * speed, dy * speed)

    def _on_rig_edited(self) -> None:
        self.session.set_sim(
            noise_sigma=float(self.noise.value()),
            latency_frames=int(self.latency.value()),
            servo_s_per_60deg=float(self.servo_speed.value()),
            ball=self.ball_combo.currentText(),
            rim=self.rim_box.isChecked(),
        )

    def _on_refresh(self) -> None:
        sim = self.session.simulator
        if on_screen(self) and sim is not None:
            x, y = sim.ball_mm
            self.clicker.ball.setData([x], [y])
        if self._worker is not None:
            done = len(self._results) + min(self._run_fraction, 1.0)
            self.progress.setValue(round(100 * done))
            if not self._worker.is_alive():
                self._worker.join()
                self._worker = None
                self._show_results()

    # --------------------------------------------------------------- experiments
    def run_experiment(self) -> bool:
        """Start the chosen experiment on a worker thread; False if one is running."""
        if self._worker is not None:
            return False
        from stewart_gui.core.experiment import ExperimentConfig, circle, corner_starts

        sim = self.session.settings.sim
        config = ExperimentConfig(
            duration_s=float(self.duration.value()),
            seed=sim.seed,
            fps=sim.fps,
            latency_frames=sim.latency_frames,
            servo_speed_s_per_60deg=sim.servo_s_per_60deg,
            ball=sim.ball,
            rim=sim.rim,
            noise_sigma=sim.noise_sigma,
            estimator=self.session.settings.estimator,
        )
        choice = self.start_combo.currentIndex()
        starts = list(corner_starts(self.session.settings.plate_size_mm))
        trajectory = None
        if choice == 1:
            starts = starts[:1]
        elif choice == 2:
            trajectory = circle()
            starts = [(80.0, 0.0)]
        self._cancel.clear()
        duration_s = config.duration_s

        def on_time(t_s: float) -> None:
            self._run_fraction = t_s / duration_s

        def make():
            return _WatchedController(self.session.make_controller(), self._cancel, on_time)

        self._results, self._planned, self._error = [], len(starts), ""
        self._run_fraction = 0.0
        self.progress.setRange(0, 100 * len(starts))
        self.progress.setValue(0)
        self.table.setRowCount(0)
        self.run_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.message.setText(f"Running {len(starts)} run(s) of {config.duration_s:g} s…")
        self._worker = threading.Thread(
            target=self._work,
            name="experiment",
            daemon=True,
            args=(make, starts, config, trajectory),
        )
        self._worker.start()
        return True

    def _work(self, make, starts, config, trajectory) -> None:
        from stewart_gui.core.experiment import run_experiment

        try:
            for start in starts:
                if self._cancel.is_set():  # between runs
                    return
                self._run_fraction = 0.0
                result = run_experiment(make, start, config, trajectory=trajectory)
                if self._cancel.is_set():
                    return
                self._results.append(result)
        except Exception as exc:  # reported in the pane, never a traceback in the GUI
            self._error = str(exc)

    def cancel_experiment(self) -> None:
        """Ask the running experiment to stop (it ends within one tick); the runs done are kept."""
        self._cancel.set()

    def _show_results(self) -> None:
        self.run_button.setEnabled(True)
        self.cancel_button.setEnabled(False)
        self.progress.setValue(100 * len(self._results))
        self.table.setRowCount(len(self._results))
        for row, result in enumerate(self._results):
            d = result.to_dict()
            values = {
                "start": "({:+.0f}, {:+.0f})".format(*result.start_mm),
                "state": result.reason if result.state != "idle" else "ran",
            }
            for col, (key, _label) in enumerate(METRIC_COLUMNS):
                value = values.get(key, d.get(key))
                if isinstance(value, float):
                    value = "—" if not np.isfinite(value) else f"{value:.2f}"
                self.table.setItem(row, col, QTableWidgetItem("—" if value is None else str(value)))
        if self._error:
            text = f"Failed: {self._error}"
        elif self._cancel.is_set():
            text = f"Cancelled after {len(self._results)} of {self._planned} run(s)"
        else:
            text = f"{len(self._results)} run(s) done"
        self.message.setText(text)

    @property
    def experiment_running(self) -> bool:
        return self._worker is not None

    def shutdown(self) -> None:
        """Cancel a running experiment and wait briefly for it (one tick, normally)."""
        self._timer.stop()
        self._cancel.set()
        if self._worker is not None:
            self._worker.join(timeout=1.0)  # daemon: a stuck run cannot hold the window open
            self._worker = None
