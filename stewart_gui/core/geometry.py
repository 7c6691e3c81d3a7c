"""Geometry of a six-servo rotary Stewart platform, and the pose of its top plate.

Lengths are in mm and angles in degrees at every public boundary. The base frame has x to the
right and y up as a camera above sees the plate, z up; servo shaft centres lie in the plane z = 0.
A servo angle of 0 is a level horn; a positive angle lifts the horn's tip.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from stewart_gui.core import toml_compat as tomllib
from stewart_gui.core.textfile import read_text_limited

N_LEGS = 6
T = TypeVar("T")
#: no geometry or calibration file is bigger than this (the shipped one is 1 kB)
MAX_TOML_BYTES = 1_000_000
#: lengths beyond this (mm) are typing errors, not platforms
MAX_LENGTH_MM = 10_000.0


class GeometryError(ValueError):
    """A geometry that cannot be built; the message names the offending field."""


@dataclass(frozen=True)
class Pose:
    """Pose of the top plate: x, y, z in mm from the home position, angles in degrees.

    The rotation is R = Rz(yaw)·Ry(pitch)·Rx(roll).
    """

    x: float = 0.0
    y: float = 0.0
    z: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    yaw: float = 0.0

    def as_array(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z, self.roll, self.pitch, self.yaw], dtype=float)

    @classmethod
    def from_array(cls, values: Any) -> Pose:
        x, y, z, roll, pitch, yaw = (float(v) for v in values)
        return cls(x, y, z, roll, pitch, yaw)


@dataclass(frozen=True)
class PlatformGeometry:
    """The platform's dimensions: base and platform joint circles, horns, rods, servo limits.

    Parameters
    ----------
    base_radius, platform_radius : float
        Radius (mm) of the circle through the servo shaft centres and through the rod ends.
    base_angles_deg, platform_angles_deg : sequence of 6 floats
        Angular placement (degrees from the base x axis) of each servo shaft and rod end.
    horn_length, rod_length : float
        Servo horn (crank) length a and connecting rod length s, in mm.
    servo_beta_deg : sequence of 6 floats
        Direction of each horn's plane of rotation, degrees from the base x axis.
    servo_min_deg, servo_max_deg : sequence of 6 floats
        Mechanical limits of each horn angle.
    calibration : dict
        The optional ``[calibration]`` table (angle to pulse) as read from TOML; see
        :mod:`stewart_gui.core.servo`.
    """

    base_radius: float
    platform_radius: float
    base_angles_deg: tuple[float, ...]
    platform_angles_deg: tuple[float, ...]
    horn_length: float
    rod_length: float
    servo_beta_deg_values: tuple[float, ...]
    servo_min_deg_values: tuple[float, ...] = (-70.0,) * N_LEGS
    servo_max_deg_values: tuple[float, ...] = (70.0,) * N_LEGS
    name: str = "custom"
    calibration: dict = field(default_factory=dict, compare=False, hash=False)

    def __post_init__(self) -> None:
        for label, value in (
            ("base.radius_mm", self.base_radius),
            ("platform.radius_mm", self.platform_radius),
            ("servos.horn_length_mm", self.horn_length),
            ("servos.rod_length_mm", self.rod_length),
        ):
            if not (finite_number(value) and 0 < value <= MAX_LENGTH_MM):
                raise GeometryError(
                    f"{label} must be a positive length in mm (at most {MAX_LENGTH_MM:g}), "
                    f"got {value!r}"
                )
        for label, values in (
            ("base.joint_angles_deg", self.base_angles_deg),
            ("platform.joint_angles_deg", self.platform_angles_deg),
            ("servos.beta_deg", self.servo_beta_deg_values),
            ("servos.min_angle_deg", self.servo_min_deg_values),
            ("servos.max_angle_deg", self.servo_max_deg_values),
        ):
            if len(values) != N_LEGS or not all(
                finite_number(v) and abs(v) <= 360.0 for v in values
            ):
                raise GeometryError(
                    f"{label} needs {N_LEGS} finite angles (within ±360°), got {list(values)!r}"
                )
        for leg, (lo, hi) in enumerate(zip(self.servo_min_deg_values, self.servo_max_deg_values)):
            if not lo < 0.0 < hi:
                raise GeometryError(
                    f"servos.min_angle_deg/max_angle_deg of servo {leg}: need min < 0 < max "
                    f"(0 is the level horn), got [{lo}, {hi}]"
                )
        heights = self._level_heights()
        if not np.all(np.isfinite(heights)) or np.any(heights <= 0):
            bad = [int(i) for i in np.flatnonzero(~(np.isfinite(heights) & (heights > 0)))]
            raise GeometryError(
                f"servos.rod_length_mm = {self.rod_length} is too short to reach the platform "
                f"with level horns (legs {bad}); it must exceed the horizontal distance from "
                f"horn tip to rod end"
            )

    # Derived arrays -----------------------------------------------------------------------

    @property
    def base_joints(self) -> np.ndarray:
        """Servo shaft centres b_i in the base frame (6×3, mm)."""
        angles = np.radians(self.base_angles_deg)
        r = self.base_radius
        return np.column_stack([r * np.cos(angles), r * np.sin(angles), np.zeros(N_LEGS)])

    @property
    def platform_joints(self) -> np.ndarray:
        """Rod-end joints p_i in the platform frame (6×3, mm)."""
        angles = np.radians(self.platform_angles_deg)
        r = self.platform_radius
        return np.column_stack([r * np.cos(angles), r * np.sin(angles), np.zeros(N_LEGS)])

    @property
    def servo_beta_deg(self) -> np.ndarray:
        return np.array(self.servo_beta_deg_values, dtype=float)

    @property
    def servo_min_deg(self) -> np.ndarray:
        return np.array(self.servo_min_deg_values, dtype=float)

    @property
    def servo_max_deg(self) -> np.ndarray:
        return np.array(self.servo_max_deg_values, dtype=float)

    def _level_heights(self) -> np.ndarray:
        # Height at which each leg's horn is level: the rod spans from the level horn tip to the
        # rod end, so s² = horizontal distance² + height².
        beta = np.radians(self.servo_beta_deg_values)
        b, p, a = self.base_joints, self.platform_joints, self.horn_length
        dx = p[:, 0] - b[:, 0] - a * np.cos(beta)
        dy = p[:, 1] - b[:, 1] - a * np.sin(beta)
        with np.errstate(invalid="ignore"):
            return np.sqrt(self.rod_length**2 - dx**2 - dy**2)

    @property
    def home_height(self) -> float:
        """Height (mm) of the platform frame above the base at which all horns are level.

        For a symmetric platform all six legs agree; otherwise this is their mean.
        """
        return float(np.mean(self._level_heights()))

    # TOML ----------------------------------------------------------------------------------

    @classmethod
    def default(cls) -> PlatformGeometry:
        """The shipped geometry (``resources/geometry/default.toml``)."""
        from stewart_gui.data_files import resource_path

        return cls.from_toml(resource_path("geometry", "default.toml"))

    @classmethod
    def from_toml(cls, path: str | Path) -> PlatformGeometry:
        """Read a geometry from a TOML file; errors name the file and the field."""
        return parse_toml_file(path, cls.from_dict, GeometryError)

    @classmethod
    def from_toml_text(cls, text: str, source: str = "geometry") -> PlatformGeometry:
        """Read a geometry from TOML text (e.g. kept in the settings); errors name ``source``."""
        return parse_toml_text(text, cls.from_dict, GeometryError, source)

    @classmethod
    def from_dict(cls, data: dict) -> PlatformGeometry:
        if not isinstance(data, dict):
            raise GeometryError(f"a geometry must be a table, got {type(data).__name__}")

        def get(section: str, key: str) -> Any:
            table = data.get(section)
            if not isinstance(table, dict):
                raise GeometryError(f"missing table [{section}]")
            if key not in table:
                raise GeometryError(f"missing key {section}.{key}")
            return table[key]

        def number(section: str, key: str) -> float:
            value = get(section, key)
            if not finite_number(value):
                raise GeometryError(
                    f"{section}.{key} must be a finite number, got {short_repr(value)}"
                )
            return float(value)

        def numbers(section: str, key: str, default: Any = None) -> tuple[float, ...]:
            table = data.get(section)
            if default is not None and (not isinstance(table, dict) or key not in table):
                return default
            value = get(section, key)
            if (
                not isinstance(value, list)
                or len(value) != N_LEGS
                or not all(map(finite_number, value))
            ):
                raise GeometryError(
                    f"{section}.{key} must be a list of {N_LEGS} finite numbers, got {short_repr(value)}"
                )
            return tuple(float(v) for v in value)

        name = data.get("name", "custom")
        if not isinstance(name, str) or len(name) > 200:
            raise GeometryError(f"name must be a short text, got {short_repr(name)}")
        calibration = data.get("calibration", {})
        if not isinstance(calibration, dict):
            raise GeometryError(f"[calibration] must be a table, got {short_repr(calibration)}")

        return cls(
            base_radius=number("base", "radius_mm"),
            platform_radius=number("platform", "radius_mm"),
            base_angles_deg=numbers("base", "joint_angles_deg"),
            platform_angles_deg=numbers("platform", "joint_angles_deg"),
            horn_length=number("servos", "horn_length_mm"),
            rod_length=number("servos", "rod_length_mm"),
            servo_beta_deg_values=numbers("servos", "beta_deg"),
            servo_min_deg_values=numbers("servos", "min_angle_deg", (-70.0,) * N_LEGS),
            servo_max_deg_values=numbers("servos", "max_angle_deg", (70.0,) * N_LEGS),
            name=name,
            calibration=dict(calibration),
        )

    def to_dict(self) -> dict:
        data: dict[str, Any] = {
            "name": self.name,
            "base": {"radius_mm": self.base_radius, "joint_angles_deg": list(self.base_angles_deg)},
            "platform": {
                "radius_mm": self.platform_radius,
                "joint_angles_deg": list(self.platform_angles_deg),
            },
            "servos": {
                "horn_length_mm": self.horn_length,
                "rod_length_mm": self.rod_length,
                "beta_deg": list(self.servo_beta_deg_values),
                "min_angle_deg": list(self.servo_min_deg_values),
                "max_angle_deg": list(self.servo_max_deg_values),
            },
        }
        if self.calibration:
            data["calibration"] = dict(self.calibration)
        return data

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    def with_changes(self, **changes: Any) -> PlatformGeometry:
        """A copy with some fields replaced (validated like any new geometry)."""
        return replace(self, **changes)


def parse_toml_file(path: str | Path, build: Callable[[dict], T], error: type[ValueError]) -> T:
    """Parse a TOML file and ``build`` an object from it; any problem raises ``error`` naming
    the file, and the line for a syntax error (a missing file stays an OSError, with its own
    message). Files over :data:`MAX_TOML_BYTES` are refused unread."""
    text = read_text_limited(path, MAX_TOML_BYTES, error)
    return parse_toml_text(text, build, error, str(path))


def parse_toml_text(
    text: str, build: Callable[[dict], T], error: type[ValueError], source: str
) -> T:
    """:func:`parse_toml_file` for text: only ``error`` ever comes out, its message starting
    with ``source``."""
    if len(text) > MAX_TOML_BYTES:
        raise error(f"{source}: larger than {MAX_TOML_BYTES // 1000} kB")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:  # its message says the line and column
        raise error(f"{source}: not valid TOML: {exc}") from None
    except (RecursionError, MemoryError, ValueError) as exc:  # nesting too deep, and the like
        raise error(f"{source}: not usable TOML ({type(exc).__name__})") from None
    try:
        return build(data)
    except error as exc:
        raise error(f"{source}: {exc}") from None
    except (TypeError, ValueError, OverflowError, KeyError, AttributeError, RecursionError) as exc:
        raise error(f"{source}: {type(exc).__name__}: {exc}") from None


def finite_number(value: Any) -> bool:
    """A real, finite number (not a bool; an int too big for a float is not finite)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    try:
        return math.isfinite(value)
    except OverflowError:
        return False


