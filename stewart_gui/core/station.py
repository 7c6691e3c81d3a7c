"""The station: one Qt-free object that owns the rig, the vision, the controller and the loop.

Everything the application does that is not drawing lives here, so the GUI, the CLI and the tests
drive the same object. It emits plain-Python (psygnal) events; the GUI's
:class:`~stewart_gui.widgets.session.Session` re-emits them as Qt signals. Events about the loop's
state come on the loop's thread; every other event comes on the caller's thread.

What stands in for a missing device (the simulator), and why, is in :attr:`Station.fallbacks`; the
user's choice stays in the settings, so it is what is saved and tried next time. The simulator
survives a device change (a failed connect keeps the ball where it was); it is rebuilt only when
the geometry or the plate changes.
"""

from __future__ import annotations

import dataclasses
import sys
import traceback
from pathlib import Path
from typing import Any

import numpy as np
from psygnal import Signal

from stewart_gui.core.geometry import PlatformGeometry, Pose
from stewart_gui.core.rig import HardwareRig, Rig, SimulatedRig, build_loop, make_simulator
from stewart_gui.core.rig import sim_config as make_sim_config

#: Telemetry kept by the live loop: the longest history the plots offer (about 10 MB at 60 Hz).
TELEMETRY_S = 600.0
#: How soon another thread (the GUI's) hands the interpreter lock to the live loop once its
#: tick is due: CPython's default is 5 ms, a third of a 60 Hz frame. Measured by
#: ``stewart-gui bench station``.
SWITCH_INTERVAL_S = 0.001
#: How long a device change the user asked for waits for the loop's process to open the devices
#: (a spawn under load, a serial board's handshake).
DEVICES_TIMEOUT_S = 30.0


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


def source_choices() -> list[tuple[str, str]]:
    """(name, label) of each frame source kind (``core.registry.SOURCES``)."""
    from stewart_gui.core.registry import SOURCES

    return SOURCES.choices()


def board_choices() -> list[tuple[str, str]]:
    """(name, label) of each board kind (``core.registry.BOARDS``, filled by the drivers)."""
    from stewart_gui.core.boards import BOARDS

    return BOARDS.choices()


def controller_choices() -> list[tuple[str, str]]:
    """(name, label) of each shipped controller: the presets and "pid"."""
    from stewart_gui.core.registry import controller_choices as choices

    return choices()


def ball_choices() -> list[str]:
    """The simulated balls, by name."""
    from stewart_gui.core.registry import ball_choices as choices

    return choices()


def serial_ports():
    """The serial ports there now (``PortInfo``: ``device``, ``description``, likely board)."""
    from stewart_gui.core.boards import list_serial_ports

    return list_serial_ports()


def cameras(max_index: int = 8):
    """The cameras that open now (``core.sources.enumerate_cameras``)."""
    from stewart_gui.core.sources import enumerate_cameras

    return enumerate_cameras(max_index)


