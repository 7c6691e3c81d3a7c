"""A real camera's latency reaches the hardware rig and its latency compensation (issue 14):
from the settings (``camera.latency_ms``, which ``stewart-gui fit --apply`` fills), not 0."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from stewart_gui.core.rig import HardwareRig
from stewart_gui.core.station import Station
from stewart_gui.settings import Settings


@pytest.fixture
def camera_folder(tmp_path):
    """A folder of frames standing in for a real camera (a source that is not the simulator)."""
    folder = tmp_path / "frames"
    folder.mkdir()
    for i in range(3):
        cv2.imwrite(str(folder / f"frame{i}.png"), np.full((120, 160, 3), 40 * i, np.uint8))
    return folder


def _station(camera_folder, latency_ms: float) -> Station:
    settings = Settings()
    settings.source.kind = "video"
    settings.source.video_path = str(camera_folder)
    settings.controller = "tuned-pd"  # the preset that compensates the rig's delay
    settings.camera.latency_ms = latency_ms
    station = Station(settings)
    station.prepare()
    return station


def test_the_hardware_rig_takes_the_camera_latency_from_the_settings(camera_folder):
    station = _station(camera_folder, 80.0)
    try:
        rig = station.rig
        assert isinstance(rig, HardwareRig) and rig.source is not rig.simulator
        assert rig.camera_latency_s == pytest.approx(0.080)
        # tuned-pd predicts across latency + half a frame + the servos' 20 ms lag, and the
        # camera's part of it lies before the frame's (arrival) timestamp
        comp = station.loop.controller.compensation
        assert comp.stamp_lag_s == pytest.approx(0.080)
        assert comp.delay_s == pytest.approx(0.080 + 0.5 / rig.frame_rate_hz + 0.020)
        # the hardware status's latency counts the camera's
        assert station.rates()["latency_ms"] is None or station.rates()["latency_ms"] >= 80.0
    finally:
        station.shutdown()


def test_an_unknown_latency_stays_zero_and_a_bad_one_is_refused(camera_folder):
    station = _station(camera_folder, 0.0)
    try:
        assert station.rig.camera_latency_s == 0.0
    finally:
        station.shutdown()
    settings = Settings()
    settings.camera.latency_ms = 5000.0
    assert any("latency_ms" in p for p in settings.validate())
    with pytest.raises(ValueError, match="latency"):
        HardwareRig(None, None, geometry=None, calibration=None, camera_latency_s=float("nan"))
