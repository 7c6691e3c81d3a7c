"""Background work (experiments, tuning) yields the cores to the live loop and the GUI."""

from __future__ import annotations

import os
import subprocess
import sys

import pytest

from stewart_gui.core import tuning

linux_only = pytest.mark.skipif(not hasattr(os, "SCHED_IDLE"), reason="Linux scheduling classes")


@linux_only
def test_a_tuning_worker_runs_in_the_idle_class_and_the_parent_does_not():
    with tuning.make_pool(1) as pool:
        pid = pool.submit(os.getpid).result(timeout=60)
        assert os.sched_getscheduler(pid) == os.SCHED_IDLE
    assert os.sched_getscheduler(0) == os.SCHED_OTHER


def _in_a_child(code: str) -> str:
    prelude = "from stewart_gui.core.priority import lower_priority\n"
    out = subprocess.run(
        [sys.executable, "-c", prelude + code], capture_output=True, text=True, timeout=60
    )
    assert out.returncode == 0, out.stderr
    return out.stdout.strip()


def test_without_the_idle_class_the_job_takes_the_lowest_nice():
    """macOS and BSDs have nice but no SCHED_IDLE (faked here by removing it)."""
    got = _in_a_child(
        "import os\nos.__dict__.pop('SCHED_IDLE', None)\nlower_priority()\nprint(os.nice(0))"
    )
    assert int(got) == 19


def test_a_refused_idle_class_falls_back_to_nice():
    got = _in_a_child(
        "import os\n"
        "def refuse(*a):\n    raise PermissionError('not allowed')\n"
        "os.sched_setscheduler = refuse\nlower_priority()\nprint(os.nice(0))"
    )
    assert int(got) == 19


def test_a_tuning_worker_started_on_the_loops_core_uses_every_core_of_the_app():
    """A tuning job started from the window runs on the loop's core (the GUI's process keeps
    off it); its workers go back to every core the app has."""
    if not hasattr(os, "sched_setaffinity") or len(os.sched_getaffinity(0)) < 2:
        pytest.skip("needs two cores and Linux affinity")
    cpus = sorted(os.sched_getaffinity(0))
    got = _in_a_child(
        "import os\n"
        "from stewart_gui.core import priority, tuning\n"
        f"os.environ[priority.LOOP_CPU_ENV] = '{cpus[-1]}'\n"
        f"os.sched_setaffinity(0, {set(cpus[:-1])!r})  # the GUI's, as inherited\n"
        "priority.share_the_loops_core()\n"
        "print(sorted(os.sched_getaffinity(0)))\n"
        "with tuning.make_pool(1) as pool:\n"
        "    pid = pool.submit(os.getpid).result(timeout=60)\n"
        "    print(sorted(os.sched_getaffinity(pid)))\n"
    )
    assert got.splitlines() == [str([cpus[-1]]), str(cpus)]


def test_without_control_over_cores_nothing_is_pinned():
    """Windows and macOS: no sched_setaffinity (faked here by removing it)."""
    got = _in_a_child(
        "import os\n"
        "from stewart_gui.core import priority\n"
        "before = os.sched_getaffinity(0)\n"
        "del os.sched_setaffinity\n"
        "undo = priority.keep_off_the_loops_core()\n"
        "priority.share_the_loops_core(); undo()\n"
        "print(priority.loop_cpu(), os.sched_getaffinity(0) == before)\n"
    )
    assert got == "None True"
