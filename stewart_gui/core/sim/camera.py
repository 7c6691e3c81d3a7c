"""The virtual camera: what a camera straight above the platform would see.

A pinhole camera looks down the -z axis at the plate's home centre from ``distance_mm`` above
it. The plate (dark, on a lighter table) is drawn through the perspective of its actual pose, the
ball in its colour where it sits on the plate (its centre one radius above the surface, along the
plate's normal), then a lighting gradient and sensor noise are applied. Image x runs right = +x
and image up = +y, so pixel ``(u, v) = (cx + f·X/d, cy − f·Y/d)`` for a point at depth d.

Rendering is a handful of OpenCV calls into buffers allocated once: the noise is a window, at an
offset a seeded generator picks each frame, into one pre-generated field a little larger than
the image, so runs are deterministic per seed.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from stewart_gui.core.vision.pipeline import ROTATIONS_DEG, orientation_matrix

_SHIFT = 4  # sub-pixel bits for OpenCV drawing
_ONE = 1 << _SHIFT


@dataclass
class CameraConfig:
    """The virtual camera.

    distance_mm: height of the camera above the plate's home centre. plate_fill: the fraction of
    the image height the level plate spans (sets the focal length). noise_sigma: sensor noise,
    grey levels (0 for none). gradient: relative brightness change across the image (0 for even
    light). fps and latency_frames are read by :class:`~stewart_gui.core.sim.rig.SimRig`.
    """

    width_px: int = 640
    height_px: int = 480
    distance_mm: float = 800.0
    plate_fill: float = 0.8
    fps: float = 60.0
    latency_frames: int = 1
    noise_sigma: float = 3.0
    gradient: float = 0.25
    table_bgr: tuple[int, int, int] = (175, 180, 185)
    plate_bgr: tuple[int, int, int] = (30, 30, 32)
    rotation_deg: int = 0
    mirrored: bool = False


class VirtualCamera:
    """Renders frames of the plate and ball.

    Parameters
    ----------
    config : CameraConfig
        Image size, optics, noise and light.
    plate_size_mm : float
        Side of the square plate.
    seed : int
        Seeds the noise.
    """

    _NOISE_MARGIN = 48  # the noise field is this much larger than the image each way

    def __init__(self, config: CameraConfig, plate_size_mm: float, seed: int = 0) -> None:
        self.config = config
        self.plate_size_mm = plate_size_mm
        self.rng = np.random.default_rng(seed)
        w, h = config.width_px, config.height_px
        self.focal_px = config.plate_fill * h * config.distance_mm / plate_size_mm
        self.cx = (w - 1) / 2.0
        self.cy = (h - 1) / 2.0
        self._frame = np.empty((h, w, 3), np.uint8)
        self._background = np.empty_like(self._frame)
        self._background[:] = config.table_bgr
        half = plate_size_mm / 2.0
        self._corners = np.array(
            [[-half, half, 0.0], [half, half, 0.0], [half, -half, 0.0], [-half, -half, 0.0]]
        )
        self._pts = np.empty((4, 2), np.int32)
        self.version = 0  # counts the changes that make a frame drawn before look different
        self.set_orientation(config.rotation_deg, config.mirrored)
        self.set_gradient(config.gradient)
        self.set_noise(config.noise_sigma)

    def set_orientation(self, rotation_deg: int, mirrored: bool) -> None:
        """Mount the camera turned by ``rotation_deg`` (0, 90, 180, 270) and/or mirrored."""
        if rotation_deg not in ROTATIONS_DEG:
            raise ValueError(f"camera rotation must be one of {ROTATIONS_DEG}, not {rotation_deg}")
        self.config.rotation_deg, self.config.mirrored = int(rotation_deg), bool(mirrored)
        self._view = np.linalg.inv(orientation_matrix(rotation_deg, mirrored))
        self.version += 1

    def set_gradient(self, gradient: float) -> None:
        """Lighting: brightness falls by ``gradient`` from the top-left to the bottom-right."""
        self.config.gradient = gradient
        self.version += 1
        h, w = self._frame.shape[:2]
        if gradient <= 0.0:
            self._gain = None
            return
        ramp = (np.add.outer(np.arange(h) / h, np.arange(w) / w) / 2.0).astype(np.float32)
        gain = np.clip(255.0 * (1.0 - gradient * ramp), 0, 255).astype(np.uint8)
        self._gain = cv2.merge([gain, gain, gain])

    def set_noise(self, sigma: float) -> None:
        """Sensor noise with standard deviation ``sigma`` grey levels (0: none)."""
        self.config.noise_sigma = sigma
        if sigma <= 0.0:
            self._noise = None
            return
        h, w, c = self._frame.shape
        m = self._NOISE_MARGIN
        field = self.rng.standard_normal((h + m, w + m, c), dtype=np.float32)
        field *= sigma
        self._noise = (
            np.clip(field, 0, 255).astype(np.uint8),
            np.clip(-field, 0, 255).astype(np.uint8),
        )

    def project(self, points_mm: np.ndarray) -> np.ndarray:
        """Pixel (u, v) of base-frame points (N×3, mm, relative to the plate's home centre)."""
        depth = self.config.distance_mm - points_mm[:, 2]
        x = self.focal_px * points_mm[:, 0] / depth
        y = self.focal_px * points_mm[:, 1] / depth
        view = self._view
        if view[0, 0] != 1.0 or view[1, 1] != 1.0:
            x, y = view[0, 0] * x + view[0, 1] * y, view[1, 0] * x + view[1, 1] * y
        return np.stack([self.cx + x, self.cy - y], axis=1)

    def ball_pixel(self, rotation: np.ndarray, offset_mm, ball_xy_mm, radius_mm: float):
        """Pixel centre and radius of a ball at ``ball_xy_mm`` on the plate."""
        centre = np.asarray(offset_mm, float) + rotation @ np.array(
            [ball_xy_mm[0], ball_xy_mm[1], radius_mm]
        )
        depth = self.config.distance_mm - centre[2]
        uv = self.project(centre[None, :])[0]
        return uv, self.focal_px * radius_mm / depth

    def render(
        self,
        rotation: np.ndarray,
        offset_mm,
        ball_xy_mm,
        radius_mm: float,
        colour_bgr,
        *,
        ball_visible: bool = True,
        noise: bool = True,
    ) -> np.ndarray:
        """One frame (a buffer reused by the next call: copy it to keep it); with ``noise``
        False, without the sensor noise (:meth:`add_noise` adds it later, as it would have).

        Parameters
        ----------
        rotation : ndarray
            The plate's rotation matrix (3×3), as
            :func:`stewart_gui.core.geometry.rotation_matrix` gives it.
        offset_mm : array_like
            The plate's translation from home (x, y, z), mm.
        ball_xy_mm : tuple of float
            Ball contact point in the plate's frame.
        radius_mm : float
            Ball radius.
        colour_bgr : tuple of int
            Ball colour.
        ball_visible : bool
            False draws no ball (it has fallen off).
        """
        img = self._frame
        np.copyto(img, self._background)
        world = self._corners @ rotation.T + np.asarray(offset_mm, float)
        np.multiply(self.project(world), _ONE, out=world[:, :2])
        np.rint(world[:, :2], out=world[:, :2])
        self._pts[:] = world[:, :2]
        cv2.fillConvexPoly(img, self._pts, self.config.plate_bgr, cv2.LINE_AA, _SHIFT)
        if ball_visible:
            uv, r_px = self.ball_pixel(rotation, offset_mm, ball_xy_mm, radius_mm)
            cv2.circle(
                img,
                (round(uv[0] * _ONE), round(uv[1] * _ONE)),
                round(r_px * _ONE),
                colour_bgr,
                -1,
                cv2.LINE_AA,
                _SHIFT,
            )
        if self._gain is not None:
            cv2.multiply(img, self._gain, dst=img, scale=1.0 / 255.0)
        if noise:
            self.add_noise(img)
        return img

    def add_noise(self, img: np.ndarray) -> None:
        """The sensor noise on ``img``, in place (one draw of the camera's generator)."""
        if self._noise is not None:
            dy, dx = self.rng.integers(self._NOISE_MARGIN, size=2)
            h, w = img.shape[:2]
            cv2.add(img, self._noise[0][dy : dy + h, dx : dx + w], dst=img)
            cv2.subtract(img, self._noise[1][dy : dy + h, dx : dx + w], dst=img)
