"""Camera calibration: the plate (shape, corner markers and their sheet), the camera's mounting
(rotation, mirror and the axis check that measures them) and the lens wizard.

Everything goes through the station (``core/station.py``); the axis check runs on a worker
thread (it tilts the plate for about two seconds), and a QTimer collects its result.
"""

from __future__ import annotations

import threading

import numpy as np
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QDialog,
    QDoubleSpinBox,
    QFileDialog,
    QFormLayout,
    QGroupBox,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSpinBox,
    QVBoxLayout,
    QWidget,
)

ROTATIONS = (0, 90, 180, 270)


class CameraCalibrationDialog(QDialog):
    """Plate, markers, camera mounting and lens, for the station's camera."""

    def __init__(self, parent: QWidget | None = None, *, station) -> None:
        super().__init__(parent)
        self.setObjectName("camera_calibration")
        self.setWindowTitle("Calibrate camera")
        self.station = station
        cam = station.settings.camera
        layout = QVBoxLayout(self)

        plate = QGroupBox("Plate", self)
        form = QFormLayout(plate)
        self.shape_combo = QComboBox(plate)
        self.shape_combo.setObjectName("combo_plate_shape")
        self.shape_combo.addItem("Square / rectangle", "rectangle")
        self.shape_combo.addItem("Round", "round")
        self.shape_combo.setCurrentIndex(self.shape_combo.findData(cam.plate_shape))
        self.shape_combo.currentIndexChanged.connect(self._on_shape_changed)
        form.addRow("Shape", self.shape_combo)
        self.markers_box = QCheckBox("Find the plate from corner markers", plate)
        self.markers_box.setObjectName("check_markers")
        self.markers_box.setChecked(cam.markers)
        self.markers_box.setToolTip(
            "Four ArUco markers at the plate's corners give its outline and tilt under any light"
        )
        self.markers_box.toggled.connect(self._on_markers_toggled)
        form.addRow(self.markers_box)
        self.marker_size = QDoubleSpinBox(plate)
        self.marker_size.setObjectName("spin_marker_mm")
        self.marker_size.setRange(10.0, 100.0)
        self.marker_size.setSuffix(" mm")
        self.marker_size.setValue(cam.marker_mm)
        self.marker_size.valueChanged.connect(self._on_marker_size_changed)
        sheet = QPushButton("Marker sheet…", plate)
        sheet.setObjectName("button_marker_sheet")
        sheet.setToolTip("Write the four markers at true size, to print (PDF or PNG)")
        sheet.clicked.connect(self._on_sheet_clicked)
        row = QHBoxLayout()
        row.addWidget(self.marker_size)
        row.addWidget(sheet)
        form.addRow("Marker size", row)
        layout.addWidget(plate)

        mount = QGroupBox("Camera mounting", self)
        form = QFormLayout(mount)
        self.rotation_combo = QComboBox(mount)
        self.rotation_combo.setObjectName("combo_camera_rotation")
        for deg in ROTATIONS:
            self.rotation_combo.addItem(f"{deg}°", deg)
        self.rotation_combo.setCurrentIndex(ROTATIONS.index(cam.rotation_deg))
        self.mirror_box = QCheckBox("Mirrored", mount)
        self.mirror_box.setObjectName("check_camera_mirrored")
        self.mirror_box.setChecked(cam.mirrored)
        self.rotation_combo.currentIndexChanged.connect(self._on_mounting_changed)
        self.mirror_box.toggled.connect(self._on_mounting_changed)
        row = QHBoxLayout()
        row.addWidget(self.rotation_combo)
        row.addWidget(self.mirror_box)
        form.addRow("Turned", row)
        self.axis_button = QPushButton("Run axis check", mount)
        self.axis_button.setObjectName("button_axis_check")
        self.axis_button.setToolTip(
            "Tilts the plate a little (+pitch, then +roll) and watches which way the ball "
            "rolls: keep the ball near the middle"
        )
        self.axis_button.clicked.connect(self.start_axis_check)
        self.apply_button = QPushButton("Apply result", mount)
        self.apply_button.setObjectName("button_apply_axis_check")
        self.apply_button.clicked.connect(self._on_apply_clicked)
        row = QHBoxLayout()
        row.addWidget(self.axis_button)
        row.addWidget(self.apply_button)
        form.addRow(row)
        self.axis_label = QLabel("", mount)
        self.axis_label.setObjectName("label_axis_check")
        self.axis_label.setWordWrap(True)
        form.addRow(self.axis_label)
        # The simulator's own camera can be mounted turned or mirrored, to try the check.
        sim = station.settings.sim
        self.sim_rotation_combo = QComboBox(mount)
        self.sim_rotation_combo.setObjectName("combo_sim_camera_rotation")
        for deg in ROTATIONS:
            self.sim_rotation_combo.addItem(f"{deg}°", deg)
        self.sim_rotation_combo.setCurrentIndex(ROTATIONS.index(sim.camera_rotation_deg))
        self.sim_mirror_box = QCheckBox("Mirrored", mount)
        self.sim_mirror_box.setObjectName("check_sim_camera_mirrored")
        self.sim_mirror_box.setChecked(sim.camera_mirrored)
        self.sim_rotation_combo.currentIndexChanged.connect(self._on_sim_mounting_changed)
        self.sim_mirror_box.toggled.connect(self._on_sim_mounting_changed)
        row = QHBoxLayout()
        row.addWidget(self.sim_rotation_combo)
        row.addWidget(self.sim_mirror_box)
        form.addRow("Simulator's camera", row)
        layout.addWidget(mount)

        lens = QGroupBox("Lens", self)
        row = QHBoxLayout(lens)
        self.lens_label = QLabel("", lens)
        self.lens_label.setObjectName("label_lens")
        row.addWidget(self.lens_label, 1)
        wizard = QPushButton("Lens wizard…", lens)
        wizard.setObjectName("button_lens_wizard")
        wizard.clicked.connect(self._on_wizard_clicked)
        row.addWidget(wizard)
        layout.addWidget(lens)

        self.wizard: LensWizard | None = None
        self._axis_thread: threading.Thread | None = None
        self._axis_result = None
        self._axis_timer = QTimer(self)
        self._axis_timer.setObjectName("axis_check_timer")
        self._axis_timer.timeout.connect(self._on_axis_poll)
        self._show_axis_state()
        self._show_lens()

    # ------------------------------------------------------------------ plate and markers
    def _on_shape_changed(self) -> None:
        self.station.set_plate_shape(self.shape_combo.currentData())

    def _on_markers_toggled(self, on: bool) -> None:
        self.station.set_marker_mode(on, self.marker_size.value())

    def _on_marker_size_changed(self, value: float) -> None:
        self.station.set_marker_mode(self.markers_box.isChecked(), value)

    def write_sheet(self, path: str) -> None:
        try:
            written = self.station.write_marker_sheet(path)
        except (OSError, ValueError) as exc:
            self.station.message.emit(f"Marker sheet not written: {exc}", 6000)
            return
        self.station.message.emit(f"Marker sheet written to {written}: print it at 100%", 8000)

    def _on_sheet_clicked(self) -> None:
        path, _ = QFileDialog.getSaveFileName(
            self, "Write marker sheet", "markers.pdf", "PDF (*.pdf);;PNG image (*.png)"
        )
        if path:
            self.write_sheet(path)

    # ------------------------------------------------------------------ mounting
    def _on_mounting_changed(self) -> None:
        self.station.set_camera_orientation(
            self.rotation_combo.currentData(), self.mirror_box.isChecked()
        )
        self._show_axis_state()

    def _on_sim_mounting_changed(self) -> None:
        self.station.set_sim(
            camera_rotation_deg=self.sim_rotation_combo.currentData(),
            camera_mirrored=self.sim_mirror_box.isChecked(),
        )

    def start_axis_check(self) -> None:
        """Run the check on a worker thread; the dialog shows the result when it is done."""
        if self._axis_thread is not None:
            return
        self.axis_button.setEnabled(False)
        self.axis_label.setText("Axis check running: the plate tilts +pitch, then +roll…")

        def work() -> None:
            self._axis_result = self.station.run_axis_check()

        self._axis_thread = threading.Thread(target=work, name="axis-check", daemon=True)
        self._axis_thread.start()
        self._axis_timer.start(50)

    @property
    def axis_check_running(self) -> bool:
        return self._axis_thread is not None

    def _on_axis_poll(self) -> None:
        thread = self._axis_thread
        if thread is None or thread.is_alive():
            return
        thread.join()
        self._axis_thread = None
        self._axis_timer.stop()
        self.axis_button.setEnabled(True)
        self._show_axis_state()

    def _on_apply_clicked(self) -> None:
        if self.station.apply_axis_check():
            cam = self.station.settings.camera
            for widget, value in (
                (self.rotation_combo, ROTATIONS.index(cam.rotation_deg)),
                (self.mirror_box, cam.mirrored),
            ):
                widget.blockSignals(True)
                if isinstance(widget, QComboBox):
                    widget.setCurrentIndex(value)
                else:
                    widget.setChecked(value)
                widget.blockSignals(False)
        self._show_axis_state()

    def _show_axis_state(self) -> None:
        result = self.station.axis_check
        refusal = self.station.start_refusal()
        if result is None:
            text = "Axis check not run yet."
        elif refusal is not None:
            text = f"{result.describe()} — differs from the setting: Start is refused."
        else:
            text = f"Axis check: {result.describe()}."
        self.axis_label.setText(text)
        self.apply_button.setEnabled(refusal is not None)

    # ------------------------------------------------------------------ lens
    def _show_lens(self) -> None:
        lens = self.station.vision_config.lens
        if lens is None:
            self.lens_label.setText("No lens model (an ideal lens is assumed).")
        else:
            self.lens_label.setText(
                f"{lens.model} model, k1 {lens.distortion[0]:+.3f}, "
                f"reprojection error {lens.rms_px:.2f} px"
            )

    def _on_wizard_clicked(self) -> None:
        if self.wizard is None:
            self.wizard = LensWizard(self, station=self.station)
            self.wizard.finished.connect(lambda _result: self._show_lens())
        self.wizard.show()

    def shutdown(self) -> None:
        if self._axis_thread is not None:
            self._axis_thread.join(timeout=10)
            self._axis_thread = None
        self._axis_timer.stop()


