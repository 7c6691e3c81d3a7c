"""Frame sources: a camera (by index or URL), a video file, a folder of images.

Every source follows :class:`FrameSource`: ``open()``, ``read()`` (the newest frame, or None if
no new one is ready yet), ``close()``, ``name``; failures raise :class:`SourceError` with a
message fit for the user. The simulator's virtual camera (``core.sim``) is another one.

A camera is read by a background thread that keeps only the newest frame, so ``read()`` never
blocks and never returns a stale, buffered frame. A camera that stops delivering (unplugged,
or stalled for ``stall_timeout_s``) makes ``read()`` raise once; ``open()`` may then be called
again to reopen it.
"""

from __future__ import annotations

import contextlib
import math
import platform
import re
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import cv2
import numpy as np

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff", ".webp")


class SourceError(Exception):
    """A frame source failed to open or to deliver: the message says which and why."""


@dataclass(frozen=True)
class Frame:
    """One frame: the BGR image, when it was taken (s, on the source's clock), its number.

    capture_s: the camera's own stamp of the frame's buffer, where the driver gives one (s, on
    the driver's clock, whose zero is its own): OpenCV's ``CAP_PROP_POS_MSEC`` on V4L2, MSMF
    and AVFoundation is the buffer's time, taken once the frame is exposed and transferred, not
    when the software got it, so it lacks the arrival's jitter. NaN when there is none.
    """

    image_bgr: np.ndarray
    timestamp_s: float
    index: int
    capture_s: float = math.nan


@runtime_checkable
class FrameSource(Protocol):
    """A camera, a video file, the simulator. A source may also have ``prefetch()``: work for
    the next frame that the loop runs in its idle time (the simulator draws it then)."""

    name: str

    def open(self) -> None: ...

    def read(self) -> Frame | None: ...

    def close(self) -> None: ...


# -- cameras -------------------------------------------------------------------------------


def camera_backend(system: str | None = None) -> int:
    """The OpenCV capture backend that suits the platform (``platform.system()`` names)."""
    system = system or platform.system()
    return {
        "Windows": cv2.CAP_DSHOW,  # opens fast and honours size and frame-rate requests
        "Darwin": cv2.CAP_AVFOUNDATION,
        "Linux": cv2.CAP_V4L2,
    }.get(system, cv2.CAP_ANY)


@contextlib.contextmanager
def _quiet_opencv() -> Iterator[None]:
    """Silence OpenCV's warnings while probing devices that may not exist."""
    level = cv2.utils.logging.getLogLevel()
    cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_ERROR)
    try:
        yield
    finally:
        cv2.utils.logging.setLogLevel(level)


def candidate_camera_indices(
    max_index: int = 8, system: str | None = None, dev_dir: Path = Path("/dev")
) -> list[int]:
    """Camera indices worth probing: on Linux those with a /dev/videoN node, else 0..max-1."""
    if (system or platform.system()) == "Linux":
        found = []
        for node in dev_dir.glob("video*"):
            m = re.fullmatch(r"video(\d+)", node.name)
            if m and int(m.group(1)) < max_index:
                found.append(int(m.group(1)))
        return sorted(found)
    return list(range(max_index))


@dataclass(frozen=True)
class CameraInfo:
    """A camera that answered: its index and the size and rate it delivers by default."""

    index: int
    width_px: int
    height_px: int
    fps: float


def enumerate_cameras(max_index: int = 8) -> list[CameraInfo]:
    """Cameras that open and deliver a frame (each is opened briefly, then released)."""
    found = []
    backend = camera_backend()
    with _quiet_opencv():
        for index in candidate_camera_indices(max_index):
            cap = cv2.VideoCapture(index, backend)
            try:
                ok, image = cap.read() if cap.isOpened() else (False, None)
                if ok and image is not None:
                    found.append(
                        CameraInfo(
                            index,
                            image.shape[1],
                            image.shape[0],
                            float(cap.get(cv2.CAP_PROP_FPS) or 0.0),
                        )
                    )
            finally:
                cap.release()
    return found


