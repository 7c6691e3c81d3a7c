"""Lens calibration: a camera's intrinsics and distortion, found from checkerboard views.

Wide-angle webcams bend straight lines (barrel distortion), so a ball near the plate's edge
lands millimetres off. :func:`calibrate_lens` finds the camera matrix and distortion with
OpenCV's ``calibrateCamera`` (or the fisheye model, ``cv2.fisheye.calibrate``, for very wide
lenses) from views of a printed checkerboard; a :class:`LensModel` then corrects *points* (the
ball's centroid, the plate's outline and corners) with ``undistortPoints``, never the whole
frame. Each OpenCV point call costs 20-60 µs between frames whatever the number of points, so a
model tabulates both directions once on a pixel grid and reads points back by bilinear
interpolation (:class:`_PointTable`): a few µs a frame, within 0.05 px of OpenCV. Models are JSON
files, one per camera (:func:`lens_path`).
"""

from __future__ import annotations

import functools
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

MODELS = ("standard", "fisheye")
_SCHEMA = 1
_ITERATE = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-9)
#: How far a table's read may be from OpenCV's answer: a tenth of a good calibration's
#: reprojection error, 0.04 mm on a 300 mm plate 400 px wide.
TABLE_TOLERANCE_PX = 0.05
_TABLE_STEP_PX = 4  # the grid's step, made coarser for frames beyond the nodes' budget
_TABLE_MAX_NODES = 40_000  # the build costs about 2 µs a node, the table 64 bytes a cell


class _PointTable:
    """A smooth map of pixel points tabulated on a grid and read back by bilinear
    interpolation.

    Each grid cell keeps the coefficients of its bilinear patch of the map's shift (a + b fx +
    c fy + d fx fy, for x and y), so a read is one gather and a few products. A cell whose
    read at its centre (where bilinear interpolation is worst) is off the exact map by more
    than TABLE_TOLERANCE_PX (a wide lens's steep corners) is not read (its coefficients are
    NaN): its points, and points off the grid, go to the exact map.
    """

    def __init__(self, exact, lo_px, hi_px, *, many: bool = True) -> None:
        self.exact = exact
        self.many = many  # read many points from the table too (else only a few)
        self.usable = False
        lo, hi = np.floor(np.asarray(lo_px, np.float64)), np.ceil(np.asarray(hi_px, np.float64))
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi)) and np.all(hi > lo)):
            return
        area = float(np.prod(hi - lo))
        step = max(_TABLE_STEP_PX, math.ceil(math.sqrt(area / _TABLE_MAX_NODES)))
        xs = np.arange(lo[0], hi[0] + step, step)
        ys = np.arange(lo[1], hi[1] + step, step)
        grid = np.stack(np.meshgrid(xs, ys), -1).reshape(-1, 2)
        s = (exact(grid) - grid).reshape(len(ys), len(xs), 2)
        a, b = s[:-1, :-1], s[:-1, 1:] - s[:-1, :-1]
        c, d = s[1:, :-1] - s[:-1, :-1], s[1:, 1:] - s[1:, :-1] - s[:-1, 1:] + s[:-1, :-1]
        self.origin, self.step = lo, float(step)
        self.cols, self.rows = len(xs) - 1, len(ys) - 1
        self.cells = np.array([self.cols, self.rows])
        # Rows ax, ay, bx, by, cx, cy, dx, dy; a column per cell (a read gathers columns).
        self.coef = np.concatenate([a, b, c, d], axis=2).reshape(-1, 8).T.copy()
        mid = np.stack(np.meshgrid(xs[:-1], ys[:-1]), -1).reshape(-1, 2) + step / 2
        every = np.arange(len(mid))
        error = np.abs(self._read(mid, every, 0.5, 0.5) - exact(mid)).max(axis=1)
        self.good = error <= TABLE_TOLERANCE_PX  # (a NaN of a lens folding back is not good)
        self.coef[:, ~self.good] = np.nan
        self.usable = bool(self.good.any())
        self._x0, self._y0 = float(lo[0]), float(lo[1])  # plain floats: the one-point read

    def __call__(self, points_px: np.ndarray) -> np.ndarray:
        if not self.usable:
            return self.exact(points_px)
        if len(points_px) <= 8:  # a plate's corners: Python beats numpy's overheads
            return np.array([self.read_one(float(x), float(y)) for x, y in points_px])
        if not self.many:
            return self.exact(points_px)
        cell = (points_px - self.origin) / self.step
        if cell.min() >= 0 and (cell < self.cells).all():
            idx, fx, fy = self._locate(cell)
            if self.good[idx].all():
                return self._read(points_px, idx, fx, fy)
        inside = np.flatnonzero(np.all((cell >= 0) & (cell < self.cells), axis=1))
        idx, fx, fy = self._locate(cell[inside])
        ok = self.good[idx]
        read = inside[ok]
        out = np.empty_like(points_px)
        out[read] = self._read(points_px[read], idx[ok], fx[ok], fy[ok])
        rest = np.ones(len(points_px), bool)
        rest[read] = False
        if rest.any():
            out[rest] = self.exact(points_px[rest])
        return out

    def _locate(self, cell: np.ndarray):
        """Each point's cell (a flat index) and where in it (0..1 across, 0..1 down), for
        points on the grid (0 <= cell < cells)."""
        u, v = cell[:, 0], cell[:, 1]
        j, i = u.astype(np.intp), v.astype(np.intp)
        return i * self.cols + j, u - j, v - i

    def _read(self, points_px: np.ndarray, idx, fx, fy) -> np.ndarray:
        ax, ay, bx, by, cx, cy, dx, dy = self.coef[:, idx]
        out = np.empty_like(points_px)
        out[:, 0] = points_px[:, 0] + ax + bx * fx + (cx + dx * fx) * fy
        out[:, 1] = points_px[:, 1] + ay + by * fx + (cy + dy * fx) * fy
        return out

    def read_one(self, x: float, y: float) -> tuple[float, float]:
        """One point, in plain floats (the ball's centre each frame: no arrays at all)."""
        if self.usable:
            u, v = (x - self._x0) / self.step, (y - self._y0) / self.step
            if 0.0 <= u < self.cols and 0.0 <= v < self.rows:  # (also False for NaN)
                j, i = int(u), int(v)
                fx, fy = u - j, v - i
                ax, ay, bx, by, cx, cy, dx, dy = self.coef[:, i * self.cols + j].tolist()
                if ax == ax:  # a cell that is read (not NaN)
                    return (
                        x + ax + bx * fx + (cx + dx * fx) * fy,
                        y + ay + by * fx + (cy + dy * fx) * fy,
                    )
        out = self.exact(np.array([[x, y]]))  # off the grid, or a cell not read
        return float(out[0, 0]), float(out[0, 1])


