"""The plate: find its outline, order its corners, map image pixels to plate millimetres.

The seed painted the plate black; real rigs use white, translucent and smoked plates too, so the
plate is the largest region, darker or lighter than its table, that fits the plate's shape. A rectangular plate's outline is the largest dark quadrilateral; its sides
are least-squares lines through the outline's pixels and its corners their intersections
(sub-pixel, unlike the outline's own vertices). A round plate is fitted with an ellipse, and its
"corners" are the square inscribed in it. A homography maps pixels to plate mm with
+x toward the image's right and +y toward the image's top, the origin at the plate centre.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import ArrayLike


def cyclic_next(a: np.ndarray) -> np.ndarray:
    """Each row's successor, cyclically (np.roll(a, -1, axis=0) without its overhead)."""
    return np.concatenate([a[1:], a[:1]])


def cyclic_prev(a: np.ndarray) -> np.ndarray:
    """Each row's predecessor, cyclically."""
    return np.concatenate([a[-1:], a[:-1]])


def cross_rows(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross products of N x 3 arrays (np.cross without its overhead)."""
    a0, a1, a2 = a.T
    b0, b1, b2 = b.T
    return np.column_stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def cyclic_opposite(a: np.ndarray) -> np.ndarray:
    """Of four, each one's opposite (np.roll(a, 2))."""
    return a[[2, 3, 0, 1]]


@dataclass(frozen=True)
class PlateFit:
    """A plate found in (or given for) one frame: corners TL, TR, BR, BL in pixels."""

    corners_px: np.ndarray  # 4x2 float
    dark_threshold: float  # grey level between plate and table (for the moved-plate check)
    light: bool = False  # the plate is lighter than its table


def order_corners(points: np.ndarray) -> np.ndarray:
    """Four points in a stable order: top-left, top-right, bottom-right, bottom-left (image).

    Sorted by angle around their centroid, starting from the one nearest the top-left (smallest
    x + y), so the order does not depend on how the outline was traced.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(4, 2)
    c = pts.mean(axis=0)
    # Angle clockwise on screen (y down) from the -x axis.
    ang = np.arctan2(pts[:, 1] - c[1], pts[:, 0] - c[0])
    pts = pts[np.argsort(ang)]  # counter-clockwise in maths = clockwise on screen
    start = int(np.argmin(pts.sum(axis=1)))
    return np.concatenate([pts[start:], pts[:start]])


def plate_corners_mm(width_mm: float, height_mm: float, shape: str = "rectangle") -> np.ndarray:
    """Plate-frame coordinates of the corners TL, TR, BR, BL (for a round plate, of the
    square inscribed in it; ``width_mm`` is then the diameter)."""
    if shape == "round":
        q = width_mm / 2 / np.sqrt(2)
        hw = hh = q
    else:
        hw, hh = width_mm / 2, height_mm / 2
    return np.array([[-hw, hh], [hw, hh], [hw, -hh], [-hw, -hh]], dtype=np.float64)


def homography(corners_px: np.ndarray, corners_mm: np.ndarray) -> np.ndarray:
    """3x3 homography taking image pixels to plate mm."""
    return cv2.getPerspectiveTransform(
        np.asarray(corners_px, np.float32), np.asarray(corners_mm, np.float32)
    ).astype(np.float64)


def apply_homography(h: np.ndarray, points: ArrayLike) -> np.ndarray:
    """Apply a 3x3 homography to N×2 points."""
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    hom = np.column_stack([pts, np.ones(len(pts))]) @ h.T
    return hom[:, :2] / hom[:, 2:3]


def _cross(l1: np.ndarray, l2: np.ndarray) -> np.ndarray:
    return np.array(
        [
            l1[1] * l2[2] - l1[2] * l2[1],
            l1[2] * l2[0] - l1[0] * l2[2],
            l1[0] * l2[1] - l1[1] * l2[0],
        ]
    )


def _support(poly: np.ndarray, pts: np.ndarray, tol_px: float = 2.0) -> int:
    """How many outline pixels lie within ``tol_px`` of the polygon's sides."""
    a = poly
    ab = cyclic_next(poly) - a
    length2 = (ab * ab).sum(axis=1)
    t = np.clip(((pts[:, None, :] - a[None]) * ab[None]).sum(axis=2) / length2, 0.0, 1.0)
    nearest = a[None] + t[..., None] * ab[None]
    dist2 = ((pts[:, None, :] - nearest) ** 2).sum(axis=2).min(axis=1)
    return int((dist2 < tol_px * tol_px).sum())


def _collapse(poly: np.ndarray, i: int) -> np.ndarray | None:
    """Replace edge i -> i+1 by the point where its neighbouring edges meet (a corner a ball
    cut off), or None if they meet behind it."""
    n = len(poly)
    a0, a1 = poly[i - 1], poly[i]
    b0, b1 = poly[(i + 1) % n], poly[(i + 2) % n]
    p = _cross(
        _cross(np.append(a0, 1), np.append(a1, 1)), _cross(np.append(b0, 1), np.append(b1, 1))
    )
    if abs(p[2]) < 1e-9:
        return None
    q = p[:2] / p[2]
    if (q - a1) @ (a1 - a0) <= 0 or (q - b0) @ (b0 - b1) <= 0:
        return None
    out = poly.copy()
    out[i] = q
    return np.delete(out, (i + 1) % n, axis=0)


def _quad_from_hull(hull: np.ndarray, contour: np.ndarray, step: int = 4) -> np.ndarray | None:
    """Four rough corners of a plate's convex outline, or None if it is not a quadrilateral.

    A ball on the plate's edge either bulges a side (its dark, shaded rim) or cuts a corner
    off. While more than four vertices remain, each way to lose one (drop a vertex, or extend
    the neighbours of a short edge to where they meet) is tried, and the one whose sides run
    along the most outline pixels (every ``step``-th) is kept.
    """
    perimeter = cv2.arcLength(hull, True)
    for tolerance in (0.01, 0.02, 0.035):
        poly = cv2.approxPolyDP(hull, tolerance * perimeter, True).reshape(-1, 2)
        if len(poly) <= 8:
            break
    else:
        return None
    poly = poly.astype(np.float64)
    if len(poly) < 4:
        return None
    pts = contour.reshape(-1, 2)[::step].astype(np.float64)
    while len(poly) > 4:
        options = [np.delete(poly, i, axis=0) for i in range(len(poly))]
        options += [q for i in range(len(poly)) if (q := _collapse(poly, i)) is not None]
        poly = max(options, key=lambda c: _support(c, pts))
    return poly


def _refine_quad(
    contour: np.ndarray, rough: np.ndarray, iterations: int = 4, step: int = 3
) -> np.ndarray:
    """Corners as intersections of lines fitted to each side's outline pixels.

    Each side's line is a least-squares fit to the outline pixels near the middle of the
    current side; a few rounds converge even when a rough corner was pulled off by a ball at
    the plate's corner. The four sides are fitted at once.
    """
    pts = contour.reshape(-1, 2)[::step].astype(np.float64)  # every third pixel is plenty
    inside = pts.mean(axis=0)
    sq = np.column_stack([pts[:, 0] ** 2, pts[:, 0] * pts[:, 1], pts[:, 1] ** 2])
    corners = rough
    for k in range(iterations):
        ab = cyclic_next(corners) - corners
        length = np.hypot(ab[:, 0], ab[:, 1])
        normal = np.column_stack([-ab[:, 1], ab[:, 0]]) / length[:, None]
        # N x 4: position along each side (0..1) and distance from it.
        t = (pts @ ab.T - (corners * ab).sum(axis=1)) / (length * length)
        dist = np.abs(pts @ normal.T - (corners * normal).sum(axis=1))
        # The first round takes pixels near the rough sides; later ones only the edge itself,
        # so a ball's bulge or bite on a side does not pull the line.
        band = np.maximum(3.0, 0.03 * length) if k == 0 else np.full(4, 1.5)
        lo = 0.12
        sel = ((t > lo) & (t < 1 - lo) & (dist < band)).astype(np.float64).T
        n = sel.sum(axis=1)
        if n.min() < 5:
            return corners
        mean = sel @ pts / n[:, None]
        m2 = sel @ sq / n[:, None]
        sxx = m2[:, 0] - mean[:, 0] ** 2
        sxy = m2[:, 1] - mean[:, 0] * mean[:, 1]
        syy = m2[:, 2] - mean[:, 1] ** 2
        theta = 0.5 * np.arctan2(2 * sxy, sxx - syy)  # each side's direction
        a, b = -np.sin(theta), np.cos(theta)
        c = -(a * mean[:, 0] + b * mean[:, 1])
        # The outline runs through the rim pixels' centres, half a pixel inside the edge.
        c += 0.5 * np.sign(a * inside[0] + b * inside[1] + c)
        lines = np.column_stack([a, b, c])
        p = cross_rows(cyclic_prev(lines), lines)  # corner i = side i-1 x side i
        if np.abs(p[:, 2]).min() < 1e-9:
            return corners
        new = p[:, :2] / p[:, 2:3]
        moved = np.abs(new - corners).max()
        corners = new
        if k > 0 and moved < 0.3:
            break  # the same pixels would be chosen again
    return _robust_sides(pts, corners)


def _robust_sides(pts: np.ndarray, corners: np.ndarray) -> np.ndarray:
    """Each side again as the line, through one part of it or all, that most of the side's
    outline pixels lie on: a lamp's hot spot merging the plate with the table near a corner
    bends a stretch of two sides, which is then left out."""
    ab = cyclic_next(corners) - corners
    length = np.hypot(ab[:, 0], ab[:, 1])
    normal = np.column_stack([-ab[:, 1], ab[:, 0]]) / length[:, None]
    t = (pts @ ab.T - (corners * ab).sum(axis=1)) / (length * length)
    d = np.abs(pts @ normal.T - (corners * normal).sum(axis=1))
    near = (t > 0.05) & (t < 0.95) & (d < 6.0)
    on = (near & (d < 1.5)).sum(axis=0)
    if np.all(on > 0.85 * near.sum(axis=0)):
        return corners  # every side lies along its pixels (the usual case): nothing to do
    inside = pts.mean(axis=0)
    lines: list[list[float] | None] = []
    for i in range(4):
        a, b = corners[i], corners[(i + 1) % 4]
        ab = b - a
        length = float(np.hypot(*ab))
        normal = np.array([-ab[1], ab[0]]) / length
        t = (pts - a) @ ab / (length * length)
        d = (pts - a) @ normal
        near = (t > 0.05) & (t < 0.95) & (np.abs(d) < 6.0)
        side = pts[near]
        ts = t[near]
        if len(side) < 20:
            return corners
        best = None
        # The side as it is, unless too few of its pixels lie on it: then its parts.
        own = np.array([-ab[1], ab[0]]) / length
        if np.count_nonzero(np.abs((side - a) @ own) < 1.0) > 0.85 * len(side):
            lines.append(None)
            continue
        for lo, hi in (
            (0.05, 0.95),
            (0.05, 0.5),
            (0.5, 0.95),
            (0.3, 0.7),
            (0.05, 0.7),
            (0.3, 0.95),
            (0.05, 0.38),
            (0.62, 0.95),
        ):
            part = side[(ts > lo) & (ts < hi)]
            if len(part) < 10:
                continue
            vx, vy, x0, y0 = cv2.fitLine(
                part.astype(np.float32), cv2.DIST_L2, 0, 0.01, 0.01
            ).ravel()
            n = np.array([-vy, vx])
            c = -(n @ np.array([x0, y0]))
            support = int(np.count_nonzero(np.abs(side @ n + c) < 1.0))
            # The whole side (tried first) unless a part has clearly more pixels on it.
            if best is None or support > 1.1 * best[0]:
                best = (support, n, c)
        assert best is not None
        _, n, c = best
        inliers = side[np.abs(side @ n + c) < 1.0]  # then all the pixels on that line
        if len(inliers) >= 10:
            vx, vy, x0, y0 = cv2.fitLine(
                inliers.astype(np.float32), cv2.DIST_L2, 0, 0.01, 0.01
            ).ravel()
            n = np.array([-vy, vx])
            c = -(n @ np.array([x0, y0]))
        c += 0.5 * np.sign(n @ inside + c)  # half a pixel out to the edge (see _refine_quad)
        lines.append([n[0], n[1], c])
    if all(line is None for line in lines):
        return corners  # every side already lies along its pixels
    for i, line in enumerate(lines):
        if line is None:  # the side as it is: through its corners
            a, b = corners[i], corners[(i + 1) % 4]
            n = np.array([-(b - a)[1], (b - a)[0]]) / float(np.hypot(*(b - a)))
            lines[i] = [n[0], n[1], -(n @ a)]
    arr = np.array(lines, np.float64)
    p = cross_rows(cyclic_prev(arr), arr)
    if np.abs(p[:, 2]).min() < 1e-9:
        return corners
    new = p[:, :2] / p[:, 2:3]
    return new if np.abs(new - corners).max() < 20 else corners


def _ellipse_distance(points: np.ndarray, ellipse) -> np.ndarray:
    """Approximate distance (px) of points from an ellipse's outline (+ outside)."""
    (cx, cy), (d1, d2), angle = ellipse
    rot = np.radians(angle)
    c, s = np.cos(rot), np.sin(rot)
    dx, dy = points[:, 0] - cx, points[:, 1] - cy
    u, v = (c * dx + s * dy) / (d1 / 2), (-s * dx + c * dy) / (d2 / 2)
    rho = np.hypot(u, v)
    return (rho - 1.0) * np.hypot(u * d1 / 2, v * d2 / 2) / np.maximum(rho, 1e-9)


def _refine_ellipse(contour: np.ndarray, ellipse, tol_px: float = 1.5):
    """Fit the ellipse again to the outline pixels that lie on it: a lamp's hot spot that
    merges the plate with the table beside it, or a hand over its edge, bends the outline
    (and its convex hull) over a stretch, which is then left out. Ellipses through each
    run of a half or a third of the outline are tried; the one most outline pixels lie on is refitted to them."""
    pts = contour.reshape(-1, 2).astype(np.float32)
    n = len(pts)
    if n < 40:
        return ellipse
    candidates = [ellipse]
    for part, count in ((2, 8), (3, 12)):
        for k in range(count):
            run = np.roll(pts, -k * n // count, axis=0)[: n // part]
            candidates.append(cv2.fitEllipse(run))
    support = [np.count_nonzero(np.abs(_ellipse_distance(pts, e)) < tol_px) for e in candidates]
    best = candidates[int(np.argmax(support))]
    for _ in range(2):
        keep = pts[np.abs(_ellipse_distance(pts, best)) < tol_px]
        if len(keep) < n // 3:
            return best
        best = cv2.fitEllipse(keep)
    return best


def _ellipse_square(ellipse) -> np.ndarray:
    """Corners (TL, TR, BR, BL) of the square inscribed in the circle an ellipse images."""
    (cx, cy), (d1, d2), angle = ellipse
    rot = np.radians(angle)
    r = np.array([[np.cos(rot), -np.sin(rot)], [np.sin(rot), np.cos(rot)]])
    # The symmetric (rotation-free) map of the unit circle onto the ellipse.
    a = r @ np.diag([d1 / 2, d2 / 2]) @ r.T
    dirs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) / np.sqrt(2)
    return np.array([cx, cy]) + dirs @ a.T


def otsu_dark_threshold(gray: np.ndarray, min_contrast: float = 30.0) -> float | None:
    """Otsu's grey level between plate and table, or None if nothing is clearly darker.

    Computed on every 4th pixel of every 4th row: the histogram, and so the threshold, is the
    same as the whole frame's to within a grey level or so, for a sixteenth of the work.
    """
    sample = np.ascontiguousarray(gray[::4, ::4])
    thresh, _ = cv2.threshold(sample, 0, 255, cv2.THRESH_BINARY | cv2.THRESH_OTSU)
    hist = np.bincount(sample.ravel(), minlength=256).astype(np.float64)
    levels = np.arange(256)
    below, above = hist[: int(thresh) + 1], hist[int(thresh) + 1 :]
    if below.sum() == 0 or above.sum() == 0:
        return None
    dark_mean = (below * levels[: len(below)]).sum() / below.sum()
    light_mean = (above * levels[len(below) :]).sum() / above.sum()
    # Otsu always splits; a frame without a plate has no clearly darker class.
    return float(thresh) if light_mean - dark_mean >= min_contrast else None


def _regions(binary: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """Outer outlines of the regions of ``binary`` with their area, largest first.

    Holes larger than a quarter of their region are taken out of its area (a dark ring around
    a light table is not a plate-sized dark region); small holes (a lamp's hot spot, the ball,
    a mark on the plate) are not.
    """
    contours, hierarchy = cv2.findContours(binary, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if hierarchy is None:
        return []
    links = hierarchy[0]  # next, previous, first child, parent
    regions = []
    for i, contour in enumerate(contours):
        if links[i][3] != -1:
            continue  # a hole
        outer = cv2.contourArea(contour)
        area = outer
        child = links[i][2]
        while child != -1:
            hole = cv2.contourArea(contours[child])
            if hole > 0.25 * outer:
                area -= hole
            child = links[child][0]
        regions.append((contour, area))
    return sorted(regions, key=lambda r: r[1], reverse=True)


def _border_fraction(contour: np.ndarray, shape_hw) -> float:
    """The fraction of the frame's border that the region's outline runs along."""
    h, w = shape_hw
    pts = contour.reshape(-1, 2)
    on = (pts[:, 0] <= 0) | (pts[:, 1] <= 0) | (pts[:, 0] >= w - 1) | (pts[:, 1] >= h - 1)
    return float(on.sum()) / (2.0 * (w + h))


def _plausible(corners: np.ndarray, shape_hw) -> bool:
    """A plate's corners lie inside the frame (not on its edge: that is a plate cut by the
    frame, or a patch of table) and make a convex quadrilateral with corner
    angles a plate seen from above can have (50-130 degrees) and no side under a third of
    its opposite side."""
    h, w = shape_hw
    if not np.all((corners > 1.5) & (corners < np.array([w, h]) - 2.5)):
        return False
    sides = cyclic_next(corners) - corners
    lengths = np.hypot(sides[:, 0], sides[:, 1])
    if lengths.min() <= 0 or np.any(
        np.maximum(lengths, cyclic_opposite(lengths))
        > 3 * np.minimum(lengths, cyclic_opposite(lengths))
    ):
        return False
    prev = -cyclic_prev(sides)
    cos = (sides * prev).sum(axis=1) / (lengths * cyclic_prev(lengths))
    cross = sides[:, 0] * prev[:, 1] - sides[:, 1] * prev[:, 0]
    convex = np.all(cross > 0) or np.all(cross < 0)
    return bool(convex and np.all(np.abs(cos) < np.cos(np.radians(50))))


def _fit_region(contour, area, shape: str, undistort) -> np.ndarray | None:
    """Corners (TL, TR, BR, BL) of a plate whose outline is ``contour``, or None."""
    step = 3  # the fit reads every third outline pixel
    if undistort is not None:
        # Only the pixels the fit reads are corrected (a third of the outline's points).
        contour = undistort(contour.reshape(-1, 2)[::step].astype(np.float64))
        contour = contour.astype(np.float32).reshape(-1, 1, 2)
        area = cv2.contourArea(contour)
        step = 1
    hull = cv2.convexHull(contour)
    if shape == "round":
        if len(contour) < 5:
            return None
        ellipse = cv2.fitEllipse(hull)
        (_, _), (d1, d2), _ = ellipse
        if area < 0.8 * np.pi * d1 * d2 / 4:
            return None  # not an ellipse
        return order_corners(_ellipse_square(_refine_ellipse(contour, ellipse)))
    rough = _quad_from_hull(hull, contour, max(1, 4 * step // 3))
    if rough is None or area < 0.85 * cv2.contourArea(rough.astype(np.float32)):
        return None
    return order_corners(_refine_quad(contour, order_corners(rough), step=step))


def find_plate(
    gray: np.ndarray,
    *,
    shape: str = "rectangle",
    dark_threshold: float | None = None,
    min_area_fraction: float = 0.05,
    polarity: str = "auto",
    undistort=None,
) -> PlateFit | None:
    """Find the plate in a greyscale frame, or None if no plate-sized region fits its shape.

    The frame is split at one grey level (Otsu's, unless given) into darker and lighter
    pixels; the plate is the largest region of either class that fits its shape (a convex
    quadrilateral or an ellipse) and is not the table (a region along much of the frame's
    border). So a black plate on a light table and a white, translucent or light-grey plate on
    a darker table are both found; a hand, a stick or a lamp's hot spot over part of the plate
    bites into its region but not into its convex outline.

    Parameters
    ----------
    gray : 8-bit greyscale frame.
    shape : "rectangle" (a quadrilateral) or "round" (an ellipse).
    dark_threshold : grey level between plate and table; None picks it per frame (Otsu).
    min_area_fraction : smallest plate, as a fraction of the frame's area.
    polarity : "dark" (plate darker than the table), "light", or "auto" (either).
    undistort : optional function taking N x 2 pixel points to lens-corrected pixels; the
        outline is corrected before it is fitted, so the corners come out corrected.
    """
    if polarity not in ("auto", "dark", "light"):
        raise ValueError(f"polarity must be auto, dark or light, got {polarity!r}")
    if dark_threshold is None:
        dark_threshold = otsu_dark_threshold(gray)
        if dark_threshold is None:
            return None
    thresh, dark = cv2.threshold(gray, dark_threshold, 255, cv2.THRESH_BINARY_INV)
    min_area = min_area_fraction * gray.shape[0] * gray.shape[1]
    # The dark class first; the light one (a light plate on a darker table) only when the
    # largest dark region is the table itself (along the frame's border) or no dark plate fits.
    classes = [c for c in ("dark", "light") if polarity in ("auto", c)]
    best: tuple[float, np.ndarray, bool] | None = None
    dark_inside = False
    for kind in classes:
        light = kind == "light"
        if light and best is not None and dark_inside:
            break
        binary = cv2.bitwise_not(dark) if light else dark
        regions = _regions(binary)
        if not light:
            dark_inside = bool(regions) and _border_fraction(regions[0][0], gray.shape) <= 0.05
        for contour, area in regions[:3]:
            if area < min_area or (best is not None and area <= best[0]):
                break
            if _border_fraction(contour, gray.shape) > 0.05:
                continue  # the table (or a plate too big for the frame)
            corners = _fit_region(contour, area, shape, undistort)
            if corners is not None and _plausible(corners, gray.shape):
                best = (area, corners, light)
                break
    if best is None:
        return None
    return PlateFit(best[1], float(thresh), best[2])


class PlateSmoother:
    """Exponential smoothing of the plate's corners over frames, so the mapping does not jitter.

    Small changes (under ``snap_px``) are blended with weight ``1 - smoothing``; a larger jump
    means the plate really moved and is taken at once.
    """

    def __init__(self, smoothing: float = 0.6, snap_px: float = 3.0):
        self.smoothing = smoothing
        self.snap_px = snap_px
        self.corners: np.ndarray | None = None

    def update(self, corners: np.ndarray) -> np.ndarray:
        corners = np.asarray(corners, dtype=np.float64)
        if self.corners is None or np.max(np.abs(corners - self.corners)) > self.snap_px:
            self.corners = corners.copy()
        else:
            self.corners = self.smoothing * self.corners + (1 - self.smoothing) * corners
        return self.corners

    def reset(self) -> None:
        self.corners = None


def camera_position_mm(h_img_to_mm: np.ndarray, focal_px: float, image_size) -> np.ndarray:
    """The camera's centre in plate coordinates (x, y, height above the plate), in mm.

    Decomposes the plate-to-image homography with a pinhole camera of focal length
    ``focal_px`` and its principal point at the image centre (``image_size`` = (width, height)).
    """
    w, h = image_size
    k = np.array([[focal_px, 0, (w - 1) / 2], [0, focal_px, (h - 1) / 2], [0, 0, 1.0]])
    g = np.linalg.inv(k) @ np.linalg.inv(h_img_to_mm)
    scale = 2.0 / (np.linalg.norm(g[:, 0]) + np.linalg.norm(g[:, 1]))
    if g[2, 2] < 0:
        scale = -scale  # the plate lies in front of the camera
    r1, r2, t = g[:, 0] * scale, g[:, 1] * scale, g[:, 2] * scale
    rot = np.column_stack([r1, r2, np.cross(r1, r2)])
    u, _, vt = np.linalg.svd(rot)  # nearest true rotation
    rot = u @ vt
    return -rot.T @ t


def ball_on_plate_mm(seen_mm: ArrayLike, camera_mm: np.ndarray, ball_radius_mm: float):
    """Correct the parallax of a ball's centre one radius above the plate.

    ``seen_mm`` is where the ray from the camera through the ball's centre meets the plate;
    the ball touches the plate below its centre, at the same fraction of the way from the
    camera's foot as the centre is down from the camera.
    """
    foot = camera_mm[:2]
    return foot + (np.asarray(seen_mm) - foot) * (camera_mm[2] - ball_radius_mm) / camera_mm[2]


def circle_pose(corners_px, radius_mm: float, focal_px: float, image_size, turn, tilt_deg):
    """A round plate's pose from its outline and its tilt: the homography from lens-corrected
    pixels to plate millimetres along the tilted plate's own axes, and the camera's centre in
    those plate coordinates (x, y, height above the plate).

    ``corners_px`` are the inscribed square's corners as :func:`_ellipse_square` gives them
    (lens-corrected pixels): they fix the ellipse, the image of the plate's rim, which fits the
    plate tilted either way. ``tilt_deg`` = (roll, pitch) of the plate in the platform's axes
    (R = Ry(pitch)·Rx(roll)) says which: the image is turned (a rotation about the camera's
    centre, a homography) until the plate faces the camera, where its rim is a circle whose
    centre is the plate's and whose size gives its distance. A pinhole camera of focal length
    ``focal_px``, principal point at the centre of ``image_size`` = (width, height), looking
    straight down the platform's axis; ``turn`` is its orientation (platform = turn @ image
    axes, see ``orientation_matrix``). A tilt off by δ moves the result by about
    (r² / h + ball radius) · δ (under 0.5 mm for 0.5° on a 300 mm plate 700 mm away).
    """
    corners = np.asarray(corners_px, np.float64)
    c = corners.mean(axis=0)
    dirs = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]]) / np.sqrt(2)
    a_t, *_ = np.linalg.lstsq(dirs, corners - c, rcond=None)  # corners - c = dirs @ A^T
    m = np.linalg.inv(a_t.T @ a_t)  # the ellipse: (p - c)^T m (p - c) = 1
    conic = np.block([[m, (-m @ c)[:, None]], [(-m @ c)[None, :], np.array([[c @ m @ c - 1]])]])
    w, h = image_size
    k = np.array([[focal_px, 0, (w - 1) / 2], [0, focal_px, (h - 1) / 2], [0, 0, 1.0]])
    # camera axes (x right, y down, z forward) -> platform axes (z up)
    to_platform = np.zeros((3, 3))
    to_platform[:2, :2] = np.asarray(turn, np.float64) @ np.diag([1.0, -1.0])
    to_platform[2, 2] = -1.0
    roll, pitch = np.radians(tilt_deg[0]), np.radians(tilt_deg[1])
    cr, sr, cp, sp = np.cos(roll), np.sin(roll), np.cos(pitch), np.sin(pitch)
    # the plate's axes (columns: x, y, its normal away from the camera) in camera axes
    plate = to_platform.T @ np.array(
        [[cp, sp * sr, -sp * cr], [0.0, cr, sr], [-sp, cp * sr, -cp * cr]]
    )
    # a virtual camera looking along the plate's normal: rays X = plate @ Y
    g = k @ plate.T @ np.linalg.inv(k)  # image -> that camera's image
    gi = np.linalg.inv(g)
    front = gi.T @ conic @ gi
    front = front / -front[2, 2] if front[2, 2] < 0 else front / front[2, 2]
    q = front[:2, :2]
    centre_px = np.linalg.solve(q, -front[:2, 2])
    rhs = centre_px @ q @ centre_px - front[2, 2]
    rho = np.sqrt(rhs / np.sqrt(np.linalg.det(q)))  # the circle's radius (geometric mean), px
    depth = focal_px * radius_mm / rho
    centre = plate @ (depth * np.linalg.inv(k) @ np.array([*centre_px, 1.0]))
    ex, ey, ez = plate.T
    h_px_to_mm = np.linalg.inv(k @ np.column_stack([ex, ey, centre]))
    camera = np.array([-(ex @ centre), -(ey @ centre), ez @ centre])
    return h_px_to_mm / h_px_to_mm[2, 2], camera
