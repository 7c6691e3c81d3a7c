"""Settings never stop start-up: unusable files are set aside (numbered, never overwritten),
every accepted value is bounded and finite, what loads can be saved, killed saves leave no
litter, and the folder is fsynced after the rename."""

from __future__ import annotations

import json
import os
import stat
import time

import pytest

from stewart_gui import settings as s


def _write(folder, text, name=s.SETTINGS_FILE):
    folder.mkdir(parents=True, exist_ok=True)
    (folder / name).write_text(text, encoding="utf-8")


def _starts_and_saves(folder):
    """What start-up does with the folder; the settings must then save and load back."""
    loaded, message = s.load_settings(folder)
    assert loaded.validate() == []  # everything kept is usable as it is
    s.save_settings(folder, loaded)
    again, problem = s.load_settings(folder)
    assert problem == "" and again == loaded
    return loaded, message


@pytest.mark.parametrize(
    ("text", "words"),
    [
        ('{"plate_size_mm": 1' + "0" * 400 + "}", "digits"),
        ('{"sim": {"fps": 1e400}}', "too large"),
        ("[" * 100_000 + "]" * 100_000, "not usable JSON"),
        ('{"hsv_range": {"h_min": Infinity}}', "Infinity"),
        ('{"servo_calibration": {"max_us": [NaN, 1, 1, 1, 1, 1]}}', "NaN"),
        ('{"history_s": -Infinity}', "Infinity"),
        ("\xff\xfe{}", "could not be read"),
    ],
)
def test_files_that_used_to_stop_start_up_are_set_aside(tmp_path, text, words):
    _write(tmp_path, text)
    loaded, message = _starts_and_saves(tmp_path)
    assert loaded == s.Settings() or words == "could not be read"
    assert words in message and "settings.json.bad" in message


def test_deep_nesting_in_hsv_profiles_loads_and_saves(tmp_path):
    deep = "[" * 900 + "]" * 900  # parses, but json.dumps(indent=2) would overflow the stack
    good = {"h_min": 5, "s_min": 110, "v_min": 110, "h_max": 25, "s_max": 255, "v_max": 255}
    _write(tmp_path, f'{{"hsv_profiles": {{"deep": {deep}, "orange": {json.dumps(good)}}}}}')
    loaded, message = _starts_and_saves(tmp_path)
    assert loaded.hsv_profiles == {"orange": good}
    assert "1 unusable profile(s) dropped" in message


@pytest.mark.parametrize(
    ("data", "field"),
    [
        ({"sim": {"fps": 1e6}}, "sim.fps"),  # 168 GB of telemetry
        ({"sim": {"latency_frames": 10**9}}, "sim.latency_frames"),
        ({"sim": {"seed": -1}}, "sim.seed"),
        ({"sim": {"servo_s_per_60deg": 1e-12}}, "sim.servo_s_per_60deg"),
        ({"sim": {"noise_sigma": 1e300}}, "sim.noise_sigma"),
        ({"hsv_range": {"h_min": 1e300}}, "hsv_range"),
        (
            {
                "hsv_range": {
                    "h_min": 500,
                    "s_min": 0,
                    "v_min": 0,
                    "h_max": 1,
                    "s_max": 1,
                    "v_max": 1,
                }
            },
            "hsv_range",
        ),
        ({"servo_calibration": {"max_us": [4000] * 6}}, "servo_calibration"),
        ({"servo_calibration": {"max_us": [2000] * 6, "junk": [[[[1]]]]}}, "servo_calibration"),
        ({"geometry_toml": "[base]\nradius_mm = 1e400\n"}, "geometry_toml"),
        ({"geometry_toml": "not = [toml"}, "geometry_toml"),
        ({"board": {"port": "spy://loop://?file=/tmp/x"}}, "board.port"),
        ({"board": {"baud": 10**40}}, "board.baud"),
        ({"source": {"camera_index": 10**12}}, "source.camera_index"),
        ({"setpoint_mm": [1e300, 0]}, "setpoint_mm"),
        ({"plate_size_mm": 1e9}, "plate_size_mm"),
        ({"history_s": 1e12}, "history_s"),
        ({"pid_gains": {"kp": 1e300}}, "pid_gains"),
        ({"controller": ""}, "controller"),
        ({"ruleset_json": "x" * (s.MAX_TEXT + 1)}, "ruleset_json"),
    ],
)
def test_values_that_break_later_are_reset_now(tmp_path, data, field):
    _write(tmp_path, json.dumps(data))
    loaded, message = _starts_and_saves(tmp_path)
    assert field in message
    assert not (tmp_path / (s.SETTINGS_FILE + ".bad")).exists()  # one value, not the file