def short_repr(value: Any, limit: int = 80) -> str:
    """``repr(value)``, cut to ``limit`` characters (a message, not a dump of the file)."""
    try:
        text = repr(value)
    except (ValueError, RecursionError):  # an int over 4300 digits, deep nesting
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 3] + "..."


def rotation_matrix(roll_deg: float, pitch_deg: float, yaw_deg: float) -> np.ndarray:
    """R = Rz(yaw)·Ry(pitch)·Rx(roll), angles in degrees."""
    return rotation_matrices(np.array([[roll_deg, pitch_deg, yaw_deg]], dtype=float))[0]


def rotation_matrices(angles_deg: np.ndarray) -> np.ndarray:
    """Stack of R = Rz·Ry·Rx for an N×3 array of (roll, pitch, yaw) in degrees (N×3×3)."""
    r, p, y = np.radians(np.asarray(angles_deg, dtype=float)).T
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    out = np.empty((len(r), 3, 3))
    out[:, 0, 0] = cy * cp
    out[:, 0, 1] = cy * sp * sr - sy * cr
    out[:, 0, 2] = cy * sp * cr + sy * sr
    out[:, 1, 0] = sy * cp
    out[:, 1, 1] = sy * sp * sr + cy * cr
    out[:, 1, 2] = sy * sp * cr - cy * sr
    out[:, 2, 0] = -sp
    out[:, 2, 1] = cp * sr
    out[:, 2, 2] = cp * cr
    return out
