"""No silent loop failure: every stage of a tick inside the fault handling, nothing non-finite
past a stage, the plate levelled after every fault, and a soak with random faults of each kind.

The soak runs in simulated time (SimClock): ten simulated minutes take far less wall time.
"""

from __future__ import annotations

import math
import random
import threading

import numpy as np
import pytest

from stewart_gui.core.control import PIDController, make_estimator
from stewart_gui.core.loop import (
    ControlLoop,
    IdealSensor,
    LoopConfig,
    LoopState,
    SimClock,
    WallClock,
)
from stewart_gui.core.sim.rig import SimConfig, SimRig
from tests.core.loop_faults import (
    FAULT_KINDS,
    FaultPlan,
    FaultyBoard,
    FaultyController,
    FaultyEstimator,
    FaultySensor,
    FaultySetpoint,
    plate_level,
)

#: the reason's first words for each stage's faults
EXPECTED_REASON = {
    "sensor": ("camera lost", "sensor failed", "ball lost"),
    "estimator": ("estimator failed",),
    "setpoint": ("setpoint failed",),
    "controller": ("controller failed",),
    "board": ("board lost",),
    "tilt": ("board lost",),
}
LEVEL_WITHIN_S = 0.3


def _rig_loop(seed: int = 0, *, config: LoopConfig | None = None):
    clock = SimClock()
    rig = SimRig(SimConfig(seed=seed), clock=clock)
    rig.connect()
    plan = FaultPlan()
    loop = ControlLoop(
        sensor=FaultySensor(IdealSensor(rig), plan),
        board=FaultyBoard(rig, plan),
        controller=FaultyController(PIDController(kp=0.1, ki=0.02, kd=0.05), plan),
        estimator=FaultyEstimator(make_estimator("lowpass"), plan),
        clock=clock,
        config=config,
        setpoint=FaultySetpoint(plan),
    )
    return loop, rig, plan


def _time_to_level(rig, clock, limit_s: float = 2.0, step_s: float = 0.01) -> float:
    """Simulated seconds from now until the plate is level (|roll|, |pitch| < 0.5°)."""
    t0 = clock.now()
    while not plate_level(rig):
        if clock.now() - t0 > limit_s:
            return math.inf
        clock.sleep_until(clock.now() + step_s)
        rig.advance_to(clock.now())
    return clock.now() - t0


@pytest.mark.parametrize("kind", FAULT_KINDS)
def test_each_fault_is_a_fault_with_its_stage_and_a_level_plate(kind):
    loop, rig, plan = _rig_loop()
    rig.place_ball(100.0, -60.0)
    assert loop.run(0.15) is LoopState.IDLE
    assert not plate_level(rig, 2.0)  # the plate is working: tilted toward the ball
    plan.arm(kind)
    assert loop.run(1.0, resume=True) is LoopState.FAULT
    assert plan.fired == [kind]
    assert loop.reason.startswith(EXPECTED_REASON[kind.split("-")[0]]), loop.reason
    assert _time_to_level(rig, loop.clock) <= LEVEL_WITHIN_S
    loop.reset()
    assert loop.run(0.5) is LoopState.IDLE  # and it runs again
    assert loop.reason == "finished"


def test_controller_returning_none_in_the_thread_is_a_fault_not_a_dead_running_loop():
    clock = WallClock()
    rig = SimRig(SimConfig(ideal=True), clock=clock)
    rig.connect()
    plan = FaultPlan()
    loop = ControlLoop(
        sensor=IdealSensor(rig),
        board=rig,
        controller=FaultyController(PIDController(), plan),
        estimator=make_estimator("raw"),
        clock=clock,
    )
    faulted = threading.Event()
    loop.fault_raised.connect(lambda _why: faulted.set())
    plan.arm("controller-none")
    loop.start()
    assert faulted.wait(5.0)
    loop._thread.join(2.0)
    assert not loop._thread.is_alive()
    assert loop.state is LoopState.FAULT and "returned None" in loop.reason


def test_one_nan_measurement_never_reaches_the_pid_integrator():
    loop, rig, plan = _rig_loop()
    pid = loop.controller.inner
    rig.place_ball(80.0, 80.0)
    loop.run(0.5)
    plan.arm("sensor-nan")
    assert loop.run(0.5, resume=True) is LoopState.FAULT
    assert "sensor failed" in loop.reason and "nan" in loop.reason
    integrals = [pid._axes[a].integral for a in ("x", "y")]
    assert all(math.isfinite(v) for v in integrals)
    loop.reset()
    loop.run(0.5)
    tel = loop.telemetry.latest()
    assert np.all(np.isfinite(tel["roll_cmd_deg"])) and np.all(np.isfinite(tel["pulse0_us"]))


def test_a_ball_reported_a_billion_mm_away_does_not_tilt_the_plate():
    loop, rig, plan = _rig_loop()
    plan.arm("sensor-huge")
    assert loop.run(0.5) is LoopState.FAULT
    assert "more than 1000 mm" in loop.reason
    pulses = loop.telemetry.latest()["pulse0_us"]
    assert len(pulses) == 0 or np.all(np.abs(pulses - pulses[0]) < 50)
    assert plate_level(rig)


