"""The Simulator pane: place and push the ball, set the rig's imperfections, run experiments.

Experiments and tuning run headless in their own process (their own simulator and clock, as fast
as the CPU allows), so the live loop keeps its rate; the pane polls the job on a timer and adds a
row to the table as each run (or tuning evaluation) ends. The live rig is not touched by an
experiment. Cancel (or closing the window) ends the job within a few ticks; the rows done stay.
"""

from __future__ import annotations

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
    QSizePolicy,
    QSpinBox,
    QStyle,
    QTableWidget,
    QTableWidgetItem,
    QVBoxLayout,
    QWidget,
)

from stewart_gui.widgets.reflow import FlowRow
from stewart_gui.widgets.style import on_screen

# Two-line titles, so seven columns fit a laptop's pane without cutting one.
METRIC_COLUMNS = [
    ("start", "Start\nmm"),
    ("state", "End"),
    ("settling_time_s", "Settled\ns"),
    ("band_peak_mm", "Peak\nmm"),
    ("band_rms_mm", "RMS\nmm"),
    ("overshoot_pct", "Over-\nshoot %"),
    ("tracking_rms_mm", "Track\nRMS mm"),
]
#: The table's columns while tuning: one row per evaluation of the tuner.
TUNE_COLUMNS = [
    ("evaluation", "Evaluation"),
    ("cost", "Cost"),
    ("error_gain", "Error gain"),
    ("rate_gain", "Rate gain"),
    ("output_limit_deg", "Limit °"),
    ("error_warp", "Error warp"),
    ("rate_warp", "Rate warp"),
]
#: Evaluations of the tuner run from the pane (each is four corner runs).
TUNE_EVALUATIONS = 20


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

        top = FlowRow()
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
        place_box.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Expanding)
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
        from stewart_gui.core.station import ball_choices

        self.ball_combo.addItems(ball_choices())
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
        rig_box.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Expanding)
        top.addWidget(rig_box, 1)
        layout.addLayout(top)

        exp_box = QGroupBox("Experiment (the paper's protocol, headless)", self)
        exp = QVBoxLayout(exp_box)
        row = FlowRow()
        row.addWidget(QLabel("From"))
        self.start_combo = QComboBox(exp_box)
        self.start_combo.setObjectName("combo_experiment_start")
        self.start_combo.addItems(
            [
                "four corners",
                "one corner",
                "circle (80 mm, 8 s)",
                f"tune the fuzzy PD ({TUNE_EVALUATIONS} evaluations)",
            ]
        )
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
        self.use_tuned_button = QPushButton("Use tuned", exp_box)
        self.use_tuned_button.setObjectName("button_use_tuned")
        self.use_tuned_button.setToolTip("Use the tuned rule set for the live loop")
        self.use_tuned_button.setEnabled(False)
        self.use_tuned_button.clicked.connect(self.use_tuned)
        row.addWidget(self.use_tuned_button)
        exp.addLayout(row)
        self.progress = QProgressBar(exp_box)
        self.progress.setObjectName("progress_experiment")
        exp.addWidget(self.progress)
        self.table = QTableWidget(0, len(METRIC_COLUMNS), exp_box)
        self.table.setObjectName("table_metrics")
        self.table.setHorizontalHeaderLabels([c[1] for c in METRIC_COLUMNS])
        header = self.table.horizontalHeader()
        header.setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        margin = header.style().pixelMetric(QStyle.PixelMetric.PM_HeaderMargin, None, header)
        header.setMinimumSectionSize(
            max(
                header.fontMetrics().horizontalAdvance(line) + 2 * margin + 2
                for _key, title in METRIC_COLUMNS
                for line in title.split("\n")
            )
        )
        exp.addWidget(self.table, 1)
        self.message = QLabel(exp_box)
        self.message.setObjectName("label_simulator_message")
        self.message.setWordWrap(True)
        exp.addWidget(self.message)
        layout.addWidget(exp_box, 1)

        self._job = None  # the ExperimentJob running in its own process
        self._planned = 0
        self._tuning = False
        self._tuned: dict | None = None  # the tuned rule set (a dict) when tuning ended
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
        if self._job is not None:
            self._poll_job()

    # --------------------------------------------------------------- experiments
    def run_experiment(self) -> bool:
        """Start the chosen experiment (or tuning) in its own process; False if one runs."""
        if self._job is not None:
            return False
        from stewart_gui.core.experiment import corner_starts

        choice = self.start_combo.currentIndex()
        starts = list(corner_starts(self.session.settings.plate_size_mm))
        trajectory = tune = None
        if choice == 1:
            starts = starts[:1]
        elif choice == 2:
            trajectory = {"kind": "circle", "size_mm": 80.0, "period_s": 8.0}
            starts = [(80.0, 0.0)]
        elif choice == 3:
            tune = {"maxiter": TUNE_EVALUATIONS, "track": False}
        try:
            plan = self.session.experiment_plan(
                starts, duration_s=float(self.duration.value()), trajectory=trajectory, tune=tune
            )
            self._job = self.session.start_experiment(plan)
        except (ValueError, OSError) as exc:
            self.message.setText(f"Not started: {exc}")
            return False
        self._tuning = tune is not None
        self._tuned = None
        self._planned = TUNE_EVALUATIONS if self._tuning else len(starts)
        columns = TUNE_COLUMNS if self._tuning else METRIC_COLUMNS
        self.table.setColumnCount(len(columns))
        self.table.setHorizontalHeaderLabels([c[1] for c in columns])
        self.table.setRowCount(0)
        self.progress.setRange(0, 100)
        self.progress.setValue(0)
        self.run_button.setEnabled(False)
        self.cancel_button.setEnabled(True)
        self.use_tuned_button.setEnabled(False)
        what = (
            "tuning evaluation(s)" if self._tuning else f"run(s) of {plan.config['duration_s']:g} s"
        )
        self.message.setText(f"Running {self._planned} {what} in a separate process…")
        return True

    def _poll_job(self) -> None:
        job = self._job
        for message in job.poll():
            if message["type"] == "row":
                self._add_row(message)
        self.progress.setValue(round(100 * job.fraction))
        if job.finished:
            self._job = None
            self._finish(job)

    def _add_row(self, row: dict) -> None:
        if self._tuning:
            from stewart_gui.core.experiment import TUNE_PARAMS

            values = {"evaluation": row["evaluation"], "cost": row["cost"]}
            values.update(zip(TUNE_PARAMS, row["params"]))
            columns = TUNE_COLUMNS
        else:
            values = dict(row)
            values["start"] = "({:+.0f}, {:+.0f})".format(*row["start_mm"])
            values["state"] = _ending(row)
            columns = METRIC_COLUMNS
        r = self.table.rowCount()
        self.table.insertRow(r)
        for col, (key, _label) in enumerate(columns):
            value = values.get(key)
            if isinstance(value, float):
                value = "—" if not np.isfinite(value) else f"{value:.2f}"
            self.table.setItem(r, col, QTableWidgetItem("—" if value is None else str(value)))
        peak, rms = values.get("band_peak_mm"), values.get("band_rms_mm")
        if not self._tuning and _finite(peak) and _finite(rms) and np.isclose(peak, rms):
            keys = [key for key, _title in columns]
            for key in ("band_peak_mm", "band_rms_mm"):
                self.table.item(r, keys.index(key)).setToolTip(
                    "The ball came to rest: over the steady window its distance from the "
                    "set point did not change, so the largest and the RMS distance agree"
                )

    def _finish(self, job) -> None:
        self.run_button.setEnabled(True)
        self.cancel_button.setEnabled(False)
        result = job.result or {}
        done = len(job.rows)
        unit = "evaluation(s)" if self._tuning else "run(s)"
        if result.get("error"):
            text = f"Failed: {result['error']}"
        elif result.get("cancelled"):
            text = f"Cancelled after {done} of {self._planned} {unit}"
        else:
            text = f"{done} {unit} done"
        if self._tuning and result.get("ruleset"):
            self._tuned = result["ruleset"]
            self.use_tuned_button.setEnabled(True)
            text += f"; best cost {result['best_cost']:.2f} (Use tuned to fly it)"
        self.progress.setValue(100 if not result.get("cancelled") else self.progress.value())
        self.message.setText(text)

    def use_tuned(self) -> None:
        """Fly the tuned rule set on the live loop (kept in the settings, undone by choosing a
        preset again)."""
        if self._tuned is None:
            return
        from stewart_gui.core.fuzzy import RuleSet

        tuned = RuleSet.from_dict(self._tuned).to_json()
        try:
            self.session.set_controller(self.session.settings.controller, tuned)
        except (ValueError, OSError) as exc:
            self.message.setText(f"The tuned rule set is not used: {exc}")
            return
        self.message.setText(f"Using {self._tuned.get('name', 'the tuned rule set')}")

    def cancel_experiment(self) -> None:
        """Ask the running experiment to stop (it ends within a few ticks); the rows stay."""
        if self._job is not None:
            self._job.cancel()

    @property
    def experiment_running(self) -> bool:
        return self._job is not None

    def shutdown(self) -> None:
        """End a running experiment (it is given a moment, then its process is ended)."""
        self._timer.stop()
        if self._job is not None:
            self._job.close(timeout_s=1.0)
            self._job = None


def _finite(value) -> bool:
    return isinstance(value, (int, float)) and bool(np.isfinite(value))


def _ending(row: dict) -> str:
    """How a run ended, in words: "settled", "did not settle", "ball lost", or why it stopped
    early (the loop's reason)."""
    if row.get("state") != "idle":
        return str(row.get("reason") or row.get("state"))
    if row.get("ball_lost"):
        return "ball lost"
    return "settled" if row.get("settled") else "did not settle"
