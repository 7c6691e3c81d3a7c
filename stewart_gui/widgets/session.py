"""The GUI's session: settings, the control loop and its devices, bridged to Qt signals.

The loop runs on its own thread and emits plain-Python (psygnal) events; this object re-emits
them as Qt signals, which Qt queues onto the GUI thread, so no widget is ever touched from the
loop's thread. Panes read the loop's newest telemetry on their own QTimers.
"""

from __future__ import annotations

import dataclasses
import traceback
from pathlib import Path

import numpy as np
from PySide6.QtCore import QObject, Qt, Signal

from stewart_gui import settings as settings_io
from stewart_gui.settings import Settings

#: Telemetry kept by the loop: the longest history the plots offer (about 10 MB at 60 Hz).
TELEMETRY_S = 600.0


class Session(QObject):
    """What the window shows and drives.

    Parameters
    ----------
    settings : Settings
        The settings to start from (the session edits them in place).
    config_dir : Path
        Where :meth:`save` writes them.
    """

    state_changed = Signal(str, str)  # state, reason
    message_posted = Signal(str, int)  # text, timeout in ms (0: until replaced)
    devices_changed = Signal()
    geometry_changed = Signal(object)  # PlatformGeometry
    controller_changed = Signal()
    hsv_changed = Signal(object)  # HsvRange
    ball_placed = Signal()  # the simulated ball was put somewhere by hand
    _loop_state = Signal(str, str)  # emitted on the loop's thread, delivered on the GUI's

    def __init__(
        self, parent: QObject | None = None, *, settings: Settings, config_dir: Path
    ) -> None:
        super().__init__(parent)
        self.setObjectName("session")
        self.settings = settings
        self.config_dir = Path(config_dir)
        self.state = "UNAVAILABLE"
        self.reason = "devices not opened yet"
        self.available = False
        self.loop = self.rig = self.source = self.board = None
        self.fallbacks: dict[str, str] = {}  # "source"/"board" -> why the simulator stands in
        self._loop_handlers: tuple = ()
        self._devices_stale = False
        self._shown_frame = None
        self._geometry = None
        self._ruleset = None
        self._ruleset_loaded = False
        self._pipeline = None
        self.preview_source = None  # a FrameSource shown while the loop is stopped
        self.last_frame = None  # the newest raw BGR frame the GUI has shown
        self.last_detection = None
        self.sampled_bgr = None  # the colour under the last click on the ball (B, G, R)
        # Always queued, also when emitted on our own thread (estop): events keep their order.
        self._loop_state.connect(self._on_loop_state, Qt.ConnectionType.QueuedConnection)

    # ---------------------------------------------------------------- models
    @property
    def geometry(self):
        """The platform's geometry: the edited one from the settings, else the shipped default."""
        if self._geometry is None:
            from stewart_gui.core.geometry import PlatformGeometry

            self._geometry = PlatformGeometry.default()
            if self.settings.geometry_toml:
                from stewart_gui.core import toml_compat as tomllib

                try:
                    self._geometry = PlatformGeometry.from_dict(
                        tomllib.loads(self.settings.geometry_toml)
                    )
                except (ValueError, tomllib.TOMLDecodeError) as exc:
                    self.message_posted.emit(
                        f"Saved geometry not used ({exc}); using the default", 10000
                    )
        return self._geometry

    def set_geometry(self, geometry) -> None:
        """Use ``geometry`` from now on (kept in the settings)."""
        self._geometry = geometry
        self.settings.geometry_toml = geometry.to_toml()
        self._devices_stale = True  # the loop and simulator take it at the next start
        self.geometry_changed.emit(geometry)

    @property
    def ruleset(self):
        """The fuzzy rule set in use (None for PID): the edited one if any, else the preset's."""
        if not self._ruleset_loaded:
            self._ruleset_loaded = True
            name = self.settings.controller
            try:
                self._ruleset = load_ruleset(name, self.settings.ruleset_json)
            except (OSError, ValueError) as exc:
                self.message_posted.emit(
                    f"Controller {name!r} not loaded ({exc}); using Fuzzy PD", 10000
                )
                self.settings.controller, self.settings.ruleset_json = "fuzzy-pd", ""
                self._ruleset = load_ruleset("fuzzy-pd", "")
        return self._ruleset

    def set_controller(self, name_or_path: str, ruleset_json: str = "") -> None:
        """Use a preset, ``"pid"``, or a rule-set JSON / .fis file (``ruleset_json``: its edit).

        Raises
        ------
        ValueError, OSError
            The file cannot be read or holds an invalid rule set; nothing has changed.
        """
        ruleset = load_ruleset(name_or_path, ruleset_json)
        self._ruleset, self._ruleset_loaded = ruleset, True
        self.settings.controller = name_or_path
        self.settings.ruleset_json = ruleset_json
        self._push_controller()
        self.controller_changed.emit()

    def apply_ruleset(self, ruleset) -> None:
        """An edit in the fuzzy editor: the loop uses it from its next tick; kept in settings."""
        self._ruleset, self._ruleset_loaded = ruleset, True
        self.settings.ruleset_json = ruleset.to_json()
        self._push_controller()

    def _push_controller(self) -> None:
        """Hand the current controller to the loop (it takes it at its next tick)."""
        if self.loop is not None:
            self.loop.set_controller(self._make_controller())

    # ---------------------------------------------------------------- vision
    @property
    def pipeline(self):
        """The GUI's own vision pipeline (stage images and previews), configured from settings."""
        if self._pipeline is None:
            from stewart_gui.core.vision import VisionPipeline

            self._pipeline = VisionPipeline(self._vision_config())
        return self._pipeline

    def _vision_config(self):
        from stewart_gui.core.vision import HsvRange, VisionConfig

        s = self.settings
        ball = HsvRange()
        if s.hsv_range:
            try:
                ball = HsvRange.from_dict(s.hsv_range)
            except ValueError as exc:
                self.message_posted.emit(f"Saved ball colour not used ({exc})", 10000)
        corners = None
        if s.plate_corners_px and len(s.plate_corners_px) == 4:
            corners = tuple(tuple(map(float, p)) for p in s.plate_corners_px)
        extra = {}
        if self.rig is not None and self.source is self.rig:
            # The simulator knows its camera and ball: the pipeline corrects the parallax.
            extra = {
                "camera_focal_px": self.rig.camera.focal_px,
                "ball_diameter_mm": 2 * self.rig.plant.config.ball.radius_mm,
            }
        return VisionConfig(
            ball=ball,
            plate_width_mm=s.plate_size_mm,
            plate_height_mm=s.plate_size_mm,
            plate_corners_px=corners,
            **extra,
        )

    @property
    def hsv_range(self):
        return self.pipeline.config.ball

    def set_hsv_range(self, hsv_range) -> None:
        """Track the ball by this colour range from now on (the GUI's pipeline and the loop's)."""
        self.settings.hsv_range = hsv_range.to_dict()
        self.pipeline.config.ball = hsv_range
        self.pipeline.reset()
        self._push_vision()
        self.hsv_changed.emit(hsv_range)

    def learn_colour(self, x_px: float, y_px: float, additive: bool = False) -> bool:
        """Learn the ball's colour from a click on the newest frame (``additive``: add to it)."""
        from stewart_gui.core.vision import hsv_range_from_click

        if self.last_frame is None:
            self.message_posted.emit("No frame yet to learn the colour from", 4000)
            return False
        try:
            learned = hsv_range_from_click(
                self.last_frame, x_px, y_px, self.hsv_range if additive else None
            )
        except ValueError as exc:
            self.message_posted.emit(f"Colour not learned: {exc}", 6000)
            return False
        x, y = int(round(x_px)), int(round(y_px))
        patch = self.last_frame[max(0, y - 2) : y + 3, max(0, x - 2) : x + 3].reshape(-1, 3)
        self.sampled_bgr = tuple(int(c) for c in np.median(patch, axis=0))
        self.set_hsv_range(learned)
        h1, s1, v1, h2, s2, v2 = learned.six()
        self.message_posted.emit(
            f"Ball colour {'widened' if additive else 'learned'}: "
            f"H {h1}-{h2}, S {s1}-{s2}, V {v1}-{v2}",
            6000,
        )
        return True

    def set_plate_corners(self, corners_px: list | None) -> None:
        """Fix the plate outline by hand (four [x, y] points), or None to detect it again."""
        self.settings.plate_corners_px = (
            None if corners_px is None else [[float(x), float(y)] for x, y in corners_px]
        )
        self.pipeline.config.plate_corners_px = (
            None if corners_px is None else tuple((float(x), float(y)) for x, y in corners_px)
        )
        self.pipeline.reset()
        self._push_vision()

    def set_plate_size(self, side_mm: float) -> None:
        """The plate's real side (a square plate): the image-to-mm mapping and the simulator's
        plate follow (the simulator at the next start)."""
        self.settings.plate_size_mm = float(side_mm)
        cfg = self.pipeline.config
        cfg.plate_width_mm = cfg.plate_height_mm = float(side_mm)
        self.pipeline.reset()
        self._push_vision()
        self._devices_stale = True

    def set_setpoint_px(self, x_px: float, y_px: float) -> bool:
        """Put the set point where the user clicked in the image (needs the plate found)."""
        from stewart_gui.core.vision.plate import apply_homography

        det = self.last_detection
        if det is None or det.homography is None:
            self.message_posted.emit("The plate is not found: cannot place the set point", 5000)
            return False
        x_mm, y_mm = apply_homography(det.homography, [(x_px, y_px)])[0]
        self.set_setpoint_mm(float(x_mm), float(y_mm))
        return True

    def place_ball(self, x_mm: float, y_mm: float) -> bool:
        """Put the simulated ball at (x, y) mm, at rest; False when the simulator is not in use."""
        if self.rig is None:
            return False
        self.rig.place_ball(x_mm, y_mm)
        self.ball_placed.emit()
        return True

    def set_setpoint_mm(self, x_mm: float, y_mm: float) -> None:
        half = self.settings.plate_size_mm / 2
        x_mm, y_mm = (min(max(v, -half), half) for v in (x_mm, y_mm))
        self.settings.setpoint_mm = [x_mm, y_mm]
        self._push_setpoint()

    def poll_view(self, *, keep_stages: bool):
        """The newest (frame, detection) to show, or None when no new frame has come.

        While the loop runs, its newest frame and detection are shown (the GUI's pipeline runs
        again on that frame only when a stage image is wanted); when stopped, frames come from
        the preview source through the GUI's own pipeline.
        """
        loop = self.loop
        if loop is not None and self.running:
            frame = loop.last_frame
            if frame is None or frame is self._shown_frame:
                return None
            self._shown_frame = frame
            detection = loop.last_detection
            if keep_stages or detection is None:
                detection = self.pipeline.process(frame.image_bgr, keep_stages=keep_stages)
            self.last_frame, self.last_detection = frame.image_bgr, detection
            return frame.image_bgr, detection
        image = self._read_preview()
        if image is None:
            return None
        detection = self.pipeline.process(image, keep_stages=keep_stages)
        self.last_frame, self.last_detection = image, detection
        return image, detection

    def _read_preview(self):
        source = self.preview_source
        if source is None:
            return None
        try:
            frame = source.read()
        except Exception as exc:  # a source failing: say so, stop previewing it, never crash
            self.message_posted.emit(f"Camera stopped: {exc}", 0)
            self.preview_source = None
            return None
        return None if frame is None else frame.image_bgr

    def _push_vision(self) -> None:
        """Give the running loop's pipeline the new colour range / outline."""
        if self.loop is not None:
            self.loop.set_vision_config(dataclasses.replace(self.pipeline.config))

    def _push_setpoint(self) -> None:
        if self.loop is not None:
            self.loop.set_setpoint(tuple(self.settings.setpoint_mm))

    # ---------------------------------------------------------------- devices
    def prepare(self) -> None:
        """Open the chosen frame source and board (the simulator when they are not there).

        Called once the window is up, so that what it says reaches the status bar.
        """
        self._build_devices()

    def _build_devices(self) -> None:
        """(Re)build the simulator, frame source, board and loop; never raises (a failure is
        a message and the UNAVAILABLE state)."""
        try:
            self._build_devices_or_raise()
        except Exception as exc:
            traceback.print_exc()
            self._close_devices()
            self._set_state("UNAVAILABLE", f"devices could not be set up: {exc}")
            self.message_posted.emit(f"Devices could not be set up: {exc}", 0)

    def _build_devices_or_raise(self) -> None:
        self._close_devices()
        s = self.settings
        self._pipeline = None
        # The user's choice stays in the settings (it is what gets saved and tried next time);
        # what stands in for a missing device, and why, is kept here.
        self.fallbacks = {}
        source = board = None
        if s.source.kind != "sim":
            try:
                source = self._open_source()
            except Exception as exc:  # no camera, bad file: the simulator stands in
                self.fallbacks["source"] = f"camera not available ({exc})"
        if s.board.kind != "sim":
            try:
                board = self._open_board()
            except Exception as exc:
                self.fallbacks["board"] = f"board not connected: {exc}"
        if source is None or board is None:
            self.rig = self._make_rig()
            source = source or self.rig
            board = board or self.rig
        self.source, self.board = source, board
        if self.source is self.rig:
            self.rig.open()
        self.preview_source = self.source
        if s.hsv_range is None and self.source is self.rig:
            self._learn_sim_colour()
        self.loop = self._make_loop()
        self.available = True
        self._set_state("IDLE", "ready")
        on_sim = [
            name for name, device in (("camera", source), ("board", board)) if device is self.rig
        ]
        text = "Simulator: " + " and ".join(on_sim) if on_sim else "Hardware ready"
        if self.fallbacks:
            text += " — " + "; ".join(self.fallbacks.values())
        self.message_posted.emit(text, 10000)
        self.devices_changed.emit()

    def _open_source(self):
        from stewart_gui.core.sources import open_source

        s = self.settings.source
        spec = str(s.camera_index) if s.kind == "camera" else s.video_path
        if not spec:
            raise ValueError("no video file chosen")
        source = open_source(spec)
        source.open()  # a camera that is not there fails here, with its reason
        return source

    def _open_board(self):
        from stewart_gui.core.boards import open_board

        b = self.settings.board
        if not b.port:
            raise ValueError(f"no port chosen for the {b.kind} board")
        board = open_board(b.kind, b.port, b.baud)
        if "://" not in b.port:  # a device: it must be there now (ptys are not listed)
            from stewart_gui.core.boards import list_serial_ports

            listed = [p.device for p in list_serial_ports()]
            if b.port not in listed and not Path(b.port).exists():
                raise ValueError(f"{b.port} is not there (ports: {', '.join(listed) or 'none'})")
        return board

    def device_kind(self, what: str) -> str:
        """The kind really in use for ``"source"`` or ``"board"``: ``"sim"`` when the simulator
        stands in for the chosen device (:attr:`fallbacks` says why)."""
        return "sim" if what in self.fallbacks else getattr(self.settings, what).kind

    def _make_rig(self):
        from stewart_gui.core.loop import WallClock
        from stewart_gui.core.sim import ball_spec
        from stewart_gui.core.sim.camera import CameraConfig
        from stewart_gui.core.sim.plant import PlantConfig
        from stewart_gui.core.sim.rig import SimConfig, SimRig
        from stewart_gui.core.sim.servos import ServoSpec

        sim = self.settings.sim
        config = SimConfig(
            plant=PlantConfig(
                ball=ball_spec(sim.ball), rim=sim.rim, plate_size_mm=self.settings.plate_size_mm
            ),
            servo=ServoSpec(speed_s_per_60deg=sim.servo_s_per_60deg),
            camera=CameraConfig(
                fps=sim.fps, latency_frames=sim.latency_frames, noise_sigma=sim.noise_sigma
            ),
            seed=sim.seed,
        )
        rig = SimRig(config, geometry=self.geometry, clock=WallClock())
        rig.connect()
        return rig

    def _learn_sim_colour(self) -> None:
        """First run on the simulator: learn the ball's colour as a user would, by a click."""
        from stewart_gui.core.experiment import calibration_click

        frame, x, y = calibration_click(self.rig)
        self.last_frame = frame
        self.learn_colour(x, y)

    def _make_loop(self):
        from stewart_gui.core.control import make_estimator
        from stewart_gui.core.loop import ControlLoop, LoopConfig, VisionSensor, WallClock

        clock = self.rig.clock if self.rig is not None else WallClock()
        fps = self.settings.sim.fps if self.source is self.rig else 60.0
        loop_pipeline = type(self.pipeline)(dataclasses.replace(self.pipeline.config))
        loop = ControlLoop(
            sensor=VisionSensor(self.source, loop_pipeline),
            board=self.board,
            controller=self._make_controller(),
            estimator=make_estimator(self.settings.estimator),
            geometry=self.geometry,
            clock=clock,
            calibration=self._saved_calibration(),
            config=LoopConfig(period_s=1.0 / fps, telemetry_s=TELEMETRY_S),
            setpoint=tuple(self.settings.setpoint_mm),
        )
        # psygnal calls these on the loop's thread; the Qt signals queue them to ours.
        self._loop_handlers = (lambda st, why: self._loop_state.emit(st, why),)
        loop.state_changed.connect(self._loop_handlers[0])
        return loop

    def _make_controller(self):
        """A fresh controller for the current choice (the edited rule set, or PID)."""
        from stewart_gui.core.control import FuzzyController, make_controller

        if self.ruleset is None:
            return make_controller("pid", **self.settings.pid_gains)
        return FuzzyController(self.ruleset)

    def set_pid_gains(self, **gains: float) -> None:
        """New PID gains (kp, ki, kd); the running loop takes them at its next tick."""
        self.settings.pid_gains = {**self.settings.pid_gains, **gains}
        if self.ruleset is None:
            self._push_controller()

    def _close_devices(self) -> None:
        loop = getattr(self, "loop", None)
        if loop is not None:
            loop.stop()
            for handler in self._loop_handlers:
                loop.state_changed.disconnect(handler)
        for device in {id(d): d for d in (self.source, self.board) if d is not None}.values():
            try:
                device.close()
            except Exception as exc:  # closing must never stop the window from closing
                print(f"stewart-gui: closing {type(device).__name__}: {exc}")
        self.loop = self.rig = self.source = self.board = self.preview_source = None
        self.available = False

    # ------------------------------------------------------------------ control
    def start(self) -> None:
        """Start the control loop (a message says why when it cannot)."""
        if self.loop is None or self._devices_stale:
            if self.running:
                return
            self._devices_stale = False
            self._build_devices()
        if self.loop is None:
            self.message_posted.emit(f"Cannot start: {self.reason}", 6000)
            return
        if self.running:
            return
        if self.loop.state.value in ("fault", "e-stop"):
            self.loop.reset()
        try:
            if not self.board.connected:
                self.board.connect()
        except Exception as exc:
            self.message_posted.emit(f"Cannot start: board not connected ({exc})", 0)
            self._set_state("FAULT", f"board not connected: {exc}")
            return
        self.preview_source = None  # the loop reads the source now
        self._shown_frame = None
        self.loop.start()

    def stop(self) -> None:
        """Stop the loop; the platform holds where it is."""
        if self.loop is not None:
            self.loop.stop()
        self.preview_source = self.source

    def estop(self) -> None:
        """Emergency stop: level the platform at once and stop the loop."""
        if self.loop is not None:
            self.loop.estop()
        elif self.board is not None:
            self.board.neutral()
        self.preview_source = self.source
        self.message_posted.emit("E-STOP: platform levelled, loop stopped. Start to resume.", 0)

    def reconnect_board(self) -> bool:
        """Connect the board again after it was lost; True when it answers."""
        if self.board is None:
            return False
        try:
            if self.board is self.rig:
                self.rig.fail_board(False)
                self.rig.connect()
            elif hasattr(self.board, "reconnect"):
                self.board.reconnect()
            else:
                self.board.connect()
        except Exception as exc:
            self.message_posted.emit(f"Board not back: {exc}", 0)
            return False
        self.message_posted.emit("Board connected; Start to resume", 6000)
        self.devices_changed.emit()
        return True

    def choose_source(self, kind: str) -> None:
        self._choose("source", kind)

    def choose_board(self, kind: str) -> None:
        self._choose("board", kind)

    def _choose(self, what: str, kind: str) -> None:
        if self.running:
            self.message_posted.emit(f"Stop the loop before changing the {what}", 5000)
            self.devices_changed.emit()  # puts the combo back
            return
        getattr(self.settings, what).kind = kind
        self._build_devices()

    def _on_loop_state(self, state: str, reason: str) -> None:
        state = state.upper()
        if state != "RUNNING":
            self.preview_source = self.source
        if state == "FAULT":
            self.message_posted.emit(
                f"FAULT: {reason}. The platform was levelled; fix it and Start again.", 0
            )
        self._set_state(state, reason)

    def _set_state(self, state: str, reason: str) -> None:
        self.state, self.reason = state, reason
        self.state_changed.emit(state, reason)

    @property
    def running(self) -> bool:
        return self.state == "RUNNING"

    # ---------------------------------------------------------------- hardware
    def configure_source(self, kind: str, *, camera_index: int = 0, video_path: str = "") -> None:
        """Choose the frame source (simulator, camera by index, video file) and open it."""
        src = self.settings.source
        src.camera_index, src.video_path = int(camera_index), str(video_path)
        self._choose("source", kind)

    def configure_board(self, kind: str, *, port: str = "", baud: int = 115200) -> None:
        """Choose the servo board (simulator, firmware, maestro, ssc32) and its port."""
        b = self.settings.board
        b.port, b.baud = str(port), int(baud)
        self._choose("board", kind)

    def disconnect_board(self) -> None:
        """Stop the loop and release the board (it can be connected again)."""
        self.stop()
        if self.board is not None and self.board is not self.rig:
            self.board.close()
        self.devices_changed.emit()

    def board_status(self) -> str:
        """One line about the board's link and its counters, for the Hardware pane."""
        if self.board is None:
            return "no board"
        try:
            status = self.board.read_status()
        except Exception as exc:  # an unplugged board must not break the pane
            return f"status unavailable: {exc}"
        if isinstance(status, dict):  # the simulator
            return f"simulator — {'connected' if status.get('connected') else 'disconnected'}"
        c = status.counters
        text = (
            f"{status.kind} on {status.port} — "
            f"{'connected' if status.connected else 'disconnected'}; sent {c.sent}, "
            f"acked {c.acknowledged}, errors {c.errors}, reconnects {c.reconnects}"
        )
        return text + (f"; last error: {status.last_error}" if status.last_error else "")

    @property
    def calibration(self):
        """The servo calibration the loop uses (angle to pulse, trims, directions, limits)."""
        if self.loop is not None:
            return self.loop.calibration
        return self._saved_calibration()

    def _saved_calibration(self):
        from stewart_gui.core.servo import ServoCalibrationSet

        if self.settings.servo_calibration:
            try:
                return ServoCalibrationSet.from_dict(self.settings.servo_calibration)
            except ValueError as exc:
                self.message_posted.emit(f"Saved servo calibration not used ({exc})", 10000)
        if self.rig is not None:
            return self.rig.calibration
        from stewart_gui.core.servo import ServoCalibrationSet

        return ServoCalibrationSet.for_geometry(self.geometry)

    def set_calibration(self, calibration) -> None:
        """Use this servo calibration from the next tick (kept in the settings)."""
        self.settings.servo_calibration = calibration.to_dict()
        if self.loop is not None:
            self.loop.calibration = calibration

    def level_platform(self) -> bool:
        """Send the level pose to the board (the loop stopped)."""
        return self.move_servos(np.zeros(6))

    def move_servos(self, offsets_deg) -> bool:
        """Put the servos at the level pose's angles plus ``offsets_deg`` (loop stopped)."""
        if self.running or self.board is None:
            self.message_posted.emit("Stop the loop to move servos by hand", 4000)
            return False
        from stewart_gui.core.geometry import Pose
        from stewart_gui.core.kinematics import inverse_kinematics

        level = inverse_kinematics(self.geometry, Pose()).servo_angles_deg
        pulses = self.calibration.angles_to_pulses(np.asarray(level) + offsets_deg).pulses_us
        try:
            if not self.board.connected:
                self.board.connect()
            self.board.write_pulses(pulses)
        except Exception as exc:
            self.message_posted.emit(f"Board: {exc}", 6000)
            return False
        return True

    # --------------------------------------------------------------- telemetry
    def telemetry(self, seconds: float | None = None) -> dict:
        """Copies of the loop's newest telemetry (field name -> array), {} without a loop."""
        if self.loop is None:
            return {}
        return self.loop.telemetry.latest(seconds)

    def rates(self) -> dict[str, float | None]:
        """Camera fps, loop rate and latency over the last second (None when unknown).

        The loop ticks once per camera frame, so the two rates are the frames it processed and
        the ticks it completed; latency is the loop's own work per tick (frame in, pulses out)
        plus the camera's latency when the simulator says what it is.
        """
        tel = self.telemetry(1.0)
        t = tel.get("t_s")
        if not self.running or t is None or len(t) < 3:
            return {"fps": None, "loop_hz": None, "latency_ms": None}
        span = float(t[-1] - t[0])
        hz = (len(t) - 1) / span if span > 0 else None
        fps = (len(np.unique(t)) - 1) / span if span > 0 else None
        latency = float(np.median(tel["work_ms"]))
        if self.source is self.rig and self.rig is not None:
            latency += 1000.0 * self.settings.sim.latency_frames / self.settings.sim.fps
        return {"fps": fps, "loop_hz": hz, "latency_ms": latency}

    def current_pose(self):
        """The plate's pose now: the simulator's actual tilt, else the last command."""
        from stewart_gui.core.geometry import Pose

        if self.rig is not None and self.board is self.rig:
            roll, pitch = self.rig.tilt_deg
            return Pose(roll=round(roll, 2), pitch=round(pitch, 2))  # a steady plate: same pose
        tel = self.telemetry(0.1)
        if not tel or not len(tel["t_s"]):
            return None
        return Pose(roll=float(tel["roll_deg"][-1]), pitch=float(tel["pitch_deg"][-1]))

    def controller_inputs(self) -> dict[str, float]:
        """What the fuzzy controller was fed at its last tick (the x axis of a per-axis rule
        set), {} when there is none yet."""
        last = getattr(self.loop.controller, "last_inputs", None) if self.loop else None
        if not last:
            return {}
        return dict(last.get("x") or last.get("xy") or {})

    # -------------------------------------------------------------- lifecycle
    def save(self) -> None:
        settings_io.save_settings(self.config_dir, self.settings)

    def shutdown(self) -> None:
        """Stop the loop and release the camera and the board (the window is closing)."""
        self._close_devices()  # stops the loop first


def load_ruleset(name_or_path: str, edited_json: str):
    """The rule set for a controller choice (None for PID), checked for errors.

    ``edited_json`` (an edit kept in the settings) wins over the preset or file it came from.
    Raises ValueError / OSError with a message naming the problem.
    """
    from stewart_gui.core.fuzzy import RuleSet
    from stewart_gui.core.fuzzy import load_ruleset as load_from_core

    if edited_json:
        ruleset = RuleSet.from_json(edited_json)
    elif name_or_path == "pid":
        return None
    else:
        ruleset = load_from_core(name_or_path)
    errors = ruleset.errors()
    if errors:
        raise ValueError(f"{name_or_path}: {errors[0].message}")
    return ruleset
