"""SimRig: the simulated platform, one object that is both a FrameSource and a ServoBoard.

Pulses written to it (``write_pulses``) become servo commands through the calibration; the
simulated servos (:class:`~.servos.ServoBank`) move toward them; the plate's actual pose follows
from the servo angles by forward kinematics; the ball (:class:`~.plant.BallPlant`) rolls on
that plate; and ``read()`` returns what the :class:`~.camera.VirtualCamera` saw, ``latency_frames``
frames late, at ``fps``. So saturation and unreachable poses behave as on hardware.

Time comes from a clock (:class:`~stewart_gui.core.loop.SimClock` for runs faster than real time,
:class:`~stewart_gui.core.loop.WallClock` for live use): every call first simulates up to
``clock.now()``. Deterministic for a given ``SimConfig.seed``.

Controls, safe to call from any thread (for the GUI's simulator panel): ``place_ball``, ``push``,
``set_noise``,
``set_latency``, ``set_servo_speed``, ``set_ball``, ``set_rim``, ``set_gradient``; the ideal mode
(``SimConfig.ideal``) applies commands at once without the servo model, and ``set_tilt`` sets the
plate's tilt directly. ``fail_camera()`` / ``fail_board()`` make the next read or write fail, as
an unplugged camera or board would.

Forward kinematics runs as a warm-started chord iteration (the Jacobian at home from
:func:`~stewart_gui.core.kinematics.servo_jacobian`, one correction per physics step); it
converges to :func:`~stewart_gui.core.kinematics.forward_kinematics` while the servos move
smoothly, at a fraction of the cost.
"""

from __future__ import annotations

import collections
import functools
import math
import threading
from dataclasses import dataclass, field

import numpy as np

from stewart_gui.core.boards import (
    BoardDisconnected,
    BoardInfo,
    BoardStatus,
    LinkCounters,
    PulseLimits,
    check_pulses,
    register_board,
)
from stewart_gui.core.geometry import PlatformGeometry, Pose
from stewart_gui.core.kinematics import servo_jacobian
from stewart_gui.core.loop import PoseSolver, SimClock
from stewart_gui.core.servo import ServoCalibrationSet
from stewart_gui.core.sim.camera import CameraConfig, VirtualCamera
from stewart_gui.core.sim.plant import BallPlant, PlantConfig, ball_spec
from stewart_gui.core.sim.servos import ServoBank, ServoSpec
from stewart_gui.core.sources import Frame, SourceError

TIMESTAMPS = ("capture", "arrival")
#: The virtual camera driver's clock reads this much at the simulation's zero (as V4L2's
#: monotonic clock counts from boot): a fit must not take the driver's zero for the loop's.
DRIVER_EPOCH_S = 3600.0


@dataclass
class CameraTiming:
    """When the virtual camera's frames reach the software, and what they miss.

    latency_s: glass to software (None: ``camera.latency_frames`` frames). jitter_s: standard
    deviation of the latency (frames still arrive in order). drop_fraction: frames that never
    arrive. centroid_noise_px: the ball drawn this far off (standard deviation, pixels) per
    frame, as a camera's centroid wobbles. timestamp: frames carry their "capture" time (a
    camera that stamps its exposure) or their "arrival" time (a webcam read by OpenCV: the
    latency is invisible to the software).

    Every frame also carries the driver's own stamp of its buffer (``Frame.capture_s``, as
    OpenCV's ``CAP_PROP_POS_MSEC`` gives it on V4L2, MSMF and AVFoundation) and the camera's
    frame number (``Frame.index``, dropped frames leave gaps). The driver stamps a buffer once
    the frame is exposed and its transfer has begun: ``stamp_offset_s`` after the capture (None:
    one frame period, the exposure and the sensor's readout, never more than the latency),
    with ``stamp_jitter_s`` of jitter (USB frames and interrupts, about a millisecond, where
    the arrival's jitter is the decoding, the buffer queue and the reading thread), never
    after the frame arrived; the driver's clock has its own zero (:data:`DRIVER_EPOCH_S`).
    """

    latency_s: float | None = None
    jitter_s: float = 0.0
    drop_fraction: float = 0.0
    centroid_noise_px: float = 0.0
    timestamp: str = "capture"
    stamp_offset_s: float | None = None
    stamp_jitter_s: float = 0.001


