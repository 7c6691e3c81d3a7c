"""The rig a loop closes around, and the one factory that assembles a loop on it.

A :class:`Rig` is what the loop needs from the world: a frame source, a servo board, a clock, the
camera's frame rate, the servo calibration, and the plate's actual pose when something knows it
(the simulator does; a real platform does not). :class:`SimulatedRig` is the simulator alone;
:class:`HardwareRig` is a real camera and board, where the simulator may stand in for either
one that is missing. Nothing else asks "is this the simulator?": it asks the rig.

:func:`build_loop` is the only place a :class:`~stewart_gui.core.loop.ControlLoop` is put
together; the station (GUI), the experiments and the CLI all call it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any, Protocol, runtime_checkable

from stewart_gui.core.geometry import PlatformGeometry, Pose
from stewart_gui.core.loop import ControlLoop, IdealSensor, LoopConfig, VisionSensor, WallClock
from stewart_gui.core.servo import ServoCalibrationSet
from stewart_gui.core.sim.rig import SimConfig, SimRig

#: The frame rate assumed for a real camera that does not say (the loop ticks once per frame).
DEFAULT_CAMERA_FPS = 60.0


@runtime_checkable
class Rig(Protocol):
    """What a control loop closes around (simulated or real).

    Attributes
    ----------
    source : FrameSource
        Where frames come from.
    board : ServoBoard
        Where pulses go.
    clock : WallClock or SimClock
        The loop's and the devices' time.
    frame_rate_hz : float
        Frames per second the source delivers (the loop ticks once per frame).
    camera_latency_s : float
        How old a frame is when it arrives, when known (0 when not).
    calibration : ServoCalibrationSet
        Angle to pulse for this rig's servos.
    geometry : PlatformGeometry
    simulator : SimRig or None
        The simulator when it is part of this rig (it takes the ball placing and pushing).
    """

    source: Any
    board: Any
    clock: Any
    calibration: ServoCalibrationSet
    geometry: PlatformGeometry
    simulator: SimRig | None

    @property
    def frame_rate_hz(self) -> float: ...

    @property
    def camera_latency_s(self) -> float: ...

    def actual_pose(self) -> Pose | None:
        """The plate's real pose now, or None when nothing measures it (real hardware)."""
        ...

    def vision_hints(self) -> dict[str, Any]:
        """What the rig knows about its camera for the vision pipeline (``VisionConfig``
        fields, e.g. ``camera_focal_px`` and ``ball_diameter_mm``); {} when nothing."""
        ...

    def close(self) -> None:
        """Release the source and the board (each once)."""
        ...


def _sim_pose(sim: SimRig) -> Pose:
    roll, pitch = sim.tilt_deg
    return Pose(roll=float(roll), pitch=float(pitch))


def _sim_hints(sim: SimRig) -> dict[str, Any]:
    return {
        "camera_focal_px": float(sim.camera.focal_px),
        "ball_diameter_mm": 2.0 * float(sim.plant.config.ball.radius_mm),
    }


def _sim_latency_s(sim: SimRig) -> float:
    return sim.latency_s


class SimulatedRig:
    """The simulator as a whole rig: it is its own frame source and servo board.

    Parameters
    ----------
    simulator : SimRig
    calibration : ServoCalibrationSet, optional
        The calibration the loop converts angles with (default: the simulator's own; a user's
        trims make the simulated servos move as a trimmed real servo would).
    """

    def __init__(self, simulator: SimRig, calibration: ServoCalibrationSet | None = None) -> None:
        self.simulator: SimRig | None = simulator
        self.source: Any = simulator
        self.board: Any = simulator
        self.clock: Any = simulator.clock
        self._sim = simulator
        self.geometry = simulator.geometry
        self.calibration = calibration or simulator.calibration

    @property
    def frame_rate_hz(self) -> float:
        return float(self._sim.config.camera.fps)

    @property
    def camera_latency_s(self) -> float:
        return _sim_latency_s(self._sim)

    def actual_pose(self) -> Pose | None:
        return _sim_pose(self._sim)

    def vision_hints(self) -> dict[str, Any]:
        return _sim_hints(self._sim)

    def close(self) -> None:
        self._sim.close()


