"""The axis check: which way is the camera turned (and is it mirrored) relative to the platform?

A camera mounted turned or mirrored makes the loop push the ball away. The check tilts the plate
a little, +pitch and then +roll, and watches which way the ball rolls in the image. By the
project's convention (docs/architecture.md) +pitch rolls the ball toward the platform's +x and
+roll toward its -y, so the two motions seen in image axes (+x right, +y up) fix the rotation
(0, 90, 180 or 270 degrees) and whether the image is mirrored: the one of the eight that maps
them best onto +x and -y (see :func:`stewart_gui.core.vision.pipeline.orientation_matrix`).

:func:`run_axis_check` drives it through three small functions (tilt the plate, wait, see the
ball), so the simulator, a real rig and the tests run the same code. :func:`start_refusal` says
why the loop must not start while the setting disagrees with the check.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from stewart_gui.core.vision.pipeline import ROTATIONS_DEG, orientation_matrix

#: the ball must move at least this far (px) during each tilt for the check to count
MIN_MOTION_PX = 6.0


@dataclass(frozen=True)
class AxisCheckResult:
    """What the check saw and concluded.

    ``pitch_motion`` and ``roll_motion`` are the ball's displacements in image axes (px, +x
    right, +y up) during the +pitch and +roll tilts. ``ok`` is False when the motions do not
    tell (too small, not at right angles, or the ball was lost); ``reason`` then says why.
    """

    rotation_deg: int
    mirrored: bool
    pitch_motion: tuple[float, float]
    roll_motion: tuple[float, float]
    ok: bool
    reason: str = ""
    score: float = 0.0

    def agrees_with(self, rotation_deg: int, mirrored: bool) -> bool:
        return self.ok and self.rotation_deg == rotation_deg and self.mirrored == bool(mirrored)

    def describe(self) -> str:
        if not self.ok:
            return f"axis check failed: {self.reason}"
        mirror = ", mirrored" if self.mirrored else ""
        return f"camera turned {self.rotation_deg}°{mirror}"


def orientation_from_motions(pitch_motion, roll_motion) -> AxisCheckResult:
    """The rotation and mirror that map the ball's motion under +pitch onto the platform's +x
    and under +roll onto its -y (motions in image axes: +x right, +y up)."""
    a = np.asarray(pitch_motion, np.float64)
    b = np.asarray(roll_motion, np.float64)
    pm, rm = (float(a[0]), float(a[1])), (float(b[0]), float(b[1]))
    na, nb = float(np.hypot(*a)), float(np.hypot(*b))
    if not (math.isfinite(na) and math.isfinite(nb)):
        return AxisCheckResult(0, False, pm, rm, False, "the ball was lost during the check")
    if min(na, nb) < MIN_MOTION_PX:
        return AxisCheckResult(
            0, False, pm, rm, False, "the ball hardly moved: free it, or tilt more"
        )
    cos = float(a @ b / (na * nb))
    if abs(cos) > 0.5:
        return AxisCheckResult(
            0, False, pm, rm, False, "pitch and roll moved the ball the same way: check the servos"
        )
    best = None
    for rot, mirror in itertools.product(ROTATIONS_DEG, (False, True)):
        t = orientation_matrix(rot, mirror)
        score = float((t @ a)[0] / na - (t @ b)[1] / nb)
        if best is None or score > best[0]:
            best = (score, rot, mirror)
    assert best is not None
    score, rot, mirror = best
    ok = score > 1.4  # each motion within about 45° of where it should go
    reason = "" if ok else "the ball's motions fit no camera orientation"
    return AxisCheckResult(rot, mirror, pm, rm, ok, reason, score)


def run_axis_check(
    set_tilt: Callable[[float, float], None],
    wait: Callable[[float], None],
    ball_px: Callable[[], tuple[float, float] | None],
    *,
    tilt_deg: float = 3.0,
    roll_s: float = 0.5,
    settle_s: float = 0.3,
) -> AxisCheckResult:
    """Tilt +pitch, level, tilt +roll, level, watching the ball; return what that says.

    Parameters
    ----------
    set_tilt : command the plate's (roll_deg, pitch_deg).
    wait : let ``seconds`` pass (a real sleep on hardware, a clock step in the simulator).
    ball_px : the ball's centre in the newest frame (image pixels, y down), None if not seen.
    tilt_deg, roll_s, settle_s : how far and how long to tilt, and the pause when level.
    """

    def seen() -> np.ndarray:
        p = ball_px()
        return np.array([np.nan, np.nan]) if p is None else np.array(p, np.float64)

    def motion(roll: float, pitch: float) -> np.ndarray:
        set_tilt(0.0, 0.0)
        wait(settle_s)
        start = seen()
        set_tilt(roll, pitch)
        wait(roll_s)
        end = seen()
        set_tilt(0.0, 0.0)
        d = end - start
        return np.array([d[0], -d[1]])  # image axes: y up

    try:
        pitch_motion = motion(0.0, tilt_deg)
        roll_motion = motion(tilt_deg, 0.0)
    finally:
        set_tilt(0.0, 0.0)
    return orientation_from_motions(pitch_motion, roll_motion)


def start_refusal(result: AxisCheckResult | None, rotation_deg: int, mirrored: bool) -> str | None:
    """Why the loop must not start (None: it may). A check never run does not block; a check
    that disagrees with the camera setting does, until the setting is changed or the check
    is run again."""
    if result is None or not result.ok:
        return None
    if result.agrees_with(rotation_deg, mirrored):
        return None
    return (
        f"the axis check found the {result.describe()}, but the camera is set to "
        f"{rotation_deg}°{' mirrored' if mirrored else ''}: apply the check's result "
        "or run it again"
    )
