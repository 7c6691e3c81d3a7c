"""The ball's outline in full-resolution luma (core.vision.rim), on rendered frames whose ball
centre is known: as the camera stores them (colour at half resolution, 4:2:0) and with a lamp
shading one side of the ball, the two things that move a colour mask's edge on real footage."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from stewart_gui.core.vision import VisionConfig, VisionPipeline, hsv_range_from_click
from stewart_gui.core.vision.hsv import HsvRange
from stewart_gui.core.vision.rim import edge_circle, kasa
from stewart_gui.core.vision.synth import GREEN_BGR, RED_BGR, SynthBall, SynthScene, render

PLATES = {
    "light": {"plate_bgr": (222, 224, 226), "table_bgr": (70, 95, 120)},
    "translucent": {"plate_bgr": (150, 175, 200), "plate_alpha": 0.9, "table_bgr": (20, 120, 240)},
}
POSITIONS = [(20, 10), (60, -40), (-110, 100), (100, 20), (-30, -120), (37.3, 81.9)]


def yuv420(image_bgr: np.ndarray) -> np.ndarray:
    """The frame as a webcam's video or JPEG stores it: colour at half resolution."""
    i420 = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2YUV_I420)
    return np.asarray(cv2.cvtColor(i420, cv2.COLOR_YUV2BGR_I420))


@pytest.mark.parametrize("plate", sorted(PLATES))
@pytest.mark.parametrize("colour", [GREEN_BGR, RED_BGR])
@pytest.mark.parametrize("lamp", [None, (0.5, -0.6, 0.6), (-0.7, -0.2, 0.5), (0.0, 0.8, 0.6)])
def test_centre_within_a_quarter_pixel_with_half_resolution_colour_and_a_lamp(plate, colour, lamp):
    # Measured: at most 0.07 px over these 16 cases. The colour circle alone (before the
    # luma outline) was 0.33-1.47 px off (0.3-0.6 px from the 4:2:0 colour alone).
    errors = []
    config = None
    for i, pos in enumerate(POSITIONS):
        scene = SynthScene(
            balls=[SynthBall(*pos, color_bgr=colour)], noise_sigma=3, seed=i, lamp_dir=lamp,
            **PLATES[plate],
        )  # fmt: skip
        frame = render(scene)
        image = yuv420(frame.image_bgr)
        if config is None:
            config = VisionConfig(ball=hsv_range_from_click(image, *frame.balls_px[0]))
        det = VisionPipeline(config).process(image)
        assert det.ball_px is not None, pos
        errors.append(math.dist(det.ball_px, frame.balls_px[0]))
    assert max(errors) <= 0.25, errors


def test_kasa_recovers_a_circle_from_an_arc():
    t = np.linspace(0.3, 2.2, 40)
    pts = np.column_stack([101.5 + 20 * np.cos(t), 55.25 + 20 * np.sin(t)])
    cx, cy, r = kasa(pts)
    assert (cx, cy, r) == pytest.approx((101.5, 55.25, 20.0), abs=1e-9)


def test_no_outline_without_a_ball_or_on_one_side_only():
    green = HsvRange(40, 80, 40, 80, 255, 255)
    flat = np.full((120, 120, 3), (150, 175, 200), np.uint8)
    assert edge_circle(flat, 60.0, 60.0, 20.0, green) is None
    # Half a ball (the rest off the frame's edge, replicated there): points on one side only.
    half = flat.copy()
    cv2.circle(half, (0, 60), 20, GREEN_BGR, -1)
    assert edge_circle(half, 0.0, 60.0, 20.0, green) is None
