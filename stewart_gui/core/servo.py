"""Per-servo calibration: horn angle (degrees) to pulse width (µs) and back, with limits.

pulse_us = neutral_us + direction · (angle_deg + trim_deg) · us_per_deg

``direction`` is +1 or −1: the two servos of a pair are mirror images, so the same horn lift
turns them opposite ways. A pulse outside [min_us, max_us] is clamped and reported, never sent.

The limits themselves must lie in the absolute band ``range_us`` (500–2500 µs, what hobby
servos and every board here accept): a calibration saying ``max_us = 4000`` (or inf) is refused.
A user who knows their servos take more widens the band on purpose, in the ``[calibration]``
table: ``range_us = [400, 2600]`` (never past :data:`HARD_RANGE_US`).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from stewart_gui.core.geometry import (
    N_LEGS,
    PlatformGeometry,
    finite_number,
    parse_toml_file,
    short_repr,
)


class CalibrationError(ValueError):
    """A calibration that cannot be used; the message names the servo and the field."""


#: the absolute pulse band a calibration's limits must lie in, unless widened on purpose
DEFAULT_RANGE_US = (500.0, 2500.0)
#: no widening goes past this (the Maestro's 14-bit quarter-µs targets end at 4095.75 µs)
HARD_RANGE_US = (100.0, 4000.0)
MAX_US_PER_DEG = 100.0
MAX_TRIM_DEG = 90.0


_number = finite_number


@dataclass(frozen=True)
class ServoCalibration:
    """One servo's angle-to-pulse map and its pulse limits (µs)."""

    neutral_us: float = 1500.0
    us_per_deg: float = 11.11
    direction: int = 1
    trim_deg: float = 0.0
    min_us: float = 700.0
    max_us: float = 2300.0
    range_us: tuple[float, float] = DEFAULT_RANGE_US

    def __post_init__(self) -> None:
        if isinstance(self.direction, bool) or self.direction not in (1, -1):
            raise CalibrationError(f"direction must be 1 or -1, got {self.direction!r}")
        for name in ("neutral_us", "us_per_deg", "trim_deg", "min_us", "max_us"):
            if not _number(getattr(self, name)):
                raise CalibrationError(
                    f"{name} must be a finite number, got {getattr(self, name)!r}"
                )
        if not 0 < self.us_per_deg <= MAX_US_PER_DEG:
            raise CalibrationError(
                f"us_per_deg must be within 0..{MAX_US_PER_DEG:g}, got {self.us_per_deg!r}"
            )
        if abs(self.trim_deg) > MAX_TRIM_DEG:
            raise CalibrationError(
                f"trim_deg must be within ±{MAX_TRIM_DEG:g}°, got {self.trim_deg}"
            )
        lo, hi = _check_range(self.range_us)
        object.__setattr__(self, "range_us", (lo, hi))
        if not (lo <= self.min_us <= self.neutral_us <= self.max_us <= hi):
            widen = (
                " (widen range_us in the [calibration] table only if your servos take it)"
                if (lo, hi) == DEFAULT_RANGE_US
                else ""
            )
            raise CalibrationError(
                f"need {lo:g} <= min_us <= neutral_us <= max_us <= {hi:g} µs, got "
                f"{self.min_us}, {self.neutral_us}, {self.max_us}{widen}"
            )

    def angle_to_pulse(self, angle_deg: float) -> tuple[float, bool]:
        """(pulse µs within limits, whether it had to be clamped). NaN angles give neutral."""
        if not math.isfinite(angle_deg):
            return self.neutral_us, True
        pulse = self.neutral_us + self.direction * (angle_deg + self.trim_deg) * self.us_per_deg
        clamped = min(max(pulse, self.min_us), self.max_us)
        return clamped, clamped != pulse

    def pulse_to_angle(self, pulse_us: float) -> float:
        return (pulse_us - self.neutral_us) / (self.direction * self.us_per_deg) - self.trim_deg


@dataclass(frozen=True)
class PulseCommand:
    """Six pulse widths (µs, all within limits) and which of them were clamped."""

    pulses_us: np.ndarray
    clamped: np.ndarray

    @property
    def any_clamped(self) -> bool:
        return bool(np.any(self.clamped))


_FIELDS = ("neutral_us", "us_per_deg", "direction", "trim_deg", "min_us", "max_us")


def _check_range(value: Any) -> tuple[float, float]:
    """``range_us`` as two floats inside :data:`HARD_RANGE_US`, low first."""
    if not (isinstance(value, (list, tuple)) and len(value) == 2 and all(map(_number, value))):
        raise CalibrationError(f"range_us must be two numbers [low, high] in µs, got {value!r}")
    lo, hi = float(value[0]), float(value[1])
    if not HARD_RANGE_US[0] <= lo < hi <= HARD_RANGE_US[1]:
        raise CalibrationError(
            f"range_us [{lo:g}, {hi:g}] must lie within {HARD_RANGE_US[0]:g}..{HARD_RANGE_US[1]:g}"
            " µs, low below high"
        )
    return lo, hi


