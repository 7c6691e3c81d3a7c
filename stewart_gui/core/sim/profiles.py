"""Rig profiles: what a real rig adds to the twin, as TOML files in ``resources/rigs``.

A profile names the camera's timing (frame rate, latency and its jitter, dropped frames,
centroid noise, what its timestamps mean, a scale error), the servos' (speed, lag, dead band,
backlash, speed lost under load) and the plate's (level bias, rolling resistance, air drag, the
plate-motion terms). Every key is optional: a missing one keeps the default twin's value, so
``default.toml`` is nearly empty and a profile lists only how its rig differs.

Files are parsed (tomllib), never executed, and checked key by key: an unknown section or key,
a wrong type or a value out of range is a :class:`RigProfileError` naming the file and the key.

    [camera]  fps, latency_ms (or latency_frames), jitter_ms, drop_fraction, centroid_noise_px,
              timestamp ("capture" | "arrival"), scale, noise_sigma, sensor ("camera" | "true")
    [servo]   ideal, speed_s_per_60deg, lag_ms, dead_band_deg, resolution_deg, backlash_deg,
              load_slowdown
    [plate]   level_roll_deg, level_pitch_deg, rolling_resistance, drag_coefficient,
              plate_motion, pivot_below_mm
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stewart_gui.core import toml_compat as tomllib
from stewart_gui.data_files import resources_dir

#: (section, key) -> (attribute, kind, low, high); kind is float, int, bool or a tuple of words.
_KEYS: dict[tuple[str, str], tuple[str, Any, float, float]] = {
    ("camera", "fps"): ("fps", float, 1.0, 1000.0),
    ("camera", "latency_ms"): ("latency_ms", float, 0.0, 1000.0),
    ("camera", "latency_frames"): ("latency_frames", int, 0, 30),
    ("camera", "jitter_ms"): ("jitter_ms", float, 0.0, 200.0),
    ("camera", "drop_fraction"): ("drop_fraction", float, 0.0, 0.5),
    ("camera", "centroid_noise_px"): ("centroid_noise_px", float, 0.0, 20.0),
    ("camera", "timestamp"): ("timestamp", ("capture", "arrival"), 0, 0),
    ("camera", "scale"): ("camera_scale", float, 0.5, 2.0),
    ("camera", "noise_sigma"): ("noise_sigma", float, 0.0, 50.0),
    ("camera", "sensor"): ("sensor", ("camera", "true"), 0, 0),
    ("servo", "ideal"): ("ideal_servos", bool, 0, 0),
    ("servo", "speed_s_per_60deg"): ("servo_speed_s_per_60deg", float, 0.01, 5.0),
    ("servo", "lag_ms"): ("servo_lag_ms", float, 0.0, 500.0),
    ("servo", "dead_band_deg"): ("dead_band_deg", float, 0.0, 5.0),
    ("servo", "resolution_deg"): ("resolution_deg", float, 0.0, 5.0),
    ("servo", "backlash_deg"): ("backlash_deg", float, 0.0, 5.0),
    ("servo", "load_slowdown"): ("load_slowdown", float, 0.0, 0.9),
    ("plate", "level_roll_deg"): ("level_roll_deg", float, -5.0, 5.0),
    ("plate", "level_pitch_deg"): ("level_pitch_deg", float, -5.0, 5.0),
    ("plate", "rolling_resistance"): ("rolling_resistance", float, 0.0, 0.1),
    ("plate", "drag_coefficient"): ("drag_coefficient", float, 0.0, 2.0),
    ("plate", "plate_motion"): ("plate_motion", bool, 0, 0),
    ("plate", "pivot_below_mm"): ("pivot_below_mm", float, -200.0, 200.0),
}


class RigProfileError(ValueError):
    """A rig profile that cannot be read or used; the message names the file and the key."""


@dataclass(frozen=True)
class RigProfile:
    """One rig, as the twin simulates it (the defaults are the default twin: 60 fps, one frame
    of latency stamped at capture, 0.17 s/60° servos with a 20 ms lag and 0.2° dead band)."""

    name: str = "default"
    label: str = "Default twin"
    description: str = ""
    fps: float = 60.0
    latency_ms: float | None = None
    latency_frames: int = 1
    jitter_ms: float = 0.0
    drop_fraction: float = 0.0
    centroid_noise_px: float = 0.0
    timestamp: str = "capture"
    camera_scale: float = 1.0
    noise_sigma: float = 3.0
    sensor: str = "camera"
    ideal_servos: bool = False
    servo_speed_s_per_60deg: float = 0.17
    servo_lag_ms: float = 20.0
    dead_band_deg: float = 0.2
    resolution_deg: float = 0.1
    backlash_deg: float = 0.0
    load_slowdown: float = 0.0
    level_roll_deg: float = 0.0
    level_pitch_deg: float = 0.0
    rolling_resistance: float = 0.0005
    drag_coefficient: float = 0.0
    plate_motion: bool = False
    pivot_below_mm: float = 0.0

    # -- what the controller should know ---------------------------------------------------------
    @property
    def latency_s(self) -> float:
        """Glass to software, seconds."""
        if self.sensor == "true":
            return 0.0
        if self.latency_ms is not None:
            return self.latency_ms / 1000.0
        return self.latency_frames / self.fps

    def replace(self, **changes: Any) -> RigProfile:
        """A copy with ``changes`` (attribute names), checked like a file's values."""
        new = dataclasses.replace(self, **changes)
        new.check()
        return new

    def check(self) -> None:
        """RigProfileError if a value is out of its range."""
        for (section, key), (attr, kind, lo, hi) in _KEYS.items():
            value = getattr(self, attr)
            if value is None:
                continue
            _check_value(value, kind, lo, hi, f"{self.name}: [{section}] {key}")

    # -- the twin --------------------------------------------------------------------------------
    def sim_config(self, *, seed: int = 0, ball: str = "ping-pong", rim: bool = True):
        """The :class:`~stewart_gui.core.sim.rig.SimConfig` of this rig."""
        from stewart_gui.core.sim.camera import CameraConfig
        from stewart_gui.core.sim.plant import PlantConfig, ball_spec
        from stewart_gui.core.sim.rig import CameraTiming, SimConfig
        from stewart_gui.core.sim.servos import ServoSpec

        return SimConfig(
            plant=PlantConfig(
                ball=ball_spec(ball),
                rim=rim,
                rolling_resistance=self.rolling_resistance,
                drag_coefficient=self.drag_coefficient,
                plate_motion=self.plate_motion,
                pivot_below_mm=self.pivot_below_mm,
                level_roll_deg=self.level_roll_deg,
                level_pitch_deg=self.level_pitch_deg,
            ),
            servo=ServoSpec(
                speed_s_per_60deg=self.servo_speed_s_per_60deg,
                lag_s=self.servo_lag_ms / 1000.0,
                dead_band_deg=self.dead_band_deg,
                resolution_deg=self.resolution_deg,
                backlash_deg=self.backlash_deg,
                load_slowdown=self.load_slowdown,
            ),
            camera=CameraConfig(
                fps=self.fps, latency_frames=self.latency_frames, noise_sigma=self.noise_sigma
            ),
            timing=CameraTiming(
                latency_s=None if self.latency_ms is None else self.latency_ms / 1000.0,
                jitter_s=self.jitter_ms / 1000.0,
                drop_fraction=self.drop_fraction,
                centroid_noise_px=self.centroid_noise_px,
                timestamp=self.timestamp,
            ),
            ideal=self.ideal_servos,
            seed=seed,
        )

    # -- files -----------------------------------------------------------------------------------
    def to_dict(self) -> dict[str, Any]:
        """The TOML tables of this profile (every key, so the file says everything)."""
        out: dict[str, Any] = {"name": self.name, "label": self.label}
        if self.description:
            out["description"] = self.description
        for (section, key), (attr, _kind, _lo, _hi) in _KEYS.items():
            value = getattr(self, attr)
            if value is None or (key == "latency_frames" and self.latency_ms is not None):
                continue
            out.setdefault(section, {})[key] = value
        return out

    def to_toml(self) -> str:
        import tomli_w

        return tomli_w.dumps(self.to_dict())

    @classmethod
    def from_dict(cls, data: Any, where: str = "rig profile") -> RigProfile:
        """Parse :meth:`to_dict`'s form; RigProfileError naming ``where`` and the key."""
        if not isinstance(data, dict):
            raise RigProfileError(f"{where}: expected a table of settings")
        values: dict[str, Any] = {}
        for key in ("name", "label", "description"):
            if key in data:
                if not isinstance(data[key], str):
                    raise RigProfileError(f"{where}: {key} must be text")
                values[key] = data[key]
        sections = {s for s, _ in _KEYS}
        for section, table in data.items():
            if section in ("name", "label", "description"):
                continue
            if section not in sections:
                raise RigProfileError(
                    f"{where}: unknown section or key {section!r} "
                    f"(known: name, label, description, {', '.join(sorted(sections))})"
                )
            if not isinstance(table, dict):
                raise RigProfileError(f"{where}: [{section}] must be a table")
            for key, value in table.items():
                spec = _KEYS.get((section, key))
                if spec is None:
                    known = ", ".join(k for s, k in _KEYS if s == section)
                    raise RigProfileError(
                        f"{where}: unknown key {key!r} in [{section}] (known: {known})"
                    )
                attr, kind, lo, hi = spec
                values[attr] = _check_value(value, kind, lo, hi, f"{where}: [{section}] {key}")
        return cls(**values)