@dataclass
class SimConfig:
    """Everything about the simulated platform.

    ideal: no servo model, commands take effect at once. physics_step_s: the step of servos,
    kinematics and ball (the plant subdivides it further for its own accuracy).
    """

    plant: PlantConfig = field(default_factory=PlantConfig)
    servo: ServoSpec = field(default_factory=ServoSpec)
    camera: CameraConfig = field(default_factory=CameraConfig)
    timing: CameraTiming = field(default_factory=CameraTiming)
    ideal: bool = False
    physics_step_s: float = 0.01
    seed: int = 0


@dataclass(slots=True)
class _Snapshot:
    index: int
    t_s: float
    arrival_s: float
    driver_s: float
    rotation: np.ndarray
    offset: np.ndarray
    ball: tuple[float, float]
    visible: bool


def _locked(method):
    """Run under the rig's lock: the loop thread simulates while the GUI thread pokes the ball."""

    @functools.wraps(method)
    def wrapper(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return wrapper


class SimRig:
    """The simulated platform (FrameSource + ServoBoard); every method is thread-safe.

    Parameters
    ----------
    config : SimConfig
    geometry, calibration : optional
        Default: the shipped geometry and its servo calibration.
    clock : SimClock or WallClock
        Default: a new SimClock (time moves only when someone advances it).
    """

    name = "simulator"

    def __init__(
        self,
        config: SimConfig | None = None,
        *,
        geometry: PlatformGeometry | None = None,
        calibration: ServoCalibrationSet | None = None,
        clock=None,
    ) -> None:
        self.config = config or SimConfig()
        cfg = self.config
        self._lock = threading.RLock()
        self.geometry = geometry or PlatformGeometry.default()
        self.calibration = calibration or ServoCalibrationSet.for_geometry(self.geometry)
        self.clock = clock or SimClock()
        self.solver = PoseSolver(self.geometry)
        self._jinv = np.linalg.inv(servo_jacobian(self.geometry, Pose()))
        home = self.solver.angles_deg(0.0, 0.0)
        self.servos = ServoBank(
            cfg.servo, self.geometry.servo_min_deg, self.geometry.servo_max_deg, home
        )
        self.plant = BallPlant(cfg.plant)
        self.camera = VirtualCamera(cfg.camera, cfg.plant.plate_size_mm, seed=cfg.seed)
        self.pose = np.zeros(6)  # actual x, y, z, roll, pitch, yaw
        self._pose_error_deg = 0.0  # servo-angle residual of the tracked pose
        self.time_s = self.clock.now()
        self._frames: collections.deque[_Snapshot] = collections.deque()
        self._timing_rng = np.random.default_rng([cfg.seed, 14])  # apart from the camera's noise
        self._stamp_rng = np.random.default_rng([cfg.seed, 15])  # the driver's stamps, apart
        self._last_arrival_s = -math.inf
        self._tilt_rates = np.zeros(4)  # roll, pitch (deg) and their rates (deg/s), last step
        self._next_capture = 0
        self._delivered = -1
        self._ahead: tuple[tuple, np.ndarray] | None = None  # (key, image) drawn by prefetch()
        self._connected = False
        self._counters = LinkCounters()
        self._open = False
        self._fail_camera = False
        self._fail_board = False
        self.place_ball(0.0, 0.0)

    # -- simulation -------------------------------------------------------------------------------
    @_locked
    def advance_to(self, t_s: float) -> None:
        """Simulate up to ``t_s`` (a gap over 1 s, e.g. a paused GUI, is skipped, not simulated)."""
        self._advance_to(t_s)

    def _advance_to(self, t_s: float) -> None:  # the lock held by the caller
        if t_s - self.time_s > 1.0:
            self.time_s = t_s - 1.0
            self._next_capture = max(self._next_capture, math.ceil(self.time_s * self._fps()))
        step = self.config.physics_step_s
        eps = 1e-7  # steps shorter than this are rounding, never physics (see BallPlant.step)
        while self.time_s < t_s - eps:
            if not self._open:  # no camera running: nothing to capture
                self._physics(min(step, t_s - self.time_s))
                self.time_s = min(t_s, self.time_s + step)
                continue
            t_capture = self._next_capture / self._fps()
            if t_capture <= self.time_s + eps:
                self._capture()
                continue
            h = min(step, t_s - self.time_s, t_capture - self.time_s)
            self._physics(h)
            self.time_s += h
        if self._open and self._next_capture / self._fps() <= self.time_s + eps:
            self._capture()

    def _fps(self) -> float:
        return self.config.camera.fps

    def _physics(self, h: float) -> None:
        if not self.config.ideal:
            self.servos.step(h)
            if self.servos.moving or self._pose_error_deg > 1e-9:
                # Corrections go on after the servos stop until the pose has caught up.
                self._track_pose(self.servos.angles_deg, iterations=1)
                if not self.plant.config.plate_motion:
                    self.plant.set_tilt(self.pose[3], self.pose[4])
            if self.plant.config.plate_motion and h > 1e-6:
                self._plate_motion(h)
        self.plant.step(h)

    def _plate_motion(self, h: float) -> None:
        """The tilt, its rate and its acceleration, by differences over the physics step."""
        last = self._tilt_rates
        roll, pitch = float(self.pose[3]), float(self.pose[4])
        rates = ((roll - last[0]) / h, (pitch - last[1]) / h)
        accels = ((rates[0] - last[2]) / h, (rates[1] - last[3]) / h)
        self._tilt_rates[:] = (roll, pitch, *rates)
        self.plant.set_tilt(roll, pitch, rates, accels)

    @property
    def latency_s(self) -> float:
        """The camera's mean latency, glass to software (s)."""
        return self._latency_s()

    def _latency_s(self) -> float:
        timing = self.config.timing
        if timing.latency_s is not None:
            return timing.latency_s
        return self.config.camera.latency_frames / self._fps()

    def _track_pose(self, angles: np.ndarray, iterations: int) -> None:
        pose = self.pose
        if not np.all(np.isfinite(angles)):
            return  # no servo angles to follow (nothing moves the plate)
        for _ in range(iterations):
            guess = self.solver.angles_deg(pose[3], pose[4], pose[5], pose[:3])
            if not (np.all(np.isfinite(guess)) and np.all(np.isfinite(pose))):
                # The estimate left the workspace (servo angles no pose matches): start again
                # from home, always reachable, instead of staying jammed at the last tilt.
                pose[:] = 0.0
                self._pose_error_deg = math.inf
                continue
            residual = angles - guess
            self._pose_error_deg = float(np.abs(residual).max())
            pose += self._jinv @ residual

    def _capture(self) -> None:
        timing = self.config.timing
        t_capture = self._next_capture / self._fps()
        self._next_capture += 1
        rng = self._timing_rng
        if timing.drop_fraction > 0.0 and rng.random() < timing.drop_fraction:
            return  # this frame never arrives
        x, y = self.plant.position_mm
        if timing.centroid_noise_px > 0.0:
            mm_per_px = self.camera.config.distance_mm / self.camera.focal_px
            nx, ny = rng.normal(0.0, timing.centroid_noise_px * mm_per_px, 2)
            x, y = x + nx, y + ny
        latency = self._latency_s()
        if timing.jitter_s > 0.0:
            latency = max(0.0, latency + float(rng.normal(0.0, timing.jitter_s)))
        arrival = max(t_capture + latency, self._last_arrival_s)  # frames arrive in order
        self._last_arrival_s = arrival
        offset = timing.stamp_offset_s
        if offset is None:
            offset = min(1.0 / self._fps(), self._latency_s())
        driver = t_capture + offset + float(self._stamp_rng.normal(0.0, timing.stamp_jitter_s))
        driver = min(driver, arrival) + DRIVER_EPOCH_S
        p = self.pose
        rotation = self.solver.rotation(p[3], p[4], p[5]).copy()
        frames = self._frames
        frames.append(
            _Snapshot(
                self._next_capture - 1,
                t_capture,
                arrival,
                driver,
                rotation,
                p[:3].copy(),
                (x, y),
                self.plant.on_plate,
            )
        )
        # A frame is never read once a newer one has arrived.
        while len(frames) > 1 and frames[1].arrival_s <= self.time_s + 1e-7:
            frames.popleft()

    # -- FrameSource ------------------------------------------------------------------------------
    @_locked
    def open(self) -> None:
        """Start the camera: frames are captured from now on."""
        if not self._open:
            self._open = True
            self._next_capture = math.ceil(self.time_s * self._fps() - 1e-9)

    @_locked
    def read(self) -> Frame | None:
        """The newest frame the camera has delivered, or None if it has none new."""
        if self._fail_camera:
            raise SourceError("simulator: camera unplugged (simulated failure)")
        now = self.clock.now()
        self._advance_to(now)
        snap = None
        for candidate in self._frames:  # the newest that has arrived
            if candidate.arrival_s > now + 1e-7:
                break
            snap = candidate
        if snap is None or snap.index <= self._delivered:
            return None
        self._delivered = snap.index
        ahead, self._ahead = self._ahead, None
        if ahead is not None and ahead[0] == self._image_key(snap):
            img = ahead[1]  # drawn in the loop's idle time (prefetch)
        else:
            img = self._draw(snap).copy()
        self.camera.add_noise(img)
        stamp = snap.arrival_s if self.config.timing.timestamp == "arrival" else snap.t_s
        return Frame(img, stamp, snap.index, snap.driver_s)

    @_locked
    def prefetch(self) -> None:
        """Simulate up to now and draw the newest frame captured and not yet delivered, so the
        next :meth:`read` only hands it over: the loop calls this after its board write, in
        its idle time. A real camera's frame is exposed and buffered before it is read too;
        the twin's own drawing should not cost the loop time a real rig does not spend."""
        self._advance_to(self.clock.now())
        snap = self._frames[-1] if self._frames else None
        if snap is None or snap.index <= self._delivered:
            return
        key = self._image_key(snap)
        if self._ahead is None or self._ahead[0] != key:
            self._ahead = (key, self._draw(snap).copy())

    def _image_key(self, snap: _Snapshot) -> tuple:
        """What the image of ``snap`` depends on besides the snapshot itself."""
        ball = self.plant.config.ball
        return (snap.index, self.camera.version, ball.radius_mm, tuple(ball.colour_bgr))

    def _draw(self, snap: _Snapshot) -> np.ndarray:
        ball = self.plant.config.ball
        return self.camera.render(
            snap.rotation,
            snap.offset,
            snap.ball,
            ball.radius_mm,
            ball.colour_bgr,
            ball_visible=snap.visible,
            noise=False,
        )

    # -- ServoBoard ------------------------------------------------------------------------------
    port = "sim://"

    @_locked
    def connect(self) -> BoardInfo:
        """Always succeeds (unless ``fail_board()``); the limits are the calibration's."""
        if self._fail_board:
            raise BoardDisconnected("simulator: board unplugged (simulated failure)")
        self._connected = True
        cal = self.calibration.to_dict()
        neutral = tuple(float(v) for v in self.calibration.neutral_pulses_us)
        limits = PulseLimits(tuple(cal["min_us"]), neutral, tuple(cal["max_us"]))
        return BoardInfo(kind="sim", port=self.port, firmware="simulator", limits=limits)

    def reconnect(self, timeout_s: float = 1.0) -> BoardInfo:
        return self.connect()

    @property
    def connected(self) -> bool:
        return self._connected

    def encode_pulses(self, pulses_us) -> bytes:
        """The simulator has no wire format: the pulses as text, for logs."""
        return (" ".join(f"{float(p):.0f}" for p in pulses_us) + "\n").encode()

    @_locked
    def write_pulses(self, pulses_us) -> None:
        """Command the servos (µs); in ideal mode the plate is there at once. Anything but six
        numbers is a PulseError (a BoardError), as on every board."""
        pulses_us = check_pulses(pulses_us)
        if self._fail_board:
            self._connected = False
            self._counters.errors += 1
            raise BoardDisconnected("simulator: board unplugged (simulated failure)")
        self._counters.sent += 1
        self._advance_to(self.clock.now())
        # servo by servo in plain floats: for six values, cheaper than the vectorised set
        self.servos.command(
            [
                s.pulse_to_angle(p)
                for s, p in zip(
                    self.calibration.servos,
                    pulses_us,
                )
            ]
        )
        if self.config.ideal:
            self.servos.reset(self.servos.command_deg)
            self._track_pose(self.servos.angles_deg, iterations=20)
            self.plant.set_tilt(self.pose[3], self.pose[4])

    @_locked
    def read_status(self) -> BoardStatus:
        pulses = self.calibration.angles_to_pulses(self.servos.angles_deg).pulses_us
        return BoardStatus(
            kind="sim",
            port=self.port,
            connected=self._connected,
            counters=self._counters,
            board={"time_s": self.time_s},
            outputs_us=tuple(int(round(p)) for p in pulses),
        )

    @_locked
    def neutral(self) -> None:
        self.write_pulses(self.calibration.angles_to_pulses(self.solver.angles_deg(0, 0)).pulses_us)

    @_locked
    def close(self) -> None:
        self._connected = False
        self._open = False

    # -- controls ---------------------------------------------------------------------------------
    @_locked
    def place_ball(
        self, x_mm: float, y_mm: float, vx_mm_s: float = 0.0, vy_mm_s: float = 0.0
    ) -> None:
        """Put the ball at (x, y) on the plate (at rest unless given a velocity)."""
        self.plant.place(x_mm, y_mm, vx_mm_s, vy_mm_s)

    @_locked
    def push(self, dvx_mm_s: float, dvy_mm_s: float) -> None:
        """Flick the ball: add (dvx, dvy) mm/s to its velocity."""
        self.plant.push(dvx_mm_s, dvy_mm_s)

    @_locked
    def set_tilt(self, roll_deg: float, pitch_deg: float) -> None:
        """Ideal mode: the plate is at this tilt now (servos follow, no dynamics)."""
        self.pose[:] = (0.0, 0.0, 0.0, roll_deg, pitch_deg, 0.0)
        angles = self.solver.angles_deg(roll_deg, pitch_deg)
        if np.all(np.isfinite(angles)):
            self.servos.reset(angles)
        self.plant.set_tilt(roll_deg, pitch_deg)

    @_locked
    def level(self) -> None:
        """Servos at home, plate level, at rest."""
        self.set_tilt(0.0, 0.0)

    @_locked
    def set_noise(self, sigma: float) -> None:
        """Camera sensor noise, grey levels."""
        self.camera.set_noise(sigma)

    @_locked
    def set_camera_orientation(self, rotation_deg: int, mirrored: bool) -> None:
        """Mount the virtual camera turned (0, 90, 180, 270°) and/or mirrored."""
        self.camera.set_orientation(rotation_deg, mirrored)

    @_locked
    def set_gradient(self, gradient: float) -> None:
        self.camera.set_gradient(gradient)

    @_locked
    def set_latency(self, frames: int) -> None:
        """Camera latency in frames (0 or more)."""
        if frames < 0:
            raise ValueError(f"latency must be 0 frames or more, not {frames}")
        self.config.camera.latency_frames = int(frames)

    @_locked
    def set_servo_speed(self, s_per_60deg: float) -> None:
        """Servo speed rating in seconds per 60°."""
        if not s_per_60deg > 0:
            raise ValueError(f"servo speed must be positive, not {s_per_60deg}")
        self.config.servo.speed_s_per_60deg = s_per_60deg

    @_locked
    def set_ball(self, name: str) -> None:
        """Swap the ball ("ping-pong", "steel", "rubber")."""
        self.plant.set_ball(ball_spec(name))

    @_locked
    def set_rim(self, rim: bool) -> None:
        self.plant.set_rim(rim)

    def fail_camera(self, failed: bool = True) -> None:
        self._fail_camera = failed

    def fail_board(self, failed: bool = True) -> None:
        self._fail_board = failed

    # -- truth --------------------------------------------------------------------------------
    @_locked
    def true_measurement(self) -> tuple[float, tuple[float, float] | None]:
        """(time, true ball position or None if it fell off), simulated up to ``clock.now()``."""
        self._advance_to(self.clock.now())
        return self.time_s, (self.plant.position_mm if self.plant.on_plate else None)

    @property
    def ball_mm(self) -> tuple[float, float]:
        return self.plant.position_mm

    @property
    def ball_on_plate(self) -> bool:
        return self.plant.on_plate

    @property
    def tilt_deg(self) -> tuple[float, float]:
        """The plate's actual (roll, pitch)."""
        return float(self.pose[3]), float(self.pose[4])


def _open_sim_board(
    port_or_url: str = "sim://",
    baud: int | None = None,
    *,
    config=None,
    geometry=None,
    calibration=None,
    clock=None,
    **serial_options,
) -> SimRig:
    """``open_board("sim", ...)``: a SimRig. The port, baud and serial-link options (pulse
    ``limits``, timeouts) mean nothing to it: its servos stop at their own travel limits."""
    return SimRig(config, geometry=geometry, calibration=calibration, clock=clock)


register_board("sim", _open_sim_board)
