"""Camera view and colour pane on really rendered frames: click to learn, track, set point."""

from __future__ import annotations

import numpy as np
import pytest
from PySide6.QtCore import QPoint, Qt

from stewart_gui.core.vision import synth
from tests.widgets.helpers import SynthSource

# Rendered frames are put into the window's own station as its preview source.
pytestmark = pytest.mark.loop_in_process


@pytest.fixture
def camera(window):
    session = window.session
    session.stop()
    session.preview_source = SynthSource(ball_mm=(40.0, -30.0), colour_bgr=synth.GREEN_BGR)
    # The pipeline knows this camera (so it corrects the parallax of the ball's centre).
    session.pipeline.config.camera_focal_px = synth.SynthCamera().focal_px
    session.pipeline.config.ball_diameter_mm = 40.0
    session.pipeline.config.ball = synth_default_range()
    session.pipeline.reset()
    pane = window.panes["dock_camera"]
    assert pane.refresh()
    return pane


def synth_default_range():
    from stewart_gui.core.vision import HsvRange

    return HsvRange()  # the default: an orange ball's hues


def _widget_point(view, x_px, y_px) -> QPoint:
    import pyqtgraph as pg

    scene = view.view.mapViewToScene(pg.Point(x_px, y_px))
    p = view.mapFromScene(scene)
    return QPoint(int(round(p.x())), int(round(p.y())))


def test_clicking_the_ball_learns_a_range_that_tracks_it(camera, qtbot):
    session = camera.session
    # The default range is for an orange ball: the green one is not seen.
    assert session.last_detection.ball_px is None
    bx, by = camera.session.preview_source.truth.balls_px[0]
    qtbot.mouseClick(
        camera.view.viewport(), Qt.MouseButton.LeftButton, pos=_widget_point(camera.view, bx, by)
    )
    green_hue = 60  # OpenCV hue of (50, 170, 40) BGR is about 58
    r = session.hsv_range
    assert r.h_min <= green_hue <= r.h_max
    assert session.settings.hsv_range == r.to_dict()
    # Move the ball: the learned range follows it, to within 1 mm of where it really is.
    camera.session.preview_source.scene.balls[0].x_mm = -70.0
    camera.session.preview_source.scene.balls[0].y_mm = 55.0
    for _ in range(3):
        camera.refresh()
    det = session.last_detection
    assert det.ball_mm == pytest.approx((-70.0, 55.0), abs=1.0)
    assert "ball" in camera.view.label_item.textItem.toPlainText()
    hsv = camera.window().panes["dock_hsv"]
    assert hsv.sliders["h"].value() == (r.h_min, r.h_max)


def test_shift_click_widens_the_range(camera, qtbot):
    bx, by = camera.session.preview_source.truth.balls_px[0]
    camera.session.learn_colour(bx, by)
    first = camera.session.hsv_range
    # Shift-click on the table: the range must now cover both colours.
    qtbot.mouseClick(
        camera.view.viewport(),
        Qt.MouseButton.LeftButton,
        Qt.KeyboardModifier.ShiftModifier,
        pos=_widget_point(camera.view, 20, 20),
    )
    wider = camera.session.hsv_range
    assert wider.s_min <= first.s_min and wider.v_min <= first.v_min


def test_right_click_puts_the_set_point_there(camera, qtbot):
    truth = camera.session.preview_source.truth
    bx, by = truth.balls_px[0]
    qtbot.mouseClick(
        camera.view.viewport(), Qt.MouseButton.RightButton, pos=_widget_point(camera.view, bx, by)
    )
    # The click is on the ball's centre, seen one radius above the plate; the set point is on
    # the plate: the parallax of a 20 mm radius seen from 700 mm, about 40 mm off centre, is
    # under 2 mm.
    assert camera.session.settings.setpoint_mm == pytest.approx(truth.balls_mm[0], abs=2.0)
    camera.refresh()
    sx, sy = camera.view.setpoint_item.getData()
    assert (sx[0], sy[0]) == pytest.approx((bx, by), abs=2.0)


def test_dragging_plate_corners_fixes_the_outline(camera):
    import pyqtgraph as pg

    camera.outline_button.setChecked(True)
    roi = camera.view._outline_roi
    detected = np.array(camera.view.corners_px)
    handle = roi.getHandles()[0]
    target = detected[0] + (-15.0, -10.0)
    roi.movePoint(handle, roi.mapToParent(roi.mapFromParent(pg.Point(*target))), finish=True)
    camera.outline_button.setChecked(False)
    fixed = np.array(camera.session.settings.plate_corners_px)
    assert fixed[0] == pytest.approx(target, abs=0.5)
    assert fixed[1:] == pytest.approx(detected[1:], abs=0.5)
    camera.refresh()
    assert np.array(camera.session.last_detection.plate_corners_px)[0] == pytest.approx(
        target, abs=1.0
    )
    camera.auto_button.click()
    assert camera.session.settings.plate_corners_px is None


