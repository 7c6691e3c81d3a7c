"""The colour (HSV) pane: range sliders bound to the live pipeline, mask preview, profiles.

Hue is a circle (OpenCV's 0-179): a red ball's range passes through 0. The hue slider always
shows two handles in order; "wraps through red" says the accepted hues are *outside* them
(h_min..179 and 0..h_max), and the hue strip above the slider shows which hues are accepted.
"""

from __future__ import annotations

import cv2
import numpy as np
from PySide6.QtCore import Qt, QTimer
from PySide6.QtGui import QImage, QPixmap
from PySide6.QtWidgets import (
    QCheckBox,
    QComboBox,
    QFormLayout,
    QHBoxLayout,
    QInputDialog,
    QLabel,
    QPushButton,
    QVBoxLayout,
    QWidget,
)
from superqt import QLabeledRangeSlider

from stewart_gui.widgets.reflow import FlowRow
from stewart_gui.widgets.style import on_screen

HUE_MAX = 179
# Room at each end of a slider for its handle's value label (centred on the handle, "255" at
# the far end would otherwise be cut by the pane's edge); the hue strip gets the same margins.
LABEL_MARGIN_PX = 18


def _pixmap(rgb: np.ndarray) -> QPixmap:
    rgb = np.ascontiguousarray(rgb)
    h, w = rgb.shape[:2]
    image = QImage(rgb.data, w, h, 3 * w, QImage.Format.Format_RGB888)
    return QPixmap.fromImage(image.copy())


