"""The fit finds a twin's hidden latency, servo speed and level bias from a recording of the
test tilts (the recording made as the app makes one on hardware: the loop's Recorder CSV).

The hidden rigs have realistic timing: a webcam stamped on arrival (the latency invisible to the
software) with 15 ms of jitter, 1 % dropped frames and 0.3 px of centroid noise, and one the
whole realistic rig (backlash, dead band, speed lost lifting, drag, plate motion), each with
other hidden latency, servo speed and level bias. Issue 14's targets: latency within 10 ms,
servo rate within 10 %, level bias within 0.1°. The recording keeps each frame's number and
the camera driver's stamp of it and each command's send time, as the app records them on
hardware (see docs/paper-reproduction.md, "Fitting the twin to a rig")."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from stewart_gui.core import rigfit
from stewart_gui.core.rigfit import ExcitedController
from stewart_gui.core.sim.profiles import load_rig_profile

#: (base profile, latency ms, servo s/60°, servo play °, level roll °, level pitch °, seed); the
#: realistic rig's play is 0.5°. The last four sets were first fitted after the fit was done.
HIDDEN = (
    ("webcam", 65.0, 0.21, 0.0, 0.25, -0.15, 3),
    ("webcam", 40.0, 0.12, 0.0, -0.4, 0.3, 1),
    ("real-webcam", 100.0, 0.23, 0.5, 0.35, 0.35, 7),
    ("real-webcam", 85.0, 0.19, 1.0, -0.2, -0.3, 21),
    ("real-webcam", 60.0, 0.16, 0.0, 0.3, 0.0, 22),
    ("webcam", 110.0, 0.14, 0.8, -0.1, 0.35, 23),
    ("real-webcam", 70.0, 0.25, 0.3, 0.15, -0.25, 24),
    # The two whose speed was 10-15 % off while the test tilts threw the ball to the rim.
    ("real-webcam", 80.0, 0.12, 0.3, 0.1, 0.1, 14),
    ("real-webcam", 120.0, 0.15, 1.0, 0.2, -0.2, 11),
)


@pytest.fixture(
    scope="module", params=HIDDEN, ids=lambda h: f"{h[0]}-{h[1]:g}ms-{h[2]:g}-play{h[3]:g}"
)
def fitted(tmp_path_factory, request):
    base, latency, speed, play, roll, pitch, seed = request.param
    hidden = load_rig_profile(base).replace(
        name="hidden",
        latency_ms=latency,
        servo_speed_s_per_60deg=speed,
        backlash_deg=play,
        level_roll_deg=roll,
        level_pitch_deg=pitch,
    )
    path = tmp_path_factory.mktemp("fit") / "run.csv"
    run = rigfit.record_excitation(hidden, path, seed=seed)
    assert not run.metrics.ball_lost
    # The test tilts keep the ball clear of the rim (a 20 mm ball touches it at 130 mm): every
    # window within RIM_MARGIN_MM, so the fit has every test (the guard ends a test that would
    # carry the ball too far; before it one set reached 129.9 mm).
    far = np.maximum(abs(run.trace["x_mm"]), abs(run.trace["y_mm"]))
    assert far.max() <= rigfit.RIM_MARGIN_MM
    # nothing told of the servos but their lag: the play and the speed lost lifting are the
    # fit's to find
    fit = rigfit.fit_recording(rigfit.read_recording(path))
    return hidden, path, fit


@pytest.mark.slow
def test_the_fit_finds_the_hidden_latency_within_10_ms(fitted):
    hidden, _, fit = fitted
    assert fit.latency_ms == pytest.approx(hidden.latency_ms, abs=10.0)


@pytest.mark.slow
def test_the_fit_finds_the_hidden_level_bias_within_0_1_degree(fitted):
    hidden, _, fit = fitted
    assert fit.level_roll_deg == pytest.approx(hidden.level_roll_deg, abs=0.1)
    assert fit.level_pitch_deg == pytest.approx(hidden.level_pitch_deg, abs=0.1)


@pytest.mark.slow
def test_the_fit_finds_the_hidden_servo_speed_within_10_percent(fitted):
    hidden, _, fit = fitted
    assert fit.servo_speed_s_per_60deg == pytest.approx(hidden.servo_speed_s_per_60deg, rel=0.10)
    # and the share lost lifting (the realistic rig's 30 %, none on the webcam rig)
    assert fit.load_slowdown == pytest.approx(hidden.load_slowdown, abs=0.1)


@pytest.mark.slow
def test_the_fit_finds_the_hidden_servo_play(fitted):
    """Not one of the targets: the play is found to find the latency (unmodelled, it reads as
    latency at every reversal). It is rough: found to half a degree, with or without play
    (0-0.38° on the sets without; the realistic rig's drag and vision's error pull it high)."""
    hidden, _, fit = fitted
    assert fit.servo_backlash_deg == pytest.approx(hidden.backlash_deg, abs=0.5)


@pytest.mark.slow
def test_the_fit_finds_the_rolling_gain(fitted):
    hidden, _, fit = fitted
    # 3/5·g for a ping-pong ball, as a camera off scale sees it (not one of the targets: on
    # the realistic rig the unmodelled drag and plate motion take it a few % off)
    expected = 0.6 * 9810.0 * hidden.camera_scale
    realistic = hidden.drag_coefficient > 0.0 or hidden.plate_motion
    assert fit.rolling_gain_mm_s2 == pytest.approx(expected, rel=0.10 if realistic else 0.05)


@pytest.mark.slow
def test_fit_command_writes_a_profile_the_twin_loads_and_applies_the_latency(fitted, tmp_path):
    from stewart_gui.settings import load_settings
    from tests.support import run_cli

    hidden, path, _ = fitted
    out = tmp_path / "mine.toml"
    config = tmp_path / "config"
    # the speed lost lifting and the play told (the fit's own search of them is tested
    # above): a shorter fit
    told = (
        "--load-slowdown",
        f"{hidden.load_slowdown:g}",
        "--backlash-deg",
        f"{hidden.backlash_deg:g}",
    )
    result = run_cli(
        "fit",
        str(path),
        *told,
        "--out",
        str(out),
        "--apply",
        "--config",
        str(config),
        timeout_s=600,
    )
    assert result.returncode == 0, result.stderr
    assert "latency" in result.stdout
    profile = load_rig_profile(out)
    assert profile.latency_ms == pytest.approx(hidden.latency_ms, abs=10.0)
    assert profile.timestamp == "arrival"
    assert profile.backlash_deg == hidden.backlash_deg  # as told
    profile.sim_config()
    # --apply: the app's settings now hold the same latency, for the hardware rig
    settings, message = load_settings(config)
    assert message == ""
    assert settings.camera.latency_ms == pytest.approx(profile.latency_ms, abs=0.05)


def test_the_excitation_windows_hold_each_test_whole():
    t = rigfit.LEAD_S
    windows = rigfit.excitation_windows_s()
    assert len(windows) == len(rigfit.TESTS)
    for (a, b), (_, _, beat) in zip(windows, rigfit.TESTS):
        assert a < t and t + rigfit.BEATS * beat < b
        t += rigfit.BEATS * beat + rigfit.REST_S


def test_a_file_that_is_no_recording_is_refused(tmp_path):
    bad = tmp_path / "bad.csv"
    bad.write_text("a,b\n1,2\n", encoding="utf-8")
    with pytest.raises(ValueError, match="not a recording of the loop"):
        rigfit.read_recording(bad)
    with pytest.raises(ValueError, match="cannot read"):
        rigfit.read_recording(tmp_path / "none.csv")


def test_the_excited_controller_passes_the_rig_on_to_the_one_it_wraps():
    """A fit run's controller is told its rig like any other (core.control.tell_rig)."""
    from stewart_gui.core.control import RigFacts, make_controller, tell_rig

    excited = ExcitedController(make_controller("tuned-pd"))
    tell_rig(excited, RigFacts(delay_s=0.123, stamp_lag_s=0.05, servo_backlash_deg=0.4))
    comp = excited.inner.compensation
    assert (comp.delay_s, comp.stamp_lag_s, comp.servo_backlash_deg) == (0.123, 0.05, 0.4)


