"""The control loop: one tick = sense → estimate → control → clamp → IK → calibration → board.

:class:`ControlLoop` runs that chain at a fixed period, on its own thread (:meth:`start`) or in the
caller's thread for experiments (:meth:`run`); the two are the same code, only the clock differs:
:class:`WallClock` sleeps until the next tick, :class:`SimClock` jumps to it (a
:class:`~stewart_gui.core.sim.SimRig` reading the same SimClock then simulates up to that instant),
so a simulated run goes as fast as the CPU allows.

API for the GUI (and anyone driving the loop)
---------------------------------------------
- ``start()`` / ``stop()`` / ``estop()`` / ``reset()``; ``state`` (:class:`LoopState`) and
  ``reason`` say where it is and why. ``run(duration_s)`` blocks (experiments); ``ticks``
  counts ticks that reached the board.
- psygnal events: ``state_changed(state: str, reason: str)``, ``tick_done(index: int)`` (from
  the loop thread, every tick: keep handlers tiny, or better poll the telemetry),
  ``fault_raised(reason: str)``.
- ``telemetry``: :class:`Telemetry`, preallocated ring buffers of :data:`TELEMETRY_FIELDS`;
  ``telemetry.latest(seconds)`` returns a dict of numpy copies (thread-safe),
  ``telemetry.series(name, seconds)`` one field.
- Swap while running (each takes effect at the next tick): ``set_controller(c)``,
  ``set_setpoint((x, y), a control trajectory with .position(t_s), or a callable)``,
  ``set_vision_config(cfg)``, ``set_hsv_range(hsv)`` (both only with a :class:`VisionSensor`);
  ``setpoint_at(t_s)`` reads it back.
- The controller gets the rate of the error for a moving set point
  (``LoopConfig.relative_rate``), so a PD on "rate" tracks without lag.
- ``last_frame`` / ``last_detection``: the newest frame and vision result (None in ideal mode).
- ``recorder``: attach a :class:`Recorder` to write every tick to CSV (and frames to a video);
  if it fails (disk full) it is dropped and ``recorder_error`` says why; the loop goes on.

Faults: a sensor that raises or delivers nothing for ``camera_timeout_s`` → "camera lost"; no
ball for ``ball_lost_frames`` frames in a row → "ball lost"; a board that raises → "board lost";
any other stage that raises → "<stage> failed". Each levels the plate (``on_fault="level"``) or
leaves it where it is (``"hold"``), sets FAULT with the reason and ends the run.
"""

from __future__ import annotations

import csv
import dataclasses
import enum
import functools
import math
import threading
import time
import traceback
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from psygnal import Signal

from stewart_gui.core.geometry import PlatformGeometry
from stewart_gui.core.kinematics import TiltWorkspace
from stewart_gui.core.servo import ServoCalibrationSet

# -- clocks ---------------------------------------------------------------------------------------


class WallClock:
    """Real time: ``now()`` in seconds since creation; ``sleep_until`` really waits."""

    def __init__(self) -> None:
        self._t0 = time.perf_counter()

    def now(self) -> float:
        return time.perf_counter() - self._t0

    def sleep_until(self, t_s: float) -> None:
        delay = t_s - self.now()
        if delay > 0:
            time.sleep(delay)


class SimClock:
    """Simulated time: ``sleep_until`` jumps there at once (as fast as possible)."""

    def __init__(self, t_s: float = 0.0) -> None:
        self.t_s = t_s

    def now(self) -> float:
        return self.t_s

    def sleep_until(self, t_s: float) -> None:
        if t_s > self.t_s:
            self.t_s = t_s


# -- kinematics for the hot path ---------------------------------------------------------------


