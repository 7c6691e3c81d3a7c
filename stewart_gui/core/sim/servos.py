"""Simulated hobby servos: rate limit, first-order lag, dead band, resolution, travel limits.

One :class:`ServoBank` models six servos at once with numpy (no per-step allocation). Each step
the command is quantised to the servo's resolution; a servo whose error is inside the dead band
does not move; otherwise it follows a first-order lag toward the command, and no step is larger
than the speed rating allows (``60° / speed_s_per_60deg`` per second; ``load_slowdown`` of that
lost on moves that lift the plate, the horn turning up, as a loaded servo's speed falls along
its torque-speed line). Backlash: the horn (``angles_deg``) follows the motor only once the
motor has taken up the gear's play, ``backlash_deg`` wide.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass
class ServoSpec:
    """One servo's dynamics.

    speed_s_per_60deg: the data sheet's speed (0.17 s/60° is a common hobby servo).
    lag_s: time constant of the first-order lag of its position loop.
    dead_band_deg: errors smaller than this leave the servo where it is.
    resolution_deg: the smallest step of its command (the pulse resolution, as an angle).
    backlash_deg: play between motor and horn (0: none). load_slowdown: fraction of the speed
    lost when lifting the plate (0: none; 0.3 lifts at 70 % of the rated speed).
    """

    speed_s_per_60deg: float = 0.17
    lag_s: float = 0.02
    dead_band_deg: float = 0.2
    resolution_deg: float = 0.1
    backlash_deg: float = 0.0
    load_slowdown: float = 0.0

    @property
    def max_rate_deg_s(self) -> float:
        return 60.0 / self.speed_s_per_60deg


class ServoBank:
    """Six (or n) servos with the same :class:`ServoSpec` and per-servo travel limits.

    Parameters
    ----------
    spec : ServoSpec
        Dynamics shared by the servos.
    min_deg, max_deg : array_like
        Travel limits per servo (the horns stop there).
    initial_deg : array_like
        Starting angles.
    """

    def __init__(self, spec: ServoSpec, min_deg, max_deg, initial_deg) -> None:
        self.spec = spec
        self.min_deg = np.asarray(min_deg, dtype=float).copy()
        self.max_deg = np.asarray(max_deg, dtype=float).copy()
        self.angles_deg = np.clip(np.asarray(initial_deg, dtype=float), self.min_deg, self.max_deg)
        self.command_deg = self.angles_deg.copy()
        self.motor_deg = self.angles_deg.copy()  # the motor's side of the gear play
        self._err = np.empty_like(self.angles_deg)
        self._move = np.empty_like(self.angles_deg)
        self.moving = False
        self._settled_on: list[float] | None = None  # the command the servos came to rest on

    def command(self, angles_deg) -> None:
        """Set the commanded angles (clipped to the travel limits, quantised to the resolution)."""
        # np.maximum/np.minimum: what np.clip does, without its Python wrapper's cost
        np.maximum(angles_deg, self.min_deg, out=self.command_deg)
        np.minimum(self.command_deg, self.max_deg, out=self.command_deg)
        res = self.spec.resolution_deg
        if res > 0.0:
            np.divide(self.command_deg, res, out=self.command_deg)
            np.round(self.command_deg, out=self.command_deg)
            np.multiply(self.command_deg, res, out=self.command_deg)

    def reset(self, angles_deg) -> None:
        """Put every servo at ``angles_deg`` at rest, commanded there."""
        np.clip(angles_deg, self.min_deg, self.max_deg, out=self.angles_deg)
        self.command_deg[:] = self.angles_deg
        self.motor_deg[:] = self.angles_deg
        self.moving = False

    def step(self, dt_s: float) -> np.ndarray:
        """Advance by ``dt_s``; returns the actual angles (a view, do not keep it)."""
        command = self.command_deg.tolist()  # comparing lists of six beats np.array_equal
        if not self.moving and self._settled_on == command:
            return self.angles_deg  # at rest on an unchanged command: nothing to do
        spec = self.spec
        err, move = self._err, self._move
        motor = self.motor_deg
        np.subtract(self.command_deg, motor, out=err)
        gain = 1.0 - math.exp(-dt_s / spec.lag_s) if spec.lag_s > 0.0 else 1.0
        np.multiply(err, gain, out=move)
        limit = spec.max_rate_deg_s * dt_s
        up = limit * (1.0 - spec.load_slowdown)
        np.minimum(np.maximum(move, -limit, out=move), up, out=move)
        move[np.abs(err) <= spec.dead_band_deg] = 0.0
        self.moving = bool(move.any())
        if self.moving:
            motor += move
            half = 0.5 * spec.backlash_deg
            if half > 0.0:  # the horn is pushed only by the side of the play the motor is on
                np.clip(self.angles_deg, motor - half, motor + half, out=self.angles_deg)
            else:
                self.angles_deg[:] = motor
            self._settled_on = None
        else:
            self._settled_on = command
        return self.angles_deg