@dataclass
class LensModel:
    """A camera's pinhole intrinsics and lens distortion (OpenCV's models).

    ``camera_matrix`` is 3x3 (fx, fy, cx, cy in pixels); ``distortion`` is k1, k2, p1, p2, k3
    for the standard model or k1..k4 for the fisheye one; ``image_size`` is (width, height)
    of the frames it was calibrated on; ``rms_px`` the reprojection error of the calibration.
    """

    camera_matrix: np.ndarray
    distortion: np.ndarray
    image_size: tuple[int, int]
    model: str = "standard"
    rms_px: float = 0.0
    camera: str = ""

    def __post_init__(self) -> None:
        self.camera_matrix = np.asarray(self.camera_matrix, np.float64).reshape(3, 3)
        self.distortion = np.asarray(self.distortion, np.float64).ravel()
        if self.model not in MODELS:
            raise ValueError(f"lens model must be one of {MODELS}, got {self.model!r}")
        want = 4 if self.model == "fisheye" else 5
        if len(self.distortion) < want and self.model == "standard":
            self.distortion = np.concatenate([self.distortion, np.zeros(want)])[:want]
        if len(self.distortion) != want and self.model == "fisheye":
            raise ValueError("a fisheye lens has four distortion coefficients k1..k4")
        k = self.camera_matrix
        if not (
            np.all(np.isfinite(k))
            and np.all(np.isfinite(self.distortion))
            and k[0, 0] > 0
            and k[1, 1] > 0
        ):
            raise ValueError("lens: the focal lengths must be positive and every value finite")
        w, h = (int(v) for v in self.image_size)
        if w <= 0 or h <= 0:
            raise ValueError("lens: image size must be positive")
        self.image_size = (w, h)
        self._k_inv = np.linalg.inv(k)

    @property
    def focal_px(self) -> float:
        """The mean focal length in pixels (for the pipeline's parallax correction)."""
        return float((self.camera_matrix[0, 0] + self.camera_matrix[1, 1]) / 2)

    # The tables: built when a pipeline takes the model (prepare) or at the first point it
    # corrects (a model only loaded, saved or shown costs nothing); the fields are taken as
    # fixed from then on.

    @functools.cached_property
    def _undistort_table(self) -> _PointTable:
        frame_px = np.array(self.image_size, np.float64)
        return _PointTable(self._undistort_exact, np.zeros(2), frame_px)

    @functools.cached_property
    def _distort_table(self) -> _PointTable:
        # Ideal pixels of what the frame shows: the undistorted frame's border and the frame.
        w, h = self.image_size
        t = np.linspace(0.0, 1.0, 33)[:, None]
        border = np.vstack(
            [t * [w, 0], [w, 0] + t * [0, h], [w, h] - t * [w, 0], [0, h] - t * [0, h]]
        )
        ideal = np.vstack([self._undistort_exact(border), border])
        # Many points go to OpenCV: projecting is a direct formula, as quick as a table read.
        return _PointTable(self._distort_exact, ideal.min(0), ideal.max(0), many=False)

    def prepare(self) -> None:
        """Build the tables now (tens of ms), not in the time of the first frame corrected."""
        _ = self._undistort_table, self._distort_table

    def undistort_px(self, points_px) -> np.ndarray:
        """Where N x 2 pixel points would be seen through an ideal (distortion-free) lens with
        the same camera matrix (within TABLE_TOLERANCE_PX of OpenCV's answer)."""
        return self._undistort_table(np.asarray(points_px, np.float64).reshape(-1, 2))

    def undistort_point(self, x_px: float, y_px: float) -> tuple[float, float]:
        """:meth:`undistort_px` of one point, in plain floats (the ball's centre each frame)."""
        return self._undistort_table.read_one(float(x_px), float(y_px))

    def distort_px(self, points_px) -> np.ndarray:
        """The inverse of :meth:`undistort_px`: where ideal-lens pixels appear in the frame."""
        return self._distort_table(np.asarray(points_px, np.float64).reshape(-1, 2))

    def _undistort_exact(self, points_px: np.ndarray) -> np.ndarray:
        pts = points_px.reshape(-1, 1, 2)
        k = self.camera_matrix
        if self.model == "fisheye":
            out = cv2.fisheye.undistortPoints(pts, k, self.distortion, P=k)
        else:
            # Far more iterations than undistortPoints' five: exact to 1e-6 px even in a wide
            # frame's corners (20 left 0.15 px at 1920x1080); most points stop early.
            if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4
                out = cv2.undistortPointsIter(pts, k, self.distortion, None, k, _ITERATE)
            else:  # OpenCV 5 took the criteria into undistortPoints
                out = cv2.undistortPoints(pts, k, self.distortion, None, None, k, _ITERATE)
        return out.reshape(-1, 2)

    def _distort_exact(self, points_px: np.ndarray) -> np.ndarray:
        norm = np.column_stack([points_px, np.ones(len(points_px))]) @ self._k_inv.T
        obj = norm.reshape(-1, 1, 3)
        zero = np.zeros(3)
        if self.model == "fisheye":
            # Contiguous: OpenCV reads a strided view's memory as if it were packed.
            flat = np.ascontiguousarray(norm[:, :2]).reshape(-1, 1, 2)
            out = cv2.fisheye.distortPoints(flat, self.camera_matrix, self.distortion)
        else:
            out, _ = cv2.projectPoints(obj, zero, zero, self.camera_matrix, self.distortion)
        return out.reshape(-1, 2)

    def to_dict(self) -> dict:
        return {
            "schema_version": _SCHEMA,
            "camera": self.camera,
            "model": self.model,
            "image_size": list(self.image_size),
            "camera_matrix": self.camera_matrix.tolist(),
            "distortion": self.distortion.tolist(),
            "rms_px": round(float(self.rms_px), 4),
        }

    @classmethod
    def from_dict(cls, data: dict) -> LensModel:
        """Build from saved data; anything missing or malformed raises ValueError."""
        if not isinstance(data, dict):
            raise ValueError("a lens file holds one JSON object")  # noqa: TRY004 (bad file)
        try:
            return cls(
                camera_matrix=np.array(data["camera_matrix"], np.float64),
                distortion=np.array(data["distortion"], np.float64),
                image_size=tuple(data["image_size"]),  # type: ignore[arg-type]
                model=str(data.get("model", "standard")),
                rms_px=float(data.get("rms_px", 0.0)),
                camera=str(data.get("camera", "")),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(f"bad lens data: {exc}") from None

    def save(self, path: str | Path) -> None:
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(path.suffix + ".tmp")
        tmp.write_text(json.dumps(self.to_dict(), indent=1), encoding="utf-8")
        tmp.replace(path)

    @classmethod
    def load(cls, path: str | Path) -> LensModel:
        """Read a lens file; a missing or malformed file raises ValueError with the reason."""
        try:
            data = json.loads(Path(path).read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise ValueError(f"cannot read lens file {path}: {exc}") from None
        return cls.from_dict(data)


def lens_path(folder: str | Path, camera: str) -> Path:
    """The lens file of one camera inside the settings ``folder`` (names made file-safe)."""
    safe = re.sub(r"[^A-Za-z0-9_.-]+", "_", camera).strip("._") or "camera"
    return Path(folder) / "lenses" / f"{safe}.json"


def board_points_mm(cols: int, rows: int, square_mm: float) -> np.ndarray:
    """The inner corners of a checkerboard with ``cols`` x ``rows`` inner corners (N x 3)."""
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2).astype(np.float64)
    return np.column_stack([grid * square_mm, np.zeros(len(grid))])


def find_board(gray: np.ndarray, cols: int, rows: int) -> np.ndarray | None:
    """Sub-pixel inner corners (N x 2) of a checkerboard in a grey frame, or None."""
    found, corners = cv2.findChessboardCorners(
        gray,
        (cols, rows),
        flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE,
    )
    if not found:
        return None
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.01)
    corners = cv2.cornerSubPix(gray, corners, (5, 5), (-1, -1), criteria)
    return corners.reshape(-1, 2).astype(np.float64)