class LatestFrameReader:
    """Reads an opened ``cv2.VideoCapture`` on a thread, keeping only the newest frame.

    ``latest()`` returns the newest frame not returned before, or None; it raises
    :class:`SourceError` once the capture stopped delivering (read failures, or no frame for
    ``stall_timeout_s``). The thread owns the capture and releases it when it ends.
    """

    def __init__(
        self,
        capture: cv2.VideoCapture,
        name: str,
        stall_timeout_s: float = 2.0,
        max_failures: int = 5,
    ):
        self._capture = capture
        self._name = name
        self.stall_timeout_s = stall_timeout_s
        self._max_failures = max_failures
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._frame: Frame | None = None
        self._returned = -1
        self._count = 0
        self._error: str | None = None
        self._t0 = time.monotonic()
        self._last_frame_t = self._t0
        self._thread = threading.Thread(target=self._run, name=f"frames: {name}", daemon=True)
        self._thread.start()

    def _run(self) -> None:
        failures = 0
        try:
            while not self._stop.is_set():
                ok, image = self._capture.read()
                now = time.monotonic()
                if not ok or image is None:
                    failures += 1
                    if failures >= self._max_failures:
                        with self._lock:
                            self._error = f"{self._name} stopped delivering frames"
                        return
                    continue
                failures = 0
                # the driver's buffer time in ms (0 or less: this backend gives none)
                buffer_ms = float(self._capture.get(cv2.CAP_PROP_POS_MSEC) or 0.0)
                stamp = buffer_ms / 1000.0 if buffer_ms > 0.0 else math.nan
                with self._lock:
                    self._frame = Frame(image, now - self._t0, self._count, stamp)
                    self._count += 1
                    self._last_frame_t = now
        finally:
            self._capture.release()

    def latest(self) -> Frame | None:
        with self._lock:
            frame, error, last = self._frame, self._error, self._last_frame_t
        if frame is not None and frame.index != self._returned:
            self._returned = frame.index
            return frame
        if error is not None:
            raise SourceError(error)
        if time.monotonic() - last > self.stall_timeout_s:
            raise SourceError(f"no frame from {self._name} for {self.stall_timeout_s:g} s")
        return None

    def stop(self, timeout_s: float = 1.0) -> None:
        """Ask the thread to end; a capture stuck in its driver is abandoned, not waited on."""
        self._stop.set()
        self._thread.join(timeout_s)

    @property
    def running(self) -> bool:
        return self._thread.is_alive()


class CameraSource:
    """A camera by index (OpenCV ``VideoCapture`` with the platform's backend) or by URL.

    The requested size and frame rate are asked for; the ones obtained are in ``actual_*``
    after :meth:`open`.
    """

    def __init__(
        self,
        device: int | str = 0,
        *,
        width_px: int = 640,
        height_px: int = 480,
        fps: float = 30.0,
        backend: int | None = None,
        stall_timeout_s: float = 2.0,
        open_timeout_s: float = 5.0,
    ):
        self.device = device
        self.width_px, self.height_px, self.fps = width_px, height_px, fps
        self.backend = backend
        self.stall_timeout_s = stall_timeout_s
        self.open_timeout_s = open_timeout_s
        self.name = f"camera {device}"
        self.actual_width_px = self.actual_height_px = 0
        self.actual_fps = 0.0
        self._reader: LatestFrameReader | None = None
        self._first: Frame | None = None

    def open(self) -> None:
        self.close()
        if isinstance(self.device, int):
            backend = camera_backend() if self.backend is None else self.backend
        else:
            backend = cv2.CAP_ANY if self.backend is None else self.backend
        with _quiet_opencv():
            cap = cv2.VideoCapture(self.device, backend)
        if not cap.isOpened():
            cap.release()
            raise SourceError(
                f"cannot open {self.name} (not connected, or in use by another program?)"
            )
        cap.set(cv2.CAP_PROP_FRAME_WIDTH, self.width_px)
        cap.set(cv2.CAP_PROP_FRAME_HEIGHT, self.height_px)
        cap.set(cv2.CAP_PROP_FPS, self.fps)
        cap.set(cv2.CAP_PROP_BUFFERSIZE, 1)
        self.actual_width_px = int(cap.get(cv2.CAP_PROP_FRAME_WIDTH))
        self.actual_height_px = int(cap.get(cv2.CAP_PROP_FRAME_HEIGHT))
        self.actual_fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
        self._reader = LatestFrameReader(cap, self.name, self.open_timeout_s)
        # The first frame tells the real size; some drivers report what was asked for.
        deadline = time.monotonic() + self.open_timeout_s
        while True:
            frame = self._read_reader()
            if frame is not None:
                self._first = frame
                self.actual_height_px, self.actual_width_px = frame.image_bgr.shape[:2]
                break
            if time.monotonic() > deadline:
                self.close()
                raise SourceError(f"{self.name} opened but sent no frame")
            time.sleep(0.005)
        self._reader.stall_timeout_s = self.stall_timeout_s

    def _read_reader(self) -> Frame | None:
        assert self._reader is not None
        try:
            return self._reader.latest()
        except SourceError:
            self.close()
            raise

    def read(self) -> Frame | None:
        if self._reader is None:
            raise SourceError(f"{self.name} is not open")
        if self._first is not None:
            frame, self._first = self._first, None
            return frame
        return self._read_reader()

    def close(self) -> None:
        if self._reader is not None:
            self._reader.stop()
            self._reader = None
        self._first = None

    @property
    def is_open(self) -> bool:
        return self._reader is not None


# -- recorded frames -------------------------------------------------------------------------