def test_stage_selector_shows_the_mask(camera):
    camera.stage_combo.setCurrentIndex(camera.stage_combo.findData("mask"))
    assert camera.refresh()
    image = camera.view.image_item.image
    assert image.ndim == 2 and set(np.unique(image)) <= {0, 255}


def test_hsv_sliders_drive_the_pipeline_and_wrap_through_red(window):
    pane = window.panes["dock_hsv"]
    pane.sliders["h"].setValue((10, 170))
    assert (window.session.hsv_range.h_min, window.session.hsv_range.h_max) == (10, 170)
    pane.wrap_box.setChecked(True)  # red: hues 170-179 and 0-10
    r = window.session.hsv_range
    assert (r.h_min, r.h_max) == (170, 10) and r.wraps
    assert "through red" in pane.summary.text()
    red = np.full((4, 4, 3), (30, 30, 220), np.uint8)  # pure-ish red, hue near 0
    assert pane.update_mask(red).all()
    pane.wrap_box.setChecked(False)
    assert not pane.update_mask(red).any()


def test_profiles_save_load_and_refuse_damage(window):
    pane = window.panes["dock_hsv"]
    pane.sliders["s"].setValue((40, 200))
    pane.save_profile("green, daylight")
    pane.sliders["s"].setValue((100, 255))
    assert pane.load_profile("green, daylight")
    assert window.session.hsv_range.s_min == 40
    window.session.settings.hsv_profiles["broken"] = {"h_min": 900}
    before = window.session.hsv_range
    assert not pane.load_profile("broken")
    assert window.session.hsv_range == before
    assert "not used" in pane.message.text()


def test_mask_preview_updates_with_the_camera_pane_hidden(window, qtbot):
    window.docks["dock_camera"].hide()  # (by default the two are side by side)
    from stewart_gui.widgets.style import on_screen

    qtbot.waitUntil(lambda: not on_screen(window.panes["dock_camera"]), timeout=2000)
    pane = window.panes["dock_hsv"]
    qtbot.waitUntil(
        lambda: pane.mask_view.pixmap() is not None and not pane.mask_view.pixmap().isNull(),
        timeout=3000,
    )


def test_the_trail_is_cleared_when_the_ball_is_put_down_or_the_source_changes(window, qtbot):
    view = window.panes["dock_camera"].view
    pane = window.panes["dock_camera"]
    qtbot.waitUntil(lambda: pane.refresh() and len(view._trail) >= 3, timeout=5000)
    window.panes["dock_simulator"].place_ball(60.0, 60.0)
    x, _y = view.trail_item.getData()
    assert len(view._trail) == 0 and (x is None or len(x) == 0)
    qtbot.waitUntil(lambda: pane.refresh() and len(view._trail) >= 3, timeout=5000)
    window.session.choose_source("sim")  # the source is opened again
    assert len(view._trail) == 0


def test_the_mask_preview_blurs_with_the_pipelines_kernel(window):
    from stewart_gui.core.vision import HsvRange

    pane = window.panes["dock_hsv"]
    session = window.session
    session.set_hsv_range(HsvRange(0, 100, 100, 10, 255, 255))  # red
    frame = np.zeros((31, 31, 3), np.uint8)
    frame[15, 15] = (0, 0, 255)  # one red pixel on black
    config = session.pipeline.config
    try:
        config.blur_kernel_px = 1  # no blur: the pixel keeps its colour and is accepted
        assert pane.update_mask(frame)[15, 15] > 0
        config.blur_kernel_px = 15  # spread over 15x15 pixels it is too dark to be the ball
        assert not pane.update_mask(frame).any()
    finally:
        config.blur_kernel_px = 5


def test_the_swatch_shows_the_clicked_colour(window):
    session = window.session
    pane = window.panes["dock_hsv"]
    session.last_frame = np.full((60, 80, 3), (40, 120, 50), np.uint8)  # B, G, R: a dull green
    assert session.learn_colour(40, 30)
    assert "rgb(50,120,40)" in pane.swatch.styleSheet().replace(" ", "")


def test_slider_value_labels_are_not_cut_off(window, qtbot):
    from PySide6.QtGui import QFontMetrics

    pane = window.panes["dock_hsv"]
    window.docks["dock_hsv"].show()
    window.docks["dock_hsv"].raise_()
    qtbot.waitUntil(pane.isVisible, timeout=2000)
    for key, top in (("h", 179), ("s", 255), ("v", 255)):
        slider = pane.sliders[key]
        slider.setValue((0, top))
        labels = slider._handle_labels  # superqt's value labels, one per handle
        assert [lbl.text() for lbl in labels] == ["0", str(top)]
        for lbl in labels:
            g = lbl.geometry()
            assert g.left() >= 0 and g.right() < slider.width(), (key, lbl.text(), g)
            assert g.width() >= QFontMetrics(lbl.font()).horizontalAdvance(lbl.text())
