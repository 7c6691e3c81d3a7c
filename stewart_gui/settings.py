"""The application's settings: typed, versioned, stored as JSON in the platform's config folder.

Qt-free on purpose (the window layout, which is Qt's own bytes, is kept in a separate file by the
GUI through :func:`save_layout` / :func:`load_layout`). The folder is, in order of precedence, the
``--config DIR`` option, the ``STEWART_GUI_CONFIG_DIR`` environment variable, and
``platformdirs.user_config_dir("stewart-gui")``.

Every write is atomic (a temporary file in the same folder, flushed, then ``os.replace``), so a
crash mid-write leaves the previous file intact. A file that cannot be parsed is never used and
never overwritten: it is kept beside as ``settings.json.bad`` and the defaults are used, with a
message saying why.
"""

from __future__ import annotations

import base64
import json
import math
import os
import tempfile
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

SCHEMA_VERSION = 1
PID_KEYS = ("kp", "ki", "kd")
ENV_VAR = "STEWART_GUI_CONFIG_DIR"
SETTINGS_FILE = "settings.json"
LAYOUT_FILE = "layout.json"


def config_dir(override: str | os.PathLike | None = None) -> Path:
    """The settings folder: ``override``, else ``$STEWART_GUI_CONFIG_DIR``, else the platform's."""
    if override:
        return Path(override).expanduser()
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env).expanduser()
    import platformdirs

    return Path(platformdirs.user_config_dir("stewart-gui", appauthor=False))


@dataclass
class SourceChoice:
    """Where frames come from: ``kind`` is a name in ``core.registry.SOURCES`` (``"sim"``,
    ``"camera"``, ``"video"``)."""

    kind: str = "sim"
    camera_index: int = 0
    video_path: str = ""


@dataclass
class BoardChoice:
    """Which servo board: ``kind`` is a name in ``core.registry.BOARDS`` (``"sim"``,
    ``"firmware"``, ``"maestro"``, ``"ssc32"``)."""

    kind: str = "sim"
    port: str = ""
    baud: int = 115200


@dataclass
class SimSettings:
    """The simulator's knobs, as the simulator pane shows them."""

    ball: str = "ping-pong"  # or "steel", "rubber" (core.sim.BALLS)
    rim: bool = True
    noise_sigma: float = 3.0  # camera sensor noise, grey levels
    latency_frames: int = 1
    servo_s_per_60deg: float = 0.17
    fps: float = 60.0
    seed: int = 0
    camera_rotation_deg: int = 0  # how the virtual camera is mounted (to try the axis check)
    camera_mirrored: bool = False


@dataclass
class CameraSettings:
    """How the camera sees the plate (vision calibration): its mounting relative to the
    platform, corner markers, the plate's shape, the last axis check."""

    rotation_deg: int = 0  # 0, 90, 180, 270
    mirrored: bool = False
    markers: bool = False  # find the plate from ArUco corner markers
    marker_mm: float = 30.0
    marker_inset_mm: float = 0.0
    plate_shape: str = "rectangle"  # or "round"
    axis_check: dict | None = None  # {"rotation_deg", "mirrored", "ok"} of the last check


