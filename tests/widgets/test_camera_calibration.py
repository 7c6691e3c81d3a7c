"""Camera pane and calibration dialog: plate not found is said, the outline editor fixes it,
markers, the axis check and the lens wizard through the station."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core.vision import synth
from stewart_gui.core.vision.lens import find_board
from tests.widgets.helpers import SynthSource

# Rendered frames are put into the window's own station as its preview source.
pytestmark = pytest.mark.loop_in_process


@pytest.fixture
def camera(window):
    session = window.session
    session.stop()
    source = SynthSource(ball_mm=(40.0, -30.0), colour_bgr=synth.ORANGE_BGR)
    source.scene.show_plate = False  # a plate the pipeline cannot see
    session.preview_source = source
    session.pipeline.config.camera_focal_px = synth.SynthCamera().focal_px
    session.pipeline.config.ball_diameter_mm = 40.0
    from stewart_gui.core.vision import HsvRange

    session.pipeline.config.ball = HsvRange()
    session.pipeline.reset()
    pane = window.panes["dock_camera"]
    assert pane.refresh()
    return pane


def test_plate_not_found_is_said_and_the_outline_editor_fixes_it(camera):
    status = camera.plate_status
    assert status.text() == "plate not found: draw its outline or use markers"
    assert "c62828" in status.styleSheet()  # in red
    # The ball is still followed in pixels and shown as such.
    truth = camera.session.preview_source.truth
    assert np.hypot(*np.subtract(camera.view.ball_px, truth.balls_px[0])) < 1.0
    assert "no mm" in camera.view.label_item.textItem.toPlainText()
    # Draw the outline: the editor starts from a box, each corner dragged onto the plate's.
    camera.outline_button.setChecked(True)
    roi = camera.view._outline_roi
    assert roi is not None and len(roi.getHandles()) == 4
    import pyqtgraph as pg

    for handle, corner in zip(roi.getHandles(), truth.plate_corners_px):
        roi.movePoint(handle, roi.mapToParent(roi.mapFromParent(pg.Point(*corner))), finish=True)
    camera.outline_button.setChecked(False)
    assert np.array(camera.session.settings.plate_corners_px) == pytest.approx(
        truth.plate_corners_px, abs=0.5
    )
    assert camera.refresh()
    assert camera.plate_status.text() == "Plate found (outline drawn by hand)"
    det = camera.session.last_detection
    assert det.ball_mm == pytest.approx((40.0, -30.0), abs=1.5)


def test_calibration_dialog_markers_sheet_and_mounting(camera, tmp_path, qtbot):
    camera.calibrate_button.click()
    dialog = camera._calibration_dialog
    station = camera.session.station
    dialog.markers_box.setChecked(True)
    assert station.vision_config.markers
    assert camera.refresh()
    assert "use markers" in camera.plate_status.text()  # no markers in view
    dialog.write_sheet(str(tmp_path / "m.png"))
    assert (tmp_path / "m.png").read_bytes().startswith(b"\x89PNG")
    dialog.rotation_combo.setCurrentIndex(dialog.rotation_combo.findData(180))
    dialog.mirror_box.setChecked(True)
    assert station.vision_config.camera_rotation_deg == 180
    assert station.vision_config.camera_mirrored
    assert dialog.axis_label.text() == "Axis check not run yet."
    dialog.close()


def test_axis_check_from_the_dialog_on_the_simulator(window, qtbot):
    station = window.session.station
    pane = window.panes["dock_camera"]
    pane.calibrate_button.click()
    dialog = pane._calibration_dialog
    # Mount the simulator's camera turned by 90°: the check finds it, Start waits for Apply.
    dialog.sim_rotation_combo.setCurrentIndex(dialog.sim_rotation_combo.findData(90))
    assert station.simulator.camera.config.rotation_deg == 90
    dialog.start_axis_check()
    qtbot.waitUntil(lambda: not dialog.axis_check_running, timeout=15000)
    result = station.axis_check
    assert result is not None and result.ok
    assert (result.rotation_deg, result.mirrored) == (90, False)
    assert "Start is refused" in dialog.axis_label.text()
    assert dialog.apply_button.isEnabled()
    dialog.apply_button.click()
    assert dialog.rotation_combo.currentData() == 90
    assert station.start_refusal() is None
    assert dialog.axis_label.text() == "Axis check: camera turned 90°."
    dialog.close()


def test_lens_wizard_shows_the_reprojection_error_live(camera):
    camera.calibrate_button.click()
    dialog = camera._calibration_dialog
    dialog._on_wizard_clicked()
    wizard = dialog.wizard
    cam = synth.SynthCamera(lens_k1=-0.3)
    poses = [
        (0, 0, 0, (0, 0)),
        (15, 0, 5, (-60, 40)),
        (-15, 10, -5, (60, -40)),
        (0, -18, 10, (50, 50)),
    ]
    assert not wizard.capture(np.zeros((480, 640, 3), np.uint8))  # no board: said, not added
    assert "No 9 x 6 board" in wizard.status.text()
    for roll, pitch, yaw, offset in poses:
        image, _ = synth.render_checkerboard(
            9, 6, 25.0, camera=cam, roll_deg=roll, pitch_deg=pitch, yaw_deg=yaw, offset_mm=offset
        )
        assert find_board(image, 9, 6) is not None
        assert wizard.capture(image)
    assert "reprojection error" in wizard.status.text()
    assert wizard.calibration.lens.rms_px < 0.5
    wizard.save()
    assert camera.session.station.vision_config.lens is not None
    assert camera.session.station.lens_file().is_file()
    wizard.close()
    dialog.close()
