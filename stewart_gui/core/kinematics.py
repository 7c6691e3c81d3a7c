"""Inverse and forward kinematics of the rotary six-servo Stewart platform, and its tilt workspace.

For leg i with servo shaft centre b_i, rod end p_i (platform frame), horn length a, rod length s
and horn plane direction β_i, the platform joint in the base frame is
q_i = (x, y, h0 + z) + R·p_i, and the horn angle α_i solves |q_i − A_i(α_i)| = s with
A_i = b_i + a·(cos α cos β, cos α sin β, sin α). With l = q_i − b_i::

    L = |l|² − (s² − a²),  M = 2a·l_z,  N = 2a·(cos β·l_x + sin β·l_y)
    α = asin(L / √(M² + N²)) − atan2(N, M)      (no solution when |L| > √(M² + N²))

(Wokingham U3A, "Maths of the Stewart Platform"; the seed paper's printed form lost its asin and
atan and swapped x for y.)
"""

from __future__ import annotations

import bisect
import math
from dataclasses import dataclass, field

import numpy as np

from stewart_gui.core.geometry import N_LEGS, PlatformGeometry, Pose, rotation_matrices


class ForwardKinematicsError(RuntimeError):
    """Newton iteration for the pose did not converge (or the angles have no pose)."""


@dataclass(frozen=True)
class LegFailure:
    """Why one leg cannot reach: ``reason`` is "out of reach" or "past servo limit"."""

    leg: int
    reason: str
    angle_deg: float | None = None

    def __str__(self) -> str:
        if self.angle_deg is None:
            return f"leg {self.leg}: {self.reason}"
        return f"leg {self.leg}: {self.reason} ({self.angle_deg:.2f}°)"


@dataclass(frozen=True)
class IKResult:
    """Result of inverse kinematics for one pose.

    ``servo_angles_deg`` holds NaN for a leg with no solution. ``horn_tips`` and
    ``platform_points`` (6×3, mm, base frame) are what the GUI draws.
    """

    pose: Pose
    servo_angles_deg: np.ndarray
    reachable: bool
    failures: list[LegFailure] = field(default_factory=list)
    horn_tips: np.ndarray | None = None
    platform_points: np.ndarray | None = None

    def message(self) -> str:
        if self.reachable:
            return "reachable"
        return "unreachable: " + "; ".join(str(f) for f in self.failures)


# Vectorised core -------------------------------------------------------------------------------


def _platform_points(geometry: PlatformGeometry, poses: np.ndarray) -> np.ndarray:
    """q_i for an N×6 array of poses: N×6×3, base frame, mm."""
    rot = rotation_matrices(poses[:, 3:6])
    points = np.einsum("nij,kj->nki", rot, geometry.platform_joints)
    points[:, :, 0] += poses[:, None, 0]
    points[:, :, 1] += poses[:, None, 1]
    points[:, :, 2] += geometry.home_height + poses[:, None, 2]
    return points


def _servo_angles_rad(geometry: PlatformGeometry, q: np.ndarray) -> np.ndarray:
    """Horn angles (radians, NaN where unreachable) for platform points q (N×6×3)."""
    a, s = geometry.horn_length, geometry.rod_length
    beta = np.radians(geometry.servo_beta_deg)
    lvec = q - geometry.base_joints[None, :, :]
    big_l = np.einsum("nki,nki->nk", lvec, lvec) - (s * s - a * a)
    big_m = 2.0 * a * lvec[:, :, 2]
    big_n = 2.0 * a * (np.cos(beta) * lvec[:, :, 0] + np.sin(beta) * lvec[:, :, 1])
    ratio = big_l / np.hypot(big_m, big_n)
    with np.errstate(invalid="ignore"):
        return np.arcsin(ratio) - np.arctan2(big_n, big_m)


def _horn_tips(geometry: PlatformGeometry, alpha_rad: np.ndarray) -> np.ndarray:
    """Horn tip positions A_i (N×6×3) for horn angles in radians (N×6)."""
    beta = np.radians(geometry.servo_beta_deg)
    a = geometry.horn_length
    ca = np.cos(alpha_rad)
    tips = np.empty(alpha_rad.shape + (3,))
    tips[..., 0] = a * ca * np.cos(beta)
    tips[..., 1] = a * ca * np.sin(beta)
    tips[..., 2] = a * np.sin(alpha_rad)
    return tips + geometry.base_joints


