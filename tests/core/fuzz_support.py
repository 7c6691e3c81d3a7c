"""Seeded mutation fuzzing of file readers: mutate a valid file (bytes and structure), read it,
and count what came out. A campaign passes with no exception type but the reader's own, no read
over 2 s and no growth of the process's peak memory over 500 MB.

Used by tests/core/test_safety_reader_fuzz.py; ``python -m tests.core.fuzz_support N`` prints the
counts of every campaign with N files each (the figures in the closing note).
"""

from __future__ import annotations

import collections
import json
import random
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

MAX_READ_S = 2.0
MAX_GROWTH_MB = 500.0

#: tokens that broke readers before: huge and non-finite numbers, deep nesting, odd text
INTERESTING = [
    b"1" + b"0" * 400,
    b"1e400",
    b"-1e400",
    b"NaN",
    b"Infinity",
    b"-Infinity",
    b"nan",
    b"inf",
    b"-inf",
    b"0",
    b"-0.0",
    b"1e-400",
    b"99999999999999999999",
    b"true",
    b"null",
    b'""',
    b"[]",
    b"{}",
    b"[" * 2000,
    b"{" * 2000,
    b'{"a":' * 900,
    b"[[[[[[[[[[1]]]]]]]]]]",
    b'"\\ud800"',
    b'"\\u0000"',
    "\u2028\u00e9\U0001f600".encode(),
    b"\xff\xfe",
    b"\x00",
    b"\r\n",
    b"'''",
    b'"""',
    b"[[x]]",
    b"[calibration]",
    b"[servos]",
    b"= ",
    b"x" * 10_000,
    b"1979-05-27T07:32:00Z",
    b"0x7fffffffffffffff",
]


def mutate(seed_bytes: bytes, rnd: random.Random) -> bytes:
    """One to four random edits: flip, insert, delete, duplicate, or an interesting token."""
    data = bytearray(seed_bytes)
    for _ in range(rnd.randint(1, 4)):
        op = rnd.randrange(6)
        pos = rnd.randrange(len(data) + 1)
        if op == 0 and data:
            data[min(pos, len(data) - 1)] ^= 1 << rnd.randrange(8)
        elif op == 1:
            data[pos:pos] = bytes(rnd.randrange(256) for _ in range(rnd.randint(1, 8)))
        elif op == 2:
            del data[pos : pos + rnd.randint(1, 40)]
        elif op == 3:
            end = min(len(data), pos + rnd.randint(1, 200))
            data[pos:pos] = data[pos:end] * rnd.randint(1, 50)
        else:
            token = rnd.choice(INTERESTING)
            if op == 4:  # over the value after an '=' or ':'
                marks = [i for i, b in enumerate(data) if b in b"=:"]
                if marks:
                    pos = rnd.choice(marks) + 1
                    end = pos
                    while end < len(data) and data[end] not in b",\n}]":
                        end += 1
                    data[pos:end] = b" " + token
                    continue
            data[pos:pos] = token
    return bytes(data)


def mutate_structure(value, rnd: random.Random, depth: int = 0):
    """A parsed document with one value replaced (dicts and lists walked at random)."""
    odd = [
        10**400,
        float("inf"),
        float("nan"),
        -1,
        0,
        1e308,
        "",
        "x" * 5000,
        None,
        True,
        [],
        {},
        [1.0] * 7,
        [[[[[]]]]],
        {"a": {"b": {"c": [1]}}},
        "\u2028",
        2**63,
    ]
    if isinstance(value, dict) and value and depth < 6 and rnd.random() < 0.8:
        key = rnd.choice(list(value))
        out = dict(value)
        if rnd.random() < 0.1:
            del out[key]
        else:
            out[key] = mutate_structure(value[key], rnd, depth + 1)
        return out
    if isinstance(value, list) and value and depth < 6 and rnd.random() < 0.8:
        i = rnd.randrange(len(value))
        out = list(value)
        out[i] = mutate_structure(value[i], rnd, depth + 1)
        return out
    return rnd.choice(odd)


