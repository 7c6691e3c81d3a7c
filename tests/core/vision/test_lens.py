"""Lens calibration on rendered checkerboard views through a barrel lens (k1 = -0.3)."""

from __future__ import annotations

import math

import cv2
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


def _opencv_undistort(lens: LensModel, pts: np.ndarray) -> np.ndarray:
    """OpenCV's own answer, called here directly (many iterations: exact to 1e-6 px)."""
    k, d = lens.camera_matrix, lens.distortion
    src = np.ascontiguousarray(pts, np.float64).reshape(-1, 1, 2)
    if lens.model == "fisheye":
        crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
        return cv2.fisheye.undistortPoints(src, k, d, P=k, criteria=crit).reshape(-1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    if hasattr(cv2, "undistortPointsIter"):
        return cv2.undistortPointsIter(src, k, d, None, k, crit).reshape(-1, 2)
    return cv2.undistortPoints(src, k, d, None, None, k, crit).reshape(-1, 2)


def _opencv_distort(lens: LensModel, pts: np.ndarray) -> np.ndarray:
    k, d = lens.camera_matrix, lens.distortion
    norm = np.column_stack([pts, np.ones(len(pts))]) @ np.linalg.inv(k).T
    if lens.model == "fisheye":
        out = [cv2.fisheye.distortPoints(p[:2].reshape(1, 1, 2).copy(), k, d) for p in norm]
        return np.array(out).reshape(-1, 2)
    out, _ = cv2.projectPoints(norm.reshape(-1, 1, 3), np.zeros(3), np.zeros(3), k, d)
    return out.reshape(-1, 2)


_K = np.array([[500.0, 0, 319.5], [0, 500.0, 239.5], [0, 0, 1]])
#: Lenses a webcam can have (each maps the whole frame one to one: no fold inside it).
LENSES = {
    "barrel k1=-0.3": CAMERA.lens(),
    "wide webcam": LensModel(
        [[450, 0, 322], [0, 450, 236], [0, 0, 1]], [-0.35, 0.12, 0.001, -0.001, -0.015], (640, 480)
    ),
    "five terms": LensModel(_K, [-0.35, 0.15, 0.001, -0.002, -0.03], (640, 480)),
    "pincushion": LensModel(_K, [0.2, 0, 0, 0, 0], (640, 480)),
    "fisheye": LensModel(
        [[300, 0, 319.5], [0, 300, 239.5], [0, 0, 1]],
        [0.05, -0.02, 0.01, -0.005],
        (640, 480),
        "fisheye",
    ),
    "1080p": LensModel(
        [[900, 0, 960], [0, 900, 540], [0, 0, 1]], [-0.3, 0.1, 0, 0, 0], (1920, 1080)
    ),
}


@pytest.mark.parametrize("name", LENSES)
def test_the_lens_tables_read_what_opencv_computes(name):
    # The model reads points from tables (a few µs a frame, where each OpenCV call between
    # frames costs 20-60 µs): within 0.05 px of OpenCV's own answer (0.04 mm on the plate), for
    # arrays and single points, anywhere in the frame.
    lens = LENSES[name]
    w, h = lens.image_size
    pts = np.random.default_rng(1).uniform([0, 0], [w, h], (3000, 2))
    ideal = _opencv_undistort(lens, pts)
    assert np.abs(lens.undistort_px(pts) - ideal).max() <= 0.05
    one = np.array([lens.undistort_point(x, y) for x, y in pts[:300]])
    assert np.abs(one - ideal[:300]).max() <= 0.05
    assert np.abs(lens.distort_px(ideal) - pts).max() <= 0.05
    assert np.abs(lens.distort_px(ideal[:4]) - pts[:4]).max() <= 0.05
    # Beyond the tables (outside the frame): OpenCV's answer itself.
    out = np.array([[-40.0, -30.0], [w + 25.0, h / 2]])
    assert np.abs(lens.undistort_px(out) - _opencv_undistort(lens, out)).max() < 1e-4
    assert np.abs(lens.undistort_point(*out[0]) - _opencv_undistort(lens, out[:1])).max() < 1e-4
    far = _opencv_undistort(lens, out) * 3 - np.array([w, h])
    assert np.abs(lens.distort_px(far) - _opencv_distort(lens, far)).max() < 1e-4


def test_the_tables_cover_the_middle_of_a_wide_webcam():
    # The reads that tracking makes: where the plate is, the table's (not OpenCV's) answer.
    lens = LENSES["wide webcam"]
    lens.undistort_point(320.0, 240.0)
    table = lens._undistort_table
    x, y = np.meshgrid(np.arange(table.cols) * 4 + 2, np.arange(table.rows) * 4 + 2)
    middle = (np.abs(x.ravel() - 320) < 200) & (np.abs(y.ravel() - 240) < 200)
    assert table.good[middle].mean() >= 0.99


def test_a_huge_frame_is_still_corrected_right():
    # 8000 x 6000: the tables' budget makes the grid coarse; cells it cannot follow are
    # computed by OpenCV, so every answer is still right.
    k = [[3000, 0, 4000], [0, 3000, 3000], [0, 0, 1]]
    lens = LensModel(k, [-0.25, 0.08, 0, 0, 0], (8000, 6000))
    pts = np.random.default_rng(2).uniform([0, 0], [8000, 6000], (400, 2))
    ideal = _opencv_undistort(lens, pts)
    assert np.abs(lens.undistort_px(pts) - ideal).max() <= 0.05
    assert np.abs(lens.undistort_point(*pts[0]) - ideal[0]).max() <= 0.05
    assert np.abs(lens.distort_px(ideal) - _opencv_distort(lens, ideal)).max() <= 0.05
    assert np.abs(lens.distort_px(ideal[:3]) - _opencv_distort(lens, ideal[:3])).max() <= 0.05


def test_a_fisheye_distorts_many_points_as_it_does_one():
    # OpenCV read a strided view of the points as if packed: the outline came out scrambled.
    lens = LENSES["fisheye"]
    pts = np.random.default_rng(3).uniform([50, 50], [590, 430], (40, 2))
    assert np.abs(lens.distort_px(pts) - _opencv_distort(lens, pts)).max() <= 0.02
    assert np.abs(lens.distort_px(lens.undistort_px(pts)) - pts).max() <= 0.04
