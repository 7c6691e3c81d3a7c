"""The Hardware pane: frame source, servo board (ports, baud, connect), servo calibration.

Nothing here talks to a device directly: it asks the session, which opens, closes and
reconnects, and reports failures as messages (a missing camera or an unplugged board is a
state to show, never a traceback). Looking for cameras (up to eight opens) runs on a worker
thread, collected by a timer, so the window stays responsive.
"""

from __future__ import annotations

import threading

from PySide6.QtCore import Qt, QTimer
from PySide6.QtWidgets import (
    QComboBox,
    QDoubleSpinBox,
    QFileDialog,
    QGroupBox,
    QHeaderView,
    QLabel,
    QLineEdit,
    QPushButton,
    QSlider,
    QSpinBox,
    QTableWidget,
    QVBoxLayout,
    QWidget,
)

from stewart_gui.core.station import board_choices, source_choices
from stewart_gui.widgets.reflow import FlowRow
from stewart_gui.widgets.style import on_screen

BAUDS = (9600, 19200, 38400, 57600, 115200, 230400, 250000, 500000, 1000000)
_CAL_COLUMNS = [
    ("trim_deg", "Trim °", -20.0, 20.0, 1),
    ("direction", "Dir", -1, 1, 0),
    ("min_us", "Min µs", 400.0, 2600.0, 0),
    ("max_us", "Max µs", 400.0, 2600.0, 0),
]


