"""The live loop in its own process: a host that owns the rig, the vision and the loop.

With the loop in the GUI's interpreter, every repaint, camera view and numpy copy of the GUI
competes with the loop's ticks for one interpreter lock. :class:`LoopHost` starts a fresh
interpreter (``multiprocessing`` "spawn", as :mod:`.experiment_process` does) that runs a
:class:`~stewart_gui.core.station.Station` with its in-process loop: the same code the CLI and the
tests drive, built by the one factory (``core.rig.build_loop``); the serial port and the camera
are opened there. The GUI's station forwards its loop and rig commands to it.

Between the two processes:

- commands, GUI → host: a queue of plain dicts (``{"op": ..., ...}``: our own data only, checked
  by :func:`plain`; never code, never objects);
- events, host → GUI: a queue of plain dicts (state changes, messages, the devices in use,
  replies, faults);
- shared memory, one segment made by the GUI's side (which also removes it): a control block
  (the E-STOP flag the host's loop reads every tick, the GUI's heartbeat, frame requests, a ring
  of the host's tick times), the loop's telemetry ring (:class:`~stewart_gui.core.loop.Telemetry`
  on the shared buffer), and two mailboxes (status: pose, ball, controller inputs, board; frame:
  the newest camera frame with its detection). Readers never see a torn write (sequence
  counters), and never block the writer.

Safety: the E-STOP flag needs no queue; the host levels the platform and ends when the GUI's
process dies; when the host dies the GUI's station says so as a FAULT and Start starts another.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import queue as queue_module
import threading
import time
from collections.abc import Callable
from multiprocessing import shared_memory
from typing import Any

import numpy as np

from stewart_gui.core.loop import TELEMETRY_FIELDS, Telemetry
from stewart_gui.core.priority import keep_off_the_loops_core, share_the_loops_core

#: Rows of telemetry kept (10 minutes at 240 Hz, the fastest camera the settings allow); pages
#: of shared memory cost nothing until written.
TELEMETRY_ROWS = 600 * 240
#: Tick times kept for ``stewart-gui bench station`` (the host's own clock: CLOCK_MONOTONIC).
TICK_STAMPS = 8192
#: Bytes for one mailbox message's JSON (a detection with a round plate's outline fits).
META_BYTES = 256 * 1024
#: The largest frame shared (2560 x 1600 BGR); a larger frame is shown scaled down.
FRAME_BYTES = 2560 * 1600 * 3
#: How often the host writes its status (pose, ball, controller inputs), s: running, stopped.
STATUS_EVERY_S = (0.03, 0.1)
#: How often the host reads the board's status, s.
BOARD_STATUS_EVERY_S = 0.5
#: Seconds the host waits for a command before it looks at the GUI's process again: running,
#: stopped (the idle cost).
WATCH_EVERY_S = (0.05, 0.1)

# control block words (float64)
_ESTOP, _HEARTBEAT, _FRAMES_WANTED, _TICKS = 0, 1, 2, 3
_CONTROL_WORDS = 8


def plain(value: Any, depth: int = 0) -> bool:
    """True for our own plain data: None, bool, int, float, str, and lists / dicts of them."""
    if depth > 20:
        return False
    if value is None or isinstance(value, (bool, int, float, str)):
        return True
    if isinstance(value, (list, tuple)):
        return all(plain(v, depth + 1) for v in value)
    if isinstance(value, dict):
        return all(isinstance(k, str) and plain(v, depth + 1) for k, v in value.items())
    return False


class HostError(RuntimeError):
    """The loop's process did not answer (gone, or too slow)."""


# -- shared memory --------------------------------------------------------------------------------