def _check_value(value: Any, kind: Any, lo: float, hi: float, where: str) -> Any:
    if isinstance(kind, tuple):
        if value not in kind:
            raise RigProfileError(f"{where} must be one of {', '.join(kind)}, not {value!r}")
        return value
    if kind is bool:
        if not isinstance(value, bool):
            raise RigProfileError(f"{where} must be true or false, not {value!r}")
        return value
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise RigProfileError(f"{where} must be a number, not {value!r}")
    if kind is int and not float(value).is_integer():
        raise RigProfileError(f"{where} must be a whole number, not {value!r}")
    if not (math.isfinite(value) and lo <= value <= hi):
        raise RigProfileError(f"{where} must be between {lo:g} and {hi:g}, not {value!r}")
    return int(value) if kind is int else float(value)


def rigs_dir() -> Path:
    return resources_dir() / "rigs"


def rig_profile_names() -> tuple[str, ...]:
    """The shipped profiles, "ideal" and "default" first, then the others sorted."""
    found = {p.stem for p in rigs_dir().glob("*.toml")}
    first = [n for n in ("ideal", "default") if n in found]
    return (*first, *sorted(found - set(first)))


def load_rig_profile(name_or_path: str | Path) -> RigProfile:
    """A shipped profile by name (:func:`rig_profile_names`) or a TOML file."""
    text = str(name_or_path)
    path = Path(text)
    if path.suffix.lower() != ".toml":
        names = rig_profile_names()
        if text not in names:
            raise RigProfileError(
                f"unknown rig profile {text!r}: use one of {', '.join(names)} or a .toml file"
            )
        path = rigs_dir() / f"{text}.toml"
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RigProfileError(f"cannot read rig profile {path}: {exc.strerror or exc}") from None
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, tomllib.TOMLDecodeError) as exc:
        raise RigProfileError(f"{path.name}: not valid TOML ({exc})") from None
    data.setdefault("name", path.stem)
    return RigProfile.from_dict(data, path.name)


def randomised(base: RigProfile, seed: int, *, spread: float = 1.0) -> RigProfile:
    """A rig near ``base`` for robust tuning: latency ± 25 %, backlash up to 0.5° more, the
    plate up to 0.3° off level each way (times ``spread``), seeded (seed 0 is ``base`` itself)."""
    if seed == 0:
        return base
    import numpy as np

    rng = np.random.default_rng([seed, 1414])
    latency_ms = base.latency_s * 1000.0 * (1.0 + spread * rng.uniform(-0.25, 0.25))
    return base.replace(
        name=f"{base.name}~{seed}",
        latency_ms=float(latency_ms) if base.sensor == "camera" else base.latency_ms,
        backlash_deg=min(5.0, base.backlash_deg + spread * float(rng.uniform(0.0, 0.5))),
        level_roll_deg=base.level_roll_deg + spread * float(rng.uniform(-0.3, 0.3)),
        level_pitch_deg=base.level_pitch_deg + spread * float(rng.uniform(-0.3, 0.3)),
    )
