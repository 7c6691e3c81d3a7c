"""Ball colour as an HSV range, and learning it from a click on the ball.

OpenCV's 8-bit HSV: hue 0-179 (degrees / 2), saturation and value 0-255. An :class:`HsvRange`
is six numbers. When ``h_min > h_max`` the hue range wraps through 0 (a red or orange ball
straddles hue 0 / 180, so the mask is the union of two ranges); ``h_min == 0, h_max == 179``
means hue is ignored (a white ball: only saturation and value bound it).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import cv2
import numpy as np

HUE_MAX = 179
#: below this median saturation a ball counts as white/grey: hue is meaningless, ignore it
WHITE_SATURATION = 60

#: a ball darker than this (median value) cannot be told from the black plate
MIN_BALL_VALUE = 60

_MARGIN_H = 6
_MARGIN_S = 45
_MARGIN_V = 70
_FLOOD_TOLERANCE = 45
_FLOOD_WINDOW_PX = 90


@dataclass(frozen=True)
class HsvRange:
    """Inclusive HSV bounds of the ball's colour (OpenCV 8-bit HSV): plain data, six numbers."""

    h_min: int = 5
    s_min: int = 110
    v_min: int = 110
    h_max: int = 25
    s_max: int = 255
    v_max: int = 255

    def __post_init__(self) -> None:
        for name in ("h_min", "h_max"):
            if not 0 <= getattr(self, name) <= HUE_MAX:
                value = getattr(self, name)
                raise ValueError(f"HSV {name} must be within 0-{HUE_MAX}, got {value}")
        for name in ("s_min", "s_max", "v_min", "v_max"):
            if not 0 <= getattr(self, name) <= 255:
                raise ValueError(f"HSV {name} must be within 0-255, got {getattr(self, name)}")
        if self.s_min > self.s_max or self.v_min > self.v_max:
            raise ValueError("HSV range: s_min/v_min must not exceed s_max/v_max")

    @property
    def wraps(self) -> bool:
        """True when the hue range passes through 0 (two ranges: h_min..179 and 0..h_max)."""
        return self.h_min > self.h_max

    @property
    def ignores_hue(self) -> bool:
        """True for a white/grey ball: every hue is accepted."""
        return self.h_min == 0 and self.h_max == HUE_MAX

    def six(self) -> tuple[int, int, int, int, int, int]:
        """(h_min, s_min, v_min, h_max, s_max, v_max)."""
        return (self.h_min, self.s_min, self.v_min, self.h_max, self.s_max, self.v_max)

    @classmethod
    def from_six(cls, values: Sequence[int]) -> HsvRange:
        """Build from six numbers h_min, s_min, v_min, h_max, s_max, v_max (a hand-typed range)."""
        if len(values) != 6:
            raise ValueError(f"an HSV range is six numbers h1,s1,v1,h2,s2,v2; got {len(values)}")
        h1, s1, v1, h2, s2, v2 = (int(v) for v in values)
        return cls(h1, s1, v1, h2, s2, v2)

    def to_dict(self) -> dict:
        return dict(zip(("h_min", "s_min", "v_min", "h_max", "s_max", "v_max"), self.six()))

    @classmethod
    def from_dict(cls, data: dict) -> HsvRange:
        try:
            six = [int(data[k]) for k in ("h_min", "s_min", "v_min", "h_max", "s_max", "v_max")]
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"bad HSV range {data!r}: missing or bad {exc}") from None
        return cls.from_six(six)

    @cached_property
    def _bounds(self) -> tuple[tuple[np.ndarray, np.ndarray], ...]:
        """inRange's (low, high) bounds: one pair, or two when the hue range wraps."""
        lo, hi = (self.s_min, self.v_min), (self.s_max, self.v_max)
        if not self.wraps:
            return ((np.array([self.h_min, *lo], np.uint8), np.array([self.h_max, *hi], np.uint8)),)
        return (
            (np.array([self.h_min, *lo], np.uint8), np.array([HUE_MAX, *hi], np.uint8)),
            (np.array([0, *lo], np.uint8), np.array([self.h_max, *hi], np.uint8)),
        )

    def mask(self, hsv: np.ndarray) -> np.ndarray:
        """255 where ``hsv`` (an OpenCV 8-bit HSV image) is inside the range, else 0."""
        bounds = self._bounds
        if len(bounds) == 1:
            return cv2.inRange(hsv, *bounds[0])
        return cv2.bitwise_or(cv2.inRange(hsv, *bounds[0]), cv2.inRange(hsv, *bounds[1]))


def range_from_samples(samples: np.ndarray) -> HsvRange:
    """Robust HSV bounds (percentiles plus margins) of N×3 (h, s, v) samples.

    Hue is treated as an angle: its spread is measured around the circular mean, so samples on
    both sides of 0/180 give one wrapped range. Low-saturation samples (white) ignore hue.
    """
    samples = np.asarray(samples, dtype=np.int32).reshape(-1, 3)
    if len(samples) == 0:
        raise ValueError("no colour samples to learn a range from")
    h, s, v = samples[:, 0].astype(float), samples[:, 1].astype(float), samples[:, 2].astype(float)
    v_min = int(max(0, np.percentile(v, 2) - _MARGIN_V))
    if np.median(s) < WHITE_SATURATION:
        s_max = int(min(255, np.percentile(s, 98) + _MARGIN_S))
        return HsvRange(0, 0, v_min, HUE_MAX, s_max, 255)
    angle = h * (2 * np.pi / 180)
    mean = np.degrees(np.arctan2(np.sin(angle).mean(), np.cos(angle).mean())) / 2 % 180
    dev = (h - mean + 90) % 180 - 90
    lo = np.percentile(dev, 1) - _MARGIN_H
    hi = np.percentile(dev, 99) + _MARGIN_H
    s_min = int(max(0, np.percentile(s, 2) - _MARGIN_S))
    if hi - lo >= HUE_MAX:
        return HsvRange(0, s_min, v_min, HUE_MAX, 255, 255)
    h_min = int(np.floor(mean + lo)) % 180
    h_max = int(np.ceil(mean + hi)) % 180
    return HsvRange(h_min, s_min, v_min, h_max, 255, 255)


