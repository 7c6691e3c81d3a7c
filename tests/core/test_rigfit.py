"""The fit finds a twin's hidden latency, servo speed and level bias from a recording of the
test tilts (the recording made as the app makes one on hardware: the loop's Recorder CSV).

The hidden rig is a webcam stamped on arrival (the latency invisible to the software) without
jitter: with the typical webcam's 15 ms of jitter the latency and bias still come out within
10 ms and 0.1°, but the servo speed only within about 20 % (see docs/paper-reproduction.md)."""

from __future__ import annotations

import pytest

from stewart_gui.core import rigfit
from stewart_gui.core.sim.profiles import load_rig_profile

HIDDEN = load_rig_profile("webcam").replace(
    name="hidden",
    jitter_ms=0.0,
    latency_ms=65.0,
    servo_speed_s_per_60deg=0.21,
    level_roll_deg=0.25,
    level_pitch_deg=-0.15,
)


@pytest.fixture(scope="module", params=[3, 4])
def fitted(tmp_path_factory, request):
    path = tmp_path_factory.mktemp("fit") / "run.csv"
    run = rigfit.record_excitation(HIDDEN, path, seed=request.param)
    assert not run.metrics.ball_lost
    return path, rigfit.fit_recording(rigfit.read_recording(path))


def test_the_fit_finds_the_hidden_latency_within_10_ms(fitted):
    _, fit = fitted
    assert fit.latency_ms == pytest.approx(65.0, abs=10.0)


def test_the_fit_finds_the_hidden_servo_speed_within_10_percent(fitted):
    _, fit = fitted
    assert fit.servo_speed_s_per_60deg == pytest.approx(0.21, rel=0.10)


def test_the_fit_finds_the_hidden_level_bias_within_0_1_degree(fitted):
    _, fit = fitted
    assert fit.level_roll_deg == pytest.approx(0.25, abs=0.1)
    assert fit.level_pitch_deg == pytest.approx(-0.15, abs=0.1)


def test_the_fit_finds_the_rolling_gain_and_frame_rate(fitted):
    _, fit = fitted
    assert fit.rolling_gain_mm_s2 == pytest.approx(0.6 * 9810.0, rel=0.05)  # 3/5·g
    assert fit.fps == pytest.approx(30.0, rel=0.01)


def test_fit_command_writes_a_profile_the_twin_loads(fitted, tmp_path, capsys):
    from stewart_gui.cli import main

    path, _ = fitted
    out = tmp_path / "mine.toml"
    assert main(["fit", str(path), "--out", str(out)]) == 0
    assert "latency" in capsys.readouterr().out
    profile = load_rig_profile(out)
    assert profile.latency_ms == pytest.approx(65.0, abs=10.0)
    assert profile.timestamp == "arrival"
    profile.sim_config()


def test_a_file_that_is_no_recording_is_refused(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(ValueError, match="not a recording of the loop"):
        rigfit.read_recording(bad)
    with pytest.raises(ValueError, match="cannot read"):
        rigfit.read_recording(tmp_path / "none.csv")