class PoseSolver:
    """Inverse kinematics of one pose, with the geometry's arrays computed once.

    The same formula as :func:`stewart_gui.core.kinematics.inverse_kinematics` (and checked
    against it in the tests), without its per-call geometry and result objects: the loop and the
    simulator call it every tick.
    """

    def __init__(self, geometry: PlatformGeometry) -> None:
        self.geometry = geometry
        beta = np.radians(geometry.servo_beta_deg)
        h = geometry.home_height
        b, p = geometry.base_joints, geometry.platform_joints
        # Per leg: rod end p_i (platform frame), shaft b_i less the home height, horn direction.
        self._legs = [
            (
                float(p[i, 0]),
                float(p[i, 1]),
                float(b[i, 0]),
                float(b[i, 1]),
                float(b[i, 2]) - h,
                math.cos(beta[i]),
                math.sin(beta[i]),
            )
            for i in range(len(beta))
        ]
        self._two_a = 2.0 * geometry.horn_length
        self._k = geometry.rod_length**2 - geometry.horn_length**2
        self._rot = np.empty((3, 3))
        self.min_deg = geometry.servo_min_deg
        self.max_deg = geometry.servo_max_deg
        self._limits = list(zip(self.min_deg.tolist(), self.max_deg.tolist()))

    def rotation(self, roll_deg: float, pitch_deg: float, yaw_deg: float = 0.0) -> np.ndarray:
        """R = Rz·Ry·Rx (as :func:`~stewart_gui.core.geometry.rotation_matrix`), into a buffer."""
        rot = self._rot
        rot[:] = self._rotation_rows(roll_deg, pitch_deg, yaw_deg)
        return rot

    @staticmethod
    def _rotation_rows(roll_deg: float, pitch_deg: float, yaw_deg: float):
        r, p, y = math.radians(roll_deg), math.radians(pitch_deg), math.radians(yaw_deg)
        cr, sr, cp, sp = math.cos(r), math.sin(r), math.cos(p), math.sin(p)
        cy, sy = math.cos(y), math.sin(y)
        return (
            (cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr),
            (sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr),
            (-sp, cp * sr, cp * cr),
        )

    def angles_deg(
        self, roll_deg: float, pitch_deg: float, yaw_deg: float = 0.0, offset_mm=None
    ) -> np.ndarray:
        """Six servo angles (degrees; NaN for a leg that cannot reach); a new array."""
        return np.array(self.angles_list(roll_deg, pitch_deg, yaw_deg, offset_mm))

    def angles_list(
        self, roll_deg: float, pitch_deg: float, yaw_deg: float = 0.0, offset_mm=None
    ) -> list[float]:
        """:meth:`angles_deg` as a list of floats (for the loop's tick).

        Plain floats per leg: for six legs that is faster than numpy's per-call overhead.
        """
        (r00, r01, _), (r10, r11, _), (r20, r21, _) = self._rotation_rows(
            roll_deg, pitch_deg, yaw_deg
        )
        ox, oy, oz = (0.0, 0.0, 0.0) if offset_mm is None else (float(v) for v in offset_mm)
        two_a, k = self._two_a, self._k
        out = []
        for px, py, bx, by, bz_less_h, cb, sb in self._legs:
            lx = r00 * px + r01 * py + ox - bx
            ly = r10 * px + r11 * py + oy - by
            lz = r20 * px + r21 * py + oz - bz_less_h
            big_l = lx * lx + ly * ly + lz * lz - k
            big_m = two_a * lz
            big_n = two_a * (cb * lx + sb * ly)
            ratio = big_l / math.hypot(big_m, big_n)
            out.append(
                math.degrees(math.asin(ratio) - math.atan2(big_n, big_m))
                if -1.0 <= ratio <= 1.0
                else math.nan
            )
        return out

    def reachable(self, angles_deg) -> bool:
        """All legs solved and inside their servo limits (NaN compares False); an array or
        a list."""
        if isinstance(angles_deg, np.ndarray):
            angles_deg = angles_deg.tolist()
        return all(lo <= a <= hi for a, (lo, hi) in zip(angles_deg, self._limits))


# -- sensing ----------------------------------------------------------------------------------


@dataclass(slots=True)
class Measurement:
    """What a sensor saw: when, and the ball (None if not seen). control_t_s: the time the
    estimator and controller take it for, where it differs from the sensor's own stamp ``t_s``
    (which the telemetry and a recording keep): the steady stamp (:class:`SteadyStamps`); NaN:
    ``t_s``."""

    t_s: float
    ball_mm: tuple[float, float] | None
    frame: Any = None
    detection: Any = None
    control_t_s: float = math.nan


class Sensor(Protocol):
    """Where the ball is: ``read()`` gives a new :class:`Measurement`, or None if none is new."""

    def read(self) -> Measurement | None: ...


class SteadyStamps:
    """Each frame's stamp without the jitter of its arrival, where the driver stamps buffers.

    A webcam read by OpenCV is stamped when the software gets the frame, and the time from
    glass to software jitters (the driver's queue, the reading thread: ±15 ms on a typical
    webcam); a controller predicting over the latency takes that jitter as the ball's motion.
    The driver's own stamp of each buffer (``Frame.capture_s``: V4L2, MSMF, AVFoundation) is
    steady but on its own clock. So the stamp is the driver's plus the mean of (arrival −
    driver) over the last WINDOW frames: the clocks' offset and the mean latency, which is what
    an arrival stamp means to the controller (its latency is the mean), without the jitter.
    Frames without a driver stamp keep their own; a driver clock that jumps starts it afresh.
    """

    WINDOW = 60  # frames: 2 s at 30 fps
    JUMP_S = 0.25  # an offset this far from the mean: the driver's clock restarted

    def __init__(self) -> None:
        self._offsets: deque[float] = deque(maxlen=self.WINDOW)

    def stamp_s(self, frame) -> float:
        driver = getattr(frame, "capture_s", math.nan)
        if not math.isfinite(driver):
            return frame.timestamp_s
        offset = frame.timestamp_s - driver
        if self._offsets and abs(offset - self._mean()) > self.JUMP_S:
            self._offsets.clear()
        self._offsets.append(offset)
        return driver + self._mean()

    def _mean(self) -> float:
        return sum(self._offsets) / len(self._offsets)


