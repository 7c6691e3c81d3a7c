"""The seed's vision pipeline: blur, HSV, colour mask, plate ROI, grey, contours, centroid.

:class:`VisionPipeline` keeps a little state between frames to be fast: the plate is re-detected
only every few frames or when probes on its edges say it moved, and while the ball is tracked
only a window around its last position is processed. Otherwise (the first frame, a lost ball)
the plate is searched at half resolution first and the seed's stages run at full resolution
around the likeliest blobs. ``keep_stages`` runs every stage over the whole frame instead.

When no plate is found (or none is given) the ball is still searched over the whole frame and
reported in pixels, with ``ball_mm`` None and the status "no plate" (the user is told to draw
the plate's outline or to use corner markers). The ball's centre is the circle through its rim:
a second, looser colour range around the blob takes in the rim pixels blurred with the
background (a moving ball), and rim points inside the circle (a lamp's highlight) are left out.

Optional: corner markers (:mod:`.markers`) instead of finding the plate's outline, a lens model
(:mod:`.lens`) that corrects the plate's corners and the ball's centre (points only), and the
camera's rotation and mirroring relative to the platform (:func:`orientation_matrix`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, fields
from typing import cast

import cv2
import numpy as np
from numpy.typing import ArrayLike

from stewart_gui.core.vision.hsv import HUE_MAX, HsvRange
from stewart_gui.core.vision.lens import LensModel
from stewart_gui.core.vision.markers import MarkerLayout, find_plate_markers
from stewart_gui.core.vision.plate import (
    PlateFit,
    PlateSmoother,
    apply_homography,
    ball_on_plate_mm,
    camera_position_mm,
    circle_pose,
    cyclic_next,
    find_plate,
    homography,
    order_corners,
    plate_corners_mm,
)
from stewart_gui.core.vision.rim import (
    BLURRED,
    COLOUR_TO_RIM,
    edge_circle,
    kasa,
    rim_circle,
    transition_circle,
)

STAGES = ("raw", "blurred", "hsv", "mask", "roi", "gray", "contours")
PLATE_SHAPES = ("rectangle", "round")
PLATE_POLARITIES = ("auto", "dark", "light")
ROTATIONS_DEG = (0, 90, 180, 270)
#: what the user is told when the plate cannot be found
PLATE_NOT_FOUND = "plate not found: draw its outline or use markers"

#: probes this far (px) inside and outside each plate edge tell whether the plate moved
_PROBE_PX = 4.0
#: the plate is re-detected within its last bounding box grown by this much (px)
_NEAR_PX = 24
#: below this expected ball radius (px) the coarse half-resolution search is skipped
_COARSE_MIN_RADIUS_PX = 8.0
#: a colour blob at least this solid (area / convex hull's) is a whole ball
_WHOLE_SOLIDITY = 0.97
#: directions of the rays that test a blob's rim for a sharp edge
_RAY_ANGLES = np.linspace(0, 2 * np.pi, 16, endpoint=False)
_RAY_COS, _RAY_SIN = np.cos(_RAY_ANGLES), np.sin(_RAY_ANGLES)


def orientation_matrix(rotation_deg: int, mirrored: bool) -> np.ndarray:
    """Image axes (+x right, +y up) to platform axes: a turn of ``rotation_deg``
    (counter-clockwise, a multiple of 90) after an optional mirror (image x -> -x)."""
    k = (int(rotation_deg) // 90) % 4
    c, s = ((1, 0), (0, 1), (-1, 0), (0, -1))[k]
    rot = np.array([[c, -s], [s, c]], np.float64)
    return rot @ np.diag([-1.0, 1.0]) if mirrored else rot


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
    plate_polarity : "dark" (plate darker than its table), "light", or "auto" (either).
    markers : find the plate from ArUco corner markers (:mod:`.markers`) instead of its outline.
    marker_mm, marker_inset_mm : the printed markers' size and their inset from the corners.
    camera_rotation_deg, camera_mirrored : how the camera is mounted relative to the platform:
        platform axes = R(rotation, counter-clockwise) @ mirror (x -> -x) @ image axes. The
        axis check (:mod:`.axes`) measures them.
    lens : the camera's lens model (see :mod:`.lens`), or None for an ideal lens.
    ball_radius_px : the ball's radius in pixels when no plate gives the scale (learned from
        the click); None accepts any round blob of the ball's colour.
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
    plate_polarity: str = "auto"
    markers: bool = False
    marker_mm: float = 30.0
    marker_inset_mm: float = 0.0
    camera_rotation_deg: int = 0
    camera_mirrored: bool = False
    lens: LensModel | None = None
    ball_radius_px: float | None = None

    def __post_init__(self) -> None:
        if self.plate_polarity not in PLATE_POLARITIES:
            raise ValueError(
                f"plate_polarity must be one of {PLATE_POLARITIES}, got {self.plate_polarity!r}"
            )
        if self.camera_rotation_deg not in ROTATIONS_DEG:
            raise ValueError(
                f"camera_rotation_deg must be one of {ROTATIONS_DEG}, got {self.camera_rotation_deg}"
            )
        self.camera_mirrored = bool(self.camera_mirrored)
        if isinstance(self.lens, dict):
            self.lens = LensModel.from_dict(self.lens)
        if self.markers:
            self.marker_layout()  # raises if the markers cannot fit
        if self.ball_radius_px is not None and not (
            math.isfinite(self.ball_radius_px) and self.ball_radius_px > 0
        ):
            raise ValueError("ball_radius_px must be positive")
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

    def marker_layout(self) -> MarkerLayout:
        """Where the corner markers sit on this plate."""
        return MarkerLayout(
            self.plate_width_mm,
            self.plate_height_mm,
            self.plate_shape,
            self.marker_mm,
            self.marker_inset_mm,
        )

    def orientation(self) -> np.ndarray:
        """The 2x2 matrix taking image axes (+x right, +y up) to the platform's."""
        return orientation_matrix(self.camera_rotation_deg, self.camera_mirrored)

    def to_dict(self) -> dict:
        lens = self.lens
        self.lens = None  # asdict would deep-copy its arrays into the dict
        try:
            d = asdict(self)
        finally:
            self.lens = lens
        d["lens"] = None if lens is None else lens.to_dict()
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

    ``ball_px`` is the ball's centre as seen (sub-pixel), ``ball_mm`` the ball on the plate in
    the platform's axes (+x right, +y up as the platform is set up, origin at the plate centre),
    None when not found or when there is no plate to measure it on. ``plate_corners_px``,
    ``plate_outline_px`` and ``plate_center_px`` are as seen too; ``homography`` maps
    lens-corrected pixels (the frame's own pixels without a lens model) to plate mm.
    ``status`` is "ok", "no plate" (the ball may still be found in pixels: see ``message``) or
    "no ball". ``plate_source`` says where the plate came from ("outline", "markers", "given").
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
    plate_source: str | None = None
    lens: LensModel | None = None

    @property
    def plate_found(self) -> bool:
        return self.homography is not None

    @property
    def message(self) -> str:
        """What to tell the user about this frame ("" when all is well)."""
        if not self.plate_found:
            return PLATE_NOT_FOUND
        return "" if self.status == "ok" else "no ball on the plate"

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
            "plate_source": self.plate_source,
        }

    def mm_to_px(self, x_mm: float, y_mm: float) -> tuple[float, float] | None:
        """Where a plate point appears in the image (None without a plate)."""
        if self.homography is None:
            return None
        uv = apply_homography(np.linalg.inv(self.homography), [(x_mm, y_mm)])
        if self.lens is not None:
            uv = self.lens.distort_px(uv)
        return float(uv[0, 0]), float(uv[0, 1])


