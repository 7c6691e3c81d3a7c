"""Corner markers: four ArUco markers at the plate's corners give its outline under any light.

Markers 0, 1, 2, 3 of OpenCV's 4x4_50 dictionary go inside the plate's top-left, top-right,
bottom-right and bottom-left corners (as the camera sees the platform, +y up), printed upright
(their top toward the plate's +y edge), each with its outer corner ``inset_mm`` in from the
plate's corner (for a round plate: from the corners of the square inscribed in it). Every marker
corner found is a known plate point, so two markers or more give the homography (and so the
plate's tilt and outline) by a least-squares fit, with the others covered by a hand.

:func:`write_marker_sheet` writes a printable A4 sheet, PNG (with its resolution recorded) and
PDF (written here: one page with the sheet as a lossless image at true size).
"""

from __future__ import annotations

import struct
import zlib
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from stewart_gui.core.vision.plate import apply_homography, plate_corners_mm

DICTIONARY = cv2.aruco.DICT_4X4_50
CORNER_NAMES = ("top-left", "top-right", "bottom-right", "bottom-left")
A4_MM = (210.0, 297.0)


@dataclass(frozen=True)
class MarkerLayout:
    """Where the four markers sit on the plate (mm)."""

    plate_width_mm: float = 300.0
    plate_height_mm: float = 300.0
    plate_shape: str = "rectangle"
    marker_mm: float = 30.0
    inset_mm: float = 0.0

    def __post_init__(self) -> None:
        half = min(self.plate_width_mm, self.plate_height_mm) / 2
        if not (
            0 < self.marker_mm and 0 <= self.inset_mm and self.marker_mm + self.inset_mm < half
        ):
            raise ValueError("markers must be positive and fit inside the plate's corners")

    def marker_corners_mm(self) -> np.ndarray:
        """4 x 4 x 2: for marker i, its corners in ArUco's order (TL, TR, BR, BL as printed)."""
        anchors = plate_corners_mm(self.plate_width_mm, self.plate_height_mm, self.plate_shape)
        out = np.empty((4, 4, 2))
        m, d = self.marker_mm, self.inset_mm
        for i, (ax, ay) in enumerate(anchors):
            sx, sy = -np.sign(ax), -np.sign(ay)  # toward the plate's centre
            xs = sorted([ax + sx * d, ax + sx * (d + m)])
            ys = sorted([ay + sy * d, ay + sy * (d + m)])
            x0, x1, y0, y1 = xs[0], xs[1], ys[0], ys[1]
            out[i] = [[x0, y1], [x1, y1], [x1, y0], [x0, y0]]
        return out


@dataclass
class MarkerFit:
    """The plate as the markers give it: homography (image px -> plate mm), the plate's
    corners in pixels (TL, TR, BR, BL) and which markers were seen."""

    homography: np.ndarray
    corners_px: np.ndarray
    ids: list[int]
    rms_mm: float


_detectors: dict[int, cv2.aruco.ArucoDetector] = {}


def _detector() -> cv2.aruco.ArucoDetector:
    det = _detectors.get(DICTIONARY)
    if det is None:
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
        det = cv2.aruco.ArucoDetector(cv2.aruco.getPredefinedDictionary(DICTIONARY), params)
        _detectors[DICTIONARY] = det
    return det


def detect_markers(gray: np.ndarray) -> dict[int, np.ndarray]:
    """Corner markers found in a grey frame: id -> 4 x 2 corners (px), ids 0..3 only."""
    corners, ids, _ = _detector().detectMarkers(gray)
    if ids is None:
        return {}
    return {
        int(i): c.reshape(4, 2).astype(np.float64)
        for i, c in zip(ids.ravel(), corners)
        if 0 <= int(i) < 4
    }


def fit_markers(found: dict[int, np.ndarray], layout: MarkerLayout, undistort=None):
    """The plate from markers found (at least two): a :class:`MarkerFit`, or None."""
    if len(found) < 2:
        return None
    ids = sorted(found)
    img = np.vstack([found[i] for i in ids])
    if undistort is not None:
        img = undistort(img)
    mm = layout.marker_corners_mm()[ids].reshape(-1, 2)
    h, _ = cv2.findHomography(img, mm, 0)
    if h is None:
        return None
    rms = float(np.sqrt(np.mean(np.sum((apply_homography(h, img) - mm) ** 2, axis=1))))
    plate_mm = plate_corners_mm(layout.plate_width_mm, layout.plate_height_mm, layout.plate_shape)
    corners = apply_homography(np.linalg.inv(h), plate_mm)
    return MarkerFit(h, corners, ids, rms)


def find_plate_markers(gray: np.ndarray, layout: MarkerLayout, undistort=None):
    """Detect and fit in one call (see :func:`fit_markers`)."""
    return fit_markers(detect_markers(gray), layout, undistort)


# -- the printable sheet ----------------------------------------------------------------------


