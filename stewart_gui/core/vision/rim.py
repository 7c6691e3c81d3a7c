"""Circles through a ball's rim: from colour-mask rim points, and from the outline in luma.

The colour mask's edge is not the ball's edge on real cameras: video and JPEG store colour at
half resolution (4:2:0), so hue and saturation blur over two pixels and more, and a lamp shades
the ball's underside into colours outside the clicked range, so the mask loses the bottom of
the rim and its centre reads high. The luma (grey level) is stored at full resolution: along
rays from the colour blob's centre, :func:`edge_circle` takes the ball's silhouette where the
grey level changes most between a ball-coloured inside (or its hue and saturation in shade, or
much brighter: a highlight, light through the ball) and a not-ball-coloured outside, a couple of pixels either side of the edge where
half-resolution colour is no longer a blend; the outermost such edge of each ray (a highlight's
or a caustic's own edge lies inside), at the middle of its grey-level ramp (a motion-blurred edge
is a ramp, not a step). A circle fitted to those points, robustly (a shadow, a stick or a hand
beside the ball give a few stray points), is the ball's outline; too few points, or points on
one side only, and there is no answer (the colour circle stands).

A blurred ball (motion, focus) is a ramp whose outermost strong grey edge lies outside its
edge at mid-exposure: :func:`transition_circle` reads each ray at the middle of its luma and
chroma transitions instead (the pipeline calls it for blurred balls only).
"""

from __future__ import annotations

import math
from dataclasses import replace
from functools import lru_cache

import cv2
import numpy as np

from stewart_gui.core.vision.hsv import HsvRange

#: rays from the colour centre along which the edge is looked for, and samples along each
_RAYS, _SAMPLES = 32, 40
_ANGLES = np.arange(_RAYS) * (2 * np.pi / _RAYS)
_COS = np.cos(_ANGLES).astype(np.float32)
_SIN = np.sin(_ANGLES).astype(np.float32)
_T = np.linspace(0.0, 1.0, _SAMPLES, dtype=np.float32)
_COS_T, _SIN_T = _COS[:, None] * _T[None], _SIN[:, None] * _T[None]
#: the edge is looked for between these fractions of the colour radius
_BAND = (0.8, 1.25)
#: the colour test is made this far inside / outside the edge (px): clear of 4:2:0's blend
_INSIDE_PX, _OUTSIDE_PX = 2.0, 2.5
#: brighter than the table by this much (grey levels) counts as inside: a highlight, a caustic
_BRIGHT = 25.0
#: weakest edge (grey levels per px) taken, and the fraction of the ray's strongest edge
_MIN_GRADIENT = 6.0
_STRONG = 0.5
#: the edge is the middle of its ramp between the grey levels this far (px) either side
_RAMP_PX = 3.0
#: fewest edge points a circle is fitted to
_MIN_POINTS = 10


def kasa(points: np.ndarray) -> tuple[float, float, float] | None:
    """Algebraic circle fit x² + y² + D x + E y + F = 0 (centre x, y and radius), or None.

    Solved from its 2x2 normal equations about the points' mean (well conditioned, and a
    fraction of lstsq's cost on a few hundred points)."""
    mean = points.sum(axis=0) / len(points)
    x, y = (points - mean).T
    z = x * x + y * y
    sxx, syy, sxy = float(x @ x), float(y @ y), float(x @ y)
    bx, by = 0.5 * float(x @ z), 0.5 * float(y @ z)
    det = sxx * syy - sxy * sxy
    if abs(det) < 1e-9:
        return None
    cx, cy = (syy * bx - sxy * by) / det, (sxx * by - sxy * bx) / det
    r2 = cx * cx + cy * cy + float(z.sum()) / len(z)
    return (cx + float(mean[0]), cy + float(mean[1]), math.sqrt(r2)) if r2 > 0 else None