@dataclass
class _Plate:
    corners_px: np.ndarray  # as seen (TL, TR, BR, BL of the image, or of the platform: markers)
    outline_px: np.ndarray  # as seen
    homography: np.ndarray  # lens-corrected pixels -> platform mm
    center_px: tuple[float, float]  # as seen
    px_per_mm: float
    camera_mm: np.ndarray | None  # camera centre in plate coordinates, if the focal is known
    mask: np.ndarray  # the ROI: plate plus a margin (unless the surround looks like the ball)
    inner: np.ndarray | None  # the ROI eroded: where the ROI's edge does not cut a blob
    mask_half: np.ndarray  # the mask over bbox at half resolution (for the coarse search)
    probes: tuple[np.ndarray, np.ndarray, np.ndarray]  # x, y, and whether inside the plate
    bbox: tuple[int, int, int, int]  # x0, y0, x1, y1 of the mask
    dark_threshold: float | None
    light: bool
    source: str
    # A round plate's outline (no markers, focal length known): the ellipse's corners in
    # lens-corrected pixels, the focal length, and the pose last given by a tilt hint.
    round_fit: tuple[np.ndarray, float] | None = None
    tilted: tuple[tuple[float, float], np.ndarray, np.ndarray] | None = None


@dataclass
class _Ball:
    center: tuple[float, float]
    radius_px: float
    confidence: float
    contour: np.ndarray
    hsv: tuple[tuple[int, int], np.ndarray] | None = None  # (x0, y0) and the blurred HSV crop
    whole: bool = False  # the colour blob is a whole disc: its centroid is the centre


class _Timer:
    def __init__(self, timings: dict[str, float]):
        self.timings = timings
        self.t = time.perf_counter()

    def lap(self, name: str) -> None:
        now = time.perf_counter()
        self.timings[name] = self.timings.get(name, 0.0) + (now - self.t) * 1e3
        self.t = now