def inverse_kinematics_many(geometry: PlatformGeometry, poses: np.ndarray) -> np.ndarray:
    """Servo angles (N×6, degrees; NaN where a leg has no solution) for N×6 poses.

    Poses are rows of (x, y, z, roll, pitch, yaw) in mm and degrees. Servo limits are not
    applied here; see :func:`reachable_many`.
    """
    poses = np.atleast_2d(np.asarray(poses, dtype=float))
    return np.degrees(_servo_angles_rad(geometry, _platform_points(geometry, poses)))


def reachable_many(geometry: PlatformGeometry, angles_deg: np.ndarray) -> np.ndarray:
    """Which rows of servo angles (N×6) are solvable and inside every servo's limits."""
    angles_deg = np.atleast_2d(angles_deg)
    with np.errstate(invalid="ignore"):
        inside = (angles_deg >= geometry.servo_min_deg) & (angles_deg <= geometry.servo_max_deg)
    return np.all(inside, axis=1)


def inverse_kinematics(geometry: PlatformGeometry, pose: Pose) -> IKResult:
    """Servo angles for one pose, with reachability and the legs that fail and why."""
    poses = pose.as_array()[None, :]
    q = _platform_points(geometry, poses)
    alpha = _servo_angles_rad(geometry, q)[0]
    angles = np.degrees(alpha)
    failures = []
    for leg, angle in enumerate(angles):
        if not np.isfinite(angle):
            failures.append(LegFailure(leg, "out of reach"))
        elif angle < geometry.servo_min_deg[leg] or angle > geometry.servo_max_deg[leg]:
            failures.append(LegFailure(leg, "past servo limit", float(angle)))
    tips = _horn_tips(geometry, alpha[None, :])[0]
    return IKResult(pose, angles, not failures, failures, tips, q[0])


# Jacobian -------------------------------------------------------------------------------------


def _rotation_derivatives(angles_rad: np.ndarray) -> np.ndarray:
    """dR/d(roll), dR/d(pitch), dR/d(yaw) for R = Rz·Ry·Rx (3×3×3, per radian)."""
    r, p, y = angles_rad
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    drx = np.array([[0, 0, 0], [0, -sr, -cr], [0, cr, -sr]])
    dry = np.array([[-sp, 0, cp], [0, 0, 0], [-cp, 0, -sp]])
    drz = np.array([[-sy, -cy, 0], [cy, -sy, 0], [0, 0, 0]])
    return np.stack([rz @ ry @ drx, rz @ dry @ rx, drz @ ry @ rx])


def platform_point_jacobian(geometry: PlatformGeometry, pose: Pose) -> np.ndarray:
    """∂q_i/∂(pose) (6×3×6): columns per mm of x, y, z and per degree of roll, pitch, yaw."""
    drot = _rotation_derivatives(np.radians([pose.roll, pose.pitch, pose.yaw]))
    p = geometry.platform_joints
    jac = np.zeros((N_LEGS, 3, 6))
    jac[:, :, 0:3] = np.eye(3)
    for k in range(3):
        jac[:, :, 3 + k] = (p @ drot[k].T) * (np.pi / 180.0)
    return jac


def servo_jacobian(geometry: PlatformGeometry, pose: Pose) -> np.ndarray:
    """∂α/∂(pose) (6×6): degrees of servo angle per mm of x, y, z and per degree of tilt.

    From the leg constraint g_i = |q_i − A_i(α_i)|² − s² = 0 by the implicit function theorem:
    ∂α_i/∂pose = −(∂g_i/∂pose) / (∂g_i/∂α_i). Raises ValueError at an unreachable pose.
    """
    ik = inverse_kinematics(geometry, pose)
    if not np.all(np.isfinite(ik.servo_angles_deg)):
        raise ValueError(f"no Jacobian at an unreachable pose: {ik.message()}")
    alpha = np.radians(ik.servo_angles_deg)
    beta = np.radians(geometry.servo_beta_deg)
    a = geometry.horn_length
    assert ik.platform_points is not None and ik.horn_tips is not None  # set by inverse_kinematics
    diff = ik.platform_points - ik.horn_tips  # q − A
    dtip = np.column_stack(
        [-a * np.sin(alpha) * np.cos(beta), -a * np.sin(alpha) * np.sin(beta), a * np.cos(alpha)]
    )  # ∂A/∂α per radian
    dg_dpose = 2.0 * np.einsum("ki,kij->kj", diff, platform_point_jacobian(geometry, pose))
    dg_dalpha = -2.0 * np.einsum("ki,ki->k", diff, dtip)
    return -dg_dpose / dg_dalpha[:, None] * (180.0 / np.pi)


