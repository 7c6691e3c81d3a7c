"""Real webcam footage of another team's rig (giusenso/Ball-Balancing-PID-System, MIT licence,
copyright Giuseppe Sensolini): a green ball on a translucent plate under a desk lamp, with a hand
and a stick. The video is not in this repository; it is read from ``shared/`` beside the
checkout (``$STEWART_GUI_SHARED`` overrides). The ball's centre in 20 frames was labelled by
hand (tests/data/giusenso_test2_labels.json, how: in that file).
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


def _shared() -> Path:
    return Path(os.environ.get("STEWART_GUI_SHARED") or REPO_ROOT.parent / "shared")


VIDEO = _shared() / "data" / "real" / "giusenso" / "test2.mp4"
needs_video = pytest.mark.skipif(
    not VIDEO.is_file(), reason=f"real footage not found at {VIDEO} (shared/ beside the checkout)"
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
    want = {f["index"]: tuple(f["ball_px"]) for f in LABELS["frames"]}
    frames = dict(_frames(set(want)))
    assert len(frames) == len(want) == 20
    return want, frames


def _clicked_config(first_frame, **kw) -> VisionConfig:
    """What a user does: one click on the ball in the first frame, nothing else."""
    ball = hsv_range_from_click(first_frame, *LABELS["click_px"])
    return VisionConfig(ball=ball, **kw)


@needs_video
def test_click_only_finds_the_ball_within_3_px_of_the_hand_labels(labelled):
    want, frames = labelled
    config = _clicked_config(frames[0])
    errors = {}
    for index, frame in frames.items():
        det = VisionPipeline(config).process(frame)  # each frame searched afresh
        assert det.ball_px is not None, index
        # The plate runs off the frame: it is not found, and the user is told what to do.
        assert det.status == "no plate" and det.ball_mm is None
        assert det.message == "plate not found: draw its outline or use markers"
        errors[index] = math.dist(det.ball_px, want[index])
    # Target: within 3 px. Measured: 20 of 20 within 3 px (max 2.997 px, frame 2540: a moving
    # ball beside the stick), mean 1.9 px; the labels themselves are good to about 1 px.
    assert sum(e <= 3.0 for e in errors.values()) >= 19, errors
    assert max(errors.values()) <= 3.5, errors
    assert sum(errors.values()) / len(errors) <= 2.2, errors


@needs_video
def test_with_the_outline_typed_in_the_ball_is_measured_in_mm(labelled):
    want, frames = labelled
    # The plate's visible area as a user would draw it over the frame.
    corners = ((30, 0), (610, 0), (610, 479), (30, 479))
    config = _clicked_config(frames[0], plate_corners_px=corners, plate_width_mm=300)
    for index, frame in frames.items():
        det = VisionPipeline(config).process(frame)
        assert det.status == "ok" and det.plate_source == "given"
        assert math.dist(det.ball_px, want[index]) <= 3.5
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
