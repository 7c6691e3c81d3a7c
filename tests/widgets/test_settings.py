"""Settings: versioned, atomic, refused when bad, and the window's layout survives a restart."""

from __future__ import annotations

import json

import pytest

from stewart_gui import settings as s


def test_round_trip_keeps_every_field(tmp_path):
    original = s.Settings(
        controller="fuzzy2",
        hsv_range={"h_min": 1, "s_min": 2, "v_min": 3, "h_max": 4, "s_max": 5, "v_max": 6},
        setpoint_mm=[12.5, -3.0],
    )
    original.board.kind, original.board.port, original.board.baud = "maestro", "COM3", 9600
    original.sim.ball = "steel"
    s.save_settings(tmp_path, original)
    loaded, problem = s.load_settings(tmp_path)
    assert problem == ""
    assert loaded == original
    assert json.loads((tmp_path / s.SETTINGS_FILE).read_text())["schema_version"] == 1


def test_missing_file_gives_defaults(tmp_path):
    loaded, problem = s.load_settings(tmp_path / "nowhere")
    assert loaded == s.Settings() and problem == ""


def test_the_window_runs_its_loop_in_its_own_process_unless_a_file_says_not(tmp_path):
    # A file written before the setting existed gets the new default, without a message.
    (tmp_path / s.SETTINGS_FILE).write_text(json.dumps({"schema_version": 1, "controller": "pid"}))
    loaded, problem = s.load_settings(tmp_path)
    assert loaded.loop_process is True and loaded.controller == "pid" and problem == ""
    # The escape hatch, kept across a save.
    (tmp_path / s.SETTINGS_FILE).write_text(json.dumps({"loop_process": False}))
    loaded, problem = s.load_settings(tmp_path)
    assert loaded.loop_process is False and problem == ""
    s.save_settings(tmp_path, loaded)
    assert json.loads((tmp_path / s.SETTINGS_FILE).read_text())["loop_process"] is False


@pytest.mark.parametrize(
    "text, words",
    [
        ("{not json", "could not be read"),
        ('{"schema_version": 99}', "newer"),
        ('{"controller": 5}', "controller"),
        ('{"board": "COM3"}', "board"),
        ("[1, 2]", "object"),
    ],
)
def test_bad_file_is_set_aside_with_a_message(tmp_path, text, words):
    (tmp_path / s.SETTINGS_FILE).write_text(text)
    loaded, problem = s.load_settings(tmp_path)
    assert loaded == s.Settings()
    assert words in problem
    # The bad file is kept for the user, not overwritten by the next save.
    assert (tmp_path / (s.SETTINGS_FILE + ".bad")).read_text() == text


def test_write_is_atomic_when_serialising_fails(tmp_path, monkeypatch):
    s.save_settings(tmp_path, s.Settings(controller="fuzzy1"))
    before = (tmp_path / s.SETTINGS_FILE).read_text()

    def broken_replace(src, dst):
        raise OSError("disk full")

    monkeypatch.setattr(s.os, "replace", broken_replace)
    with pytest.raises(OSError):
        s.save_settings(tmp_path, s.Settings(controller="fuzzy2"))
    assert (tmp_path / s.SETTINGS_FILE).read_text() == before
    assert [p.name for p in tmp_path.iterdir()] == [s.SETTINGS_FILE]  # no temp file left


def test_config_dir_precedence(tmp_path, monkeypatch):
    monkeypatch.setenv(s.ENV_VAR, str(tmp_path / "env"))
    assert s.config_dir(tmp_path / "cli") == tmp_path / "cli"
    assert s.config_dir() == tmp_path / "env"
    monkeypatch.delenv(s.ENV_VAR)
    assert "stewart-gui" in str(s.config_dir())


def test_layout_round_trip(tmp_path):
    s.save_layout(tmp_path, b"\x00geo\xff", b"state")
    assert s.load_layout(tmp_path) == (b"\x00geo\xff", b"state")
    (tmp_path / s.LAYOUT_FILE).write_text("garbage")
    assert s.load_layout(tmp_path) is None


@pytest.mark.parametrize(
    "data, field, words",
    [
        ({"sim": {"ball": "lead"}}, ("sim", "ball"), "sim.ball"),
        ({"estimator": "nope"}, ("estimator",), "estimator"),
        ({"source": {"kind": "webcam"}}, ("source", "kind"), "source.kind"),
        ({"board": {"kind": "arduino"}}, ("board", "kind"), "board.kind"),
        ({"setpoint_mm": [1.0]}, ("setpoint_mm",), "setpoint_mm"),
        ({"setpoint_mm": ["a", 2]}, ("setpoint_mm",), "setpoint_mm"),
        ({"plate_corners_px": [[0, 0], [1, 0], [1, 1]]}, ("plate_corners_px",), "plate_corners"),
        ({"plate_corners_px": [[0, 0], [1, 0], [1, 1], [0, "x"]]}, ("plate_corners_px",), "plate"),
        ({"sim": {"fps": 0}}, ("sim", "fps"), "sim.fps"),
        ({"plate_size_mm": -300}, ("plate_size_mm",), "plate_size_mm"),
        ({"history_s": 0}, ("history_s",), "history_s"),
        ({"pid_gains": {"kp": 0.1, "kq": 1}}, ("pid_gains",), "pid_gains"),
        ({"pid_gains": {"kp": "fast"}}, ("pid_gains",), "pid_gains"),
    ],
)
def test_a_bad_value_is_reset_to_its_default_with_a_message(tmp_path, data, field, words):
    good = {"controller": "fuzzy2", "sim": {"rim": False}}
    merged = {**good, **data, "sim": {**good["sim"], **data.get("sim", {})}}
    (tmp_path / s.SETTINGS_FILE).write_text(json.dumps(merged))
    loaded, problem = s.load_settings(tmp_path)
    assert words in problem
    value, default = loaded, s.Settings()
    for part in field:
        value, default = getattr(value, part), getattr(default, part)
    assert value == default
    # The other fields are kept, and the file is not set aside.
    assert loaded.controller == "fuzzy2" and loaded.sim.rim is False
    assert (tmp_path / s.SETTINGS_FILE).exists()


def test_the_window_opens_on_settings_with_bad_names(qtbot, make_window, config_dir):
    config_dir.mkdir(parents=True)
    (config_dir / s.SETTINGS_FILE).write_text(
        json.dumps({"sim": {"ball": "lead"}, "estimator": "nope"})
    )
    win = make_window(config_dir)
    assert win.session.simulator is not None
    assert win.session.settings.sim.ball == s.Settings().sim.ball
    qtbot.waitUntil(lambda: "sim.ball" in win.statusBar().currentMessage(), timeout=2000)
    win.close()
