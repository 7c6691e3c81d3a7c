"""Synthetic scenes of the plates and balls real rigs have (rendered with known ground truth):
light, translucent and smoked plates, square and round, white balls, a lamp's hot spot, a stick
over the plate, tilt and noise. The ball's colour is learned from a click, as a user would."""

from __future__ import annotations

import math

import pytest

from stewart_gui.core.vision import VisionConfig, VisionPipeline, hsv_range_from_click
from stewart_gui.core.vision.synth import (
    GREEN_BGR,
    ORANGE_BGR,
    RED_BGR,
    WHITE_BGR,
    SynthBall,
    SynthCamera,
    SynthScene,
    render,
)

CAMERA = SynthCamera()
STYLES = {
    # a white plate on a wooden table
    "light": {"plate_bgr": (222, 224, 226), "table_bgr": (70, 95, 120)},
    # frosted plexiglass over an orange table: the table shows through
    "translucent": {"plate_bgr": (225, 235, 240), "plate_alpha": 0.8, "table_bgr": (20, 120, 240)},
    # smoked acrylic on a light desk
    "smoked": {"plate_bgr": (70, 65, 60), "plate_alpha": 0.85, "table_bgr": (200, 205, 210)},
    # the paper's black plate, but on a white table (the white ball's hardest case)
    "dark on white": {"plate_bgr": (32, 32, 34), "table_bgr": (228, 230, 231)},
}
BALLS = {"green": GREEN_BGR, "white": WHITE_BGR, "orange": ORANGE_BGR, "red": RED_BGR}
CASES = [
    ("light", "green"),
    ("light", "red"),
    ("translucent", "green"),
    ("translucent", "white"),
    ("smoked", "orange"),
    ("smoked", "white"),
    ("dark on white", "white"),
]
# Among them a white ball on a near-white frosted plate under a hot spot, where colour alone
# cannot separate them: the lamp bleaches the plate into the ball's range and the ball at the
# plate's edge merges with it (found inside the big blob by its outline in luma).
HARD_CASES = CASES
POSITIONS = [(0, 0), (60, -40), (-110, 100), (135, 0), (0, -136), (125, -125)]
ROUND_POSITIONS = [(0, 0), (60, -40), (-80, 75), (128, 0), (0, -130), (-90, -90)]
HARD = {"noise_sigma": 6, "light_gradient": 0.15, "glare": (470, 120, 45, 0.5)}


def _config(style, colour, shape) -> VisionConfig:
    clean = render(
        SynthScene(plate_shape=shape, balls=[SynthBall(20, 10, color_bgr=colour)], **style)
    )
    ball = hsv_range_from_click(clean.image_bgr, *clean.balls_px[0])
    return VisionConfig(ball=ball, plate_shape=shape, camera_focal_px=CAMERA.focal_px)


def _errors(style_name, ball_name, shape, extra):
    style, colour = STYLES[style_name], BALLS[ball_name]
    config = _config(style, colour, shape)
    positions = ROUND_POSITIONS if shape == "round" else POSITIONS
    errors = []
    for i, pos in enumerate(positions):
        scene = SynthScene(
            plate_shape=shape, balls=[SynthBall(*pos, color_bgr=colour)], seed=i, **style, **extra
        )
        det = VisionPipeline(config).process(render(scene).image_bgr)
        assert det.status == "ok", (pos, det.status)
        errors.append(math.dist(det.ball_mm, pos))
    empty = SynthScene(plate_shape=shape, balls=[], **style, **extra)
    det = VisionPipeline(config).process(render(empty).image_bgr)
    assert det.status == "no ball" and det.ball_px is None  # no false ball on an empty plate
    return errors


@pytest.mark.parametrize("shape", ["rectangle", "round"])
@pytest.mark.parametrize("style, ball", CASES)
def test_clean_scenes_within_1_5_mm(style, ball, shape):
    assert max(_errors(style, ball, shape, {})) <= 1.5


@pytest.mark.parametrize("style, ball", HARD_CASES)
def test_glare_tilt_and_noise_within_3_mm(style, ball):
    errors = _errors(style, ball, "rectangle", dict(roll_deg=5, pitch_deg=-4, **HARD))
    assert max(errors) <= 3.0, errors


@pytest.mark.parametrize("style, ball", HARD_CASES)
def test_round_plate_with_glare_noise_and_a_little_tilt_within_3_mm(style, ball):
    # An ellipse cannot tell which way a round plate tilts: about 0.9 mm of error per degree
    # of tilt; past 3 degrees use corner markers (test_markers) or click the outline.
    errors = _errors(style, ball, "round", dict(roll_deg=2.0, pitch_deg=-1.5, **HARD))
    assert max(errors) <= 3.0, errors


