"""Live plots of a run, refreshed on a timer from the loop's telemetry ring buffers.

Time plots (error and distance, velocity, tilt commanded and actual, the six servo angles, loop
timing) share one time axis in seconds before now, so zooming and panning stay put while the
data scrolls through; the trajectory plot shows the ball's path on the plate and the set point.
Items are made once and fed with ``setData`` (never one signal per sample).
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pyqtgraph as pg
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QFileDialog,
    QLabel,
    QMenu,
    QPushButton,
    QToolButton,
    QVBoxLayout,
    QWidget,
)

from stewart_gui.widgets.reflow import ElidedLabel, FlowRow
from stewart_gui.widgets.style import AXIS_X, AXIS_Y, SERVO_COLOURS, SETPOINT, TRAIL, on_screen

REFRESH_MS = 30  # a little over 30 Hz, so that jitter does not take it under
#: The plots one can show, in their order down the pane: (name, menu label).
PLOT_CHOICES = [
    ("error", "Error and distance"),
    ("rate", "Velocity"),
    ("tilt", "Tilt, commanded and actual"),
    ("servos", "Servo angles"),
    ("timing", "Loop timing"),
    ("trajectory", "Ball on the plate"),
]
#: Each time plot shown gets at least this height: a plot squeezed flatter is unreadable.
PLOT_MIN_HEIGHT_PX = 110
MAX_POINTS = 900
ACTUAL_SAMPLES = 8192


def _pen(colour, width=1.5, dash=False):
    from PySide6.QtCore import Qt

    return pg.mkPen(
        colour, width=width, style=Qt.PenStyle.DashLine if dash else Qt.PenStyle.SolidLine
    )


class PlotsPane(QWidget):
    """Error, distance, velocity, tilt, servos, timing and the trajectory, live."""

    def __init__(self, parent: QWidget | None = None, *, session) -> None:
        super().__init__(parent)
        self.setObjectName("plots_pane")
        self.session = session
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        bar = FlowRow()
        self.pause_button = QPushButton("Pause", self)
        self.pause_button.setObjectName("button_pause_plots")
        self.pause_button.setCheckable(True)
        self.pause_button.toggled.connect(self._on_pause_toggled)
        bar.addWidget(self.pause_button)
        self.choose_button = QToolButton(self)
        self.choose_button.setObjectName("button_choose_plots")
        self.choose_button.setText("Plots")
        self.choose_button.setToolTip("Choose the plots to show")
        self.choose_button.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        menu = QMenu(self.choose_button)
        self.plot_actions = {}
        shown = set(session.settings.plots_shown)
        for name, text in PLOT_CHOICES:
            action = menu.addAction(text)
            action.setObjectName(f"action_plot_{name}")
            action.setCheckable(True)
            action.setChecked(name in shown)
            action.toggled.connect(self._on_plots_chosen)
            self.plot_actions[name] = action
        self.choose_button.setMenu(menu)
        bar.addWidget(self.choose_button)
        bar.addWidget(QLabel("History"))
        self.history_spin = QDoubleSpinBox(self)
        self.history_spin.setObjectName("spin_history")
        from stewart_gui.widgets.session import TELEMETRY_S

        self.history_spin.setRange(5.0, TELEMETRY_S)
        self.history_spin.setSuffix(" s")
        self.history_spin.setValue(session.settings.history_s)
        self.history_spin.valueChanged.connect(self._on_history_changed)
        bar.addWidget(self.history_spin)
        for text, name, slot in (
            ("Export CSV…", "button_export_csv", self._on_csv_clicked),
            ("Export PNG…", "button_export_png", self._on_png_clicked),
        ):
            button = QPushButton(text, self)
            button.setObjectName(name)
            button.clicked.connect(slot)
            bar.addWidget(button)
        self.info = ElidedLabel("", self)
        self.info.setObjectName("label_plots_info")
        self.info.setMinimumWidth(150)
        bar.addWidget(self.info, 1)
        layout.addLayout(bar)

        self.canvas = pg.GraphicsLayoutWidget(self)
        self.canvas.setObjectName("plots_canvas")
        self.canvas.setBackground((252, 252, 253))
        layout.addWidget(self.canvas, 1)
        self.plots: dict[str, pg.PlotItem] = {}
        self.curves: dict[str, pg.PlotDataItem] = {}
        self._plot_of: dict[str, str] = {}  # curve's field -> its plot
        specs = [
            (
                "error",
                "error mm",
                [
                    ("error_x_mm", "x", AXIS_X, False),
                    ("error_y_mm", "y", AXIS_Y, False),
                    ("distance_mm", "distance", (60, 60, 60), False),
                ],
            ),
            ("rate", "mm/s", [("vx_mm_s", "vx", AXIS_X, False), ("vy_mm_s", "vy", AXIS_Y, False)]),
            (
                "tilt",
                "tilt °",
                [
                    ("roll_deg", "roll cmd", AXIS_Y, False),
                    ("pitch_deg", "pitch cmd", AXIS_X, False),
                    ("roll_actual_deg", "roll actual", AXIS_Y, True),
                    ("pitch_actual_deg", "pitch actual", AXIS_X, True),
                ],
            ),
            (
                "servos",
                "servo °",
                [(f"servo{i}_deg", f"s{i + 1}", SERVO_COLOURS[i], False) for i in range(6)],
            ),
            (
                "timing",
                "ms",
                [
                    ("work_ms", "work", (90, 90, 90), False),
                    ("vision_ms", "vision", (0, 150, 200), False),
                ],
            ),
        ]
        half = session.settings.plate_size_mm / 2
        # Fixed vertical ranges (zoom and the "A" button still work): no autorange pass over
        # every series on every refresh.
        y_ranges = {
            "error": (-half, half),
            "rate": (-600, 600),
            "tilt": (-8, 8),
            "servos": (-60, 60),
            "timing": (0, 40),
        }
        first = None
        for name, label, curves in specs:
            plot = pg.PlotItem()
            plot.setYRange(*y_ranges[name], padding=0)
            plot.enableAutoRange(y=False)
            plot.setLabel("left", label)
            plot.showGrid(x=True, y=True, alpha=0.2)
            plot.addLegend(
                offset=(2, 1),
                horSpacing=4,
                verSpacing=-8,
                colCount=len(curves),
                labelTextSize="7pt",
                brush=pg.mkBrush(255, 255, 255, 200),
            )
            if first is None:
                first = plot
            else:
                plot.setXLink(first)
            for field, legend, colour, dash in curves:
                curve = pg.PlotCurveItem(
                    pen=_pen(colour, dash=dash), name=legend, skipFiniteCheck=True
                )
                plot.addItem(curve)
                self.curves[field] = curve
                self._plot_of[field] = name
            self.plots[name] = plot
        first.setXRange(-session.settings.history_s, 0, padding=0)

        traj = pg.PlotItem()
        traj.setAspectLocked(True)
        traj.showGrid(x=True, y=True, alpha=0.2)
        traj.setLabel("bottom", "x (mm)")
        traj.setLabel("left", "y (mm)")
        traj.setTitle("Ball on the plate")
        traj.plot(
            [-half, half, half, -half, -half],
            [-half, -half, half, half, -half],
            pen=_pen((120, 120, 120), 2),
        )
        traj.setRange(xRange=(-half, half), yRange=(-half, half), padding=0.05)
        self.path_curve = traj.plot(pen=_pen(TRAIL, 1.5))
        self.ball_marker = traj.plot(
            pen=None, symbol="o", symbolSize=12, symbolBrush=(255, 140, 0), symbolPen="k"
        )
        self.setpoint_marker = traj.plot(
            pen=None, symbol="+", symbolSize=18, symbolPen=_pen(SETPOINT, 3)
        )
        self.setpoint_path = traj.plot(pen=_pen((40, 160, 40), 1, dash=True))
        self.plots["trajectory"] = traj
        self._placed: list[str] = []
        self._place_plots()

        # The simulator's actual tilt is not in the loop's telemetry: sampled here.
        self._actual = np.full((ACTUAL_SAMPLES, 3), np.nan)
        self._actual_n = 0
        self._timer = QTimer(self)
        self._timer.setObjectName("plots_timer")
        self._timer.timeout.connect(self._on_refresh)
        self._timer.start(REFRESH_MS)

    # ---------------------------------------------------------------- choice
    @property
    def shown_plots(self) -> list[str]:
        """The plots on show, in the pane's order."""
        return [name for name, _text in PLOT_CHOICES if self.plot_actions[name].isChecked()]

    def show_plots(self, names) -> None:
        """Show these plots (names from PLOT_CHOICES), hide the others."""
        for name, action in self.plot_actions.items():
            action.blockSignals(True)
            action.setChecked(name in names)
            action.blockSignals(False)
        self._on_plots_chosen()

    def _on_plots_chosen(self, *_args) -> None:
        self.session.settings.plots_shown = self.shown_plots
        self._place_plots()

    def _place_plots(self) -> None:
        """Time plots down the left column (one time axis, labelled on the lowest), the ball's
        path on the right; each at a height that can be read (the pane scrolls if need be)."""
        layout = self.canvas.ci
        for name in self._placed:
            layout.removeItem(self.plots[name])
        shown = self.shown_plots
        times = [n for n in shown if n != "trajectory"]
        for row, name in enumerate(times):
            plot = self.plots[name]
            layout.addItem(plot, row=row, col=0)
            last = row == len(times) - 1
            axis = plot.getAxis("bottom")
            axis.setStyle(showValues=last)
            if last:
                axis.setLabel("time before now (s)")
            axis.showLabel(last)
        if "trajectory" in shown:
            layout.addItem(
                self.plots["trajectory"], row=0, col=1 if times else 0, rowspan=max(1, len(times))
            )
        self._placed = shown
        both = bool(times) and "trajectory" in shown
        layout.layout.setColumnStretchFactor(0, 3 if both or times else 0)
        layout.layout.setColumnStretchFactor(1, 2 if both else 0)
        self.canvas.setMinimumHeight(PLOT_MIN_HEIGHT_PX * max(1, len(times)) + 30)
        self.canvas.setVisible(bool(shown))

    # ---------------------------------------------------------------- refresh
    @property
    def paused(self) -> bool:
        return self.pause_button.isChecked()

    def _on_pause_toggled(self, paused: bool) -> None:
        self.pause_button.setText("Resume" if paused else "Pause")
        self.pause_button.setToolTip(
            "The plots are frozen; Resume follows the run again"
            if paused
            else "Freeze the plots (the run goes on and is still recorded)"
        )

    def _on_refresh(self) -> None:
        if on_screen(self) and not self.paused and self.session.running:
            self.refresh()

    def refresh(self) -> bool:
        """Draw the newest telemetry; False when there is none."""
        tel = self.session.telemetry(self.history_spin.value())
        t = tel.get("t_s")
        if t is None or len(t) < 2:
            return False
        now = float(t[-1])
        # A plot a few hundred pixels wide shows no more than this many points of a series.
        step = max(1, len(t) // MAX_POINTS)
        pick = slice(len(t) - 1 - (len(t) - 1) // step * step, None, step)  # keeps the newest
        rel = t[pick] - now
        shown = set(self._placed)
        for field, curve in self.curves.items():
            if self._plot_of[field] not in shown:
                continue
            if field == "distance_mm":
                y = np.hypot(tel["error_x_mm"][pick], tel["error_y_mm"][pick])
            elif field.endswith("actual_deg"):
                continue
            else:
                y = tel[field][pick]
            curve.setData(rel, y)
        self._sample_actual(now)
        a = self._actual[: self._actual_n]
        keep = a[:, 0] >= now - self.history_spin.value()
        a = a[keep]
        self.curves["roll_actual_deg"].setData(a[:, 0] - now, a[:, 1])
        self.curves["pitch_actual_deg"].setData(a[:, 0] - now, a[:, 2])
        self.path_curve.setData(tel["x_mm"][pick], tel["y_mm"][pick])
        self.ball_marker.setData([tel["x_mm"][-1]], [tel["y_mm"][-1]])
        self.setpoint_marker.setData([tel["setpoint_x_mm"][-1]], [tel["setpoint_y_mm"][-1]])
        self.setpoint_path.setData(tel["setpoint_x_mm"][pick], tel["setpoint_y_mm"][pick])
        dist = float(np.hypot(tel["error_x_mm"][-1], tel["error_y_mm"][-1]))
        self.info.setText(f"{len(t)} samples · distance now {dist:5.1f} mm")
        return True

    def _sample_actual(self, t_s: float) -> None:
        pose = self.session.current_pose() if self.session.rig is not None else None
        if pose is None:
            return
        if self._actual_n == ACTUAL_SAMPLES:  # full: drop the older half
            self._actual[: ACTUAL_SAMPLES // 2] = self._actual[ACTUAL_SAMPLES // 2 :]
            self._actual_n = ACTUAL_SAMPLES // 2
        self._actual[self._actual_n] = (t_s, pose.roll, pose.pitch)
        self._actual_n += 1

    def _on_history_changed(self, seconds: float) -> None:
        self.session.settings.history_s = float(seconds)
        self.plots["error"].setXRange(-seconds, 0, padding=0)

    # ----------------------------------------------------------------- export
    def _on_csv_clicked(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export run as CSV", "run.csv", "CSV (*.csv)")
        if path:
            self.export_csv(Path(path))

    def export_csv(self, path: Path) -> int:
        """Write every telemetry row kept (one per tick) to ``path``; returns the row count."""
        tel = self.session.telemetry(None)
        if not tel:
            self.info.setText("Nothing to export yet")
            return 0
        names = list(tel)
        rows = np.column_stack([tel[n] for n in names])
        try:
            with open(path, "w", newline="", encoding="utf-8") as fh:
                writer = csv.writer(fh)
                writer.writerow(names)
                writer.writerows(rows.tolist())
        except OSError as exc:
            self.info.setText(f"Not exported: {exc}")
            return 0
        self.info.setText(f"Exported {len(rows)} rows to {path.name}")
        return len(rows)

    def _on_png_clicked(self) -> None:
        path, _ = QFileDialog.getSaveFileName(self, "Export plots as PNG", "run.png", "PNG (*.png)")
        if path:
            self.export_png(Path(path))

    def export_png(self, path: Path) -> bool:
        ok = self.canvas.grab().save(str(path), "PNG")
        self.info.setText(f"Saved {path.name}" if ok else f"Not saved: {path}")
        return ok

    def shutdown(self) -> None:
        self._timer.stop()