def _loose(ball: HsvRange) -> HsvRange:
    """The ball's range widened for its rim (blurred with the background, less saturated)."""
    if ball.ignores_hue:
        return HsvRange(0, 0, int(ball.v_min * 0.85), HUE_MAX, min(255, ball.s_max + 20), 255)
    h_min, h_max = (ball.h_min - 6) % 180, (ball.h_max + 6) % 180
    if (ball.h_max - ball.h_min) % 180 + 12 >= HUE_MAX:
        h_min, h_max = 0, HUE_MAX
    return HsvRange(h_min, int(ball.s_min * 0.6), ball.v_min, h_max, ball.s_max, ball.v_max)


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
        if config.lens is not None:
            config.lens.prepare()
        self._smoother = PlateSmoother(config.plate_smoothing)
        self.reset()

    def reset(self) -> None:
        """Forget the plate and the ball (the next frame is a full search); settings changed
        in place on ``config`` (a new colour range) count from here."""
        self._loose_range = _loose(self.config.ball)
        # A lamp's hot spot is white: only a range that takes in white can mistake one for
        # the ball, and only then is a blob's rim tested for a ball's sharp edge.
        self._pale_ball = self.config.ball.s_min < 40
        self._plate: _Plate | None = None
        self._plate_age = 0
        self._refresh_pending = False  # a periodic re-detection left for refresh_plate()
        self._last_ball: tuple[float, float] | None = None
        self._last_radius_px: float | None = None
        self._last_step_px = 0.0
        self._smoother.reset()

    # -- lens ------------------------------------------------------------------------------

    def _undistort(self, points: ArrayLike) -> np.ndarray:
        lens = self.config.lens
        return np.asarray(points, np.float64) if lens is None else lens.undistort_px(points)

    def _undistort_point(self, point: tuple[float, float]) -> tuple[float, float]:
        lens = self.config.lens
        return point if lens is None else lens.undistort_point(*point)

    def _distort(self, points: ArrayLike) -> np.ndarray:
        lens = self.config.lens
        return np.asarray(points, np.float64) if lens is None else lens.distort_px(points)

    def _focal_px(self) -> float | None:
        cfg = self.config
        if cfg.camera_focal_px is not None:
            return cfg.camera_focal_px
        return None if cfg.lens is None else cfg.lens.focal_px

    # -- plate -----------------------------------------------------------------------------

    def _make_plate(
        self, corners: np.ndarray, frame: np.ndarray, fit_light: bool, dark_threshold, source: str
    ) -> _Plate:
        """The plate from its corners in lens-corrected pixels: TL, TR, BR, BL of the image
        (an outline: the camera's orientation applies) or of the platform (markers)."""
        cfg = self.config
        shape_hw = frame.shape[:2]
        turn = cfg.orientation()
        w_mm, h_mm = cfg.plate_width_mm, cfg.plate_height_mm
        if source == "markers":
            h = homography(corners, plate_corners_mm(w_mm, h_mm, cfg.plate_shape))
            block = np.eye(3)
            block[:2, :2] = np.linalg.inv(turn)
            h_image = block @ h
        else:
            if cfg.camera_rotation_deg in (90, 270):
                w_mm, h_mm = h_mm, w_mm  # the image sees the plate turned
            h_image = homography(corners, plate_corners_mm(w_mm, h_mm, cfg.plate_shape))
            block = np.eye(3)
            block[:2, :2] = turn
            h = block @ h_image
        w_mm, h_mm = cfg.plate_width_mm, cfg.plate_height_mm
        if cfg.plate_shape == "round":
            t = np.linspace(0, 2 * np.pi, 72, endpoint=False)
            outline_mm = np.column_stack([np.cos(t), np.sin(t)]) * w_mm / 2
        else:
            c = plate_corners_mm(w_mm, h_mm)
            if cfg.lens is not None:  # straight sides look bent: follow them with more points
                s = np.linspace(0, 1, 8, endpoint=False)[:, None, None]
                c = (c[None] + s * (cyclic_next(c) - c)[None]).transpose(1, 0, 2)
                c = c.reshape(-1, 2)
            outline_mm = c
        inv = np.linalg.inv(h)
        outline_ideal = apply_homography(inv, outline_mm)
        center_ideal = apply_homography(inv, [(0.0, 0.0)])
        area_px = cv2.contourArea(outline_ideal.astype(np.float32))
        area_mm = cv2.contourArea(outline_mm.astype(np.float32))
        px_per_mm = float(np.sqrt(abs(area_px) / abs(area_mm)))
        camera = None
        focal = self._focal_px()
        if focal is not None:
            cam_image = camera_position_mm(h_image, focal, shape_hw[::-1])
            camera = np.array([*(turn @ cam_image[:2]), cam_image[2]])
            if not camera[2] > cfg.ball_diameter_mm:
                camera = None  # a degenerate outline; no parallax correction
        # As seen: the outline, centre and corners through the lens in one call.
        seen = self._distort(np.vstack([outline_ideal, center_ideal, corners]))
        outline, center, corners_seen = seen[:-5], seen[-5], seen[-4:]
        # The ROI is the outline grown by most of a ball radius: the ball's image overhangs
        # the plate's outline near the edges (its centre is above the plate).
        margin = max(2.0, 0.8 * self._expected_radius_px(px_per_mm, camera))
        if cv2.contourArea(outline.astype(np.float32), oriented=True) < 0:
            outline = outline[::-1]
        edges = cyclic_next(outline) - outline
        normal = np.column_stack([-edges[:, 1], edges[:, 0]])
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        inradius = np.abs(((center - outline) * normal).sum(axis=1)).min()
        roi = center + (outline - center) * (1 + margin / inradius)
        mask = np.zeros(shape_hw, np.uint8)
        cv2.fillPoly(mask, [np.round(roi).astype(np.int32)], 255)
        inner = None
        if self._surround_like_ball(frame, outline, roi):
            # A margin of table the ball's colour would merge with the ball: the ROI is the
            # plate itself, and a ball cut by its edge is fitted from the rest of its rim.
            # Two pixels in from the outline: the plate's edge pixels blend it with the table.
            mask[:] = 0
            cv2.fillPoly(mask, [np.round(outline).astype(np.int32)], 255)
            mask = np.asarray(cv2.erode(mask, np.ones((5, 5), np.uint8)))
            inner = cv2.erode(mask, np.ones((3, 3), np.uint8))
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
        ring = order_corners(corners_seen)
        mids = (ring + cyclic_next(ring)) / 2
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
        round_fit = None
        if cfg.plate_shape == "round" and source != "markers" and focal is not None:
            round_fit = (np.asarray(corners, np.float64), focal)
        return _Plate(
            corners_seen,
            outline,
            h,
            (float(center[0]), float(center[1])),
            px_per_mm,
            camera,
            mask,
            inner,
            mask_half,
            (xs, ys, inside[ok]),
            bbox,
            dark_threshold,
            fit_light,
            source,
            round_fit,
        )

    def _tilted(self, plate: _Plate, shape_hw, tilt_deg) -> tuple[np.ndarray, np.ndarray]:
        """A round plate's homography and camera position for its tilt (see circle_pose),
        kept while the hint stays within 0.02°."""
        last = plate.tilted
        if last is not None and max(abs(a - b) for a, b in zip(last[0], tilt_deg)) < 0.02:
            return last[1], last[2]
        assert plate.round_fit is not None
        corners, focal = plate.round_fit
        cfg = self.config
        h, camera = circle_pose(
            corners, cfg.plate_width_mm / 2, focal, shape_hw[::-1], cfg.orientation(), tilt_deg
        )
        plate.tilted = ((float(tilt_deg[0]), float(tilt_deg[1])), h, camera)
        return h, camera

    def _surround_like_ball(self, frame, outline, roi) -> bool:
        """Whether much of the ROI's margin (between the plate's outline and the ROI's) has
        the ball's colour: sampled on two rings of points in that margin."""
        n = len(outline)
        step = max(1, n // 48)
        if n < 32:  # a polygon's few corners: sample along its sides too
            t = np.linspace(0, 1, 12, endpoint=False)[:, None, None]
            outline = (outline[None] + t * (cyclic_next(outline) - outline)[None]).reshape(-1, 2)
            roi = (roi[None] + t * (cyclic_next(roi) - roi)[None]).reshape(-1, 2)
            step = 1
        pts = np.vstack([outline + f * (roi - outline) for f in (0.45, 0.85)])[::step]
        h, w = frame.shape[:2]
        ok = (pts[:, 0] >= 0) & (pts[:, 0] < w) & (pts[:, 1] >= 0) & (pts[:, 1] < h)
        if ok.sum() < 20:
            return False
        xs, ys = pts[ok].astype(np.intp).T
        hsv = cv2.cvtColor(frame[ys, xs].reshape(-1, 1, 3), cv2.COLOR_BGR2HSV)
        return bool(np.count_nonzero(self.config.ball.mask(hsv)) > 0.15 * len(xs))

    def _expected_radius_px(self, px_per_mm: float, camera_mm: np.ndarray | None) -> float:
        r_mm = self.config.ball_diameter_mm / 2
        # The ball's centre is nearer the camera than the plate is, so it looks bigger.
        parallax = 1.0 if camera_mm is None else camera_mm[2] / (camera_mm[2] - r_mm)
        return r_mm * px_per_mm * parallax

    def _plate_moved(self, frame: np.ndarray) -> bool:
        """Probe just inside and outside each edge's middle: still plate inside, table out?"""
        plate = self._plate
        assert plate is not None
        if plate.dark_threshold is None:
            return False
        xs, ys, inside = plate.probes
        grey = frame[ys, xs].astype(np.float32) @ np.array([0.114, 0.587, 0.299], np.float32)
        plate_like = (grey > plate.dark_threshold) if plate.light else (grey < plate.dark_threshold)
        return bool(np.any(plate_like != inside))

    def _update_plate(self, frame: np.ndarray, timer: _Timer, later: bool = False) -> None:
        cfg = self.config
        if cfg.plate_corners_px is not None:
            if self._plate is None or self._plate.mask.shape != frame.shape[:2]:
                corners = self._undistort(order_corners(np.array(cfg.plate_corners_px)))
                self._plate = self._make_plate(corners, frame, False, None, "given")
            return
        if self._plate is None:
            # No plate yet: look again every few frames while the ball is followed without it.
            due = (
                not cfg.tracking
                or self._last_ball is None
                or self._plate_age >= cfg.plate_redetect_every
            )
        else:
            urgent = (
                not cfg.tracking
                or self._refresh_pending  # left for later, and later never came
                or self._plate.mask.shape != frame.shape[:2]
                or self._plate_moved(frame)
            )
            due = urgent or self._plate_age >= cfg.plate_redetect_every
            if due and not urgent and later:
                # Only the routine re-detection waits; a moved plate is followed at once.
                self._refresh_pending, due = True, False
        if not due:
            self._plate_age += 1
            timer.lap("plate")
            return
        self._redetect_plate(frame)
        timer.lap("plate")

    def refresh_plate(self) -> None:
        """Run the plate re-detection the last frame left for later (``process(...,
        plate_later=True)``) on that frame. The live loop calls this after its board write, in
        the tick's idle time, so the periodic re-detection (a few ms) never delays a command;
        the next frame uses the refreshed plate."""
        if self._refresh_pending:
            self._redetect_plate(self._frame)

    def _redetect_plate(self, frame: np.ndarray) -> None:
        had_plate = self._plate is not None
        self._find_plate_again(frame)
        if had_plate and self._plate is None:
            self._last_ball = None  # the plate went: its scale and window with it

    def _find_plate_again(self, frame: np.ndarray) -> None:
        cfg = self.config
        self._plate_age = 0
        self._refresh_pending = False
        if cfg.markers:
            gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            undistort = None if cfg.lens is None else cfg.lens.undistort_px
            mfit = find_plate_markers(gray, cfg.marker_layout(), undistort)
            if mfit is None:
                self._plate = None
                self._smoother.reset()
            else:
                corners = self._smoother.update(mfit.corners_px)
                self._plate = self._make_plate(corners, frame, False, None, "markers")
            return
        fit = self._find_plate_near(frame) if self._plate is not None else None
        if fit is None:
            gray = cv2.cvtColor(frame, cv2.COLOR_BGR2GRAY)
            fit = find_plate(
                gray,
                shape=cfg.plate_shape,
                dark_threshold=cfg.plate_dark_threshold,
                polarity=cfg.plate_polarity,
                undistort=None if cfg.lens is None else cfg.lens.undistort_px,
            )
        if fit is None:
            self._plate = None
            self._smoother.reset()
        else:
            corners = self._smoother.update(fit.corners_px)
            self._plate = self._make_plate(corners, frame, fit.light, fit.dark_threshold, "outline")

    def _find_plate_near(self, frame: np.ndarray) -> PlateFit | None:
        """Re-detect the plate around where it was (cheaper than the whole frame); None if it
        is not wholly inside that region any more."""
        rows, cols = frame.shape[:2]
        assert self._plate is not None
        x0, y0, x1, y1 = self._plate.bbox
        x0, y0 = max(0, x0 - _NEAR_PX), max(0, y0 - _NEAR_PX)
        x1, y1 = min(cols, x1 + _NEAR_PX), min(rows, y1 + _NEAR_PX)
        gray = cv2.cvtColor(frame[y0:y1, x0:x1], cv2.COLOR_BGR2GRAY)
        lens = self.config.lens
        offset = np.array([x0, y0], np.float64)
        undistort = None if lens is None else (lambda p: lens.undistort_px(p + offset) - offset)
        fit = find_plate(
            gray,
            shape=self.config.plate_shape,
            dark_threshold=self.config.plate_dark_threshold,
            polarity="light" if self._plate.light else "dark",
            undistort=undistort,
        )
        if fit is None:
            return None
        c = self._distort(fit.corners_px + offset) - offset if lens is not None else fit.corners_px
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
        return PlateFit(fit.corners_px + offset, fit.dark_threshold, fit.light)

    # -- ball ------------------------------------------------------------------------------

    def _radius_hint(self) -> float | None:
        """The ball's expected radius (px): from the plate's scale, else the last ball seen."""
        plate = self._plate
        if plate is not None:
            return self._expected_radius_px(plate.px_per_mm, plate.camera_mm)
        return self._last_radius_px or self.config.ball_radius_px

    def _region(self, shape_hw) -> tuple[int, int, int, int]:
        return self._plate.bbox if self._plate is not None else (0, 0, shape_hw[1], shape_hw[0])

    def _window(self, shape_hw) -> tuple[int, int, int, int] | None:
        """The tracking window around the last ball position, or None (search the plate)."""
        full = self._region(shape_hw)
        r = self._radius_hint()
        if not self.config.tracking or self._last_ball is None or r is None:
            return None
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
        plate = self._plate
        in_plate = mask if plate is None else cv2.bitwise_and(mask, plate.mask[y0:y1, x0:x1])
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
        if best is not None:
            best.hsv = ((x0, y0), hsv)  # the rim's looser range is taken from the same pixels
        timer.lap("contours")
        if keep_stages:
            stages["contours"] = self._draw_contours(frame, contours, best)
        return best

    def _search(self, frame: np.ndarray, timer: _Timer) -> _Ball | None:
        """Look for the ball all over the plate (or the frame, without one): at half
        resolution first (averaging 2x2 blocks blurs and halves in one pass), then with the
        seed's stages at full resolution around the few likely blobs."""
        cfg, plate = self.config, self._plate
        r_exp = self._radius_hint()
        region = self._region(frame.shape[:2])
        if r_exp is not None and r_exp < _COARSE_MIN_RADIUS_PX:
            return self._find_ball(frame, region, False, timer, {})
        x0, y0, x1, y1 = region
        hh, hw = (y1 - y0) // 2, (x1 - x0) // 2
        small = cv2.resize(
            frame[y0 : y0 + 2 * hh, x0 : x0 + 2 * hw], (hw, hh), interpolation=cv2.INTER_AREA
        )
        timer.lap("blur")
        hsv = cv2.cvtColor(small, cv2.COLOR_BGR2HSV)
        timer.lap("hsv")
        mask = cfg.ball.mask(hsv)
        timer.lap("mask")
        if plate is not None:
            mask = cv2.bitwise_and(mask, plate.mask_half)
        timer.lap("roi")
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        blobs = []
        big = []  # blobs too big to be the ball: one may hide it (see _ball_in_blob)
        if r_exp is not None:
            a_small = np.pi * (r_exp / 2) ** 2
            lo, hi = 0.5 * cfg.min_area_ratio * a_small, cfg.max_area_ratio * a_small
        else:
            lo, hi = 10.0, 0.125 * hh * hw
        for c in contours:
            m = cv2.moments(c)
            area = m["m00"]
            # Generous bounds (half a ball at the frame's edge): only a shortlist for the fine
            # search, which applies the real area and circularity tests.
            if lo <= area <= hi:
                centre = (x0 + 2 * m["m10"] / area + 0.5, y0 + 2 * m["m01"] / area + 0.5)
                r_blob = 2 * math.sqrt(area / math.pi)
                rank = abs(np.log(area / a_small)) if r_exp is not None else -area
                blobs.append((rank, centre, r_blob))
            elif area > hi and r_exp is not None:
                big.append((area, cv2.boundingRect(c)))
        timer.lap("contours")
        best = None
        for _, (cx, cy), r_blob in sorted(blobs, key=lambda b: b[0])[:3]:
            half = 2 * (r_exp if r_exp is not None else 1.3 * r_blob) + 6
            window = (
                max(x0, int(cx - half)),
                max(y0, int(cy - half)),
                min(x1, int(cx + half) + 1),
                min(y1, int(cy + half) + 1),
            )
            ball = self._find_ball(frame, window, False, timer, {})
            if ball is not None and not self._inside(ball, window, frame.shape[:2]):
                ball = self._find_ball(frame, region, False, timer, {})  # bigger than thought
            if ball is not None and (best is None or ball.confidence > best.confidence):
                best = ball
        if best is None and big:
            assert r_exp is not None
            _, (bx, by, bw, bh) = max(big, key=lambda b: b[0])
            grow = int(r_exp) + 4
            window = (
                max(x0, x0 + 2 * bx - grow),
                max(y0, y0 + 2 * by - grow),
                min(x1, x0 + 2 * (bx + bw) + grow),
                min(y1, y0 + 2 * (by + bh) + grow),
            )
            best = self._find_ball(frame, window, False, timer, {})
        return best

    def _best_candidate(self, contours, shape_hw) -> _Ball | None:
        cfg = self.config
        r_exp = self._radius_hint()
        if r_exp is not None:
            a_exp = np.pi * r_exp * r_exp
            a_lo, a_hi = cfg.min_area_ratio * a_exp, cfg.max_area_ratio * a_exp
        else:
            a_lo, a_hi = 40.0, 0.125 * shape_hw[0] * shape_hw[1]
        inner = None if self._plate is None else self._plate.inner
        h, w = shape_hw
        best: _Ball | None = None
        for c in contours:
            m = cv2.moments(c)
            area = m["m00"]
            if area > a_hi:
                if r_exp is not None:
                    ball = self._ball_in_blob(c, r_exp)
                    if ball is not None and (best is None or ball.confidence > best.confidence):
                        best = ball
                continue
            if area < a_lo * 0.5:
                continue
            bx, by, bw, bh = cv2.boundingRect(c)
            on_edge = bx <= 0 or by <= 0 or bx + bw >= w or by + bh >= h
            if not on_edge and inner is not None:
                pts = c.reshape(-1, 2)
                on_edge = np.count_nonzero(inner[pts[:, 1], pts[:, 0]] == 0) > 0.08 * len(pts)
            if on_edge:
                ball = self._fit_cut_ball(c, shape_hw, r_exp)
            else:
                if area < a_lo:
                    continue
                perimeter = cv2.arcLength(c, True)
                circularity = 4 * np.pi * area / (perimeter * perimeter)
                if circularity < cfg.min_circularity:
                    continue
                # The contour runs through the rim pixels' centres: add half a pixel.
                radius = float(np.sqrt(area / np.pi) + 0.5)
                if r_exp is not None:
                    ratio = radius * radius / (r_exp * r_exp)
                    size = min(1.0, min(ratio, 1 / ratio) / 0.8)
                else:
                    size = min(1.0, radius / 6.0)  # a speck is less likely the ball
                conf = min(1.0, circularity / 0.85) * size
                ball = _Ball((m["m10"] / area, m["m01"] / area), radius, conf, c)
                # Convex to a pixel: no highlight notch, no blurred side (see _refine).
                ball.whole = area >= _WHOLE_SOLIDITY * cv2.contourArea(cv2.convexHull(c))
                if self._pale_ball and not self._sharp_rim(ball):
                    continue  # a soft blob: a lamp's hot spot, not a (white) ball
            if ball is not None and (best is None or ball.confidence > best.confidence):
                best = ball
        return best

    def _ball_in_blob(self, contour: np.ndarray, r_exp: float) -> _Ball | None:
        """A ball merged with a bigger blob of its colour (a white ball over a plate a lamp
        bleaches into its range): a stretch of the blob's outline that is a circle of the
        expected radius, taken only when the ball's outline in luma (rim.edge_circle) finds
        the same circle and, for a pale ball, its rim is sharp."""
        r_exp = float(r_exp)
        pts = contour.reshape(-1, 2).astype(np.float64)
        run = int(np.pi * r_exp)  # half the ball's rim, in outline pixels
        n = len(pts)
        if n < 2 * run:
            return None
        best: _Ball | None = None
        tried: list[tuple[float, float]] = []
        for start in range(0, n, max(1, run // 4)):
            arc = pts[np.arange(start, start + run) % n]
            fit = kasa(arc)
            if fit is None:
                continue
            cx, cy, r = float(fit[0]), float(fit[1]), float(fit[2])
            if not 0.85 * r_exp < r + 0.5 < 1.15 * r_exp:
                continue
            if np.sqrt(np.mean((np.hypot(arc[:, 0] - cx, arc[:, 1] - cy) - r) ** 2)) > 1.0:
                continue
            if any(math.hypot(cx - x, cy - y) < 0.3 * r_exp for x, y in tried):
                continue
            tried.append((cx, cy))
            outline = edge_circle(
                self._frame, cx, cy, r_exp, self._loose_range, outside_unlike=False
            )
            if outline is None or math.hypot(outline[0] - cx, outline[1] - cy) > 0.15 * r_exp:
                continue
            if not 0.9 * r_exp < outline[2] < 1.1 * r_exp:
                continue
            # The luma outline is the centre already: no rim refit (the blob is not the ball,
            # its own circle stands for its contour).
            circle = np.asarray(
                cv2.ellipse2Poly(
                    (round(outline[0]), round(outline[1])), (round(outline[2]),) * 2, 0, 0, 360, 10
                )
            )
            ball = _Ball((outline[0], outline[1]), outline[2], 0.8, circle, whole=True)
            if self._pale_ball and not self._sharp_rim(ball):
                continue
            if best is None:
                best = ball
            else:
                return None  # more than one ball-sized circle: none is trusted
        return best

    def _sharp_rim(self, ball: _Ball) -> bool:
        """Whether the blob ends at an edge, as a ball does: most of the grey-level change
        from its middle to its surround happens within a few pixels of its rim (a hot spot
        fades out over many)."""
        frame = self._frame
        cx, cy = ball.center
        r = ball.radius_px
        step = max(2.0, 0.15 * r)
        radii = np.array([0.45 * r, r - step, r + step, 1.7 * r + 2], np.float32)
        xs = (cx + _RAY_COS[:, None] * radii[None]).astype(np.float32)
        ys = (cy + _RAY_SIN[:, None] * radii[None]).astype(np.float32)
        grey = cv2.remap(frame, xs, ys, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        g = grey.astype(np.float32) @ np.array([0.114, 0.587, 0.299], np.float32)
        wide = np.abs(g[:, 0] - g[:, 3])
        edge = np.abs(g[:, 1] - g[:, 2])
        strong = wide > 12.0
        inner = None if self._plate is None else self._plate.inner
        if inner is not None:  # only the rim inside the ROI is the blob's own
            h, w = inner.shape
            rx = np.clip(np.round(xs[:, 2]).astype(int), 0, w - 1)
            ry = np.clip(np.round(ys[:, 2]).astype(int), 0, h - 1)
            strong &= inner[ry, rx] > 0
        if strong.sum() < 4:
            return True  # too little grey contrast to tell (a colour edge): keep it
        # The sharpest sides count: a pale ball may fade into a pale table on one side.
        return bool(np.percentile(edge[strong] / wide[strong], 75) > 0.4)

    def _fit_cut_ball(self, contour, shape_hw, r_exp) -> _Ball | None:
        """A ball cut by the frame's edge (or the ROI's): fit a circle to the rim that is
        really its rim."""
        h, w = shape_hw
        pts = contour.reshape(-1, 2)
        valid = (pts[:, 0] > 0) & (pts[:, 0] < w - 1) & (pts[:, 1] > 0) & (pts[:, 1] < h - 1)
        inner = None if self._plate is None else self._plate.inner
        if inner is not None:
            valid &= inner[pts[:, 1], pts[:, 0]] > 0
        rim = pts[valid].astype(np.float64)
        if len(rim) < 8:
            return None
        fit = kasa(rim)
        if fit is None:
            return None
        cx, cy, fit_r = fit
        residual = np.sqrt(np.mean((np.hypot(rim[:, 0] - cx, rim[:, 1] - cy) - fit_r) ** 2))
        radius = fit_r + 0.5  # the rim pixels' centres lie half a pixel inside the edge
        if r_exp is not None and not (0.6 * r_exp < radius < 1.6 * r_exp):
            return None
        if residual > 0.15 * radius:
            return None
        visible = min(1.0, cv2.contourArea(contour) / (np.pi * radius * radius))
        ball = _Ball((float(cx), float(cy)), radius, 0.9 * visible, contour)
        if self._pale_ball and not self._sharp_rim(ball):
            return None  # a hot spot cut by the plate's edge
        return ball

    def _refine(self, frame: np.ndarray, ball: _Ball) -> _Ball:
        """The circle through the ball's whole rim: the rim pixels a looser colour range takes
        in (blurred with the background), not those inside the circle (a highlight)."""
        h, w = frame.shape[:2]
        r = ball.radius_px
        half = int(1.6 * r + 5)
        cx, cy = ball.center
        x0, y0 = max(0, int(cx) - half), max(0, int(cy) - half)
        x1, y1 = min(w, int(cx) + half + 1), min(h, int(cy) + half + 1)
        hsv = None
        if ball.hsv is not None:  # the window the ball was found in, if it holds this one
            (wx, wy), whsv = ball.hsv
            if wx <= x0 and wy <= y0 and x1 <= wx + whsv.shape[1] and y1 <= wy + whsv.shape[0]:
                hsv = whsv[y0 - wy : y1 - wy, x0 - wx : x1 - wx]
        if hsv is None:
            k = self.config.blur_kernel_px
            crop = frame[y0:y1, x0:x1]
            blurred = cv2.GaussianBlur(crop, (k, k), 0) if k > 1 else crop
            hsv = cv2.cvtColor(blurred, cv2.COLOR_BGR2HSV)
        mask = self._loose_range.mask(hsv)
        plate = self._plate
        if plate is not None:
            mask = cv2.bitwise_and(mask, plate.mask[y0:y1, x0:x1])
        contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
        centre = (float(cx - x0), float(cy - y0))
        inside = [c for c in contours if cv2.pointPolygonTest(c, centre, False) >= 0]
        if not inside:
            return ball
        pts = max(inside, key=len).reshape(-1, 2)
        keep = (
            (pts[:, 0] > 0)
            & (pts[:, 1] > 0)
            & (pts[:, 0] < x1 - x0 - 1)
            & (pts[:, 1] < y1 - y0 - 1)
        )
        pts = pts + np.array([x0, y0])
        if plate is not None and plate.inner is not None:
            keep &= plate.inner[pts[:, 1], pts[:, 0]] > 0
        keep &= (pts[:, 0] > 0) & (pts[:, 1] > 0) & (pts[:, 0] < w - 1) & (pts[:, 1] < h - 1)
        fit = rim_circle(pts[keep])
        if fit is None:
            return ball
        fx, fy, fr = fit
        fr += 0.5
        if not (0.85 * r <= fr <= 1.35 * r) or math.hypot(fx - cx, fy - cy) > 0.35 * r:
            return ball
        return _Ball((fx, fy), fr, ball.confidence, ball.contour)

    def _draw_contours(self, frame, contours, best: _Ball | None) -> np.ndarray:
        out = frame.copy()
        if self._plate is not None:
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

    def process(
        self,
        frame_bgr: np.ndarray,
        *,
        keep_stages: bool = False,
        tilt_deg: tuple[float, float] | None = None,
        plate_later: bool = False,
    ) -> Detection:
        """Find the plate and the ball in one BGR frame.

        With ``keep_stages`` the whole frame is processed and each stage's image is returned in
        ``Detection.stages`` (names in :data:`STAGES`). ``tilt_deg`` is the plate's (roll,
        pitch) in degrees in the platform's axes as far as the caller knows it (the commanded
        or measured pose): a round plate's outline fits the plate tilted either way, and the
        hint picks the pose nearer to it (used for a round plate found by its outline, with
        the focal length known); without it the midpoint of the two stands (good to about 3°).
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
        self._frame = frame_bgr
        self._update_plate(frame_bgr, timer, plate_later and not keep_stages)
        plate = self._plate

        h, w = frame_bgr.shape[:2]
        # Stage images cover the whole frame, for display; otherwise only the plate (or the
        # tracking window in it) is processed.
        window = (0, 0, w, h) if keep_stages else self._window(frame_bgr.shape[:2])
        tracked = False
        if keep_stages:
            ball = self._find_ball(frame_bgr, window, True, timer, stages)
        elif window is None:
            ball = self._search(frame_bgr, timer)
        else:
            ball = self._find_ball(frame_bgr, window, False, timer, stages)
            tracked = ball is not None and self._inside(ball, window, frame_bgr.shape[:2])
            if not tracked:  # lost, or left the window: search the whole plate
                ball = self._search(frame_bgr, timer)
        if ball is not None:
            radius_px = ball.radius_px  # the colour blob's: the loose rim's includes the blend
            if not ball.whole:
                ball = self._refine(frame_bgr, ball)
            # The outline in full-resolution luma, where it is clear (see core.vision.rim).
            outline = edge_circle(frame_bgr, *ball.center, radius_px, self._loose_range)
            # A blurred ball (the colour blob shrinks inside the blend: see BLURRED), or no
            # outline: read at the middle of the blur (core.vision.rim.transition_circle).
            if outline is None or outline[2] > BLURRED * radius_px:
                seed = outline or (*ball.center, COLOUR_TO_RIM * radius_px)
                outline = transition_circle(frame_bgr, *seed) or outline
            if outline is not None:
                ball = _Ball(outline[:2], outline[2], ball.confidence, ball.contour)
            timer.lap("rim")
        det = Detection(timings_ms=timings, stages=stages, status="no plate", lens=self.config.lens)
        if plate is not None:
            h_mm, camera_mm = plate.homography, plate.camera_mm
            if tilt_deg is not None and plate.round_fit is not None:
                h_mm, camera_mm = self._tilted(plate, frame_bgr.shape[:2], tilt_deg)
            det.plate_corners_px = plate.corners_px.copy()
            det.plate_center_px = plate.center_px
            det.homography = h_mm
            det.plate_outline_px = plate.outline_px.copy()
            det.plate_source = plate.source
            det.status = "no ball"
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
            self._last_radius_px = ball.radius_px
            det.ball_px = (float(ball.center[0]), float(ball.center[1]))
            det.ball_radius_px = radius_px
            det.confidence = float(ball.confidence)
            det.tracked = tracked
            if plate is not None:
                ideal = self._undistort_point(ball.center)
                x_mm, y_mm = apply_homography(h_mm, [ideal])[0]
                if camera_mm is not None:
                    x_mm, y_mm = ball_on_plate_mm(
                        (x_mm, y_mm), camera_mm, self.config.ball_diameter_mm / 2
                    )
                det.ball_mm = (float(x_mm), float(y_mm))
                det.status = "ok"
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