@dataclass
class Campaign:
    name: str
    files: int = 0
    accepted: int = 0
    refused: int = 0
    unexpected: collections.Counter = field(default_factory=collections.Counter)
    examples: dict = field(default_factory=dict)
    slowest_s: float = 0.0
    growth_mb: float = 0.0
    traced: int = 0  # reads whose allocations were traced (tracemalloc)
    largest_read_mb: float = 0.0  # the most memory one traced read allocated at its peak

    def line(self) -> str:
        return (
            f"{self.name}: {self.files} files, {self.accepted} accepted, {self.refused} refused "
            f"with the reader's own error, {sum(self.unexpected.values())} unexpected "
            f"{dict(self.unexpected) or ''}; slowest read {self.slowest_s * 1e3:.1f} ms; "
            f"largest read {self.largest_read_mb:.2f} MB (of {self.traced} traced); "
            f"peak RSS growth {self.growth_mb:.0f} MB"
        )

    def check(self) -> None:
        assert not self.unexpected, f"{self.line()}\n{self.examples}"
        assert self.slowest_s <= MAX_READ_S, self.line()
        assert self.growth_mb <= MAX_GROWTH_MB, self.line()
        assert self.largest_read_mb <= MAX_GROWTH_MB, self.line()


def _peak_mb() -> float:
    """The process's peak resident memory (MB); 0 where the resource module is missing
    (Windows: the memory bound is then not checked)."""
    try:
        import resource
    except ImportError:
        return 0.0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    return peak / 1024.0 / (1024.0 if sys.platform == "darwin" else 1.0)  # bytes on macOS


def run_campaign(
    name: str,
    documents: Callable[[random.Random], bytes],
    read: Callable[[bytes], object],
    own_error: type[BaseException] | tuple[type[BaseException], ...],
    *,
    count: int,
    seed: int,
    trace_every: int = 1,
) -> Campaign:
    """``count`` documents from ``documents(rnd)`` through ``read(bytes)``; the counts.

    ``read`` returning means accepted; raising ``own_error`` means refused; anything else is
    unexpected (its type is counted, the first file of each kept for the message). Every
    ``trace_every``-th read runs under tracemalloc (slower), which measures its peak allocation.
    """
    import tracemalloc

    rnd = random.Random(seed)
    campaign = Campaign(name)
    start_mb = _peak_mb()
    for _ in range(count):
        data = documents(rnd)
        traced = campaign.files % trace_every == 0
        if traced:
            tracemalloc.start()
        t0 = time.perf_counter()
        try:
            read(data)
            campaign.accepted += 1
        except own_error:
            campaign.refused += 1
        except BaseException as exc:  # noqa: BLE001 (counted: that is the campaign's point)
            kind = type(exc).__name__
            campaign.unexpected[kind] += 1
            campaign.examples.setdefault(kind, (repr(exc)[:300], data[:300]))
        finally:
            elapsed = time.perf_counter() - t0
            if traced:
                _now, peak = tracemalloc.get_traced_memory()
                tracemalloc.stop()
                campaign.traced += 1
                campaign.largest_read_mb = max(campaign.largest_read_mb, peak / 1e6)
        if not traced or trace_every == 1:  # tracemalloc slows a read: time the others
            campaign.slowest_s = max(campaign.slowest_s, elapsed)
        campaign.files += 1
    campaign.growth_mb = max(0.0, _peak_mb() - start_mb)
    return campaign


def mixed(seed_bytes: bytes, parse, dump):
    """Documents: half byte mutations of ``seed_bytes``, half structure mutations written back
    with ``dump`` (when the mutated structure can be written at all)."""
    parsed = parse(seed_bytes)

    def documents(rnd: random.Random) -> bytes:
        if rnd.random() < 0.5:
            return mutate(seed_bytes, rnd)
        try:
            return dump(mutate_structure(parsed, rnd))
        except Exception:  # noqa: BLE001 (a structure the writer cannot write: mutate bytes)
            return mutate(seed_bytes, rnd)

    return documents


# -- the campaigns ----------------------------------------------------------------------------


