"""The main window: dockable panes, the toolbar (Start / Stop / E-stop), the status bar.

The window owns no data: the :class:`~stewart_gui.widgets.session.Session` holds the settings, the
loop and its devices; each pane is given what it shows by keyword. Panes are built by factories
that may fail (a core part missing from this build, a bad file): the dock then says why instead of
the window failing to open.
"""

from __future__ import annotations

import time
import traceback
from collections.abc import Callable

from PySide6.QtCore import QByteArray, Qt, QTimer
from PySide6.QtGui import QAction, QKeySequence
from PySide6.QtWidgets import (
    QComboBox,
    QDockWidget,
    QLabel,
    QMainWindow,
    QMenu,
    QScrollArea,
    QSizePolicy,
    QToolBar,
    QToolButton,
    QWidget,
)

from stewart_gui import settings as settings_io
from stewart_gui.core.station import board_choices, source_choices
from stewart_gui.widgets.estop import HEARTBEAT_TIMEOUT_S, EstopGuard
from stewart_gui.widgets.panes import PANE_REGISTRY
from stewart_gui.widgets.session import Session
from stewart_gui.widgets.style import ESTOP_STYLE, STATE_COLOURS

#: (objectName, title, default area) of every pane, in the order they are built (the panes'
#: registry, widgets/panes.py).
PANES: list[tuple[str, str, Qt.DockWidgetArea]] = [
    (e.name, e.label, Qt.DockWidgetArea.LeftDockWidgetArea) for e in PANE_REGISTRY
]

MESSAGES_KEPT = 50

#: Panes tabbed behind another in the default layout: built when first shown.
LAZY_PANES = tuple(e.name for e in PANE_REGISTRY if e.details.get("lazy"))
#: Screens smaller than this open the window maximised (a laptop's): every pixel is needed.
SMALL_SCREEN = (1600, 1000)