class Mailbox:
    """The newest message (a JSON-able dict and optionally an image), in two slots.

    The writer fills the slot the readers are not reading and then publishes its sequence
    number; a reader copies the published slot and checks that the writer has not begun to
    reuse it meanwhile (else reads again). One writer, any number of readers.
    """

    _HEADER = 2  # int64: [begun, published]

    def __init__(self, buffer, image_bytes: int) -> None:
        self._head = np.ndarray((self._HEADER,), np.int64, buffer)
        self.image_bytes = image_bytes
        slot = self.slot_bytes(image_bytes)
        start = 8 * self._HEADER
        self._slots = [np.ndarray((slot,), np.uint8, buffer, start + i * slot) for i in range(2)]

    @classmethod
    def slot_bytes(cls, image_bytes: int) -> int:
        return 8 + META_BYTES + image_bytes

    @classmethod
    def nbytes(cls, image_bytes: int) -> int:
        return 8 * cls._HEADER + 2 * cls.slot_bytes(image_bytes)

    @property
    def sequence(self) -> int:
        return int(self._head[1])

    def write(self, meta: dict, image: np.ndarray | None = None) -> None:
        if image is not None:
            image = np.ascontiguousarray(image)
            if image.nbytes > self.image_bytes:
                step = math.ceil(math.sqrt(image.nbytes / self.image_bytes))
                image = np.ascontiguousarray(image[::step, ::step])
            meta = {**meta, "shape": list(image.shape), "dtype": image.dtype.str}
        data = json.dumps(meta).encode()
        if len(data) > META_BYTES:
            data = json.dumps({"error": "message too long"}).encode()
        seq = int(self._head[1]) + 1
        self._head[0] = seq
        slot = self._slots[seq % 2]
        slot[:8] = np.frombuffer(np.int64(len(data)).tobytes(), np.uint8)
        slot[8 : 8 + len(data)] = np.frombuffer(data, np.uint8)
        if image is not None:
            start = 8 + META_BYTES
            slot[start : start + image.nbytes] = image.reshape(-1).view(np.uint8)
        self._head[1] = seq

    def read(self, after: int = 0) -> tuple[int, dict, np.ndarray | None] | None:
        """(sequence, meta, image copy) of the newest message if newer than ``after``."""
        for _attempt in range(50):
            seq = int(self._head[1])
            if seq == 0 or seq == after:
                return None
            slot = self._slots[seq % 2]
            size = int(slot[:8].view(np.int64)[0])
            raw = bytes(slot[8 : 8 + size]) if 0 < size <= META_BYTES else b""
            try:
                meta = json.loads(raw)
            except ValueError:
                meta = None
            image = None
            if isinstance(meta, dict) and "shape" in meta:
                shape, dtype = tuple(meta["shape"]), np.dtype(meta["dtype"])
                count = int(np.prod(shape)) * dtype.itemsize
                start = 8 + META_BYTES
                image = slot[start : start + count].view(dtype).reshape(shape).copy()
            if int(self._head[0]) <= seq + 1 and isinstance(meta, dict):
                return seq, meta, image
        return None


class SharedState:
    """The shared-memory segment: control block, tick stamps, telemetry, status and frame.

    ``create=True`` (the GUI's side) makes the segment; the host attaches to it by name.
    """

    def __init__(self, name: str | None = None, *, create: bool = False) -> None:
        n_tel = Telemetry.nbytes(len(TELEMETRY_FIELDS), TELEMETRY_ROWS)
        self._parts = [
            ("control", 8 * (_CONTROL_WORDS + TICK_STAMPS)),
            ("telemetry", n_tel),
            ("status", Mailbox.nbytes(0)),
            ("frame", Mailbox.nbytes(FRAME_BYTES)),
        ]
        size = sum(n for _, n in self._parts)
        if create:
            self.shm = shared_memory.SharedMemory(create=True, size=size)
        else:
            self.shm = shared_memory.SharedMemory(name=name)
        self.name = self.shm.name
        self.owner = create
        buf = self.shm.buf
        assert buf is not None
        offset, views = 0, {}
        for part, n in self._parts:
            views[part] = buf[offset : offset + n]
            offset += n
        self._views = list(views.values())
        words = np.ndarray((_CONTROL_WORDS + TICK_STAMPS,), np.float64, views["control"])
        self.control = words[:_CONTROL_WORDS]
        self.ticks = words[_CONTROL_WORDS:]
        self.telemetry = Telemetry(TELEMETRY_FIELDS, TELEMETRY_ROWS, buffer=views["telemetry"])
        self.status = Mailbox(views["status"], 0)
        self.frame = Mailbox(views["frame"], FRAME_BYTES)

    def stamp_tick(self) -> None:
        """The host's loop finished a tick now (its own monotonic clock)."""
        n = int(self.control[_TICKS])
        self.ticks[n % TICK_STAMPS] = time.monotonic()
        self.control[_TICKS] = n + 1

    def tick_stamps(self) -> np.ndarray:
        """The newest tick times (s, CLOCK_MONOTONIC), oldest first."""
        n = int(self.control[_TICKS])
        if n <= TICK_STAMPS:
            return self.ticks[:n].copy()
        k = n % TICK_STAMPS
        stamps = np.concatenate([self.ticks[k:], self.ticks[:k]])
        return stamps[2:]  # the oldest may have been rewritten during the copy

    def close(self) -> None:
        """Release the views (and remove the segment on the side that made it).

        An array someone still holds on the buffer keeps it mapped (freed at exit): it is never
        unmapped under a reader.
        """
        import gc

        for name in ("control", "ticks", "telemetry", "status", "frame"):
            setattr(self, name, None)
        gc.collect()  # numpy arrays on the buffer must be gone before it is closed
        try:
            for view in self._views:
                view.release()
            self.shm.close()
        except BufferError:
            pass
        self._views = []
        if self.owner:
            try:
                self.shm.unlink()
            except FileNotFoundError:
                pass