def campaigns(folder: Path, count: int, seed: int = 0, trace_every: int = 1) -> list[Campaign]:
    """Every reader of the safety lane, ``count`` mutated files each."""
    import tomli_w

    from stewart_gui import settings as s
    from stewart_gui.core import toml_compat as tomllib
    from stewart_gui.core.geometry import GeometryError, PlatformGeometry
    from stewart_gui.core.servo import CalibrationError, ServoCalibrationSet
    from stewart_gui.core.vision.hsv import HsvRange
    from stewart_gui.data_files import resource_path

    folder.mkdir(parents=True, exist_ok=True)
    s.Settings().validate()  # imports what validation needs (once, not inside a timed read)
    geometry_seed = resource_path("geometry", "default.toml").read_bytes()
    toml_docs = mixed(
        geometry_seed, lambda b: tomllib.loads(b.decode()), lambda d: tomli_w.dumps(d).encode()
    )

    def as_file(name: str):
        path = folder / name

        def write(data: bytes) -> Path:
            path.write_bytes(data)
            return path

        return write

    geometry_file = as_file("geometry.toml")

    def read_geometry(data: bytes) -> None:
        g = PlatformGeometry.from_toml(geometry_file(data))
        assert PlatformGeometry.from_toml_text(g.to_toml()) == g  # what reads, writes back
        ServoCalibrationSet.for_geometry(g) if not g.calibration else None

    calibration_file = as_file("calibration.toml")

    def read_calibration(data: bytes) -> None:
        cal = ServoCalibrationSet.from_toml(calibration_file(data))
        again = ServoCalibrationSet.from_dict(cal.to_dict())
        assert again.to_dict() == cal.to_dict()

    good = HsvRange().to_dict()
    settings_seed = json.dumps(
        {
            **s.Settings(hsv_range=good, hsv_profiles={"orange": good, "white": good}).to_dict(),
            "servo_calibration": ServoCalibrationSet().to_dict(),
            "geometry_toml": geometry_seed.decode(),
            "plate_corners_px": [[10, 10], [600, 10], [600, 470], [10, 470]],
            "pid_gains": {"kp": 0.1, "ki": 0.0, "kd": 0.05},
        },
        indent=2,
    ).encode()
    json_docs = mixed(settings_seed, json.loads, lambda d: json.dumps(d, indent=1).encode())
    profile_seed = json.dumps({"hsv_profiles": {"orange": good, "white": good}}).encode()
    profile_docs = mixed(profile_seed, json.loads, lambda d: json.dumps(d).encode())

    settings_folder = folder / "settings"
    settings_folder.mkdir(exist_ok=True)

    def read_settings(data: bytes) -> None:
        """The reader (only SettingsError), then what start-up does with the same file: never
        raises, and what it keeps is usable and saves."""
        for old in settings_folder.iterdir():
            old.unlink()
        path = settings_folder / s.SETTINGS_FILE
        path.write_bytes(data)
        refused = None
        try:
            s.read_settings(path)
        except s.SettingsError as exc:
            refused = exc
        settings, _message = s.load_settings(settings_folder)
        assert settings.validate() == [], "load_settings kept an unusable value"
        s.save_settings(settings_folder, settings)
        for profile in settings.hsv_profiles.values():
            HsvRange.from_dict(profile)
        if settings.hsv_range is not None:
            HsvRange.from_dict(settings.hsv_range)
        if settings.servo_calibration:
            ServoCalibrationSet.from_dict(settings.servo_calibration)
        if settings.geometry_toml:
            PlatformGeometry.from_toml_text(settings.geometry_toml)
        if refused is not None:
            raise refused

    layout_seed = json.dumps(
        {"schema_version": 1, "geometry": "AdnQywADAAAAAAAA", "state": "AAAA/wAAAAD9AAAA"}
    ).encode()
    layout_docs = mixed(layout_seed, json.loads, lambda d: json.dumps(d).encode())
    layout_folder = folder / "layout"
    layout_folder.mkdir(exist_ok=True)

    def read_layout(data: bytes) -> None:
        """The reader (only SettingsError), then start-up's use of it (never raises)."""
        for old in layout_folder.iterdir():
            old.unlink()
        path = layout_folder / s.LAYOUT_FILE
        path.write_bytes(data)
        refused = None
        try:
            s.read_layout(path)
        except s.SettingsError as exc:
            refused = exc
        s.load_layout_checked(layout_folder)
        if refused is not None:
            raise refused

    plan = [
        ("geometry TOML", toml_docs, read_geometry, GeometryError),
        ("calibration TOML", toml_docs, read_calibration, CalibrationError),
        ("settings", json_docs, read_settings, s.SettingsError),
        ("HSV profiles (in the settings)", profile_docs, read_settings, s.SettingsError),
        ("window layout", layout_docs, read_layout, s.SettingsError),
    ]
    return [
        run_campaign(name, docs, read, error, count=count, seed=seed + i, trace_every=trace_every)
        for i, (name, docs, read, error) in enumerate(plan)
    ]


if __name__ == "__main__":
    import tempfile

    n = int(sys.argv[1]) if len(sys.argv) > 1 else 8000
    with tempfile.TemporaryDirectory() as tmp:
        t0 = time.perf_counter()
        for c in campaigns(Path(tmp), n, trace_every=10):
            print(c.line())
        print(f"total {time.perf_counter() - t0:.1f} s")