class ServoCalibrationSet:
    """Calibrations of the six servos, vectorised for the control loop."""

    # One array per field of _FIELDS (six values each), set by _refresh().
    _neutral_us: np.ndarray
    _us_per_deg: np.ndarray
    _direction: np.ndarray
    _trim_deg: np.ndarray
    _min_us: np.ndarray
    _max_us: np.ndarray

    def __init__(self, servos: list[ServoCalibration] | None = None) -> None:
        servos = (
            list(servos)
            if servos is not None
            else [ServoCalibration(direction=1 if i % 2 == 0 else -1) for i in range(N_LEGS)]
        )
        if len(servos) != N_LEGS:
            raise CalibrationError(f"need {N_LEGS} servo calibrations, got {len(servos)}")
        self.servos = servos
        self._refresh()

    def _refresh(self) -> None:
        def column(name: str) -> np.ndarray:
            return np.array([getattr(s, name) for s in self.servos], float)

        self._neutral_us = column("neutral_us")
        self._us_per_deg = column("us_per_deg")
        self._direction = column("direction")
        self._trim_deg = column("trim_deg")
        self._min_us = column("min_us")
        self._max_us = column("max_us")

    def replace_servo(self, index: int, **changes: Any) -> ServoCalibrationSet:
        """A new set with one servo's fields changed (validated)."""
        servos = list(self.servos)
        servos[index] = replace(servos[index], **changes)
        return ServoCalibrationSet(servos)

    @property
    def neutral_pulses_us(self) -> np.ndarray:
        return self.angles_to_pulses(np.zeros(N_LEGS)).pulses_us

    def angles_to_pulses(self, angles_deg: np.ndarray) -> PulseCommand:
        """Pulses (µs) for six horn angles; out-of-limit values are clamped and flagged.

        A NaN angle (a leg with no solution) becomes that servo's neutral pulse, flagged.
        """
        angles = np.asarray(angles_deg, dtype=float)
        finite = np.isfinite(angles)
        raw = (
            self._neutral_us
            + self._direction * (np.where(finite, angles, 0.0) + self._trim_deg) * self._us_per_deg
        )
        raw = np.where(finite, raw, self._neutral_us)
        pulses = np.clip(raw, self._min_us, self._max_us)
        return PulseCommand(pulses, (pulses != raw) | ~finite)

    def pulses_to_angles(self, pulses_us: np.ndarray) -> np.ndarray:
        pulses = np.asarray(pulses_us, dtype=float)
        return (pulses - self._neutral_us) / (self._direction * self._us_per_deg) - self._trim_deg

    # Persistence: the [calibration] table of a geometry TOML, one list per field ------------

    def to_dict(self) -> dict:
        rows = [asdict(s) for s in self.servos]
        out: dict[str, Any] = {name: [row[name] for row in rows] for name in _FIELDS}
        ranges = {s.range_us for s in self.servos}
        if ranges != {DEFAULT_RANGE_US}:  # widened on purpose: kept, so it is still on purpose
            out["range_us"] = (
                list(ranges.pop()) if len(ranges) == 1 else [list(s.range_us) for s in self.servos]
            )
        return out

    @classmethod
    def from_dict(cls, data: dict) -> ServoCalibrationSet:
        """Build from a ``[calibration]`` table; any problem is a CalibrationError naming the
        field and the servo."""
        if not isinstance(data, dict):
            raise CalibrationError(f"calibration must be a table, got {type(data).__name__}")
        if not data:
            return cls()
        defaults = ServoCalibration()
        ranges = data.get("range_us", DEFAULT_RANGE_US)
        if isinstance(ranges, list) and len(ranges) == N_LEGS:
            per_servo = [_check_range(r) for r in ranges]
        else:
            per_servo = [_check_range(ranges)] * N_LEGS
        servos = []
        for i in range(N_LEGS):
            kwargs: dict[str, Any] = {}
            for name in _FIELDS:
                values = data.get(name)
                if values is None:
                    value = (
                        getattr(defaults, name)
                        if name != "direction"
                        else (1 if i % 2 == 0 else -1)
                    )
                else:
                    if not isinstance(values, list) or len(values) != N_LEGS:
                        raise CalibrationError(
                            f"calibration.{name} needs a list of {N_LEGS} numbers, got "
                            f"{short_repr(values)}"
                        )
                    value = values[i]
                if not _number(value):
                    raise CalibrationError(
                        f"calibration.{name}[{i}] must be a finite number: {short_repr(value)}"
                    )
                kwargs[name] = int(value) if name == "direction" else float(value)
            try:
                servos.append(ServoCalibration(**kwargs, range_us=per_servo[i]))
            except CalibrationError as exc:
                raise CalibrationError(f"calibration of servo {i}: {exc}") from None
        return cls(servos)

    @classmethod
    def for_geometry(cls, geometry: PlatformGeometry) -> ServoCalibrationSet:
        """The calibration saved with a geometry (its ``[calibration]`` table), or defaults."""
        return cls.from_dict(geometry.calibration)

    @classmethod
    def from_toml(cls, path: str | Path) -> ServoCalibrationSet:
        """Read the ``[calibration]`` table of a geometry (or calibration-only) TOML file."""
        return parse_toml_file(
            path, lambda data: cls.from_dict(data.get("calibration", {})), CalibrationError
        )
