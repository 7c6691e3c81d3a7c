"""The pipeline on synthetic frames whose ground truth is known (rendered by vision.synth)."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from stewart_gui.core.vision import STAGES, HsvRange, VisionConfig, VisionPipeline
from stewart_gui.core.vision.synth import (
    GREEN_BGR,
    WHITE_BGR,
    SynthBall,
    SynthCamera,
    SynthScene,
    render,
)

CAMERA = SynthCamera()
ORANGE = HsvRange(5, 110, 100, 25, 255, 255)


def config(**kw) -> VisionConfig:
    kw.setdefault("ball", ORANGE)
    kw.setdefault("camera_focal_px", CAMERA.focal_px)
    return VisionConfig(**kw)


def error_mm(det, truth) -> float:
    assert det.ball_mm is not None, det.status
    return math.hypot(det.ball_mm[0] - truth[0], det.ball_mm[1] - truth[1])


POSITIONS = [(0, 0), (50, -30), (-120, 110), (130, -130), (-90, -125), (110, 95)]


@pytest.mark.parametrize("x_mm, y_mm", POSITIONS)
@pytest.mark.parametrize("diameter_mm", [30.0, 40.0])
def test_clean_frames_within_1_mm(x_mm, y_mm, diameter_mm):
    frame = render(SynthScene(balls=[SynthBall(x_mm, y_mm, diameter_mm)]))
    det = VisionPipeline(config(ball_diameter_mm=diameter_mm)).process(frame.image_bgr)
    assert det.status == "ok"
    assert error_mm(det, (x_mm, y_mm)) <= 1.0
    assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 0.5
    assert det.confidence > 0.8


@pytest.mark.parametrize("x_mm, y_mm", [(0, 0), (100, -80)])
def test_far_camera_small_ball(x_mm, y_mm):
    # The ball is under 7 px in radius: searched at full resolution only.
    far = SynthCamera(height_mm=1600, focal_px=700)
    frame = render(SynthScene(camera=far, balls=[SynthBall(x_mm, y_mm, 30.0)]))
    assert frame.balls_radius_px[0] < 7
    det = VisionPipeline(config(ball_diameter_mm=30.0, camera_focal_px=700)).process(
        frame.image_bgr
    )
    assert error_mm(det, (x_mm, y_mm)) <= 1.5


HARD = [
    # roll, pitch, ball, velocity (mm/s)
    (6.0, 0.0, (60, 40), (500, 0)),
    (0.0, -6.0, (-110, -100), (0, 500)),
    (4.2, 4.2, (120, -120), (-354, 354)),
    (-6.0, 3.0, (-40, 125), (500, 0)),
]


@pytest.mark.parametrize("roll, pitch, pos, vel", HARD)
def test_noise_gradient_tilt_and_motion_blur_within_3_mm(roll, pitch, pos, vel):
    scene = SynthScene(
        roll_deg=roll,
        pitch_deg=pitch,
        noise_sigma=8,
        light_gradient=0.25,
        exposure_s=0.02,
        balls=[SynthBall(*pos, vx_mm_s=vel[0], vy_mm_s=vel[1])],
        seed=hash(pos) % 1000,
    )
    frame = render(scene)
    det = VisionPipeline(config()).process(frame.image_bgr)
    assert error_mm(det, pos) <= 3.0
    assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 1.5


def test_without_the_focal_length_the_error_is_the_parallax():
    # A ball's centre, r above the plate, seen from height h at distance d from the camera's
    # foot, maps to d * h / (h - r): an independent figure for the uncorrected error.
    r, h, d = 20.0, CAMERA.height_mm, 120.0
    frame = render(SynthScene(balls=[SynthBall(d, 0.0)]))
    det = VisionPipeline(config(camera_focal_px=None)).process(frame.image_bgr)
    assert det.ball_mm[0] == pytest.approx(d * h / (h - r), abs=0.5)
    assert det.ball_mm[1] == pytest.approx(0.0, abs=0.5)


@pytest.mark.parametrize("hard", [False, True])
def test_no_false_ball_without_a_ball(hard):
    scene = SynthScene(
        balls=[],
        roll_deg=6 if hard else 0,
        noise_sigma=10 if hard else 0,
        light_gradient=0.3 if hard else 0,
    )
    det = VisionPipeline(config()).process(render(scene).image_bgr)
    assert det.status == "no ball"
    assert det.ball_px is None and det.ball_mm is None and det.confidence == 0
    assert det.plate_corners_px is not None


@pytest.mark.parametrize("tracking", [False, True])
def test_without_a_plate_the_ball_is_still_found_in_pixels(tracking):
    scene = SynthScene(show_plate=False, balls=[SynthBall(20, -30)])
    frame = render(scene)
    pipeline = VisionPipeline(config(tracking=tracking))
    for _ in range(3):  # the cold search, then the tracking window
        det = pipeline.process(frame.image_bgr)
        assert det.status == "no plate" and not det.plate_found
        assert det.message == "plate not found: draw its outline or use markers"
        assert det.ball_mm is None and det.plate_corners_px is None
        assert math.dist(det.ball_px, frame.balls_px[0]) < 0.5
    assert det.ball_radius_px == pytest.approx(frame.balls_radius_px[0], abs=0.7)
    # The stages are still there to calibrate with: the mask shows the ball; with no plate
    # the ROI is the whole frame.
    det = VisionPipeline(config()).process(frame.image_bgr, keep_stages=True)
    assert set(det.stages) == set(STAGES)
    u, v = (round(c) for c in frame.balls_px[0])
    assert det.stages["mask"][v, u] == 255 and det.stages["roi"][v, u].max() > 0


def test_no_plate_and_no_ball():
    det = VisionPipeline(config()).process(render(SynthScene(show_plate=False, balls=[])).image_bgr)
    assert det.status == "no plate" and det.ball_px is None


@pytest.mark.parametrize("pos", [(140, 0), (0, -140), (-140, 60), (138, 138)])
@pytest.mark.parametrize("hard", [False, True])
def test_ball_at_the_plate_edge_does_not_bend_the_plate(pos, hard):
    # The ball's bright body notches the dark outline and its shaded rim bulges it.
    scene = SynthScene(
        balls=[SynthBall(*pos)],
        roll_deg=6 if hard else 0,
        yaw_deg=5 if hard else 0,
        noise_sigma=8 if hard else 0,
    )
    frame = render(scene)
    det = VisionPipeline(config()).process(frame.image_bgr)
    assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 0.8
    assert error_mm(det, pos) <= (3.0 if hard else 1.0)


@pytest.mark.parametrize("pos", [(130, 130), (-132, 128)])
def test_bright_ball_cutting_a_corner_does_not_move_it(pos):
    # A white ball stays brighter than the plate to its rim, so it cuts the dark corner off.
    white = HsvRange(0, 0, 130, 179, 50, 255)
    frame = render(
        SynthScene(balls=[SynthBall(*pos, color_bgr=WHITE_BGR)], roll_deg=-6, pitch_deg=4)
    )
    det = VisionPipeline(config(ball=white)).process(frame.image_bgr)
    assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 0.8
    # Where the ball's image overhangs the light table, its blend with the table still looks
    # white (with the dark plate it does not): the blob grows by about a pixel on that side.
    assert error_mm(det, pos) <= 1.5


def test_other_dark_regions_are_not_the_plate():
    frame = render(SynthScene(balls=[SynthBall(30, 40)], noise_sigma=4))
    img = frame.image_bgr.copy()
    # The floor around a small table: a dark ring about the plate's area, a few px from it.
    img[:, :120] = img[:, 520:] = img[:40, :] = img[440:, :] = (22, 22, 22)
    img[150:250, 20:100] = (150, 172, 190)  # and a light patch (a sheet of paper) on the floor
    det = VisionPipeline(config()).process(img)
    assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 0.5
    assert error_mm(det, (30, 40)) <= 1.0


def test_ball_off_the_plate_is_ignored():
    # The ball lies on the table beyond the plate's right edge (plate half-width 150 mm).
    scene = SynthScene(balls=[SynthBall(200, 0)])
    det = VisionPipeline(config()).process(render(scene).image_bgr)
    assert det.status == "no ball"


def test_second_object_of_another_colour_is_not_the_ball():
    scene = SynthScene(balls=[SynthBall(-60, 40), SynthBall(70, -50, color_bgr=GREEN_BGR)])
    pipeline = VisionPipeline(config())
    assert error_mm(pipeline.process(render(scene).image_bgr), (-60, 40)) <= 1.0
    only_green = SynthScene(balls=[SynthBall(70, -50, color_bgr=GREEN_BGR)])
    assert VisionPipeline(config()).process(render(only_green).image_bgr).ball_px is None


def test_half_visible_ball_at_the_frame_edge():
    # The plate runs off the frame's right side; its outline is given (clicked) by the user.
    full_scene = SynthScene(plate_offset_mm=(120, 0), balls=[SynthBall(40, 0)])
    cut_scene = SynthScene(plate_offset_mm=(120, 0), balls=[SynthBall(118, 10)])
    corners = render(full_scene).plate_corners_px
    assert corners[:, 0].max() > CAMERA.width_px  # really off the frame
    cut = render(cut_scene)
    u, _ = cut.balls_px[0]
    assert u + cut.balls_radius_px[0] > CAMERA.width_px > u  # the ball is cut, centre visible
    cfg = config(plate_corners_px=tuple(map(tuple, corners)))
    full_det = VisionPipeline(cfg).process(render(full_scene).image_bgr)
    cut_det = VisionPipeline(cfg).process(cut.image_bgr)
    assert error_mm(cut_det, (118, 10)) <= 3.0
    assert cut_det.confidence < full_det.confidence


@pytest.mark.parametrize("yaw", [-8.0, 8.0])
def test_corners_in_stable_order_when_the_plate_is_turned(yaw):
    frame = render(SynthScene(yaw_deg=yaw, balls=[SynthBall(-100, 100)]))
    det = VisionPipeline(config()).process(frame.image_bgr)
    # TL, TR, BR, BL: the corner nearest the image's top-left first, clockwise on screen.
    assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 0.5
    assert error_mm(det, (-100, 100)) <= 1.0


def test_round_plate():
    scene = SynthScene(plate_shape="round", balls=[SynthBall(-70, 90)])
    frame = render(scene)
    det = VisionPipeline(config(plate_shape="round")).process(frame.image_bgr)
    assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 0.7
    assert error_mm(det, (-70, 90)) <= 1.0
    # The outline given for drawing follows the rendered rim: dark inside, table outside.
    gray = frame.image_bgr.mean(axis=2)
    centre = np.array(det.plate_center_px)
    for p in det.plate_outline_px:
        toward = (centre - p) / np.linalg.norm(centre - p)
        xi, yi = np.round(p + 3 * toward).astype(int)
        xo, yo = np.round(p - 3 * toward).astype(int)
        assert gray[yi, xi] < 60 and gray[yo, xo] > 120


def test_new_settings_take_effect_at_once():
    frame = render(SynthScene(balls=[SynthBall(40, -20, color_bgr=GREEN_BGR)]))
    pipeline = VisionPipeline(config())
    assert pipeline.process(frame.image_bgr).ball_px is None  # orange range, green ball
    pipeline.set_config(config(ball=HsvRange(45, 100, 80, 75, 255, 255)))
    assert error_mm(pipeline.process(frame.image_bgr), (40, -20)) <= 1.0


def test_tilted_round_plate_with_a_clicked_outline():
    # An ellipse alone cannot tell which way a round plate tilts; four clicked rim marks can
    # (the corners of the square inscribed in the rim).
    frame = render(
        SynthScene(
            plate_shape="round", roll_deg=6, pitch_deg=-3, balls=[SynthBall(-80, 60)], noise_sigma=6
        )
    )
    cfg = config(plate_shape="round", plate_corners_px=tuple(map(tuple, frame.plate_corners_px)))
    assert error_mm(VisionPipeline(cfg).process(frame.image_bgr), (-80, 60)) <= 1.0


def test_manual_plate_outline_in_any_order():
    frame = render(SynthScene(roll_deg=5, balls=[SynthBall(80, 30)]))
    shuffled = frame.plate_corners_px[[2, 0, 3, 1]]
    det = VisionPipeline(config(plate_corners_px=tuple(map(tuple, shuffled)))).process(
        frame.image_bgr
    )
    assert np.allclose(det.plate_corners_px, frame.plate_corners_px)
    assert error_mm(det, (80, 30)) <= 1.0


def test_homography_maps_plate_points_to_where_they_appear():
    frame = render(SynthScene(roll_deg=6, pitch_deg=-4))
    det = VisionPipeline(config()).process(frame.image_bgr)
    assert det.plate_center_px == pytest.approx(frame.plate_center_px, abs=0.3)
    assert det.mm_to_px(150, 150) == pytest.approx(tuple(frame.plate_corners_px[1]), abs=0.5)


def rolling(n: int, start=(-100.0, -60.0), step=(12.0, 7.0), **kw):
    for i in range(n):
        pos = (start[0] + step[0] * i, start[1] + step[1] * i)
        yield pos, render(SynthScene(balls=[SynthBall(*pos)], noise_sigma=4, seed=i, **kw))


def test_tracking_window_gives_the_full_search_result():
    tracker = VisionPipeline(config())
    tracked = []
    for pos, frame in rolling(8):
        det = tracker.process(frame.image_bgr)
        cold = VisionPipeline(config(tracking=False)).process(frame.image_bgr)
        assert det.ball_mm == pytest.approx(cold.ball_mm, abs=0.3)
        assert error_mm(det, pos) <= 1.5
        tracked.append(det.tracked)
    assert not tracked[0] and all(tracked[1:])


def test_tracking_recovers_after_the_ball_is_lost():
    pipeline = VisionPipeline(config())
    pipeline.process(render(SynthScene(balls=[SynthBall(-100, 0)])).image_bgr)
    assert pipeline.process(render(SynthScene(balls=[])).image_bgr).ball_px is None
    # It reappears far from where it was last seen.
    det = pipeline.process(render(SynthScene(balls=[SynthBall(110, 100)])).image_bgr)
    assert error_mm(det, (110, 100)) <= 1.0 and not det.tracked


def test_tracking_follows_a_ball_that_jumps_out_of_the_window():
    pipeline = VisionPipeline(config())
    pipeline.process(render(SynthScene(balls=[SynthBall(-100, 0)])).image_bgr)
    det = pipeline.process(render(SynthScene(balls=[SynthBall(100, 0)])).image_bgr)
    assert error_mm(det, (100, 0)) <= 1.0


def test_moved_plate_is_re_detected_while_tracking():
    pipeline = VisionPipeline(config())
    pipeline.process(render(SynthScene(balls=[SynthBall(0, 0)])).image_bgr)
    pipeline.process(render(SynthScene(balls=[SynthBall(0, 0)])).image_bgr)
    moved = render(SynthScene(plate_offset_mm=(15, -10), balls=[SynthBall(20, 10)]))
    det = pipeline.process(moved.image_bgr)
    assert np.abs(det.plate_corners_px - moved.plate_corners_px).max() < 0.5
    assert error_mm(det, (20, 10)) <= 1.0


def test_smoothing_reduces_corner_jitter_on_a_still_plate():
    frames = [
        render(SynthScene(balls=[], yaw_deg=5, roll_deg=4, noise_sigma=20, seed=s)).image_bgr
        for s in range(10)
    ]
    raw = [VisionPipeline(config()).process(f).plate_corners_px for f in frames]
    smooth_pipeline = VisionPipeline(config(tracking=False))
    smooth = [smooth_pipeline.process(f).plate_corners_px for f in frames]
    assert np.std(np.array(smooth[3:]), axis=0).mean() < np.std(np.array(raw[3:]), axis=0).mean()


def test_stages_are_the_seeds_and_consistent():
    frame = render(SynthScene(balls=[SynthBall(30, 30)]))
    det = VisionPipeline(config()).process(frame.image_bgr, keep_stages=True)
    assert set(det.stages) == set(STAGES)
    h, w = frame.image_bgr.shape[:2]
    assert det.stages["raw"].shape == det.stages["contours"].shape == (h, w, 3)
    mask, gray = det.stages["mask"], det.stages["gray"]
    assert mask.ndim == 2 and gray.ndim == 2 and mask.shape == gray.shape
    # The ROI keeps masked pixels only: grey is non-zero only where the colour mask is.
    assert not np.any((gray > 0) & (mask == 0))
    assert {"blur", "hsv", "mask", "roi", "contours", "total"} <= set(det.timings_ms)


def test_detection_as_plain_data():
    frame = render(SynthScene(balls=[SynthBall(50, -30)]))
    det = VisionPipeline(config()).process(frame.image_bgr)
    d = json.loads(json.dumps(det.to_dict()))
    assert d["status"] == "ok" and len(d["plate_corners_px"]) == 4
    assert d["ball_mm"] == pytest.approx([50, -30], abs=1.0)
    empty = VisionPipeline(config()).process(render(SynthScene(show_plate=False)).image_bgr)
    assert empty.to_dict()["ball_mm"] is None and empty.to_dict()["plate_corners_px"] is None


def test_config_round_trips_through_json():
    cfg = VisionConfig(
        ball=HsvRange(170, 80, 60, 8, 255, 255),
        plate_shape="round",
        camera_focal_px=812.5,
        plate_corners_px=((1, 2), (300, 4), (310, 250), (3, 240)),
        ball_diameter_mm=38.0,
    )
    again = VisionConfig.from_dict(json.loads(json.dumps(cfg.to_dict())))
    assert again == cfg


@pytest.mark.parametrize(
    "bad",
    [
        {"plate_shape": "hexagon"},
        {"ball_diameter_mm": -4},
        {"blur_kernel_px": 4},
        {"plate_corners_px": [[0, 0], [1, 1]]},
        {"ball": {"h_min": 5}},
    ],
)
def test_bad_config_is_a_clear_value_error(bad):
    with pytest.raises(ValueError):
        VisionConfig.from_dict(bad)


def test_bad_frame_is_a_value_error():
    with pytest.raises(ValueError, match="BGR"):
        VisionPipeline().process(np.zeros((10, 10), np.uint8))
    with pytest.raises(ValueError, match="8-bit"):
        VisionPipeline().process(np.zeros((10, 10, 3), np.float32))


def _shifted(dx_mm: float):
    return render(SynthScene(plate_offset_mm=(dx_mm, 0.0), balls=[SynthBall(20, 10)]))


def test_routine_plate_redetection_waits_for_refresh_plate():
    """The live loop's way: the due re-detection runs in refresh_plate(), after the command."""
    every = VisionConfig().plate_redetect_every
    pipeline = VisionPipeline(config(plate_smoothing=0.0))
    still = _shifted(0.0)
    for _ in range(every + 1):  # found, then followed: the next frame's re-detection is due
        pipeline.process(still.image_bgr, plate_later=True)
    crept = _shifted(1.5)  # ~2 px: inside the edge probes' reach, so only the routine sees it
    step_px = np.abs(crept.plate_corners_px - still.plate_corners_px).max()
    assert 1.0 < step_px < 4.0
    det = pipeline.process(crept.image_bgr, plate_later=True)  # due now, left for later
    assert np.abs(det.plate_corners_px - still.plate_corners_px).max() < 0.5
    assert error_mm(det, (20 + 1.5, 10)) <= 1.0  # the ball, on the plate as last found
    pipeline.refresh_plate()
    det = pipeline.process(crept.image_bgr, plate_later=True)
    assert np.abs(det.plate_corners_px - crept.plate_corners_px).max() < 0.5
    assert error_mm(det, (20, 10)) <= 1.0


def test_a_redetection_left_for_later_and_never_run_runs_on_the_next_frame():
    every = VisionConfig().plate_redetect_every
    pipeline = VisionPipeline(config(plate_smoothing=0.0))
    for _ in range(every + 2):  # the last one's re-detection is left for later
        pipeline.process(_shifted(0.0).image_bgr, plate_later=True)
    crept = _shifted(1.5)
    # A caller that asks for later but never calls refresh_plate(): the next frame does it.
    det = pipeline.process(crept.image_bgr, plate_later=True)
    assert np.abs(det.plate_corners_px - crept.plate_corners_px).max() < 0.5


def test_a_moved_plate_is_followed_at_once_even_when_refreshes_wait():
    pipeline = VisionPipeline(config())
    for _ in range(2):
        pipeline.process(_shifted(0.0).image_bgr, plate_later=True)
    moved = render(SynthScene(plate_offset_mm=(15, -10), balls=[SynthBall(20, 10)]))
    det = pipeline.process(moved.image_bgr, plate_later=True)
    assert np.abs(det.plate_corners_px - moved.plate_corners_px).max() < 0.5
    assert error_mm(det, (20, 10)) <= 1.0
