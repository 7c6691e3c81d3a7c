"""The steady band's peak and RMS are different figures (the experiment table shows both)."""

from __future__ import annotations

import math

import numpy as np

from stewart_gui.core.experiment import compute_metrics


def test_peak_and_rms_of_a_steady_oscillation_are_its_amplitude_and_amplitude_over_root_two():
    # The ball swings x = A sin(2πt/T) about the set point, always inside the 10 mm band: it is
    # settled from the start; over whole periods the largest distance is A and the RMS A/√2.
    a_mm, period_s = 6.0, 1.0
    t = np.arange(0.0, 20.0, 0.001)
    x = a_mm * np.sin(2 * math.pi * t / period_s)
    m = compute_metrics(t, x, np.zeros_like(t), 0.0, 0.0, band_mm=10.0)
    assert m.settling_time_s == 0.0
    assert math.isclose(m.band_peak_mm, a_mm, rel_tol=1e-4)
    assert math.isclose(m.band_rms_mm, a_mm / math.sqrt(2), rel_tol=1e-3)


def test_a_ball_at_rest_off_centre_has_peak_equal_to_rms():
    # Not a bug: a ball that stopped 0.8 mm from the set point is 0.8 mm away at every tick.
    t = np.linspace(0.0, 10.0, 601)
    m = compute_metrics(t, np.full_like(t, 0.8), np.zeros_like(t), 0.0, 0.0)
    assert math.isclose(m.band_peak_mm, 0.8) and math.isclose(m.band_rms_mm, 0.8)