# Forward kinematics ---------------------------------------------------------------------------


def forward_kinematics(
    geometry: PlatformGeometry,
    servo_angles_deg: np.ndarray,
    guess: Pose | None = None,
    *,
    tol: float = 1e-11,
    max_iter: int = 50,
) -> Pose:
    """The pose whose inverse kinematics gives ``servo_angles_deg``, by Newton iteration.

    Starts from ``guess`` (default: home). Raises :class:`ForwardKinematicsError` when the
    iteration does not converge within ``max_iter`` steps.
    """
    target = np.asarray(servo_angles_deg, dtype=float)
    if target.shape != (N_LEGS,) or not np.all(np.isfinite(target)):
        raise ForwardKinematicsError(f"need six finite servo angles, got {target!r}")
    tips = _horn_tips(geometry, np.radians(target)[None, :])[0]
    s2 = geometry.rod_length**2
    x = (guess or Pose()).as_array()
    for _ in range(max_iter):
        pose = Pose.from_array(x)
        q = _platform_points(geometry, x[None, :])[0]
        diff = q - tips
        residual = np.einsum("ki,ki->k", diff, diff) - s2
        jac = 2.0 * np.einsum("ki,kij->kj", diff, platform_point_jacobian(geometry, pose))
        try:
            step = np.linalg.solve(jac, -residual)
        except np.linalg.LinAlgError:
            raise ForwardKinematicsError("singular Jacobian: the pose is degenerate") from None
        # Keep each step modest so a far guess does not jump to the mirror-image solution.
        scale = max(1.0, np.max(np.abs(step)) / 20.0)
        x = x + step / scale
        if np.max(np.abs(step)) < tol and np.max(np.abs(residual)) < 1e-6:
            return Pose.from_array(x)
    raise ForwardKinematicsError(
        f"forward kinematics did not converge in {max_iter} iterations for angles {target.round(3)}"
    )


# Workspace ------------------------------------------------------------------------------------


@dataclass(frozen=True)
class TiltLimits:
    """Largest tilt (degrees) reachable about each axis alone, both signs, at one height."""

    roll_deg: float
    pitch_deg: float
    z: float = 0.0


def _reachable_tilt(
    geometry: PlatformGeometry, roll_deg: np.ndarray, pitch_deg: np.ndarray, z: float
) -> np.ndarray:
    poses = np.zeros((len(roll_deg), 6))
    poses[:, 2] = z
    poses[:, 3] = roll_deg
    poses[:, 4] = pitch_deg
    return reachable_many(geometry, inverse_kinematics_many(geometry, poses))


def max_tilt_deg(
    geometry: PlatformGeometry,
    direction_deg: float | np.ndarray,
    z: float = 0.0,
    *,
    limit_deg: float = 45.0,
    tol_deg: float = 1e-4,
) -> np.ndarray | float:
    """Largest tilt t with (roll, pitch) = t·(cos d, sin d) reachable from level, per direction d.

    Scans outward from level and bisects the first boundary, so a reachable island beyond an
    unreachable band is never counted. Returns 0 where even the level pose at ``z`` fails.
    """
    directions = np.radians(np.atleast_1d(np.asarray(direction_deg, dtype=float)))
    c, s = np.cos(directions), np.sin(directions)
    steps = np.linspace(0.0, limit_deg, 91)
    ok = np.array([_reachable_tilt(geometry, t * c, t * s, z) for t in steps])  # steps × dirs
    result = np.zeros(len(directions))
    for j in range(len(directions)):
        if not ok[0, j]:
            continue
        bad = np.flatnonzero(~ok[:, j])
        if len(bad) == 0:
            result[j] = limit_deg
            continue
        lo, hi = steps[bad[0] - 1], steps[bad[0]]
        while hi - lo > tol_deg:
            mid = 0.5 * (lo + hi)
            if _reachable_tilt(geometry, np.array([mid * c[j]]), np.array([mid * s[j]]), z)[0]:
                lo = mid
            else:
                hi = mid
        result[j] = lo
    return float(result[0]) if np.ndim(direction_deg) == 0 else result


