"""Frame sources on files the tests write, and sources that fail."""

from __future__ import annotations

import threading
import time
import types
from pathlib import Path

import cv2
import numpy as np
import pytest

from stewart_gui.core import sources
from stewart_gui.core.sources import (
    CameraSource,
    FrameSource,
    ImageFolderSource,
    LatestFrameReader,
    SourceError,
    VideoFileSource,
    camera_backend,
    candidate_camera_indices,
    enumerate_cameras,
    open_source,
)


def numbered(i: int) -> np.ndarray:
    """A 64x48 frame whose grey level tells its number (survives JPEG coding)."""
    return np.full((48, 64, 3), 20 + 20 * i, np.uint8)


def number_of(image: np.ndarray) -> int:
    return round((float(image.mean()) - 20) / 20)


def write_video(path: Path, n: int, fps: float = 25.0) -> Path:
    writer = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), fps, (64, 48))
    assert writer.isOpened()
    for i in range(n):
        writer.write(numbered(i))
    writer.release()
    return path


def drain(source) -> list:
    frames = []
    while (frame := source.read()) is not None:
        frames.append(frame)
    return frames


def test_video_file_frames_in_order_with_timestamps(tmp_path):
    source = VideoFileSource(write_video(tmp_path / "run.avi", 8, fps=25.0))
    assert isinstance(source, FrameSource)
    source.open()
    frames = drain(source)
    assert source.ended
    assert [number_of(f.image_bgr) for f in frames] == list(range(8))
    assert [f.index for f in frames] == list(range(8))
    assert frames[5].timestamp_s == pytest.approx(5 / 25.0)
    assert source.frame_count == 8 and source.fps == pytest.approx(25.0)
    source.close()


def test_video_file_loops(tmp_path):
    source = VideoFileSource(write_video(tmp_path / "run.avi", 3), loop=True)
    source.open()
    numbers = [number_of(source.read().image_bgr) for _ in range(7)]
    assert numbers == [0, 1, 2, 0, 1, 2, 0]
    source.close()


def test_image_folder_in_natural_order(tmp_path):
    for i in (0, 1, 2, 10, 11):
        cv2.imwrite(str(tmp_path / f"frame{i}.png"), numbered(min(i, 4) if i < 10 else i - 7))
    (tmp_path / "notes.txt").write_text("not an image")
    source = ImageFolderSource(tmp_path, fps=10.0)
    source.open()
    frames = drain(source)
    assert [number_of(f.image_bgr) for f in frames] == [0, 1, 2, 3, 4]
    assert frames[3].timestamp_s == pytest.approx(0.3)
    assert source.ended


def test_realtime_playback_skips_to_the_due_frame(tmp_path):
    for i in range(60):
        cv2.imwrite(str(tmp_path / f"{i:03d}.png"), numbered(i % 10))
    source = ImageFolderSource(tmp_path, fps=500.0, realtime=True)
    source.open()
    time.sleep(0.006)  # at least three frame periods pass before the first read
    frame = source.read()
    assert frame is not None and frame.index >= 3
    assert number_of(frame.image_bgr) == frame.index % 10
    later = source.read()
    assert later is None or later.index > frame.index  # never an old frame


def test_unreadable_image_in_a_folder_is_reported(tmp_path):
    cv2.imwrite(str(tmp_path / "a.png"), numbered(0))
    (tmp_path / "b.png").write_bytes(b"not a png")
    source = ImageFolderSource(tmp_path)
    source.open()
    source.read()
    with pytest.raises(SourceError, match="b.png"):
        source.read()


@pytest.mark.parametrize("kind", ["missing video", "not a video", "missing folder", "empty"])
def test_sources_that_fail_to_open_say_why(tmp_path, kind):
    if kind == "missing video":
        source, match = VideoFileSource(tmp_path / "none.avi"), "no such video"
    elif kind == "not a video":
        (tmp_path / "fake.avi").write_text("hello")
        source, match = VideoFileSource(tmp_path / "fake.avi"), "cannot read"
    elif kind == "missing folder":
        source, match = ImageFolderSource(tmp_path / "none"), "no such folder"
    else:
        source, match = ImageFolderSource(tmp_path), "no images"
    with pytest.raises(SourceError, match=match):
        source.open()
    with pytest.raises(SourceError, match="not open"):
        source.read()


