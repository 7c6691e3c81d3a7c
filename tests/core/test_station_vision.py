"""Vision calibration through the station: the axis check on the simulator's turned camera,
Start refused while the setting disagrees, lens files per camera, marker mode and sheet."""

from __future__ import annotations

import time

import pytest

from stewart_gui.core.station import Station
from stewart_gui.core.vision.synth import SynthCamera
from stewart_gui.settings import Settings


def _wait(predicate, timeout_s: float = 5.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.01)
    return predicate()


@pytest.fixture
def station(tmp_path):
    settings = Settings()
    settings.sim.camera_rotation_deg = 270  # the virtual camera is mounted turned and mirrored
    settings.sim.camera_mirrored = True
    st = Station(settings, config_dir=tmp_path)
    st.messages = []
    st.message.connect(lambda text, _ms: st.messages.append(text))
    st.prepare()
    yield st
    st.shutdown()


def test_axis_check_finds_the_turned_camera_and_start_waits_for_it(station):
    result = station.run_axis_check()
    assert result is not None and result.ok, station.messages
    assert (result.rotation_deg, result.mirrored) == (270, True)
    assert "apply it before starting" in station.messages[-1]
    station.start()
    assert not station.running
    assert station.messages[-1].startswith("Cannot start: the axis check found")
    assert station.apply_axis_check()
    assert station.vision_config.camera_rotation_deg == 270
    assert station.vision_config.camera_mirrored
    assert station.start_refusal() is None
    station.start()
    assert _wait(lambda: station.running and station.loop.ticks > 5)
    station.stop()


def test_lens_is_saved_per_camera_and_used(station, tmp_path):
    lens = SynthCamera(lens_k1=-0.3).lens()
    station.set_lens(lens)
    assert station.lens_file().is_file()
    assert station.lens_file().parent == tmp_path / "lenses"
    assert station.vision_config.lens is lens
    # A fresh station on the same folder loads it for this camera.
    again = Station(Settings(), config_dir=tmp_path)
    assert again.vision_config.lens.distortion[0] == pytest.approx(-0.3)
    station.set_lens(None)
    assert not station.lens_file().exists() and station.vision_config.lens is None


def test_marker_mode_and_sheet(station, tmp_path):
    station.set_marker_mode(True, marker_mm=35)
    assert station.vision_config.markers and station.vision_config.marker_mm == 35
    assert station.settings.camera.markers
    path = station.write_marker_sheet(tmp_path / "sheet.pdf")
    assert path.read_bytes().startswith(b"%PDF")
    station.set_marker_mode(False)
    assert not station.vision_config.markers