def click_blob_mask(frame_bgr: np.ndarray, x: int, y: int) -> np.ndarray:
    """Mask (frame-sized, 255/0) of the connected blob of similar colour around pixel (x, y).

    A flood fill on the blurred frame of the pixels whose colour is within a tolerance of the
    click's, bounded to a window around the click so that it cannot spread over a whole
    background of similar colour; its rim (mixed colours) is eroded away.
    """
    h, w = frame_bgr.shape[:2]
    if not (0 <= x < w and 0 <= y < h):
        raise ValueError(f"click ({x}, {y}) is outside the {w}x{h} frame")
    x0, y0 = max(0, x - _FLOOD_WINDOW_PX), max(0, y - _FLOOD_WINDOW_PX)
    x1, y1 = min(w, x + _FLOOD_WINDOW_PX + 1), min(h, y + _FLOOD_WINDOW_PX + 1)
    crop = cv2.GaussianBlur(frame_bgr[y0:y1, x0:x1], (5, 5), 0)
    sx, sy = x - x0, y - y0
    # Compare with the median colour around the click, not one (noisy) pixel.
    around = crop[max(0, sy - 2) : sy + 3, max(0, sx - 2) : sx + 3].reshape(-1, 3)
    crop[sy, sx] = np.median(around, axis=0)
    fill = np.zeros((crop.shape[0] + 2, crop.shape[1] + 2), np.uint8)
    tol = (_FLOOD_TOLERANCE,) * 3
    flags = 8 | cv2.FLOODFILL_FIXED_RANGE | cv2.FLOODFILL_MASK_ONLY | (255 << 8)
    cv2.floodFill(crop, fill, (sx, sy), (0, 0, 0), tol, tol, flags)
    blob = fill[1:-1, 1:-1]
    eroded = cv2.erode(blob, np.ones((3, 3), np.uint8), iterations=2)
    if cv2.countNonZero(eroded) >= 12:
        blob = eroded
    if cv2.countNonZero(blob) < 12:
        # A speck or a busy texture: fall back to the 7x7 neighbourhood of the click.
        blob = np.zeros_like(blob)
        cv2.rectangle(blob, (x - x0 - 3, y - y0 - 3), (x - x0 + 3, y - y0 + 3), 255, -1)
    out = np.zeros((h, w), np.uint8)
    out[y0:y1, x0:x1] = blob
    return out


def hsv_range_from_click(
    frame_bgr: np.ndarray, x: float, y: float, previous: HsvRange | None = None
) -> HsvRange:
    """Learn the ball's HSV range from a click at pixel (x, y) on it.

    The sample is the connected blob of similar colour around the click (not a fixed square);
    the bounds are robust percentiles of its pixels plus margins (see :func:`range_from_samples`).
    Passing ``previous`` (the range so far, learned or typed) adds this click to it: the result
    covers both (see :func:`union`), so a second click on the ball's shadowed side widens it.

    Raises
    ------
    ValueError
        If the click is outside the frame, or on something too dark to tell from the plate.
    """
    xi, yi = round(x), round(y)
    blob = click_blob_mask(frame_bgr, xi, yi)
    hsv = cv2.cvtColor(cv2.GaussianBlur(frame_bgr, (5, 5), 0), cv2.COLOR_BGR2HSV)
    pixels = hsv[blob > 0]
    if np.median(pixels[:, 2]) < MIN_BALL_VALUE:
        raise ValueError("the clicked spot is too dark to track (the plate?): click on the ball")
    learned = range_from_samples(pixels)
    return learned if previous is None else union(previous, learned)


def union(a: HsvRange, b: HsvRange) -> HsvRange:
    """The smallest range covering both (hue taken the short way round the circle)."""
    if a.ignores_hue or b.ignores_hue:
        h_min, h_max = 0, HUE_MAX
    else:
        # Try both ways round the hue circle and keep the shorter arc covering both.
        def arc(lo: int, hi: int) -> int:
            return (hi - lo) % 180

        best = None
        for lo in (a.h_min, b.h_min):
            for hi in (a.h_max, b.h_max):
                covers = all(
                    arc(lo, r.h_min) <= arc(lo, hi)
                    and arc(lo, r.h_max) <= arc(lo, hi)
                    and arc(lo, r.h_min) <= arc(lo, r.h_max)
                    for r in (a, b)
                )
                if covers and (best is None or arc(lo, hi) < arc(*best)):
                    best = (lo, hi)
        h_min, h_max = best if best is not None else (0, HUE_MAX)
    return HsvRange(
        h_min,
        min(a.s_min, b.s_min),
        min(a.v_min, b.v_min),
        h_max,
        max(a.s_max, b.s_max),
        max(a.v_max, b.v_max),
    )
