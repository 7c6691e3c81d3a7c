"""Lens calibration: a camera's intrinsics and distortion, found from checkerboard views.

Wide-angle webcams bend straight lines (barrel distortion), so a ball near the plate's edge
lands millimetres off. :func:`calibrate_lens` finds the camera matrix and distortion with
OpenCV's ``calibrateCamera`` (or the fisheye model, ``cv2.fisheye.calibrate``, for very wide
lenses) from views of a printed checkerboard; a :class:`LensModel` then corrects *points* (the
ball's centroid, the plate's outline and corners) with ``undistortPoints``, never the whole
frame, so it costs microseconds per frame. Models are JSON files, one per camera
(:func:`lens_path`).
"""

from __future__ import annotations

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
_ITERATE = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 20, 1e-7)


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

    def undistort_px(self, points_px) -> np.ndarray:
        """Where N x 2 pixel points would be seen through an ideal (distortion-free) lens with
        the same camera matrix."""
        pts = np.asarray(points_px, np.float64).reshape(-1, 1, 2)
        k = self.camera_matrix
        if self.model == "fisheye":
            out = cv2.fisheye.undistortPoints(pts, k, self.distortion, P=k)
        else:
            # More iterations than undistortPoints' five: exact to 0.01 px at the frame's edge.
            if hasattr(cv2, "undistortPointsIter"):  # OpenCV 4
                out = cv2.undistortPointsIter(pts, k, self.distortion, None, k, _ITERATE)
            else:  # OpenCV 5 took the criteria into undistortPoints
                out = cv2.undistortPoints(pts, k, self.distortion, None, None, k, _ITERATE)
        return out.reshape(-1, 2)

    def distort_px(self, points_px) -> np.ndarray:
        """The inverse of :meth:`undistort_px`: where ideal-lens pixels appear in the frame."""
        pts = np.asarray(points_px, np.float64).reshape(-1, 2)
        norm = np.column_stack([pts, np.ones(len(pts))]) @ self._k_inv.T
        obj = norm.reshape(-1, 1, 3)
        zero = np.zeros(3)
        if self.model == "fisheye":
            out = cv2.fisheye.distortPoints(
                norm[:, :2].reshape(-1, 1, 2), self.camera_matrix, self.distortion
            )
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
