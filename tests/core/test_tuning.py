"""The robust tuner: seeded rigs, a stop that keeps the best, and the same result on a pool."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core import tuning
from stewart_gui.core.sim.profiles import load_rig_profile


def test_a_stopped_tuning_returns_the_best_it_had():
    calls = []

    def stop():
        calls.append(1)
        return len(calls) > 2  # stop at the third evaluation, as a Ctrl-C would

    result = tuning.tune_controller(
        tuning.PIDTunable(),
        [load_rig_profile("ideal")],
        budget=10,
        duration_s=1.0,
        workers=1,
        should_stop=stop,
    )
    assert result.stopped
    assert len(result.history) == 2
    assert result.cost == min(c for _, c in result.history)
    assert np.all(result.params > 0)


def test_a_pool_gives_the_same_metrics_as_one_process():
    tunable = tuning.PIDTunable()
    rigs = tuning.seeded_rigs(load_rig_profile("ideal"), 2)
    jobs = tuning.jobs_for(tunable, tunable.x0(), rigs, duration_s=1.0)[-2:]
    here = tuning.evaluate(None, jobs)
    with tuning.make_pool(2) as pool:
        there = tuning.evaluate(pool, jobs)
    assert here == there


def test_start_parameters_must_fit_the_tunable():
    with pytest.raises(ValueError, match="4 positive numbers"):
        tuning.tune_controller(
            tuning.PIDTunable(), [load_rig_profile("ideal")], x0=[1, 2], workers=1
        )
