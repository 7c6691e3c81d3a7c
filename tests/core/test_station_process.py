"""The live loop in its own process (core.loop_host): shared memory, commands, safety."""

from __future__ import annotations

import multiprocessing
import os
import signal
import subprocess
import sys
import textwrap
import time
from multiprocessing import shared_memory

import numpy as np
import pytest

from stewart_gui.core.loop import Telemetry
from stewart_gui.core.loop_host import Mailbox, plain
from stewart_gui.core.station import Station
from stewart_gui.settings import Settings

FIELDS = tuple(f"f{i}" for i in range(35))
ROWS = 64


def _wait(predicate, timeout_s: float = 20.0) -> bool:
    end = time.monotonic() + timeout_s
    while time.monotonic() < end:
        if predicate():
            return True
        time.sleep(0.02)
    return bool(predicate())


def _write_rows(name: str, count: int) -> None:
    """In another process: row i holds i in every field, written as fast as possible."""
    shm = shared_memory.SharedMemory(name=name)
    tel = Telemetry(FIELDS, ROWS, buffer=shm.buf)
    for i in range(count):
        tel.append(np.full(len(FIELDS), float(i)))
    del tel
    shm.close()


def test_a_reader_in_another_process_never_sees_a_torn_or_reordered_row():
    shm = shared_memory.SharedMemory(create=True, size=Telemetry.nbytes(len(FIELDS), ROWS))
    try:
        reader = Telemetry(FIELDS, ROWS, buffer=shm.buf)
        reader.clear()
        writer = multiprocessing.get_context("spawn").Process(
            target=_write_rows, args=(shm.name, 300_000)
        )
        writer.start()
        reads = 0
        while writer.is_alive() or reads == 0:
            rows = np.column_stack(list(reader.latest().values()))
            if len(rows):
                reads += 1
                # every row whole (one value in all fields) and the rows consecutive
                assert np.all(rows == rows[:, :1]), "a torn row"
                assert np.all(np.diff(rows[:, 0]) == 1.0), "rows out of order"
        writer.join(10)
        assert reader.count == 300_000 and reads > 10
        np.testing.assert_array_equal(reader.series("f7"), np.arange(300_000 - ROWS, 300_000))
        del reader, rows
    finally:
        shm.close()
        shm.unlink()


def test_a_mailbox_gives_back_the_newest_message_and_image_once():
    box = Mailbox(bytearray(Mailbox.nbytes(1000)), 1000)
    assert box.read() is None
    image = np.arange(300, dtype=np.uint8).reshape(10, 10, 3)
    box.write({"n": 1}, image)
    box.write({"n": 2}, image[::-1])
    seq, meta, got = box.read()
    assert meta["n"] == 2 and np.array_equal(got, image[::-1])
    assert box.read(seq) is None  # nothing newer
    big = np.zeros((40, 40, 3), np.uint8)  # 4800 bytes > 1000: shared scaled down
    box.write({"n": 3}, big)
    _, meta, got = box.read(seq)
    assert got.nbytes <= 1000 and got.shape[2] == 3


def test_only_plain_data_crosses():
    assert plain({"op": "call", "args": [1.0, "x", None, [True]]})
    assert not plain({"op": "call", "args": [object()]})
    assert not plain({1: "key not a string"})


@pytest.fixture
def hosted():
    station = Station(Settings(), loop_process=True)
    station.prepare()
    assert _wait(lambda: station.available), station.reason
    yield station
    station.shutdown()
    assert not multiprocessing.active_children(), "the loop's process outlived its station"


def test_the_hosted_loop_balances_the_ball_and_shares_its_telemetry(hosted):
    assert hosted._host.pid != os.getpid()
    assert hosted.simulator is not None and hosted.board is hosted.simulator
    hosted.place_ball(100.0, 80.0)
    assert _wait(lambda: np.hypot(*hosted.simulator.ball_mm) > 100.0, 5.0)
    hosted.start()
    assert _wait(lambda: hosted.running, 5.0)
    # the ball comes to the centre: the loop in the other process really closes
    assert _wait(lambda: np.hypot(*hosted.simulator.ball_mm) < 15.0, 20.0)
    tel = hosted.telemetry(1.0)
    assert len(tel["t_s"]) > 20 and np.all(np.diff(tel["t_s"]) > 0)
    assert np.hypot(tel["x_mm"][-1], tel["y_mm"][-1]) < 20.0
    got = None
    for _ in range(100):
        got = hosted.poll_view(keep_stages=False) or got
        time.sleep(0.02)
    image, detection = got
    assert image.ndim == 3 and detection.status == "ok" and detection.plate_found


