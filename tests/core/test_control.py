"""Controllers, estimators and set points on signals and plants with known answers."""

from __future__ import annotations

import itertools
import math
import random

import pytest

from stewart_gui.core.control import (
    BallState,
    Circle,
    Controller,
    Estimator,
    FigureEight,
    FixedPoint,
    FuzzyController,
    KalmanEstimator,
    LowPassDerivativeEstimator,
    PIDController,
    RawDifferenceEstimator,
    Square,
    TiltCommand,
    make_controller,
    make_estimator,
    make_trajectory,
)
from stewart_gui.core.fuzzy import load_preset, write_fis

G_MM_S2 = 9810.0
SOLID_BALL = 5.0 / 7.0 * G_MM_S2  # a = (5/7) g sin(tilt) for a solid ball rolling without slip


def simulate(
    controller,
    *,
    start=(80.0, -60.0),
    setpoint=(0.0, 0.0),
    t_end=20.0,
    seed=0,
    noise_mm=0.5,
    estimator=None,
):
    """Double integrator per axis: +pitch pushes toward +x, +roll toward -y. 100 Hz, jittered."""
    rnd = random.Random(seed)
    est = estimator or KalmanEstimator()
    x, y = start
    vx = vy = 0.0
    t, last_t, path = 0.0, None, []
    cmd = TiltCommand(0.0, 0.0)
    while t < t_end:
        dt = rnd.uniform(0.008, 0.012)
        ax = SOLID_BALL * math.sin(math.radians(cmd.pitch_deg))
        ay = -SOLID_BALL * math.sin(math.radians(cmd.roll_deg))
        x, vx = x + vx * dt + 0.5 * ax * dt * dt, vx + ax * dt
        y, vy = y + vy * dt + 0.5 * ay * dt * dt, vy + ay * dt
        t += dt
        state = est.update(t, x + rnd.gauss(0, noise_mm), y + rnd.gauss(0, noise_mm))
        sp = setpoint(t) if callable(setpoint) else setpoint
        cmd = controller.update(state, sp, 0.0 if last_t is None else t - last_t)
        last_t = t
        path.append((t, x, y, sp, cmd))
    return path


def test_signs_follow_the_contract():
    still = lambda x, y: BallState(0.0, x, y, 0.0, 0.0)
    for name in ("fuzzy1", "fuzzy2", "fuzzy3", "fuzzy-pd", "pid"):
        c = make_controller(name)
        assert c.update(still(100.0, 0.0), (0.0, 0.0), 0.01).pitch_deg < 0, name
        c.reset()
        assert c.update(still(0.0, 100.0), (0.0, 0.0), 0.01).roll_deg > 0, name
        c.reset()
        zero = c.update(still(0.0, 0.0), (0.0, 0.0), 0.01)
        assert abs(zero.roll_deg) < 1e-9 and abs(zero.pitch_deg) < 1e-9, name


@pytest.mark.parametrize("name, settle_s", [("fuzzy-pd", 12.0), ("fuzzy3", 12.0), ("pid", 15.0)])
def test_closed_loop_settles_a_rolling_ball(name, settle_s):
    path = simulate(make_controller(name), t_end=settle_s + 5.0)
    tail = [math.hypot(x, y) for t, x, y, *_ in path if t > settle_s]
    assert max(tail) < 5.0, f"{name}: still {max(tail):.1f} mm off after {settle_s} s"


def test_fuzzy1_is_proportional_only_so_the_ball_swings_at_the_predicted_period():
    # Fuzzy 1 has no rate input: near the centre it is a gain of one output step (3 deg) per
    # input step (80 mm), so the ball is an undamped oscillator, omega^2 = a_per_rad * gain
    gain_rad_per_mm = math.radians(3.0 / 80.0)
    period_s = 2 * math.pi / math.sqrt(SOLID_BALL * gain_rad_per_mm)
    path = simulate(
        make_controller("fuzzy1"),
        start=(40.0, 0.0),
        t_end=12.0,
        noise_mm=0.0,
        estimator=RawDifferenceEstimator(),
    )
    ups = [t for (t, x, *_), (_, x2, *_) in itertools.pairwise(path) if x < 0 <= x2]
    measured = (ups[-1] - ups[0]) / (len(ups) - 1)
    assert measured == pytest.approx(period_s, rel=0.1)


def test_fuzzy_pd_follows_a_moving_set_point():
    circle = Circle(radius_mm=50.0, period_s=20.0)
    path = simulate(
        make_controller("fuzzy-pd"), start=(50.0, 0.0), setpoint=circle.position, t_end=30.0
    )
    errors = [math.hypot(x - sp[0], y - sp[1]) for t, x, y, sp, _ in path if t > 10.0]
    assert max(errors) < 25.0