def test_a_test_that_would_carry_the_ball_too_far_ends_and_the_controller_takes_it_back():
    from stewart_gui.core.control import BallState, TiltCommand

    class Pushing:  # the controller being excited: it always asks for 2 degrees
        def reset(self):
            pass

        def update(self, state, setpoint_mm, dt_s):
            return TiltCommand(2.0, 2.0)

    excited = ExcitedController(Pushing())
    dt = 1 / 30
    t_test = rigfit.LEAD_S + 0.5 * rigfit.TESTS[0][2]  # inside the first test's first beat
    at_rest = BallState(0.0, 0.0, 0.0, 0.0, 0.0)
    excited.update(at_rest, (0.0, 0.0), dt)
    axis, amp, _ = rigfit.TESTS[0]
    # Slow and near the middle: the test's tilt, on the controller's recent mean.
    near = excited.update(BallState(t_test, 5.0, 5.0, 10.0, 10.0), (0.0, 0.0), dt)
    assert getattr(near, f"{axis}_deg") == pytest.approx(amp, abs=0.2)
    # Seen 50 mm out and rolling out at 150 mm/s (100 mm within the lookahead): the test ends
    # for the rest of its beats and the controller has its axis back.
    far = BallState(t_test + dt, 50.0, 50.0, 150.0, 150.0)
    out = excited.update(far, (0.0, 0.0), dt)
    assert getattr(out, f"{axis}_deg") == 2.0
    later = BallState(t_test + 2.5 * rigfit.TESTS[0][2], 10.0, 10.0, 0.0, 0.0)
    assert getattr(excited.update(later, (0.0, 0.0), dt), f"{axis}_deg") == 2.0


