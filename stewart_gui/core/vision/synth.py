"""Synthetic camera frames with known ground truth, for tests and benchmarks.

A pinhole camera looks straight down at the plate from ``camera.height_mm``; the plate (square
or round, dark) lies on a lighter table, tilted by roll and pitch with the project's convention
R = Rz(yaw)·Ry(pitch)·Rx(roll) (positive pitch lowers the +x edge, positive roll raises +y).
Balls are shaded spheres resting on the plate (their centre one radius above it). Frames are
rendered supersampled and averaged down, so edges are anti-aliased and the ground truth is
sub-pixel. Optional sensor noise, a lighting gradient and motion blur (the ball moving during
the exposure) make the frames harder; so do the things real rigs have: light, translucent
(the table shows through) and round plates, a lamp's hot spot (glare), a hand or stick over
part of the plate, barrel distortion (``lens_k1``) and a camera mounted turned or mirrored.
:func:`render_checkerboard` renders views of a printed checkerboard for lens calibration.

Ground truth is returned in plate millimetres (the ball's contact point, +x to the image's right,
+y to the image's top) and in pixels (plate corners TL, TR, BR, BL; ball centre projections).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import cv2
import numpy as np

from stewart_gui.core.geometry import rotation_matrix
from stewart_gui.core.vision.lens import LensModel
from stewart_gui.core.vision.pipeline import orientation_matrix

ORANGE_BGR = (20, 120, 240)
RED_BGR = (45, 30, 205)
GREEN_BGR = (50, 170, 40)
BLUE_BGR = (200, 90, 30)
WHITE_BGR = (235, 235, 232)


@dataclass
class SynthCamera:
    """Pinhole camera above the plate centre, looking straight down (image y points to -y)."""

    width_px: int = 640
    height_px: int = 480
    height_mm: float = 700.0
    focal_px: float = 900.0
    rotation_deg: int = 0  # how the camera is turned relative to the platform (see
    mirrored: bool = False  # pipeline.orientation_matrix: platform = T @ image axes)
    lens_k1: float = 0.0  # radial distortion (negative: barrel), OpenCV's model

    def lens(self) -> LensModel | None:
        """The camera's lens model (None for an ideal lens)."""
        if not self.lens_k1:
            return None
        k = [
            [self.focal_px, 0, self.width_px / 2 - 0.5],
            [0, self.focal_px, self.height_px / 2 - 0.5],
        ]
        return LensModel(
            np.array([*k, [0, 0, 1]]),
            np.array([self.lens_k1, 0.0, 0.0, 0.0, 0.0]),
            (self.width_px, self.height_px),
        )


@dataclass
class SynthBall:
    """A ball resting on the plate at (x_mm, y_mm) of the plate frame, moving at (vx, vy)."""

    x_mm: float = 0.0
    y_mm: float = 0.0
    diameter_mm: float = 40.0
    color_bgr: tuple[int, int, int] = ORANGE_BGR
    vx_mm_s: float = 0.0
    vy_mm_s: float = 0.0


@dataclass
class SynthScene:
    """Everything a synthetic frame shows. ``balls`` may be empty; ``show_plate`` False hides it."""

    camera: SynthCamera = field(default_factory=SynthCamera)
    plate_width_mm: float = 300.0
    plate_height_mm: float = 300.0
    plate_shape: str = "rectangle"  # or "round" (diameter = plate_width_mm)
    roll_deg: float = 0.0
    pitch_deg: float = 0.0
    yaw_deg: float = 0.0
    plate_offset_mm: tuple[float, float] = (0.0, 0.0)  # plate centre relative to the nadir
    plate_bgr: tuple[int, int, int] = (32, 32, 34)
    table_bgr: tuple[int, int, int] = (150, 172, 190)
    show_plate: bool = True
    balls: list[SynthBall] = field(default_factory=lambda: [SynthBall()])
    noise_sigma: float = 0.0  # sensor noise, grey levels (0-255)
    light_gradient: float = 0.0  # brightness goes from 1-g (left) to 1+g (right)
    exposure_s: float = 0.0  # motion blur: balls move during this time
    seed: int = 0
    supersample: int = 4
    plate_alpha: float = 1.0  # below 1 the table shows through (a translucent plate)
    glare: tuple[float, float, float, float] | None = None  # hot spot x, y (px), radius, gain
    occluder: tuple[float, float, float, float, float] | None = (
        None  # stick x0, y0, x1, y1, width (px)
    )
    occluder_bgr: tuple[int, int, int] = (90, 120, 170)
    # A lamp lighting the balls from this direction (image x right, y down, z to the camera;
    # None: the default soft light): the far side falls into shade, which takes on the table's
    # colour (a glossy ball reflects what is under it), as the underside of a real ball does.
    lamp_dir: tuple[float, float, float] | None = None