class HsvPane(QWidget):
    """Edit the ball's colour range; see what it selects."""

    def __init__(self, parent: QWidget | None = None, *, session) -> None:
        super().__init__(parent)
        self.setObjectName("hsv_pane")
        self.session = session
        layout = QVBoxLayout(self)
        form = QFormLayout()
        self.hue_strip = QLabel(self)
        self.hue_strip.setObjectName("label_hue_strip")
        self.hue_strip.setFixedHeight(14)
        self.hue_strip.setMinimumWidth(2 * LABEL_MARGIN_PX + 40)  # the pixmap scales to any width
        self.hue_strip.setScaledContents(True)
        self.hue_strip.setContentsMargins(LABEL_MARGIN_PX, 0, LABEL_MARGIN_PX, 0)
        form.addRow("", self.hue_strip)
        self.sliders: dict[str, QLabeledRangeSlider] = {}
        for key, label, top in (
            ("h", "Hue", HUE_MAX),
            ("s", "Saturation", 255),
            ("v", "Value", 255),
        ):
            slider = QLabeledRangeSlider(Qt.Orientation.Horizontal, self)
            slider.setObjectName(f"slider_{key}")
            slider.setRange(0, top)
            slider.setEdgeLabelMode(slider.EdgeLabelMode.NoLabel)  # so the hue strip lines up
            m = slider.layout().contentsMargins()
            slider.layout().setContentsMargins(
                LABEL_MARGIN_PX, m.top(), LABEL_MARGIN_PX, m.bottom()
            )
            slider.valueChanged.connect(self._on_slider_moved)
            self.sliders[key] = slider
            form.addRow(label, slider)
        self.wrap_box = QCheckBox("Hue wraps through red", self)
        self.wrap_box.setToolTip("Accept the hues outside the two handles (a red ball's range)")
        self.wrap_box.setObjectName("check_hue_wraps")
        self.wrap_box.toggled.connect(self._on_slider_moved)
        layout.addLayout(form)
        layout.addWidget(self.wrap_box)

        row = QHBoxLayout()
        self.swatch = QLabel(self)
        self.swatch.setObjectName("label_swatch")
        self.swatch.setFixedSize(48, 48)
        self.swatch.setToolTip(
            "The colour sampled by the last click on the ball (before the "
            "first click: the middle of the accepted range)"
        )
        row.addWidget(self.swatch)
        self.summary = QLabel(self)
        self.summary.setObjectName("label_hsv_summary")
        self.summary.setWordWrap(True)
        row.addWidget(self.summary, 1)
        layout.addLayout(row)

        self.mask_view = QLabel("No frame yet", self)
        self.mask_view.setObjectName("label_mask_preview")
        self.mask_view.setAlignment(Qt.AlignmentFlag.AlignCenter)
        self.mask_view.setMinimumSize(120, 90)
        self.mask_view.setStyleSheet("background: #111; color: #888;")
        layout.insertWidget(0, self.mask_view, 1)  # first: in view on a short screen too

        prof = FlowRow()
        prof.addWidget(QLabel("Profile"))
        self.profile_combo = QComboBox(self)
        self.profile_combo.setObjectName("combo_hsv_profile")
        self.profile_combo.activated.connect(self._on_profile_chosen)
        prof.addWidget(self.profile_combo, 1)
        save = QPushButton("Save as…", self)
        save.setObjectName("button_profile_save")
        save.clicked.connect(self._on_save_clicked)
        delete = QPushButton("Delete", self)
        delete.setObjectName("button_profile_delete")
        delete.clicked.connect(self._on_delete_clicked)
        prof.addWidget(save)
        prof.addWidget(delete)
        layout.addLayout(prof)
        self.message = QLabel(self)
        self.message.setObjectName("label_hsv_message")
        layout.addWidget(self.message)

        self._fill_profiles()
        self._show_range(session.hsv_range)
        session.hsv_changed.connect(self._show_range)
        self._timer = QTimer(self)
        self._timer.setObjectName("hsv_timer")
        self._timer.timeout.connect(self._on_refresh)
        self._masked_frame = None
        self._timer.start(200)

    # ---------------------------------------------------------------- display
    def _show_range(self, r) -> None:
        lo_h, hi_h = sorted((r.h_min, r.h_max))
        for key, values in (
            ("h", (lo_h, hi_h)),
            ("s", (r.s_min, r.s_max)),
            ("v", (r.v_min, r.v_max)),
        ):
            slider = self.sliders[key]
            slider.blockSignals(True)
            slider.setValue(values)
            slider.blockSignals(False)
        self.wrap_box.blockSignals(True)
        self.wrap_box.setChecked(r.wraps)
        self.wrap_box.blockSignals(False)
        self._draw_hue_strip(r)
        self._draw_swatch(r)
        if r.ignores_hue:
            hue = "any hue (a white or grey ball)"
        elif r.wraps:
            hue = f"hue {r.h_min}-179 and 0-{r.h_max} (through red)"
        else:
            hue = f"hue {r.h_min}-{r.h_max}"
        self.summary.setText(f"{hue}; saturation {r.s_min}-{r.s_max}; value {r.v_min}-{r.v_max}")

    def _draw_hue_strip(self, r) -> None:
        hues = np.arange(HUE_MAX + 1, dtype=np.uint8)
        hsv = np.stack([hues, np.full_like(hues, 255), np.full_like(hues, 255)], -1)[None]
        rgb = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0].astype(float)
        accepted = hsv_accepts(r.h_min, r.h_max, hues)
        rgb[~accepted] = rgb[~accepted] * 0.2 + 40
        self.hue_strip.setPixmap(_pixmap(np.repeat(rgb.astype(np.uint8)[None], 8, axis=0)))

    def _draw_swatch(self, r) -> None:
        sampled = self.session.sampled_bgr
        if sampled is not None:
            rgb = sampled[::-1]
        else:  # the middle of the range, the short way round the hue circle
            h = (r.h_min + ((r.h_max - r.h_min) % (HUE_MAX + 1)) / 2) % (HUE_MAX + 1)
            hsv = np.array([[[h, (r.s_min + r.s_max) / 2, (r.v_min + r.v_max) / 2]]], np.uint8)
            rgb = cv2.cvtColor(hsv, cv2.COLOR_HSV2RGB)[0, 0]
        self.swatch.setStyleSheet(
            f"background: rgb({rgb[0]},{rgb[1]},{rgb[2]}); "
            "border: 1px solid #444; border-radius: 4px;"
        )

    def _on_refresh(self) -> None:
        if not on_screen(self):
            return
        frame = self.session.last_frame
        if frame is None or frame is self._masked_frame:
            # No new frame from the camera pane (hidden, or slowed as nothing moves): fetch one.
            self.session.poll_view(keep_stages=False)
            frame = self.session.last_frame
        if frame is None or frame is self._masked_frame:
            return
        self._masked_frame = frame
        # A preview: half size is plenty and four times cheaper.
        self.update_mask(cv2.resize(frame, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA))

    def update_mask(self, frame_bgr: np.ndarray) -> np.ndarray:
        """Show which pixels of ``frame_bgr`` the range accepts (returns the mask), blurred as
        the live pipeline blurs."""
        mask = self.session.pipeline.colour_mask(frame_bgr, self.session.hsv_range)
        preview = (frame_bgr[..., ::-1] * 0.25).astype(np.uint8)
        preview[mask > 0] = frame_bgr[..., ::-1][mask > 0]
        pix = _pixmap(preview).scaled(
            self.mask_view.size(),
            Qt.AspectRatioMode.KeepAspectRatio,
            Qt.TransformationMode.SmoothTransformation,
        )
        self.mask_view.setPixmap(pix)
        return mask

    # ------------------------------------------------------------------ edits
    def current_range(self):
        """The range the sliders show."""
        from stewart_gui.core.vision import HsvRange

        (h1, h2), (s1, s2), (v1, v2) = (
            tuple(int(v) for v in self.sliders[k].value()) for k in "hsv"
        )
        if self.wrap_box.isChecked():
            h1, h2 = h2, h1
        return HsvRange(h1, s1, v1, h2, s2, v2)

    def _on_slider_moved(self, *_args) -> None:
        try:
            r = self.current_range()
        except ValueError as exc:
            self.message.setText(str(exc))
            return
        self.message.setText("")
        self.session.set_hsv_range(r)

    # --------------------------------------------------------------- profiles
    def _fill_profiles(self) -> None:
        self.profile_combo.clear()
        self.profile_combo.addItems(sorted(self.session.settings.hsv_profiles))

    def save_profile(self, name: str) -> None:
        self.session.settings.hsv_profiles[name] = self.session.hsv_range.to_dict()
        self._fill_profiles()
        self.profile_combo.setCurrentText(name)
        self.message.setText(f"Profile {name!r} saved")

    def load_profile(self, name: str) -> bool:
        """Use a saved profile; a damaged one is refused and the current range stays."""
        from stewart_gui.core.vision import HsvRange

        try:
            r = HsvRange.from_dict(self.session.settings.hsv_profiles[name])
        except (KeyError, ValueError) as exc:
            self.message.setText(f"Profile {name!r} not used: {exc}")
            return False
        self.session.set_hsv_range(r)
        self.message.setText(f"Profile {name!r} in use")
        return True

    def _on_profile_chosen(self) -> None:
        name = self.profile_combo.currentText()
        if name:
            self.load_profile(name)

    def _on_save_clicked(self) -> None:
        name, ok = QInputDialog.getText(
            self, "Save colour profile", "Name (ball colour, lighting):"
        )
        if ok and name.strip():
            self.save_profile(name.strip())

    def _on_delete_clicked(self) -> None:
        name = self.profile_combo.currentText()
        if name:
            self.session.settings.hsv_profiles.pop(name, None)
            self._fill_profiles()

    def shutdown(self) -> None:
        self._timer.stop()


def hsv_accepts(h_min: int, h_max: int, hues: np.ndarray) -> np.ndarray:
    """Which ``hues`` a range accepts, on the hue circle (h_min > h_max: through red)."""
    if h_min <= h_max:
        return (hues >= h_min) & (hues <= h_max)
    return (hues >= h_min) | (hues <= h_max)
