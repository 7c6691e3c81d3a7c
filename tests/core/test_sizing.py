"""Servo torque from the Jacobian, checked by virtual work and simple statics."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core.geometry import PlatformGeometry, Pose, rotation_matrix
from stewart_gui.core.kinematics import forward_kinematics, inverse_kinematics
from stewart_gui.core.sizing import (
    G_M_S2,
    LinkMasses,
    Payload,
    load_servo_specs,
    servo_torques_nm,
    size_servos,
)

DEG = np.pi / 180


@pytest.fixture(scope="module")
def geometry():
    return PlatformGeometry.default()


def potential_energy_j(geometry, angles_deg, payload, links, guess):
    """U of payload, rods and horns as a function of the servo angles (via forward kinematics)."""
    pose = forward_kinematics(geometry, angles_deg, guess)
    rot = rotation_matrix(pose.roll, pose.pitch, pose.yaw)
    origin_z = geometry.home_height + pose.z
    z_com = origin_z + (rot @ np.array(payload.com_mm))[2]
    z_joints = origin_z + (geometry.platform_joints @ rot.T)[:, 2]
    z_tips = geometry.horn_length * np.sin(np.radians(angles_deg))
    u = payload.mass_kg * z_com + links.rod_kg / 2 * (z_joints.sum() + z_tips.sum())
    u += links.horn_kg * (z_tips / 2).sum()
    return G_M_S2 * u / 1000.0


@pytest.mark.parametrize("pose", [Pose(), Pose(roll=4, pitch=-6, x=3), Pose(5, -4, 6, -8, 3, 5)])
def test_static_torque_matches_virtual_work(geometry, pose):
    payload = Payload(0.45, (12.0, -7.0, 25.0))
    links = LinkMasses(0.006, 0.012)
    tau = servo_torques_nm(geometry, pose, payload, links)
    angles = inverse_kinematics(geometry, pose).servo_angles_deg
    eps_deg = 1e-4
    for j in range(6):
        step = np.zeros(6)
        step[j] = eps_deg
        du = potential_energy_j(geometry, angles + step, payload, links, pose) - potential_energy_j(
            geometry, angles - step, payload, links, pose
        )
        assert tau[j] == pytest.approx(du / (2 * eps_deg * DEG), rel=1e-6)


def test_level_centred_load_is_shared_equally_and_balances_weight(geometry):
    tau = servo_torques_nm(geometry, Pose(), Payload(0.6))
    assert np.allclose(tau, tau[0]) and tau[0] > 0
    # Raising the plate by δz with level horns: each horn turns δα = J_z δz; power balance
    # Σ τ·δα = m·g·δz gives the same torque by hand.
    from stewart_gui.core.kinematics import servo_jacobian

    dalpha_dz = servo_jacobian(geometry, Pose())[:, 2] * DEG
    assert np.sum(tau * dalpha_dz) == pytest.approx(0.6 * G_M_S2 / 1000.0, rel=1e-9)


def test_acceleration_adds_torque(geometry):
    plate = Payload.plate(0.5, 300)
    hold = servo_torques_nm(geometry, Pose(), plate)
    push = servo_torques_nm(geometry, Pose(), plate, angular_accel_deg_s2=(2000, 0, 0))
    assert np.max(np.abs(push)) > np.max(np.abs(hold))
    # Pure angular acceleration about a centred COM adds a moment I·ω̇ only: the extra torque
    # does the same work as that moment through δroll.
    from stewart_gui.core.kinematics import servo_jacobian

    extra = push - hold
    droll = servo_jacobian(geometry, Pose())[:, 3]  # deg of servo per deg of roll
    moment = plate.inertia()[0, 0] * 2000 * DEG
    # COM sits 1.5 mm above the platform origin, so m·a_com adds a little; allow for it.
    assert np.sum(extra * droll) == pytest.approx(moment, rel=0.05)


def test_report_against_rated_servo(geometry):
    specs = load_servo_specs()
    assert specs["mg996r"].torque_nm == pytest.approx(11.0 * 0.0980665)
    report = size_servos(geometry, Payload(0.5), servo=specs["sg90"])
    assert report.poses_checked > 50
    assert np.all(report.dynamic_nm >= report.static_nm)
    assert report.margin == pytest.approx(specs["sg90"].torque_nm / report.worst_nm)
    assert [s["servo"] for s in report.to_dict()["servos"]] == [1, 2, 3, 4, 5, 6]