@dataclass
class Settings:
    """Everything the application remembers between runs (plain, JSON-able data).

    Attributes
    ----------
    controller : str
        A preset name (``"fuzzy-pd"``), ``"pid"`` or a path to a rule-set JSON / .fis file.
    estimator : str
        How the ball's velocity is estimated: ``"raw"`` (the paper's), ``"lowpass"``, ``"kalman"``.
    pid_gains : dict
        ``kp``, ``ki``, ``kd`` of the PID baseline (empty: the controller's defaults).
    ruleset_json : str
        The edited rule set (``RuleSet.to_json()``), empty when the preset is used unchanged.
    hsv_range : dict or None
        The live ball colour range (``HsvRange`` as a dict).
    hsv_profiles : dict
        Named colour ranges (ball colours, lighting).
    geometry_toml : str
        The edited platform geometry (``PlatformGeometry.to_toml()``), empty for the default.
    servo_calibration : dict
        ``ServoCalibrationSet.to_dict()``: per-servo trim, direction and limits; empty for the
        shipped calibration.
    plate_corners_px : list or None
        A manually fixed plate outline (four [x, y] points), None to detect it.
    setpoint_mm : list
        The set point [x, y] in mm from the plate centre.
    plots_shown : list
        The plots the Plots pane shows (names in ``widgets.plots_pane.PLOT_CHOICES``).
    welcome_dismissed : bool
        The first-run welcome was closed for good.
    """

    schema_version: int = SCHEMA_VERSION
    controller: str = "fuzzy-pd"
    estimator: str = "lowpass"  # as the experiments and the tuned preset use
    pid_gains: dict = field(default_factory=dict)
    ruleset_json: str = ""
    hsv_range: dict | None = None
    hsv_profiles: dict = field(default_factory=dict)
    geometry_toml: str = ""
    servo_calibration: dict = field(default_factory=dict)
    plate_corners_px: list | None = None
    setpoint_mm: list = field(default_factory=lambda: [0.0, 0.0])
    plate_size_mm: float = 300.0
    source: SourceChoice = field(default_factory=SourceChoice)
    board: BoardChoice = field(default_factory=BoardChoice)
    sim: SimSettings = field(default_factory=SimSettings)
    camera: CameraSettings = field(default_factory=CameraSettings)
    history_s: float = 60.0
    plots_shown: list = field(default_factory=lambda: ["error", "tilt", "trajectory"])
    welcome_dismissed: bool = False

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    def validate(self) -> list[str]:
        """Reset every field whose value is impossible to its default; one message per field.

        :meth:`from_dict` checks types; this checks values (names the program knows, finite
        positive numbers, the right number of points), so a hand-edited file cannot leave the
        window unusable.
        """
        from stewart_gui.core.boards import BOARDS  # the registries: one table per kind
        from stewart_gui.core.control import ESTIMATORS
        from stewart_gui.core.registry import SOURCES
        from stewart_gui.core.sim.plant import BALLS

        defaults = Settings()
        checks = [
            ("source.kind", lambda v: v in SOURCES),
            ("source.camera_index", lambda v: v >= 0),
            ("board.kind", lambda v: v in BOARDS),
            ("board.baud", lambda v: v > 0),
            ("sim.ball", lambda v: v in BALLS),
            ("sim.noise_sigma", lambda v: _finite(v) and v >= 0),
            ("sim.latency_frames", lambda v: v >= 0),
            ("sim.servo_s_per_60deg", _positive),
            ("sim.fps", _positive),
            ("sim.camera_rotation_deg", lambda v: v in (0, 90, 180, 270)),
            ("camera.rotation_deg", lambda v: v in (0, 90, 180, 270)),
            ("camera.marker_mm", _positive),
            ("camera.marker_inset_mm", lambda v: _finite(v) and v >= 0),
            ("camera.plate_shape", lambda v: v in ("rectangle", "round")),
            ("camera.axis_check", _axis_check),
            ("estimator", lambda v: v == "default" or v in ESTIMATORS),
            ("setpoint_mm", lambda v: _points(v, 1)),
            ("plate_corners_px", lambda v: v is None or _points(v, 4)),
            ("plate_size_mm", _positive),
            ("history_s", _positive),
            ("plots_shown", lambda v: all(isinstance(n, str) for n in v)),
            (
                "pid_gains",
                lambda v: (
                    set(v) <= set(PID_KEYS) and all(_number(g) and _finite(g) for g in v.values())
                ),
            ),
        ]
        problems = []
        for path, ok in checks:
            *parents, name = path.split(".")
            owner, default_owner = self, defaults
            for part in parents:
                owner, default_owner = getattr(owner, part), getattr(default_owner, part)
            value = getattr(owner, name)
            if not ok(value):
                default = getattr(default_owner, name)
                setattr(owner, name, default)
                problems.append(f"{path} {value!r} is not usable; using {default!r}")
        return problems

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> Settings:
        """Build settings from parsed JSON; unknown keys are ignored, missing keys default.

        Raises
        ------
        ValueError
            The data is not an object, comes from a newer version, or a value has the wrong type.
        """
        if not isinstance(data, dict):
            raise ValueError("settings must be a JSON object")
        version = data.get("schema_version", SCHEMA_VERSION)
        if not isinstance(version, int) or version > SCHEMA_VERSION:
            raise ValueError(
                f"settings schema_version {version!r} is newer than this program's "
                f"({SCHEMA_VERSION}); update stewart-gui"
            )
        return _build(cls, _migrate(data))