def tilt_limits(geometry: PlatformGeometry, z: float = 0.0) -> TiltLimits:
    """Largest roll and largest pitch reachable (each alone, the smaller of ± sides) at z."""
    sides = np.asarray(max_tilt_deg(geometry, np.array([0.0, 90.0, 180.0, 270.0]), z))
    roll_pos, pitch_pos, roll_neg, pitch_neg = sides
    return TiltLimits(float(min(roll_pos, roll_neg)), float(min(pitch_pos, pitch_neg)), z)


class TiltWorkspace:
    """Reachable tilt at one height, tabulated by direction, for fast clamping in the loop.

    ``clamp(roll, pitch)`` scales a command back along its own direction to stay inside the
    tabulated boundary (less a small margin), and says whether it did. A command the table
    lets through is checked by inverse kinematics and shrunk further if the boundary bends
    inward between two tabulated directions, so the result is always reachable.
    """

    def __init__(
        self,
        geometry: PlatformGeometry,
        z: float = 0.0,
        *,
        n_directions: int = 72,
        margin_deg: float = 0.05,
    ) -> None:
        self.geometry = geometry
        self.z = z
        self.directions_deg = np.linspace(0.0, 360.0, n_directions, endpoint=False)
        limits = np.asarray(max_tilt_deg(geometry, self.directions_deg, z))
        # Use the smaller of neighbours so interpolation never overshoots the boundary.
        self.max_tilt_deg = np.maximum(np.minimum(limits, np.roll(limits, 1)) - margin_deg, 0.0)
        # Plain-float copies, closed at 360°, for limit_deg (called every control tick).
        self._dirs_list = [*self.directions_deg.tolist(), 360.0]
        self._limits_list = [*self.max_tilt_deg.tolist(), float(self.max_tilt_deg[0])]

    def limit_deg(self, direction_deg: float) -> float:
        """The tabulated largest tilt in one direction (linear between table entries)."""
        dirs, limits = self._dirs_list, self._limits_list
        direction = direction_deg % 360.0
        i = min(max(bisect.bisect_right(dirs, direction), 1), len(dirs) - 1)
        d0, d1 = dirs[i - 1], dirs[i]
        return limits[i - 1] + (limits[i] - limits[i - 1]) * (direction - d0) / (d1 - d0)

    def clamp_fast(self, roll_deg: float, pitch_deg: float) -> tuple[float, float, bool]:
        """Like :meth:`clamp` from the table alone (plain floats, no IK check): for the control
        loop, which checks reachability itself with its own fast IK."""
        magnitude = math.hypot(roll_deg, pitch_deg)
        if magnitude == 0.0:
            return 0.0, 0.0, False
        limit = self.limit_deg(math.degrees(math.atan2(pitch_deg, roll_deg)))
        if magnitude <= limit:
            return roll_deg, pitch_deg, False
        k = limit / magnitude
        return roll_deg * k, pitch_deg * k, True

    def clamp(self, roll_deg: float, pitch_deg: float) -> tuple[float, float, bool]:
        magnitude = float(np.hypot(roll_deg, pitch_deg))
        if magnitude == 0.0:
            return 0.0, 0.0, False
        limit = self.limit_deg(float(np.degrees(np.arctan2(pitch_deg, roll_deg))))
        k = min(1.0, limit / magnitude)
        if self._reachable(roll_deg * k, pitch_deg * k):
            return roll_deg * k, pitch_deg * k, k < 1.0
        lo, hi = 0.0, k
        while (hi - lo) * magnitude > 1e-3:
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if self._reachable(roll_deg * mid, pitch_deg * mid) else (lo, mid)
        return roll_deg * lo, pitch_deg * lo, True

    def _reachable(self, roll_deg: float, pitch_deg: float) -> bool:
        return bool(
            _reachable_tilt(self.geometry, np.array([roll_deg]), np.array([pitch_deg]), self.z)[0]
        )