class VisionSensor:
    """A :class:`~stewart_gui.core.sources.FrameSource` seen through a
    :class:`~stewart_gui.core.vision.VisionPipeline`; each measurement stamped without its
    arrival's jitter where the driver stamps its buffers (:class:`SteadyStamps`)."""

    def __init__(self, source, pipeline) -> None:
        self.source = source
        self.pipeline = pipeline
        self.tilt_deg: tuple[float, float] | None = None  # the plate's pose, set by the loop
        self._stamps = SteadyStamps()

    def read(self) -> Measurement | None:
        frame = self.source.read()
        if frame is None:
            return None
        det = self.pipeline.process(frame.image_bgr, tilt_deg=self.tilt_deg, plate_later=True)
        return Measurement(frame.timestamp_s, det.ball_mm, frame, det, self._stamps.stamp_s(frame))

    def after_tick(self) -> None:
        """The work that can wait until the command is out, so that every tick's path from
        frame to servos costs about the same: the plate's routine re-detection, and the
        source's own preparation of its next frame (the simulator draws it)."""
        self.pipeline.refresh_plate()
        prefetch = getattr(self.source, "prefetch", None)
        if prefetch is not None:
            prefetch()


class IdealSensor:
    """The simulator's true ball position (optionally with Gaussian noise, mm)."""

    def __init__(self, rig, noise_mm: float = 0.0, seed: int = 0) -> None:
        self.rig = rig
        self.noise_mm = noise_mm
        self._rng = np.random.default_rng(seed)

    def read(self) -> Measurement | None:
        t, ball = self.rig.true_measurement()
        if ball is not None and self.noise_mm > 0.0:
            n = self._rng.normal(0.0, self.noise_mm, 2)
            ball = (ball[0] + n[0], ball[1] + n[1])
        return Measurement(t, ball)


# -- telemetry ----------------------------------------------------------------------------------

TELEMETRY_FIELDS: tuple[str, ...] = (
    "t_s",
    "dt_s",
    "ball_seen",
    "x_mm",
    "y_mm",
    "vx_mm_s",
    "vy_mm_s",
    "setpoint_x_mm",
    "setpoint_y_mm",
    "error_x_mm",
    "error_y_mm",
    "roll_cmd_deg",
    "pitch_cmd_deg",
    "roll_deg",
    "pitch_deg",
    "clamped",
    *(f"servo{i}_deg" for i in range(6)),
    *(f"pulse{i}_us" for i in range(6)),
    "sense_ms",
    "vision_ms",
    "estimate_ms",
    "control_ms",
    "kinematics_ms",
    "board_ms",
    "work_ms",
    # When, for a fit of the rig (core.rigfit): the frame's number and its camera's own stamp
    # (NaN if none), and on the loop's clock the tick's start and the moment the pulses went out.
    "frame_index",
    "frame_capture_s",
    "tick_s",
    "sent_s",
)
_F = {name: i for i, name in enumerate(TELEMETRY_FIELDS)}
_SERVOS, _PULSES, _TIMINGS = _F["servo0_deg"], _F["pulse0_us"], _F["sense_ms"]
_STAMPS = _F["frame_index"]
assert (_SERVOS, _PULSES, _TIMINGS, _STAMPS, len(TELEMETRY_FIELDS)) == (16, 22, 28, 35, 39), (
    "tick() layout"
)


class Telemetry:
    """Ring buffers of the newest ``capacity`` ticks, one column per field.

    Written by one writer (``append``: the loop's thread), read from any thread, or from another
    process when the ring lives in shared memory (``buffer``: see :meth:`nbytes`). Reads never
    block the writer and never return a torn row: the header's write counter is the sequence
    number; a reader copies the rows it wants, reads the counter again and drops any row the
    writer may have been overwriting meanwhile. Rows come oldest first, as numpy copies.
    """

    #: int64 words before the rows: [rows written, clears, rows begun]
    _HEADER = 3

    def __init__(
        self,
        fields: tuple[str, ...] = TELEMETRY_FIELDS,
        capacity: int = 6000,
        *,
        buffer: Any = None,
    ) -> None:
        self.fields = fields
        self.index = {name: i for i, name in enumerate(fields)}
        self.capacity = capacity
        if buffer is None:
            buffer = bytearray(self.nbytes(len(fields), capacity))
        self._head = np.ndarray((self._HEADER,), np.int64, buffer)
        self._data = np.ndarray((capacity, len(fields)), np.float64, buffer, 8 * self._HEADER)

    @classmethod
    def nbytes(cls, n_fields: int, capacity: int) -> int:
        """The bytes a shared buffer for this many fields and rows needs."""
        return 8 * (cls._HEADER + n_fields * capacity)

    def __len__(self) -> int:
        return min(int(self._head[0]), self.capacity)

    @property
    def count(self) -> int:
        """Rows written since the last clear (including those overwritten)."""
        return int(self._head[0])

    def append(self, row: np.ndarray) -> None:
        n = int(self._head[0])
        self._head[2] = n + 1  # begun: a reader drops the row this one overwrites
        self._data[n % self.capacity] = row
        self._head[0] = n + 1  # published only now: a reader never counts a half-written row

    def clear(self) -> None:
        self._head[1] += 1
        self._head[0] = self._head[2] = 0

    def _rows(self, seconds: float | None) -> np.ndarray:
        cap = self.capacity
        for _attempt in range(100):
            clears, n = int(self._head[1]), int(self._head[0])
            first = max(0, n - cap)
            k = first % cap
            if first == 0:
                rows = self._data[:n].copy()
            else:
                rows = np.concatenate([self._data[k:], self._data[:k]])
            begun, cleared = int(self._head[2]), int(self._head[1]) != clears
            if cleared or begun < n:
                continue  # cleared meanwhile: read again
            # Rows begun during the copy overwrote the oldest ones (row i takes row i - cap's
            # slot): drop those, they may be torn.
            rows = rows[max(0, begun - cap - first) :]
            break
        else:  # pragma: no cover - a writer clearing in a tight loop
            rows = np.empty((0, len(self.fields)))
        if seconds is not None and len(rows):
            t = rows[:, 0]
            rows = rows[np.searchsorted(t, t[-1] - seconds, side="left") :]
        return rows

    def latest(self, seconds: float | None = None) -> dict[str, np.ndarray]:
        """Every field over the last ``seconds`` (all kept rows if None), as numpy copies."""
        rows = self._rows(seconds)
        return {name: rows[:, i] for i, name in enumerate(self.fields)}

    def series(self, name: str, seconds: float | None = None) -> np.ndarray:
        """One field over the last ``seconds``; KeyError naming the fields if unknown."""
        if name not in self.index:
            raise KeyError(f"no telemetry field {name!r}; fields: {', '.join(self.fields)}")
        return self._rows(seconds)[:, self.index[name]].copy()