def test_listeners_that_raise_do_not_escape_the_loop():
    loop, rig, _plan = _rig_loop()

    def broken(*_args):
        raise RuntimeError("a listener broke")

    loop.tick_done.connect(broken)
    loop.state_changed.connect(broken)
    loop.fault_raised.connect(broken)
    assert loop.run(0.5) is LoopState.FAULT  # no exception out of run()
    assert loop.reason.startswith("tick_done handler failed")
    assert _time_to_level(rig, loop.clock) <= LEVEL_WITHIN_S


def test_a_frozen_gui_levels_and_holds_the_plate():
    clock = WallClock()
    rig = SimRig(SimConfig(ideal=True), clock=clock)
    rig.connect()
    loop = ControlLoop(
        sensor=IdealSensor(rig),
        board=rig,
        controller=PIDController(kp=0.1, kd=0.05),
        estimator=make_estimator("lowpass"),
        clock=clock,
    )
    rig.place_ball(100.0, 0.0)
    faulted = threading.Event()
    loop.fault_raised.connect(lambda _why: faulted.set())
    loop.watch_heartbeat(0.5)
    loop.start()  # nobody calls heartbeat(): a GUI thread that hangs
    assert faulted.wait(5.0)
    assert loop.state is LoopState.FAULT and loop.reason.startswith("GUI not responding")
    assert plate_level(rig, 0.1)  # ideal mode: levelled at once


def test_a_live_heartbeat_keeps_the_loop_running():
    clock = SimClock()
    rig = SimRig(SimConfig(), clock=clock)
    rig.connect()
    loop = ControlLoop(
        sensor=IdealSensor(rig),
        board=rig,
        controller=PIDController(),
        estimator=make_estimator("lowpass"),
        clock=clock,
    )
    loop.watch_heartbeat(0.5)
    loop.tick_done.connect(lambda _i: loop.heartbeat())
    assert loop.run(2.0) is LoopState.IDLE
    with pytest.raises(ValueError):
        loop.watch_heartbeat(math.nan)


@pytest.mark.parametrize(
    "options",
    [
        {"period_s": math.nan},
        {"period_s": 1e-9},
        {"telemetry_s": math.inf},
        {"ball_limit_mm": -1.0},
        {"ball_lost_frames": 0},
        {"command_limit_deg": math.nan},
    ],
)
def test_unusable_loop_config_is_refused(options):
    with pytest.raises(ValueError):
        LoopConfig(**options)


def _soak(duration_s: float, every_s: float, seed: int):
    """Random faults every ``every_s`` simulated seconds for ``duration_s``; the figures."""
    rnd = random.Random(seed)
    loop, rig, plan = _rig_loop(seed)
    clock = loop.clock
    kinds = list(FAULT_KINDS)
    rnd.shuffle(kinds)
    figures = {
        "faults": 0,
        "escaped": 0,
        "not_faulted": [],
        "level_s": [],
        "restarts": 0,
        "tilt_deg": [],
    }
    n = 0
    while clock.now() < duration_s:
        kind = kinds[n % len(kinds)] if n < len(kinds) else rnd.choice(FAULT_KINDS)
        n += 1
        try:
            loop.run(rnd.uniform(0.2, every_s - 1.5))
            # The ball knocked far off centre: the plate is well tilted when the fault comes.
            angle = rnd.uniform(0, 2 * math.pi)
            rig.place_ball(100 * math.cos(angle), 100 * math.sin(angle))
            loop.run(0.15, resume=True)
            ticks = loop.ticks
            figures["tilt_deg"].append(max(map(abs, rig.tilt_deg)))
            plan.arm(kind)
            state = loop.run(1.0, resume=True)
            if state is not LoopState.FAULT:
                figures["not_faulted"].append(kind)
            figures["faults"] += 1
            figures["level_s"].append(_time_to_level(rig, clock))
            loop.reset()
            plan.armed = None
            before = loop.ticks
            rest = max(0.1, every_s - (clock.now() % every_s))
            state = loop.run(rest)
            if loop.ticks > before and state is LoopState.IDLE:
                figures["restarts"] += 1
            elif ticks == before:
                figures["not_faulted"].append(f"{kind}: did not restart")
        except Exception as exc:  # noqa: BLE001 (counted: the target is zero)
            figures["escaped"] += 1
            figures.setdefault("escapes", []).append(f"{kind}: {exc!r}")
            loop.reset()
    return figures


def _check(figures):
    assert figures["escaped"] == 0, figures.get("escapes")
    assert figures["not_faulted"] == []
    assert figures["restarts"] == figures["faults"]
    assert max(figures["level_s"]) <= LEVEL_WITHIN_S, figures["level_s"]
    assert np.median(figures["tilt_deg"]) > 2.0  # the faults came with the plate tilted


def test_short_soak_with_every_kind_of_fault():
    figures = _soak(duration_s=len(FAULT_KINDS) * 2.5, every_s=2.5, seed=1)
    assert figures["faults"] >= len(FAULT_KINDS)
    _check(figures)


@pytest.mark.slow
def test_ten_simulated_minutes_with_a_fault_every_five_seconds():
    figures = _soak(duration_s=600.0, every_s=5.0, seed=2)
    print(
        f"\nsoak: {figures['faults']} faults, {figures['escaped']} escaped, "
        f"{figures['restarts']} restarts, level within {max(figures['level_s']):.3f} s (max), "
        f"{np.median(figures['level_s']):.3f} s (median), from a tilt of "
        f"{np.median(figures['tilt_deg']):.1f}° (median)"
    )
    assert figures["faults"] >= 110
    _check(figures)