class HardwareRig:
    """A real camera and a real board; the simulator may stand in for one of them.

    Parameters
    ----------
    source : FrameSource
        An opened source (or ``simulator``).
    board : ServoBoard
        A board (connected at start), or ``simulator``.
    geometry, calibration
        The platform and its servos' calibration.
    simulator : SimRig, optional
        The simulator standing in for the source or the board (it must be one of them).
    frame_rate_hz : float
        The camera's frame rate (the simulator's when it is the source).
    camera_latency_s : float
        The real camera's latency, glass to software (a fitted rig's, ``stewart-gui fit
        --apply``; 0 when unknown); the simulator's own when it is the source.
    """

    def __init__(
        self,
        source,
        board,
        *,
        geometry: PlatformGeometry,
        calibration: ServoCalibrationSet,
        simulator: SimRig | None = None,
        frame_rate_hz: float = DEFAULT_CAMERA_FPS,
        camera_latency_s: float = 0.0,
    ) -> None:
        if not (math.isfinite(camera_latency_s) and 0.0 <= camera_latency_s <= 1.0):
            raise ValueError(f"camera latency must be 0-1 s, not {camera_latency_s!r}")
        if simulator is not None and simulator is not source and simulator is not board:
            raise ValueError(
                "the simulator of a hardware rig must stand in for its source or board"
            )
        self.source: Any = source
        self.board: Any = board
        self.simulator: SimRig | None = simulator
        self.geometry = geometry
        self.calibration = calibration
        self.clock: Any = simulator.clock if simulator is not None else WallClock()
        self._frame_rate_hz = float(frame_rate_hz)
        self._camera_latency_s = float(camera_latency_s)

    @property
    def frame_rate_hz(self) -> float:
        if self.simulator is not None and self.source is self.simulator:
            return float(self.simulator.config.camera.fps)
        return self._frame_rate_hz

    @property
    def camera_latency_s(self) -> float:
        if self.simulator is not None and self.source is self.simulator:
            return _sim_latency_s(self.simulator)
        return self._camera_latency_s

    def actual_pose(self) -> Pose | None:
        if self.simulator is not None and self.board is self.simulator:
            return _sim_pose(self.simulator)
        return None

    def vision_hints(self) -> dict[str, Any]:
        if self.simulator is not None and self.source is self.simulator:
            return _sim_hints(self.simulator)
        return {}

    def close(self) -> None:
        """Close each device once; a device failing to close is reported, never raised."""
        for device in {id(d): d for d in (self.source, self.board) if d is not None}.values():
            try:
                device.close()
            except Exception as exc:  # closing must never stop the window from closing
                print(f"stewart-gui: closing {type(device).__name__}: {exc}")


# -- what a compensating controller is told of a rig -----------------------------------------
def controller_facts(rig: Rig, *, camera: bool = True):
    """What a controller may know of ``rig`` (:class:`~stewart_gui.core.control.RigFacts`):
    the simulator's own where it is the camera and the board; else the camera's latency and
    frame rate as the rig says (a fitted rig's; stamped on arrival) and the servos the
    simulator's when it is the board (a real board's: the default lag, no play, rate unknown).
    ``camera`` False: the loop reads the simulator's true ball (no latency, no waiting)."""
    from stewart_gui.core.control import RigFacts

    sim = rig.simulator
    if sim is not None and rig.source is sim and rig.board is sim:
        return RigFacts.from_sim_config(sim.config, camera=camera)
    if sim is not None and rig.board is sim:  # a real camera: its timing, the twin's servos
        servos = dataclasses.asdict(RigFacts.from_sim_config(sim.config, camera=False))
        lag = servos.pop("delay_s")  # with no camera the delay is the servos' lag alone
        del servos["stamp_lag_s"], servos["level_roll_deg"], servos["level_pitch_deg"]
        return RigFacts.timing(
            rig.camera_latency_s, rig.frame_rate_hz, on_arrival=True, servo_lag_s=lag, **servos
        )
    on_arrival = sim is None or sim.config.timing.timestamp == "arrival"  # sim: the camera
    return RigFacts.timing(rig.camera_latency_s, rig.frame_rate_hz, on_arrival=on_arrival)


