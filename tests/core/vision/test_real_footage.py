"""Real webcam footage of another team's rig (giusenso/Ball-Balancing-PID-System, MIT licence,
copyright Giuseppe Sensolini): a green ball on a translucent plate under a desk lamp, with a hand
and a stick, and seven stills of a green, a red and a yellow ball on a white plate. The footage
is not in this repository; it is read from ``shared/`` beside the checkout
(``$STEWART_GUI_SHARED`` overrides). The balls' centres were labelled by hand, never from a
detector's output: 20 frames, and 13 more by a second method (tests/data/giusenso_test2_labels.json),
the three motion-blurred ones of those read again, 12 more (fast, blurred balls) labelled after the
detector was last changed, 8 more (6 fast) held back as a check nothing was tuned on, and the three
balls of the stills (tests/data/giusenso_stills_labels.json); how: in those files.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import cv2
import pytest

from stewart_gui.core.vision import VisionConfig, VisionPipeline, hsv_range_from_click
from tests.support import REPO_ROOT

LABELS = json.loads((REPO_ROOT / "tests" / "data" / "giusenso_test2_labels.json").read_text())
STILLS = json.loads((REPO_ROOT / "tests" / "data" / "giusenso_stills_labels.json").read_text())
#: every labelled frame read again by one definition (the later sets'), in three groups: the
#: older 33, the fresh 12 (labelled after the detector was last changed) and the held-back 8
UNIFORM = LABELS["uniform_reading"]["frames"]
WANT, FRESH, HELD = (
    {f["index"]: tuple(f["ball_px"]) for f in UNIFORM if f["group"] == group}
    for group in ("older", "fresh", "held_back")
)
#: fresh frames outside the 3 px target, what they are held to
KNOWN_MISS_PX: dict[int, float] = {}


def _shared() -> Path:
    return Path(os.environ.get("STEWART_GUI_SHARED") or REPO_ROOT.parent / "shared")


FOLDER = _shared() / "data" / "real" / "giusenso"
VIDEO = FOLDER / "test2.mp4"
needs_video = pytest.mark.skipif(
    not VIDEO.is_file(), reason=f"real footage not found at {VIDEO} (shared/ beside the checkout)"
)
needs_stills = pytest.mark.skipif(
    not (FOLDER / next(iter(STILLS["stills"]))).is_file(),
    reason=f"real stills not found in {FOLDER} (shared/ beside the checkout)",
)


def _frames(indices=None):
    cap = cv2.VideoCapture(str(VIDEO))
    try:
        i = 0
        while True:
            ok, frame = cap.read()
            if not ok:
                return
            if indices is None or i in indices:
                yield i, frame
            i += 1
    finally:
        cap.release()


@pytest.fixture(scope="module")
def labelled():
    frames = dict(_frames(set(WANT) | set(FRESH) | set(HELD)))
    assert len(WANT) == 33 and len(FRESH) == 12 and len(HELD) == 8 and len(frames) == 53
    return WANT, frames


def _clicked_config(first_frame, **kw) -> VisionConfig:
    """What a user does: one click on the ball in the first frame, nothing else."""
    ball = hsv_range_from_click(first_frame, *LABELS["click_px"])
    return VisionConfig(ball=ball, **kw)


def _click_only_errors_px(frames, labels) -> dict[int, float]:
    """Each labelled frame searched afresh with a click only: how far the ball found is from
    its label. The plate runs off the frame: it is not found, and the user is told so."""
    config = _clicked_config(frames[0])
    errors = {}
    for index, want in labels.items():
        det = VisionPipeline(config).process(frames[index])
        assert det.ball_px is not None, index
        assert det.status == "no plate" and det.ball_mm is None
        assert det.message == "plate not found: draw its outline or use markers"
        errors[index] = math.dist(det.ball_px, want)
    return errors


@needs_video
def test_click_only_finds_the_ball_within_3_px_of_the_hand_labels(labelled):
    want, frames = labelled
    errors = _click_only_errors_px(frames, want)
    # Target: within 3 px of every label. Measured (33 frames, the three blurred ones read
    # again): max 2.67 px (3048), mean 1.20 px, 28 within 2 px. With their first labels 762,
    # 2032 and 3175 were 3.08-3.14 px off; read again (grey and colour edges) 1.04-2.13 px:
    # 762's first label lay outside every reading. Before the luma outline: mean 1.81 px, max
    # 3.64 px, 3429 and 3683 over 3 px (the colour mask reads the ball high).
    for index, error in errors.items():
        assert error <= 3.0, (index, errors)
    assert sum(errors.values()) / len(errors) <= 1.3, errors


@needs_video
def test_click_only_on_frames_labelled_after_the_last_change(labelled):
    _, frames = labelled
    errors = _click_only_errors_px(frames, FRESH)
    # Not met: measured (12 frames, 9 of them fast) max 4.12 px, mean 2.56 px, 7 within 3 px
    # (2408 read again: its first label lay outside both the grey and the colour readings). The
    # misses are balls moving 28-35 px per camera frame, smeared over 20-40 px, off in +x (the
    # slow 3700 up; both towards the lamp) whichever way they move (2454, 2618 sideways, 2408
    # up-left): the looser colour range is a hue test, and where the bright lit side smears over
    # the plate the mixture keeps the ball's hue down to about a quarter coverage, so the rim
    # circle (and the luma outline started from it) grows on the lit side. A streak (capsule)
    # model's centre is symmetric along the motion, so it does not remove a lamp-side offset;
    # not built.
    # Why no change has met this set and the older 33 together: their labels read a soft lit
    # edge differently. The later definition read automatically (the mean of the grey and G - R
    # transition middles on the row and column through the centre) lands within 0.67 px of the
    # held-back labels and 1.97 px of these, but 3.0-4.3 px from the older 889, 1651, 2032 and
    # 3302 (2540: the stick beside it spoils the automatic grey reading): the older labels put
    # the lit (right) edge 4.8-6.2 px further out (889, 1651, 2032), where the grey level is
    # within about 10% of the plate's (11 of the 14 second-set frames; 1 of the 20 later ones,
    # whose median is 37%). A detector reading the later way loses older frames; one in between
    # has no margin on either.
    # Tried, none kept (each left misses here or put older frames over 3 px): linear cues at
    # each ray's transition middle (these max 1.8 px, older max 4.2 px), also with the lit
    # sector left out of the fit, at 20-40% coverage, or only on wide ramps; full-ramp middles
    # in luma; the luma outline re-centred 2-3 times; a sharp outer edge preferred per ray; a
    # 50/50 blend of today's centre and the linear-cue one (older max 3.18 px, these 2.79 px);
    # speed gates (the video repeats frames; the older 3302 and 2794 move as fast as these);
    # blur-width gates (the older 2794 and 3302 are as blurred as these); unmixing rim pixels
    # into plate, ball and white (fresh 11/12 at best, 2032 and 3048 then over 3 px); the
    # centroid of that ball share (2.7 px towards the lamp, sharp or not).
    for index, error in errors.items():
        assert error <= KNOWN_MISS_PX.get(index, 3.0), (index, errors)


@needs_video
def test_click_only_on_the_held_back_frames(labelled):
    _, frames = labelled
    errors = _click_only_errors_px(frames, HELD)
    # Target: within 3 px. Measured (8 frames, 6 fast) max 3.00 px (2720, strong blur), mean
    # 1.67 px: met with no margin on the fast frames.
    for index, error in errors.items():
        assert error <= 3.0, (index, errors)


@needs_stills
def test_click_only_finds_each_ball_of_the_stills_within_3_px():
    errors = {}
    refused = []
    for name, balls in STILLS["stills"].items():
        image = cv2.imread(str(FOLDER / name))
        for colour, label in balls.items():
            try:
                ball = hsv_range_from_click(image, *STILLS["click_px"][colour])
            except ValueError as exc:  # a ball too dark to be told from the plate by colour
                assert "too dark" in str(exc)
                refused.append((name, colour))
                continue
            det = VisionPipeline(VisionConfig(ball=ball)).process(image)
            assert det.ball_px is not None, (name, colour)
            errors[name, colour] = math.dist(det.ball_px, label["ball_px"])
    # The darkest still's green ball is nearly black: the click is refused, with the reason.
    assert refused == [("2018-12-19-220312.jpg", "green")]
    # Target: within 3 px. Measured: max 2.16 px, mean 1.24 px over 20 balls (before the luma
    # outline: max 7.23 px, mean 2.24 px; the bright caustic under the red ball and the yellow
    # ball's pale underside left the colour range).
    assert max(errors.values()) <= 2.5, errors
    assert sum(errors.values()) / len(errors) <= 1.5, errors


@needs_video
def test_with_the_outline_typed_in_the_ball_is_measured_in_mm(labelled):
    want, frames = labelled
    # The plate's visible area as a user would draw it over the frame.
    corners = ((30, 0), (610, 0), (610, 479), (30, 479))
    config = _clicked_config(frames[0], plate_corners_px=corners, plate_width_mm=300)
    for index in want:
        det = VisionPipeline(config).process(frames[index])
        assert det.status == "ok" and det.plate_source == "given"
        assert math.dist(det.ball_px, want[index]) <= 3.0, index
        # And the mm come from that outline: its centre is the plate's origin.
        x_mm, y_mm = det.ball_mm
        u, v = det.ball_px
        assert (x_mm > 0) == (u > 320) and (y_mm > 0) == (v < 239.5)


@needs_video
@pytest.mark.slow
def test_ball_found_in_98_percent_of_the_whole_video_with_a_click_only():
    pipeline = None
    found = total = 0
    for _index, frame in _frames():
        if pipeline is None:
            pipeline = VisionPipeline(_clicked_config(frame))
        det = pipeline.process(frame)
        total += 1
        found += det.ball_px is not None
        assert det.status != "ok" or det.ball_mm is not None
    # The ball is in view in every frame of this recording (checked by eye on the labelled
    # frames and the contact sheets), so every frame counts.
    assert total == 5084
    assert found / total >= 0.98, found / total