@dataclass
class SynthFrame:
    """A rendered frame and its ground truth."""

    image_bgr: np.ndarray
    plate_corners_px: np.ndarray  # 4x2, TL, TR, BR, BL (rectangle) or the inscribed square (round)
    plate_center_px: tuple[float, float]
    balls_px: list[tuple[float, float]]  # projected ball centres at mid-exposure
    balls_mm: list[tuple[float, float]]  # contact points in plate mm at mid-exposure
    balls_radius_px: list[float]


class _Projector:
    def __init__(self, scene: SynthScene):
        self.cam = scene.camera
        self.rot = rotation_matrix(scene.roll_deg, scene.pitch_deg, scene.yaw_deg)
        self.offset = np.array([*scene.plate_offset_mm, 0.0])

    def plate_to_world(self, pts: np.ndarray) -> np.ndarray:
        """Plate-frame points (N×3, mm) to world (N×3, mm)."""
        return pts @ self.rot.T + self.offset

    def project(self, world: np.ndarray) -> np.ndarray:
        """World points (N×3) to pixel coordinates (N×2), through the turned camera (before
        lens distortion)."""
        depth = self.cam.height_mm - world[:, 2]
        x = self.cam.focal_px * world[:, 0] / depth
        y = self.cam.focal_px * world[:, 1] / depth
        inv = np.linalg.inv(orientation_matrix(self.cam.rotation_deg, self.cam.mirrored))
        xi, yi = inv @ np.stack([x, y])
        return np.stack(
            [self.cam.width_px / 2 - 0.5 + xi, self.cam.height_px / 2 - 0.5 - yi], axis=1
        )

    def plate_px(self, xy_mm: np.ndarray) -> np.ndarray:
        pts = np.column_stack([xy_mm, np.zeros(len(xy_mm))])
        return self.project(self.plate_to_world(pts))


def _to_super(px: np.ndarray, s: int) -> np.ndarray:
    # INTER_AREA by s maps big pixel centre u to small coordinate s*u + (s-1)/2.
    return px * s + (s - 1) / 2


def _fill(img: np.ndarray, poly_px: np.ndarray, s: int, color) -> None:
    shift = 4
    pts = np.round(_to_super(poly_px, s) * (1 << shift)).astype(np.int32)
    cv2.fillPoly(img, [pts], color, lineType=cv2.LINE_8, shift=shift)


def _draw_ball(
    img: np.ndarray,
    centers_px: list[np.ndarray],
    radius_px: float,
    color,
    s: int,
    lamp: tuple[float, float, float] | None = None,
    table_bgr=(0, 0, 0),
):
    """Composite a shaded ball, averaged over its positions during the exposure."""
    sup = [_to_super(c, s) for c in centers_px]
    r = radius_px * s
    xs = [c[0] for c in sup]
    ys = [c[1] for c in sup]
    h, w = img.shape[:2]
    x0, x1 = max(int(min(xs) - r - 2), 0), min(int(max(xs) + r + 3), w)
    y0, y1 = max(int(min(ys) - r - 2), 0), min(int(max(ys) + r + 3), h)
    if x0 >= x1 or y0 >= y1:
        return
    bg = img[y0:y1, x0:x1].astype(np.float32)
    yy, xx = np.mgrid[y0:y1, x0:x1].astype(np.float32)
    color = np.array(color, np.float32)
    acc = np.zeros_like(bg)
    for cx, cy in sup:
        d2 = ((xx - cx) ** 2 + (yy - cy) ** 2) / (r * r)
        inside = d2 <= 1.0
        # Lambert-ish shading: darker toward the limb, a soft highlight up-left.
        if lamp is None:
            hx, hy = cx - 0.35 * r, cy - 0.35 * r
        else:  # the highlight faces the lamp
            hx, hy = cx + 0.5 * r * lamp[0], cy + 0.5 * r * lamp[1]
        hl = np.exp(-((xx - hx) ** 2 + (yy - hy) ** 2) / (2 * (0.18 * r) ** 2))
        if lamp is None:
            shade = (1.0 - 0.35 * d2)[..., None] * color + 40.0 * hl[..., None]
        else:  # Lambert under the lamp plus a little ambient; the shade reflects the table
            nz = np.sqrt(np.clip(1.0 - d2, 0.0, 1.0))
            lit = ((xx - cx) * lamp[0] + (yy - cy) * lamp[1]) / r + nz * lamp[2]
            lit = 0.3 + 0.7 * np.clip(lit, 0.0, None)
            mix = np.clip(1.0 - lit, 0.0, 1.0)[..., None] * 0.35
            shade = lit[..., None] * ((1 - mix) * color + mix * np.asarray(table_bgr, np.float32))
            shade = shade + 40.0 * hl[..., None]
        acc += np.where(inside[..., None], np.clip(shade, 0, 255), bg)
    img[y0:y1, x0:x1] = np.clip(acc / len(sup), 0, 255).astype(np.uint8)


