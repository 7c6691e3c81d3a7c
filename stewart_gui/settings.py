"""The application's settings: typed, versioned, stored as JSON in the platform's config folder.

Qt-free on purpose (the window layout, which is Qt's own bytes, is kept in a separate file by the
GUI through :func:`save_layout` / :func:`load_layout`). The folder is, in order of precedence, the
``--config DIR`` option, the ``STEWART_GUI_CONFIG_DIR`` environment variable, and
``platformdirs.user_config_dir("stewart-gui")``.

Every write is atomic (a temporary file in the same folder, flushed, then ``os.replace``, then
the folder itself fsynced), so a crash mid-write leaves the previous file intact; temporary files
a killed save left behind are removed at the next load or save. A file that cannot be used is
never used and never overwritten: it is set aside as ``settings.json.bad`` (then ``.bad.1``,
``.bad.2``, ... never replacing an earlier one) and the defaults are used, with a message saying
why. Nothing in a settings or layout file can stop the program starting: reading is bounded in
size, every value is checked (types, then finite and within bounds), and a file that loads can
always be saved again.
"""

from __future__ import annotations

import base64
import binascii
import json
import math
import os
import tempfile
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

from stewart_gui.core.textfile import read_text_limited

SCHEMA_VERSION = 1
PID_KEYS = ("kp", "ki", "kd")
ENV_VAR = "STEWART_GUI_CONFIG_DIR"
SETTINGS_FILE = "settings.json"
LAYOUT_FILE = "layout.json"
#: no settings file is bigger (an edited rule set is a few kB)
MAX_SETTINGS_BYTES = 4_000_000
MAX_LAYOUT_BYTES = 1_000_000
#: a temporary file older than this is a killed save's leftover, not one in progress
ORPHAN_AGE_S = 60.0
MAX_TEXT = 2_000_000  # characters of one text field (a rule set's JSON, a geometry's TOML)
MAX_NAME = 1000  # characters of a name or a path
MAX_PROFILES = 200
MAX_ASIDE = 1000  # settings.json.bad ... .bad.999