def sim_config(
    *,
    ball: str = "ping-pong",
    rim: bool = True,
    plate_size_mm: float = 300.0,
    servo_s_per_60deg: float = 0.17,
    fps: float = 60.0,
    latency_frames: int = 1,
    noise_sigma: float = 3.0,
    seed: int = 0,
) -> SimConfig:
    """The simulator's configuration from the knobs the GUI and the experiments expose."""
    from stewart_gui.core.sim.camera import CameraConfig
    from stewart_gui.core.sim.plant import PlantConfig, ball_spec
    from stewart_gui.core.sim.servos import ServoSpec

    return SimConfig(
        plant=PlantConfig(ball=ball_spec(ball), rim=rim, plate_size_mm=plate_size_mm),
        servo=ServoSpec(speed_s_per_60deg=servo_s_per_60deg),
        camera=CameraConfig(fps=fps, latency_frames=latency_frames, noise_sigma=noise_sigma),
        seed=seed,
    )


def make_simulator(
    config: SimConfig, *, geometry: PlatformGeometry | None = None, clock=None
) -> SimRig:
    """A connected simulator with its virtual camera open."""
    sim = SimRig(config, geometry=geometry, clock=clock)
    sim.connect()
    sim.open()
    return sim


def build_loop(
    rig: Rig,
    controller,
    *,
    estimator,
    vision_config=None,
    ideal_sensor: bool = False,
    period_s: float | None = None,
    telemetry_s: float = 120.0,
    setpoint=(0.0, 0.0),
    frame_sync: bool = False,
) -> ControlLoop:
    """The control loop closed around ``rig`` (the one place a loop is assembled).

    Parameters
    ----------
    rig : Rig
    controller : Controller
    estimator : Estimator
    vision_config : VisionConfig, optional
        The loop's own pipeline's configuration (copied); default: the defaults with the rig's
        camera hints (:meth:`Rig.vision_hints`). Not used with ``ideal_sensor``.
    ideal_sensor : bool
        Read the simulator's true ball position instead of its camera (experiments).
    period_s : float, optional
        Tick period; default one tick per camera frame.
    telemetry_s : float
        Seconds of telemetry kept.
    setpoint : tuple or trajectory
    frame_sync : bool
        The ticks follow the camera's frames (the live loop; :class:`LoopConfig`).
    """
    if ideal_sensor:
        if rig.simulator is None:
            raise ValueError("an ideal sensor needs the simulator (it reads the true ball)")
        sensor: Any = IdealSensor(rig.simulator)
    else:
        from stewart_gui.core.vision import VisionConfig, VisionPipeline

        if vision_config is not None:
            config = dataclasses.replace(vision_config)
        else:
            config = VisionConfig(**rig.vision_hints())
        sensor = VisionSensor(rig.source, VisionPipeline(config))
    period = period_s if period_s is not None else 1.0 / rig.frame_rate_hz
    return ControlLoop(
        sensor=sensor,
        board=rig.board,
        controller=controller,
        estimator=estimator,
        geometry=rig.geometry,
        calibration=rig.calibration,
        clock=rig.clock,
        config=LoopConfig(period_s=period, telemetry_s=telemetry_s, frame_sync=frame_sync),
        setpoint=setpoint,
    )
