"""``stewart-gui track`` with a turned camera, a lens file and markers; ``markers`` and ``lens``."""

from __future__ import annotations

import json
import math

import cv2
import pytest

from stewart_gui.core.vision.synth import (
    GREEN_BGR,
    SynthBall,
    SynthCamera,
    SynthScene,
    render,
    render_checkerboard,
)
from tests.support import run_cli

POSES = [
    (0, 0, 0, (0, 0)),
    (15, 0, 5, (-60, 40)),
    (-15, 10, -5, (60, -40)),
    (0, -18, 10, (50, 50)),
    (10, 15, 0, (-50, -50)),
    (-12, -12, 20, (0, 60)),
    (20, -5, -15, (0, -60)),
]


@pytest.fixture(scope="module")
def lens_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("boards")
    cam = SynthCamera(lens_k1=-0.3)
    for i, (roll, pitch, yaw, offset) in enumerate(POSES):
        image, _ = render_checkerboard(
            9, 6, 25.0, camera=cam, roll_deg=roll, pitch_deg=pitch, yaw_deg=yaw, offset_mm=offset
        )
        cv2.imwrite(str(folder / f"board{i}.png"), image)
    (folder / "notes.png").write_bytes(b"not an image")
    out = folder / "lens.json"
    result = run_cli("lens", str(folder), "--board", "9x6", "--square", "25", "--out", str(out))
    assert result.returncode == 0, result.stderr
    assert "7 views" in result.stdout and "skipped notes.png (unreadable)" in result.stdout
    rms = float(result.stdout.split("reprojection error ")[1].split()[0])
    assert rms <= 0.5
    return out


def test_track_with_a_turned_mirrored_barrel_lens_camera(tmp_path, lens_file):
    camera = SynthCamera(rotation_deg=90, mirrored=True, lens_k1=-0.3)
    path = [(120.0, 20.0), (-40.0, -128.0)]
    for i, pos in enumerate(path):
        scene = SynthScene(camera=camera, balls=[SynthBall(*pos, color_bgr=GREEN_BGR)], seed=i)
        cv2.imwrite(str(tmp_path / f"f{i}.png"), render(scene).image_bgr)
    args = ["track", str(tmp_path), "--hsv", "50,100,60,75,255,255", "--focal-px", "900", "--json"]
    plain = json.loads(run_cli(*args).stdout)
    fixed = run_cli(*args, "--rotation", "90", "--mirror", "--lens", str(lens_file))
    assert fixed.returncode == 0, fixed.stderr
    frames = json.loads(fixed.stdout)["frames"]
    for rec, before, pos in zip(frames, plain["frames"], path):
        assert math.dist(rec["ball_mm"], pos) <= 1.0
        assert math.dist(before["ball_mm"], pos) > 50  # without the setting: the wrong axes


def test_track_says_plate_not_found_and_gives_pixels(tmp_path):
    scene = SynthScene(show_plate=False, balls=[SynthBall(10, 20)])
    cv2.imwrite(str(tmp_path / "f0.png"), render(scene).image_bgr)
    result = run_cli("track", str(tmp_path), "--hsv", "5,110,100,25,255,255")
    assert result.returncode == 0, result.stderr
    assert "mm none (plate not found: draw its outline or use markers)" in result.stdout
    assert "ball px (" in result.stdout


def test_markers_sheet_and_bad_options(tmp_path):
    result = run_cli("markers", str(tmp_path / "sheet.pdf"), "--size", "40")
    assert result.returncode == 0 and (tmp_path / "sheet.pdf").read_bytes().startswith(b"%PDF")
    bad = run_cli("markers", str(tmp_path / "sheet.svg"))
    assert (
        bad.returncode != 0
        and "must end in .pdf or .png" in bad.stderr
        and "Traceback" not in bad.stderr
    )
    bad = run_cli("track", str(tmp_path), "--lens", str(tmp_path / "missing.json"))
    assert bad.returncode != 0 and "cannot read lens file" in bad.stderr
    assert "Traceback" not in bad.stderr
    bad = run_cli("track", str(tmp_path), "--markers", "400")
    assert bad.returncode != 0 and "markers must" in bad.stderr and "Traceback" not in bad.stderr
    bad = run_cli("lens", str(tmp_path), "--out", str(tmp_path / "l.json"))
    assert bad.returncode != 0 and "at least 3 views" in bad.stderr
