"""The seed's vision pipeline: blur, HSV, colour mask, plate ROI, grey, contours, centroid.

:class:`VisionPipeline` keeps a little state between frames to be fast: the plate is re-detected
only every few frames or when probes on its edges say it moved, and while the ball is tracked
only a window around its last position is processed. Otherwise (the first frame, a lost ball)
the plate is searched at half resolution first and the seed's stages run at full resolution
around the likeliest blobs. ``keep_stages`` runs every stage over the whole frame instead.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, fields
from typing import cast

import cv2
import numpy as np

from stewart_gui.core.vision.hsv import HsvRange
from stewart_gui.core.vision.plate import (
    PlateFit,
    PlateSmoother,
    apply_homography,
    ball_on_plate_mm,
    camera_position_mm,
    find_plate,
    homography,
    order_corners,
    plate_corners_mm,
)

STAGES = ("raw", "blurred", "hsv", "mask", "roi", "gray", "contours")
PLATE_SHAPES = ("rectangle", "round")

#: probes this far (px) inside and outside each plate edge tell whether the plate moved
_PROBE_PX = 4.0
#: the plate is re-detected within its last bounding box grown by this much (px)
_NEAR_PX = 24
#: below this expected ball radius (px) the coarse half-resolution search is skipped
_COARSE_MIN_RADIUS_PX = 8.0


@dataclass
class VisionConfig:
    """Settings of the pipeline; plain data (``to_dict`` / ``from_dict`` round-trip as JSON).

    Parameters
    ----------
    ball : the ball's colour range (learned by clicking, see ``hsv_range_from_click``).
    ball_diameter_mm : the ball's real size; with the plate's scale it sets the expected area.
    plate_width_mm, plate_height_mm : the plate's real size (a round plate: width = diameter).
    plate_shape : "rectangle" or "round". A round plate is found as the largest dark ellipse,
        which maps exactly only while the plate is level: an ellipse alone cannot tell which
        way the plate tilts (about 5 mm of error at 6° of tilt). Click its outline
        (``plate_corners_px``) for a tilting round plate.
    plate_corners_px : a fixed, manually clicked outline (four (x, y) corners, any order; for a
        round plate the square inscribed in it); None detects the plate in every few frames.
    plate_dark_threshold : grey level under which a pixel is plate; None chooses it (Otsu).
    camera_focal_px : the camera's focal length in pixels (width / 2 / tan(horizontal FOV / 2));
        when given, the camera's position is recovered from the plate's homography and the
        parallax of the ball's centre (one radius above the plate) is corrected. Without it the
        error grows with the ball's distance from the camera's foot (about r/h of it).
    blur_kernel_px : Gaussian blur kernel (odd).
    min_circularity : 4πA/P² below which a blob is not a ball.
    min_area_ratio, max_area_ratio : blob area over the ball's expected area, accepted range.
    tracking : process only a window around the last ball position when possible.
    plate_redetect_every : frames between plate detections while tracking.
    plate_smoothing : weight of the previous corners when a new detection barely moved.
    """

    ball: HsvRange = field(default_factory=HsvRange)
    ball_diameter_mm: float = 40.0
    plate_width_mm: float = 300.0
    plate_height_mm: float = 300.0
    plate_shape: str = "rectangle"
    plate_corners_px: tuple[tuple[float, float], ...] | None = None
    plate_dark_threshold: int | None = None
    camera_focal_px: float | None = None
    blur_kernel_px: int = 5
    min_circularity: float = 0.6
    min_area_ratio: float = 0.2
    max_area_ratio: float = 3.0
    tracking: bool = True
    plate_redetect_every: int = 5
    plate_smoothing: float = 0.6

    def __post_init__(self) -> None:
        if self.plate_shape not in PLATE_SHAPES:
            raise ValueError(f"plate_shape must be one of {PLATE_SHAPES}, got {self.plate_shape!r}")
        sizes = (self.ball_diameter_mm, self.plate_width_mm, self.plate_height_mm)
        if not all(math.isfinite(v) and v > 0 for v in sizes):  # NaN passes a plain <= 0
            raise ValueError("ball and plate sizes must be positive (mm)")
        if self.blur_kernel_px < 1 or self.blur_kernel_px % 2 == 0:
            raise ValueError(f"blur_kernel_px must be odd and positive, got {self.blur_kernel_px}")
        if self.plate_corners_px is not None:
            corners = tuple(tuple(float(c) for c in p) for p in self.plate_corners_px)
            if (
                len(corners) != 4
                or any(len(p) != 2 for p in corners)
                or not all(math.isfinite(c) for p in corners for c in p)
            ):
                raise ValueError("plate_corners_px must be four finite (x, y) points")
            self.plate_corners_px = cast("tuple[tuple[float, float], ...]", corners)
        if self.camera_focal_px is not None and not (
            math.isfinite(self.camera_focal_px) and self.camera_focal_px > 0
        ):
            raise ValueError("camera_focal_px must be positive")

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ball"] = self.ball.to_dict()
        if self.plate_corners_px is not None:
            d["plate_corners_px"] = [list(p) for p in self.plate_corners_px]
        return d

    @classmethod
    def from_dict(cls, data: dict) -> VisionConfig:
        """Build from a dict (as saved); unknown keys are ignored, bad values raise ValueError."""
        known = {f.name for f in fields(cls)}
        kwargs = {k: v for k, v in data.items() if k in known}
        if "ball" in kwargs:
            kwargs["ball"] = HsvRange.from_dict(kwargs["ball"])
        try:
            return cls(**kwargs)
        except TypeError as exc:
            raise ValueError(f"bad vision settings: {exc}") from None


@dataclass
class Detection:
    """What the pipeline saw in one frame.

    ``ball_px`` is the sub-pixel centroid, ``ball_mm`` the ball on the plate (+x toward the
    image's right, +y toward its top, origin at the plate centre), None when not found.
    ``homography`` maps image pixels to plate mm. ``status`` is "ok", "no plate" or "no ball".
    ``timings_ms`` holds each stage's time; ``stages`` the stage images when asked for.
    """

    ball_px: tuple[float, float] | None = None
    ball_mm: tuple[float, float] | None = None
    ball_radius_px: float | None = None
    plate_corners_px: np.ndarray | None = None
    plate_center_px: tuple[float, float] | None = None
    confidence: float = 0.0
    timings_ms: dict[str, float] = field(default_factory=dict)
    stages: dict[str, np.ndarray] = field(default_factory=dict)
    homography: np.ndarray | None = None
    plate_outline_px: np.ndarray | None = None  # N x 2 polygon (an ellipse for a round plate)
    status: str = "no plate"
    tracked: bool = False

    def to_dict(self, decimals: int = 3) -> dict:
        """The detection as plain, JSON-able data (no images, no homography)."""

        def pair(p):
            return (
                None if p is None else [round(float(p[0]), decimals), round(float(p[1]), decimals)]
            )

        corners = self.plate_corners_px
        return {
            "status": self.status,
            "ball_px": pair(self.ball_px),
            "ball_mm": pair(self.ball_mm),
            "ball_radius_px": None
            if self.ball_radius_px is None
            else round(self.ball_radius_px, decimals),
            "confidence": round(self.confidence, decimals),
            "tracked": self.tracked,
            "plate_corners_px": None if corners is None else [pair(c) for c in corners],
            "plate_center_px": pair(self.plate_center_px),
        }

    def mm_to_px(self, x_mm: float, y_mm: float) -> tuple[float, float] | None:
        """Where a plate point appears in the image (None without a plate)."""
        if self.homography is None:
            return None
        u, v = apply_homography(np.linalg.inv(self.homography), [(x_mm, y_mm)])[0]
        return float(u), float(v)


@dataclass
class _Plate:
    corners_px: np.ndarray
    outline_px: np.ndarray
    homography: np.ndarray
    center_px: tuple[float, float]
    px_per_mm: float
    camera_mm: np.ndarray | None  # camera centre in plate coordinates, if the focal is known
    mask: np.ndarray  # plate plus a margin, 255 inside
    mask_half: np.ndarray  # the mask over bbox at half resolution (for the coarse search)
    probes: tuple[np.ndarray, np.ndarray, np.ndarray]  # x, y, and whether inside the plate
    bbox: tuple[int, int, int, int]  # x0, y0, x1, y1 of the mask
    dark_threshold: float | None


@dataclass
class _Ball:
    center: tuple[float, float]
    radius_px: float
    confidence: float
    contour: np.ndarray


class _Timer:
    def __init__(self, timings: dict[str, float]):
        self.timings = timings
        self.t = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = self.timings.get(name, 0.0) + (now - self.t) * 1e3
        self.t = now


class VisionPipeline:
    """Find the plate and the ball in BGR frames (see the module docstring).

    One pipeline follows one video stream; call :meth:`reset` when the stream changes, and
    :meth:`set_config` (between frames, from the thread that calls :meth:`process`) to change
    the settings.
    """

    def __init__(self, config: VisionConfig | None = None):
        self.set_config(config or VisionConfig())

    def set_config(self, config: VisionConfig) -> None:
        """Use new settings from the next frame on (the plate and ball are searched afresh)."""
        self.config = config
        self._smoother = PlateSmoother(config.plate_smoothing)
        self.reset()

    def reset(self) -> None:
        """Forget the plate and the ball (the next frame is a full search)."""
        self._plate: _Plate | None = None
        self._plate_age = 0
        self._last_ball: tuple[float, float] | None = None
        self._last_step_px = 0.0
        self._smoother.reset()

    # -- plate -----------------------------------------------------------------------------

    def _make_plate(self, corners: np.ndarray, shape_hw, dark_threshold) -> _Plate:
        cfg = self.config
        mm = plate_corners_mm(cfg.plate_width_mm, cfg.plate_height_mm, cfg.plate_shape)
        h = homography(corners, mm)
        if cfg.plate_shape == "round":
            t = np.linspace(0, 2 * np.pi, 72, endpoint=False)
            outline_mm = np.column_stack([np.cos(t), np.sin(t)]) * cfg.plate_width_mm / 2
        else:
            outline_mm = mm
        inv = np.linalg.inv(h)
        outline = apply_homography(inv, outline_mm)
        center = apply_homography(inv, [(0.0, 0.0)])[0]
        area_px = cv2.contourArea(outline.astype(np.float32))
        area_mm = cv2.contourArea(outline_mm.astype(np.float32))
        px_per_mm = float(np.sqrt(area_px / area_mm))
        camera = None
        if cfg.camera_focal_px is not None:
            camera = camera_position_mm(h, cfg.camera_focal_px, shape_hw[::-1])
            if not camera[2] > cfg.ball_diameter_mm:
                camera = None  # a degenerate outline; no parallax correction
        # The ROI is the outline grown by most of a ball radius: the ball's image overhangs
        # the plate's outline near the edges (its centre is above the plate).
        margin = max(2.0, 0.8 * self._expected_radius_px(px_per_mm, camera))
        edges = np.roll(outline, -1, axis=0) - outline
        normal = np.column_stack([-edges[:, 1], edges[:, 0]])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        inradius = np.abs(((center - outline) * normal).sum(axis=1)).min()
        roi = center + (outline - center) * (1 + margin / inradius)
        mask = np.zeros(shape_hw, np.uint8)
        cv2.fillPoly(mask, [np.round(roi).astype(np.int32)], 255)
        rows, cols = shape_hw
        x0, y0 = np.floor(roi.min(axis=0)).astype(int) - 1
        x1, y1 = np.ceil(roi.max(axis=0)).astype(int) + 2
        bbox = (max(0, int(x0)), max(0, int(y0)), min(cols, int(x1)), min(rows, int(y1)))
        bw, bh = bbox[2] - bbox[0], bbox[3] - bbox[1]
        # Exactly half (a last odd row or column is left out of the coarse search).
        mask_half = cv2.resize(
            mask[bbox[1] : bbox[1] + bh // 2 * 2, bbox[0] : bbox[0] + bw // 2 * 2],
            (bw // 2, bh // 2),
            interpolation=cv2.INTER_NEAREST,
        )
        mids = (corners + np.roll(corners, -1, axis=0)) / 2
        normals = center - mids
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)

        # Pixels just inside and just outside each edge's middle (those in the frame).
        points = np.round(np.vstack([mids + _PROBE_PX * normals, mids - _PROBE_PX * normals]))
        inside = np.arange(8) < 4
        ok = (
            (points[:, 0] >= 0)
            & (points[:, 0] < cols)
            & (points[:, 1] >= 0)
            & (points[:, 1] < rows)
        )
        xs, ys = points[ok].astype(np.intp).T
        return _Plate(
            corners,
            outline,
            h,
            (float(center[0]), float(center[1])),
            px_per_mm,
            camera,
            mask,
            mask_half,
            (xs, ys, inside[ok]),
            bbox,
            dark_threshold,
        )

    def _expected_radius_px(self, px_per_mm: float, camera_mm: np.ndarray | None) -> float:
        r_mm = self.config.ball_diameter_mm / 2
        # The ball's centre is nearer the camera than the plate is, so it looks bigger.
        parallax = 1.0 if camera_mm is None else camera_mm[2] / (camera_mm[2] - r_mm)
        return r_mm * px_per_mm * parallax

    def _plate_moved(self, frame: np.ndarray) -> bool:
        """Probe just inside and outside each edge's middle: still dark inside, light out?"""
        plate = self._plate
        assert plate is not None
        xs, ys, inside = plate.probes
        grey = frame[ys, xs].astype(np.float32) @ np.array([0.114, 0.587, 0.299], np.float32)
        return bool(np.any((grey < plate.dark_threshold) != inside))

    def _update_plate(self, frame: np.ndarray, timer: _Timer) -> None:
        cfg = self.config
        if cfg.plate_corners_px is not None:
            if self._plate is None or self._plate.mask.shape != frame.shape[:2]:
                corners = order_corners(np.array(cfg.plate_corners_px))
                self._plate = self._make_plate(corners, frame.shape[:2], None)
            return
        due = (
            self._plate is None
            or not cfg.tracking
            or self._plate_age >= cfg.plate_redetect_every
            or self._plate.mask.shape != frame.shape[:2]
            or self._plate_moved(frame)
        )
        if not due:
            self._plate_age += 1
            timer.lap("plate")
            return
        fit = self._find_plate_near(frame) if self._plate is not None else None
        if fit is None:
            gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            fit = find_plate(gray, shape=cfg.plate_shape, dark_threshold=cfg.plate_dark_threshold)
        self._plate_age = 0
        if fit is None:
            self._plate = None
            self._smoother.reset()
        else:
            corners = self._smoother.update(fit.corners_px)
            self._plate = self._make_plate(corners, frame.shape[:2], fit.dark_threshold)
        timer.lap("plate")

    def _find_plate_near(self, frame: np.ndarray) -> PlateFit | None:
        """Re-detect the plate around where it was (cheaper than the whole frame); None if it
        is not wholly inside that region any more."""
        rows, cols = frame.shape[:2]
        assert self._plate is not None
        x0, y0, x1, y1 = self._plate.bbox
        x0, y0 = max(0, x0 - _NEAR_PX), max(0, y0 - _NEAR_PX)
        x1, y1 = min(cols, x1 + _NEAR_PX), min(rows, y1 + _NEAR_PX)
        gray = cv2.cvtColor(frame[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY)
        fit = find_plate(
            gray, shape=self.config.plate_shape, dark_threshold=self.config.plate_dark_threshold
        )
        if fit is None:
            return None
        c = fit.corners_px
        w, h = x1 - x0, y1 - y0
        # A corner at the crop's edge (where that is not the frame's edge) means a cut plate.
        cut = (
            ((c[:, 0] < 3) & (x0 > 0))
            | ((c[:, 0] > w - 4) & (x1 < cols))
            | ((c[:, 1] < 3) & (y0 > 0))
            | ((c[:, 1] > h - 4) & (y1 < rows))
        )
        if cut.any():
            return None
        return PlateFit(c + np.array([x0, y0]), fit.dark_threshold)

    # -- ball ------------------------------------------------------------------------------

    def _window(self) -> tuple[int, int, int, int] | None:
        """The tracking window around the last ball position, or None (search the plate)."""
        plate = self._plate
        assert plate is not None
        full = plate.bbox
        if not self.config.tracking or self._last_ball is None:
            return None
        r = self._expected_radius_px(plate.px_per_mm, plate.camera_mm)
        half = 3.0 * r + 1.5 * self._last_step_px + 4
        x, y = self._last_ball
        x0, y0 = max(full[0], int(x - half)), max(full[1], int(y - half))
        x1, y1 = min(full[2], int(x + half) + 1), min(full[3], int(y + half) + 1)
        return (x0, y0, x1, y1) if x1 > x0 and y1 > y0 else None

    def _find_ball(self, frame, window, keep_stages, timer, stages) -> _Ball | None:
        cfg = self.config
        x0, y0, x1, y1 = window
        crop = frame[y0:y1, x0:x1]
        k = cfg.blur_kernel_px
        blurred = cv2.GaussianBlur(crop, (k, k), 0) if k > 1 else crop
        timer.lap("blur")
        hsv = cv2.cvtColor(blurred, cv2.COLOR_BGR2HSV)
        timer.lap("hsv")
        mask = cfg.ball.mask(hsv)
        timer.lap("mask")
        assert self._plate is not None
        in_plate = cv2.bitwise_and(mask, self._plate.mask[y0:y1, x0:x1])
        if keep_stages:
            # The seed's ROI and grey stages; the contours below come from the same pixels
            # (grey of the ROI is non-zero exactly where the ANDed mask is), so the fast path
            # skips these two images.
            roi = cv2.bitwise_and(blurred, blurred, mask=in_plate)
            stages.update(
                blurred=blurred,
                hsv=hsv,
                mask=mask,
                roi=roi,
                gray=cv2.cvtColor(roi, cv2.COLOR_BGR2GRAY),
            )
        timer.lap("roi")
        contours, _ = cv2.findContours(
            in_plate, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE, offset=(x0, y0)
        )
        best = self._best_candidate(contours, frame.shape[:2])
        timer.lap("contours")
        if keep_stages:
            stages["contours"] = self._draw_contours(frame, contours, best)
        return best

    def _search_plate(self, frame: np.ndarray, timer: _Timer) -> _Ball | None:
        """Look for the ball all over the plate: at half resolution first (averaging 2x2
        blocks blurs and halves in one pass), then with the seed's stages at full resolution
        around the few likely blobs."""
        cfg, plate = self.config, self._plate
        assert plate is not None
        r_exp = self._expected_radius_px(plate.px_per_mm, plate.camera_mm)
        if r_exp < _COARSE_MIN_RADIUS_PX:
            return self._find_ball(frame, plate.bbox, False, timer, {})
        x0, y0, x1, y1 = plate.bbox
        hh, hw = plate.mask_half.shape
        small = cv2.resize(
            frame[y0 : y0 + 2 * hh, x0 : x0 + 2 * hw], (hw, hh), interpolation=cv2.INTER_AREA
        )
        timer.lap("blur")
        hsv = cv2.cvtColor(small, cv2.COLOR_BGR2HSV)
        timer.lap("hsv")
        mask = cfg.ball.mask(hsv)
        timer.lap("mask")
        mask = cv2.bitwise_and(mask, plate.mask_half)
        timer.lap("roi")
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        a_small = np.pi * (r_exp / 2) ** 2
        blobs = []
        for c in contours:
            m = cv2.moments(c)
            area = m["m00"]
            # Generous bounds (half a ball at the frame's edge): only a shortlist for the fine
            # search, which applies the real area and circularity tests.
            if 0.5 * cfg.min_area_ratio * a_small <= area <= cfg.max_area_ratio * a_small:
                centre = (x0 + 2 * m["m10"] / area + 0.5, y0 + 2 * m["m01"] / area + 0.5)
                blobs.append((abs(np.log(area / a_small)), centre))
        timer.lap("contours")
        best = None
        half = 2 * r_exp + 6
        for _, (cx, cy) in sorted(blobs)[:3]:
            window = (
                max(x0, int(cx - half)),
                max(y0, int(cy - half)),
                min(x1, int(cx + half) + 1),
                min(y1, int(cy + half) + 1),
            )
            ball = self._find_ball(frame, window, False, timer, {})
            if ball is not None and not self._inside(ball, window, frame.shape[:2]):
                ball = self._find_ball(frame, plate.bbox, False, timer, {})  # bigger than thought
            if ball is not None and (best is None or ball.confidence > best.confidence):
                best = ball
        return best

    def _best_candidate(self, contours, shape_hw) -> _Ball | None:
        cfg = self.config
        assert self._plate is not None
        r_exp = self._expected_radius_px(self._plate.px_per_mm, self._plate.camera_mm)
        a_exp = np.pi * r_exp * r_exp
        h, w = shape_hw
        best: _Ball | None = None
        for c in contours:
            m = cv2.moments(c)
            area = m["m00"]
            if area < cfg.min_area_ratio * a_exp * 0.5 or area > cfg.max_area_ratio * a_exp:
                continue
            bx, by, bw, bh = cv2.boundingRect(c)
            on_edge = bx <= 0 or by <= 0 or bx + bw >= w or by + bh >= h
            if on_edge:
                ball = self._fit_cut_ball(c, shape_hw, r_exp)
            else:
                if area < cfg.min_area_ratio * a_exp:
                    continue
                perimeter = cv2.arcLength(c, True)
                circularity = 4 * np.pi * area / (perimeter * perimeter)
                if circularity < cfg.min_circularity:
                    continue
                # The contour runs through the rim pixels' centres: add half a pixel.
                radius = float(np.sqrt(area / np.pi) + 0.5)
                ratio = radius * radius / (r_exp * r_exp)
                conf = min(1.0, circularity / 0.85) * min(1.0, min(ratio, 1 / ratio) / 0.8)
                ball = _Ball((m["m10"] / area, m["m01"] / area), radius, conf, c)
            if ball is not None and (best is None or ball.confidence > best.confidence):
                best = ball
        return best

    def _fit_cut_ball(self, contour, shape_hw, r_exp) -> _Ball | None:
        """A ball cut by the frame's edge: fit a circle to the rim that is really its rim."""
        h, w = shape_hw
        pts = contour.reshape(-1, 2).astype(np.float64)
        rim = pts[(pts[:, 0] > 0) & (pts[:, 0] < w - 1) & (pts[:, 1] > 0) & (pts[:, 1] < h - 1)]
        if len(rim) < 8:
            return None
        # Algebraic (Kåsa) circle fit: x² + y² + D x + E y + F = 0.
        a = np.column_stack([rim, np.ones(len(rim))])
        b = -(rim**2).sum(axis=1)
        (d, e, f), *_ = np.linalg.lstsq(a, b, rcond=None)
        cx, cy = -d / 2, -e / 2
        r2 = cx * cx + cy * cy - f
        if r2 <= 0:
            return None
        fit_r = float(np.sqrt(r2))
        residual = np.sqrt(np.mean((np.hypot(rim[:, 0] - cx, rim[:, 1] - cy) - fit_r) ** 2))
        radius = fit_r + 0.5  # the rim pixels' centres lie half a pixel inside the edge
        if not (0.6 * r_exp < radius < 1.6 * r_exp) or residual > 0.15 * radius:
            return None
        visible = min(1.0, cv2.contourArea(contour) / (np.pi * radius * radius))
        return _Ball((float(cx), float(cy)), radius, 0.9 * visible, contour)

    def _draw_contours(self, frame, contours, best: _Ball | None) -> np.ndarray:
        out = frame.copy()
        assert self._plate is not None
        cv2.polylines(
            out,
            [np.round(self._plate.outline_px).astype(np.int32)],
            True,
            (255, 160, 0),
            1,
            cv2.LINE_AA,
        )
        cv2.drawContours(out, contours, -1, (0, 0, 255), 1)
        if best is not None:
            cv2.drawContours(out, [best.contour], -1, (0, 255, 0), 2)
            cx, cy = (round(v) for v in best.center)
            cv2.drawMarker(out, (cx, cy), (0, 255, 0), cv2.MARKER_CROSS, 12, 1)
        return out

    # -- the frame -------------------------------------------------------------------------

    def process(self, frame_bgr: np.ndarray, *, keep_stages: bool = False) -> Detection:
        """Find the plate and the ball in one BGR frame.

        With ``keep_stages`` the whole frame is processed and each stage's image is returned in
        ``Detection.stages`` (names in :data:`STAGES`).
        """
        if (
            not isinstance(frame_bgr, np.ndarray)
            or frame_bgr.ndim != 3
            or frame_bgr.shape[2] != 3
            or frame_bgr.dtype != np.uint8
        ):
            raise ValueError("expected an 8-bit BGR frame (height x width x 3)")
        timings: dict[str, float] = {}
        stages: dict[str, np.ndarray] = {}
        start = time.perf_counter()
        timer = _Timer(timings)
        if keep_stages:
            stages["raw"] = frame_bgr
        self._update_plate(frame_bgr, timer)
        plate = self._plate
        if plate is None:
            self._last_ball = None
            if keep_stages:
                self._stages_without_plate(frame_bgr, stages)
            timings["total"] = (time.perf_counter() - start) * 1e3
            return Detection(timings_ms=timings, stages=stages, status="no plate")

        h, w = frame_bgr.shape[:2]
        # Stage images cover the whole frame, for display; otherwise only the plate (or the
        # tracking window in it) is processed.
        window = (0, 0, w, h) if keep_stages else self._window()
        tracked = False
        if keep_stages:
            ball = self._find_ball(frame_bgr, window, True, timer, stages)
        elif window is None:
            ball = self._search_plate(frame_bgr, timer)
        else:
            ball = self._find_ball(frame_bgr, window, False, timer, stages)
            tracked = ball is not None and self._inside(ball, window, frame_bgr.shape[:2])
            if not tracked:  # lost, or left the window: search the whole plate
                ball = self._search_plate(frame_bgr, timer)
        det = Detection(
            plate_corners_px=plate.corners_px.copy(),
            plate_center_px=plate.center_px,
            homography=plate.homography,
            plate_outline_px=plate.outline_px.copy(),
            timings_ms=timings,
            stages=stages,
            status="no ball",
        )
        if ball is None:
            self._last_ball = None
            self._last_step_px = 0.0
        else:
            if self._last_ball is not None:
                self._last_step_px = float(
                    np.hypot(
                        ball.center[0] - self._last_ball[0], ball.center[1] - self._last_ball[1]
                    )
                )
            self._last_ball = ball.center
            x_mm, y_mm = apply_homography(plate.homography, [ball.center])[0]
            if plate.camera_mm is not None:
                x_mm, y_mm = ball_on_plate_mm(
                    (x_mm, y_mm), plate.camera_mm, self.config.ball_diameter_mm / 2
                )
            det.ball_px = (float(ball.center[0]), float(ball.center[1]))
            det.ball_mm = (float(x_mm), float(y_mm))
            det.ball_radius_px = ball.radius_px
            det.confidence = float(ball.confidence)
            det.status = "ok"
            det.tracked = tracked
        timings["total"] = (time.perf_counter() - start) * 1e3
        return det

    def blurred_hsv(self, frame: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The seed's first two stages on a whole frame: the configured blur, then HSV."""
        k = self.config.blur_kernel_px
        blurred = cv2.GaussianBlur(frame, (k, k), 0) if k > 1 else frame
        return blurred, cv2.cvtColor(blurred, cv2.COLOR_BGR2HSV)

    def colour_mask(self, frame: np.ndarray, hsv_range=None) -> np.ndarray:
        """Which pixels of the whole frame the ball's range (or ``hsv_range``) accepts, after
        the pipeline's own blur: what a calibration preview shows."""
        return (hsv_range or self.config.ball).mask(self.blurred_hsv(frame)[1])

    def _stages_without_plate(self, frame: np.ndarray, stages: dict) -> None:
        """Stage images when no plate was found: the colour mask still helps to calibrate;
        the ROI (the plate) is empty."""
        blurred, hsv = self.blurred_hsv(frame)
        stages.update(
            blurred=blurred,
            hsv=hsv,
            mask=self.config.ball.mask(hsv),
            roi=np.zeros_like(frame),
            gray=np.zeros(frame.shape[:2], np.uint8),
            contours=frame.copy(),
        )

    @staticmethod
    def _inside(ball: _Ball, window, shape_hw) -> bool:
        """True unless the ball touches a window edge that is not the frame's edge."""
        x0, y0, x1, y1 = window
        h, w = shape_hw
        bx, by, bw, bh = cv2.boundingRect(ball.contour)
        return not (
            (bx <= x0 and x0 > 0)
            or (by <= y0 and y0 > 0)
            or (bx + bw >= x1 and x1 < w)
            or (by + bh >= y1 and y1 < h)
        )