def marker_sheet(layout: MarkerLayout, dpi: int = 300) -> np.ndarray:
    """An A4 page (grey image at ``dpi``) with the four markers at true size and labels."""
    px_per_mm = dpi / 25.4
    w, h = (round(v * px_per_mm) for v in A4_MM)
    page = np.full((h, w), 255, np.uint8)
    side = round(layout.marker_mm * px_per_mm)
    dictionary = cv2.aruco.getPredefinedDictionary(DICTIONARY)
    margin = round(25 * px_per_mm)
    top = margin + round(20 * px_per_mm)
    bottom = h - margin - round(40 * px_per_mm) - side
    left, right = margin, w - margin - side
    positions = [(left, top), (right, top), (right, bottom), (left, bottom)]
    scale = dpi / 150
    for i, (x, y) in enumerate(positions):
        page[y : y + side, x : x + side] = cv2.aruco.generateImageMarker(dictionary, i, side)
        label = f"{i}: plate {CORNER_NAMES[i]} ({layout.marker_mm:g} mm)"
        cv2.putText(
            page, label, (x, y - round(4 * px_per_mm)), cv2.FONT_HERSHEY_SIMPLEX,
            0.5 * scale, 0, max(1, round(scale)), cv2.LINE_AA,
        )  # fmt: skip
    notes = [
        "Stewart GUI corner markers (ArUco 4x4_50, ids 0-3). Print at 100% (no scaling);",
        f"check: each black square is {layout.marker_mm:g} mm wide. Stick each one upright, top",
        f"toward the plate's +y edge, outer corner {layout.inset_mm:g} mm in from its plate corner.",
    ]
    for k, text in enumerate(notes):
        cv2.putText(
            page, text, (margin, h - margin - round((len(notes) - k) * 7 * px_per_mm)),
            cv2.FONT_HERSHEY_SIMPLEX, 0.42 * scale, 0, max(1, round(scale)), cv2.LINE_AA,
        )  # fmt: skip
    return page


def _png_with_dpi(gray: np.ndarray, dpi: int) -> bytes:
    """PNG bytes with a pHYs chunk, so that printing programs know the true size."""
    ok, buf = cv2.imencode(".png", gray)
    if not ok:
        raise ValueError("could not encode the marker sheet")
    data = buf.tobytes()
    ppm = round(dpi / 0.0254)
    body = b"pHYs" + struct.pack(">IIB", ppm, ppm, 1)
    chunk = struct.pack(">I", 9) + body + struct.pack(">I", zlib.crc32(body) & 0xFFFFFFFF)
    end_of_ihdr = 8 + 8 + 13 + 4  # signature, IHDR length+type, IHDR data, CRC
    return data[:end_of_ihdr] + chunk + data[end_of_ihdr:]


def _pdf_with_image(gray: np.ndarray, size_mm: tuple[float, float]) -> bytes:
    """A one-page PDF showing a grey image over the whole page of ``size_mm``."""
    h, w = gray.shape
    pw, ph = (v / 25.4 * 72 for v in size_mm)
    image = zlib.compress(np.ascontiguousarray(gray).tobytes(), 9)
    content = f"q {pw:.3f} 0 0 {ph:.3f} 0 0 cm /Im0 Do Q".encode()
    objects = [
        b"<< /Type /Catalog /Pages 2 0 R >>",
        b"<< /Type /Pages /Kids [3 0 R] /Count 1 >>",
        (
            f"<< /Type /Page /Parent 2 0 R /MediaBox [0 0 {pw:.3f} {ph:.3f}] "
            "/Resources << /XObject << /Im0 4 0 R >> >> /Contents 5 0 R >>"
        ).encode(),
        (
            f"<< /Type /XObject /Subtype /Image /Width {w} /Height {h} /ColorSpace /DeviceGray "
            f"/BitsPerComponent 8 /Filter /FlateDecode /Length {len(image)} >>\nstream\n"
        ).encode()
        + image
        + b"\nendstream",
        f"<< /Length {len(content)} >>\nstream\n".encode() + content + b"\nendstream",
    ]
    out = bytearray(b"%PDF-1.4\n%\xe2\xe3\xcf\xd3\n")
    offsets = []
    for n, body in enumerate(objects, start=1):
        offsets.append(len(out))
        out += f"{n} 0 obj\n".encode() + body + b"\nendobj\n"
    xref = len(out)
    out += f"xref\n0 {len(objects) + 1}\n0000000000 65535 f \n".encode()
    for off in offsets:
        out += f"{off:010d} 00000 n \n".encode()
    out += (
        f"trailer\n<< /Size {len(objects) + 1} /Root 1 0 R >>\nstartxref\n{xref}\n%%EOF\n"
    ).encode()
    return bytes(out)


def write_marker_sheet(path: str | Path, layout: MarkerLayout, dpi: int = 300) -> Path:
    """Write the sheet as PNG or PDF (by the file's suffix) and return the path written."""
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in (".png", ".pdf"):
        raise ValueError(f"marker sheet: write a .png or a .pdf, not {path.name!r}")
    page = marker_sheet(layout, dpi)
    data = _png_with_dpi(page, dpi) if suffix == ".png" else _pdf_with_image(page, A4_MM)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_bytes(data)
    return path