@pytest.mark.parametrize(
    "tilt_deg, extra, limit_mm",
    [
        (4.0, {}, 1.5),
        (8.0, {}, 1.5),
        (0.0, HARD, 3.0),
        (3.0, HARD, 3.0),
        (6.0, HARD, 3.0),
        (8.0, HARD, 3.0),
    ],
)
def test_round_plate_tilted_with_a_tilt_hint(tilt_deg, extra, limit_mm):
    # The loop knows the plate's pose; given it, the ellipse is read as the plate tilted that
    # way (and the ball's centre one radius above it along its normal). A servo's play: the
    # hint off by 0.5 degrees in roll and pitch (0.7 degrees) moves the ball by about
    # (r^2 / h + ball radius) * 0.7 degrees = (150^2 / 700 + 20) * 0.0123 = 0.64 mm.
    style, colour = STYLES["light"], BALLS["green"]
    config = _config(style, colour, "round")
    for azimuth in (0.0, 135.0, 250.0):
        roll = tilt_deg * math.cos(math.radians(azimuth))
        pitch = tilt_deg * math.sin(math.radians(azimuth))
        for i, pos in enumerate(ROUND_POSITIONS[:4]):
            scene = SynthScene(
                plate_shape="round",
                balls=[SynthBall(*pos, color_bgr=colour)],
                roll_deg=roll,
                pitch_deg=pitch,
                seed=i,
                **style,
                **extra,
            )
            image = render(scene).image_bgr
            sign = 1 if i % 2 else -1
            for hint in ((roll, pitch), (roll + 0.5 * sign, pitch - 0.5)):
                det = VisionPipeline(config).process(image, tilt_deg=hint)
                assert det.status == "ok", (azimuth, pos, hint)
                assert math.dist(det.ball_mm, pos) <= limit_mm, (azimuth, pos, hint, det.ball_mm)


@pytest.mark.parametrize("style", ["light", "translucent", "dark on white"])
def test_a_stick_over_the_plate_does_not_move_it(style):
    colour = WHITE_BGR if style == "dark on white" else GREEN_BGR
    config = _config(STYLES[style], colour, "rectangle")
    stick = (640, 300, 420, 200, 14)  # from the frame's right edge over the plate's side
    for pos in [(-60, 40), (40, -90)]:
        scene = SynthScene(
            balls=[SynthBall(*pos, color_bgr=colour)], occluder=stick, **STYLES[style]
        )
        frame = render(scene)
        det = VisionPipeline(config).process(frame.image_bgr)
        assert math.dist(det.ball_mm, pos) <= 1.5
        assert abs(det.plate_corners_px - frame.plate_corners_px).max() < 1.5


def test_white_ball_at_the_edge_of_a_dark_plate_on_a_white_table():
    # The table is as white as the ball: the ROI must not take a margin of it in with the ball.
    style = STYLES["dark on white"]
    config = _config(style, WHITE_BGR, "rectangle")
    for pos in [(138, 0), (-138, 60), (0, 138), (130, -130)]:
        frame = render(SynthScene(balls=[SynthBall(*pos, color_bgr=WHITE_BGR)], **style))
        det = VisionPipeline(config).process(frame.image_bgr)
        assert det.status == "ok", pos
        assert math.dist(det.ball_mm, pos) <= 1.5, (pos, det.ball_mm)


@pytest.mark.parametrize("rotation_deg, mirrored", [(90, False), (180, True), (270, True)])
def test_turned_camera_with_its_setting_gives_platform_mm(rotation_deg, mirrored):
    camera = SynthCamera(rotation_deg=rotation_deg, mirrored=mirrored)
    style = STYLES["light"]
    clean = render(SynthScene(camera=camera, balls=[SynthBall(0, 0, color_bgr=GREEN_BGR)], **style))
    ball = hsv_range_from_click(clean.image_bgr, *clean.balls_px[0])
    config = VisionConfig(
        ball=ball, plate_width_mm=300, plate_height_mm=240, camera_focal_px=camera.focal_px,
        camera_rotation_deg=rotation_deg, camera_mirrored=mirrored,
    )  # fmt: skip
    for pos in [(100, 40), (-60, -90)]:
        scene = SynthScene(
            camera=camera,
            plate_height_mm=240,
            balls=[SynthBall(*pos, color_bgr=GREEN_BGR)],
            **style,
        )
        det = VisionPipeline(config).process(render(scene).image_bgr)
        assert math.dist(det.ball_mm, pos) <= 1.0, (pos, det.ball_mm)
