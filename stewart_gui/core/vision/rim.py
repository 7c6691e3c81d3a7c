"""Circles through a ball's rim: from colour-mask rim points, and from the outline in luma.

The colour mask's edge is not the ball's edge on real cameras: video and JPEG store colour at
half resolution (4:2:0), so hue and saturation blur over two pixels and more, and a lamp shades
the ball's underside into colours outside the clicked range, so the mask loses the bottom of
the rim and its centre reads high. The luma (grey level) is stored at full resolution: along
rays from the colour blob's centre, :func:`edge_circle` takes the ball's silhouette where the
grey level changes most between a ball-coloured (or brighter: a highlight, light through the
ball) inside and a not-ball-coloured outside, a couple of pixels either side of the edge where
half-resolution colour is no longer a blend; the outermost such edge of each ray (a highlight's
or a caustic's own edge lies inside), at the middle of its grey-level ramp (a motion-blurred edge
is a ramp, not a step). A circle fitted to those points, robustly (a shadow, a stick or a hand
beside the ball give a few stray points), is the ball's outline; too few points, or points on
one side only, and there is no answer (the colour circle stands).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from stewart_gui.core.vision.hsv import HsvRange

#: rays from the colour centre along which the edge is looked for
_RAYS = 64
_ANGLES = np.arange(_RAYS) * (2 * np.pi / _RAYS)
_COS = np.cos(_ANGLES).astype(np.float32)
_SIN = np.sin(_ANGLES).astype(np.float32)
#: the edge is looked for between these fractions of the colour radius
_BAND = (0.8, 1.25)
#: sample spacing along a ray (px)
_STEP_PX = 0.5
#: the colour test is made this far inside / outside the edge (px): clear of 4:2:0's blend
_INSIDE_PX, _OUTSIDE_PX = 2.0, 2.5
#: brighter than the table by this much (grey levels) counts as inside: a highlight, a caustic
_BRIGHT = 25.0
#: darker than the table by this fraction of its grey level counts as inside: the ball's
#: shaded side (deeper than a soft cast shadow on the plate)
_DARK = 0.4
#: weakest edge (grey levels per px) taken, and the fraction of the ray's strongest edge
_MIN_GRADIENT = 6.0
_STRONG = 0.5
#: the edge is the middle of its ramp between the grey levels this far (px) either side
_RAMP_PX = 3.0
#: luma weights of B, G, R (ITU-R BT.601, as OpenCV's grey)
_LUMA = np.array([0.114, 0.587, 0.299], np.float32)


def kasa(points: np.ndarray) -> tuple[float, float, float] | None:
    """Algebraic circle fit x² + y² + D x + E y + F = 0 (centre x, y and radius), or None.

    Solved from its 3x3 normal equations about the points' mean (well conditioned, and a
    fraction of lstsq's cost on a few hundred points)."""
    mean = points.mean(axis=0)
    x, y = (points - mean).T
    z = x * x + y * y
    sxx, syy, sxy = x @ x, y @ y, x @ y
    a = np.array([[sxx, sxy], [sxy, syy]])
    b = 0.5 * np.array([x @ z, y @ z])
    det = sxx * syy - sxy * sxy
    if abs(det) < 1e-9:
        return None
    cx, cy = np.linalg.solve(a, b)
    r2 = cx * cx + cy * cy + z.mean()
    return (float(cx + mean[0]), float(cy + mean[1]), float(np.sqrt(r2))) if r2 > 0 else None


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


def edge_circle(
    frame_bgr: np.ndarray, cx: float, cy: float, radius_px: float, ball: HsvRange
) -> tuple[float, float, float] | None:
    """The circle through the ball's outline in luma (see the module docstring), searched
    around the colour circle (cx, cy, radius_px); ``ball`` is the (loose) range that says
    which pixels have the ball's colour. None when the outline is not clear enough."""
    if radius_px < 4.0:
        return None
    r = radius_px
    radii = np.arange(
        _BAND[0] * r - _INSIDE_PX - 1, _BAND[1] * r + _OUTSIDE_PX + 1, _STEP_PX, dtype=np.float32
    )
    n_s = len(radii)
    xs = cx + _COS[:, None] * radii[None]
    ys = cy + _SIN[:, None] * radii[None]
    samples = cv2.remap(frame_bgr, xs, ys, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    grey = samples.astype(np.float32) @ _LUMA
    coloured = ball.mask(cv2.cvtColor(samples, cv2.COLOR_BGR2HSV)) > 0
    table = np.median(grey[:, -3:], axis=1)
    grad = np.zeros_like(grey)
    grad[:, 1:-1] = np.abs(grey[:, 2:] - grey[:, :-2]) * (0.5 / _STEP_PX)
    k_in, k_out = round(_INSIDE_PX / _STEP_PX), round(_OUTSIDE_PX / _STEP_PX)
    inside = coloured | (grey > table[:, None] + _BRIGHT) | (grey < (1 - _DARK) * table[:, None])
    edge = np.zeros_like(coloured)
    edge[:, k_in:-k_out] = inside[:, : -k_in - k_out] & ~coloured[:, k_in + k_out :]
    edge &= (radii >= _BAND[0] * r) & (radii <= _BAND[1] * r)
    edge[:, 1:-1] &= (grad[:, 1:-1] >= grad[:, :-2]) & (grad[:, 1:-1] >= grad[:, 2:])
    score = np.where(edge & (grad >= _MIN_GRADIENT), grad, 0.0)
    strong = (score > 0) & (score >= _STRONG * score.max(axis=1, keepdims=True))
    k = np.where(strong, np.arange(n_s), -1).max(axis=1)  # the outermost strong edge
    found = k >= 0
    if found.sum() < 16:
        return None
    rays = np.arange(_RAYS)
    # The middle of the ramp: where the grey level crosses halfway between its levels a few
    # pixels either side of the edge (linear interpolation between samples).
    w = round(_RAMP_PX / _STEP_PX)
    k = np.clip(k, w, n_s - 1 - w)
    cols = k[:, None] + np.arange(-w, w + 1)[None]
    seg = grey[rays[:, None], cols]
    seg = (seg - 0.5 * (seg[:, :1] + seg[:, -1:])) * np.sign(seg[:, -1:] - seg[:, :1])
    first = np.clip(np.argmax(seg > 0, axis=1), 1, 2 * w)
    y0, y1 = seg[rays, first - 1], seg[rays, first]
    t = np.clip(np.divide(-y0, y1 - y0, out=np.full_like(y0, 0.5), where=y1 != y0), 0.0, 1.0)
    rho = radii[k - w + first - 1] + t * _STEP_PX
    pts = np.column_stack([cx + _COS * rho, cy + _SIN * rho]).astype(np.float64)
    keep = found
    fit = None
    for _ in range(5):
        if keep.sum() < 16:
            return None
        fit = kasa(pts[keep])
        if fit is None:
            return None
        res = np.abs(np.hypot(pts[:, 0] - fit[0], pts[:, 1] - fit[1]) - fit[2])
        tol = max(0.75, 3.0 * 1.4826 * float(np.median(res[keep])))
        new = found & (res < tol)
        if (new == keep).all():
            break
        keep = new
    if fit is None or keep.sum() < 16 or math.hypot(_COS[keep].mean(), _SIN[keep].mean()) > 0.4:
        return None  # too few points, or on one side only: the fit is not to be trusted
    fx, fy, fr = fit
    if not (0.8 * r <= fr <= 1.4 * r) or math.hypot(fx - cx, fy - cy) > 0.35 * r:
        return None
    return fit
