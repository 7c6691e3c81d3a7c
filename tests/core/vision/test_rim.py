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
from stewart_gui.core.vision.rim import edge_circle, kasa, transition_circle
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


def _blurred_ball(ball_bgr, plate_bgr, centre, travel_px, radius_px=28.0, shape=(200, 240)):
    """A ball of radius_px moving travel_px along x during the exposure, centred at centre at
    mid-exposure: each pixel is the plate and the ball mixed by the fraction of the exposure
    the (anti-aliased) disc covered it, as a camera integrates a moving edge."""
    yy, xx = np.mgrid[: shape[0], : shape[1]].astype(np.float64)
    cover = np.zeros(shape)
    steps = np.linspace(-0.5, 0.5, 41) * travel_px
    for dx in steps:
        dist = np.hypot(xx - centre[0] - dx, yy - centre[1])
        cover += np.clip(radius_px - dist + 0.5, 0.0, 1.0)
    cover /= len(steps)
    ball, plate = np.asarray(ball_bgr, float), np.asarray(plate_bgr, float)
    image = plate + cover[..., None] * (ball - plate)
    return yuv420(np.clip(np.round(image), 0, 255).astype(np.uint8))


@pytest.mark.parametrize(
    "ball, plate",
    [
        ((40, 40, 200), (200, 120, 60)),
        ((30, 200, 230), (225, 225, 225)),
        (GREEN_BGR, (150, 175, 200)),
    ],
)
@pytest.mark.parametrize("travel_px", [0.0, 6.0, 12.0])
def test_a_blurred_ball_of_any_colour_is_read_at_mid_exposure(ball, plate, travel_px):
    # A linear blur mixes ball and plate linearly: the middle of each ray's transition is the
    # edge at mid-exposure for any colours, so the centre is the path's midpoint, from a start
    # circle a few px off, with a hand (dark, over a quarter of the rim) beside the ball.
    # Measured: at most 0.34 px over these 9 cases (0.36 px without the hand).
    centre = (120.3, 99.6)
    image = _blurred_ball(ball, plate, centre, travel_px)
    cv2.rectangle(image, (140, 110), (200, 199), (40, 45, 60), -1)
    fit = transition_circle(image, centre[0] + 3.0, centre[1] - 2.0, 30.0)
    assert fit is not None
    assert math.dist(fit[:2], centre) <= 0.5, fit


def test_no_transition_circle_on_a_flat_plate_or_near_the_frame_edge():
    flat = np.full((120, 120, 3), (150, 175, 200), np.uint8)
    assert transition_circle(flat, 60.0, 60.0, 20.0) is None
    assert transition_circle(flat, 10.0, 60.0, 20.0) is None