def _stamped_run(seed: int = 0, n: int = 400, fps: float = 30.0):
    """A webcam's stamps, made here: a capture grid with 1 % of the frames dropped, arrival
    80 ms later with 15 ms of jitter (in order), the driver's stamp a frame after the capture
    with 1 ms of jitter on a clock that counts from boot, and the loop's clock 5 s apart from
    the arrival stamps, its tick reading each frame up to a frame period after it arrived."""
    rng = np.random.default_rng(seed)
    k = np.flatnonzero(rng.random(int(n * 1.02)) > 0.01)[:n]
    capture = k / fps
    arrival = np.maximum.accumulate(capture + 0.080 + rng.normal(0.0, 0.015, n))
    driver = capture + 1.0 / fps + rng.normal(0.0, 0.001, n) + 12345.0
    tick = arrival + rng.uniform(0.0, 1.0 / fps, n) + 5.0
    sent = tick + 0.002
    return k, capture, arrival, driver, tick, sent


def test_frame_times_come_from_the_drivers_stamps_or_the_frames_numbers():
    """The rows' frame times are the capture grid moved onto the arrival stamps (what the
    software's clock says of glass to software), the jitter gone; the send times come onto
    the same clock."""
    k, capture, arrival, driver, tick, sent = _stamped_run()
    n = len(k)
    plain = rigfit.Recording(arrival, *np.zeros((4, n)))
    for stamps in ({"capture_s": driver}, {"frame_index": k.astype(float)}):
        rec = dataclasses.replace(plain, tick_s=tick, sent_s=sent, **stamps)
        t_frame, t_cmd = rigfit.frame_times(rec)
        lag = t_frame - capture
        assert np.std(lag) < 0.0015  # the arrival's 15 ms jitter is gone
        assert np.mean(lag) == pytest.approx(0.080, abs=0.005)  # the latency is kept
        # the loop's clock is 5 s off: the commands go out 2 ms after each tick, a frame
        # period at most after the frame arrived
        assert t_cmd is not None
        assert np.all((t_cmd - arrival > 0.0015) & (t_cmd - arrival < 0.002 + 1.0 / 30.0))
    t_frame, t_cmd = rigfit.frame_times(plain)  # a recording from before the stamps
    assert t_cmd is None and np.array_equal(t_frame, arrival)


def test_a_recording_without_the_stamp_columns_still_reads(tmp_path):
    from stewart_gui.core.loop import TELEMETRY_FIELDS

    old = [f for f in TELEMETRY_FIELDS if f not in rigfit.STAMP_COLUMNS]
    path = tmp_path / "old.csv"
    rows = [",".join(old)] + [",".join(f"{i / 30.0:.4f}" for _ in old) for i in range(80)]
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    rec = rigfit.read_recording(path)
    assert len(rec.t_s) == 80
    assert (rec.frame_index, rec.capture_s, rec.tick_s, rec.sent_s) == (None,) * 4


def test_the_loop_records_each_frames_number_and_stamps_and_each_commands_send_time(tmp_path):
    """A twin run at the webcam's timing: frame numbers rise (gaps where frames were dropped
    or skipped), the driver's stamps sit on the 30 fps grid (1 ms of jitter, not the
    arrival's 15 ms) and never after the frame arrived, the pulses go out in their tick."""
    import csv

    from stewart_gui.core import experiment as ex
    from stewart_gui.core.control import make_controller
    from stewart_gui.core.loop import Recorder
    from stewart_gui.core.sim.rig import DRIVER_EPOCH_S

    path = tmp_path / "run.csv"
    recorder = Recorder(path)
    config = ex.ExperimentConfig(duration_s=3.0, seed=2, rig="webcam")
    ex.run_experiment(lambda: make_controller("tuned-pd"), (20.0, 0.0), config, recorder=recorder)
    recorder.close()
    with path.open(newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    col = {name: np.array([float(r[name]) for r in rows]) for name in rows[0]}
    k = col["frame_index"]
    assert np.all(np.diff(k) >= 1) and len(rows) > 60
    driver = col["frame_capture_s"] - DRIVER_EPOCH_S
    grid = driver - k / 30.0
    assert np.std(grid) < 0.002 and np.mean(grid) == pytest.approx(1.0 / 30.0, abs=0.002)
    assert np.all(driver <= col["t_s"] + 1e-6)  # stamped before it arrived
    assert np.all(col["tick_s"] >= col["t_s"] - 1e-6)  # read after it arrived
    assert np.all(col["sent_s"] >= col["tick_s"])
