"""The virtual camera draws the plate and ball where the optics say."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stewart_gui.core.geometry import rotation_matrix
from stewart_gui.core.sim import BALLS, CameraConfig, VirtualCamera

BALL = BALLS["ping-pong"]


def _ball_centroid_px(img):
    hsv = cv2.cvtColor(img, cv2.COLOR_BGR2HSV)
    mask = cv2.inRange(hsv, (5, 150, 150), (25, 255, 255))
    m = cv2.moments(mask, binaryImage=True)
    return m["m10"] / m["m00"], m["m01"] / m["m00"]


@pytest.mark.parametrize(("x", "y"), [(0, 0), (80, 0), (0, 80), (-100, -60)])
def test_ball_appears_at_its_position_image_right_is_plus_x_and_up_is_plus_y(x, y):
    cfg = CameraConfig(noise_sigma=0.0, gradient=0.0, distance_mm=1000.0)
    cam = VirtualCamera(cfg, 300.0)
    img = cam.render(rotation_matrix(0, 0, 0), (0, 0, 0), (x, y), BALL.radius_mm, BALL.colour_bgr)
    u, v = _ball_centroid_px(img)
    # Level plate: the ball's centre is one radius above the plate, at depth d - r.
    scale = cam.focal_px / (cfg.distance_mm - BALL.radius_mm)
    assert u == pytest.approx(cam.cx + x * scale, abs=0.2)
    assert v == pytest.approx(cam.cy - y * scale, abs=0.2)


def test_plate_is_dark_on_lighter_table_and_spans_the_configured_fraction():
    cfg = CameraConfig(noise_sigma=0.0, gradient=0.0)
    cam = VirtualCamera(cfg, 300.0)
    img = cam.render(
        rotation_matrix(0, 0, 0),
        (0, 0, 0),
        (0, 0),
        BALL.radius_mm,
        BALL.colour_bgr,
        ball_visible=False,
    )
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    dark = grey < 100
    rows = np.flatnonzero(dark.any(axis=1))
    assert rows[-1] - rows[0] + 1 == pytest.approx(cfg.plate_fill * cfg.height_px, abs=2)
    assert grey[0, 0] > 150 and grey[cfg.height_px // 2, cfg.width_px // 2] < 50


def test_positive_pitch_lowers_plus_x_edge_so_it_looks_shorter():
    cfg = CameraConfig(noise_sigma=0.0, gradient=0.0, distance_mm=600.0)
    cam = VirtualCamera(cfg, 300.0)
    img = cam.render(
        rotation_matrix(0, 6, 0), (0, 0, 0), (0, 0), 20, BALL.colour_bgr, ball_visible=False
    )
    dark = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) < 100
    cols = np.flatnonzero(dark.any(axis=0))
    left = dark[:, cols[0] + 2].sum()
    right = dark[:, cols[-1] - 2].sum()
    assert right < left


def test_noise_and_gradient_are_deterministic_per_seed():
    cfg = CameraConfig(noise_sigma=4.0, gradient=0.3)
    a = VirtualCamera(cfg, 300.0, seed=3)
    b = VirtualCamera(CameraConfig(noise_sigma=4.0, gradient=0.3), 300.0, seed=3)
    ra = [
        a.render(rotation_matrix(1, 2, 0), (0, 0, 0), (10, 5), 20, BALL.colour_bgr).copy()
        for _ in range(3)
    ]
    rb = [
        b.render(rotation_matrix(1, 2, 0), (0, 0, 0), (10, 5), 20, BALL.colour_bgr).copy()
        for _ in range(3)
    ]
    for x, y in zip(ra, rb):
        np.testing.assert_array_equal(x, y)
    grey = cv2.cvtColor(ra[0], cv2.COLOR_BGR2GRAY).astype(float)
    assert grey[:20, :20].mean() > grey[-20:, -20:].mean() + 20  # darker toward bottom right
    assert np.std(grey[:20, :20]) > 2.0  # noisy


def test_rotation_matrix_convention():
    # Positive pitch lowers the +x edge; positive roll raises the +y edge.
    assert (rotation_matrix(0, 5, 0) @ [1, 0, 0])[2] < 0
    assert (rotation_matrix(5, 0, 0) @ [0, 1, 0])[2] > 0
