"""The Camera pane: the live frame with overlays, the stage selector, and calibration by mouse.

A QTimer pulls the newest frame and detection from the session at display rate (never one
signal per frame); a frame that has not changed is not drawn again.
"""

from __future__ import annotations

import time
from collections import deque

import numpy as np
from PySide6.QtCore import QTimer
from PySide6.QtWidgets import (
    QComboBox,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)

from stewart_gui.widgets.camera_view import CameraView
from stewart_gui.widgets.pacing import Pacer
from stewart_gui.widgets.reflow import FlowRow
from stewart_gui.widgets.style import on_screen

CLICK_HINT = (
    "Click the ball to learn its colour (shift-click adds to it); "
    "right-click to put the set point there."
)
HAND_FIXED = "Outline fixed by hand; 'Detect plate' finds it again. "

#: A ball or corner moving less than this between refreshes has not moved (sensor noise).
MOVED_PX = 1.5

STAGE_LABELS = {
    "raw": "Raw",
    "blurred": "Blurred",
    "hsv": "HSV",
    "mask": "Colour mask",
    "roi": "Mask on plate (ROI)",
    "gray": "Grayscale",
    "contours": "Contours",
}


class CameraPane(QWidget):
    """Live image, overlays, stage selector; clicks calibrate colour, set point and outline."""

    def __init__(self, parent: QWidget | None = None, *, session) -> None:
        super().__init__(parent)
        self.setObjectName("camera_pane")
        self.session = session
        self.changed = False  # the last refresh showed something new
        self._drawn_at: deque[float] = deque(maxlen=120)  # when frames were drawn
        layout = QVBoxLayout(self)
        layout.setContentsMargins(2, 2, 2, 2)
        bar = FlowRow()
        bar.addWidget(QLabel("Show"))
        self.stage_combo = QComboBox(self)
        self.stage_combo.setObjectName("combo_stage")
        self.stage_combo.setMinimumWidth(170)
        # The stages come from the pipeline, filled in with the first frame (OpenCV loads
        # after the window is shown).
        self.stage_combo.addItem(STAGE_LABELS["raw"], "raw")
        bar.addWidget(self.stage_combo)
        self.outline_button = QPushButton("Edit plate outline", self)
        self.outline_button.setObjectName("button_edit_outline")
        self.outline_button.setCheckable(True)
        self.outline_button.toggled.connect(self._on_outline_toggled)
        bar.addWidget(self.outline_button)
        self.auto_button = QPushButton("Detect plate", self)
        self.auto_button.setObjectName("button_detect_plate")
        self.auto_button.setToolTip("Forget the hand-fixed outline and detect the plate again")
        self.auto_button.clicked.connect(self._on_detect_clicked)
        bar.addWidget(self.auto_button)
        self.calibrate_button = QPushButton("Calibrate camera…", self)
        self.calibrate_button.setObjectName("button_calibrate_camera")
        self.calibrate_button.setToolTip(
            "Corner markers, the camera's mounting (axis check) and its lens"
        )
        self.calibrate_button.clicked.connect(self._on_calibrate_clicked)
        bar.addWidget(self.calibrate_button)
        bar.addStretch(1)
        layout.addLayout(bar)
        self.plate_status = QLabel("", self)
        self.plate_status.setObjectName("label_plate_status")
        self.plate_status.setWordWrap(True)
        layout.addWidget(self.plate_status)
        self._calibration_dialog = None
        self.view = CameraView(self)
        layout.addWidget(self.view, 1)
        fixed = self.session.settings.plate_corners_px is not None
        self.hint = QLabel((HAND_FIXED if fixed else "") + CLICK_HINT, self)
        self.hint.setObjectName("label_camera_hint")
        self.hint.setStyleSheet("color: #666;")
        self.hint.setWordWrap(True)
        layout.addWidget(self.hint)

        self.view.ball_clicked.connect(self._on_ball_clicked)
        self.view.setpoint_clicked.connect(self._on_setpoint_clicked)
        self.view.corners_edited.connect(self._on_corners_edited)
        # A new source or a ball put down by hand: the old path means nothing any more.
        session.devices_changed.connect(self.view.clear_trail)
        session.ball_placed.connect(self.view.clear_trail)
        self._timer = QTimer(self)
        self._timer.setObjectName("camera_timer")
        self._timer.timeout.connect(self._on_refresh)
        # Full rate while the picture changes; slower when it is still or out of sight.
        self.pacer = Pacer(self._timer)
        self._shown_state = None
        for signal in (
            session.hsv_changed,
            session.devices_changed,
            session.ball_placed,
            session.state_changed,
            self.view.ball_clicked,
            self.view.setpoint_clicked,
            self.view.corners_edited,
            self.stage_combo.activated,
            self.outline_button.toggled,
        ):
            signal.connect(self.pacer.wake)
        self._timer.start()

    @property
    def stage(self) -> str:
        return self.stage_combo.currentData()

    def _fill_stages(self) -> None:
        from stewart_gui.core.vision import STAGES

        for stage in STAGES:
            if self.stage_combo.findData(stage) < 0:
                self.stage_combo.addItem(STAGE_LABELS.get(stage, stage), stage)

    def refresh(self) -> bool:
        """Pull and draw the newest frame; False when there was none."""
        if self.stage_combo.count() == 1:
            self._fill_stages()
        got = self.session.poll_view(keep_stages=self.stage != "raw")
        if got is None:
            return False
        frame, det = got
        image = det.stages.get(self.stage, frame) if self.stage != "raw" else frame
        self.view.set_image(image)
        sp = self.session.settings.setpoint_mm
        self.view.set_setpoint_px(det.mm_to_px(sp[0], sp[1]))
        if det.ball_mm is not None:
            text = (
                # two lines: narrow views
                f"ball {det.ball_mm[0]:+6.1f}, {det.ball_mm[1]:+6.1f} mm\n"
                f"confidence {det.confidence:.2f}"
            )
        elif det.ball_px is not None:
            text = f"ball at pixel {det.ball_px[0]:.0f}, {det.ball_px[1]:.0f} (no mm: no plate)"
        else:
            text = det.status
        self._show_plate_status(det)
        self.changed = self._moved(det)
        self._drawn_at.append(time.monotonic())
        self.view.set_detection(
            ball_px=det.ball_px,
            ball_radius_px=det.ball_radius_px,
            corners_px=det.plate_corners_px,
            centre_px=det.plate_center_px,
            text=text,
        )
        return True

    def _show_plate_status(self, det) -> None:
        """Plate found or not, in words and colour, above the image."""
        if det.plate_found:
            how = {"markers": "from its markers", "given": "outline drawn by hand"}.get(
                det.plate_source, "outline detected"
            )
            text, colour = f"Plate found ({how})", "#2e7d32"
        else:
            text, colour = det.message, "#c62828"
        if self.plate_status.text() != text:
            self.plate_status.setText(text)
            self.plate_status.setStyleSheet(f"color: {colour}; font-weight: bold;")

    def _on_calibrate_clicked(self) -> None:
        from stewart_gui.widgets.camera_calibration import CameraCalibrationDialog

        if self._calibration_dialog is None:
            self._calibration_dialog = CameraCalibrationDialog(self, station=self.session.station)
        self._calibration_dialog.show()
        self._calibration_dialog.raise_()

    def _moved(self, det) -> bool:
        """Whether this detection shows something a user would see change: another stage or
        status, the ball or a plate corner moved by more than a pixel or two (the noise of a
        ball at rest is not a change)."""
        ball = None if det.ball_px is None else np.asarray(det.ball_px, float)
        corners = None if det.plate_corners_px is None else np.asarray(det.plate_corners_px, float)
        last = self._shown_state
        state = (self.stage, det.status, ball, corners)
        if last is None or last[:2] != state[:2]:
            self._shown_state = state
            return True
        for now, then in ((ball, last[2]), (corners, last[3])):
            if (now is None) != (then is None):
                self._shown_state = state
                return True
            if now is not None and (
                now.shape != then.shape or float(np.abs(now - then).max()) > MOVED_PX
            ):
                self._shown_state = state
                return True
        return False

    def _on_refresh(self) -> None:
        if not on_screen(self):
            self.pacer.unseen()
            return
        drew = self.refresh()
        self.pacer.drew(drew and self.changed)

    def _on_ball_clicked(self, x: float, y: float, additive: bool) -> None:
        self.session.learn_colour(x, y, additive)

    def _on_setpoint_clicked(self, x: float, y: float) -> None:
        self.session.set_setpoint_px(x, y)

    def _on_outline_toggled(self, on: bool) -> None:
        if on:
            self.view.begin_outline_edit()
            self.hint.setText(
                "Drag the four corners onto the plate's corners; click the button again when done."
            )
        else:
            corners = self.view.outline_corners()
            self.view.end_outline_edit()
            if corners is not None:
                self.session.set_plate_corners(corners)
            self.hint.setText(HAND_FIXED + CLICK_HINT)

    def _on_corners_edited(self, corners: list) -> None:
        self.session.set_plate_corners(corners)

    def _on_detect_clicked(self) -> None:
        if self.outline_button.isChecked():
            self.outline_button.blockSignals(True)
            self.outline_button.setChecked(False)
            self.outline_button.blockSignals(False)
            self.view.end_outline_edit()
        self.session.set_plate_corners(None)
        self.hint.setText("The plate's outline is detected in every frame again. " + CLICK_HINT)

    def preview_fps(self, window_s: float = 2.0) -> float | None:
        """Frames drawn per second over the last ``window_s`` (None: none drawn in that time)."""
        now = time.monotonic()
        recent = [t for t in self._drawn_at if now - t <= window_s]
        if len(recent) < 2:
            return None
        return (len(recent) - 1) / (recent[-1] - recent[0]) if recent[-1] > recent[0] else None

    def shutdown(self) -> None:
        self._timer.stop()
        if self._calibration_dialog is not None:
            self._calibration_dialog.shutdown()