# -- detections as plain data ------------------------------------------------------------------


def detection_data(det) -> dict | None:
    """What the GUI draws of a detection, as plain data (no images)."""
    if det is None:
        return None

    def arr(a):
        return None if a is None else np.asarray(a, float).tolist()

    return {
        "ball_px": arr(det.ball_px),
        "ball_mm": arr(det.ball_mm),
        "ball_radius_px": det.ball_radius_px,
        "plate_corners_px": arr(det.plate_corners_px),
        "plate_center_px": arr(det.plate_center_px),
        "confidence": float(det.confidence),
        "timings_ms": {k: float(v) for k, v in det.timings_ms.items()},
        "homography": arr(det.homography),
        "plate_outline_px": arr(det.plate_outline_px),
        "status": det.status,
        "tracked": bool(det.tracked),
        "plate_source": det.plate_source,
    }


def detection_from_data(data: dict, lens=None):
    """The :class:`~stewart_gui.core.vision.Detection` :func:`detection_data` describes."""
    from stewart_gui.core.vision import Detection

    def pair(v):
        return None if v is None else (float(v[0]), float(v[1]))

    def arr(v):
        return None if v is None else np.asarray(v, float)

    return Detection(
        ball_px=pair(data.get("ball_px")),
        ball_mm=pair(data.get("ball_mm")),
        ball_radius_px=data.get("ball_radius_px"),
        plate_corners_px=arr(data.get("plate_corners_px")),
        plate_center_px=pair(data.get("plate_center_px")),
        confidence=float(data.get("confidence", 0.0)),
        timings_ms=dict(data.get("timings_ms") or {}),
        homography=arr(data.get("homography")),
        plate_outline_px=arr(data.get("plate_outline_px")),
        status=str(data.get("status", "no plate")),
        tracked=bool(data.get("tracked")),
        plate_source=data.get("plate_source"),
        lens=lens,
    )


# -- the GUI's side -------------------------------------------------------------------------------


