"""Inverse and forward kinematics, checked against the leg constraint and each other."""

from __future__ import annotations

import numpy as np
import pytest

from stewart_gui.core.geometry import PlatformGeometry, Pose
from stewart_gui.core.kinematics import (
    ForwardKinematicsError,
    TiltWorkspace,
    forward_kinematics,
    inverse_kinematics,
    inverse_kinematics_many,
    max_tilt_deg,
    servo_jacobian,
    tilt_limits,
)


@pytest.fixture(scope="module")
def geometry():
    return PlatformGeometry.default()


def random_reachable_poses(geometry, n, seed=1):
    rng = np.random.default_rng(seed)
    poses = []
    while len(poses) < n:
        values = rng.uniform([-15, -15, -10, -10, -10, -10], [15, 15, 10, 10, 10, 10])
        pose = Pose.from_array(values)
        if inverse_kinematics(geometry, pose).reachable:
            poses.append(pose)
    return poses


def test_forward_inverts_inverse_on_random_poses(geometry):
    for pose in random_reachable_poses(geometry, 200):
        angles = inverse_kinematics(geometry, pose).servo_angles_deg
        back = forward_kinematics(geometry, angles)
        np.testing.assert_allclose(back.as_array()[:3], pose.as_array()[:3], atol=1e-6)
        np.testing.assert_allclose(back.as_array()[3:], pose.as_array()[3:], atol=1e-6)


def test_every_horn_tip_is_one_rod_length_from_its_joint(geometry):
    for pose in random_reachable_poses(geometry, 200, seed=2):
        result = inverse_kinematics(geometry, pose)
        lengths = np.linalg.norm(result.platform_points - result.horn_tips, axis=1)
        assert np.max(np.abs(lengths - geometry.rod_length)) < 1e-9


def test_horn_tips_lie_on_a_circle_in_the_horn_plane(geometry):
    pose = Pose(5, -3, 4, 6, -2, 3)
    result = inverse_kinematics(geometry, pose)
    arm = result.horn_tips - geometry.base_joints
    assert np.allclose(np.linalg.norm(arm, axis=1), geometry.horn_length)
    beta = np.radians(geometry.servo_beta_deg)
    normal = np.column_stack([-np.sin(beta), np.cos(beta), np.zeros(6)])
    assert np.allclose(np.einsum("ij,ij->i", arm, normal), 0.0, atol=1e-12)


def test_home_pose_gives_level_horns(geometry):
    result = inverse_kinematics(geometry, Pose())
    assert result.reachable
    np.testing.assert_allclose(result.servo_angles_deg, 0.0, atol=1e-9)
    # Level horn tips are at z = 0, so the rod rises by exactly the home height.
    assert np.allclose(result.horn_tips[:, 2], 0.0, atol=1e-9)
    assert np.allclose(result.platform_points[:, 2], geometry.home_height)


def test_home_height_matches_the_published_level_horn_formula(geometry):
    # √(s² − (p_x − b_x − a cos β)² − (p_y − b_y − a sin β)²) for leg 0, computed by hand.
    b = 65.43 * np.array([np.cos(np.radians(314.9)), np.sin(np.radians(314.9))])
    p = 76.35 * np.array([np.cos(np.radians(322.9)), np.sin(np.radians(322.9))])
    tip = b + 36.0 * np.array([np.cos(np.radians(240.0)), np.sin(np.radians(240.0))])
    expected = np.sqrt(125.0**2 - np.sum((p - tip) ** 2))
    assert geometry.home_height == pytest.approx(expected, abs=1e-9)


def test_symmetric_poses_give_symmetric_angles(geometry):
    # The shipped platform has 120° rotational symmetry: a pure heave moves all six alike,
    # and pure yaw moves the two servos of each pair as mirror images: one servo at +yaw does
    # what its partner does at −yaw.
    heave = inverse_kinematics(geometry, Pose(z=8)).servo_angles_deg
    assert np.allclose(heave, heave[0]) and heave[0] > 0
    yaw = inverse_kinematics(geometry, Pose(yaw=5)).servo_angles_deg
    yaw_back = inverse_kinematics(geometry, Pose(yaw=-5)).servo_angles_deg
    assert np.allclose(yaw[0::2], yaw[0]) and np.allclose(yaw[1::2], yaw_back[0::2])
    assert yaw[0] * yaw[1] < 0
    # Mirror symmetry about the y axis (x -> -x swaps legs 2<->3, 1<->4, 0<->5): a roll is its
    # own mirror image, a pitch mirrors into the opposite pitch.
    mirror = [5, 4, 3, 2, 1, 0]
    roll = inverse_kinematics(geometry, Pose(roll=5)).servo_angles_deg
    assert np.allclose(roll[mirror], roll)
    pitch_pos = inverse_kinematics(geometry, Pose(pitch=6)).servo_angles_deg
    pitch_neg = inverse_kinematics(geometry, Pose(pitch=-6)).servo_angles_deg
    assert np.allclose(pitch_pos[mirror], pitch_neg)
    assert not np.allclose(pitch_pos, pitch_neg)