def render(scene: SynthScene) -> SynthFrame:
    """Render ``scene`` and return the frame with its ground truth."""
    cam, s = scene.camera, scene.supersample
    proj = _Projector(scene)
    img = np.empty((cam.height_px * s, cam.width_px * s, 3), np.uint8)
    img[:] = scene.table_bgr
    hw, hh = scene.plate_width_mm / 2, scene.plate_height_mm / 2
    if scene.plate_shape == "round":
        t = np.linspace(0, 2 * np.pi, 720, endpoint=False)
        outline = np.column_stack([hw * np.cos(t), hw * np.sin(t)])
        q = hw / np.sqrt(2)
        corners_mm = np.array([[-q, q], [q, q], [q, -q], [-q, -q]])
    else:
        corners_mm = np.array([[-hw, hh], [hw, hh], [hw, -hh], [-hw, -hh]])
        outline = corners_mm
    if scene.show_plate:
        if scene.plate_alpha >= 1.0:
            _fill(img, proj.plate_px(outline), s, scene.plate_bgr)
        else:
            plate = img.copy()
            _fill(plate, proj.plate_px(outline), s, scene.plate_bgr)
            cv2.addWeighted(plate, scene.plate_alpha, img, 1 - scene.plate_alpha, 0, dst=img)

    balls_px, balls_mm, balls_r = [], [], []
    for ball in scene.balls:
        rad = ball.diameter_mm / 2
        n_sub = 9 if scene.exposure_s > 0 and (ball.vx_mm_s or ball.vy_mm_s) else 1
        ts = np.linspace(-0.5, 0.5, n_sub) * scene.exposure_s
        pos = np.column_stack(
            [ball.x_mm + ball.vx_mm_s * ts, ball.y_mm + ball.vy_mm_s * ts, np.full(n_sub, rad)]
        )
        centers_world = proj.plate_to_world(pos)
        centers = proj.project(centers_world)
        mid_world = proj.plate_to_world(np.array([[ball.x_mm, ball.y_mm, rad]]))
        radius_px = cam.focal_px * rad / (cam.height_mm - mid_world[0, 2])
        lamp = None
        if scene.lamp_dir is not None:
            lamp = tuple(np.asarray(scene.lamp_dir, float) / np.linalg.norm(scene.lamp_dir))
        _draw_ball(img, list(centers), radius_px, ball.color_bgr, s, lamp, scene.plate_bgr)
        balls_px.append(tuple(proj.project(mid_world)[0]))
        balls_mm.append((ball.x_mm, ball.y_mm))
        balls_r.append(float(radius_px))

    if scene.occluder is not None:
        x0, y0, x1, y1, width = scene.occluder
        a, b = _to_super(np.array([x0, y0]), s), _to_super(np.array([x1, y1]), s)
        cv2.line(
            img,
            tuple(int(v) for v in a),
            tuple(int(v) for v in b),
            scene.occluder_bgr,
            int(width * s),
        )
    out = cv2.resize(img, (cam.width_px, cam.height_px), interpolation=cv2.INTER_AREA)
    if scene.glare is not None:  # smooth: added at the frame's own resolution
        gx, gy, gr, gain = scene.glare
        yy, xx = np.mgrid[0 : cam.height_px, 0 : cam.width_px].astype(np.float32)
        spot = np.exp(-((xx - gx) ** 2 + (yy - gy) ** 2) / (2 * gr * gr))
        out = np.clip(out + gain * 255 * spot[..., None], 0, 255).astype(np.uint8)
    lens = cam.lens()
    if lens is not None:
        map_x, map_y = _distortion_maps(lens)
        out = cv2.remap(out, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    if scene.light_gradient or scene.noise_sigma:
        f = out.astype(np.float32)
        if scene.light_gradient:
            ramp = np.linspace(1 - scene.light_gradient, 1 + scene.light_gradient, cam.width_px)
            f *= ramp[None, :, None].astype(np.float32)
        if scene.noise_sigma:
            noise = np.empty(f.shape, np.float32)
            cv2.setRNGSeed(scene.seed)  # OpenCV's generator: several times numpy's speed
            cv2.randn(noise, (0.0,) * 3, (float(scene.noise_sigma),) * 3)  # type: ignore[call-overload]  # Scalars
            f += noise
        out = np.clip(f, 0, 255).astype(np.uint8)
    center = proj.plate_px(np.zeros((1, 2)))[0]
    corners_px = proj.plate_px(corners_mm)
    if lens is not None:
        center = lens.distort_px([center])[0]
        corners_px = lens.distort_px(corners_px)
        balls_px = [tuple(p) for p in lens.distort_px(balls_px)] if balls_px else []
    return SynthFrame(
        image_bgr=out,
        plate_corners_px=corners_px,
        plate_center_px=(float(center[0]), float(center[1])),
        balls_px=[(float(u), float(v)) for u, v in balls_px],
        balls_mm=balls_mm,
        balls_radius_px=balls_r,
    )


_MAPS: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}