_NESTED = {
    "source": SourceChoice,
    "board": BoardChoice,
    "sim": SimSettings,
    "camera": CameraSettings,
}


def _migrate(data: dict[str, Any]) -> dict[str, Any]:
    """Bring older files up to the current schema (version 1 is the first: nothing to do)."""
    return {**data, "schema_version": SCHEMA_VERSION}


def _build(cls: type, data: dict[str, Any]):
    defaults = cls()
    kwargs = {}
    for f in fields(cls):
        if f.name not in data:
            continue
        value = data[f.name]
        default = getattr(defaults, f.name)
        if f.name in _NESTED and cls is Settings:
            if not isinstance(value, dict):
                raise ValueError(f"settings: {f.name} must be an object")
            value = _build(_NESTED[f.name], value)
        elif not _same_kind(value, default):
            raise ValueError(
                f"settings: {cls.__name__}.{f.name} should be {type(default).__name__}, "
                f"not {type(value).__name__}"
            )
        kwargs[f.name] = float(value) if isinstance(default, float) else value
    return cls(**kwargs)


def _number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _finite(v: Any) -> bool:
    return _number(v) and math.isfinite(v)


def _positive(v: Any) -> bool:
    return _finite(v) and v > 0


def _axis_check(v: Any) -> bool:
    return v is None or (
        isinstance(v, dict)
        and v.get("rotation_deg") in (0, 90, 180, 270)
        and isinstance(v.get("mirrored"), bool)
        and isinstance(v.get("ok"), bool)
    )


def _points(v: Any, count: int) -> bool:
    """``count`` [x, y] pairs of finite numbers (one pair: ``[x, y]`` itself)."""
    pairs = [v] if count == 1 else v
    return (
        isinstance(v, list)
        and len(pairs) == count
        and all(
            isinstance(p, (list, tuple)) and len(p) == 2 and all(map(_finite, p)) for p in pairs
        )
    )


def _same_kind(value: Any, default: Any) -> bool:
    if default is None:
        return value is None or isinstance(value, (dict, list))
    if isinstance(default, bool):
        return isinstance(value, bool)
    if isinstance(default, float):
        return isinstance(value, (int, float)) and not isinstance(value, bool)
    if isinstance(default, int):
        return isinstance(value, int) and not isinstance(value, bool)
    return isinstance(value, type(default))


def atomic_write_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so a reader sees the old file or the new one, never half."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_settings(folder: Path) -> tuple[Settings, str]:
    """Read the settings in ``folder``; returns (settings, message).

    The message is empty when all went well; otherwise it says why the defaults are used. A file
    that could not be read is moved aside to ``settings.json.bad`` so it is not lost.
    """
    path = folder / SETTINGS_FILE
    if not path.exists():
        return Settings(), ""
    try:
        settings = Settings.from_dict(json.loads(path.read_text(encoding="utf-8")))
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        bad = path.with_name(SETTINGS_FILE + ".bad")
        try:
            os.replace(path, bad)
            kept = f"; the file was kept as {bad.name}"
        except OSError:
            kept = ""
        return Settings(), f"Settings in {path} could not be read ({exc}); using defaults{kept}."
    problems = settings.validate()
    return settings, (f"Settings in {path}: {'; '.join(problems)}." if problems else "")


def save_settings(folder: Path, settings: Settings) -> None:
    """Write ``settings`` to ``folder`` atomically."""
    text = json.dumps(settings.to_dict(), indent=2, sort_keys=True)
    atomic_write_text(folder / SETTINGS_FILE, text + "\n")


def save_layout(folder: Path, geometry: bytes, state: bytes) -> None:
    """Keep the window's geometry and dock state (Qt's opaque bytes) beside the settings."""
    data = {
        "schema_version": SCHEMA_VERSION,
        "geometry": base64.b64encode(geometry).decode("ascii"),
        "state": base64.b64encode(state).decode("ascii"),
    }
    atomic_write_text(folder / LAYOUT_FILE, json.dumps(data) + "\n")


def load_layout(folder: Path) -> tuple[bytes, bytes] | None:
    """The saved (geometry, state), or None when there is none or it cannot be read."""
    try:
        data = json.loads((folder / LAYOUT_FILE).read_text(encoding="utf-8"))
        return base64.b64decode(data["geometry"]), base64.b64decode(data["state"])
    except (OSError, ValueError, KeyError, TypeError):
        return None
