"""Lens calibration on rendered checkerboard views through a barrel lens (k1 = -0.3)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from stewart_gui.core.vision import HsvRange, VisionConfig, VisionPipeline
from stewart_gui.core.vision.lens import LensModel, calibrate_lens, find_board, lens_path
from stewart_gui.core.vision.synth import (
    SynthBall,
    SynthCamera,
    SynthScene,
    render,
    render_checkerboard,
)

CAMERA = SynthCamera(lens_k1=-0.3)
ORANGE = HsvRange(5, 110, 100, 25, 255, 255)
# Board poses a user would show the camera: tilted every way, turned, off-centre.
POSES = [
    (0, 0, 0, (0, 0)),
    (15, 0, 5, (-60, 40)),
    (-15, 10, -5, (60, -40)),
    (0, -18, 10, (50, 50)),
    (10, 15, 0, (-50, -50)),
    (-12, -12, 20, (0, 60)),
    (20, -5, -15, (0, -60)),
    (5, 20, 30, (-70, 0)),
    (-20, 5, 45, (70, 0)),
    (8, -16, -30, (30, 30)),
]


@pytest.fixture(scope="module")
def calibration():
    views = []
    for roll, pitch, yaw, offset in POSES:
        image, truth = render_checkerboard(
            9, 6, 25.0, camera=CAMERA, roll_deg=roll, pitch_deg=pitch, yaw_deg=yaw, offset_mm=offset
        )
        corners = find_board(image, 9, 6)
        assert corners is not None
        # The corners found are where the renderer put them (to a fraction of a pixel).
        nearest = np.min(np.linalg.norm(corners[:, None] - truth[None], axis=2), axis=1)
        assert nearest.max() < 0.5
        views.append(corners)
    return calibrate_lens(views, 9, 6, 25.0, (CAMERA.width_px, CAMERA.height_px), camera="synth")


def test_reprojection_error_under_half_a_pixel(calibration):
    lens = calibration.lens
    assert lens.rms_px <= 0.5
    assert max(calibration.per_view_rms_px) <= 0.5
    # The intrinsics are the renderer's: focal length and principal point.
    assert lens.focal_px == pytest.approx(CAMERA.focal_px, rel=0.01)
    truth = CAMERA.lens()
    # The model maps points as the true lens does, over the whole frame.
    # (where the boards were: within 200 px of the centre, which takes in the whole plate)
    grid = np.stack(np.meshgrid(np.linspace(120, 520, 12), np.linspace(40, 440, 9)), -1)
    grid = grid.reshape(-1, 2)
    assert np.abs(lens.undistort_px(grid) - truth.undistort_px(grid)).max() < 1.0


@pytest.mark.parametrize("pos", [(135, 0), (0, -135), (128, 128), (-125, 122)])
def test_ball_at_the_plate_edge_within_1_mm_after_correction(calibration, pos):
    frame = render(SynthScene(camera=CAMERA, balls=[SynthBall(*pos)]))
    errors = {}
    for name, lens in (("before", None), ("after", calibration.lens)):
        cfg = VisionConfig(ball=ORANGE, camera_focal_px=CAMERA.focal_px, lens=lens)
        det = VisionPipeline(cfg).process(frame.image_bgr)
        assert det.status == "ok", (name, det.status)
        errors[name] = math.dist(det.ball_mm, pos)
        if lens is not None:
            assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 0.5
            # A plate point is drawn where it appears, through the lens.
            corner_mm = (-150, 150)  # the top-left corner, on the plate
            assert math.dist(det.mm_to_px(*corner_mm), frame.plate_corners_px[0]) < 0.5
    assert errors["after"] <= 1.0, errors
    assert errors["after"] < errors["before"] or errors["before"] < 1.0


def test_lens_file_round_trip_and_bad_files(tmp_path, calibration):
    path = lens_path(tmp_path, "USB Camera #2 (046d:0825)")
    assert path.parent.name == "lenses" and " " not in path.name
    calibration.lens.save(path)
    back = LensModel.load(path)
    assert np.allclose(back.camera_matrix, calibration.lens.camera_matrix)
    assert np.allclose(back.distortion, calibration.lens.distortion)
    cfg = VisionConfig(lens=back)
    assert VisionConfig.from_dict(cfg.to_dict()).lens.focal_px == pytest.approx(back.focal_px)
    for text in ("{", "[]", '{"camera_matrix": [[1,0,0],[0,1,0],[0,0,1]]}', "null"):
        path.write_text(text)
        with pytest.raises(ValueError):
            LensModel.load(path)
    with pytest.raises(ValueError, match="3 views"):
        calibrate_lens([], 9, 6, 25.0, (640, 480))


def test_points_round_trip_through_the_lens(calibration):
    lens = calibration.lens
    pts = np.array([[5.0, 7.0], [320.0, 240.0], [630.0, 470.0], [100.0, 400.0]])
    assert np.abs(lens.distort_px(lens.undistort_px(pts)) - pts).max() < 0.05
