"""Vision pipeline beside the bare OpenCV floor (cvtColor + inRange + moments, whole frame).

Frames are synthetic 640x480 renders (vision.synth) of a ball rolling on a tilted plate, with
sensor noise; OpenCV runs on one thread for both sides. The cold-frame row also reports the
detection errors against the renderer's ground truth over a grid of ball positions.
"""

from __future__ import annotations

import itertools
import statistics
import time

import cv2
import numpy as np

from stewart_gui.benchmarks import BenchRow, median_time_us


def _frames(n: int, lens_k1: float = 0.0) -> list[np.ndarray]:
    """A ball rolling on a tilted plate, seen through a lens with radial term ``lens_k1``."""
    from stewart_gui.core.vision.synth import SynthBall, SynthCamera, SynthScene, render

    frames = []
    for i in range(n):
        # There and back, so that cycling the list is a continuous motion.
        s = 1 - abs(2 * i / n - 1)
        ball = SynthBall(-110 + 220 * s, -60 + 120 * s * s)
        scene = SynthScene(
            balls=[ball],
            roll_deg=3,
            pitch_deg=-2,
            noise_sigma=4,
            seed=i,
            camera=SynthCamera(lens_k1=lens_k1),
        )
        frames.append(render(scene).image_bgr)
    return frames


def _accuracy(quick: bool) -> dict:
    """Errors of cold detections against the renderer's ground truth, over a grid of ball
    positions, in clean frames and in frames with noise, a lighting gradient and tilt."""
    from stewart_gui.core.vision import VisionConfig, VisionPipeline
    from stewart_gui.core.vision.synth import SynthBall, SynthCamera, SynthScene, render

    step = 65 if quick else 26
    config = VisionConfig(camera_focal_px=SynthCamera().focal_px)
    errors, corner_errors = [], []
    for x in range(-130, 131, step):
        for y in range(-130, 131, step):
            for hard in (False, True):
                scene = SynthScene(
                    balls=[SynthBall(x, y)],
                    roll_deg=6 if hard else 0,
                    pitch_deg=-3 if hard else 0,
                    noise_sigma=8 if hard else 0,
                    light_gradient=0.25 if hard else 0,
                )
                frame = render(scene)
                det = VisionPipeline(config).process(frame.image_bgr)
                errors.append(
                    np.inf
                    if det.ball_mm is None
                    else np.hypot(det.ball_mm[0] - x, det.ball_mm[1] - y)
                )
                corner_errors.append(
                    np.inf
                    if det.plate_corners_px is None
                    else np.abs(det.plate_corners_px - frame.plate_corners_px).max()
                )
    return {
        "accuracy_frames": len(errors),
        "max_error_mm": round(float(max(errors)), 2),
        "mean_error_mm": round(float(np.mean(errors)), 2),
        "max_corner_error_px": round(float(max(corner_errors)), 2),
    }


def _interleaved_us(funcs: dict, frames, repeat: int) -> dict[str, tuple[float, float]]:
    """Median and mean single-frame time of each function, taking turns on the same frames
    (so that other load on the machine hits every side alike)."""
    samples: dict[str, list[float]] = {name: [] for name in funcs}
    for frame in itertools.islice(itertools.cycle(frames), repeat):
        for name, func in funcs.items():
            start = time.perf_counter()
            func(frame)
            samples[name].append((time.perf_counter() - start) * 1e6)
    return {n: (statistics.median(v), statistics.fmean(v)) for n, v in samples.items()}