def test_a_second_bad_file_never_overwrites_the_first(tmp_path):
    texts = ["{first", "{second", "{third"]
    for text in texts:
        _write(tmp_path, text)
        _loaded, message = s.load_settings(tmp_path)
        assert "could not be read" in message
    names = [s.SETTINGS_FILE + ext for ext in (".bad", ".bad.1", ".bad.2")]
    assert [(tmp_path / n).read_text() for n in names] == texts
    assert not (tmp_path / s.SETTINGS_FILE).exists()


def test_killed_saves_leave_no_temp_files_behind(tmp_path):
    s.save_settings(tmp_path, s.Settings())
    old = time.time() - 2 * s.ORPHAN_AGE_S
    for i in range(200):  # what 200 killed saves leave: temp files next to the settings
        orphan = tmp_path / f"{s.SETTINGS_FILE}.{i:04d}abc.tmp"
        orphan.write_bytes(b"x" * 1000)
        os.utime(orphan, (old, old))
    fresh = tmp_path / f"{s.SETTINGS_FILE}.inprogress.tmp"  # another save, right now
    fresh.write_text("{")
    s.load_settings(tmp_path)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([s.SETTINGS_FILE, fresh.name])
    s.save_settings(tmp_path, s.Settings())
    assert fresh.exists()  # not old enough to be an orphan


def test_the_folder_is_fsynced_after_the_rename(tmp_path, monkeypatch):
    synced = []
    real_fsync = os.fsync

    def recording_fsync(fd):
        synced.append(stat.S_ISDIR(os.fstat(fd).st_mode))
        real_fsync(fd)

    monkeypatch.setattr(s.os, "fsync", recording_fsync)
    s.save_settings(tmp_path, s.Settings())
    if os.name == "nt":
        assert synced == [False]
    else:
        assert synced == [False, True]  # the file's data, then the folder's new entry


@pytest.mark.parametrize(
    "text",
    [
        "garbage",
        '{"geometry": "@@@", "state": ""}',
        '{"geometry": 5, "state": "AA=="}',
        '{"schema_version": 99, "geometry": "", "state": ""}',
        "[" * 50_000,
        '{"geometry": "' + "A" * 2_000_000 + '", "state": ""}',
    ],
)
def test_an_unusable_layout_is_set_aside_with_a_message(tmp_path, text):
    _write(tmp_path, text, s.LAYOUT_FILE)
    layout, message = s.load_layout_checked(tmp_path)
    assert layout is None
    assert str(tmp_path / s.LAYOUT_FILE) in message and "layout.json.bad" in message
    assert (tmp_path / (s.LAYOUT_FILE + ".bad")).read_text() == text
    s.save_layout(tmp_path, b"geo", b"state")
    assert s.load_layout_checked(tmp_path) == ((b"geo", b"state"), "")


def test_readers_raise_their_own_error_naming_the_file(tmp_path):
    _write(tmp_path, '{\n  "a": 1,\n  oops\n}')
    with pytest.raises(s.SettingsError, match=r"settings\.json.*line 3"):
        s.read_settings(tmp_path / s.SETTINGS_FILE)
    _write(tmp_path, "[]", s.LAYOUT_FILE)
    with pytest.raises(s.SettingsError, match=r"layout\.json"):
        s.read_layout(tmp_path / s.LAYOUT_FILE)
