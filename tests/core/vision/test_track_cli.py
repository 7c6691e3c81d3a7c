"""``stewart-gui track`` on recordings the tests render and write."""

from __future__ import annotations

import csv
import json
import math

import cv2
import pytest

from stewart_gui.core.vision.synth import RED_BGR, SynthBall, SynthScene, render
from tests.support import run_cli

PATH = [(-80.0, -40.0), (-20.0, 10.0), (40.0, 60.0), None, (100.0, -90.0)]


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    folder = tmp_path_factory.mktemp("run")
    truths = []
    for i, pos in enumerate(PATH):
        balls = [] if pos is None else [SynthBall(*pos, color_bgr=RED_BGR)]
        frame = render(SynthScene(balls=balls, noise_sigma=3, seed=i))
        cv2.imwrite(str(folder / f"f{i}.png"), frame.image_bgr)
        truths.append(frame)
    return folder, truths


def test_track_json_with_a_click_on_a_red_ball(recording):
    folder, truths = recording
    u, v = truths[0].balls_px[0]
    result = run_cli(
        "track",
        str(folder),
        "--click",
        f"{u:.0f},{v:.0f}",
        "--focal-px",
        "900",
        "--fps",
        "20",
        "--json",
    )
    assert result.returncode == 0, result.stderr
    out = json.loads(result.stdout)
    ball = out["config"]["ball"]
    assert ball["h_min"] > ball["h_max"]  # wraps through 0
    assert f"--hsv {ball['h_min']},{ball['s_min']}," in result.stderr  # to reuse it
    frames = out["frames"]
    assert [f["index"] for f in frames] == list(range(len(PATH)))
    assert frames[2]["timestamp_s"] == pytest.approx(0.1)
    for rec, pos, truth in zip(frames, PATH, truths):
        if pos is None:
            assert rec["ball_mm"] is None and rec["status"] == "no ball"
            continue
        assert math.dist(rec["ball_mm"], pos) <= 1.0
        assert math.dist(rec["ball_px"], truth.balls_px[0]) <= 1.0
        assert len(rec["plate_corners_px"]) == 4


def test_track_text_and_csv_with_a_typed_range(recording, tmp_path):
    folder, truths = recording
    out_csv = tmp_path / "track.csv"
    result = run_cli(
        "track",
        str(folder),
        "--hsv",
        "170,100,80,10,255,255",
        "--plate-size",
        "300x300",
        "--csv",
        str(out_csv),
    )
    assert result.returncode == 0, result.stderr
    lines = result.stdout.strip().splitlines()
    assert len(lines) == len(PATH)
    assert "ball none (no ball)" in lines[3] and "mm (" in lines[0] and "plate (" in lines[0]
    rows = list(csv.DictReader(out_csv.open()))
    assert len(rows) == len(PATH) and rows[3]["ball_x_mm"] == ""
    u, v = truths[1].balls_px[0]
    assert float(rows[1]["ball_x_px"]) == pytest.approx(u, abs=1.0)
    assert float(rows[1]["ball_y_px"]) == pytest.approx(v, abs=1.0)


@pytest.mark.parametrize(
    "args, message",
    [
        (["--hsv", "1,2,3"], "--hsv must be 6"),
        (["--hsv", "0,0,0,200,255,255"], "h_max"),
        (["--click", "abc"], "--click must be 2"),
        (["--plate-size", "300"], "--plate-size"),
        (["--plate-size", "nanxnan"], "--plate-size must be positive and finite"),
        (["--plate-size", "300xinf"], "--plate-size must be positive and finite"),
        (["--click", "10,nan"], "--click must be finite"),
        (["--hsv", "0,0,0,inf,255,255"], "--hsv must be finite"),
        (["--ball-diameter", "nan"], "--ball-diameter: must be between 1 and 1000 mm, got nan"),
        (["--focal-px", "nan"], "--focal-px: must be between 1 and 1e+06 px, got nan"),
        (["--fps", "nan"], "--fps: must be between 0.1 and 10000 fps, got nan"),
    ],
)
def test_track_bad_options_are_one_line_errors(recording, args, message):
    folder, _ = recording
    result = run_cli("track", str(folder), *args)
    assert result.returncode == 2
    assert message in result.stderr and "Traceback" not in result.stderr
    assert len(result.stderr.strip().splitlines()) == 1


def test_track_missing_source_is_a_one_line_error(tmp_path):
    result = run_cli("track", str(tmp_path / "nothing.avi"))
    assert result.returncode == 2 and "no such file" in result.stderr
    assert "Traceback" not in result.stderr
