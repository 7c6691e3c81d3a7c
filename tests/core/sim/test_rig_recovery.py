"""The simulated plate recovers after servo angles that no plate pose matches."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core.loop import SimClock
from stewart_gui.core.sim.rig import SimConfig, SimRig


@pytest.mark.parametrize(
    "jam_deg",
    [
        (60, 60, -60, -60, -60, -60),
        (60, 60, 60, -60, -60, -60),
        (70, 70, 0, 0, -70, -70),
        (20, 20, 20, 20, -70, -70),
    ],
)
def test_plate_comes_back_level_after_an_unreachable_pose(jam_deg):
    clock = SimClock()
    rig = SimRig(SimConfig(), clock=clock)
    rig.connect()
    cal = rig.calibration
    rig.write_pulses(cal.angles_to_pulses(np.array(jam_deg, float)).pulses_us)
    clock.sleep_until(1.0)
    rig.advance_to(1.0)
    assert np.all(np.isfinite(rig.pose))
    rig.write_pulses(cal.angles_to_pulses(rig.solver.angles_deg(0.0, 0.0)).pulses_us)
    clock.sleep_until(2.0)
    rig.advance_to(2.0)
    # Level within the servos' dead band (0.2° of horn: about 0.1° of plate).
    assert rig.tilt_deg == pytest.approx((0.0, 0.0), abs=0.2)
    assert np.abs(rig.pose).max() < 0.2
