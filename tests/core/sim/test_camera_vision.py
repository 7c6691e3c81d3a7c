"""The virtual camera's frames, through the real vision pipeline, give back the ball's position."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core.experiment import ExperimentConfig, _pipeline_for, build_sim_loop
from stewart_gui.core.loop import LoopState, SimClock
from stewart_gui.core.sim.rig import SimConfig, SimRig

POINTS = [
    (0, 0, 0, 0),
    (100, 0, 0, 0),
    (0, -100, 0, 0),
    (-110, 110, 0, 0),
    (120, -120, 0, 0),
    (50, 60, 2, -2),
    (-80, -30, -1.5, 1.0),
]


@pytest.mark.parametrize("ball", ["ping-pong", "rubber"])
def test_pipeline_recovers_true_ball_position_within_2_mm(ball):
    clock = SimClock()
    rig = SimRig(SimConfig(seed=1), clock=clock)
    rig.set_ball(ball)
    rig.open()
    pipeline = _pipeline_for(rig)
    for x, y, roll, pitch in POINTS:
        rig.place_ball(x, y)
        rig.set_tilt(roll, pitch)
        clock.sleep_until(clock.now() + 0.05)
        frame = rig.read()
        det = pipeline.process(frame.image_bgr)
        assert det.ball_mm is not None, (x, y, det.status)
        assert np.hypot(det.ball_mm[0] - x, det.ball_mm[1] - y) <= 2.0, (x, y, det.ball_mm)


def test_no_ball_on_the_frame_is_no_detection():
    clock = SimClock()
    rig = SimRig(clock=clock)
    rig.set_rim(False)
    rig.open()
    pipeline = _pipeline_for(rig)
    rig.place_ball(100.0, 0.0, 3000.0, 0.0)  # gone over the edge in a few ms
    clock.sleep_until(0.2)
    frame = rig.read()
    assert not rig.ball_on_plate
    assert pipeline.process(frame.image_bgr).ball_mm is None


def test_loop_with_virtual_camera_faults_and_levels_when_the_ball_vanishes():
    cfg = ExperimentConfig(camera="virtual", rim=False, duration_s=3.0)
    from stewart_gui.core.control import PIDController, make_estimator

    loop, rig = build_sim_loop(
        PIDController(kp=0.0, ki=0.0, kd=0.0), cfg, estimator=make_estimator("lowpass")
    )
    rig.place_ball(0.0, 0.0)
    assert loop.run(0.5) is LoopState.IDLE  # the ball is seen: running
    rig.push(3000.0, 0.0)
    assert loop.run(2.0) is LoopState.FAULT
    assert "ball lost" in loop.reason
    rig.advance_to(rig.clock.now() + 1.0)
    assert rig.tilt_deg == pytest.approx((0.0, 0.0), abs=0.2)