class Recorder:
    """Writes each tick as one CSV row (the telemetry fields) and optionally frames to a video.

    Parameters
    ----------
    csv_path : path or None
        CSV output (header = :data:`TELEMETRY_FIELDS`); None writes no CSV.
    video_path : path, optional
        Frames go here (``.avi`` MJPG or ``.mp4`` mp4v), at ``fps``.
    """

    def __init__(
        self,
        csv_path,
        *,
        video_path=None,
        fps: float = 60.0,
        fields: tuple[str, ...] = TELEMETRY_FIELDS,
    ) -> None:
        self.csv_path = Path(csv_path) if csv_path is not None else None
        self._file = None
        self._csv = None
        if self.csv_path is not None:
            self._file = self.csv_path.open("w", newline="", encoding="utf-8")
            self._csv = csv.writer(self._file)
            self._csv.writerow(fields)
        # Times to the microsecond whatever their size (a driver's clock counts from boot);
        # everything else to six significant digits.
        self._formats = ["{:.6f}" if f.endswith("_s") else "{:.6g}" for f in fields]
        self.video_path = Path(video_path) if video_path else None
        self._fps = fps
        self._video: Any = None  # a cv2.VideoWriter once the first frame arrives
        self.rows = 0
        self.frames = 0

    def write(self, row: np.ndarray, frame_bgr: np.ndarray | None = None) -> None:
        if self._csv is not None:
            self._csv.writerow([fmt.format(v) for fmt, v in zip(self._formats, row)])
        self.rows += 1
        if frame_bgr is not None and self.video_path is not None:
            if self._video is None:
                self._video = self._open_video(frame_bgr.shape)
            self._video.write(frame_bgr)
            self.frames += 1

    def _open_video(self, shape):
        import cv2

        code = "mp4v" if self.video_path.suffix.lower() == ".mp4" else "MJPG"
        writer = cv2.VideoWriter(
            str(self.video_path), cv2.VideoWriter_fourcc(*code), self._fps, (shape[1], shape[0])
        )
        if not writer.isOpened():
            raise OSError(f"cannot write video {self.video_path} ({code})")
        return writer

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
        if self._video is not None:
            self._video.release()
            self._video = None


# -- the loop -------------------------------------------------------------------------------------


class LoopState(str, enum.Enum):
    IDLE = "idle"
    RUNNING = "running"
    FAULT = "fault"
    ESTOP = "e-stop"


#: How often a frame-synced tick looks again for a frame that is due (s).
FRAME_POLL_S = 0.001
#: How far after a late frame's arrival the synced ticks fall from then on (s).
FRAME_MARGIN_S = 0.001