class HardwarePane(QWidget):
    """Source, board and servo calibration."""

    def __init__(self, parent: QWidget | None = None, *, session) -> None:
        super().__init__(parent)
        self.setObjectName("hardware_pane")
        self.session = session
        layout = QVBoxLayout(self)
        layout.setContentsMargins(4, 4, 4, 4)

        src_box = QGroupBox("Frame source", self)
        src = QVBoxLayout(src_box)
        self.source_kind = QComboBox(src_box)
        self.source_kind.setObjectName("combo_hw_source")
        for key, label in source_choices():
            self.source_kind.addItem(label, key)
        self.camera_index = QSpinBox(src_box)
        self.camera_index.setObjectName("spin_camera_index")
        self.camera_index.setRange(0, 63)
        self.find_cameras = QPushButton("Find cameras", src_box)
        self.find_cameras.setObjectName("button_find_cameras")
        self.find_cameras.clicked.connect(self._on_find_cameras)
        self.video_path = QLineEdit(src_box)
        self.video_path.setObjectName("edit_video_path")
        self.video_path.setPlaceholderText("video file or image folder")
        browse = QPushButton("Browse…", src_box)
        browse.setObjectName("button_browse_video")
        browse.clicked.connect(self._on_browse)
        apply_src = QPushButton("Open", src_box)
        apply_src.setObjectName("button_open_source")
        apply_src.clicked.connect(self._on_open_source)
        # Rows that wrap on a narrow pane (nothing is cut off at its edge).
        row = FlowRow()
        for widget in (self.source_kind, QLabel("Camera"), self.camera_index, self.find_cameras):
            row.addWidget(widget)
        src.addLayout(row)
        row = FlowRow()
        self.video_path.setMinimumWidth(160)
        row.addWidget(self.video_path, 1)
        row.addWidget(browse)
        row.addWidget(apply_src)
        src.addLayout(row)
        self.cameras_label = QLabel(src_box)
        self.cameras_label.setObjectName("label_cameras")
        self.cameras_label.setWordWrap(True)
        self._camera_search: tuple[threading.Thread, dict] | None = None
        self._camera_timer = QTimer(self)
        self._camera_timer.setObjectName("camera_search_timer")
        self._camera_timer.timeout.connect(self._collect_cameras)
        src.addWidget(self.cameras_label)
        row = FlowRow()
        row.addWidget(QLabel("Plate side"))
        self.plate_size = QDoubleSpinBox(src_box)
        self.plate_size.setObjectName("spin_plate_size")
        self.plate_size.setRange(50.0, 2000.0)
        self.plate_size.setSuffix(" mm")
        self.plate_size.setKeyboardTracking(False)
        self.plate_size.setValue(session.settings.plate_size_mm)
        self.plate_size.setToolTip("The plate's real size: it sets the image-to-millimetre scale")
        self.plate_size.valueChanged.connect(session.set_plate_size)
        row.addWidget(self.plate_size)
        src.addLayout(row)
        layout.addWidget(src_box)

        board_box = QGroupBox("Servo board", self)
        board = QVBoxLayout(board_box)
        self.board_kind = QComboBox(board_box)
        self.board_kind.setObjectName("combo_hw_board")
        for key, label in board_choices():
            self.board_kind.addItem(label, key)
        self.port_combo = QComboBox(board_box)
        self.port_combo.setObjectName("combo_port")
        self.port_combo.setEditable(True)  # pyserial URLs (loop://, socket://) are welcome
        self.port_combo.setMinimumWidth(160)
        refresh = QPushButton("Refresh", board_box)
        refresh.setObjectName("button_refresh_ports")
        refresh.clicked.connect(self.refresh_ports)
        self.baud_combo = QComboBox(board_box)
        self.baud_combo.setObjectName("combo_baud")
        for baud in BAUDS:
            self.baud_combo.addItem(str(baud), baud)
        self.connect_button = QPushButton("Connect", board_box)
        self.connect_button.setObjectName("button_connect")
        self.connect_button.clicked.connect(self._on_connect)
        self.disconnect_button = QPushButton("Disconnect", board_box)
        self.disconnect_button.setObjectName("button_disconnect")
        self.disconnect_button.clicked.connect(session.disconnect_board)
        row = FlowRow()
        row.addWidget(self.board_kind)
        row.addWidget(self.port_combo, 1)
        row.addWidget(refresh)
        board.addLayout(row)
        row = FlowRow()
        for widget in (
            QLabel("Baud"),
            self.baud_combo,
            self.connect_button,
            self.disconnect_button,
        ):
            row.addWidget(widget)
        board.addLayout(row)
        self.link_label = QLabel(board_box)
        self.link_label.setObjectName("label_link")
        self.link_label.setWordWrap(True)
        board.addWidget(self.link_label)
        layout.addWidget(board_box)

        cal_box = QGroupBox("Servo calibration", self)
        cal = QVBoxLayout(cal_box)
        self.cal_table = QTableWidget(6, len(_CAL_COLUMNS), cal_box)
        self.cal_table.setObjectName("table_calibration")
        self.cal_table.setHorizontalHeaderLabels([c[1] for c in _CAL_COLUMNS])
        self.cal_table.setVerticalHeaderLabels([f"Servo {i + 1}" for i in range(6)])
        self.cal_table.horizontalHeader().setSectionResizeMode(QHeaderView.ResizeMode.Stretch)
        self.cal_table.verticalHeader().setDefaultSectionSize(24)
        self.cal_spins: dict[tuple[int, str], QWidget] = {}
        for row in range(6):
            for col, (field, _label, lo, hi, decimals) in enumerate(_CAL_COLUMNS):
                if field == "direction":
                    spin = QComboBox(self.cal_table)
                    spin.addItem("+1", 1)
                    spin.addItem("−1", -1)
                    spin.activated.connect(lambda _i, r=row, f=field: self._on_cal_edited(r, f))
                else:
                    spin = QDoubleSpinBox(self.cal_table)
                    spin.setRange(lo, hi)
                    spin.setDecimals(decimals)
                    spin.setKeyboardTracking(False)
                    spin.valueChanged.connect(lambda _v, r=row, f=field: self._on_cal_edited(r, f))
                spin.setObjectName(f"cal_{field}_{row}")
                self.cal_table.setCellWidget(row, col, spin)
                self.cal_spins[(row, field)] = spin
        self.cal_table.setFixedHeight(
            6 * 24 + self.cal_table.horizontalHeader().sizeHint().height() + 4
        )
        cal.addWidget(self.cal_table)
        jog = FlowRow()
        jog.addWidget(QLabel("Move servo"))
        self.jog_servo = QSpinBox(cal_box)
        self.jog_servo.setObjectName("spin_jog_servo")
        self.jog_servo.setRange(1, 6)
        jog.addWidget(self.jog_servo)
        self.jog_slider = QSlider(Qt.Orientation.Horizontal, cal_box)
        self.jog_slider.setObjectName("slider_jog")
        self.jog_slider.setRange(-300, 300)  # tenths of a degree about level
        self.jog_slider.valueChanged.connect(self._on_jog)
        self.jog_slider.setMinimumWidth(120)
        jog.addWidget(self.jog_slider, 1)
        self.jog_label = QLabel("+0.0°", cal_box)
        jog.addWidget(self.jog_label)
        level = QPushButton("Level platform", cal_box)
        level.setObjectName("button_level")
        level.clicked.connect(self._on_level)
        jog.addWidget(level)
        cal.addLayout(jog)
        self.message = QLabel(cal_box)
        self.message.setObjectName("label_hardware_message")
        self.message.setWordWrap(True)
        cal.addWidget(self.message)
        layout.addWidget(cal_box)
        layout.addStretch(1)

        self._sync()
        session.devices_changed.connect(self._sync)
        self._timer = QTimer(self)
        self._timer.setObjectName("hardware_timer")
        self._timer.timeout.connect(self._on_refresh)
        self._timer.start(500)

    # ------------------------------------------------------------------ sync
    def _sync(self) -> None:
        s = self.session.settings
        for what, combo in (("source", self.source_kind), ("board", self.board_kind)):
            # The user's choice stays (to try again); the tooltip says when the simulator stands
            # in for it, and why (the toolbar shows what is in use).
            combo.setCurrentIndex(max(0, combo.findData(getattr(s, what).kind)))
            combo.setToolTip(self.session.fallbacks.get(what, ""))
        if self.session.fallbacks:
            self.message.setText("Simulator in use: " + "; ".join(self.session.fallbacks.values()))
        self.camera_index.setValue(s.source.camera_index)
        self.video_path.setText(s.source.video_path)
        if self.port_combo.findText(s.board.port) < 0 and s.board.port:
            self.port_combo.addItem(s.board.port)
        self.port_combo.setCurrentText(s.board.port)
        self.baud_combo.setCurrentIndex(max(0, self.baud_combo.findData(s.board.baud)))
        self._show_calibration()
        self.link_label.setText(self.session.board_status())

    def _show_calibration(self) -> None:
        try:
            servos = self.session.calibration.servos
        except Exception as exc:  # no calibration available in this build
            self.message.setText(f"Calibration unavailable: {exc}")
            return
        for row, servo in enumerate(servos):
            for field, *_rest in _CAL_COLUMNS:
                widget = self.cal_spins[(row, field)]
                widget.blockSignals(True)
                if field == "direction":
                    widget.setCurrentIndex(0 if servo.direction > 0 else 1)
                else:
                    widget.setValue(getattr(servo, field))
                widget.blockSignals(False)

    def refresh_ports(self) -> list:
        """List the serial ports again (likely boards first, with what they look like)."""
        from stewart_gui.core.station import serial_ports

        current = self.port_combo.currentText()
        ports = sorted(serial_ports(), key=lambda p: (not p.likely, p.device))
        self.port_combo.clear()
        for p in ports:
            self.port_combo.addItem(p.device)
            label = f"{p.device} — {p.likely or p.description}"
            self.port_combo.setItemData(
                self.port_combo.count() - 1, label, Qt.ItemDataRole.ToolTipRole
            )
        self.port_combo.setCurrentText(current)
        self.link_label.setText(
            f"{len(ports)} serial port(s) found"
            if ports
            else "No serial ports found (a pyserial URL such as loop:// works too)"
        )
        return ports

    # ------------------------------------------------------------------ slots
    def _on_find_cameras(self) -> bool:
        """Look for cameras on a worker thread; False (and why) if refused."""
        if self.session.running:  # opening cameras could take the one the loop reads
            self.cameras_label.setText("Stop the loop before looking for cameras")
            return False
        if self._camera_search is not None:
            return False
        from stewart_gui.core.station import cameras

        result: dict = {}

        def work() -> None:
            try:
                result["found"] = cameras()
            except Exception as exc:  # shown in the pane, never a traceback
                result["error"] = str(exc)

        thread = threading.Thread(target=work, name="find-cameras", daemon=True)
        self._camera_search = (thread, result)
        thread.start()
        self.find_cameras.setEnabled(False)
        self.cameras_label.setText("Looking for cameras…")
        self._camera_timer.start(100)
        return True

    @property
    def finding_cameras(self) -> bool:
        return self._camera_search is not None

    def _collect_cameras(self) -> None:
        thread, result = self._camera_search
        if thread.is_alive():
            return
        self._camera_timer.stop()
        self._camera_search = None
        self.find_cameras.setEnabled(True)
        if "error" in result:
            self.cameras_label.setText(f"Cameras could not be listed: {result['error']}")
            return
        self.cameras_label.setText(
            ", ".join(f"#{c.index} {c.width_px}×{c.height_px}" for c in result["found"])
            or "No camera answered"
        )

    def _on_browse(self) -> None:
        path, _ = QFileDialog.getOpenFileName(
            self, "Video file", "", "Videos (*.mp4 *.avi *.mov *.mkv);;All files (*)"
        )
        if path:
            self.video_path.setText(path)

    def _on_open_source(self) -> None:
        self.session.configure_source(
            self.source_kind.currentData(),
            camera_index=self.camera_index.value(),
            video_path=self.video_path.text().strip(),
        )

    def _on_connect(self) -> None:
        kind = self.board_kind.currentData()
        port = self.port_combo.currentText().strip()
        baud = int(self.baud_combo.currentData())
        s = self.session.settings.board
        if (kind, port, baud) != (s.kind, s.port, s.baud) or "board" in self.session.fallbacks:
            if not self.session.configure_board(kind, port=port, baud=baud):
                self.message.setText(
                    "Stop the loop before changing the board"
                    if self.session.running
                    else "The devices could not be set up (see the messages)"
                )
                return
        why = self.session.fallbacks.get("board")
        if why:  # the simulator stands in: nothing was connected
            self.message.setText(why[0].upper() + why[1:])
        elif self.session.reconnect_board():
            self.message.setText("Board connected")
        self.link_label.setText(self.session.board_status())

    def _on_cal_edited(self, row: int, field: str) -> None:
        widget = self.cal_spins[(row, field)]
        value = widget.currentData() if field == "direction" else float(widget.value())
        try:
            cal = self.session.calibration.replace_servo(row, **{field: value})
        except ValueError as exc:  # CalibrationError: refused, the old value comes back
            self.message.setText(f"Not applied: {exc}")
            self._show_calibration()
            return
        self.session.set_calibration(cal)
        self.message.setText(f"Servo {row + 1}: {field} = {value:g}")

    def _on_jog(self, tenths: int) -> None:
        import numpy as np

        angle = tenths / 10.0
        self.jog_label.setText(f"{angle:+.1f}°")
        offsets = np.zeros(6)
        offsets[self.jog_servo.value() - 1] = angle
        self.session.move_servos(offsets)

    def _on_level(self) -> None:
        self.jog_slider.blockSignals(True)
        self.jog_slider.setValue(0)
        self.jog_slider.blockSignals(False)
        self.jog_label.setText("+0.0°")
        if self.session.level_platform():
            self.message.setText("Platform levelled")

    def _on_refresh(self) -> None:
        if on_screen(self):
            self.link_label.setText(self.session.board_status())

    def shutdown(self) -> None:
        self._timer.stop()
        self._camera_timer.stop()
        if self._camera_search is not None:  # a camera open cannot be cut short: wait briefly
            self._camera_search[0].join(timeout=2.0)
            self._camera_search = None
