"""``stewart-gui experiment`` and ``stewart-gui tune`` from the command line."""

from __future__ import annotations

import csv
import json

import pytest

from tests.support import run_cli


def test_experiment_json_from_one_point_with_the_pid_baseline(tmp_path):
    out = tmp_path / "trace.csv"
    png = tmp_path / "runs.png"
    r = run_cli(
        "experiment",
        "--controller",
        "pid",
        "--start",
        "100,-80",
        "--duration",
        "4",
        "--camera",
        "ideal",
        "--json",
        "--csv",
        str(out),
        "--plot",
        str(png),
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    run = data["controllers"]["pid"]["runs"][0]
    assert run["start_mm"] == [100.0, -80.0]
    assert set(run) >= {"settling_time_s", "band_peak_mm", "overshoot_pct", "ball_lost"}
    lines = out.read_text().splitlines()
    assert lines[0].startswith("controller,start_x_mm") and len(lines) > 300
    assert png.stat().st_size > 10_000


def test_experiment_table_lists_the_four_corners():
    r = run_cli("experiment", "--controller", "pid", "--duration", "2", "--camera", "ideal")
    assert r.returncode == 0, r.stderr
    assert r.stdout.count("pid ") >= 4 and "summary" in r.stdout


def test_bad_arguments_give_one_line_errors():
    r = run_cli("experiment", "--start", "12")
    assert r.returncode == 2 and "--start must be 2" in r.stderr and "Traceback" not in r.stderr
    r = run_cli("experiment", "--controller", "no-such-controller", "--duration", "1")
    assert r.returncode == 2 and "Traceback" not in r.stderr


@pytest.mark.parametrize(
    "args, message",
    [
        (["--circle", "80,0"], "period must be a positive number"),
        # refused while parsing (commands/_args.py): the option, its bounds and unit
        (["--fps", "0"], "--fps: must be between 1 and 1000 fps, got 0"),
        (["--fps", "nan"], "--fps: must be between 1 and 1000 fps, got nan"),
        (["--fps", "1e9"], "--fps: must be between 1 and 1000 fps"),
        (["--servo-speed", "0"], "--servo-speed: must be between 0.01 and 10 s/60°"),
        (["--latency", "-1"], "--latency: must be a whole number between 0 and 100 frames"),
        (["--latency", "100000"], "--latency: must be a whole number between 0 and 100"),
        (["--band", "-5"], "--band: must be between 0.1 and 1000 mm"),
        (["--duration", "0"], "--duration: must be between 0.1 and 3600 s, got 0"),
        (["--duration", "1e12"], "--duration: must be between 0.1 and 3600 s"),
        (["--duration-s", "0.001", "--fps", "1e9"], "must be between"),
        (["--csv", "/nonexistent-folder/x.csv"], "no folder /nonexistent-folder"),
        (["--plot", "."], "must end in .png or .svg or .pdf"),
        (["--start", "nan,0"], "--start must be finite"),
        (["--start", "0,inf"], "--start must be finite"),
        (["--start", "140,0"], "off the plate"),  # 300 mm plate, 20 mm ball: centre within ±130
        (["--push", "0.5,nan,0"], "--push must be finite"),
        (["--push", "5,100,0"], "must come during the run"),
        (["--trajectory", "square", "--size", "131"], "leaves the plate"),
        (["--trajectory", "eight", "--period", "-8"], "--period: must be between 0.1 and 3600 s"),
        (["--trajectory", "circle", "--circle", "80,8"], "not both"),
    ],
)
def test_bad_settings_are_refused_before_the_runs(args, message):
    r = run_cli("experiment", "--controller", "pid", "--camera", "ideal", "--duration", "1", *args)
    assert r.returncode == 2, r.stderr
    assert message in r.stderr and "Traceback" not in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr


def test_an_eight_and_a_square_are_tracked_with_no_overshoot_column(tmp_path):
    out = tmp_path / "eight.csv"
    r = run_cli(
        "experiment",
        "--controller",
        "pid",
        "--camera",
        "ideal",
        "--duration",
        "8",
        "--trajectory",
        "eight",
        "--size",
        "80",
        "--period",
        "8",
        "--csv",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    row = r.stdout.splitlines()[2].split()
    assert row[0] == "pid" and "%" not in r.stdout
    assert row[3] == "–" and row[6] == "–" and row[7] == "–"  # settled, overshoot, to centre
    # A figure eight reaching 80 mm either side: 160 mm wide, half as high, through the centre.
    rows = list(csv.DictReader(out.open()))
    sx = [float(row["setpoint_x_mm"]) for row in rows]
    sy = [float(row["setpoint_y_mm"]) for row in rows]
    assert max(sx) == pytest.approx(80, abs=0.5) and min(sx) == pytest.approx(-80, abs=0.5)
    assert max(sy) == pytest.approx(40, abs=0.5) and min(sy) == pytest.approx(-40, abs=0.5)
    assert (sx[0], sy[0]) == pytest.approx((0, 0), abs=1e-9)

    r = run_cli(
        "experiment",
        "--controller",
        "pid",
        "--camera",
        "ideal",
        "--duration",
        "3",
        "--trajectory",
        "square",
        "--size",
        "70",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    run = json.loads(r.stdout)["controllers"]["pid"]["runs"][0]
    assert run["start_mm"] == [-70.0, -70.0]  # the square's first corner, 140 mm side
    assert run["tracking_rms_mm"] is not None  # measured after the first 2 s


def test_the_command_offers_every_trajectory_the_core_builds():
    from stewart_gui.cli import build_parser
    from stewart_gui.core.experiment import TRAJECTORY_KINDS

    for kind in TRAJECTORY_KINDS:
        assert build_parser().parse_args(["experiment", "--trajectory", kind]).trajectory == kind


def test_the_circle_shorthand_starts_on_the_circle():
    r = run_cli(
        "experiment",
        "--controller",
        "pid",
        "--camera",
        "ideal",
        "--duration",
        "2",
        "--circle",
        "60,4",
        "--json",
    )
    assert r.returncode == 0, r.stderr
    assert json.loads(r.stdout)["controllers"]["pid"]["runs"][0]["start_mm"] == [60.0, 0.0]


def test_tune_runs_a_few_evaluations_and_writes_a_loadable_rule_set(tmp_path):
    out = tmp_path / "tuned.json"
    r = run_cli(
        "tune",
        "--rig",
        "ideal",
        "--rigs",
        "1",
        "--duration",
        "2",
        "--budget",
        "3",
        "--workers",
        "1",
        "--out",
        str(out),
        "--json",
    )
    assert r.returncode == 0, r.stderr
    data = json.loads(r.stdout)
    assert data["evaluations"] >= 3
    assert (tmp_path / "tuned.control.toml").is_file()  # its compensation, beside it
    r = run_cli(
        "experiment",
        "--controller",
        str(out),
        "--start",
        "50,50",
        "--duration",
        "2",
        "--camera",
        "ideal",
        "--json",
    )
    assert r.returncode == 0, r.stderr


def test_experiment_saves_the_camera_frames_as_a_video(tmp_path):
    import cv2

    video = tmp_path / "run.avi"
    r = run_cli(
        "experiment",
        "--controller",
        "tuned-pd",
        "--start",
        "60,60",
        "--duration",
        "1",
        "--video",
        str(video),
    )
    assert r.returncode == 0, r.stderr
    cap = cv2.VideoCapture(str(video))
    frames = int(cap.get(cv2.CAP_PROP_FRAME_COUNT))
    ok, first = cap.read()
    cap.release()
    assert ok and first.shape == (480, 640, 3)
    assert frames == pytest.approx(60, abs=3)  # one second at 60 fps
    r = run_cli("experiment", "--camera", "ideal", "--video", str(video), "--duration", "1")
    assert r.returncode == 2 and "virtual camera" in r.stderr


@pytest.mark.parametrize(
    "name, message",
    [
        ("run.txt", "run.txt: must end in .avi or .mp4"),
        ("missing/run.avi", "no folder"),
    ],
)
def test_a_video_that_cannot_be_written_is_refused_before_the_runs(tmp_path, name, message):
    video = tmp_path / name
    r = run_cli(
        "experiment",
        "--controller",
        "pid",
        "--start",
        "30,30",
        "--duration",
        "1",
        "--video",
        str(video),
    )
    assert r.returncode == 2 and message in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1, r.stderr
    assert not video.exists()
