"""The synthetic renderer itself obeys the pinhole model and the project's sign conventions."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core.vision.synth import SynthBall, SynthCamera, SynthScene, render


def test_flat_plate_corners_follow_the_pinhole_model():
    cam = SynthCamera()
    frame = render(SynthScene(balls=[]))
    half = cam.focal_px * 150.0 / cam.height_mm
    cx, cy = cam.width_px / 2 - 0.5, cam.height_px / 2 - 0.5
    expected = [
        [cx - half, cy - half],
        [cx + half, cy - half],
        [cx + half, cy + half],
        [cx - half, cy + half],
    ]
    assert np.allclose(frame.plate_corners_px, expected)
    # The plate really is drawn there: dark just inside each corner, table just outside.
    img = frame.image_bgr.mean(axis=2)
    assert img[int(cy - half + 3), int(cx - half + 3)] < 60
    assert img[int(cy - half - 3), int(cx - half - 3)] > 120


def edge_lengths(corners):
    tl, tr, br, bl = corners
    return {
        "top": np.linalg.norm(tr - tl),
        "right": np.linalg.norm(br - tr),
        "bottom": np.linalg.norm(bl - br),
        "left": np.linalg.norm(tl - bl),
    }


def test_tilt_signs_match_the_architecture():
    # Positive pitch lowers the +x edge: farther from the camera, it looks shorter.
    pitched = edge_lengths(render(SynthScene(pitch_deg=6, balls=[])).plate_corners_px)
    assert pitched["right"] < pitched["left"]
    # Positive roll raises the +y edge (the image's top): nearer, it looks longer.
    rolled = edge_lengths(render(SynthScene(roll_deg=6, balls=[])).plate_corners_px)
    assert rolled["top"] > rolled["bottom"]


def test_ball_radius_and_noise_level():
    cam = SynthCamera()
    frame = render(SynthScene(balls=[SynthBall(0, 0, 40.0)], noise_sigma=8))
    assert frame.balls_radius_px[0] == pytest.approx(cam.focal_px * 20 / (cam.height_mm - 20))
    patch = frame.image_bgr[60:120, 150:210].astype(float)  # plain plate, no ball
    assert patch.std(axis=(0, 1)) == pytest.approx([8, 8, 8], abs=0.6)