class LoopHost:
    """The loop's process, seen from the GUI's: start it, command it, read what it shares.

    Parameters
    ----------
    settings : dict
        ``Settings.to_dict()``: what the host's station starts from.
    config_dir : str or None
        The settings folder (the host reads lens files there; it never writes settings).
    on_event : callable
        Called with each event dict, on this object's reader thread; a last
        ``{"type": "died", "exitcode": n}`` when the process ends without being asked to.
    """

    def __init__(self, settings: dict, config_dir, on_event: Callable[[dict], None]) -> None:
        ctx = multiprocessing.get_context("spawn")
        self.shared = SharedState(create=True)
        self._commands = ctx.Queue()
        self._events = ctx.Queue()
        self._on_event = on_event
        self._closing = False
        self._replies: dict[int, dict] = {}
        self._reply_ready = threading.Condition()
        self._next_id = 0
        self._status_seq = 0
        self.status: dict = {}
        self._frame_seq = self._asked_seq = 0
        self._asked_t = -math.inf
        self.control = self.shared.control
        self.control[_HEARTBEAT] = time.monotonic()
        self._process = ctx.Process(
            target=_host_main,
            args=(self.shared.name, settings, None if config_dir is None else str(config_dir)),
            kwargs={"commands": self._commands, "events": self._events},
            name="stewart-gui loop",
            daemon=True,  # ended by multiprocessing if this process exits normally
        )
        self._give_back_the_core = keep_off_the_loops_core()
        self._process.start()
        self._reader = threading.Thread(target=self._read_events, name="LoopHost events")
        self._reader.daemon = True
        self._reader.start()

    @property
    def pid(self) -> int | None:
        return self._process.pid

    @property
    def alive(self) -> bool:
        return self._process.is_alive()

    @property
    def telemetry(self) -> Telemetry:
        return self.shared.telemetry

    # -- commands ---------------------------------------------------------------------------
    def send(self, op: str, **payload) -> None:
        """A command (plain data only: ValueError otherwise); never blocks."""
        message = {"op": op, **payload}
        if not plain(message):
            raise ValueError(f"not plain data: {message!r}")
        if not self._closing and self._process.is_alive():
            self._commands.put(message)

    def call(self, name: str, *args, timeout_s: float = 5.0):
        """Call the host station's method ``name`` and wait for its result (plain data)."""
        return self.request("call", name=name, args=list(args), kwargs={}, timeout_s=timeout_s)

    def request(self, op: str, *, timeout_s: float = 5.0, **payload):
        """Send a command and wait for the host to have done it (its result, plain data).

        The events it sent meanwhile (e.g. ``devices`` after a ``build``) have been handled by
        then: one queue, read in order by one thread."""
        with self._reply_ready:
            self._next_id += 1
            ident = self._next_id
        self.send(op, **payload, id=ident)
        end = time.monotonic() + timeout_s
        with self._reply_ready:
            while ident not in self._replies:
                left = end - time.monotonic()
                if left <= 0 or not self.alive:
                    raise HostError(f"the loop's process did not answer {payload.get('name', op)}")
                self._reply_ready.wait(min(left, 0.1))
            reply = self._replies.pop(ident)
        if reply.get("error"):
            raise HostError(reply["error"])
        return reply.get("value")

    def estop(self) -> None:
        """E-STOP: the flag the host's loop reads every tick, then the command (which levels a
        stopped platform too)."""
        self.control[_ESTOP] = 1.0
        self.send("call", name="estop", args=[])

    def clear_estop(self) -> None:
        self.control[_ESTOP] = 0.0

    @property
    def estop_pressed(self) -> bool:
        """The E-STOP flag is set (until the next Start)."""
        control = self.control
        return control is not None and control[_ESTOP] != 0.0

    def heartbeat(self) -> None:
        """The GUI is alive (the host's loop faults when watched and this stops)."""
        self.control[_HEARTBEAT] = time.monotonic()

    # -- shared data ------------------------------------------------------------------------
    def read_status(self) -> dict:
        """The host's newest status (pose, ball, controller inputs, board), cached."""
        got = self.shared.status.read(self._status_seq)
        if got is not None:
            self._status_seq, self.status, _ = got
        return self.status

    def want_frame(self, *, running: bool) -> None:
        """Ask for the next frame (the host's loop sends it with the next tick; a stopped host
        reads its preview source on the command, one asked at a time)."""
        self.control[_FRAMES_WANTED] += 1.0
        now = time.monotonic()
        if not running and (self._frame_seq != self._asked_seq or now - self._asked_t > 0.2):
            self._asked_seq, self._asked_t = self._frame_seq, now
            self.send("frame")

    def read_frame(self) -> tuple[dict, np.ndarray | None] | None:
        """(meta, image) of a frame not read before, or None."""
        got = self.shared.frame.read(self._frame_seq)
        if got is None:
            return None
        self._frame_seq, meta, image = got
        return meta, image

    def tick_stamps(self) -> np.ndarray:
        return self.shared.tick_stamps()

    # -- events -----------------------------------------------------------------------------
    def _read_events(self) -> None:
        while True:
            try:
                message = self._events.get(timeout=0.1)
            except queue_module.Empty:
                if not self._process.is_alive():
                    break
                continue
            except (EOFError, OSError):
                break
            if message.get("type") == "reply":
                with self._reply_ready:
                    self._replies[int(message["id"])] = message
                    self._reply_ready.notify_all()
                continue
            if message.get("type") == "closed":
                self._closing = True
                break
            self._dispatch(message)
        if not self._closing:
            self._process.join(1.0)
            self._dispatch({"type": "died", "exitcode": self._process.exitcode})

    def _dispatch(self, message: dict) -> None:
        try:
            self._on_event(message)
        except Exception:  # a listener's bug must not end the reader
            import traceback

            traceback.print_exc()

    def close(self, timeout_s: float = 3.0) -> None:
        """Level and close the devices, end the process, remove the shared memory."""
        if self._process.is_alive() and not self._closing:
            try:
                self._commands.put({"op": "shutdown"})
            except (OSError, ValueError):
                pass
        self._closing = True
        self._process.join(timeout_s)
        if self._process.is_alive():
            self._process.terminate()
            self._process.join(1.0)
        self._give_back_the_core()
        if self._reader is not threading.current_thread():
            self._reader.join(1.0)
        self._commands.cancel_join_thread()  # the process is gone: nothing will read the rest
        for q in (self._commands, self._events):
            q.close()
            q.join_thread()
        self.control = None
        self.shared.close()


