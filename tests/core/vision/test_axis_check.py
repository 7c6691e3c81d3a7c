"""The axis check on the simulator's virtual camera, turned and mirrored every way."""

from __future__ import annotations

import itertools

import pytest

from stewart_gui.core.experiment import _pipeline_for
from stewart_gui.core.loop import SimClock
from stewart_gui.core.sim.rig import SimConfig, SimRig
from stewart_gui.core.vision.axes import (
    orientation_from_motions,
    run_axis_check,
    start_refusal,
)
from stewart_gui.core.vision.pipeline import orientation_matrix

COMBINATIONS = list(itertools.product((0, 90, 180, 270), (False, True)))


def _check_on(rig, clock):
    pipeline = _pipeline_for(rig)
    rig.open()

    def wait(seconds):
        clock.sleep_until(clock.now() + seconds)

    def ball_px():
        frame = rig.read()
        return None if frame is None else pipeline.process(frame.image_bgr).ball_px

    def set_tilt(roll_deg, pitch_deg):
        if (roll_deg, pitch_deg) == (0.0, 0.0):
            rig.place_ball(0.0, 0.0)  # the user puts the ball back in the middle
        rig.set_tilt(roll_deg, pitch_deg)

    return run_axis_check(set_tilt, wait, ball_px)


@pytest.mark.parametrize("rotation_deg, mirrored", COMBINATIONS)
def test_axis_check_finds_how_the_virtual_camera_is_turned(rotation_deg, mirrored):
    clock = SimClock()
    rig = SimRig(SimConfig(seed=3), clock=clock)
    rig.set_camera_orientation(rotation_deg, mirrored)
    result = _check_on(rig, clock)
    assert result.ok, result.reason
    assert (result.rotation_deg, result.mirrored) == (rotation_deg, mirrored)
    # The setting the check found really undoes the camera: +pitch then reads as +x.
    t = orientation_matrix(result.rotation_deg, result.mirrored)
    px, py = t @ result.pitch_motion
    rx, ry = t @ result.roll_motion
    assert px > 0 and abs(py) < 0.2 * px
    assert ry < 0 and abs(rx) < 0.2 * -ry


def test_loop_refuses_while_the_check_disagrees_with_the_setting():
    clock = SimClock()
    rig = SimRig(SimConfig(seed=4), clock=clock)
    rig.set_camera_orientation(90, True)
    result = _check_on(rig, clock)
    refusal = start_refusal(result, 0, False)
    assert refusal is not None and "axis check" in refusal and "90" in refusal
    assert start_refusal(result, 90, True) is None
    assert start_refusal(None, 0, False) is None  # never checked: nothing to disagree with


def test_a_ball_that_does_not_move_is_no_answer():
    result = orientation_from_motions((0.5, 0.2), (0.1, -0.3))
    assert not result.ok and "hardly moved" in result.reason
    same_way = orientation_from_motions((40.0, 0.0), (38.0, 5.0))
    assert not same_way.ok
    lost = orientation_from_motions((float("nan"), 0.0), (0.0, -30.0))
    assert not lost.ok and "lost" in lost.reason
    assert start_refusal(lost, 0, False) is None