class SettingsError(ValueError):
    """A settings or layout file that cannot be used; the message names the file (and the line
    for a syntax error)."""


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
    #: glass to software of the real camera, ms (0: unknown); ``stewart-gui fit --apply`` sets
    #: it from a fitted run, and the hardware rig's latency compensation uses it
    latency_ms: float = 0.0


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
    loop_process : bool
        The window runs its live loop in its own process (``core.loop_host``): true by default
        (a file without the key gets it too); false runs it on a thread of the GUI's process
        (an escape hatch for debugging). Only the window reads it: a bare ``Station`` runs its
        loop in-process unless told otherwise.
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
    loop_process: bool = True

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
        checks: list[tuple[str, Any]] = [
            ("source.kind", lambda v: v in SOURCES),
            ("source.camera_index", lambda v: 0 <= v <= 99),
            ("source.video_path", lambda v: len(v) <= MAX_NAME),
            ("board.kind", lambda v: v in BOARDS),
            ("board.port", lambda v: v == "" or _port_ok(v)),
            ("board.baud", lambda v: 50 <= v <= 10_000_000),
            ("sim.ball", lambda v: v in BALLS),
            ("sim.noise_sigma", lambda v: _within(v, 0.0, 100.0)),
            ("sim.latency_frames", lambda v: 0 <= v <= 30),
            ("sim.servo_s_per_60deg", lambda v: _within(v, 0.01, 10.0)),
            ("sim.fps", lambda v: _within(v, 1.0, 240.0)),
            ("sim.seed", lambda v: 0 <= v < 2**32),
            ("sim.camera_rotation_deg", lambda v: v in (0, 90, 180, 270)),
            ("camera.rotation_deg", lambda v: v in (0, 90, 180, 270)),
            ("camera.marker_mm", lambda v: _within(v, 1.0, 1000.0)),
            ("camera.marker_inset_mm", lambda v: _within(v, 0.0, 1000.0)),
            ("camera.plate_shape", lambda v: v in ("rectangle", "round")),
            ("camera.latency_ms", lambda v: _within(v, 0.0, 1000.0)),
            ("camera.axis_check", _axis_check),
            ("controller", lambda v: 0 < len(v) <= MAX_NAME),
            ("estimator", lambda v: v == "default" or v in ESTIMATORS),
            ("ruleset_json", lambda v: len(v) <= MAX_TEXT),
            ("geometry_toml", _geometry_ok),
            ("servo_calibration", _calibration_ok),
            ("hsv_range", lambda v: v is None or _hsv_ok(v)),
            ("setpoint_mm", lambda v: _points(v, 1, 1000.0)),
            ("plate_corners_px", lambda v: v is None or _points(v, 4, 100_000.0)),
            ("plate_size_mm", lambda v: _within(v, 10.0, 5000.0)),
            ("history_s", lambda v: _within(v, 1.0, 3600.0)),
            (
                "plots_shown",
                lambda v: len(v) <= 20 and all(isinstance(n, str) and len(n) <= 100 for n in v),
            ),
            (
                "pid_gains",
                lambda v: (
                    set(v) <= set(PID_KEYS) and all(_within(g, -1e6, 1e6) for g in v.values())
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
            try:
                usable = bool(ok(value))
            except Exception:  # noqa: BLE001 (a check that cannot even look: not usable)
                usable = False
            if not usable:
                default = getattr(default_owner, name)
                setattr(owner, name, default)
                problems.append(f"{path} {_short(value)} is not usable; using {default!r}")
        problems += self._drop_bad_profiles()
        return problems

    def _drop_bad_profiles(self) -> list[str]:
        """Keep the named colour ranges that are real ranges; one message for the rest."""
        profiles = self.hsv_profiles
        good = {
            name: dict(value)
            for name, value in list(profiles.items())[:MAX_PROFILES]
            if isinstance(name, str) and 0 < len(name) <= 100 and _hsv_ok(value)
        }
        dropped = len(profiles) - len(good)
        self.hsv_profiles = good
        return [f"hsv_profiles: {dropped} unusable profile(s) dropped"] if dropped else []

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
    from stewart_gui.core.geometry import finite_number

    return finite_number(v)


def _within(v: Any, lo: float, hi: float) -> bool:
    return _finite(v) and lo <= v <= hi


def _axis_check(v: Any) -> bool:
    return v is None or (
        isinstance(v, dict)
        and set(v) <= {"rotation_deg", "mirrored", "ok"}
        and v.get("rotation_deg") in (0, 90, 180, 270)
        and isinstance(v.get("mirrored"), bool)
        and isinstance(v.get("ok"), bool)
    )


def _points(v: Any, count: int, limit: float) -> bool:
    """``count`` [x, y] pairs of finite numbers within ±limit (one pair: ``[x, y]`` itself)."""
    pairs = [v] if count == 1 else v
    return (
        isinstance(v, list)
        and len(pairs) == count
        and all(
            isinstance(p, (list, tuple))
            and len(p) == 2
            and all(_within(c, -limit, limit) for c in p)
            for p in pairs
        )
    )


def _short(value: Any) -> str:
    from stewart_gui.core.geometry import short_repr

    return short_repr(value)


_HSV_KEYS = ("h_min", "s_min", "v_min", "h_max", "s_max", "v_max")


def _hsv_ok(v: Any) -> bool:
    """A colour range as :class:`~stewart_gui.core.vision.HsvRange` writes it (six integers)."""
    if not (isinstance(v, dict) and set(v) == set(_HSV_KEYS)):
        return False
    if not all(isinstance(v[k], int) and not isinstance(v[k], bool) for k in _HSV_KEYS):
        return False
    if not all(0 <= v[k] <= 255 for k in _HSV_KEYS):
        return False
    from stewart_gui.core.vision.hsv import HsvRange

    try:
        HsvRange.from_dict(v)
    except ValueError:
        return False
    return True


def _geometry_ok(text: Any) -> bool:
    if text == "":
        return True
    from stewart_gui.core.geometry import GeometryError, PlatformGeometry

    try:
        PlatformGeometry.from_toml_text(text, "settings geometry_toml")
    except GeometryError:
        return False
    return True


def _calibration_ok(data: Any) -> bool:
    if data == {}:
        return True
    from stewart_gui.core.servo import CalibrationError, ServoCalibrationSet

    known = {"neutral_us", "us_per_deg", "direction", "trim_deg", "min_us", "max_us", "range_us"}
    if not (isinstance(data, dict) and set(data) <= known):
        return False
    try:
        ServoCalibrationSet.from_dict(data)
    except CalibrationError:
        return False
    return True


def _port_ok(port: Any) -> bool:
    from stewart_gui.core.boards.ports import check_port

    try:
        check_port(port)
    except ValueError:
        return False
    return True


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
    """Write ``text`` to ``path`` so a reader sees the old file or the new one, never half.

    The folder is fsynced after the rename (POSIX), so the new name survives a power cut too;
    leftovers of earlier killed writes are removed first.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    remove_orphans(path)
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
    _fsync_folder(path.parent)


def _fsync_folder(folder: Path) -> None:
    """Make a rename in ``folder`` durable. Windows cannot open a folder for this (and its
    rename is already journalled): skipped there."""
    if os.name == "nt":
        return
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass  # some file systems refuse fsync on a folder: the rename itself is done
    finally:
        os.close(fd)


def remove_orphans(path: Path, max_age_s: float = ORPHAN_AGE_S) -> int:
    """Delete the temporary files a killed write of ``path`` left (``<name>.*.tmp`` older than
    ``max_age_s``: a younger one may be another write in progress); how many went."""
    removed = 0
    try:
        candidates = list(path.parent.glob(f"{path.name}.*.tmp"))
    except OSError:
        return 0
    now = time.time()
    for tmp in candidates:
        try:
            if now - tmp.stat().st_mtime >= max_age_s:
                tmp.unlink()
                removed += 1
        except OSError:
            pass  # gone already, or not ours to delete
    return removed


def set_aside(path: Path) -> Path | None:
    """Rename an unusable ``path`` to ``<name>.bad``, else ``.bad.1``, ``.bad.2``...: never over
    an earlier one. The new path, or None if it could not be moved."""
    for n in range(MAX_ASIDE):
        bad = path.with_name(path.name + (".bad" if n == 0 else f".bad.{n}"))
        if bad.exists() or bad.is_symlink():
            continue
        try:
            if os.name == "nt":
                os.rename(path, bad)  # fails if bad appeared meanwhile: never overwrites
            else:
                os.link(path, bad)  # fails if bad appeared meanwhile: never overwrites
                path.unlink()
            return bad
        except FileExistsError:
            continue
        except OSError:
            try:  # no hard links on this file system: a plain rename, checked just above
                os.rename(path, bad)
                return bad
            except OSError:
                return None
    return None


def _read_json(path: Path, limit: int) -> Any:
    """Parse a JSON file of at most ``limit`` bytes; SettingsError naming the file and line.

    NaN and Infinity are refused, and so are numbers of more than 50 digits: no value read
    here can overflow later.
    """
    text = read_text_limited(path, limit, SettingsError)
    try:
        return json.loads(
            text, parse_constant=_refuse_constant, parse_int=_bounded_int, parse_float=_float
        )
    except json.JSONDecodeError as exc:  # says the line and column
        raise SettingsError(f"{path}: not valid JSON: {exc}") from None
    except _BadNumber as exc:
        raise SettingsError(f"{path}: {exc}") from None
    except (RecursionError, MemoryError, ValueError) as exc:  # nesting too deep, ...
        raise SettingsError(f"{path}: not usable JSON ({type(exc).__name__})") from None


class _BadNumber(Exception):
    pass


def _refuse_constant(name: str) -> Any:
    raise _BadNumber(f"{name} is not a usable number")


def _bounded_int(text: str) -> int:
    if len(text) > 50:
        raise _BadNumber(f"a number of {len(text)} digits is not a usable number")
    return int(text)


def _float(text: str) -> float:
    value = float(text)
    if not math.isfinite(value):
        raise _BadNumber(f"{text[:20]} is too large")
    return value


def read_settings(path: Path) -> tuple[Settings, list[str]]:
    """Settings from one file, and what :meth:`Settings.validate` had to reset.

    Raises
    ------
    SettingsError
        The file cannot be used at all (too big, not JSON, wrong types, newer version, or it
        could not be written back); the message names the file.
    OSError
        It cannot be opened.
    """
    data = _read_json(path, MAX_SETTINGS_BYTES)
    try:
        settings = Settings.from_dict(data)
        problems = settings.validate()
        # What loads must save: prove it now rather than at the next save or at shutdown.
        text = json.dumps(settings.to_dict(), indent=2, sort_keys=True)
    except SettingsError:
        raise
    except (ValueError, TypeError, OverflowError, RecursionError, AttributeError) as exc:
        raise SettingsError(f"{path}: {exc}") from None
    if len(text) > MAX_SETTINGS_BYTES:
        raise SettingsError(f"{path}: would save larger than {MAX_SETTINGS_BYTES // 1000} kB")
    return settings, problems


def load_settings(folder: Path) -> tuple[Settings, str]:
    """Read the settings in ``folder``; returns (settings, message). Never raises.

    The message is empty when all went well; otherwise it says why the defaults are used (or
    which values were reset). A file that could not be used is set aside (``settings.json.bad``,
    ``.bad.1``, ...) so it is not lost, and the next save does not overwrite it.
    """
    path = folder / SETTINGS_FILE
    remove_orphans(path)
    try:
        if not path.exists():
            return Settings(), ""
        settings, problems = read_settings(path)
    except Exception as exc:  # noqa: BLE001 (nothing in this file may stop the program)
        bad = set_aside(path) if path.exists() else None
        kept = f"; the file was kept as {bad.name}" if bad is not None else ""
        why = str(exc) if isinstance(exc, (SettingsError, OSError)) else repr(exc)
        return Settings(), f"Settings in {path} could not be read ({why}); using defaults{kept}."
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


def read_layout(path: Path) -> tuple[bytes, bytes]:
    """(geometry, state) from a layout file; SettingsError naming the file otherwise."""
    data = _read_json(path, MAX_LAYOUT_BYTES)
    if not isinstance(data, dict):
        raise SettingsError(f"{path}: a layout must be a JSON object")
    version = data.get("schema_version", SCHEMA_VERSION)
    if not isinstance(version, int) or isinstance(version, bool) or version > SCHEMA_VERSION:
        raise SettingsError(f"{path}: layout schema_version {_short(version)} is not known")
    parts = []
    for key in ("geometry", "state"):
        value = data.get(key)
        if not isinstance(value, str):
            raise SettingsError(f"{path}: {key} must be base64 text")
        try:
            parts.append(base64.b64decode(value, validate=True))
        except (binascii.Error, ValueError) as exc:
            raise SettingsError(f"{path}: {key} is not base64 ({exc})") from None
    return parts[0], parts[1]


def load_layout_checked(folder: Path) -> tuple[tuple[bytes, bytes] | None, str]:
    """The saved (geometry, state) or None, and a message when the file was set aside (then
    the window keeps its default layout). Never raises."""
    path = folder / LAYOUT_FILE
    remove_orphans(path)
    try:
        if not path.exists():
            return None, ""
        return read_layout(path), ""
    except Exception as exc:  # noqa: BLE001 (nothing in this file may stop the program)
        bad = set_aside(path) if path.exists() else None
        kept = f"; the file was kept as {bad.name}" if bad is not None else ""
        why = str(exc) if isinstance(exc, (SettingsError, OSError)) else repr(exc)
        return None, f"Window layout in {path} not used ({why}); default layout{kept}."


def load_layout(folder: Path) -> tuple[bytes, bytes] | None:
    """The saved (geometry, state), or None when there is none or it cannot be used (it is
    then set aside: see :func:`load_layout_checked` for the message)."""
    return load_layout_checked(folder)[0]