@dataclass
class LoopConfig:
    """period_s: tick period. on_fault: "level" or "hold". ball_lost_frames: frames in a row
    without the ball before "ball lost". camera_timeout_s: no new frame this long is "camera
    lost". telemetry_s: seconds of telemetry kept. relative_rate: the controller gets the ball's
    velocity relative to a moving set point (the rate of the error, as a PD on the error
    wants: it tracks a trajectory without lag); for a fixed set point it is the ball's velocity.
    The telemetry always keeps the ball's own velocity. ball_limit_mm: a ball reported
    farther than this from the plate's centre (on either axis) is a sensor fault, not a
    position to chase. command_limit_deg: a controller's tilt (roll and pitch together) beyond
    this is a controller fault, not a command to clamp; None means 1.25 times the workspace's
    largest tilt (controllers are limited to its smallest, so only a broken one gets there).
    frame_sync: a tick that finds no new frame looks again every :data:`FRAME_POLL_S` for up
    to half a period (the frame is due any moment) instead of a whole period later, and the
    ticks then follow the frames' phase, :data:`FRAME_MARGIN_S` after them: a loop on its own
    clock at the camera's rate otherwise sits on the frames' arrival and, with any jitter,
    misses one now and then (a doubled period). The live loop syncs; experiments keep the
    fixed grid of ticks (the same results as ever)."""

    period_s: float = 0.01
    on_fault: str = "level"
    ball_lost_frames: int = 10
    camera_timeout_s: float = 0.5
    telemetry_s: float = 120.0
    relative_rate: bool = True
    ball_limit_mm: float = 1000.0
    command_limit_deg: float | None = None
    frame_sync: bool = False

    def __post_init__(self) -> None:
        if self.on_fault not in ("level", "hold"):
            raise ValueError(f"on_fault must be 'level' or 'hold', not {self.on_fault!r}")
        for name in ("period_s", "camera_timeout_s", "telemetry_s", "ball_limit_mm"):
            value = getattr(self, name)
            if not (_is_number(value) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be a positive finite number, not {value!r}")
        if self.period_s < 1e-4 or self.telemetry_s / self.period_s > 10_000_000:
            raise ValueError(
                f"period_s {self.period_s} s with telemetry_s {self.telemetry_s} s: too many "
                "ticks to keep (at most 10 kHz and 10 million rows)"
            )
        if not (isinstance(self.ball_lost_frames, int) and self.ball_lost_frames >= 1):
            raise ValueError(f"ball_lost_frames must be 1 or more, not {self.ball_lost_frames!r}")
        c = self.command_limit_deg
        if c is not None and not (_is_number(c) and math.isfinite(c) and c > 0):
            raise ValueError(f"command_limit_deg must be a positive number or None, not {c!r}")


class ControlLoop:
    """Sensor → estimator → controller → workspace clamp → IK → calibration → board, per tick.

    Parameters
    ----------
    sensor : Sensor
        :class:`VisionSensor` (camera or virtual camera) or :class:`IdealSensor`.
    board : ServoBoard
        Gets ``write_pulses(pulses_us)`` every tick that saw the ball.
    controller : Controller
        ``update(state, setpoint_mm, dt_s) -> TiltCommand``.
    estimator : Estimator
        ``update(t_s, x_mm, y_mm) -> BallState``.
    geometry, calibration : optional
        Default: the shipped geometry and its calibration.
    clock : WallClock or SimClock
        Default WallClock (real time).
    config : LoopConfig
    """

    state_changed = Signal(str, str)
    tick_done = Signal(int)
    fault_raised = Signal(str)

    def __init__(
        self,
        *,
        sensor: Sensor,
        board,
        controller,
        estimator,
        geometry: PlatformGeometry | None = None,
        calibration: ServoCalibrationSet | None = None,
        clock=None,
        config: LoopConfig | None = None,
        setpoint: tuple[float, float] | Callable = (0.0, 0.0),
    ) -> None:
        self.config = config or LoopConfig()
        self.geometry = geometry or PlatformGeometry.default()
        self.calibration = calibration or ServoCalibrationSet.for_geometry(self.geometry)
        self.solver = PoseSolver(self.geometry)
        self.workspace = _workspace(self.geometry)
        self._level_angles = self.solver.angles_deg(0.0, 0.0)
        self._workspace_max_deg = float(self.workspace.max_tilt_deg.max())
        self._command_limit_deg = self.config.command_limit_deg or 1.25 * self._workspace_max_deg
        self._heartbeat_timeout_s: float | None = None
        self._last_heartbeat_s = time.monotonic()
        #: Another process's E-STOP, read every tick (a flag in shared memory: no queue between
        #: the button and the board). A callable returning True when it is pressed, or None.
        self.estop_requested: Callable[[], bool] | None = None
        self._stage = ""
        self.sensor = sensor
        self.board = board
        self.estimator = estimator
        self.clock = clock or WallClock()
        self.controller: Any = None  # a control.Controller, set just below
        self.set_controller(controller)
        self.set_setpoint(setpoint)
        capacity = max(16, int(math.ceil(self.config.telemetry_s / self.config.period_s)))
        self.telemetry = Telemetry(TELEMETRY_FIELDS, capacity)
        self.recorder: Recorder | None = None
        self.recorder_error = ""  # why the recorder was dropped, if it failed
        self.state = LoopState.IDLE
        self.reason = ""
        self.ticks = 0
        self.last_frame = None
        self.last_detection = None
        self._row = np.zeros(len(TELEMETRY_FIELDS))
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._estop = threading.Event()
        self._thread: threading.Thread | None = None
        self._reset_run()

    # -- live changes ----------------------------------------------------------------------------
    def set_controller(self, controller) -> None:
        """Swap the controller (reset, and limited to the workspace's smallest tilt)."""
        limit = float(self.workspace.max_tilt_deg.min())
        try:
            controller.output_limit_deg = min(limit, controller.output_limit_deg or limit)
        except (AttributeError, TypeError):
            controller.output_limit_deg = limit
        controller.reset()
        self.controller = controller

    def set_setpoint(self, setpoint) -> None:
        """A fixed (x, y) in mm, a trajectory (``position(t_s) -> (x, y)``, as in
        :mod:`stewart_gui.core.control`) or a callable ``t_s -> (x, y)``."""
        if hasattr(setpoint, "position"):
            self._setpoint_fn = setpoint.position
        elif callable(setpoint):
            self._setpoint_fn = setpoint
        else:
            x, y = (float(v) for v in setpoint)
            self._setpoint_fn = lambda _t, _p=(x, y): _p

    def setpoint_at(self, t_s: float) -> tuple[float, float]:
        """The set point (mm) at time ``t_s``."""
        return self._setpoint_fn(t_s)

    def set_vision_config(self, config) -> None:
        """New vision settings (HSV range, plate size, ...): a new pipeline from the next frame."""
        from stewart_gui.core.vision import VisionPipeline

        self._vision_sensor().pipeline = VisionPipeline(config)

    def set_hsv_range(self, hsv) -> None:
        """Only the ball's colour range changes."""
        pipeline = self._vision_sensor().pipeline
        self.set_vision_config(dataclasses.replace(pipeline.config, ball=hsv))

    def _vision_sensor(self) -> VisionSensor:
        if not isinstance(self.sensor, VisionSensor):
            raise ValueError("this loop has no camera (ideal sensor): no vision settings to change")
        return self.sensor

    # -- running ----------------------------------------------------------------------------------
    def start(self) -> None:
        """Run on a new thread until stop(), estop() or a fault."""
        if self._thread is not None and self._thread.is_alive():
            return
        self._thread = threading.Thread(target=self.run, name="ControlLoop", daemon=True)
        self._thread.start()

    def stop(self, timeout_s: float = 2.0) -> None:
        """Stop after the current tick; the plate stays where it is; state IDLE."""
        self._stop.set()
        self._join(timeout_s)
        if self.state is LoopState.RUNNING:
            self._set_state(LoopState.IDLE, "stopped")

    def estop(self, timeout_s: float = 2.0) -> None:
        """Emergency stop: level the plate at once and stay in E-STOP until reset().

        Levels before waiting for the loop's thread to finish its tick (and again after, in
        case that tick wrote last); safe to call from any thread, any number of times.
        """
        self._estop.set()
        self._stop.set()
        self._level()
        self._join(timeout_s)
        self._level()
        self._set_state(LoopState.ESTOP, "emergency stop")

    def reset(self) -> None:
        """Leave FAULT or E-STOP for IDLE (the next start() begins a fresh run)."""
        self._join(2.0)
        self._estop.clear()
        self._set_state(LoopState.IDLE, "reset")

    def _join(self, timeout_s: float) -> None:
        t = self._thread
        if t is not None and t is not threading.current_thread():
            t.join(timeout_s)

    def run(self, duration_s: float | None = None, *, resume: bool = False) -> LoopState:
        """Tick at ``config.period_s`` until stopped, faulted, or ``duration_s`` of clock time.

        Blocks the caller; with a :class:`SimClock` it runs as fast as possible. Returns the
        final state. A run starts fresh (estimator and controller reset) unless ``resume``
        continues the previous one (an experiment pausing to push the ball).
        """
        if self._estop.is_set():
            return self.state
        self._stop.clear()
        if not resume:
            self._reset_run()
        self._last_heartbeat_s = time.monotonic()  # a run starts with the GUI's benefit of doubt
        self._set_state(LoopState.RUNNING, "running")
        period = self.config.period_s
        sync = self.config.frame_sync
        clock = self.clock
        try:
            t_next = clock.now()
            t_end = None if duration_s is None else t_next + duration_s
            waiting = False
            while not self._stop.is_set() and self.state is LoopState.RUNNING:
                if t_end is not None and t_next >= t_end - 1e-9:
                    break
                t_tick = clock.now()
                self.tick()
                if sync:
                    if self._no_frame and t_tick - t_next < period / 2:
                        waiting = True  # the frame is due: look again in a moment
                        clock.sleep_until(t_tick + FRAME_POLL_S)
                        continue
                    if waiting and not self._no_frame:
                        t_next = t_tick + FRAME_MARGIN_S  # follow the frames, just after them
                    waiting = False
                t_next += period
                now = clock.now()
                if t_next < now - period:  # fell behind (a slow tick): skip, don't burst
                    t_next = now
                clock.sleep_until(t_next)
        except Exception as exc:  # the clock, or a listener: still a fault, never a dead thread
            self._fault(f"loop failed: {type(exc).__name__}: {exc}")
        if self.state is LoopState.RUNNING:
            self._set_state(LoopState.IDLE, "finished" if not self._stop.is_set() else "stopped")
        return self.state

    def _reset_run(self) -> None:
        self._missed = 0
        self._last_seen_t: float | None = None
        self._last_control_t: float | None = None
        self._last_sp: tuple[float, float] | None = None
        self._started_t = self.clock.now()
        self.estimator.reset()
        self.controller.reset()

    # -- one tick ---------------------------------------------------------------------------------
    def tick(self) -> None:
        """One pass through the chain (the loop calls this; tests may too).

        Nothing escapes: any exception, a None, NaN or infinite value from any stage, a ball
        reported far off the plate or a command far beyond the workspace is a FAULT naming the
        stage, with the plate levelled (``on_fault="level"``). A non-finite value never reaches
        the estimator, the controller or the board.
        """
        self._stage = "camera lost"
        try:
            self._tick()
            if isinstance(self.sensor, VisionSensor) and not self._no_frame:
                self._stage = "vision failed"
                self.sensor.after_tick()
        except _Refused as exc:
            self._fault(str(exc))
        except Exception as exc:  # every stage inside the fault handling, never a dead thread
            self._fault(f"{self._stage}: {type(exc).__name__}: {exc}")

    def _tick(self) -> None:
        row = self._row
        perf = time.perf_counter
        cfg = self.config
        t0 = perf()
        self._no_frame = False
        if self.estop_requested is not None and self.estop_requested():
            self.estop()
            return
        if self._heartbeat_timeout_s is not None:
            silent = time.monotonic() - self._last_heartbeat_s
            if silent > self._heartbeat_timeout_s:
                raise _Refused(f"GUI not responding: no heartbeat for {silent:.2f} s")
        t_tick = self.clock.now()
        m = self.sensor.read()
        t1 = perf()
        now = self.clock.now()
        self._no_frame = m is None
        if m is None:
            since = now - (self._last_seen_t if self._last_seen_t is not None else self._started_t)
            if since > cfg.camera_timeout_s:
                raise _Refused(f"camera lost: no frame for {since:.2f} s")
            return
        self._stage = "sensor failed"
        t_s = _finite_float(m.t_s, "sensor failed: the measurement's time")
        stamp_s = t_s  # the row keeps the sensor's stamp (a fit aligns the clocks on it)
        if math.isfinite(m.control_t_s):
            t_s = m.control_t_s
        self._last_seen_t = now
        self.last_frame = m.frame
        self.last_detection = m.detection
        if m.ball_mm is None:
            self._missed += 1
            if self._missed >= cfg.ball_lost_frames:
                raise _Refused(f"ball lost: not seen in {self._missed} frames")
            return
        x, y = _finite_pair(m.ball_mm, "sensor failed: the ball position")
        if max(abs(x), abs(y)) > cfg.ball_limit_mm:
            raise _Refused(
                f"sensor failed: ball reported at ({x:.4g}, {y:.4g}) mm, more than "
                f"{cfg.ball_limit_mm:g} mm from the plate's centre"
            )
        self._missed = 0
        self._stage = "estimator failed"
        state = self.estimator.update(t_s, x, y)
        if state is None:
            raise _Refused("estimator failed: returned None")
        _finite_pair((state.x_mm, state.y_mm), "estimator failed: the position")
        _finite_pair((state.vx_mm_s, state.vy_mm_s), "estimator failed: the velocity")
        t2 = perf()
        self._stage = "setpoint failed"
        last = self._last_control_t
        dt = cfg.period_s if last is None else t_s - last
        if not (math.isfinite(dt) and dt > 0):
            dt = cfg.period_s  # a repeated or reordered timestamp: never a zero division
        sx, sy = _finite_pair(self._setpoint_fn(t_s), "setpoint failed: the set point")
        seen = state
        if cfg.relative_rate and self._last_sp is not None:
            vsx, vsy = (sx - self._last_sp[0]) / dt, (sy - self._last_sp[1]) / dt
            if vsx or vsy:
                seen = dataclasses.replace(
                    state, vx_mm_s=state.vx_mm_s - vsx, vy_mm_s=state.vy_mm_s - vsy
                )
        self._stage = "controller failed"
        cmd = self.controller.update(seen, (sx, sy), dt)
        if cmd is None:
            raise _Refused("controller failed: returned None")
        roll_cmd, pitch_cmd = _finite_pair(
            (cmd.roll_deg, cmd.pitch_deg), "controller failed: the tilt command"
        )
        if math.hypot(roll_cmd, pitch_cmd) > self._command_limit_deg:
            raise _Refused(
                f"controller failed: command roll {roll_cmd:.4g}°, pitch {pitch_cmd:.4g}° is far "
                f"beyond the workspace (at most {self._workspace_max_deg:.1f}°)"
            )
        # Only now, with every input checked, does the run's state move on.
        self._last_control_t = t_s
        self._last_sp = (sx, sy)
        t3 = perf()
        self._stage = "kinematics failed"
        roll, pitch, clamped = self.workspace.clamp_fast(roll_cmd, pitch_cmd)
        solver = self.solver
        angles = solver.angles_list(roll, pitch)
        reachable = solver.reachable(angles)
        shrinks = 0
        while not reachable and (abs(roll) + abs(pitch)) > 1e-3 and shrinks < _MAX_SHRINK:
            roll, pitch, clamped = 0.9 * roll, 0.9 * pitch, True
            angles = solver.angles_list(roll, pitch)
            reachable = solver.reachable(angles)
            shrinks += 1
        if not reachable:
            raise _Refused(
                f"kinematics failed: no reachable pose toward roll {roll_cmd:.3g}°, "
                f"pitch {pitch_cmd:.3g}°"
            )
        self._stage = "calibration failed"
        # servo by servo in plain floats: for six values, cheaper than the vectorised set
        pulses = np.array([s.angle_to_pulse(a)[0] for s, a in zip(self.calibration.servos, angles)])
        if len(pulses) != len(angles) or not np.all(np.isfinite(pulses)):
            raise _Refused(f"calibration failed: pulses {pulses.tolist()} µs")
        t4 = perf()
        self._stage = "board lost"
        if self._estop.is_set() or (self.estop_requested is not None and self.estop_requested()):
            return  # E-STOP pressed during this tick: only the level pose goes out now
        self.board.write_pulses(pulses)
        t_sent = self.clock.now()
        if isinstance(self.sensor, VisionSensor):  # a round plate's tilt for the next frame
            self.sensor.tilt_deg = (roll, pitch)
        t5 = perf()
        self._stage = "telemetry failed"
        # One slice assignment per block, in TELEMETRY_FIELDS order (checked at import).
        row[:_SERVOS] = (
            stamp_s,
            dt,
            1.0,
            state.x_mm,
            state.y_mm,
            state.vx_mm_s,
            state.vy_mm_s,
            sx,
            sy,
            sx - x,
            sy - y,
            roll_cmd,
            pitch_cmd,
            roll,
            pitch,
            clamped,
        )
        row[_SERVOS:_PULSES] = angles
        row[_PULSES:_TIMINGS] = pulses
        timings = getattr(m.detection, "timings_ms", None) if m.detection is not None else None
        vision = float(timings.get("total", 0.0)) if isinstance(timings, dict) else 0.0
        row[_TIMINGS:_STAMPS] = (
            (t1 - t0) * 1e3,
            vision,
            (t2 - t1) * 1e3,
            (t3 - t2) * 1e3,
            (t4 - t3) * 1e3,
            (t5 - t4) * 1e3,
            (t5 - t0) * 1e3,
        )
        row[_STAMPS:] = (
            getattr(m.frame, "index", math.nan),
            getattr(m.frame, "capture_s", math.nan),
            t_tick,
            t_sent,
        )
        self.telemetry.append(row)
        if self.recorder is not None:
            frame = getattr(m.frame, "image_bgr", None) if m.frame is not None else None
            try:
                self.recorder.write(row, frame)
            except Exception as exc:  # a full disk stops the recording, never the control
                self.recorder = None
                self.recorder_error = f"recording stopped: {exc}"
        self.ticks += 1
        if len(self.tick_done):  # emitting costs microseconds even with no one listening
            self._stage = "tick_done handler failed"
            self.tick_done.emit(self.ticks)

    # -- GUI heartbeat ----------------------------------------------------------------------------
    def watch_heartbeat(self, timeout_s: float | None) -> None:
        """Fault (level and hold) when :meth:`heartbeat` is not called for ``timeout_s`` of
        real time while the loop runs; None stops watching.

        The GUI feeds it from a QTimer when the loop drives hardware: a frozen GUI thread can
        then neither show the plate nor stop it, so the loop levels it on its own.
        """
        if timeout_s is not None and not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"heartbeat timeout must be a positive number of s, not {timeout_s}")
        self._last_heartbeat_s = time.monotonic()
        self._heartbeat_timeout_s = timeout_s

    def heartbeat(self) -> None:
        """The GUI is alive (call it from the GUI thread, e.g. every 100 ms)."""
        self._last_heartbeat_s = time.monotonic()

    # -- faults -----------------------------------------------------------------------------------
    def _fault(self, reason: str) -> None:
        """Level (or hold), FAULT with the reason, tell the listeners; never raises."""
        if self.config.on_fault == "level" or self._estop.is_set():
            self._level()
        if self._estop.is_set():
            return  # an E-STOP came in meanwhile: it has the last word
        self._set_state(LoopState.FAULT, reason)
        try:
            self.fault_raised.emit(reason)
        except Exception:  # a listener that fails must not undo the fault
            traceback.print_exc()

    def _level(self) -> None:
        """Best effort, never raises: the level pose's pulses, or the board's own neutral."""
        try:
            pulses = self.calibration.angles_to_pulses(self._level_angles).pulses_us
            self.board.write_pulses(pulses)
        except Exception:
            try:
                self.board.neutral()
            except Exception:
                pass  # the board is gone: nothing more we can do from here

    def _set_state(self, state: LoopState, reason: str) -> None:
        with self._lock:
            changed = state is not self.state or reason != self.reason
            self.state, self.reason = state, reason
        if changed:
            try:
                self.state_changed.emit(state.value, reason)
            except Exception:  # a listener that fails must not stop the loop changing state
                traceback.print_exc()


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


class _Refused(Exception):
    """A tick stopped by a check; the message is the fault's whole reason."""


_MAX_SHRINK = 200  # 0.9**200 of any clamped tilt is below 1e-3 degrees


def _finite_float(value: Any, what: str) -> float:
    try:
        out = float(value)
    except (TypeError, ValueError, OverflowError):
        raise _Refused(f"{what} is {value!r}, not a number") from None
    if not math.isfinite(out):
        raise _Refused(f"{what} is {out}")
    return out


def _finite_pair(value: Any, what: str) -> tuple[float, float]:
    """Two finite floats from ``value`` (a pair), else _Refused saying what it was."""
    try:
        a, b = value
    except (TypeError, ValueError):
        raise _Refused(f"{what} is {value!r}, not two numbers") from None
    return _finite_float(a, what), _finite_float(b, what)


@functools.lru_cache(maxsize=8)
def _workspace(geometry: PlatformGeometry) -> TiltWorkspace:
    """The tabulated workspace, computed once per geometry (it takes a good fraction of a
    second, and every experiment run builds a loop)."""
    return TiltWorkspace(geometry)
