"""The plate: find its dark outline, order its corners, map image pixels to plate millimetres.

The seed painted the plate black to stop reflections, so the plate is the largest dark region
on a lighter table. A rectangular plate's outline is the largest dark quadrilateral; its sides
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


@dataclass(frozen=True)
class PlateFit:
    """A plate found in (or given for) one frame: corners TL, TR, BR, BL in pixels."""

    corners_px: np.ndarray  # 4x2 float
    dark_threshold: float  # grey level between plate and table (for the moved-plate check)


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
    return np.roll(pts, -start, axis=0)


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
    ab = np.roll(poly, -1, axis=0) - a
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


def _quad_from_hull(hull: np.ndarray, contour: np.ndarray) -> np.ndarray | None:
    """Four rough corners of a plate's convex outline, or None if it is not a quadrilateral.

    A ball on the plate's edge either bulges a side (its dark, shaded rim) or cuts a corner
    off. While more than four vertices remain, each way to lose one (drop a vertex, or extend
    the neighbours of a short edge to where they meet) is tried, and the one whose sides run
    along the most outline pixels is kept.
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
    pts = contour.reshape(-1, 2)[::4].astype(np.float64)
    while len(poly) > 4:
        options = [np.delete(poly, i, axis=0) for i in range(len(poly))]
        options += [q for i in range(len(poly)) if (q := _collapse(poly, i)) is not None]
        poly = max(options, key=lambda c: _support(c, pts))
    return poly


def _refine_quad(contour: np.ndarray, rough: np.ndarray, iterations: int = 4) -> np.ndarray:
    """Corners as intersections of lines fitted to each side's outline pixels.

    Each side's line is a least-squares fit to the outline pixels near the middle of the
    current side; a few rounds converge even when a rough corner was pulled off by a ball at
    the plate's corner. The four sides are fitted at once.
    """
    pts = contour.reshape(-1, 2)[::2].astype(np.float64)  # every other pixel is plenty
    inside = pts.mean(axis=0)
    sq = np.column_stack([pts[:, 0] ** 2, pts[:, 0] * pts[:, 1], pts[:, 1] ** 2])
    corners = rough
    for k in range(iterations):
        ab = np.roll(corners, -1, axis=0) - corners
        length = np.hypot(ab[:, 0], ab[:, 1])
        normal = np.column_stack([-ab[:, 1], ab[:, 0]]) / length[:, None]
        # N x 4: position along each side (0..1) and distance from it.
        t = (pts @ ab.T - (corners * ab).sum(axis=1)) / (length * length)
        dist = np.abs(pts @ normal.T - (corners * normal).sum(axis=1))
        # The first round takes pixels near the rough sides; later ones only the edge itself,
        # so a ball's bulge or bite on a side does not pull the line.
        band = np.maximum(3.0, 0.03 * length) if k == 0 else np.full(4, 1.5)
        sel = ((t > 0.12) & (t < 0.88) & (dist < band)).astype(np.float64).T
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
        p = np.cross(np.roll(lines, 1, axis=0), lines)  # corner i = side i-1 x side i
        if np.abs(p[:, 2]).min() < 1e-9:
            return corners
        new = p[:, :2] / p[:, 2:3]
        moved = np.abs(new - corners).max()
        corners = new
        if k > 0 and moved < 0.3:
            break  # the same pixels would be chosen again
    return corners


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


def _dark_regions(dark: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """Outer outlines of the dark regions with their dark area (holes taken out: a dark ring
    around a light table is not a plate-sized dark region), largest first."""
    contours, hierarchy = cv2.findContours(dark, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_NONE)
    if hierarchy is None:
        return []
    links = hierarchy[0]  # next, previous, first child, parent
    regions = []
    for i, contour in enumerate(contours):
        if links[i][3] != -1:
            continue  # a hole
        area = cv2.contourArea(contour)
        child = links[i][2]
        while child != -1:
            area -= cv2.contourArea(contours[child])
            child = links[child][0]
        regions.append((contour, area))
    return sorted(regions, key=lambda r: r[1], reverse=True)


def find_plate(
    gray: np.ndarray,
    *,
    shape: str = "rectangle",
    dark_threshold: float | None = None,
    min_area_fraction: float = 0.05,
) -> PlateFit | None:
    """Find the plate in a greyscale frame, or None if there is no dark plate-sized region.

    Parameters
    ----------
    gray : 8-bit greyscale frame.
    shape : "rectangle" (largest dark quadrilateral) or "round" (largest dark ellipse).
    dark_threshold : grey level below which a pixel is plate; None picks it per frame (Otsu).
    min_area_fraction : smallest plate, as a fraction of the frame's area.
    """
    if dark_threshold is None:
        dark_threshold = otsu_dark_threshold(gray)
        if dark_threshold is None:
            return None
    thresh, dark = cv2.threshold(gray, dark_threshold, 255, cv2.THRESH_BINARY_INV)
    min_area = min_area_fraction * gray.shape[0] * gray.shape[1]
    for contour, area in _dark_regions(dark)[:3]:
        if area < min_area:
            break
        hull = cv2.convexHull(contour)
        if shape == "round":
            if len(contour) < 5:
                continue
            ellipse = cv2.fitEllipse(hull)
            (_, _), (d1, d2), _ = ellipse
            if area < 0.8 * np.pi * d1 * d2 / 4:
                continue  # not an ellipse
            return PlateFit(order_corners(_ellipse_square(ellipse)), float(thresh))
        rough = _quad_from_hull(hull, contour)
        if rough is None or area < 0.85 * cv2.contourArea(rough.astype(np.float32)):
            continue
        rough = order_corners(rough)
        return PlateFit(order_corners(_refine_quad(contour, rough)), float(thresh))
    return None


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