def test_output_limit_clamps_every_controller():
    far = BallState(0.0, 140.0, -140.0, 500.0, -500.0)
    for name in ("fuzzy1", "fuzzy-pd", "pid"):
        c = make_controller(name)
        c.output_limit_deg = 2.5
        cmd = c.update(far, (0.0, 0.0), 0.01)
        assert abs(cmd.roll_deg) == pytest.approx(2.5) and abs(cmd.pitch_deg) == pytest.approx(2.5)


def test_pid_terms_on_known_signals():
    pid = PIDController(kp=0.1, ki=0.0, kd=0.0, output_limit_deg=100.0)
    assert pid.update(BallState(0, 10.0, 0, 0, 0), (0.0, 0.0), 0.01).pitch_deg == pytest.approx(
        -1.0
    )
    # integral of a constant error of 10 mm for 2 s at ki = 0.05: 0.05 * 10 * 2 = 1 deg
    pid = PIDController(kp=0.0, ki=0.05, kd=0.0, output_limit_deg=100.0)
    for k in range(200):
        cmd = pid.update(BallState(k * 0.01, 0.0, 10.0, 0, 0), (0.0, 0.0), 0.01)
    assert cmd.roll_deg == pytest.approx(1.0, rel=1e-9)
    # the derivative term is kd times the error's rate the loop gives (40 mm/s here)
    pid = PIDController(kp=0.0, ki=0.0, kd=0.01, output_limit_deg=100.0)
    cmd = pid.update(BallState(0.3, 12.0, 0.0, 40.0, 0), (0.0, 0.0), 0.01)
    assert cmd.pitch_deg == pytest.approx(-0.4, rel=1e-9)


def test_pid_anti_windup_stops_the_integral_while_saturated():
    pid = PIDController(kp=0.0, ki=1.0, kd=0.0, output_limit_deg=2.0)
    for k in range(500):  # 5 s of a 10 mm error would integrate to 50 deg without anti-windup
        pid.update(BallState(k * 0.01, 10.0, 0.0, 0, 0), (0.0, 0.0), 0.01)
    # the error reverses: the output leaves saturation at once instead of after ~5 s
    cmd = None
    for k in range(30):
        cmd = pid.update(BallState(5 + k * 0.01, -10.0, 0.0, 0, 0), (0.0, 0.0), 0.01)
    assert cmd.pitch_deg < 0.0 + 2.0 - 1e-6  # no longer pinned at -(-2): unwound
    assert pid._axes["x"].integral < 2.1


@pytest.mark.parametrize(
    "estimator",
    [RawDifferenceEstimator(), LowPassDerivativeEstimator(5.0), KalmanEstimator()],
    ids=lambda e: type(e).__name__,
)
def test_estimators_recover_a_ramps_speed_at_irregular_times(estimator):
    rnd = random.Random(2)
    t = 0.0
    for _ in range(400):
        t += rnd.uniform(0.004, 0.03)
        state = estimator.update(t, 5.0 + 40.0 * t, -3.0 - 25.0 * t)
    assert state.vx_mm_s == pytest.approx(40.0, rel=1e-3)
    assert state.vy_mm_s == pytest.approx(-25.0, rel=1e-3)
    assert state.x_mm == pytest.approx(5.0 + 40.0 * t, abs=0.05)


def test_raw_difference_is_exact_and_ignores_repeated_timestamps():
    est = RawDifferenceEstimator()
    est.update(1.0, 0.0, 0.0)
    assert est.update(1.25, 10.0, -5.0).vx_mm_s == pytest.approx(40.0)
    same = est.update(1.25, 12.0, -5.0)  # a repeated timestamp: no division by zero
    assert same.x_mm == 12.0 and same.vx_mm_s == pytest.approx(40.0)


def test_filters_beat_the_raw_difference_on_noise():
    rnd = random.Random(3)
    ests = {
        "raw": RawDifferenceEstimator(),
        "lowpass": LowPassDerivativeEstimator(3.0),
        "kalman": KalmanEstimator(accel_std_mm_s2=200.0, meas_std_mm=1.0),
    }
    sq = dict.fromkeys(ests, 0.0)
    t = 0.0
    for i in range(2000):
        t += rnd.uniform(0.008, 0.012)
        z = 30.0 * t + rnd.gauss(0, 1.0)
        for k, e in ests.items():
            v = e.update(t, z, 0.0).vx_mm_s
            if i > 200:
                sq[k] += (v - 30.0) ** 2
    assert sq["kalman"] < sq["lowpass"] < sq["raw"] / 10


def test_estimator_step_settles():
    # a position step of 10 mm: the filtered position settles on it
    est = KalmanEstimator(accel_std_mm_s2=800.0, meas_std_mm=1.5)
    for k in range(50):
        est.update(k * 0.01, 0.0, 0.0)
    for k in range(50, 250):
        state = est.update(k * 0.01, 10.0, 0.0)
    assert state.x_mm == pytest.approx(10.0, abs=0.01) and abs(state.vx_mm_s) < 0.1


