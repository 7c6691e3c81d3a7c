"""The GUI's session: a thin Qt bridge over the Qt-free :class:`~stewart_gui.core.station.Station`.

The station (and its loop, on its own thread) emits plain-Python (psygnal) events; this object
re-emits them as Qt signals, which Qt queues onto the GUI thread, so no widget is ever touched
from the loop's thread. Everything else is the station's: the session forwards its attributes
and methods (:data:`FORWARDED`) and holds nothing of its own.
"""

from __future__ import annotations

from pathlib import Path

from PySide6.QtCore import QObject, Qt, QThread, Signal

from stewart_gui.core.station import TELEMETRY_S, Station
from stewart_gui.settings import Settings

__all__ = ["FORWARDED", "TELEMETRY_S", "Session"]

#: The station's attributes and methods the widgets use through the session.
FORWARDED = (
    "settings",
    "config_dir",
    "state",
    "reason",
    "available",
    "running",
    "loop",
    "rig",
    "simulator",
    "source",
    "board",
    "fallbacks",
    "preview_source",
    "last_frame",
    "last_detection",
    "sampled_bgr",
    "device_kind",
    "geometry",
    "set_geometry",
    "ruleset",
    "set_controller",
    "apply_ruleset",
    "apply_edit",
    "make_controller",
    "controller_spec",
    "set_pid_gains",
    "pipeline",
    "vision_config",
    "hsv_range",
    "set_hsv_range",
    "learn_colour",
    "set_plate_corners",
    "set_plate_size",
    "set_setpoint_px",
    "set_setpoint_mm",
    "poll_view",
    "place_ball",
    "push_ball",
    "set_sim",
    "prepare",
    "start",
    "stop",
    "estop",
    "configure_source",
    "configure_board",
    "choose_source",
    "choose_board",
    "reconnect_board",
    "disconnect_board",
    "board_status",
    "calibration",
    "set_calibration",
    "level_platform",
    "move_servos",
    "telemetry",
    "rates",
    "current_pose",
    "controller_inputs",
    "experiment_plan",
    "start_experiment",
    "job",
    "save",
    "shutdown",
)


def _forward(name: str) -> property:
    return property(
        lambda self: getattr(self.station, name),
        lambda self, value: setattr(self.station, name, value),
        doc=f"The station's ``{name}``.",
    )


class Session(QObject):
    """The station, seen from Qt.

    Parameters
    ----------
    settings : Settings
        The settings to start from (the station edits them in place).
    config_dir : Path
        Where :meth:`save` writes them.
    station : Station, optional
        An existing station to bridge (default: a new one on ``settings``).
    loop_process : bool, optional
        The new station's loop runs in its own process (default: ``settings.loop_process``,
        true unless the settings file turns it off); not written into the settings.
    """

    state_changed = Signal(str, str)  # state, reason
    message_posted = Signal(str, int)  # text, timeout in ms (0: until replaced)
    devices_changed = Signal()
    geometry_changed = Signal(object)  # PlatformGeometry
    controller_changed = Signal()
    hsv_changed = Signal(object)  # HsvRange
    ruleset_edited = Signal(object)  # the edit command applied
    ball_placed = Signal()  # the simulated ball was put somewhere by hand
    _state_elsewhere = Signal()  # the state changed on another thread (the loop's)

    def __init__(
        self,
        parent: QObject | None = None,
        *,
        settings: Settings,
        config_dir: Path,
        station: Station | None = None,
        loop_process: bool | None = None,
    ) -> None:
        super().__init__(parent)
        self.setObjectName("session")
        if loop_process is None:
            loop_process = settings.loop_process
        self.station = station or Station(
            settings, config_dir=Path(config_dir), loop_process=loop_process
        )
        st = self.station
        self._state_elsewhere.connect(self._on_state_elsewhere, Qt.ConnectionType.QueuedConnection)
        st.state_changed.connect(self._on_station_state)
        # The rest come on the GUI thread (or are queued by Qt when they do not).
        st.message.connect(lambda text, timeout_ms: self.message_posted.emit(text, timeout_ms))
        st.devices_changed.connect(lambda: self.devices_changed.emit())
        st.geometry_changed.connect(lambda geometry: self.geometry_changed.emit(geometry))
        st.controller_changed.connect(lambda: self.controller_changed.emit())
        st.hsv_changed.connect(lambda hsv: self.hsv_changed.emit(hsv))
        st.ruleset_edited.connect(lambda edit: self.ruleset_edited.emit(edit))
        st.ball_placed.connect(lambda: self.ball_placed.emit())

    def _on_station_state(self, state: str, reason: str) -> None:
        """On the GUI thread: re-emit at once. On the loop's: queue a look at the state, which
        then says what the state is when it is delivered, so a stale change queued before an
        E-STOP (emitted at once on the GUI thread) can never override it."""
        if QThread.currentThread() is self.thread():
            self.state_changed.emit(state, reason)
        else:
            self._state_elsewhere.emit()

    def _on_state_elsewhere(self) -> None:
        self.state_changed.emit(self.station.state, self.station.reason)


for _name in FORWARDED:
    setattr(Session, _name, _forward(_name))
del _name