class MainWindow(QMainWindow):
    """The application's window.

    Parameters
    ----------
    session : Session
        The settings, loop and devices this window shows and drives.
    pane_factories : dict, optional
        objectName -> callable(session, parent) returning the pane's widget; the default is
        :func:`stewart_gui.widgets.panes.default_factories`.
    """

    def __init__(
        self,
        parent: QWidget | None = None,
        *,
        session: Session,
        pane_factories: dict[str, Callable] | None = None,
    ) -> None:
        super().__init__(parent)
        self.setObjectName("main_window")
        self.setWindowTitle("Stewart GUI")
        self.session = session
        self.docks: dict[str, QDockWidget] = {}
        self.panes = _Panes(self)
        self._closing = False
        self._sized = self._restored = False
        self.setDockNestingEnabled(True)
        self._build_toolbar()
        self._build_status_bar()
        # Connected before the panes are built: what they report while loading is kept too.
        session.message_posted.connect(self._on_message_posted)
        if pane_factories is None:
            from stewart_gui.widgets.panes import default_factories

            pane_factories = default_factories()
        self._build_docks(pane_factories)
        self._build_menus()
        self._fit_to_screen()
        # Esc in any dialog or popup, the E-STOP button under a popup, modal windows, heartbeat.
        self.estop_guard = EstopGuard(
            self,
            estop=self.session.estop,
            is_running=lambda: self.session.running,
            button=lambda: self.findChild(QWidget, "button_estop"),
            heartbeat=self._on_heartbeat,
        )
        self.welcome = None
        if not session.settings.welcome_dismissed:
            self._build_welcome()

        session.state_changed.connect(self._on_state_changed)
        self._on_state_changed(session.state, session.reason)
        # The status bar's figures come from the loop's telemetry, pulled at a modest rate.
        self._status_timer = QTimer(self)
        self._status_timer.setObjectName("status_timer")
        self._status_timer.timeout.connect(self._on_status_tick)
        self._status_timer.start(250)

    # ----------------------------------------------------------------- building
    def _build_toolbar(self) -> None:
        bar = QToolBar("Run", self)
        bar.setObjectName("toolbar_run")
        bar.setMovable(False)
        bar.setToolButtonStyle(Qt.ToolButtonStyle.ToolButtonTextBesideIcon)
        self.addToolBar(Qt.ToolBarArea.TopToolBarArea, bar)
        style = self.style()
        self.action_start = QAction(
            style.standardIcon(style.StandardPixmap.SP_MediaPlay), "Start", self
        )
        self.action_start.setObjectName("action_start")
        self.action_start.setShortcut(QKeySequence("F5"))
        self.action_start.setToolTip("Start the control loop (F5)")
        self.action_start.triggered.connect(self.session.start)
        self.action_stop = QAction(
            style.standardIcon(style.StandardPixmap.SP_MediaStop), "Stop", self
        )
        self.action_stop.setObjectName("action_stop")
        self.action_stop.setShortcut(QKeySequence("Shift+F5"))
        self.action_stop.setToolTip("Stop the loop and hold the platform (Shift+F5)")
        self.action_stop.triggered.connect(self.session.stop)
        bar.addAction(self.action_start)
        bar.addAction(self.action_stop)
        bar.widgetForAction(self.action_start).setObjectName("button_start")
        bar.widgetForAction(self.action_stop).setObjectName("button_stop")
        bar.addSeparator()

        self.action_estop = QAction("E-STOP", self)
        self.action_estop.setObjectName("action_estop")
        self.action_estop.setShortcut(QKeySequence(Qt.Key.Key_Escape))
        # Esc must work whichever pane has the focus.
        self.action_estop.setShortcutContext(Qt.ShortcutContext.ApplicationShortcut)
        self.action_estop.setToolTip("Emergency stop: level the platform and stop the loop (Esc)")
        # Through the E-STOP guard (one path for every E-STOP gesture), made below.
        self.action_estop.triggered.connect(lambda: self.estop_guard.trigger("E-STOP button"))
        bar.addAction(self.action_estop)
        estop_button = bar.widgetForAction(self.action_estop)
        estop_button.setObjectName("button_estop")
        estop_button.setStyleSheet(ESTOP_STYLE)
        bar.addSeparator()

        bar.addWidget(QLabel(" Source "))
        self.source_combo = QComboBox(self)
        self.source_combo.setObjectName("combo_source")
        for key, label in source_choices():
            self.source_combo.addItem(label, key)
        bar.addWidget(self.source_combo)
        bar.addWidget(QLabel("  Board "))
        self.board_combo = QComboBox(self)
        self.board_combo.setObjectName("combo_board")
        for key, label in board_choices():
            self.board_combo.addItem(label, key)
        bar.addWidget(self.board_combo)
        self._sync_device_combos()
        self.source_combo.activated.connect(self._on_source_chosen)
        self.board_combo.activated.connect(self._on_board_chosen)
        self.session.devices_changed.connect(self._sync_device_combos)

        spacer = QWidget(self)
        spacer.setSizePolicy(QSizePolicy.Policy.Expanding, QSizePolicy.Policy.Preferred)
        bar.addWidget(spacer)
        self.state_label = QLabel(self)
        self.state_label.setObjectName("label_state")
        self.state_label.setMinimumWidth(160)
        self.state_label.setAlignment(Qt.AlignmentFlag.AlignCenter)
        bar.addWidget(self.state_label)
        self.reason_label = QLabel(self)
        self.reason_label.setObjectName("label_reason")
        self.reason_label.setMaximumWidth(420)
        bar.addWidget(self.reason_label)

    def _build_status_bar(self) -> None:
        status = self.statusBar()
        status.setObjectName("status_bar")
        self.fps_label = QLabel("camera — fps", self)
        self.fps_label.setObjectName("label_fps")
        self.rate_label = QLabel("loop — Hz", self)
        self.rate_label.setObjectName("label_rate")
        self.latency_label = QLabel("latency — ms", self)
        self.latency_label.setObjectName("label_latency")
        for label in (self.fps_label, self.rate_label, self.latency_label):
            label.setMinimumWidth(110)
            status.addPermanentWidget(label)
        # Every message stays reachable here (the status bar shows only the newest).
        self.messages: list[str] = []
        self.messages_button = QToolButton(self)
        self.messages_button.setObjectName("button_messages")
        self.messages_button.setText("Messages")
        self.messages_button.setPopupMode(QToolButton.ToolButtonPopupMode.InstantPopup)
        self.messages_button.setMenu(QMenu(self.messages_button))
        status.addPermanentWidget(self.messages_button)

    def _build_docks(self, factories: dict[str, Callable]) -> None:
        self._factories = factories
        for name, title, area in PANES:
            dock = QDockWidget(title, self)
            dock.setObjectName(name)
            dock.setFeatures(
                QDockWidget.DockWidgetFeature.DockWidgetMovable
                | QDockWidget.DockWidgetFeature.DockWidgetFloatable
                | QDockWidget.DockWidgetFeature.DockWidgetClosable
            )
            # In a scroll area, so a tall pane never forces the window taller than the screen.
            scroll = QScrollArea(dock)
            scroll.setObjectName(f"scroll_{name}")
            scroll.setWidgetResizable(True)
            scroll.setFrameShape(QScrollArea.Shape.NoFrame)
            dock.setWidget(scroll)
            self.docks[name] = dock
            self.addDockWidget(area, dock)
            if name in LAZY_PANES:
                # Behind a tab at first: built when first shown (or asked for), not at launch.
                dock.visibilityChanged.connect(lambda shown, n=name: self._on_dock_shown(n, shown))
            else:
                self.panes.build(name)
        self._arrange_default()

    def _arrange_default(self) -> None:
        """The default layout, for a laptop's screen as much as a big one: on the left the camera
        and its colour mask side by side (the mask can be watched while clicking the ball) above
        the platform's panes (tabbed); on the right the controller above the plots."""
        d = self.docks
        self.splitDockWidget(d["dock_camera"], d["dock_controller"], Qt.Orientation.Horizontal)
        self.splitDockWidget(d["dock_camera"], d["dock_platform"], Qt.Orientation.Vertical)
        self.splitDockWidget(d["dock_camera"], d["dock_hsv"], Qt.Orientation.Horizontal)
        self.splitDockWidget(d["dock_controller"], d["dock_plots"], Qt.Orientation.Vertical)
        self.tabifyDockWidget(d["dock_platform"], d["dock_hardware"])
        self.tabifyDockWidget(d["dock_hardware"], d["dock_simulator"])
        d["dock_platform"].raise_()
        self._size_docks()

    def _size_docks(self) -> None:
        """Share the window between the docks in proportion to its size."""
        d = self.docks
        w, h = max(self.width(), 800), max(self.height(), 500)
        left = int(w * 0.48)
        self.resizeDocks(
            [d["dock_camera"], d["dock_controller"]],
            [left // 2, w - left],
            Qt.Orientation.Horizontal,
        )
        self.resizeDocks([d["dock_hsv"]], [left - left // 2], Qt.Orientation.Horizontal)
        self.resizeDocks(
            [d["dock_camera"], d["dock_platform"]],
            [int(h * 0.5), int(h * 0.5)],
            Qt.Orientation.Vertical,
        )
        self.resizeDocks(
            [d["dock_controller"], d["dock_plots"]],
            [int(h * 0.56), int(h * 0.44)],
            Qt.Orientation.Vertical,
        )

    def _on_dock_shown(self, name: str, shown: bool) -> None:
        if shown and name not in self.panes:
            # After the window is on screen (a pane shown at launch must not delay it).
            QTimer.singleShot(0, lambda: self.panes.build(name))

    def _build_pane(self, name: str) -> QWidget:
        title = {n: t for n, t, _a in PANES}[name]
        dock = self.docks[name]
        factory = self._factories.get(name)
        try:
            widget = factory(self.session, dock) if factory else _missing(dock, title)
        except Exception as exc:  # a pane that cannot be built must not stop the window
            traceback.print_exc()
            widget = _missing(dock, f"{title}: could not be built ({exc})")
        dock.widget().setWidget(widget)
        return widget

    def _build_menus(self) -> None:
        menu = self.menuBar()
        file_menu = menu.addMenu("&File")
        save = file_menu.addAction("Save settings")
        save.setObjectName("action_save_settings")
        save.setShortcut(QKeySequence.StandardKey.Save)
        save.triggered.connect(self.save_all)
        file_menu.addSeparator()
        quit_action = file_menu.addAction("Quit")
        quit_action.setShortcut(QKeySequence.StandardKey.Quit)
        quit_action.triggered.connect(self.close)
        view = menu.addMenu("&View")
        for name, _title, _area in PANES:
            view.addAction(self.docks[name].toggleViewAction())
        view.addSeparator()
        reset = view.addAction("Reset layout")
        reset.setObjectName("action_reset_layout")
        reset.triggered.connect(self._on_reset_layout)
        self._default_state = self.saveState()

    def _build_welcome(self) -> None:
        """The first-run card: what to do first, over the window (not a dialog)."""
        from stewart_gui.widgets.welcome import WelcomeCard

        self.welcome = WelcomeCard(self)
        self.welcome.corner_asked.connect(self._on_welcome_corner)
        self.welcome.start_asked.connect(self._on_welcome_start)
        self.welcome.dismissed.connect(self._on_welcome_dismissed)
        self.welcome.show()
        self._place_welcome()

    def _place_welcome(self) -> None:
        if self.welcome is not None:
            bar = self.statusBar()
            area = self.rect().adjusted(0, 0, 0, -bar.height() if bar.isVisible() else 0)
            self.welcome.place(area)

    def _on_welcome_corner(self) -> None:
        from stewart_gui.core.experiment import corner_starts

        x, y = corner_starts(self.session.settings.plate_size_mm)[0]
        if not self.session.place_ball(x, y):
            self.statusBar().showMessage(
                "The simulator is not in use: put the real ball on the plate by hand", 6000
            )

    def _on_welcome_start(self) -> None:
        """Start, as the toolbar's Start does; the card has been followed: gone for this launch."""
        self.action_start.trigger()
        self._on_welcome_dismissed(False)

    def _on_welcome_dismissed(self, forever: bool) -> None:
        if forever:
            self.session.settings.welcome_dismissed = True
            try:
                self.session.save()
            except OSError as exc:  # kept in memory; saved again on close
                self.statusBar().showMessage(f"Settings not saved: {exc}", 6000)
        self.welcome.hide()
        self.welcome.deleteLater()
        self.welcome = None

    def _fit_to_screen(self) -> None:
        """A first size: 1500 x 950, or maximised on a smaller screen (a laptop's); a restored
        layout replaces it."""
        screen = self.screen().availableGeometry() if self.screen() else None
        width, height = 1500, 950
        if screen is not None:
            width = min(width, screen.width())
            height = min(height, screen.height())
        self.resize(width, height)
        if screen is not None and (
            screen.width() < SMALL_SCREEN[0] or screen.height() < SMALL_SCREEN[1]
        ):
            self.setWindowState(Qt.WindowState.WindowMaximized)

    def resizeEvent(self, event) -> None:
        super().resizeEvent(event)
        self._place_welcome()
        if self.welcome is not None:
            QTimer.singleShot(0, self._place_welcome)  # once the status bar has its height
        if not self._sized and self.isVisible():
            # The first size the window really gets (maximised, restored): share it out.
            self._sized = True
            if not self._restored:
                self._size_docks()

    # ------------------------------------------------------------------ layout
    def restore_layout(self) -> bool:
        """Put docks and window where the last session left them; False if nothing was saved."""
        saved, problem = settings_io.load_layout_checked(self.session.config_dir)
        if problem:
            self.session.message_posted.emit(problem, 15000)
        if saved is None:
            return False
        geometry, state = saved
        ok_geometry = self.restoreGeometry(QByteArray(geometry))
        ok_state = self.restoreState(QByteArray(state))
        self._restored = bool(ok_geometry and ok_state)
        return self._restored

    def save_all(self) -> None:
        """Write the settings and the window layout (both atomically)."""
        self.session.save()
        settings_io.save_layout(
            self.session.config_dir,
            bytes(self.saveGeometry().data()),
            bytes(self.saveState().data()),
        )
        self.statusBar().showMessage(f"Settings saved to {self.session.config_dir}", 4000)

    def _on_reset_layout(self) -> None:
        self.restoreState(self._default_state)
        for dock in self.docks.values():
            dock.show()
        self.docks["dock_platform"].raise_()
        self._size_docks()

    # ------------------------------------------------------------------- slots
    def _sync_device_combos(self) -> None:
        for what, combo in (("source", self.source_combo), ("board", self.board_combo)):
            # What is in use: the simulator when the chosen device is missing (tooltip: why).
            index = combo.findData(self.session.device_kind(what))
            combo.setToolTip(self.session.fallbacks.get(what, ""))
            if index >= 0 and index != combo.currentIndex():
                combo.blockSignals(True)
                combo.setCurrentIndex(index)
                combo.blockSignals(False)

    def _on_source_chosen(self, index: int) -> None:
        self.session.choose_source(self.source_combo.itemData(index))

    def _on_board_chosen(self, index: int) -> None:
        self.session.choose_board(self.board_combo.itemData(index))

    def _on_state_changed(self, state: str, reason: str) -> None:
        colour = STATE_COLOURS.get(state, "#666")
        self.state_label.setText(state)
        self.state_label.setToolTip(reason)
        self.state_label.setStyleSheet(
            f"QLabel {{ background: {colour}; color: white; font-weight: bold; "
            f"border-radius: 4px; padding: 3px 10px; }}"
        )
        self.reason_label.setText(f"  {reason}" if state in ("FAULT", "E-STOP") else "")
        self.reason_label.setStyleSheet(f"color: {colour}; font-weight: bold;")
        running = state == "RUNNING"
        loop = self.session.loop
        if running and loop is not None:  # on hardware, a frozen GUI must not leave it alone
            on_hardware = self.session.board is not self.session.simulator
            loop.watch_heartbeat(HEARTBEAT_TIMEOUT_S if on_hardware else None)
        self.action_start.setEnabled(self.session.available and not running)
        if self.welcome is not None:  # its Start is the toolbar's (greyed while the loop's
            self.welcome.start_button.setEnabled(self.action_start.isEnabled())  # process starts)
        self.action_stop.setEnabled(running)
        if reason and state in ("FAULT", "E-STOP"):
            self.statusBar().showMessage(f"{state}: {reason}")
        elif running and self.statusBar().currentMessage().startswith(("FAULT", "E-STOP")):
            self.statusBar().clearMessage()  # it runs again (the loop's process says so next)

    def _on_message_posted(self, text: str, timeout_ms: int) -> None:
        self.statusBar().showMessage(text, timeout_ms)
        stamp = time.strftime("%H:%M:%S")
        self.messages.append(f"{stamp}  {text}")
        del self.messages[:-MESSAGES_KEPT]
        menu = self.messages_button.menu()
        menu.clear()
        for line in reversed(self.messages):
            menu.addAction(line)
        self.messages_button.setText(f"Messages ({len(self.messages)})")

    def _on_heartbeat(self) -> None:
        if self.session.loop is not None:
            self.session.loop.heartbeat()

    def _on_status_tick(self) -> None:
        rates = self.session.rates()
        fps = rates.get("fps")
        if fps is None and not self.session.running and "dock_camera" in self.panes:
            # The loop is stopped but the preview is live: say how fast it is drawn.
            preview = self.panes["dock_camera"].preview_fps()
            self.fps_label.setText(_fmt("preview", preview, "fps"))
        else:
            self.fps_label.setText(_fmt("camera", fps, "fps"))
        self.rate_label.setText(_fmt("loop", rates.get("loop_hz"), "Hz"))
        self.latency_label.setText(_fmt("latency", rates.get("latency_ms"), "ms"))

    # --------------------------------------------------------------- shutdown
    def closeEvent(self, event) -> None:  # noqa: N802 (Qt's name)
        if not self._closing:
            self._closing = True
            self._status_timer.stop()
            self.estop_guard.remove()
            try:
                self.save_all()
            except OSError as exc:  # a read-only folder must not keep the window open
                print(f"stewart-gui: settings not saved: {exc}")
            for pane in self.panes.values():
                shutdown = getattr(pane, "shutdown", None)
                if shutdown:
                    shutdown()
            self.session.shutdown()
        super().closeEvent(event)


class _Panes(dict):
    """objectName -> pane widget; a pane not built yet is built on first access."""

    def __init__(self, window: MainWindow) -> None:
        super().__init__()
        self._window = window

    def __missing__(self, name: str) -> QWidget:
        widget = self[name] = self._window._build_pane(name)
        return widget

    def build(self, name: str) -> QWidget:
        """The pane, built now if it was not yet."""
        return self[name]


def _fmt(label: str, value: float | None, unit: str) -> str:
    return f"{label} — {unit}" if value is None else f"{label} {value:5.1f} {unit}"


def _missing(parent: QWidget, text: str) -> QWidget:
    label = QLabel(text, parent)
    label.setObjectName("pane_unavailable")
    label.setWordWrap(True)
    label.setAlignment(Qt.AlignmentFlag.AlignCenter)
    label.setStyleSheet("color: #888; padding: 20px;")
    return label