def test_camera_that_is_not_there_fails_clearly():
    source = CameraSource(97)
    with pytest.raises(SourceError, match="cannot open camera 97"):
        source.open()
    with pytest.raises(SourceError, match="not open"):
        source.read()


def wait_for(source, timeout_s: float = 5.0):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        frame = source.read()
        if frame is not None:
            return frame
        time.sleep(0.002)
    raise AssertionError("no frame")


def test_stream_that_ends_is_reported_and_can_be_reopened(tmp_path):
    # A camera by URL/path: OpenCV streams the file like a network camera, then it "unplugs".
    path = write_video(tmp_path / "stream.avi", 5)
    camera = CameraSource(str(path), stall_timeout_s=2.0)
    camera.open()
    assert (camera.actual_width_px, camera.actual_height_px) == (64, 48)
    first = camera.read()
    assert first is not None
    with pytest.raises(SourceError, match="stopped delivering"):
        deadline = time.monotonic() + 5
        while time.monotonic() < deadline:
            camera.read()
            time.sleep(0.002)
    assert not camera.is_open
    camera.open()  # plugged back in
    assert camera.read() is not None
    camera.close()


def test_latest_frame_reader_reports_a_stall(monkeypatch):
    class Stalled:
        """A capture whose driver hangs in read() (as unplugged cameras can) until released."""

        def __init__(self):
            self.released = threading.Event()

        def read(self):
            self.released.wait()
            return False, None

        def release(self):
            self.released.set()

    # The reader's clock is a fake one the test moves: no sleeps, no race with the machine's load.
    now = [100.0]
    monkeypatch.setattr(
        sources, "time", types.SimpleNamespace(monotonic=lambda: now[0], sleep=time.sleep)
    )
    cap = Stalled()
    reader = LatestFrameReader(cap, "camera 3", stall_timeout_s=0.05)
    assert reader.latest() is None  # no frame yet, but not late either
    now[0] += 0.049
    assert reader.latest() is None
    now[0] += 0.002  # 51 ms without a frame
    with pytest.raises(SourceError, match="no frame from camera 3"):
        reader.latest()
    reader.stop(timeout_s=0.05)  # returns although the driver is still stuck in read()
    assert reader.running and not cap.released.is_set()
    cap.release()  # the driver lets go: the thread ends and releases the capture itself
    reader._thread.join(5)
    assert not reader.running


def test_camera_backend_per_platform():
    assert camera_backend("Windows") == cv2.CAP_DSHOW
    assert camera_backend("Darwin") == cv2.CAP_AVFOUNDATION
    assert camera_backend("Linux") == cv2.CAP_V4L2
    assert camera_backend("Plan9") == cv2.CAP_ANY


def test_camera_candidates_per_platform(tmp_path):
    for name in ("video0", "video2", "video-meta", "vcs"):
        (tmp_path / name).touch()
    assert candidate_camera_indices(8, "Linux", tmp_path) == [0, 2]
    assert candidate_camera_indices(3, "Windows", tmp_path) == [0, 1, 2]


def test_enumerate_cameras_lists_only_cameras_that_answer():
    cameras = enumerate_cameras(max_index=4)
    for info in cameras:  # this machine may have none; any listed must have delivered a frame
        assert info.width_px > 0 and info.height_px > 0


def test_open_source_picks_the_kind(tmp_path):
    video = write_video(tmp_path / "v.avi", 2)
    assert isinstance(open_source(str(video)), VideoFileSource)
    assert isinstance(open_source(str(tmp_path)), ImageFolderSource)
    assert isinstance(open_source("camera:1"), CameraSource)
    assert open_source("2").device == 2
    assert open_source("rtsp://192.0.2.1/stream").device == "rtsp://192.0.2.1/stream"
    with pytest.raises(SourceError, match="no such file"):
        open_source(str(tmp_path / "nothing"))