@dataclass
class LensCalibration:
    """The result of :func:`calibrate_lens`: the model and what it was made from."""

    lens: LensModel
    views_used: int
    views_rejected: int
    per_view_rms_px: list[float]


def calibrate_lens(
    views_corners_px: Sequence[np.ndarray],
    cols: int,
    rows: int,
    square_mm: float,
    image_size: tuple[int, int],
    *,
    model: str = "auto",
    camera: str = "",
) -> LensCalibration:
    """Calibrate from the board's corners found in several views (see :func:`find_board`).

    ``model`` "standard", "fisheye", or "auto": the standard model, unless the fisheye model
    reprojects clearly better (a lens wider than the standard polynomial can follow).

    Raises
    ------
    ValueError
        With fewer than three views, or if OpenCV cannot calibrate from them.
    """
    views = [np.asarray(v, np.float64).reshape(-1, 2) for v in views_corners_px if v is not None]
    if len(views) < 3:
        raise ValueError(f"lens calibration needs at least 3 views of the board, got {len(views)}")
    if not (math.isfinite(square_mm) and square_mm > 0):
        raise ValueError("the board's square size must be positive (mm)")
    obj = board_points_mm(cols, rows, square_mm)
    results = []
    if model in ("auto", "standard"):
        results.append(_calibrate_standard(views, obj, image_size))
    if model in ("auto", "fisheye"):
        try:
            results.append(_calibrate_fisheye(views, obj, image_size))
        except cv2.error:
            if model == "fisheye":
                raise ValueError("the fisheye calibration did not converge") from None
    if not results:
        raise ValueError(f"lens model must be auto, standard or fisheye, got {model!r}")
    # Prefer the standard model unless the fisheye one is clearly better.
    best = min(results, key=lambda r: r[0] * (1.0 if r[1].model == "standard" else 1.25))
    _, lens, per_view = best
    lens.camera = camera
    return LensCalibration(lens, len(views), 0, per_view)


