"""ArUco corner markers: the sheet prints at true size and the markers give the plate."""

from __future__ import annotations

import math
import struct
import zlib

import cv2
import numpy as np
import pytest

from stewart_gui.core.vision import HsvRange, VisionConfig, VisionPipeline
from stewart_gui.core.vision.markers import (
    A4_MM,
    DICTIONARY,
    MarkerLayout,
    detect_markers,
    marker_sheet,
    write_marker_sheet,
)
from stewart_gui.core.vision.plate import apply_homography
from stewart_gui.core.vision.synth import SynthBall, SynthCamera, SynthScene, _Projector, render

ORANGE = HsvRange(5, 110, 100, 25, 255, 255)
LAYOUT = MarkerLayout(300.0, 300.0, "rectangle", 40.0, 8.0)


def _png_dpi(data: bytes) -> float:
    i = data.index(b"pHYs")
    ppm_x, ppm_y, unit = struct.unpack(">IIB", data[i + 4 : i + 13])
    assert unit == 1 and ppm_x == ppm_y
    return ppm_x * 0.0254


def test_sheet_png_and_pdf_at_true_size(tmp_path):
    png = write_marker_sheet(tmp_path / "markers.png", LAYOUT, dpi=300)
    pdf = write_marker_sheet(tmp_path / "markers.pdf", LAYOUT, dpi=300)
    data = png.read_bytes()
    dpi = _png_dpi(data)
    assert dpi == pytest.approx(300, abs=0.01)
    image = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_GRAYSCALE)
    # The page is A4 at that resolution, and each marker's black square is 40 mm wide.
    assert image.shape[1] / dpi * 25.4 == pytest.approx(A4_MM[0], abs=0.2)
    assert image.shape[0] / dpi * 25.4 == pytest.approx(A4_MM[1], abs=0.2)
    found = detect_markers(image)
    assert sorted(found) == [0, 1, 2, 3]
    for corners in found.values():
        side_px = np.mean(np.linalg.norm(np.roll(corners, -1, axis=0) - corners, axis=1))
        assert side_px / dpi * 25.4 == pytest.approx(40.0, abs=0.3)
    # The PDF's page is A4 in points and shows the same image, losslessly.
    text = pdf.read_bytes()
    assert text.startswith(b"%PDF-1.4") and text.rstrip().endswith(b"%%EOF")
    box = text[text.index(b"/MediaBox [") + 11 :].split(b"]")[0].split()
    assert float(box[2]) / 72 * 25.4 == pytest.approx(210, abs=0.1)
    assert float(box[3]) / 72 * 25.4 == pytest.approx(297, abs=0.1)
    start = text.index(b"stream\n", text.index(b"/Subtype /Image")) + 7
    length = int(text[text.index(b"/Length", text.index(b"/Subtype /Image")) + 8 :].split()[0])
    pixels = np.frombuffer(zlib.decompress(text[start : start + length]), np.uint8)
    assert np.array_equal(pixels.reshape(image.shape), marker_sheet(LAYOUT, 300))
    with pytest.raises(ValueError, match="png or a .pdf"):
        write_marker_sheet(tmp_path / "markers.svg", LAYOUT)


def _scene_with_markers(scene: SynthScene, covered=(), layout=LAYOUT):
    """Render ``scene`` with the four markers printed on its plate (white margin included)."""
    frame = render(scene)
    proj = _Projector(scene)
    img = frame.image_bgr.copy()
    dictionary = cv2.aruco.getPredefinedDictionary(DICTIONARY)
    side = 240
    for i, quad_mm in enumerate(layout.marker_corners_mm()):
        if i in covered:
            continue
        # The marker with a white margin of a quarter of its size, warped to where it lies.
        margin = side // 4
        tile = np.full((side + 2 * margin,) * 2, 255, np.uint8)
        tile[margin:-margin, margin:-margin] = cv2.aruco.generateImageMarker(dictionary, i, side)
        centre = quad_mm.mean(axis=0)
        big_mm = centre + (quad_mm - centre) * (side + 2 * margin) / side
        dst = proj.plate_px(big_mm).astype(np.float32)
        src = np.float32(
            [[0, 0], [tile.shape[1], 0], [tile.shape[1], tile.shape[0]], [0, tile.shape[0]]]
        )
        warp = cv2.getPerspectiveTransform(src - 0.5, dst)
        h, w = img.shape[:2]
        grey = cv2.warpPerspective(tile, warp, (w, h), flags=cv2.INTER_AREA)
        inside = cv2.warpPerspective(np.full_like(tile, 255), warp, (w, h)) > 128
        img[inside] = np.repeat(grey[inside][:, None], 3, axis=1)
    return frame, img


@pytest.mark.parametrize(
    "roll, pitch, yaw, covered",
    [(0, 0, 0, ()), (6, -4, 10, ()), (-5, 5, -20, (2,)), (4, 6, 0, (0, 3))],
)
def test_markers_give_the_plate_and_its_tilt(roll, pitch, yaw, covered):
    scene = SynthScene(
        roll_deg=roll, pitch_deg=pitch, yaw_deg=yaw, balls=[SynthBall(60, -40)], noise_sigma=3,
        plate_bgr=(205, 205, 200), table_bgr=(40, 60, 90),
    )  # fmt: skip
    frame, img = _scene_with_markers(scene, covered)
    cfg = VisionConfig(
        ball=ORANGE, markers=True, marker_mm=LAYOUT.marker_mm, marker_inset_mm=LAYOUT.inset_mm,
        camera_focal_px=SynthCamera().focal_px,
    )  # fmt: skip
    det = VisionPipeline(cfg).process(img)
    assert det.plate_source == "markers"
    assert np.abs(det.plate_corners_px - frame.plate_corners_px).max() < 1.0
    assert math.dist(det.ball_mm, (60, -40)) <= 1.5
    # The plate's own points map to their mm through the homography.
    mm = apply_homography(det.homography, frame.plate_corners_px)
    assert np.abs(np.abs(mm) - 150).max() < 1.0


def test_markers_missing_is_plate_not_found():
    scene = SynthScene(balls=[SynthBall(0, 0)])
    cfg = VisionConfig(ball=ORANGE, markers=True)
    det = VisionPipeline(cfg).process(render(scene).image_bgr)
    assert det.status == "no plate" and det.ball_px is not None
    assert "use markers" in det.message


def test_markers_must_fit_the_plate():
    with pytest.raises(ValueError):
        VisionConfig(markers=True, marker_mm=200.0)


def test_markers_tell_a_round_plate_s_tilt():
    # An ellipse cannot tell which way a round plate tilts; its markers can.
    layout = MarkerLayout(300.0, 300.0, "round", 30.0, 6.0)
    scene = SynthScene(
        plate_shape="round", roll_deg=5, pitch_deg=-4, balls=[SynthBall(-50, 70)], noise_sigma=3,
        plate_bgr=(205, 205, 200), table_bgr=(40, 60, 90),
    )  # fmt: skip
    _frame, img = _scene_with_markers(scene, layout=layout)
    common = {"ball": ORANGE, "plate_shape": "round", "camera_focal_px": SynthCamera().focal_px}
    with_markers = VisionConfig(markers=True, marker_mm=30.0, marker_inset_mm=6.0, **common)
    det = VisionPipeline(with_markers).process(img)
    assert det.plate_source == "markers"
    assert math.dist(det.ball_mm, (-50, 70)) <= 1.5
    outline_only = VisionPipeline(VisionConfig(**common)).process(render(scene).image_bgr)
    assert math.dist(outline_only.ball_mm, (-50, 70)) > 3.0  # the ellipse alone is off
