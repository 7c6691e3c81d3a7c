"""The Platform pane: the 2D drawing in the current pose, and the geometry's dimensions to edit.

While the loop runs the drawing follows the commanded pose (pulled from telemetry on a timer);
when it is stopped, the pose sliders preview any pose. An edit that makes the platform impossible
(a rod too short to reach) is refused with the geometry's own message and the old value returns.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import (
    QDoubleSpinBox,
    QGridLayout,
    QHBoxLayout,
    QLabel,
    QPushButton,
    QSizePolicy,
    QSlider,
    QTabWidget,
    QVBoxLayout,
    QWidget,
)

from stewart_gui.widgets import dialogs
from stewart_gui.widgets.platform_view import PlatformView
from stewart_gui.widgets.style import on_screen

#: Geometry fields edited here: (field, label, min, max) in mm.
_DIMENSIONS = [
    ("base_radius", "Base radius", 10.0, 1000.0),
    ("platform_radius", "Plate joint radius", 10.0, 1000.0),
    ("horn_length", "Horn length", 2.0, 300.0),
    ("rod_length", "Rod length", 5.0, 1000.0),
]
_POSE_SLIDERS = [
    ("roll", "Roll °", 15),
    ("pitch", "Pitch °", 15),
    ("yaw", "Yaw °", 20),
    ("z", "Heave mm", 30),
]


class PlatformPane(QWidget):
    """Drawing, pose preview and geometry editing for the session's platform."""

    def __init__(self, parent: QWidget | None = None, *, session) -> None:
        super().__init__(parent)
        self.setObjectName("platform_pane")
        self.session = session
        self.view = PlatformView(self, geometry=session.geometry)
        layout = QVBoxLayout(self)
        layout.addWidget(self.view, 1)

        pose_box = QWidget(self)
        pose_grid = QGridLayout(pose_box)
        pose_grid.setContentsMargins(6, 4, 6, 4)
        pose_grid.setVerticalSpacing(2)
        self.pose_sliders: dict[str, QSlider] = {}
        for i, (key, label, limit) in enumerate(_POSE_SLIDERS):
            slider = QSlider(Qt.Orientation.Horizontal, pose_box)
            slider.setObjectName(f"slider_pose_{key}")
            slider.setRange(-limit * 10, limit * 10)
            slider.valueChanged.connect(self._on_pose_slider_moved)
            self.pose_sliders[key] = slider
            row, col = divmod(i, 2)
            pose_grid.addWidget(QLabel(label, pose_box), row, col * 2)
            pose_grid.addWidget(slider, row, col * 2 + 1)
        level = QPushButton("Level", pose_box)
        level.setObjectName("button_preview_level")
        level.setToolTip("Back to the home pose (the preview is used while the loop is stopped)")
        level.clicked.connect(self._on_level_clicked)
        pose_grid.addWidget(level, 2, 0, 1, 4)

        geo_box = QWidget(self)
        geo_grid = QGridLayout(geo_box)
        geo_grid.setContentsMargins(6, 4, 6, 4)
        geo_grid.setVerticalSpacing(2)
        self.spins: dict[str, QDoubleSpinBox] = {}
        for i, (key, label, lo, hi) in enumerate(_DIMENSIONS):
            spin = QDoubleSpinBox(geo_box)
            spin.setObjectName(f"spin_{key}")
            spin.setRange(lo, hi)
            spin.setDecimals(1)
            spin.setSuffix(" mm")
            spin.setKeyboardTracking(False)
            spin.valueChanged.connect(lambda value, k=key: self._on_dimension_edited(k, value))
            self.spins[key] = spin
            row, col = divmod(i, 2)
            geo_grid.addWidget(QLabel(label, geo_box), row, col * 2)
            geo_grid.addWidget(spin, row, col * 2 + 1)
        buttons = QHBoxLayout()
        load = QPushButton("Load…", geo_box)
        load.setObjectName("button_geometry_load")
        load.clicked.connect(self._on_load_clicked)
        save = QPushButton("Save as…", geo_box)
        save.setObjectName("button_geometry_save")
        save.clicked.connect(self._on_save_clicked)
        buttons.addWidget(load)
        buttons.addWidget(save)
        geo_grid.addLayout(buttons, 2, 0, 1, 4)
        self.message = QLabel(geo_box)
        self.message.setObjectName("label_geometry_message")
        self.message.setWordWrap(True)
        self.message.setStyleSheet("color: #d48a0c;")
        geo_grid.addWidget(self.message, 3, 0, 1, 4)

        tabs = QTabWidget(self)
        tabs.setObjectName("tabs_platform")
        tabs.addTab(pose_box, "Preview pose")
        tabs.addTab(geo_box, "Geometry")
        tabs.setSizePolicy(QSizePolicy.Policy.Preferred, QSizePolicy.Policy.Maximum)
        layout.addWidget(tabs)

        self._sync_spins()
        session.geometry_changed.connect(self._on_geometry_changed)
        self._timer = QTimer(self)
        self._timer.setObjectName("platform_timer")
        self._timer.timeout.connect(self._on_refresh)
        self._timer.start(100)  # 10 Hz: a drawing of the pose, not a measurement

    # ------------------------------------------------------------------ slots
    def _sync_spins(self) -> None:
        g = self.session.geometry
        for key, spin in self.spins.items():
            spin.blockSignals(True)
            spin.setValue(getattr(g, key))
            spin.blockSignals(False)

    def _on_dimension_edited(self, key: str, value: float) -> None:
        try:
            geometry = self.session.geometry.with_changes(**{key: float(value)})
        except ValueError as exc:  # GeometryError: the platform cannot be built like that
            self.message.setText(f"Not applied: {exc}")
            self._sync_spins()
            return
        self.message.setText("")
        self.session.set_geometry(geometry)

    def _on_geometry_changed(self, geometry) -> None:
        self._sync_spins()
        self.view.set_geometry(geometry)

    def preview_pose(self):
        from stewart_gui.core.geometry import Pose

        values = {k: s.value() / 10.0 for k, s in self.pose_sliders.items()}
        return Pose(**values)

    def _on_pose_slider_moved(self) -> None:
        if not self.session.running:
            self.view.set_pose(self.preview_pose())

    def _on_level_clicked(self) -> None:
        for slider in self.pose_sliders.values():
            slider.blockSignals(True)
            slider.setValue(0)
            slider.blockSignals(False)
        self._on_pose_slider_moved()

    def _on_refresh(self) -> None:
        if not on_screen(self) or not self.session.running:
            return
        pose = self.session.current_pose()
        if pose is not None and pose != self.view.pose:
            self.view.set_pose(pose)

    def _on_load_clicked(self) -> None:
        path, _ = dialogs.get_open_file_name(self, "Load geometry", "", "TOML (*.toml)")
        if path:
            self.load_geometry(Path(path))

    def load_geometry(self, path: Path) -> bool:
        """Use the geometry in ``path``; a bad file leaves the current one and says why."""
        from stewart_gui.core.geometry import PlatformGeometry

        try:
            geometry = PlatformGeometry.from_toml(path)
        except (OSError, ValueError) as exc:
            self.message.setText(f"Not loaded: {exc}")
            return False
        self.message.setText(f"Loaded {path.name}")
        self.session.set_geometry(geometry)
        return True

    def _on_save_clicked(self) -> None:
        path, _ = dialogs.get_save_file_name(
            self, "Save geometry", "geometry.toml", "TOML (*.toml)"
        )
        if path:
            try:
                Path(path).write_text(self.session.geometry.to_toml(), encoding="utf-8")
            except OSError as exc:
                self.message.setText(f"Not saved: {exc}")

    def shutdown(self) -> None:
        self._timer.stop()