def _per_view(obj, views, rvecs, tvecs, project) -> list[float]:
    out = []
    for v, r, t in zip(views, rvecs, tvecs):
        proj = project(obj, r, t).reshape(-1, 2)
        out.append(float(np.sqrt(np.mean(np.sum((proj - v) ** 2, axis=1)))))
    return out


def _calibrate_standard(views, obj, image_size):
    objs = [obj.astype(np.float32)] * len(views)
    imgs = [v.astype(np.float32).reshape(-1, 1, 2) for v in views]
    try:
        rms, k, dist, rvecs, tvecs = cv2.calibrateCamera(objs, imgs, image_size, None, None)
    except cv2.error as exc:
        raise ValueError(f"OpenCV could not calibrate from these views: {exc}") from None
    lens = LensModel(k, dist.ravel()[:5], image_size, "standard", float(rms))

    def project(o, r, t):
        return cv2.projectPoints(o, r, t, k, dist)[0]

    return float(rms), lens, _per_view(obj, views, rvecs, tvecs, project)


def _calibrate_fisheye(views, obj, image_size):
    objs = [obj.reshape(-1, 1, 3).astype(np.float64)] * len(views)
    imgs = [v.reshape(-1, 1, 2).astype(np.float64) for v in views]
    flags = cv2.fisheye.CALIB_RECOMPUTE_EXTRINSIC | cv2.fisheye.CALIB_FIX_SKEW
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-6)
    rms, k, d, rvecs, tvecs = cv2.fisheye.calibrate(
        objs, imgs, image_size, None, None, flags=flags, criteria=criteria
    )
    lens = LensModel(k, d.ravel(), image_size, "fisheye", float(rms))

    def project(o, r, t):
        return cv2.fisheye.projectPoints(o.reshape(-1, 1, 3), r, t, k, d)[0]

    return float(rms), lens, _per_view(obj, views, rvecs, tvecs, project)
