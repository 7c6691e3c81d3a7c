"""Hardware choices: a missing camera falls back to the simulator; a real driver on loop://.

A device change waits for the loop's process to have opened the devices; what it says comes to
the status bar as a queued signal a moment later (``_says``)."""

from __future__ import annotations

import pytest


def _says(window, qtbot, text):
    qtbot.waitUntil(lambda: text in window.statusBar().currentMessage(), timeout=5000)


def test_a_missing_camera_falls_back_to_the_simulator_and_says_so(window, qtbot):
    hardware = window.panes["dock_hardware"]
    hardware.source_kind.setCurrentIndex(hardware.source_kind.findData("camera"))
    hardware.camera_index.setValue(63)  # no such camera here
    hardware.findChild(type(hardware.connect_button), "button_open_source").click()
    # The user's choice is kept (and saved); the simulator stands in, and the combos say so.
    assert window.session.settings.source.kind == "camera"
    assert "camera not available" in window.session.fallbacks["source"]
    assert window.session.source is window.session.simulator
    _says(window, qtbot, "camera not available")
    assert window.source_combo.currentData() == "sim"
    assert "camera not available" in window.source_combo.toolTip()
    assert hardware.source_kind.currentData() == "camera"  # the choice is kept, to try again
    assert "camera not available" in hardware.source_kind.toolTip()
    assert "camera not available" in hardware.message.text()
    window.session.save()
    from stewart_gui import settings as settings_io

    saved, _problem = settings_io.load_settings(window.session.config_dir)
    assert saved.source.kind == "camera" and saved.source.camera_index == 63


def test_a_missing_video_file_is_refused_with_a_message(window, qtbot, tmp_path):
    window.session.configure_source("video", video_path=str(tmp_path / "nothing.mp4"))
    assert window.session.settings.source.kind == "video"
    assert window.session.source is window.session.simulator
    _says(window, qtbot, "camera not available")


@pytest.mark.loop_in_process  # the board's counters, read here
def test_maestro_driver_over_a_loop_url_connects_and_counts(window, qtbot):
    hardware = window.panes["dock_hardware"]
    hardware.board_kind.setCurrentIndex(hardware.board_kind.findData("maestro"))
    hardware.port_combo.setCurrentText("loop://")
    hardware.connect_button.click()
    session = window.session
    assert session.settings.board.kind == "maestro"
    assert session.board is not session.simulator and session.board.connected
    assert "maestro on loop://" in hardware.link_label.text()
    sent = session.board.read_status().counters.sent
    assert session.level_platform()
    assert session.board.read_status().counters.sent == sent + 1
    hardware.disconnect_button.click()
    assert not session.board.connected


def test_a_firmware_board_on_a_missing_port_is_not_connected_and_says_why(window, qtbot, tmp_path):
    hardware = window.panes["dock_hardware"]
    session = window.session
    hardware.board_kind.setCurrentIndex(hardware.board_kind.findData("firmware"))
    missing = str(tmp_path / "ttyUSB9")  # no such device
    hardware.port_combo.setCurrentText(missing)
    hardware.connect_button.click()
    assert session.settings.board.kind == "firmware" and session.settings.board.port == missing
    assert session.board is session.simulator
    assert "board not connected" in session.fallbacks["board"]
    assert "Board not connected" in hardware.message.text()
    assert "Board connected" not in hardware.message.text()
    _says(window, qtbot, "board not connected")
    qtbot.waitUntil(lambda: window.board_combo.currentData() == "sim")  # what is in use
    assert hardware.board_kind.currentData() == "firmware"  # what was chosen, to try again
    # Picking the simulator again clears the fallback.
    session.choose_board("sim")
    assert not session.fallbacks and session.settings.board.kind == "sim"


def test_a_saved_board_on_a_missing_port_is_reported_at_launch(
    qtbot, make_window, config_dir, tmp_path
):
    import json

    from stewart_gui import settings as settings_io

    config_dir.mkdir(parents=True)
    (config_dir / settings_io.SETTINGS_FILE).write_text(
        json.dumps({"board": {"kind": "firmware", "port": str(tmp_path / "gone")}})
    )
    win = make_window(config_dir)
    assert "board not connected" in win.session.fallbacks["board"]
    qtbot.waitUntil(lambda: win.session.state == "IDLE")  # on the simulator, ready, saying why
    _says(win, qtbot, "board not connected")
    assert win.session.settings.board.kind == "firmware"
    win.close()


def test_port_list_refreshes(window):
    hardware = window.panes["dock_hardware"]
    ports = hardware.refresh_ports()
    assert hardware.port_combo.count() == len(ports)
    assert "port" in hardware.link_label.text()


@pytest.mark.loop_in_process  # reads the simulator's camera here
def test_plate_size_sets_the_millimetre_scale(window, qtbot):
    # The plate's corners in the image map to ± half the side given, in mm.
    import numpy as np

    from stewart_gui.core.vision.plate import apply_homography

    session = window.session
    frames = []
    qtbot.waitUntil(
        lambda: bool(frames.append(session.simulator.read()) or frames[-1]), timeout=3000
    )
    window.panes["dock_hardware"].plate_size.setValue(400.0)
    assert session.settings.plate_size_mm == 400.0
    det = session.pipeline.process(frames[-1].image_bgr)
    corners_mm = apply_homography(det.homography, det.plate_corners_px)
    np.testing.assert_allclose(np.abs(corners_mm), 200.0, atol=1e-6)


def test_finding_cameras_runs_off_the_gui_thread(window, qtbot):
    hardware = window.panes["dock_hardware"]
    hardware.find_cameras.click()
    # The click returned at once: the search is under way, the button waits for it.
    assert hardware.finding_cameras
    assert not hardware.find_cameras.isEnabled()
    assert "Looking" in hardware.cameras_label.text()
    assert not hardware._on_find_cameras()  # one search at a time
    qtbot.waitUntil(lambda: not hardware.finding_cameras, timeout=30000)
    assert hardware.find_cameras.isEnabled()
    text = hardware.cameras_label.text()
    assert text == "No camera answered" or text.startswith("#")