def rim_circle(points: np.ndarray, rounds: int = 4) -> tuple[float, float, float] | None:
    """The circle through a ball's rim points, robust to a highlight or shadow notching it
    (points well inside the circle) and to a few stray points outside it."""
    pts = np.asarray(points, np.float64).reshape(-1, 2)
    if len(pts) > 240:
        pts = pts[:: len(pts) // 120]  # every few rim pixels are plenty
    if len(pts) < 8:
        return None
    fit = kasa(pts)
    for _ in range(rounds):
        if fit is None:
            return None
        d = np.hypot(pts[:, 0] - fit[0], pts[:, 1] - fit[1]) - fit[2]
        spread = float(np.mean(np.abs(d))) + 0.75
        keep = (d > -1.0) & (d < 3.0 * spread)
        if keep.sum() < 8:
            return fit
        if keep.all():
            break
        fit = kasa(pts[keep])
    return fit


def _solve3(m: np.ndarray, v: np.ndarray) -> tuple[float, float, float] | None:
    """The circle (centre x, y, radius) from Kasa's 3x3 normal equations m (d, e, f) = v,
    x² + y² + d x + e y + f = 0, by Cramer's rule (cheaper than a LAPACK call on 3x3)."""
    (a, b, c), (d, e, f), (g, h, i) = m.tolist()
    p, q, s = v.tolist()
    det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
    if abs(det) < 1e-9:
        return None
    dd = (p * (e * i - f * h) - b * (q * i - f * s) + c * (q * h - e * s)) / det
    ee = (a * (q * i - f * s) - p * (d * i - f * g) + c * (d * s - q * g)) / det
    ff = (a * (e * s - q * h) - b * (d * s - q * g) + p * (d * h - e * g)) / det
    x, y = -0.5 * dd, -0.5 * ee
    r2 = x * x + y * y - ff
    return (x, y, math.sqrt(r2)) if r2 > 0 else None


@lru_cache(maxsize=8)
def _shade(ball: HsvRange) -> HsvRange:
    """The ball's range at any value: its shaded side keeps its hue and saturation."""
    return replace(ball, v_min=0)


def edge_circle(
    frame_bgr: np.ndarray,
    cx: float,
    cy: float,
    radius_px: float,
    ball: HsvRange,
    *,
    outside_unlike: bool = True,
) -> tuple[float, float, float] | None:
    """The circle through the ball's outline in luma (see the module docstring), searched
    around the colour circle (cx, cy, radius_px); ``ball`` is the (loose) range that says
    which pixels have the ball's colour. None when the outline is not clear enough.
    ``outside_unlike`` False drops the test that the outside is not ball-coloured (a ball on
    a surround of its own colour, where only the grey level tells them apart)."""
    r = radius_px
    if r < 4.0:
        return None
    r0 = _BAND[0] * r - _INSIDE_PX - 1.0
    span = _BAND[1] * r + _OUTSIDE_PX + 1.0 - r0
    h, w_px = frame_bgr.shape[:2]
    reach = r0 + span
    if cx - reach < 0 or cy - reach < 0 or cx + reach > w_px - 1 or cy + reach > h - 1:
        return None  # rays would leave the frame and read its replicated border
    step = span / (_SAMPLES - 1)
    xs = (cx + r0 * _COS)[:, None] + span * _COS_T
    ys = (cy + r0 * _SIN)[:, None] + span * _SIN_T
    samples = cv2.remap(frame_bgr, xs, ys, cv2.INTER_LINEAR)
    grey = cv2.cvtColor(samples, cv2.COLOR_BGR2GRAY).astype(np.float32)
    hsv = cv2.cvtColor(samples, cv2.COLOR_BGR2HSV)
    coloured = ball.mask(hsv) > 0
    table = grey[:, -1:]  # the ray's far end: the table or plate around the ball
    inside = coloured | (grey > table + _BRIGHT)
    if not ball.ignores_hue:  # the shaded side: the ball's hue and saturation, at any value
        inside |= _shade(ball).mask(hsv) > 0
    # Candidate edges at samples lo..hi: a local maximum of the central difference, ball-like
    # (or a highlight, or the shaded side) inside and not ball-coloured outside.
    grad = np.abs(grey[:, 2:] - grey[:, :-2])
    k_in, k_out = max(1, round(_INSIDE_PX / step)), max(1, round(_OUTSIDE_PX / step))
    lo = max(k_in, 2, round((_BAND[0] * r - r0) / step))
    hi = min(_SAMPLES - 3, _SAMPLES - 1 - k_out, round((_BAND[1] * r - r0) / step))
    if hi - lo < 3:
        return None
    g = grad[:, lo - 1 : hi]
    ok = (g >= grad[:, lo - 2 : hi - 1]) & (g >= grad[:, lo : hi + 1])
    ok &= inside[:, lo - k_in : hi + 1 - k_in]
    if outside_unlike:
        ok &= ~coloured[:, lo + k_out : hi + 1 + k_out]
    score = g * ok
    best = score.max(axis=1)
    strong = score >= np.maximum(_STRONG * best, 2.0 * step * _MIN_GRADIENT)[:, None]
    rows = np.flatnonzero(best >= 2.0 * step * _MIN_GRADIENT)
    if len(rows) < _MIN_POINTS:
        return None
    # The outermost strong edge of each ray, at the middle of its ramp: where the grey level
    # crosses halfway between its levels a few pixels either side (linear interpolation).
    w = max(1, round(_RAMP_PX / step))
    k = hi - np.argmax(strong[rows, ::-1], axis=1)
    k = np.minimum(np.maximum(k, w), _SAMPLES - 1 - w)
    seg = grey[rows[:, None], k[:, None] + np.arange(-w, w + 1)]
    ends = seg[:, -1:] - seg[:, :1]
    seg = (seg - seg[:, :1] - 0.5 * ends) * np.sign(ends)
    first = np.minimum(np.maximum(np.argmax(seg > 0, axis=1), 1), 2 * w)
    at = np.arange(len(rows))
    y0, y1 = seg[at, first - 1], seg[at, first]
    t = np.minimum(np.maximum(-y0 / np.maximum(y1 - y0, 1e-6), 0.0), 1.0)
    rho = r0 + (k - w + first - 1 + t) * step
    # Kasa's circle through the points (about the colour centre, where x² + y² = rho²),
    # refitted twice without the points far off it (a shadow, a stick, a hand).
    cos, sin = _COS[rows], _SIN[rows]
    a = np.column_stack([cos * rho, sin * rho, np.ones_like(rho)]).astype(np.float64)
    z = (rho * rho).astype(np.float64)
    keep = np.ones(len(rows), np.float64)
    for _ in range(3):
        aw = a.T * keep
        fit = _solve3(aw @ a, -(aw @ z))
        if fit is None:
            return None
        fx, fy, fr = fit
        res = np.abs(np.hypot(a[:, 0] - fx, a[:, 1] - fy) - fr)
        new = (res < max(0.75, 3.0 * float(res @ keep) / float(keep.sum()))).astype(np.float64)
        if new.sum() < _MIN_POINTS:
            return None
        if (new == keep).all():
            break
        keep = new
    n = float(keep.sum())
    if math.hypot(float(cos @ keep) / n, float(sin @ keep) / n) > 0.4:
        return None  # points on one side only: the fit is not to be trusted
    fit = (cx + fx, cy + fy, fr)
    if not (0.8 * r <= fr <= 1.4 * r) or math.hypot(fx, fy) > 0.35 * r:
        return None
    return fit


#: transition_circle: rays, their span (fractions of the radius), where the ball's and the
#: plate's colours are sampled along each, and the sample step (px)
_T_RAYS = 48
_T_ANGLES = np.arange(_T_RAYS) * (2 * np.pi / _T_RAYS)
_T_COS, _T_SIN = np.cos(_T_ANGLES), np.sin(_T_ANGLES)
_T_BALL, _T_PLATE, _T_BAND = (0.55, 0.8), (1.3, 1.5), (0.75, 1.3)
#: luma weights (B, G, R), as cv2's grey level
_LUMA = np.array([0.114, 0.587, 0.299], np.float32)
#: profiles smoothed over this many px: luma, chroma (stored at half resolution)
_T_SMOOTH_LUMA, _T_SMOOTH_CHROMA = 3, 5
#: a transition's ends: where its slope falls under this fraction of its steepest
_T_END = 0.15
#: weakest ball-to-plate contrast (grey levels) a ray is read with: chroma, luma
_T_MIN_CHROMA, _T_MIN_LUMA = 12.0, 8.0
#: the luma transition is sought this far (px) inside / outside the chroma middle
_T_NEAR = (12, 8)
#: the fraction of the rays, nearest the circle, each refit keeps; re-readings
_T_KEEP, _T_ROUNDS = 0.75, 2
#: the colour blob's radius to the rim's (the blob loses 4:2:0's blend)
COLOUR_TO_RIM = 1.1
#: a luma outline more than this times the colour blob's radius: a blurred ball, its colour
#: blob shrunk inside a blend wider than 4:2:0's (balls at rest in the real footage: 1.09-1.13)
BLURRED = 1.14


def _median_rows(x: np.ndarray) -> np.ndarray:
    """np.median along axis 1, by one sort (its wrapper costs more than the work here)."""
    xs = np.sort(x, axis=1)
    n = x.shape[1]
    return 0.5 * (xs[:, (n - 1) // 2] + xs[:, n // 2])


def _middles(p: np.ndarray, k: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per row of profiles p falling (ball to plate, outwards) steepest from sample k to k+1:
    the position (in samples) of the middle of that transition, halfway between the levels at
    its ends (where the fall is under _T_END of its steepest), and whether there is one."""
    d = p[:, 1:] - p[:, :-1]
    rows = np.arange(len(p))
    peak = d[rows, k]
    flat = d >= _T_END * peak[:, None]  # not (much) falling: outside the transition
    j = np.arange(d.shape[1])[None]
    a = np.where(flat & (j < k[:, None]), j, -1).max(axis=1) + 1
    b = np.where(flat & (j > k[:, None]), j, d.shape[1]).min(axis=1) - 1
    mid = 0.5 * (p[rows, a] + p[rows, b + 1])
    at = np.arange(p.shape[1])[None]
    inside = (p >= mid[:, None]) & (at >= a[:, None]) & (at <= b[:, None])
    i = np.where(inside, at, 0).max(axis=1)
    y0, y1 = p[rows, i] - mid, p[rows, i + 1] - mid
    return i + y0 / np.maximum(y0 - y1, 1e-6), peak < 0


def _transition_read(
    frame_bgr: np.ndarray, cx: float, cy: float, r: float
) -> tuple[float, float, float] | None:
    """One reading of :func:`transition_circle` about the circle (cx, cy, r)."""
    s = np.arange(_T_BALL[0] * r, _T_PLATE[1] * r + 1.0, 1.0, dtype=np.float32)
    h, w_px = frame_bgr.shape[:2]
    reach = float(s[-1])
    if cx - reach < 0 or cy - reach < 0 or cx + reach > w_px - 1 or cy + reach > h - 1:
        return None
    xs = (cx + _T_COS[:, None] * s).astype(np.float32)
    ys = (cy + _T_SIN[:, None] * s).astype(np.float32)
    samples = cv2.remap(frame_bgr, xs, ys, cv2.INTER_LINEAR).astype(np.float32)
    n = len(s)
    b0, b1 = 0, int(np.searchsorted(s, _T_BALL[1] * r, side="right"))
    p0 = int(np.searchsorted(s, _T_PLATE[0] * r))
    luma = samples @ _LUMA
    chroma = samples - samples.mean(axis=2, keepdims=True)  # less its achromatic part
    ball_c = _median_rows(chroma[:, b0:b1])
    plate_c = _median_rows(chroma[:, p0:])
    line = ball_c - plate_c
    contrast = np.sqrt((line * line).sum(axis=1))
    cue = ((chroma - plate_c[:, None]) * line[:, None]).sum(axis=2)
    cue /= np.maximum(contrast, 1e-6)[:, None]
    ball_l = _median_rows(luma[:, b0:b1])
    plate_l = _median_rows(luma[:, p0:])
    luma *= np.where(ball_l >= plate_l, 1.0, -1.0)[:, None]  # falling outwards, as the cue
    cue = np.asarray(cv2.blur(cue, (_T_SMOOTH_CHROMA, 1), borderType=cv2.BORDER_REPLICATE))
    luma = np.asarray(cv2.blur(luma, (_T_SMOOTH_LUMA, 1), borderType=cv2.BORDER_REPLICATE))
    lo = int(np.searchsorted(s, _T_BAND[0] * r))
    hi = min(n - 2, int(np.searchsorted(s, _T_BAND[1] * r)))
    if hi - lo < 3:
        return None
    j = np.arange(n - 1)[None]
    fall = cue[:, 1:] - cue[:, :-1]
    k = np.where((j >= lo) & (j < hi), fall, np.inf).argmin(axis=1)
    at_c, ok = _middles(cue, k)
    near0 = np.maximum(1, (at_c - _T_NEAR[0]).astype(int))[:, None]
    near1 = np.minimum(n - 2, (at_c + _T_NEAR[1]).astype(int))[:, None]
    fall = luma[:, 1:] - luma[:, :-1]
    k = np.where((j >= near0) & (j < near1), fall, np.inf).argmin(axis=1)
    at_l, ok_l = _middles(luma, k)
    ok &= ok_l & (contrast >= _T_MIN_CHROMA) & (np.abs(ball_l - plate_l) >= _T_MIN_LUMA)
    if ok.sum() < _MIN_POINTS + 2:
        return None
    rho = s[0] + 0.5 * (at_c[ok] + at_l[ok])
    cos, sin = _T_COS[ok], _T_SIN[ok]
    pts = np.column_stack([cx + rho * cos, cy + rho * sin])
    keep = np.ones(len(pts), bool)
    for _ in range(4):  # refit to the rays nearest the circle (a hand, a stick, a shadow)
        fit = kasa(pts[keep])
        if fit is None:
            return None
        res = np.abs(np.hypot(pts[:, 0] - fit[0], pts[:, 1] - fit[1]) - fit[2])
        ranked = np.sort(res)  # np.quantile's (linear) _T_KEEP quantile, without its wrapper
        at = _T_KEEP * (len(res) - 1)
        i = int(at)
        cut = ranked[i] + (at - i) * (ranked[min(i + 1, len(res) - 1)] - ranked[i])
        new = res <= max(float(cut), 0.75)
        if (new == keep).all():
            break
        keep = new
    if math.hypot(float(cos[keep].mean()), float(sin[keep].mean())) > 0.4:
        return None  # rays on one side only
    return fit


def transition_circle(
    frame_bgr: np.ndarray, cx: float, cy: float, radius_px: float
) -> tuple[float, float, float] | None:
    """The ball's outline where a blur (motion, focus) mixes ball and plate linearly: along
    rays from the centre of the circle (cx, cy, radius_px), each edge is the middle of the ray's
    transition from ball to plate in luma and in chroma (the colour less its achromatic part,
    projected on the line from the plate's chroma, sampled outside the rim, to the ball's,
    sampled inside: a linear cue for any ball and plate colours), each halfway between its
    levels at the transition's ends, and the two averaged; where a blurred edge was at
    mid-exposure. A circle fitted to the rays nearest it (a hand, a stick, a shadow spoil a
    few), read again about that circle. None when too few rays have contrast, they lie on
    one side only, or the answer strays from the circle given."""
    fit: tuple[float, float, float] | None = (cx, cy, radius_px)
    for _ in range(_T_ROUNDS):
        assert fit is not None
        fit = _transition_read(frame_bgr, *fit)
        if fit is None:
            return None
    assert fit is not None
    if math.hypot(fit[0] - cx, fit[1] - cy) > 0.35 * radius_px:
        return None
    if not 0.8 * radius_px < fit[2] < 1.2 * radius_px:
        return None
    return fit