def _lens_cost(frames, ball, repeat: int) -> BenchRow:
    """What the lens correction adds to a tracking frame. Two pipelines take turns on the same
    scenes, swapping which goes first each frame (the second finds the scene in the cache): one
    corrects a barrel lens (k1 = -0.1) on frames seen through it, the other has an ideal lens
    (told the same focal length, so both correct the parallax) on the ideal frames. Each sees
    the plate and ball alike in corrected pixels, so both track with the same windows and the
    difference is the lens's work: the median of the per-frame differences (a plate
    re-detection every fifth frame included). Beside it the lens model's calls timed inside the
    pipeline (the ball's centre every frame; at each plate re-detection the outline's pixels the
    fit reads, then the drawn outline and corners): each kind's median times its calls per
    frame."""
    from stewart_gui.core.vision import VisionConfig, VisionPipeline
    from stewart_gui.core.vision.synth import SynthCamera

    k1 = -0.1
    lens = SynthCamera(lens_k1=k1).lens()
    seen = _frames(len(frames), lens_k1=k1)
    plain = VisionPipeline(VisionConfig(ball=ball, camera_focal_px=lens.focal_px))
    corrected = VisionPipeline(VisionConfig(ball=ball, lens=lens))
    plain.process(frames[-1])
    corrected.process(seen[-1])
    added = []
    turns = ((plain, frames), (corrected, seen))
    for n in range(repeat):
        spent_us = {}
        for pipeline, shown in turns if n % 2 else turns[::-1]:
            start = time.perf_counter()
            pipeline.process(shown[n % len(frames)])
            spent_us[pipeline] = (time.perf_counter() - start) * 1e6
        added.append(spent_us[corrected] - spent_us[plain])
    calls: dict[str, list[float]] = {"ball": [], "outline": [], "distort": []}

    def timed(method, kind):
        def call(*points):
            start = time.perf_counter()
            out = method(*points)
            calls[kind].append((time.perf_counter() - start) * 1e6)
            return out

        return call

    lens.undistort_point = timed(lens.undistort_point, "ball")  # type: ignore[method-assign]
    lens.undistort_px = timed(lens.undistort_px, "outline")  # type: ignore[method-assign]
    lens.distort_px = timed(lens.distort_px, "distort")  # type: ignore[method-assign]
    for frame in itertools.islice(itertools.cycle(seen), repeat):
        corrected.process(frame)
    per_kind = {k: statistics.median(v) * len(v) / repeat for k, v in calls.items() if v}
    return BenchRow(
        "vision",
        "lens correction (points only), added per tracking frame",
        statistics.median(added),
        target="<= 50 us per frame",
        extra={
            "added_mean_us": round(statistics.fmean(added), 1),
            "its_calls_us_per_frame": round(sum(per_kind.values()), 1),
            **{f"{k}_us_per_frame": round(v, 2) for k, v in per_kind.items()},
            "outline_calls_per_frame": round(len(calls["outline"]) / repeat, 3),
        },
    )


def run(quick: bool) -> list[BenchRow]:
    from stewart_gui.core.vision import HsvRange, VisionConfig, VisionPipeline

    threads = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        frames = _frames(40)
        repeat = 2 * len(frames) if quick else 15 * len(frames)  # whole cycles
        ball = HsvRange(5, 110, 100, 25, 255, 255)
        lo = np.array([ball.h_min, ball.s_min, ball.v_min], np.uint8)
        hi = np.array([ball.h_max, ball.s_max, ball.v_max], np.uint8)

        def floor(frame):
            mask = cv2.inRange(cv2.cvtColor(frame, cv2.COLOR_BGR2HSV), lo, hi)
            return cv2.moments(mask, True)

        cold_pipeline = VisionPipeline(VisionConfig(ball=ball, tracking=False))

        def cold(frame):
            cold_pipeline.reset()
            return cold_pipeline.process(frame)

        tracker = VisionPipeline(VisionConfig(ball=ball))
        tracker.process(frames[-1])  # the timed cycle then starts from a tracked ball
        stages_pipeline = VisionPipeline(VisionConfig(ball=ball))

        times = _interleaved_us(
            {"floor": floor, "cold": cold, "track": tracker.process}, frames, repeat
        )
        (floor_us, _), (cold_us, cold_mean), (track_us, track_mean) = (
            times["floor"],
            times["cold"],
            times["track"],
        )
        stages_us = median_time_us(
            lambda: stages_pipeline.process(frames[0], keep_stages=True), repeat=repeat // 10
        )
        lens_row = _lens_cost(frames, ball, repeat)
        # The timed loop ran whole cycles, so this pass continues the same motion.
        tracked = sum(tracker.process(f).tracked for f in frames) / len(frames)
    finally:
        cv2.setNumThreads(threads)
    ref = "bare floor: cvtColor HSV + inRange + moments, whole 640x480 frame"
    return [
        BenchRow("vision", "floor (bare OpenCV, whole frame)", floor_us, target="about 1.5 ms"),
        BenchRow(
            "vision",
            "cold frame (full search, plate + ball)",
            cold_us,
            floor_us,
            ref,
            target="within 2.5x of the floor (ratio >= 0.4)",
            extra={"mean_us": round(cold_mean, 1), **_accuracy(quick)},
        ),
        BenchRow(
            "vision",
            "tracking frame (window, plate every 5)",
            track_us,
            floor_us,
            ref,
            target="no slower than the floor (ratio >= 1)",
            extra={"mean_us": round(track_mean, 1), "frames_tracked": f"{tracked:.0%}"},
        ),
        lens_row,
        BenchRow(
            "vision",
            "frame with stage images (GUI)",
            stages_us,
            floor_us,
            ref,
            target="(display only)",
        ),
    ]