# -- the host's side -----------------------------------------------------------------------------


def _host_main(shm_name: str, settings: dict, config_dir, *, commands, events) -> None:
    """The loop process's entry point (module level: the spawn method imports it by name)."""
    share_the_loops_core()
    _Host(shm_name, settings, config_dir, commands, events).serve()


class _Host:
    """A station with its in-process loop, driven by commands; it shares what the GUI shows."""

    #: The station's methods a "call" command may name (plain-data arguments only).
    CALLS = (
        "start",
        "stop",
        "estop",
        "place_ball",
        "push_ball",
        "set_sim",
        "set_setpoint_mm",
        "reconnect_board",
        "disconnect_board",
        "level_platform",
        "move_servos",
        "board_status",
        "run_axis_check",
    )

    def __init__(self, shm_name, settings, config_dir, commands, events) -> None:
        from pathlib import Path

        from stewart_gui.core.station import Station
        from stewart_gui.settings import Settings

        self.shared = SharedState(shm_name)
        self.commands, self.events = commands, events
        folder = None if config_dir is None else Path(config_dir)
        # its loop in this process, whatever the settings say (they are the GUI's)
        self.station: Any = Station(
            Settings.from_dict(settings), config_dir=folder, loop_process=False
        )
        self._hooked: Any = None
        self._frames_served = 0.0
        self._heartbeat_seen = 0.0
        self._board_text = ""
        self._board_t = -math.inf
        st = self.station
        st.state_changed.connect(lambda state, reason: self._send_state(state, reason))
        st.message.connect(lambda text, ms: self._send({"type": "message", "text": text, "ms": ms}))
        st.devices_changed.connect(self._on_devices)
        st.hsv_changed.connect(lambda hsv: self._send({"type": "hsv", "range": hsv.to_dict()}))

    def _send(self, message: dict) -> None:
        self.events.put(message)

    def _send_state(self, state: str, reason: str) -> None:
        self._send({"type": "state", "state": state.upper(), "reason": reason})

    def _on_devices(self) -> None:
        """Devices built (or changed): hook the new loop to the shared memory, say what is in
        use."""
        st = self.station
        loop = st.loop
        if loop is not None and loop is not self._hooked:
            self._hooked = loop
            loop.telemetry = self.shared.telemetry
            loop.telemetry.clear()
            loop.estop_requested = self._estop_flag
            loop.tick_done.connect(self._on_tick)
        self._board_t = -math.inf  # the new board's status, shared before the GUI looks
        self._publish_status()
        rig = st.rig
        info: dict[str, Any] = {"type": "devices", "available": st.available}
        info["fallbacks"] = dict(st.fallbacks)
        if rig is not None:
            info.update(
                has_simulator=rig.simulator is not None,
                source_is_simulator=rig.simulator is not None and rig.source is rig.simulator,
                board_is_simulator=rig.simulator is not None and rig.board is rig.simulator,
                camera_latency_s=float(rig.camera_latency_s),
                frame_rate_hz=float(rig.frame_rate_hz),
                hints={k: float(v) for k, v in rig.vision_hints().items()},
                calibration=st.calibration.to_dict(),
                period_s=float(loop.config.period_s) if loop is not None else None,
            )
        self._send(info)

    def _estop_flag(self) -> bool:
        control = self.shared.control
        return control is not None and control[_ESTOP] != 0.0

    def _on_tick(self, _index: int) -> None:
        """On the loop's thread, after each tick: stamp it; send a frame when one is wanted."""
        shared = self.shared
        shared.stamp_tick()
        wanted = float(shared.control[_FRAMES_WANTED])
        if wanted != self._frames_served:
            self._frames_served = wanted
            self._publish_frame()

    def _publish_frame(self) -> None:
        got = self.station.poll_view(keep_stages=False)
        if got is None:
            return
        image, detection = got
        self.shared.frame.write({"detection": detection_data(detection)}, image)

    def _publish_status(self) -> None:
        st = self.station
        now = time.monotonic()
        if now - self._board_t >= BOARD_STATUS_EVERY_S:
            self._board_t, self._board_text = now, st.board_status()
        pose = st.rig.actual_pose() if st.rig is not None else None
        sim = st.simulator
        self.shared.status.write(
            {
                "pose": None if pose is None else [pose.roll, pose.pitch],
                "ball_mm": None if sim is None else [float(v) for v in sim.ball_mm],
                "inputs": st.controller_inputs(),
                "board": self._board_text,
                "recorder_error": getattr(st.loop, "recorder_error", ""),
            }
        )

    def _parent_alive(self) -> bool:
        parent = multiprocessing.parent_process()
        return parent is None or parent.is_alive()

    def serve(self) -> None:
        st = self.station
        last_status = -math.inf
        try:
            while True:
                if not self._parent_alive():
                    print("stewart-gui loop: the window's process is gone; levelling the platform")
                    st.estop()
                    break
                beat = float(self.shared.control[_HEARTBEAT])
                if beat != self._heartbeat_seen and st.loop is not None:
                    self._heartbeat_seen = beat
                    st.loop.heartbeat()
                now = time.monotonic()
                idle = int(not st.running)
                if now - last_status >= STATUS_EVERY_S[idle]:
                    last_status = now
                    self._publish_status()
                try:
                    command = self.commands.get(timeout=WATCH_EVERY_S[idle])
                except queue_module.Empty:
                    continue
                if command.get("op") == "shutdown":
                    break
                self._run(command)
        finally:
            st.shutdown()
            self.station = self._hooked = None
            try:
                self.events.put({"type": "closed"})
                self.events.close()
                self.events.join_thread()
            except (OSError, ValueError):
                pass
            self.shared.close()

    def _run(self, command: dict) -> None:
        """One command; its failure is a message (or the reply's error), never the host's end."""
        op = command.get("op")
        ident = command.get("id")
        try:
            if not plain(command):
                raise ValueError("not plain data")
            value = self._apply(op, command)
            if ident is not None:
                self._send({"type": "reply", "id": ident, "value": value})
        except Exception as exc:  # noqa: BLE001 (told to the GUI, the host goes on)
            text = f"{type(exc).__name__}: {exc}"
            if ident is not None:
                self._send({"type": "reply", "id": ident, "error": text})
            else:
                self._send({"type": "message", "text": f"Loop process: {text}", "ms": 0})

    def _apply(self, op, command: dict):
        st = self.station
        if op == "call":
            name = command.get("name")
            if name not in self.CALLS:
                raise ValueError(f"no such command: {name!r}")
            result = getattr(st, name)(*command.get("args", []), **command.get("kwargs", {}))
            if name == "run_axis_check":
                return None if result is None else st.settings.camera.axis_check
            return result if plain(result) else None
        if op == "build":
            from stewart_gui.settings import Settings

            st.take_settings(
                Settings.from_dict(command["settings"]),
                rebuild_simulator=bool(command.get("rebuild_simulator")),
            )
            return st.prepare()
        if op == "controller":
            st.settings.pid_gains = dict(command.get("pid_gains") or {})
            st.set_controller(str(command["name"]), str(command.get("ruleset_json", "")))
            return None
        if op == "vision":
            from stewart_gui.core.vision import VisionConfig

            st.use_vision_config(VisionConfig.from_dict(command["config"]))
            return None
        if op == "calibration":
            from stewart_gui.core.servo import ServoCalibrationSet

            st.set_calibration(ServoCalibrationSet.from_dict(command["calibration"]))
            return None
        if op == "watch_heartbeat":
            if st.loop is not None:
                st.loop.watch_heartbeat(command.get("timeout_s"))
            return None
        if op == "frame":
            if not st.running:
                self._publish_frame()
            return None
        raise ValueError(f"no such command: {op!r}")


