"""The plant obeys the rolling-ball law and the project's sign conventions."""

from __future__ import annotations

import math

import pytest

from stewart_gui.core.sim import BALLS, BallPlant, PlantConfig

G = 9810.0


def _plant(ball: str, **kw) -> BallPlant:
    return BallPlant(PlantConfig(ball=BALLS[ball], rolling_resistance=0.0, **kw))


@pytest.mark.parametrize(("ball", "k"), [("steel", 5 / 7), ("rubber", 5 / 7), ("ping-pong", 3 / 5)])
@pytest.mark.parametrize("tilt_deg", [0.5, 2.0])
def test_constant_tilt_travels_half_a_t_squared(ball, k, tilt_deg):
    plant = _plant(ball, plate_size_mm=2000.0)
    plant.place(0.0, 0.0)
    plant.set_tilt(0.0, tilt_deg)
    t = 0.8
    plant.step(t)
    expected = 0.5 * k * G * math.sin(math.radians(tilt_deg)) * t * t
    x, y = plant.position_mm
    assert x == pytest.approx(expected, rel=0.02)
    assert abs(y) < 1e-9


def test_level_plate_ball_at_rest_stays_at_rest():
    plant = BallPlant()
    plant.place(37.0, -12.0)
    plant.step(5.0)
    assert plant.position_mm == pytest.approx((37.0, -12.0), abs=1e-9)


@pytest.mark.parametrize(
    ("roll", "pitch", "sx", "sy"), [(0, 2, 1, 0), (0, -2, -1, 0), (2, 0, 0, -1), (-2, 0, 0, 1)]
)
def test_signs_positive_pitch_to_plus_x_positive_roll_to_minus_y(roll, pitch, sx, sy):
    plant = _plant("steel")
    plant.place(0.0, 0.0)
    plant.set_tilt(roll, pitch)
    plant.step(0.3)
    x, y = plant.position_mm
    assert math.copysign(1, x) == sx or sx == 0
    assert math.copysign(1, y) == sy or sy == 0
    assert abs(x if sx == 0 else y) < 1e-9
    assert abs(x if sx else y) > 10.0


def test_rolling_resistance_holds_ball_on_a_gentle_slope():
    # c_rr = 0.01 beats a 0.3° slope: k·sin(0.3°) = 0.0031 < 0.01.
    plant = BallPlant(PlantConfig(ball=BALLS["steel"], rolling_resistance=0.01))
    plant.place(0.0, 0.0)
    plant.set_tilt(0.0, 0.3)
    plant.step(2.0)
    assert plant.position_mm == pytest.approx((0.0, 0.0), abs=1e-9)


def test_rim_bounces_ball_back_and_no_rim_lets_it_fall_off():
    plant = _plant("steel")
    plant.place(100.0, 0.0, 500.0, 0.0)
    plant.step(0.2)  # reaches the wall at 150 - r after ~0.07 s
    assert plant.velocity_mm_s[0] < 0.0
    assert plant.position_mm[0] < 150.0 - 12.0
    assert plant.on_plate
    loose = _plant("steel", rim=False)
    loose.place(100.0, 0.0, 500.0, 0.0)
    loose.step(0.2)
    assert not loose.on_plate


def test_bounce_keeps_restitution_fraction_of_speed():
    plant = BallPlant(PlantConfig(ball=BALLS["steel"], rolling_resistance=0.0, rim_restitution=0.5))
    plant.place(0.0, 0.0, 400.0, 0.0)
    plant.step(0.5)
    assert plant.velocity_mm_s[0] == pytest.approx(-200.0, rel=0.05)


def test_push_adds_velocity():
    plant = _plant("steel")
    plant.place(0.0, 0.0, 10.0, 0.0)
    plant.push(5.0, -20.0)
    assert plant.velocity_mm_s == pytest.approx((15.0, -20.0))


def test_tiny_steps_against_the_rim_do_not_explode():
    # pymunk pushes contacts apart at penetration/dt: a rounding-sized step must not be physics.
    plant = _plant("ping-pong")
    plant.set_tilt(0.0, 3.0)
    plant.place(125.0, 0.0, 200.0, 0.0)
    for _ in range(20):
        plant.step(0.005)
        plant.step(1e-12)
    assert abs(plant.position_mm[0]) <= 130.0 + 1e-6
    assert abs(plant.velocity_mm_s[0]) < 300.0
    assert plant.on_plate