def test_estop_through_shared_memory_stops_the_ticks_and_levels(hosted):
    hosted.place_ball(100.0, 80.0)
    hosted.start()
    assert _wait(lambda: hosted.running and hosted.loop.ticks > 30, 10.0)
    assert _wait(lambda: max(map(abs, _pose(hosted))) > 0.4, 10.0)  # tilted to catch the ball
    hosted.estop()
    assert hosted.state == "E-STOP"  # at once, on the caller's thread
    ticks = hosted.loop.ticks
    # levelled to within the servos' dead band (the simulator moves on as its camera is read:
    # the stopped preview reads it)
    assert _wait(lambda: _viewed(hosted) and max(map(abs, _pose(hosted))) < 0.15, 5.0)
    time.sleep(0.3)
    assert hosted.loop.ticks <= ticks + 1 and hosted.state == "E-STOP"
    hosted.start()
    assert _wait(lambda: hosted.running and hosted.loop.ticks > ticks + 10, 5.0)


def _viewed(station) -> bool:
    station.poll_view(keep_stages=False)
    return True


def _pose(station):
    pose = station.current_pose()
    return (0.0, 0.0) if pose is None else (pose.roll, pose.pitch)


def test_a_dead_loop_process_is_a_clear_fault_and_start_starts_another(hosted):
    hosted.start()
    assert _wait(lambda: hosted.running, 5.0)
    old = hosted._host.pid
    os.kill(old, signal.SIGKILL)
    assert _wait(lambda: hosted.state == "FAULT", 5.0)
    assert "loop's process ended" in hosted.reason and "Traceback" not in hosted.reason
    hosted.start()
    assert _wait(lambda: hosted.running, 20.0)
    assert hosted._host.pid != old


def test_the_loop_keeps_its_rate_while_an_experiment_runs(hosted):
    """Loose bound (the benchmark carries the target): ≥ 80 % of nominal from the host's own
    tick stamps, with the loop, the experiment and this process three processes."""
    hosted.place_ball(100.0, 80.0)
    hosted.start()
    assert _wait(lambda: hosted.running, 5.0)
    plan = hosted.experiment_plan([(100.0, 80.0)] * 4, duration_s=60.0)
    job = hosted.start_experiment(plan)
    assert _wait(lambda: job.poll() is not None and job.fraction > 0, 30.0)
    assert len({os.getpid(), hosted._host.pid, job.pid}) == 3
    _assert_the_cores_are_shared_out(hosted._host.pid, job.pid)
    time.sleep(0.5)
    t0 = time.monotonic()
    time.sleep(3.0)
    stamps = hosted._host.tick_stamps()
    stamps = stamps[stamps >= t0]
    assert job.alive and not job.finished, "the experiment ran throughout"
    rate = (len(stamps) - 1) / (stamps[-1] - stamps[0])
    nominal = 1.0 / hosted.loop.config.period_s
    assert rate >= 0.8 * nominal, f"{rate:.1f} Hz with an experiment (nominal {nominal:.0f} Hz)"


def _assert_the_cores_are_shared_out(loop_pid: int, job_pid: int) -> None:
    """core.priority: the loop has the last core; the experiment fills its idle time there in
    the idle class; this (the GUI's) process keeps to the others."""
    if not hasattr(os, "sched_setaffinity") or len(_BEFORE) < 2:
        return
    last = max(_BEFORE)
    assert os.sched_getaffinity(loop_pid) == {last}
    assert os.sched_getaffinity(job_pid) == {last}
    assert os.sched_getscheduler(job_pid) == os.SCHED_IDLE
    assert os.sched_getaffinity(0) == _BEFORE - {last}


_BEFORE = os.sched_getaffinity(0) if hasattr(os, "sched_getaffinity") else set()


@pytest.mark.skipif(len(_BEFORE) < 2, reason="needs two cores and Linux affinity")
def test_the_windows_process_gets_its_cores_back_when_the_loops_process_ends():
    station = Station(Settings(), loop_process=True)
    station.prepare()
    try:
        assert _wait(lambda: station.available), station.reason
        assert max(_BEFORE) not in os.sched_getaffinity(0)
    finally:
        station.shutdown()
    assert os.sched_getaffinity(0) == _BEFORE
    assert "STEWART_GUI_LOOP_CPU" not in os.environ


def test_the_loop_process_levels_and_ends_when_the_windows_process_dies(tmp_path):
    script = textwrap.dedent(
        """
        import os, signal, sys, time
        from stewart_gui.core.station import Station
        from stewart_gui.settings import Settings

        if __name__ == "__main__":
            station = Station(Settings(), loop_process=True)
            station.prepare()
            while not station.available:
                time.sleep(0.05)
            station.start()
            while not station.running:
                time.sleep(0.05)
            print(station._host.pid, flush=True)
            os.kill(os.getpid(), signal.SIGKILL)  # no clean-up at all
        """
    )
    path = tmp_path / "gui.py"
    path.write_text(script)
    proc = subprocess.run(
        [sys.executable, str(path)], capture_output=True, text=True, timeout=60, cwd=os.getcwd()
    )
    host_pid = int(proc.stdout.split()[0])
    assert _wait(lambda: not _exists(host_pid), 10.0), "the loop's process was orphaned"


def _exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    try:  # a zombie (not reaped yet) is gone too
        with open(f"/proc/{pid}/stat") as f:
            return f.read().split(")")[-1].split()[0] != "Z"
    except OSError:
        return False