def _distortion_maps(lens: LensModel) -> tuple[np.ndarray, np.ndarray]:
    """remap() maps that make an ideal-lens frame look as seen through ``lens``: each output
    (distorted) pixel takes the ideal pixel it comes from."""
    key = (lens.image_size, tuple(lens.distortion), tuple(lens.camera_matrix.ravel()))
    maps = _MAPS.get(key)
    if maps is None:
        w, h = lens.image_size
        grid = np.stack(np.meshgrid(np.arange(w), np.arange(h)), axis=-1).reshape(-1, 2)
        ideal = lens.undistort_px(grid.astype(np.float64)).reshape(h, w, 2).astype(np.float32)
        maps = (np.ascontiguousarray(ideal[..., 0]), np.ascontiguousarray(ideal[..., 1]))
        _MAPS[key] = maps
    return maps


def render_checkerboard(
    cols: int,
    rows: int,
    square_mm: float,
    *,
    camera: SynthCamera | None = None,
    roll_deg: float = 0.0,
    pitch_deg: float = 0.0,
    yaw_deg: float = 0.0,
    offset_mm: tuple[float, float] = (0.0, 0.0),
    supersample: int = 3,
) -> tuple[np.ndarray, np.ndarray]:
    """A grey view of a printed checkerboard (``cols`` x ``rows`` inner corners, on white
    paper with a margin of one square) lying on the plate at the given pose, through the
    camera's lens; returns the image and the true inner corners in pixels (N x 2, row by
    row, as ``cv2.findChessboardCorners`` orders them for an upright board)."""
    cam = camera or SynthCamera()
    scene = SynthScene(camera=cam, roll_deg=roll_deg, pitch_deg=pitch_deg, yaw_deg=yaw_deg,
                       plate_offset_mm=offset_mm, balls=[])  # fmt: skip
    proj = _Projector(scene)
    s = supersample
    img = np.full((cam.height_px * s, cam.width_px * s), 90, np.uint8)
    w_mm, h_mm = (cols + 3) * square_mm, (rows + 3) * square_mm
    paper = np.array([[-w_mm, h_mm], [w_mm, h_mm], [w_mm, -h_mm], [-w_mm, -h_mm]]) / 2
    _fill(img, proj.plate_px(paper), s, 255)
    x0, y0 = -(cols + 1) * square_mm / 2, (rows + 1) * square_mm / 2
    for i in range(cols + 1):
        for j in range(rows + 1):
            if (i + j) % 2:
                continue
            xa, ya = x0 + i * square_mm, y0 - j * square_mm
            sq = np.array(
                [
                    [xa, ya],
                    [xa + square_mm, ya],
                    [xa + square_mm, ya - square_mm],
                    [xa, ya - square_mm],
                ]
            )
            _fill(img, proj.plate_px(sq), s, 0)
    out = cv2.resize(img, (cam.width_px, cam.height_px), interpolation=cv2.INTER_AREA)
    inner = np.array(
        [
            [x0 + (i + 1) * square_mm, y0 - (j + 1) * square_mm]
            for j in range(rows)
            for i in range(cols)
        ]
    )
    truth = proj.plate_px(inner)
    lens = cam.lens()
    if lens is not None:
        map_x, map_y = _distortion_maps(lens)
        out = cv2.remap(out, map_x, map_y, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        truth = lens.distort_px(truth)
    return out, truth