def test_trajectories_are_the_shapes_they_say():
    c = Circle(radius_mm=50, period_s=8)
    assert all(math.hypot(*c.position(t)) == pytest.approx(50) for t in (0, 1.3, 5.9))
    assert c.position(2.0) == pytest.approx((0.0, 50.0))
    e = FigureEight(width_mm=100, height_mm=40, period_s=10)
    assert e.position(0) == pytest.approx((0, 0)) and e.position(5) == pytest.approx((0, 0))
    assert e.position(2.5)[0] == pytest.approx(50)
    s = Square(side_mm=100, period_s=8)
    assert s.position(0) == pytest.approx((-50, -50)) and s.position(2) == pytest.approx((50, -50))
    assert s.position(3) == pytest.approx((50, 0)) and s.position(8) == pytest.approx((-50, -50))
    assert FixedPoint(3, 4).position(99) == (3, 4)
    assert make_trajectory("circle", radius_mm=10).position(0) == pytest.approx((10, 0))
    with pytest.raises(ValueError, match="unknown trajectory"):
        make_trajectory("spiral")


def test_make_controller_from_every_source(tmp_path):
    rs = load_preset("fuzzy-pd")
    rs.save(tmp_path / "mine.json")
    write_fis(rs, tmp_path / "mine.fis")
    state = BallState(0.0, 60.0, -30.0, 10.0, 5.0)
    ref = make_controller("fuzzy-pd").update(state, (0, 0), 0.01)
    assert make_controller(tmp_path / "mine.json").update(state, (0, 0), 0.01) == ref
    # the .fis keeps its binding (gains included) in "% stewart-gui" comment lines
    fis = make_controller(str(tmp_path / "mine.fis"))
    assert isinstance(fis, FuzzyController) and fis.binding.mode == "per-axis"
    assert fis.update(state, (0, 0), 0.01) == ref
    assert isinstance(make_controller("pid"), PIDController)
    for c in (fis, make_controller("pid")):
        assert isinstance(c, Controller)
    assert isinstance(make_estimator("kalman"), Estimator)
    assert isinstance(make_estimator("default"), KalmanEstimator)
    with pytest.raises(ValueError, match="unknown controller"):
        make_controller("fuzzy9")
    with pytest.raises(ValueError, match="unknown estimator"):
        make_estimator("psychic")


def test_table_mode_stays_within_its_reported_error():
    exact = make_controller("fuzzy-pd")
    table = make_controller("fuzzy-pd", table=True)
    err = table.table_error_fraction["roll"] * 10.0  # roll spans 10 deg
    rnd = random.Random(4)
    for _ in range(100):
        s = BallState(
            0,
            rnd.uniform(-140, 140),
            rnd.uniform(-140, 140),
            rnd.uniform(-150, 150),
            rnd.uniform(-150, 150),
        )
        a, b = exact.update(s, (0, 0), 0.01), table.update(s, (0, 0), 0.01)
        assert (
            abs(a.roll_deg - b.roll_deg) <= 1.5 * err
            and abs(a.pitch_deg - b.pitch_deg) <= 1.5 * err
        )


def test_fuzzy_controller_reports_when_no_rule_fired():
    rs = load_preset("fuzzy3")
    for i in reversed(range(len(rs.rules))):
        if rs.rules[i].antecedents[0].term == "PG":
            rs.remove_rule(i)
    c = FuzzyController(rs)
    cmd = c.update(BallState(0, 0.0, 149.0, 0, 0), (0.0, 0.0), 0.01)
    assert c.defaulted and cmd.roll_deg == 0.0
    c.update(BallState(0, 0.0, 10.0, 0, 0), (0.0, 0.0), 0.01)
    assert not c.defaulted and set(c.last_inputs) == {"x", "y"}


def test_a_controller_keeps_its_snapshot_while_the_rule_set_is_edited():
    rs = load_preset("fuzzy-pd")
    c = FuzzyController(rs)
    state = BallState(0.0, 50.0, 0.0, 40.0, 0.0)
    before = c.update(state, (0, 0), 0.01)
    rs.set_gain("dx", 0.5)
    rs.set_setting("and_op", "prod")
    assert c.update(state, (0, 0), 0.01) == before
    assert FuzzyController(rs).update(state, (0, 0), 0.01) != before


@pytest.mark.parametrize("name", ["raw", "lowpass", "kalman"])
def test_estimator_follows_a_clock_that_restarts(name):
    """A reopened camera counts time from 0 again: the speed must follow the new clock."""
    est = make_estimator(name)
    for i in range(50):
        est.update(100.0 + i * 0.02, 2.0 * i, 0.0)  # 100 mm/s
    for i in range(100):
        state = est.update(0.5 + i * 0.02, 10.0 * i, 0.0)  # 500 mm/s on the new clock
    assert state.vx_mm_s == pytest.approx(500.0, rel=0.05)
