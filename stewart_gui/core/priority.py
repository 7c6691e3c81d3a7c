"""Who gets the cores: the live loop first, then the GUI, then background work.

Background work (experiments, tuning) runs at the lowest priority (:func:`lower_priority`). On
Linux with two cores or more the live loop has a core of its own, the last
(:func:`loop_cpu`): its process keeps to it, and so does an experiment's
(:func:`share_the_loops_core`), which in the idle class fills the loop's idle time there and
gives it up the moment a tick wakes; the GUI's process keeps to the other cores while the loop's
process runs (:func:`keep_off_the_loops_core`). Measured on a 2-core VM: with the GUI free to
land on the loop's core the tick period's p99 was 23-34 ms in half the runs, against 18-22 ms
with the cores shared out. Tuning workers use every core the app has (:func:`app_cpus`).
Elsewhere (Windows, macOS) only the priority changes.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Callable

#: Tells processes started by the GUI's which core is the loop's (they inherit the GUI's
#: narrowed set of cores and could not tell otherwise).
LOOP_CPU_ENV = "STEWART_GUI_LOOP_CPU"
_narrowed = False
_before_pin: set[int] | None = None  # this process's cores before share_the_loops_core()


def lower_priority() -> None:
    """The job yields to the live loop and the GUI. On Linux the idle scheduling class: a
    waking normal task (the loop's tick) takes the core from it at once, which nice 19 alone
    does not promise (the job may finish its time slice first, ~1-3 ms). Elsewhere, or if the
    class is refused, the lowest nice (19); on Windows the below-normal priority class. On a
    free core the job runs as fast as ever."""
    idle = getattr(os, "SCHED_IDLE", None)
    if idle is not None:
        try:
            os.sched_setscheduler(0, idle, os.sched_param(0))
            return
        except OSError:
            pass
    if hasattr(os, "nice"):
        try:
            os.nice(19)
        except OSError:
            pass
    elif sys.platform == "win32":  # pragma: no cover - not on the CI's Linux
        import ctypes

        below_normal = 0x4000
        kernel32 = ctypes.windll.kernel32  # type: ignore[attr-defined]
        kernel32.SetPriorityClass(kernel32.GetCurrentProcess(), below_normal)


def loop_cpu() -> int | None:
    """The live loop's core: the last this app may use (None: fewer than two cores, or no
    control over cores on this platform)."""
    if not hasattr(os, "sched_setaffinity"):
        return None
    named = os.environ.get(LOOP_CPU_ENV, "")
    if named.isdigit():
        return int(named)
    cpus = os.sched_getaffinity(0)
    return max(cpus) if len(cpus) >= 2 else None


def app_cpus() -> set[int] | None:
    """Every core the app has: this process's and the loop's (None: no control over cores)."""
    if not hasattr(os, "sched_getaffinity"):
        return None
    cpu = loop_cpu()
    own = _before_pin if _before_pin is not None else os.sched_getaffinity(0)
    return own | (set() if cpu is None else {cpu})


def keep_off_the_loops_core() -> Callable[[], None]:
    """This process (the GUI's) leaves the loop's core to the loop and the processes it starts
    from now on know which core that is; returns the undo (call it when the loop's process
    has ended)."""
    global _narrowed
    cpu = loop_cpu()
    if cpu is None or _narrowed:
        return lambda: None
    before = os.sched_getaffinity(0)
    try:
        os.sched_setaffinity(0, before - {cpu})
    except OSError:
        return lambda: None
    _narrowed = True
    os.environ[LOOP_CPU_ENV] = str(cpu)

    def undo() -> None:
        global _narrowed
        _narrowed = False
        os.environ.pop(LOOP_CPU_ENV, None)
        use_cpus(before)

    return undo


def share_the_loops_core() -> None:
    """Keep this process (the loop's, an experiment's) to the loop's core."""
    global _before_pin
    cpu = loop_cpu()
    if cpu is not None:
        _before_pin = os.sched_getaffinity(0)
        use_cpus({cpu})


def use_cpus(cpus: set[int] | None) -> None:
    """Let this process use ``cpus`` (None or empty: leave it as it is)."""
    if cpus and hasattr(os, "sched_setaffinity"):
        try:
            os.sched_setaffinity(0, cpus)
        except OSError:
            pass