# -- what the GUI's station holds of the host's loop and rig --------------------------------------


class HostedLoop:
    """The GUI's handle on the host's loop: its telemetry (shared), heartbeat, calibration."""

    def __init__(self, host: LoopHost, info: dict) -> None:
        from stewart_gui.core.loop import LoopConfig
        from stewart_gui.core.servo import ServoCalibrationSet

        self._host = host
        self.telemetry = host.telemetry
        self.config = LoopConfig(period_s=float(info.get("period_s") or 1 / 60))
        self.calibration = ServoCalibrationSet.from_dict(info["calibration"])

    @property
    def ticks(self) -> int:
        return self.telemetry.count

    @property
    def recorder_error(self) -> str:
        return str(self._host.read_status().get("recorder_error") or "")

    def heartbeat(self) -> None:
        self._host.heartbeat()

    def tick_stamps(self) -> np.ndarray:
        """When the host's loop finished its newest ticks (s, CLOCK_MONOTONIC), oldest first."""
        return self._host.tick_stamps()

    def watch_heartbeat(self, timeout_s: float | None) -> None:
        self._host.send("watch_heartbeat", timeout_s=timeout_s)


class HostedSimulator:
    """The host's simulator as the GUI's station uses it: the ball, placed and pushed."""

    kind = "sim"

    def __init__(self, host: LoopHost) -> None:
        self._host = host

    @property
    def ball_mm(self) -> tuple[float, float]:
        ball = self._host.read_status().get("ball_mm") or (0.0, 0.0)
        return float(ball[0]), float(ball[1])

    def place_ball(self, x_mm: float, y_mm: float) -> None:
        self._host.send("call", name="place_ball", args=[float(x_mm), float(y_mm)], kwargs={})

    def push(self, dvx_mm_s: float, dvy_mm_s: float) -> None:
        self._host.send(
            "call", name="push_ball", args=[float(dvx_mm_s), float(dvy_mm_s)], kwargs={}
        )


