"""Fault injection for the loop's tests and soak: real stages wrapped so that, when armed, one
call misbehaves in a chosen way (a NaN, a None, an exception, a huge value...).

Every wrapper passes through to the real part (the simulator, the real estimator and PID) until
a fault of its stage is armed; the fault fires once.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from stewart_gui.core.boards import BoardDisconnected, BoardError
from stewart_gui.core.loop import Measurement

#: every kind of fault, by stage
FAULT_KINDS = (
    "sensor-raise",
    "sensor-nan",
    "sensor-inf",
    "sensor-huge",
    "sensor-not-a-pair",
    "sensor-time-nan",
    "sensor-ball-none",  # the ball not seen for ball_lost_frames frames ("ball lost")
    "estimator-raise",
    "estimator-none",
    "estimator-nan",
    "estimator-inf-velocity",
    "setpoint-raise",
    "setpoint-none",
    "setpoint-nan",
    "controller-raise",
    "controller-none",
    "controller-nan",
    "controller-inf",
    "controller-huge",
    "board-raise",
    "board-lost",
    "board-value-error",
    "tilt-unreachable",  # the plate driven into servo angles no pose matches, then a fault
)


class FaultPlan:
    """Which fault fires next (one at a time) and how many fired."""

    def __init__(self) -> None:
        self.armed: str | None = None
        self.fired: list[str] = []
        self._repeat = 0

    def arm(self, kind: str) -> None:
        if kind not in FAULT_KINDS:
            raise ValueError(kind)
        self.armed = kind
        self._repeat = 10 if kind == "sensor-ball-none" else 1  # ball_lost_frames

    def take(self, stage: str) -> str | None:
        """The armed fault if it belongs to ``stage`` (consumed), else None."""
        kind = self.armed
        if kind is None or not kind.startswith(stage + "-"):
            return None
        self._repeat -= 1
        if self._repeat <= 0:
            self.armed = None
            self.fired.append(kind)
        return kind


class FaultySensor:
    def __init__(self, inner, plan: FaultPlan) -> None:
        self.inner, self.plan = inner, plan

    def read(self):
        m = self.inner.read()
        if m is None:
            return None
        kind = self.plan.take("sensor")
        if kind is None:
            return m
        if kind == "sensor-raise":
            raise OSError("camera unplugged (injected)")
        bad = {
            "sensor-nan": (math.nan, 0.0),
            "sensor-inf": (0.0, math.inf),
            "sensor-huge": (1e9, 0.0),
            "sensor-not-a-pair": "far away",
            "sensor-ball-none": None,
        }
        if kind == "sensor-time-nan":
            return Measurement(math.nan, m.ball_mm)
        return Measurement(m.t_s, bad[kind])


class FaultyEstimator:
    def __init__(self, inner, plan: FaultPlan) -> None:
        self.inner, self.plan = inner, plan

    def reset(self) -> None:
        self.inner.reset()

    def update(self, t_s, x_mm, y_mm):
        for v in (t_s, x_mm, y_mm):  # the loop promised: nothing but finite numbers get here
            assert isinstance(v, float) and math.isfinite(v), v
        state = self.inner.update(t_s, x_mm, y_mm)
        kind = self.plan.take("estimator")
        if kind == "estimator-raise":
            raise ZeroDivisionError("estimator broke (injected)")
        if kind == "estimator-none":
            return None
        if kind == "estimator-nan":
            return dataclasses.replace(state, x_mm=math.nan)
        if kind == "estimator-inf-velocity":
            return dataclasses.replace(state, vy_mm_s=-math.inf)
        return state


class FaultySetpoint:
    def __init__(self, plan: FaultPlan, point=(0.0, 0.0)) -> None:
        self.plan, self.point = plan, point

    def __call__(self, t_s):
        kind = self.plan.take("setpoint")
        if kind == "setpoint-raise":
            raise KeyError("trajectory broke (injected)")
        if kind == "setpoint-none":
            return None
        if kind == "setpoint-nan":
            return (math.nan, 0.0)
        return self.point


class FaultyController:
    def __init__(self, inner, plan: FaultPlan) -> None:
        self.inner, self.plan = inner, plan

    @property
    def output_limit_deg(self):
        return self.inner.output_limit_deg

    @output_limit_deg.setter
    def output_limit_deg(self, value):
        self.inner.output_limit_deg = value

    def reset(self) -> None:
        self.inner.reset()

    def update(self, state, setpoint_mm, dt_s):
        values = (state.x_mm, state.y_mm, state.vx_mm_s, state.vy_mm_s, *setpoint_mm, dt_s)
        assert all(math.isfinite(v) for v in values), values  # never a NaN to an integrator
        assert dt_s > 0, dt_s
        cmd = self.inner.update(state, setpoint_mm, dt_s)
        kind = self.plan.take("controller")
        if kind == "controller-raise":
            raise RuntimeError("controller broke (injected)")
        if kind == "controller-none":
            return None
        if kind == "controller-nan":
            return dataclasses.replace(cmd, roll_deg=math.nan)
        if kind == "controller-inf":
            return dataclasses.replace(cmd, pitch_deg=math.inf)
        if kind == "controller-huge":
            return dataclasses.replace(cmd, roll_deg=1e6)
        return cmd


class FaultyBoard:
    """The simulator as the loop's board, with one write going wrong when armed.

    ``tilt-unreachable`` first drives the simulated servos to angles no plate pose matches (the
    plate as a glitching board would leave it), then fails that write: the loop must level a
    plate that was jammed.
    """

    def __init__(self, rig, plan: FaultPlan) -> None:
        self.rig, self.plan = rig, plan
        self.sent = 0
        self.jammed_tilt_deg = (0.0, 0.0)

    @property
    def connected(self) -> bool:
        return self.rig.connected

    def connect(self):
        return self.rig.connect()

    def neutral(self) -> None:
        self.rig.neutral()

    def close(self) -> None:
        self.rig.close()

    def read_status(self):
        return self.rig.read_status()

    def write_pulses(self, pulses_us) -> None:
        pulses = np.asarray(pulses_us, dtype=float)
        assert pulses.shape == (6,) and np.all(np.isfinite(pulses)), pulses
        kind = self.plan.take("board") or self.plan.take("tilt")
        if kind == "board-raise":
            raise BoardError("no acknowledgement (injected)")
        if kind == "board-lost":
            raise BoardDisconnected("cable pulled (injected)")
        if kind == "board-value-error":
            raise ValueError("driver bug (injected)")
        if kind == "tilt-unreachable":
            jam = np.array([70.0, 70.0, 0.0, 0.0, -70.0, -70.0])
            self.rig.write_pulses(self.rig.calibration.angles_to_pulses(jam).pulses_us)
            clock = self.rig.clock  # a SimClock: the write hangs 0.5 s, the servos get there
            clock.sleep_until(clock.now() + 0.5)
            self.rig.advance_to(clock.now())
            self.jammed_tilt_deg = self.rig.tilt_deg
            raise BoardError("servo driver glitch (injected)")
        self.rig.write_pulses(pulses)
        self.sent += 1


def plate_level(rig, tol_deg: float = 0.5) -> bool:
    roll, pitch = rig.tilt_deg
    return abs(roll) < tol_deg and abs(pitch) < tol_deg