def test_positive_pitch_lowers_plus_x_edge_and_positive_roll_raises_plus_y(geometry):
    pitched = inverse_kinematics(geometry, Pose(pitch=5))
    xs, zs = pitched.platform_points[:, 0], pitched.platform_points[:, 2]
    assert zs[np.argmax(xs)] < geometry.home_height < zs[np.argmin(xs)]
    rolled = inverse_kinematics(geometry, Pose(roll=5))
    ys, zs = rolled.platform_points[:, 1], rolled.platform_points[:, 2]
    assert zs[np.argmax(ys)] > geometry.home_height > zs[np.argmin(ys)]


def test_pose_beyond_reach_names_the_legs(geometry):
    result = inverse_kinematics(geometry, Pose(z=60))
    assert not result.reachable
    assert {f.reason for f in result.failures} == {"out of reach"}
    assert sorted(f.leg for f in result.failures) == list(range(6))
    assert "leg 0" in result.message()


def test_servo_limit_makes_a_solvable_pose_unreachable(geometry):
    tight = geometry.with_changes(servo_min_deg_values=(-5.0,) * 6, servo_max_deg_values=(5.0,) * 6)
    pose = Pose(roll=8)
    assert inverse_kinematics(geometry, pose).reachable
    result = inverse_kinematics(tight, pose)
    assert not result.reachable
    assert all(f.reason == "past servo limit" for f in result.failures)
    for f in result.failures:
        assert abs(f.angle_deg) > 5.0


def test_vectorised_matches_scalar(geometry):
    poses = random_reachable_poses(geometry, 50, seed=3)
    many = inverse_kinematics_many(geometry, np.array([p.as_array() for p in poses]))
    for row, pose in zip(many, poses):
        np.testing.assert_allclose(
            row, inverse_kinematics(geometry, pose).servo_angles_deg, atol=1e-12
        )


def test_servo_jacobian_matches_finite_differences(geometry):
    pose = Pose(3, -2, 1, 4, -5, 2)
    jac = servo_jacobian(geometry, pose)
    eps = 1e-6
    for k in range(6):
        dp = np.zeros(6)
        dp[k] = eps
        hi = inverse_kinematics(geometry, Pose.from_array(pose.as_array() + dp)).servo_angles_deg
        lo = inverse_kinematics(geometry, Pose.from_array(pose.as_array() - dp)).servo_angles_deg
        np.testing.assert_allclose(jac[:, k], (hi - lo) / (2 * eps), rtol=1e-6, atol=1e-8)


def test_forward_kinematics_reports_impossible_angles(geometry):
    with pytest.raises(ForwardKinematicsError):
        forward_kinematics(geometry, np.array([80.0, -80.0, 80.0, -80.0, 80.0, -80.0]), max_iter=8)
    with pytest.raises(ForwardKinematicsError):
        forward_kinematics(geometry, np.array([np.nan] * 6))


def test_tilt_limits_sit_on_the_boundary(geometry):
    limits = tilt_limits(geometry)
    assert 10 < limits.roll_deg < 40 and 10 < limits.pitch_deg < 40
    for roll, pitch in ((limits.roll_deg, 0), (0, limits.pitch_deg)):
        inside = inverse_kinematics(geometry, Pose(roll=roll * 0.999, pitch=pitch * 0.999))
        assert inside.reachable
    # Just past the smaller side in some direction is unreachable.
    d = max_tilt_deg(geometry, 180.0)
    assert not inverse_kinematics(geometry, Pose(roll=-(d + 0.01))).reachable


def test_tilt_workspace_clamps_into_reach(geometry):
    workspace = TiltWorkspace(geometry)
    rng = np.random.default_rng(4)
    for roll, pitch in rng.uniform(-60, 60, size=(200, 2)):
        r, p, clamped = workspace.clamp(roll, pitch)
        assert inverse_kinematics(geometry, Pose(roll=r, pitch=p)).reachable
        if clamped:  # kept its direction
            assert np.degrees(np.arctan2(p, r)) == pytest.approx(
                np.degrees(np.arctan2(pitch, roll))
            )
    assert workspace.clamp(2.0, -3.0) == (2.0, -3.0, False)


def test_fast_clamp_keeps_direction_and_stays_within_the_table(geometry):
    workspace = TiltWorkspace(geometry)
    rng = np.random.default_rng(5)
    for roll, pitch in rng.uniform(-60, 60, size=(300, 2)):
        r, p, clamped = workspace.clamp_fast(roll, pitch)
        direction = np.degrees(np.arctan2(pitch, roll))
        assert np.hypot(r, p) <= workspace.limit_deg(direction) + 1e-9
        if clamped:
            assert np.degrees(np.arctan2(p, r)) == pytest.approx(direction)
        else:
            assert (r, p) == (roll, pitch)
