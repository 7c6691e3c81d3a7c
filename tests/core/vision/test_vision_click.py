"""Click calibration: the HSV range learned from a click on the ball, then tracking with it."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest

from stewart_gui.core.vision import HsvRange, VisionConfig, VisionPipeline, hsv_range_from_click
from stewart_gui.core.vision.hsv import union
from stewart_gui.core.vision.synth import (
    GREEN_BGR,
    ORANGE_BGR,
    RED_BGR,
    WHITE_BGR,
    SynthBall,
    SynthScene,
    render,
)

COLOURS = {"red": RED_BGR, "orange": ORANGE_BGR, "green": GREEN_BGR, "white": WHITE_BGR}


def hsv_of(bgr) -> tuple[int, int, int]:
    return tuple(int(c) for c in cv2.cvtColor(np.uint8([[bgr]]), cv2.COLOR_BGR2HSV)[0, 0])


def test_red_really_straddles_hue_zero_in_noisy_frames():
    # The premise of the wrap-around test: a noisy red ball has hues on both sides of 0/180.
    frame = render(SynthScene(balls=[SynthBall(0, 0, color_bgr=RED_BGR)], noise_sigma=6))
    u, v = (round(c) for c in frame.balls_px[0])
    hues = cv2.cvtColor(frame.image_bgr, cv2.COLOR_BGR2HSV)[v - 8 : v + 9, u - 8 : u + 9, 0]
    assert (hues < 10).any() and (hues > 170).any()


@pytest.mark.parametrize("colour", list(COLOURS))
def test_click_then_track(colour):
    bgr = COLOURS[colour]
    calib = render(SynthScene(balls=[SynthBall(-40, 30, color_bgr=bgr)], noise_sigma=5, seed=1))
    x, y = calib.balls_px[0]
    learned = hsv_range_from_click(calib.image_bgr, x + 4, y - 3)
    if colour == "red":
        assert learned.wraps
    elif colour == "white":
        assert learned.ignores_hue and learned.s_max < 120
    else:
        assert not learned.wraps and not learned.ignores_hue
        h = hsv_of(bgr)[0]
        assert learned.h_min <= h <= learned.h_max
    pipeline = VisionPipeline(VisionConfig(ball=learned, camera_focal_px=900.0))
    for i, pos in enumerate([(-40, 30), (90, -70), (-120, -110), (60, 120)]):
        frame = render(SynthScene(balls=[SynthBall(*pos, color_bgr=bgr)], noise_sigma=5, seed=i))
        det = pipeline.process(frame.image_bgr)
        assert det.ball_mm is not None, (colour, pos)
        assert math.hypot(det.ball_mm[0] - pos[0], det.ball_mm[1] - pos[1]) <= 1.0
    empty = render(SynthScene(balls=[], noise_sigma=5, seed=9))
    assert VisionPipeline(VisionConfig(ball=learned)).process(empty.image_bgr).ball_px is None


@pytest.mark.parametrize("colour", ["red", "white"])
def test_range_learned_on_a_clean_frame_holds_in_hard_frames(colour):
    bgr = COLOURS[colour]
    calib = render(SynthScene(balls=[SynthBall(0, 0, color_bgr=bgr)], noise_sigma=4))
    learned = hsv_range_from_click(calib.image_bgr, *calib.balls_px[0])
    pipeline = VisionPipeline(VisionConfig(ball=learned, camera_focal_px=900.0))
    for i, pos in enumerate([(-120, -110), (120, 100)]):
        frame = render(
            SynthScene(
                balls=[SynthBall(*pos, color_bgr=bgr, vx_mm_s=500)],
                roll_deg=6,
                pitch_deg=-3,
                noise_sigma=8,
                light_gradient=0.25,
                exposure_s=0.02,
                seed=i,
            )
        )
        det = pipeline.process(frame.image_bgr)
        assert math.hypot(det.ball_mm[0] - pos[0], det.ball_mm[1] - pos[1]) <= 3.0
    empty = render(SynthScene(balls=[], roll_deg=6, noise_sigma=8, light_gradient=0.25))
    assert VisionPipeline(VisionConfig(ball=learned)).process(empty.image_bgr).ball_px is None


def test_learned_range_does_not_take_the_plate_or_table_near_the_ball_rim():
    frame = render(SynthScene(balls=[SynthBall(0, 0)], noise_sigma=3))
    (x, y), r = frame.balls_px[0], frame.balls_radius_px[0]
    # Click 3 px inside the rim: a fixed square there would sample the plate too.
    learned = hsv_range_from_click(frame.image_bgr, x + r - 3, y)
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame.image_bgr, (5, 5), 0), cv2.COLOR_BGR2HSV)
    mask = learned.mask(hsv) > 0
    yy, xx = np.mgrid[: mask.shape[0], : mask.shape[1]]
    disk = (xx - x) ** 2 + (yy - y) ** 2 <= r * r
    assert (mask & disk).sum() / disk.sum() > 0.9
    assert (mask & ~disk).sum() < 0.05 * disk.sum()


def test_second_click_adds_to_the_sample():
    # A ball in a strong lighting gradient: its left half darker than its right half.
    frame = render(SynthScene(balls=[SynthBall(0, 0, diameter_mm=60)], light_gradient=0.6))
    (x, y), r = frame.balls_px[0], frame.balls_radius_px[0]
    first = hsv_range_from_click(frame.image_bgr, x - r / 2, y)
    both = hsv_range_from_click(frame.image_bgr, x + r / 2, y, previous=first)
    assert both.v_min <= first.v_min and both.s_min <= first.s_min
    assert both != first
    # Everything the first range accepted on the ball, the combined one accepts too.
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame.image_bgr, (5, 5), 0), cv2.COLOR_BGR2HSV)
    assert not np.any((first.mask(hsv) > 0) & (both.mask(hsv) == 0))


def test_click_on_a_hand_typed_range_widens_it():
    typed = HsvRange(40, 100, 100, 50, 255, 255)  # yellow-green, typed by hand
    frame = render(SynthScene(balls=[SynthBall(0, 0)]))
    merged = hsv_range_from_click(frame.image_bgr, *frame.balls_px[0], previous=typed)
    h = hsv_of(ORANGE_BGR)[0]
    assert merged.h_min <= h and merged.h_max >= 50 and not merged.wraps


def test_wrapped_range_masks_both_ends_of_the_hue_circle():
    hsv = np.zeros((1, 180, 3), np.uint8)
    hsv[0, :, 0] = np.arange(180)
    hsv[0, :, 1:] = 200
    mask = HsvRange(172, 50, 50, 6, 255, 255).mask(hsv)[0] > 0
    assert set(np.flatnonzero(mask)) == set(range(172, 180)) | set(range(7))
    white = HsvRange(0, 0, 150, 179, 60, 255)
    assert white.ignores_hue and white.mask(hsv).max() == 0  # saturated: not white


def test_union_takes_the_short_way_round():
    u = union(HsvRange(170, 100, 100, 175, 255, 255), HsvRange(2, 80, 90, 8, 255, 255))
    assert (u.h_min, u.h_max) == (170, 8) and u.wraps
    assert (u.s_min, u.v_min) == (80, 90)


def test_hsv_range_is_plain_data():
    learned = hsv_range_from_click(render(SynthScene()).image_bgr, 320, 240)
    again = HsvRange.from_dict(json.loads(json.dumps(learned.to_dict())))
    assert again == learned
    assert HsvRange.from_six(learned.six()) == learned


@pytest.mark.parametrize(
    "six", [(0, 0, 0, 180, 255, 255), (0, 0, 0, 10, 256, 255), (0, 200, 0, 10, 100, 255)]
)
def test_out_of_range_numbers_are_value_errors(six):
    with pytest.raises(ValueError):
        HsvRange.from_six(six)


def test_click_on_the_dark_plate_is_a_value_error():
    frame = render(SynthScene(balls=[SynthBall(0, 0)]))
    with pytest.raises(ValueError, match="too dark"):
        hsv_range_from_click(frame.image_bgr, 200, 120)  # plate, away from the ball


def test_click_outside_the_frame_is_a_value_error():
    with pytest.raises(ValueError, match="outside"):
        hsv_range_from_click(np.zeros((48, 64, 3), np.uint8), 70, 10)