class LensWizard(QDialog):
    """Show a printed checkerboard to the camera in several poses; each capture adds a view,
    and from three views on the calibration and its reprojection error are shown live."""

    def __init__(self, parent: QWidget | None = None, *, station) -> None:
        super().__init__(parent)
        self.setObjectName("lens_wizard")
        self.setWindowTitle("Lens calibration")
        self.station = station
        self.views: list[np.ndarray] = []
        self.image_size: tuple[int, int] | None = None
        self.calibration = None
        layout = QVBoxLayout(self)
        intro = QLabel(
            "Print a checkerboard, lay it on the plate and capture it in 8-15 poses: tilted "
            "every way, turned, near the corners of the image.",
            self,
        )
        intro.setWordWrap(True)
        layout.addWidget(intro)
        form = QFormLayout()
        self.cols = QSpinBox(self)
        self.cols.setObjectName("spin_board_cols")
        self.cols.setRange(3, 30)
        self.cols.setValue(9)
        self.rows = QSpinBox(self)
        self.rows.setObjectName("spin_board_rows")
        self.rows.setRange(3, 30)
        self.rows.setValue(6)
        self.square = QDoubleSpinBox(self)
        self.square.setObjectName("spin_board_square_mm")
        self.square.setRange(2.0, 100.0)
        self.square.setSuffix(" mm")
        self.square.setValue(25.0)
        row = QHBoxLayout()
        row.addWidget(self.cols)
        row.addWidget(QLabel("x", self))
        row.addWidget(self.rows)
        form.addRow("Inner corners", row)
        form.addRow("Square", self.square)
        layout.addLayout(form)
        buttons = QHBoxLayout()
        capture = QPushButton("Capture view", self)
        capture.setObjectName("button_capture_view")
        capture.clicked.connect(lambda: self.capture())
        self.save_button = QPushButton("Save lens", self)
        self.save_button.setObjectName("button_save_lens")
        self.save_button.setEnabled(False)
        self.save_button.clicked.connect(self.save)
        forget = QPushButton("No lens model", self)
        forget.setObjectName("button_remove_lens")
        forget.clicked.connect(lambda: self.station.set_lens(None))
        buttons.addWidget(capture)
        buttons.addWidget(self.save_button)
        buttons.addWidget(forget)
        layout.addLayout(buttons)
        self.status = QLabel("No views yet.", self)
        self.status.setObjectName("label_lens_status")
        self.status.setWordWrap(True)
        layout.addWidget(self.status)

    def capture(self, image: np.ndarray | None = None) -> bool:
        """Add the newest frame (or ``image``) as a view; False if no board is found in it."""
        import cv2

        from stewart_gui.core.vision.lens import calibrate_lens, find_board

        frame = self.station.last_frame if image is None else image
        if frame is None:
            self.status.setText("No frame yet: is the camera running?")
            return False
        gray = frame if frame.ndim == 2 else cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
        size = (gray.shape[1], gray.shape[0])
        if self.image_size not in (None, size):
            self.views.clear()
        self.image_size = size
        corners = find_board(gray, self.cols.value(), self.rows.value())
        if corners is None:
            self.status.setText(
                f"No {self.cols.value()} x {self.rows.value()} board in this frame "
                f"({len(self.views)} views so far)."
            )
            return False
        self.views.append(corners)
        if len(self.views) < 3:
            self.status.setText(f"{len(self.views)} views: capture at least 3 (8-15 is better).")
            return True
        try:
            self.calibration = calibrate_lens(
                self.views,
                self.cols.value(),
                self.rows.value(),
                self.square.value(),
                size,
                camera=self.station.camera_name(),
            )
        except ValueError as exc:
            self.status.setText(f"{len(self.views)} views; calibration failed: {exc}")
            return True
        lens = self.calibration.lens
        worst = max(self.calibration.per_view_rms_px)
        self.status.setText(
            f"{len(self.views)} views: reprojection error {lens.rms_px:.2f} px "
            f"(worst view {worst:.2f} px), {lens.model} model, k1 {lens.distortion[0]:+.3f}"
        )
        self.save_button.setEnabled(True)
        return True

    def save(self) -> None:
        if self.calibration is not None:
            self.station.set_lens(self.calibration.lens)
            self.status.setText(self.status.text() + " — saved for this camera.")