class HostedDevice:
    """A camera or board opened in the host's process (only its kind is known here)."""

    def __init__(self, kind: str) -> None:
        self.kind = kind


class HostedRig:
    """The :class:`~stewart_gui.core.rig.Rig` the host built, as the GUI's station sees it."""

    def __init__(self, host: LoopHost, info: dict, geometry, kinds: tuple[str, str]) -> None:
        from stewart_gui.core.servo import ServoCalibrationSet

        self._host = host
        self.geometry = geometry
        self.simulator = HostedSimulator(host) if info.get("has_simulator") else None
        self.source = self.simulator if info.get("source_is_simulator") else HostedDevice(kinds[0])
        self.board = self.simulator if info.get("board_is_simulator") else HostedDevice(kinds[1])
        self.camera_latency_s = float(info.get("camera_latency_s", 0.0))
        self.frame_rate_hz = float(info.get("frame_rate_hz", 60.0))
        self.calibration = ServoCalibrationSet.from_dict(info["calibration"])
        self._hints = dict(info.get("hints") or {})

    def vision_hints(self) -> dict:
        return dict(self._hints)

    def actual_pose(self):
        from stewart_gui.core.geometry import Pose

        pose = self._host.read_status().get("pose")
        if pose is None:
            return None
        return Pose(roll=float(pose[0]), pitch=float(pose[1]))

    def close(self) -> None:
        """The host closes its devices."""