class _RecordedSource:
    """Frames from a recording, in order. ``realtime`` paces them at ``fps`` by the wall clock
    (frames that are late are skipped, ``read()`` returns None until the next is due);
    otherwise every ``read()`` returns the next frame. ``loop`` starts again at the end; when a
    recording without ``loop`` ends, ``read()`` returns None and ``ended`` is True."""

    name = "recording"

    def __init__(self, *, loop: bool = False, realtime: bool = False):
        self.loop, self.realtime = loop, realtime
        self.ended = False
        self.fps = 30.0
        self._index = 0  # frames delivered or skipped so far (across loops)
        self._position = 0  # index within the recording
        self._t0 = 0.0
        self._opened = False

    # Subclasses: _open_files(), _next_image() -> ndarray | None (None at the end), _rewind(),
    # _skip_one() -> bool, _release().
    def _open_files(self) -> None:
        raise NotImplementedError

    def _next_image(self) -> np.ndarray | None:
        raise NotImplementedError

    def _rewind(self) -> None:
        raise NotImplementedError

    def _skip_one(self) -> bool:
        raise NotImplementedError

    def _release(self) -> None:
        raise NotImplementedError

    def open(self) -> None:
        self.close()
        self._open_files()
        self._opened = True
        self.ended = False
        self._index = self._position = 0
        self._t0 = time.monotonic()

    def _advance(self) -> np.ndarray | None:
        image = self._next_image()
        if image is None and self.loop and self._position > 0:
            self._rewind()
            self._position = 0
            image = self._next_image()
        return image

    def read(self) -> Frame | None:
        if not self._opened:
            raise SourceError(f"{self.name} is not open")
        if self.ended:
            return None
        if self.realtime:
            due = int((time.monotonic() - self._t0) * self.fps)
            if due < self._index:
                return None
            while self._index < due:  # late: skip to the newest due frame
                if not self._skip_one():
                    if not self.loop:
                        self.ended = True
                        return None
                    self._rewind()
                    self._position = 0
                    continue
                self._index += 1
                self._position += 1
        image = self._advance()
        if image is None:
            self.ended = True
            return None
        frame = Frame(image, self._index / self.fps, self._index)
        self._index += 1
        self._position += 1
        return frame

    def close(self) -> None:
        if self._opened:
            self._release()
            self._opened = False


class VideoFileSource(_RecordedSource):
    """Frames of a video file OpenCV can decode; timestamps from its frame rate."""

    def __init__(self, path: str | Path, *, loop: bool = False, realtime: bool = False):
        super().__init__(loop=loop, realtime=realtime)
        self.path = Path(path)
        self.name = f"video {self.path.name}"
        self.frame_count = 0
        self._cap: cv2.VideoCapture | None = None

    def _open_files(self) -> None:
        if not self.path.is_file():
            raise SourceError(f"no such video file: {self.path}")
        with _quiet_opencv():
            cap = cv2.VideoCapture(str(self.path))
        if not cap.isOpened():
            cap.release()
            raise SourceError(f"cannot read {self.path}: not a video format OpenCV can decode")
        self._cap = cap
        self.fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0) or 30.0
        self.frame_count = int(cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)

    def _next_image(self) -> np.ndarray | None:
        assert self._cap is not None
        ok, image = self._cap.read()
        return image if ok else None

    def _skip_one(self) -> bool:
        assert self._cap is not None
        return bool(self._cap.grab())

    def _rewind(self) -> None:
        assert self._cap is not None
        self._cap.set(cv2.CAP_PROP_POS_FRAMES, 0)

    def _release(self) -> None:
        assert self._cap is not None
        self._cap.release()
        self._cap = None


def _natural_key(path: Path):
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", path.name)]


class ImageFolderSource(_RecordedSource):
    """The images of a folder in natural name order (frame2 before frame10), at ``fps``."""

    def __init__(
        self, path: str | Path, *, fps: float = 30.0, loop: bool = False, realtime: bool = False
    ):
        super().__init__(loop=loop, realtime=realtime)
        if fps <= 0:
            raise ValueError(f"fps must be positive, got {fps}")
        self.path = Path(path)
        self.name = f"folder {self.path.name}"
        self.fps = fps
        self.files: list[Path] = []

    def _open_files(self) -> None:
        if not self.path.is_dir():
            raise SourceError(f"no such folder: {self.path}")
        self.files = sorted(
            (p for p in self.path.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES),
            key=_natural_key,
        )
        if not self.files:
            raise SourceError(f"no images ({', '.join(IMAGE_SUFFIXES)}) in {self.path}")

    def _next_image(self) -> np.ndarray | None:
        if self._position >= len(self.files):
            return None
        path = self.files[self._position]
        image = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if image is None:
            raise SourceError(f"cannot read image {path}")
        return image

    def _skip_one(self) -> bool:
        return self._position < len(self.files)

    def _rewind(self) -> None:
        pass  # positions index the file list

    def _release(self) -> None:
        pass


def open_source(spec: str | int, **options) -> FrameSource:
    """A source from a command-line style spec: a camera index ("0" or "camera:0"), a camera
    URL (rtsp://, http://), a folder of images, or a video file. The source is not opened."""
    text = str(spec)
    m = re.fullmatch(r"(?:camera:)?(\d+)", text)
    if m:
        return CameraSource(int(m.group(1)), **options)
    if re.match(r"^[a-z][a-z0-9+.-]*://", text):
        return CameraSource(text, **options)
    path = Path(text)
    if path.is_dir():
        return ImageFolderSource(path, **options)
    if path.is_file():
        return VideoFileSource(path, **options)
    raise SourceError(f"no such file, folder or camera: {text}")