class Station:
    """The application's model: settings, devices, vision, controller and loop.

    Parameters
    ----------
    settings : Settings
        The settings to start from (the station edits them in place).
    config_dir : Path, optional
        Where :meth:`save` writes them.

    Events (psygnal)
    ----------------
    state_changed(state, reason)
        "UNAVAILABLE", "IDLE", "RUNNING", "FAULT", "E-STOP" (on the loop's thread for loop changes).
    message(text, timeout_ms)
        Something to tell the user (0: until replaced).
    devices_changed(), controller_changed(), geometry_changed(geometry), hsv_changed(range),
    ruleset_edited(edit), ball_placed()
    """

    state_changed = Signal(str, str)
    message = Signal(str, int)
    devices_changed = Signal()
    controller_changed = Signal()
    geometry_changed = Signal(object)
    hsv_changed = Signal(object)
    ruleset_edited = Signal(object)
    ball_placed = Signal()

    def __init__(
        self, settings, *, config_dir: Path | None = None, loop_process: bool = False
    ) -> None:
        self.settings = settings
        #: The loop (and the rig it drives) runs in its own process (``core.loop_host``). Off by
        #: default (the CLI, experiments, tests: nothing else competes for the interpreter); the
        #: window's session turns it on as ``settings.loop_process`` says.
        self.loop_process = bool(loop_process)
        self._host: Any = None  # the loop's process (a LoopHost) when loop_process
        self.config_dir = None if config_dir is None else Path(config_dir)
        self.state = "UNAVAILABLE"
        self.reason = "devices not opened yet"
        self.available = False
        self.loop: Any = None
        self.rig: Rig | None = None
        self.fallbacks: dict[str, str] = {}  # "source"/"board" -> why the simulator stands in
        self.preview_source: Any = None  # a FrameSource shown while the loop is stopped
        self.last_frame: np.ndarray | None = None  # the newest raw BGR frame shown
        self.last_detection: Any = None
        self.sampled_bgr: tuple[int, int, int] | None = None  # the colour under the last click
        self._simulator: Any = None  # kept across device changes (see the module's notes)
        self._devices_stale = False
        self._shown_frame: Any = None
        self._geometry: PlatformGeometry | None = None
        self._ruleset: Any = None
        self._ruleset_loaded = False
        self._pipeline: Any = None
        self.job: Any = None  # the experiment running in its own process, if any

    def _say(self, text: str, timeout_ms: int = 6000) -> None:
        self.message.emit(text, timeout_ms)

    # ---------------------------------------------------------------- devices in use
    @property
    def simulator(self):
        """The simulator when it is part of the rig (it takes ball placing and pushing)."""
        return None if self.rig is None else self.rig.simulator

    @property
    def source(self):
        return None if self.rig is None else self.rig.source

    @property
    def board(self):
        return None if self.rig is None else self.rig.board

    def device_kind(self, what: str) -> str:
        """The kind really in use for ``"source"`` or ``"board"``: ``"sim"`` when the simulator
        stands in for the chosen device (:attr:`fallbacks` says why)."""
        return "sim" if what in self.fallbacks else getattr(self.settings, what).kind

    # ---------------------------------------------------------------- models
    @property
    def geometry(self) -> PlatformGeometry:
        """The platform's geometry: the edited one from the settings, else the shipped default."""
        if self._geometry is None:
            self._geometry = PlatformGeometry.default()
            if self.settings.geometry_toml:
                from stewart_gui.core import toml_compat as tomllib

                try:
                    self._geometry = PlatformGeometry.from_dict(
                        tomllib.loads(self.settings.geometry_toml)
                    )
                except (ValueError, tomllib.TOMLDecodeError) as exc:
                    self._say(f"Saved geometry not used ({exc}); using the default", 10000)
        return self._geometry

    def set_geometry(self, geometry: PlatformGeometry) -> None:
        """Use ``geometry`` from now on (kept in the settings; the loop takes it at next start)."""
        self._geometry = geometry
        self.settings.geometry_toml = geometry.to_toml()
        self._devices_stale = True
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
                self._say(f"Controller {name!r} not loaded ({exc}); using Fuzzy PD", 10000)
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
        """Use this (edited) rule set: the loop uses it from its next tick; kept in settings."""
        self._ruleset, self._ruleset_loaded = ruleset, True
        self.settings.ruleset_json = ruleset.to_json()
        self._push_controller()

    def apply_edit(self, edit) -> None:
        """Apply a rule-set edit command (``edit.apply(ruleset)``), compile once, swap it in.

        The edit is all or nothing: when it refuses (``EditRefused``, a ValueError) or the result
        does not compile, the rule set and the loop's controller are as they were, and the
        exception is raised for the caller to show.
        """
        ruleset = self.ruleset
        if ruleset is None:
            raise ValueError("the PID controller has no rule set to edit")
        from stewart_gui.core.control import FuzzyController

        result = edit.apply(ruleset)  # in place (the editor shows this very object)
        edited = result if result is not None and hasattr(result, "to_json") else ruleset
        try:
            controller = FuzzyController(edited)  # the one compile of this edit
        except ValueError:
            if edited is ruleset:  # undo it in place, so the rule set is as it was
                edit.inverse().apply(ruleset)
            raise
        self._ruleset = edited
        self.settings.ruleset_json = edited.to_json()
        self._push_controller(controller)
        self.ruleset_edited.emit(edit)

    def make_controller(self):
        """A fresh controller for the current choice (the edited rule set, or PID)."""
        from stewart_gui.core.control import FuzzyController, make_controller

        if self.ruleset is None:
            return make_controller("pid", **self.settings.pid_gains)
        return self._compensated(FuzzyController(self.ruleset))

    def _compensated(self, controller):
        """tuned-pd (issue 14) comes with its latency compensation, told this rig's facts."""
        from stewart_gui.core.control import tell_rig, with_compensation
        from stewart_gui.core.rig import controller_facts

        controller = with_compensation(controller, self.settings.controller)
        if self.rig is not None:  # the one call the experiments make too
            tell_rig(controller, controller_facts(self.rig))
        return controller

    def controller_spec(self) -> dict:
        """The current controller as plain data (for another process): ``{"kind": "pid",
        "gains": {...}}`` or ``{"kind": "fuzzy", "ruleset_json": "..."}``."""
        if self.ruleset is None:
            return {"kind": "pid", "gains": dict(self.settings.pid_gains)}
        # "name": where the rule set came from, so tuned-pd keeps its compensation (issue 14)
        return {
            "kind": "fuzzy",
            "ruleset_json": self.ruleset.to_json(),
            "name": str(self.settings.controller),
        }

    def set_pid_gains(self, **gains: float) -> None:
        """New PID gains (kp, ki, kd); the running loop takes them at its next tick."""
        self.settings.pid_gains = {**self.settings.pid_gains, **gains}
        if self.ruleset is None:
            self._push_controller()

    def _push_controller(self, fuzzy=None) -> None:
        """The loop takes the current choice (``fuzzy``: its compiled controller, when made)."""
        if self._host is not None:  # the loop's process builds it from the same settings
            s = self.settings
            self._host.send(
                "controller",
                name=s.controller,
                ruleset_json=s.ruleset_json,
                pid_gains=dict(s.pid_gains),
            )
        elif self.loop is not None:
            controller = self._compensated(fuzzy) if fuzzy is not None else self.make_controller()
            self.loop.set_controller(controller)

    # ---------------------------------------------------------------- vision
    @property
    def pipeline(self):
        """The GUI's own vision pipeline (stage images and previews), configured from settings."""
        if self._pipeline is None:
            from stewart_gui.core.vision import VisionPipeline

            self._pipeline = VisionPipeline(self._vision_config_from_settings())
        return self._pipeline

    @property
    def vision_config(self):
        """The vision settings in use (the GUI's pipeline's; the loop gets a copy)."""
        return self.pipeline.config

    def _vision_config_from_settings(self):
        from stewart_gui.core.vision import HsvRange, VisionConfig

        s = self.settings
        ball = HsvRange()
        if s.hsv_range:
            try:
                ball = HsvRange.from_dict(s.hsv_range)
            except ValueError as exc:
                self._say(f"Saved ball colour not used ({exc})", 10000)
        corners = None
        if s.plate_corners_px and len(s.plate_corners_px) == 4:
            corners = tuple(tuple(map(float, p)) for p in s.plate_corners_px)
        # The rig may know its camera and ball (the simulator does): parallax is corrected.
        hints = self.rig.vision_hints() if self.rig is not None else {}
        cam = s.camera
        return VisionConfig(
            ball=ball,
            plate_width_mm=s.plate_size_mm,
            plate_height_mm=s.plate_size_mm,
            plate_corners_px=corners,
            plate_shape=cam.plate_shape,
            markers=cam.markers,
            marker_mm=cam.marker_mm,
            marker_inset_mm=cam.marker_inset_mm,
            camera_rotation_deg=cam.rotation_deg,
            camera_mirrored=cam.mirrored,
            lens=self._saved_lens(),
            **hints,
        )

    # ---------------------------------------------------------------- vision calibration
    def camera_name(self) -> str:
        """The name lens files are kept under: the camera in use (or the simulator)."""
        src = self.settings.source
        return f"camera-{src.camera_index}" if src.kind == "camera" else src.kind

    def lens_file(self):
        """Where the lens model of the camera in use is saved (None without a settings folder)."""
        from stewart_gui.core.vision.lens import lens_path

        return None if self.config_dir is None else lens_path(self.config_dir, self.camera_name())

    def _saved_lens(self):
        from stewart_gui.core.vision.lens import LensModel

        path = self.lens_file()
        if path is None or not path.is_file():
            return None
        try:
            return LensModel.load(path)
        except ValueError as exc:
            self._say(f"Lens file not used ({exc})", 10000)
            return None

    def _vision_changed(self, **fields_) -> None:
        for name, value in fields_.items():
            setattr(self.pipeline.config, name, value)
        self.use_vision_config(self.pipeline.config)

    def use_vision_config(self, config) -> None:
        """The GUI's pipeline and the loop's take this ``VisionConfig`` (the loop's process gets
        the GUI's this way)."""
        self.pipeline.set_config(config)
        self._push_vision()

    def set_lens(self, lens) -> None:
        """Use this lens model (a :class:`LensModel`, or None for none) and save it for the
        camera in use."""
        path = self.lens_file()
        if path is not None:
            if lens is None:
                path.unlink(missing_ok=True)
            else:
                lens.save(path)
        self._vision_changed(lens=lens)

    def set_camera_orientation(self, rotation_deg: int, mirrored: bool) -> None:
        """How the camera is turned/mirrored relative to the platform (see the axis check)."""
        from stewart_gui.core.vision.pipeline import ROTATIONS_DEG

        if rotation_deg not in ROTATIONS_DEG:
            raise ValueError(f"camera rotation must be one of {ROTATIONS_DEG}")
        cam = self.settings.camera
        cam.rotation_deg, cam.mirrored = int(rotation_deg), bool(mirrored)
        self._vision_changed(camera_rotation_deg=cam.rotation_deg, camera_mirrored=cam.mirrored)

    def set_plate_shape(self, shape: str) -> None:
        """The plate is "rectangle" (square) or "round"."""
        from stewart_gui.core.vision.pipeline import PLATE_SHAPES

        if shape not in PLATE_SHAPES:
            raise ValueError(f"plate shape must be one of {PLATE_SHAPES}")
        self.settings.camera.plate_shape = shape
        self._vision_changed(plate_shape=shape)

    def set_marker_mode(self, on: bool, marker_mm: float | None = None) -> None:
        """Find the plate from corner markers (or from its outline)."""
        cam = self.settings.camera
        if marker_mm is not None:
            cam.marker_mm = float(marker_mm)
        cam.markers = bool(on)
        self._vision_changed(markers=cam.markers, marker_mm=cam.marker_mm)

    def write_marker_sheet(self, path) -> Path:
        """Write the printable marker sheet (PNG or PDF by the file's suffix)."""
        from stewart_gui.core.vision.markers import write_marker_sheet

        return write_marker_sheet(path, self.pipeline.config.marker_layout())

    @property
    def axis_check(self):
        """The last axis check's result (an ``AxisCheckResult``), or None."""
        from stewart_gui.core.vision.axes import AxisCheckResult

        saved = self.settings.camera.axis_check
        if not saved:
            return None
        return AxisCheckResult(
            saved["rotation_deg"], saved["mirrored"], (0, 0), (0, 0), saved["ok"]
        )

    def run_axis_check(self, *, tilt_deg: float = 3.0):
        """Tilt +pitch then +roll, watch the ball, and keep what that says about the camera's
        mounting (:mod:`stewart_gui.core.vision.axes`). Blocks for about two seconds of the
        rig's time; the loop must be stopped. Returns the result (None if it could not run)."""
        import dataclasses as dc

        from stewart_gui.core.kinematics import inverse_kinematics
        from stewart_gui.core.vision import VisionPipeline
        from stewart_gui.core.vision.axes import run_axis_check

        if self.running:
            self._say("Stop the loop to run the axis check", 5000)
            return None
        if self.loop_process:  # the rig is the loop's process's: it runs the check
            if self._host is None:
                self._build_devices()
            saved = self._hosted_call("run_axis_check", tilt_deg, timeout_s=60.0)
            if saved is None:
                return None
            self.settings.camera.axis_check = dict(saved)
            return self.axis_check
        if self.rig is None:
            self._build_devices()
        rig = self.rig
        if rig is None:
            self._say(f"Axis check: {self.reason}", 6000)
            return None
        board, source, clock = rig.board, rig.source, rig.clock
        if not board.connected:
            board.connect()
        pipeline = VisionPipeline(dc.replace(self.pipeline.config))
        sim = rig.simulator

        def set_tilt(roll_deg: float, pitch_deg: float) -> None:
            pose = Pose(roll=roll_deg, pitch=pitch_deg)
            angles = inverse_kinematics(self.geometry, pose).servo_angles_deg
            board.write_pulses(self.calibration.angles_to_pulses(angles).pulses_us)
            if sim is not None and (roll_deg, pitch_deg) == (0.0, 0.0):
                sim.place_ball(0.0, 0.0)  # as a user would put the ball back

        def wait(seconds: float) -> None:
            clock.sleep_until(clock.now() + seconds)

        def ball_px():
            for _ in range(50):
                frame = source.read()
                if frame is not None:
                    return pipeline.process(frame.image_bgr).ball_px
                wait(0.01)
            return None

        try:
            result = run_axis_check(set_tilt, wait, ball_px, tilt_deg=tilt_deg)
        except Exception as exc:  # noqa: BLE001 (a board or camera failing mid-check: say so)
            self._say(f"Axis check stopped: {exc}", 0)
            self.level_platform()
            return None
        self.settings.camera.axis_check = {
            "rotation_deg": result.rotation_deg,
            "mirrored": result.mirrored,
            "ok": result.ok,
        }
        cam = self.settings.camera
        if not result.ok:
            self._say(result.describe(), 0)
        elif result.agrees_with(cam.rotation_deg, cam.mirrored):
            self._say(f"Axis check: {result.describe()}, as set", 6000)
        else:
            self._say(f"Axis check: {result.describe()}; apply it before starting", 0)
        return result

    def apply_axis_check(self) -> bool:
        """Set the camera's rotation and mirror to what the last axis check found."""
        result = self.axis_check
        if result is None or not result.ok:
            return False
        self.set_camera_orientation(result.rotation_deg, result.mirrored)
        return True

    def start_refusal(self) -> str | None:
        """Why Start is refused by the vision calibration (None: it is not)."""
        from stewart_gui.core.vision.axes import start_refusal

        cam = self.settings.camera
        return start_refusal(self.axis_check, cam.rotation_deg, cam.mirrored)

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
            self._say("No frame yet to learn the colour from", 4000)
            return False
        try:
            learned = hsv_range_from_click(
                self.last_frame, x_px, y_px, self.hsv_range if additive else None
            )
        except ValueError as exc:
            self._say(f"Colour not learned: {exc}", 6000)
            return False
        x, y = round(x_px), round(y_px)
        patch = self.last_frame[max(0, y - 2) : y + 3, max(0, x - 2) : x + 3].reshape(-1, 3)
        b, g, r = (int(c) for c in np.median(patch, axis=0))
        self.sampled_bgr = (b, g, r)
        self.set_hsv_range(learned)
        h1, s1, v1, h2, s2, v2 = learned.six()
        self._say(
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
        """The plate's real side (a square plate): the image-to-mm mapping follows now, the
        simulator's plate at the next start."""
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
            self._say("The plate is not found: cannot place the set point", 5000)
            return False
        point = np.array([(x_px, y_px)], float)
        if det.lens is not None:  # the homography maps lens-corrected pixels
            point = det.lens.undistort_px(point)
        x_mm, y_mm = apply_homography(det.homography, point)[0]
        self.set_setpoint_mm(float(x_mm), float(y_mm))
        return True

    def set_setpoint_mm(self, x_mm: float, y_mm: float) -> None:
        """The set point in mm from the plate's centre (kept on the plate)."""
        half = self.settings.plate_size_mm / 2
        x_mm, y_mm = (min(max(v, -half), half) for v in (x_mm, y_mm))
        self.settings.setpoint_mm = [x_mm, y_mm]
        if self._host is not None:
            self._host.send("call", name="set_setpoint_mm", args=[x_mm, y_mm], kwargs={})
        elif self.loop is not None:
            self.loop.set_setpoint((x_mm, y_mm))

    def place_ball(self, x_mm: float, y_mm: float) -> bool:
        """Put the simulated ball at (x, y) mm, at rest; False when the simulator is not in use."""
        sim = self.simulator
        if sim is None:
            return False
        sim.place_ball(x_mm, y_mm)
        self.ball_placed.emit()
        return True

    def push_ball(self, dvx_mm_s: float, dvy_mm_s: float) -> bool:
        """Change the simulated ball's velocity; False when the simulator is not in use."""
        sim = self.simulator
        if sim is None:
            return False
        sim.push(dvx_mm_s, dvy_mm_s)
        return True

    def set_sim(self, **knobs) -> None:
        """Change the simulator's knobs (``noise_sigma``, ``latency_frames``,
        ``servo_s_per_60deg``, ``ball``, ``rim``): kept in the settings, applied to the running
        simulator at once."""
        sim_settings = self.settings.sim
        for name, value in knobs.items():
            if not hasattr(sim_settings, name):
                raise ValueError(f"unknown simulator setting {name!r}")
            setattr(sim_settings, name, value)
        if self._host is not None:
            self._host.send("call", name="set_sim", args=[], kwargs=dict(knobs))
            return
        sim = self._simulator
        if sim is None:
            return
        apply = {
            "noise_sigma": sim.set_noise,
            "latency_frames": sim.set_latency,
            "servo_s_per_60deg": sim.set_servo_speed,
            "ball": sim.set_ball,
            "rim": sim.set_rim,
            "camera_rotation_deg": lambda v: sim.set_camera_orientation(
                v, self.settings.sim.camera_mirrored
            ),
            "camera_mirrored": lambda v: sim.set_camera_orientation(
                self.settings.sim.camera_rotation_deg, v
            ),
        }
        for name, value in knobs.items():
            if name in apply:
                apply[name](value)

    def poll_view(self, *, keep_stages: bool):
        """The newest (frame, detection) to show, or None when no new frame has come.

        While the loop runs, its newest frame and detection are shown (the GUI's pipeline runs
        again on that frame only when a stage image is wanted); when stopped, frames come from
        the preview source through the GUI's own pipeline.
        """
        if self.loop_process:
            return self._poll_hosted_view(keep_stages)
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

    def _poll_hosted_view(self, keep_stages: bool):
        """:meth:`poll_view` with the loop in its own process: its newest frame and detection
        come through shared memory (the GUI's pipeline runs only for stage images)."""
        from stewart_gui.core.loop_host import detection_from_data

        host = self._host
        if host is None or self.rig is None:
            return None
        got = host.read_frame()
        host.want_frame(running=self.running)
        if got is None or got[1] is None:
            return None
        meta, image = got
        data = meta.get("detection")
        if keep_stages or data is None:
            detection = self.pipeline.process(image, keep_stages=keep_stages)
        else:
            detection = detection_from_data(data, self.pipeline.config.lens)
        self.last_frame, self.last_detection = image, detection
        return image, detection

    def _read_preview(self):
        source = self.preview_source
        if source is None:
            return None
        try:
            frame = source.read()
        except Exception as exc:  # a source failing: say so, stop previewing it, never crash
            self._say(f"Camera stopped: {exc}", 0)
            self.preview_source = None
            return None
        return None if frame is None else frame.image_bgr

    def _push_vision(self) -> None:
        """Give the running loop's pipeline the new colour range / outline."""
        if self._host is not None:
            self._host.send("vision", config=self.pipeline.config.to_dict())
        elif self.loop is not None:
            self.loop.set_vision_config(dataclasses.replace(self.pipeline.config))

    # ---------------------------------------------------------------- building devices
    def prepare(self) -> None:
        """Open the chosen frame source and board (the simulator when they are not there).

        Never raises: a failure is a message and the UNAVAILABLE state.
        """
        self._build_devices()

    def _build_devices(self, *, wait: bool = False) -> bool:
        """Open the devices (the simulator standing in for what is missing); False when they
        could not be set up. With the loop's process, ``wait`` waits for it to have opened them
        (a device the user chose: the answer is shown at once); else the answer comes later."""
        if self.loop_process:
            return self._build_hosted_devices(wait=wait)
        try:
            self._build_devices_or_raise()
        except Exception as exc:
            traceback.print_exc()
            self._close_devices(keep_simulator=False)
            self._set_state("UNAVAILABLE", f"devices could not be set up: {exc}")
            self._say(f"Devices could not be set up: {exc}", 0)
            return False
        return True

    def _build_devices_or_raise(self) -> None:
        self._close_devices(keep_simulator=not self._devices_stale)
        self._devices_stale = False
        s = self.settings
        self._pipeline = None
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
        calibration = self._saved_calibration()
        rig: Rig
        if source is None and board is None:
            sim = self._the_simulator()
            rig = SimulatedRig(sim, calibration)
        else:
            sim = self._the_simulator() if source is None or board is None else None
            if sim is None and self._simulator is not None:
                self._simulator.close()
                self._simulator = None
            rig = HardwareRig(
                source or sim,
                board or sim,
                geometry=self.geometry,
                calibration=calibration or self._default_calibration(),
                simulator=sim,
                camera_latency_s=s.camera.latency_ms / 1000.0,
            )
        self.rig = rig
        self.preview_source = rig.source
        if s.hsv_range is None and rig.simulator is rig.source:
            self._learn_sim_colour(rig.simulator)
        self.loop = build_loop(
            rig,
            self.make_controller(),
            estimator=self._estimator(),
            vision_config=dataclasses.replace(self.pipeline.config),
            telemetry_s=TELEMETRY_S,
            setpoint=tuple(s.setpoint_mm),
            frame_sync=True,
        )
        self.loop.state_changed.connect(self._on_loop_state)
        self.available = True
        self._set_state("IDLE", "ready")
        on_sim = [
            name
            for name, device in (("camera", rig.source), ("board", rig.board))
            if device is rig.simulator
        ]
        text = "Simulator: " + " and ".join(on_sim) if on_sim else "Hardware ready"
        if self.fallbacks:
            text += " — " + "; ".join(self.fallbacks.values())
        self._say(text, 10000)
        self.devices_changed.emit()

    def take_settings(self, settings, *, rebuild_simulator: bool) -> None:
        """Start from these settings (the GUI's, in the loop's process): the geometry, rule set
        and vision are read from them again; the simulator is rebuilt at the next build only if
        ``rebuild_simulator``."""
        self.settings = settings
        self._geometry = self._pipeline = None
        self._ruleset_loaded = False
        self._devices_stale = self._devices_stale or rebuild_simulator

    # ------------------------------------------------------- the loop in its own process
    def _build_hosted_devices(self, *, wait: bool) -> bool:
        """Ask the loop's process (started now if it is not there) to open the devices; the
        answer comes as events (:meth:`_on_host_event`). Unless ``wait``, never waits for the
        process."""
        from stewart_gui.core.loop_host import HostError, LoopHost

        host = self._host
        if host is None or not host.alive:
            if host is not None:
                host.close(timeout_s=0.5)
            self.loop = self.rig = None
            self.available = False
            self._set_state("UNAVAILABLE", "starting the loop's process")
            self._host = host = LoopHost(
                self.settings.to_dict(), self.config_dir, on_event=self._on_host_event
            )
        build = {"settings": self.settings.to_dict(), "rebuild_simulator": self._devices_stale}
        self._devices_stale = False
        if not wait:
            host.send("build", **build)
            return True
        try:
            host.request("build", timeout_s=DEVICES_TIMEOUT_S, **build)
        except HostError as exc:
            self._say(f"Devices could not be set up: {exc}", 0)
            return False
        return self.available

    def _on_host_event(self, event: dict) -> None:
        """An event from the loop's process (on its reader thread)."""
        from stewart_gui.core.loop_host import HostedLoop, HostedRig

        kind = event.get("type")
        host = self._host
        if kind == "state":
            if host is not None and host.estop_pressed and event["state"] != "E-STOP":
                return  # sent before the E-STOP pressed since: stale (E-STOP has the last word)
            if event["state"] != "RUNNING":
                self.preview_source = self.source
            self._set_state(event["state"], event["reason"])
        elif kind == "message":
            self._say(str(event["text"]), int(event["ms"]))
        elif kind == "hsv":
            from stewart_gui.core.vision import HsvRange

            hsv = HsvRange.from_dict(event["range"])
            self.settings.hsv_range = hsv.to_dict()
            if self._pipeline is not None:
                self._pipeline.config.ball = hsv
            self.hsv_changed.emit(hsv)
        elif kind == "devices":
            self.fallbacks = dict(event.get("fallbacks") or {})
            if host is not None and event.get("calibration") is not None:
                kinds = (self.settings.source.kind, self.settings.board.kind)
                rig: Any = HostedRig(host, event, self.geometry, kinds)  # a Rig, seen from here
                self.rig = rig
                self.loop = HostedLoop(host, event)
            else:
                self.rig = self.loop = None
            self.available = bool(event.get("available"))
            self._pipeline = None  # rebuilt with what the rig knows of its camera
            self.preview_source = self.source
            self.devices_changed.emit()
            self._set_state(self.state, self.reason)  # Start follows "available"
        elif kind == "died":
            self.loop = self.rig = None
            self.available = True  # Start starts another
            code = event.get("exitcode")
            self._set_state("FAULT", f"the loop's process ended (exit code {code})")
            self._say(
                f"FAULT: the loop's process ended unexpectedly (exit code {code}); check that "
                "the platform is level. Start to start it again.",
                0,
            )
            self.devices_changed.emit()

    def _estimator(self):
        from stewart_gui.core.control import make_estimator

        return make_estimator(self.settings.estimator)

    def _the_simulator(self):
        """The simulator, kept from before when there is one (its ball stays where it was)."""
        if self._simulator is None:
            from stewart_gui.core.loop import WallClock

            sim = self.settings.sim
            config = make_sim_config(
                ball=sim.ball,
                rim=sim.rim,
                plate_size_mm=self.settings.plate_size_mm,
                servo_s_per_60deg=sim.servo_s_per_60deg,
                fps=sim.fps,
                latency_frames=sim.latency_frames,
                noise_sigma=sim.noise_sigma,
                seed=sim.seed,
            )
            self._simulator = make_simulator(config, geometry=self.geometry, clock=WallClock())
            self._simulator.set_camera_orientation(sim.camera_rotation_deg, sim.camera_mirrored)
        else:
            from stewart_gui.core.boards import BoardError

            self._simulator.open()
            try:
                self._simulator.connect()
            except BoardError:  # unplugged on purpose (a test of faults): Start says so
                pass
        return self._simulator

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
        from stewart_gui.core.boards import check_port, open_board

        b = self.settings.board
        if not b.port:
            raise ValueError(f"no port chosen for the {b.kind} board")
        check_port(b.port)  # a device or loop/socket/rfc2217: no file-writing pyserial URL
        board = open_board(b.kind, b.port, b.baud)
        if "://" not in b.port:  # a device: it must be there now (ptys are not listed)
            from stewart_gui.core.boards import list_serial_ports

            listed = [p.device for p in list_serial_ports()]
            if b.port not in listed and not Path(b.port).exists():
                raise ValueError(f"{b.port} is not there (ports: {', '.join(listed) or 'none'})")
        return board

    def _learn_sim_colour(self, simulator) -> None:
        """First run on the simulator: learn the ball's colour as a user would, by a click."""
        from stewart_gui.core.experiment import calibration_click

        frame, x, y = calibration_click(simulator)
        self.last_frame = frame
        self.learn_colour(x, y)

    def _close_devices(self, *, keep_simulator: bool) -> None:
        loop = self.loop
        if loop is not None:
            loop.stop()
            loop.state_changed.disconnect(self._on_loop_state)
        rig = self.rig
        if rig is not None:
            for device in {id(d): d for d in (rig.source, rig.board) if d is not None}.values():
                if keep_simulator and device is self._simulator:
                    continue
                try:
                    device.close()
                except Exception as exc:  # closing must never stop the window from closing
                    print(f"stewart-gui: closing {type(device).__name__}: {exc}")
        if not keep_simulator:
            if self._simulator is not None:
                self._simulator.close()
            self._simulator = None
        self.loop = self.rig = self.preview_source = None
        self.available = False

    # ------------------------------------------------------------------ control
    @property
    def running(self) -> bool:
        return self.state == "RUNNING"

    def start(self) -> None:
        """Start the control loop (a message says why when it cannot)."""
        if self.running:
            return
        refusal = self.start_refusal()
        if refusal is not None:
            self._say(f"Cannot start: {refusal}", 0)
            return
        if self.loop_process:  # the loop's process starts it (or says why not)
            if self._host is None or not self._host.alive or self._devices_stale:
                self._build_devices()
            self._host.clear_estop()
            self._host.send("call", name="start", args=[], kwargs={})
            return
        if self.loop is None or self._devices_stale:
            self._build_devices()
        if self.loop is None:
            self._say(f"Cannot start: {self.reason}", 6000)
            return
        after = self.loop.state.value
        if after in ("fault", "e-stop"):
            self.loop.reset()
        try:
            if not self.board.connected:
                self.board.connect()
        except Exception as exc:
            self._say(f"Cannot start: board not connected ({exc})", 0)
            self._set_state("FAULT", f"board not connected: {exc}")
            return
        self.preview_source = None  # the loop reads the source now
        self._shown_frame = None
        if sys.getswitchinterval() > SWITCH_INTERVAL_S:
            sys.setswitchinterval(SWITCH_INTERVAL_S)
        self.loop.start()
        if after in ("fault", "e-stop"):
            cleared = "emergency stop" if after == "e-stop" else "fault"
            self._say(f"Running again: the {cleared} is cleared", 4000)

    def stop(self) -> None:
        """Stop the loop; the platform holds where it is."""
        if self._host is not None:
            self._host.send("call", name="stop", args=[], kwargs={})
        elif self.loop is not None:
            self.loop.stop()
        self.preview_source = self.source

    def estop(self) -> None:
        """Emergency stop: level the platform at once and stop the loop."""
        if self._host is not None:  # the flag its loop reads every tick, then the command
            self._host.estop()
            self._set_state("E-STOP", "emergency stop")
            return  # the loop's process says what it did
        if self.loop is not None:
            self.loop.estop()
        elif self.board is not None:
            self.board.neutral()
        self.preview_source = self.source
        self._say("E-STOP: platform levelled, loop stopped. Start to resume.", 0)

    def _on_loop_state(self, state: str, reason: str) -> None:
        """The loop changed state (called on the loop's thread, or by estop on the caller's)."""
        state = state.upper()
        if state != "RUNNING":
            self.preview_source = self.source
        if state == "FAULT":
            self._say(f"FAULT: {reason}. The platform was levelled; fix it and Start again.", 0)
        self._set_state(state, reason)

    def _set_state(self, state: str, reason: str) -> None:
        self.state, self.reason = state, reason
        self.state_changed.emit(state, reason)

    # ---------------------------------------------------------------- hardware
    def configure_source(self, kind: str, *, camera_index: int = 0, video_path: str = "") -> bool:
        """Choose the frame source (simulator, camera by index, video file) and open it.

        False when refused (the loop runs) or set up failed; :attr:`fallbacks` says why the
        simulator stands in when the source could not be opened.
        """
        if self._refuse_while_running("source"):
            return False
        src = self.settings.source
        src.camera_index, src.video_path = int(camera_index), str(video_path)
        return self._choose("source", kind)

    def configure_board(self, kind: str, *, port: str = "", baud: int = 115200) -> bool:
        """Choose the servo board (simulator, firmware, maestro, ssc32) and its port.

        False when refused (the loop runs) or set up failed; a board that cannot be opened
        leaves the simulator standing in (:attr:`fallbacks`), with its state kept.
        """
        if self._refuse_while_running("board"):
            return False
        b = self.settings.board
        b.port, b.baud = str(port), int(baud)
        return self._choose("board", kind)

    def choose_source(self, kind: str) -> bool:
        return self._choose("source", kind)

    def choose_board(self, kind: str) -> bool:
        return self._choose("board", kind)

    def _refuse_while_running(self, what: str) -> bool:
        if not self.running:
            return False
        self._say(f"Stop the loop before changing the {what}", 5000)
        self.devices_changed.emit()  # puts the choices back
        return True

    def _choose(self, what: str, kind: str) -> bool:
        if self._refuse_while_running(what):
            return False
        getattr(self.settings, what).kind = kind
        return self._build_devices(wait=True)

    def reconnect_board(self) -> bool:
        """Connect the board again (after it was lost, or a first time); True when it answers."""
        board = self.board
        if board is None:
            return False
        if self.running:
            self._say("Stop the loop before connecting the board", 5000)
            return False
        if self._host is not None:
            return bool(self._hosted_call("reconnect_board", timeout_s=15.0))
        try:
            if board is self.simulator:
                board.fail_board(False)
                board.connect()
            elif hasattr(board, "reconnect"):
                board.reconnect()
            else:
                board.connect()
        except Exception as exc:
            self._say(f"Board not back: {exc}", 0)
            return False
        self._say("Board connected; Start to resume", 6000)
        self.devices_changed.emit()
        return True

    def disconnect_board(self) -> None:
        """Stop the loop and release the board (it can be connected again)."""
        if self._host is not None:
            self._host.send("call", name="disconnect_board", args=[], kwargs={})
            return
        self.stop()
        if self.board is not None and self.board is not self.simulator:
            self.board.close()
        self.devices_changed.emit()

    def board_status(self) -> str:
        """One line about the board's link and its counters, for the Hardware pane."""
        board = self.board
        if board is None:
            return "no board"
        if self._host is not None:
            return str(self._host.read_status().get("board") or "board status not known yet")
        try:
            status = board.read_status()
        except Exception as exc:  # an unplugged board must not break the pane
            return f"status unavailable: {exc}"
        c = status.counters
        link = "connected" if status.connected else "disconnected"
        if status.kind == "sim":
            return f"simulator — {link}; {c.sent} pulse commands taken"
        # Only our firmware acknowledges commands: a count of 0 acks elsewhere would be untrue.
        acked = f"acked {c.acknowledged}, " if status.kind == "firmware" else ""
        text = (
            f"{status.kind} on {status.port} — {link}; sent {c.sent}, "
            f"{acked}errors {c.errors}, reconnects {c.reconnects}"
        )
        return text + (f"; last error: {status.last_error}" if status.last_error else "")

    @property
    def calibration(self):
        """The servo calibration the loop uses (angle to pulse, trims, directions, limits)."""
        if self.loop is not None:
            return self.loop.calibration
        return self._saved_calibration() or self._default_calibration()

    def _saved_calibration(self):
        """The user's calibration from the settings, or None."""
        from stewart_gui.core.servo import ServoCalibrationSet

        if self.settings.servo_calibration:
            try:
                return ServoCalibrationSet.from_dict(self.settings.servo_calibration)
            except ValueError as exc:
                self._say(f"Saved servo calibration not used ({exc})", 10000)
        return None

    def _default_calibration(self):
        from stewart_gui.core.servo import ServoCalibrationSet

        if self._simulator is not None:
            return self._simulator.calibration
        return ServoCalibrationSet.for_geometry(self.geometry)

    def set_calibration(self, calibration) -> None:
        """Use this servo calibration from the next tick (kept in the settings)."""
        self.settings.servo_calibration = calibration.to_dict()
        if self._host is not None:
            self._host.send("calibration", calibration=calibration.to_dict())
        if self.rig is not None:
            self.rig.calibration = calibration
        if self.loop is not None:
            self.loop.calibration = calibration

    def level_platform(self) -> bool:
        """Send the level pose to the board (the loop stopped)."""
        return self.move_servos(np.zeros(6))

    def move_servos(self, offsets_deg) -> bool:
        """Put the servos at the level pose's angles plus ``offsets_deg`` (loop stopped)."""
        board = self.board
        if self.running or board is None:
            self._say("Stop the loop to move servos by hand", 4000)
            return False
        if self._host is not None:
            offsets = [float(v) for v in np.asarray(offsets_deg, float).reshape(-1)]
            return bool(self._hosted_call("move_servos", offsets))
        from stewart_gui.core.kinematics import inverse_kinematics

        level = inverse_kinematics(self.geometry, Pose()).servo_angles_deg
        pulses = self.calibration.angles_to_pulses(np.asarray(level) + offsets_deg).pulses_us
        try:
            if not board.connected:
                board.connect()
            board.write_pulses(pulses)
        except Exception as exc:
            self._say(f"Board: {exc}", 6000)
            return False
        return True

    def _hosted_call(self, name: str, *args, timeout_s: float = 5.0):
        """A station method run in the loop's process; None (and a message) if it fails."""
        from stewart_gui.core.loop_host import HostError

        try:
            return self._host.call(name, *args, timeout_s=timeout_s)
        except HostError as exc:
            self._say(f"{name.replace('_', ' ').capitalize()}: {exc}", 6000)
            return None

    # --------------------------------------------------------------- telemetry
    def telemetry(self, seconds: float | None = None) -> dict:
        """Copies of the loop's newest telemetry (field name -> array), {} without a loop."""
        loop = self.loop  # once: the loop's process may replace it meanwhile
        if loop is None:
            return {}
        return loop.telemetry.latest(seconds)

    def rates(self) -> dict[str, float | None]:
        """Camera fps, loop rate and latency over the last second (None when unknown).

        The loop ticks once per camera frame, so the two rates are the frames it processed and
        the ticks it completed; latency is the loop's own work per tick (frame in, pulses out)
        plus the camera's latency when the rig knows it.
        """
        tel = self.telemetry(1.0)
        t = tel.get("t_s")
        if not self.running or t is None or len(t) < 3:
            return {"fps": None, "loop_hz": None, "latency_ms": None}
        span = float(t[-1] - t[0])
        hz = (len(t) - 1) / span if span > 0 else None
        fps = (len(np.unique(t)) - 1) / span if span > 0 else None
        latency = float(np.median(tel["work_ms"]))
        rig = self.rig  # once: the loop's process may replace it meanwhile
        if rig is not None:
            latency += 1000.0 * rig.camera_latency_s
        return {"fps": fps, "loop_hz": hz, "latency_ms": latency}

    def current_pose(self) -> Pose | None:
        """The plate's pose now: the rig's actual pose when known, else the last command."""
        rig = self.rig  # once: the loop's process may replace it meanwhile
        actual = rig.actual_pose() if rig is not None else None
        if actual is not None:  # rounded: a steady plate gives the same pose
            return Pose(roll=round(actual.roll, 2), pitch=round(actual.pitch, 2))
        tel = self.telemetry(0.1)
        if not tel or not len(tel["t_s"]):
            return None
        return Pose(roll=float(tel["roll_deg"][-1]), pitch=float(tel["pitch_deg"][-1]))

    def controller_inputs(self) -> dict[str, float]:
        """What the fuzzy controller was fed at its last tick (the x axis of a per-axis rule
        set), {} when there is none yet."""
        if self._host is not None:
            return dict(self._host.read_status().get("inputs") or {})
        last = getattr(self.loop.controller, "last_inputs", None) if self.loop else None
        if not last:
            return {}
        return dict(last.get("x") or last.get("xy") or {})

    # ------------------------------------------------------------ experiments
    def experiment_plan(
        self,
        starts,
        *,
        duration_s: float,
        trajectory: dict | None = None,
        tune: dict | None = None,
        rig: str | None = None,
    ):
        """An experiment (or tuning) plan on the simulator as the settings configure it (or on
        the rig profile ``rig`` names, issue 14), with the current controller: plain data for
        :meth:`start_experiment`.

        Raises ValueError when a condition is impossible (checked here, before a process starts).
        """
        from stewart_gui.core.experiment import ExperimentConfig, check_start
        from stewart_gui.core.experiment_process import ExperimentPlan

        sim = self.settings.sim
        config = ExperimentConfig(
            duration_s=float(duration_s),
            seed=sim.seed,
            fps=sim.fps,
            latency_frames=sim.latency_frames,
            servo_speed_s_per_60deg=sim.servo_s_per_60deg,
            ball=sim.ball,
            rim=sim.rim,
            noise_sigma=sim.noise_sigma,
            estimator=self.settings.estimator,
            rig=rig or None,
        )
        config.profile()  # an unknown profile is refused here, with its message
        checked = [list(check_start(s, config)) for s in starts]
        return ExperimentPlan(
            controller=self.controller_spec(),
            config=dataclasses.asdict(config),
            starts=checked,
            trajectory=trajectory,
            tune=tune,
        )

    def start_experiment(self, plan):
        """Run ``plan`` in its own process (the live loop is not touched) and return the
        :class:`~stewart_gui.core.experiment_process.ExperimentJob` to poll; one at a time."""
        from stewart_gui.core.experiment_process import ExperimentJob

        if self.job is not None and not self.job.finished:
            raise ValueError("an experiment is running: cancel it first")
        if self.job is not None:
            self.job.close()
        self.job = ExperimentJob(plan)
        return self.job

    # -------------------------------------------------------------- lifecycle
    def save(self) -> None:
        """Write the settings to :attr:`config_dir`."""
        from stewart_gui import settings as settings_io

        if self.config_dir is None:
            raise ValueError("this station has no settings folder to save to")
        settings_io.save_settings(self.config_dir, self.settings)

    def shutdown(self) -> None:
        """End a running experiment; stop the loop; release the camera, board and simulator."""
        if self.job is not None:
            self.job.close(timeout_s=1.0)
            self.job = None
        if self._host is not None:
            host, self._host = self._host, None
            self.loop = self.rig = self.preview_source = None
            host.close()
            return
        self._close_devices(keep_simulator=False)
