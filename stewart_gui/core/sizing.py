"""Servo torque needed to hold and to accelerate a payload, from the platform Jacobian.

By virtual work, the six servo torques τ (N·m, positive lifting the horn tip) that hold the
platform satisfy τ·δα = δU for any small motion, so τ = J⁻ᵀ·Q with J = ∂α/∂pose and Q the
generalised force the payload asks of the pose coordinates: its weight (∇U) plus, when it
accelerates, the d'Alembert force m·a_com and moment I·ω̇. Each servo also carries its own horn
(a uniform bar) and half of its rod at the horn tip; the other half of each rod rides on the
platform joint. This replaces the seed's Lagrange–Euler model of horn and link with the same
physics written through the Jacobian, so it covers any pose rather than a single leg.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from stewart_gui.core import toml_compat as tomllib
from stewart_gui.core.geometry import N_LEGS, PlatformGeometry, Pose, rotation_matrix
from stewart_gui.core.kinematics import (
    _rotation_derivatives,
    inverse_kinematics,
    servo_jacobian,
    tilt_limits,
)

G_M_S2 = 9.80665
KGCM_TO_NM = G_M_S2 / 100.0
DEG = np.pi / 180.0


@dataclass(frozen=True)
class Payload:
    """What the platform carries: mass (kg), centre of mass (mm, platform frame), inertia.

    ``inertia_kgm2`` is the 3×3 inertia about the centre of mass in the platform frame
    (kg·m²); None means a point mass.
    """

    mass_kg: float
    com_mm: tuple[float, float, float] = (0.0, 0.0, 0.0)
    inertia_kgm2: tuple[tuple[float, float, float], ...] | None = None

    def inertia(self) -> np.ndarray:
        return np.zeros((3, 3)) if self.inertia_kgm2 is None else np.asarray(self.inertia_kgm2)

    @classmethod
    def plate(cls, mass_kg: float, side_mm: float, thickness_mm: float = 3.0) -> Payload:
        """A square plate of uniform density centred on the platform (plus nothing else)."""
        side, t = side_mm / 1000.0, thickness_mm / 1000.0
        ixx = mass_kg * (side**2 + t**2) / 12.0
        izz = mass_kg * (2 * side**2) / 12.0
        return cls(
            mass_kg,
            (0.0, 0.0, thickness_mm / 2),
            ((ixx, 0.0, 0.0), (0.0, ixx, 0.0), (0.0, 0.0, izz)),
        )


@dataclass(frozen=True)
class LinkMasses:
    """Mass (kg) of one servo horn and of one connecting rod (with its ball joints)."""

    horn_kg: float = 0.006
    rod_kg: float = 0.012


def _weight_gradient(
    geometry: PlatformGeometry, pose: Pose, payload: Payload, links: LinkMasses
) -> np.ndarray:
    """∇U over the pose (J per mm of x, y, z and J per degree of roll, pitch, yaw)."""
    drot = _rotation_derivatives(np.radians([pose.roll, pose.pitch, pose.yaw]))
    com = np.asarray(payload.com_mm, dtype=float)
    grad = np.zeros(6)
    grad[2] = G_M_S2 * (payload.mass_kg + N_LEGS * links.rod_kg / 2) / 1000.0
    for k in range(3):
        dz_com = drot[k][2] @ com  # mm per radian
        dz_joints = geometry.platform_joints @ drot[k][2]
        grad[3 + k] = (
            G_M_S2 * (payload.mass_kg * dz_com + links.rod_kg / 2 * dz_joints.sum()) / 1000.0 * DEG
        )
    return grad


def _euler_rate_matrix(pose: Pose) -> np.ndarray:
    """ω = E·(roll, pitch, yaw rates) for R = Rz·Ry·Rx (rad/s per rad/s)."""
    rz = rotation_matrix(0.0, 0.0, pose.yaw)
    rzy = rotation_matrix(0.0, pose.pitch, pose.yaw)
    return np.column_stack([rzy[:, 0], rz[:, 1], np.array([0.0, 0.0, 1.0])])


def servo_torques_nm(
    geometry: PlatformGeometry,
    pose: Pose,
    payload: Payload,
    links: LinkMasses | None = None,
    *,
    linear_accel_mm_s2: tuple[float, float, float] = (0.0, 0.0, 0.0),
    angular_accel_deg_s2: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> np.ndarray:
    """Torque (N·m) each servo must give to hold ``pose`` and, optionally, accelerate it.

    Accelerations are of the pose coordinates (x, y, z in mm/s², roll, pitch, yaw in deg/s²).
    Gyroscopic and velocity terms are neglected: this is a sizing estimate at rest or start.
    Raises ValueError at an unreachable pose.
    """
    links = links or LinkMasses(0.0, 0.0)
    jac_rad = servo_jacobian(geometry, pose) * DEG  # rad of servo per mm / per degree
    q_force = _weight_gradient(geometry, pose, payload, links)

    lin = np.asarray(linear_accel_mm_s2, dtype=float) / 1000.0
    euler_acc = np.asarray(angular_accel_deg_s2, dtype=float) * DEG
    if np.any(lin) or np.any(euler_acc):
        rot = rotation_matrix(pose.roll, pose.pitch, pose.yaw)
        e_mat = _euler_rate_matrix(pose)
        omega_dot = e_mat @ euler_acc
        r_com = rot @ np.asarray(payload.com_mm, dtype=float) / 1000.0
        a_com = lin + np.cross(omega_dot, r_com)
        moment = rot @ payload.inertia() @ rot.T @ omega_dot
        drot = _rotation_derivatives(np.radians([pose.roll, pose.pitch, pose.yaw]))
        dcom = np.zeros((3, 6))
        dcom[:, 0:3] = np.eye(3) / 1000.0  # m per mm
        for k in range(3):
            dcom[:, 3 + k] = drot[k] @ np.asarray(payload.com_mm, float) / 1000.0 * DEG
        q_force = q_force + payload.mass_kg * dcom.T @ a_com
        q_force[3:6] += (e_mat.T @ moment) * DEG
        # Rod halves on the platform joints accelerate with it (as point masses).
        if links.rod_kg:
            for p in geometry.platform_joints:
                djoint = np.zeros((3, 6))
                djoint[:, 0:3] = np.eye(3) / 1000.0
                for k in range(3):
                    djoint[:, 3 + k] = drot[k] @ p / 1000.0 * DEG
                a_joint = lin + np.cross(omega_dot, rot @ p / 1000.0)
                q_force = q_force + links.rod_kg / 2 * djoint.T @ a_joint

    tau = np.linalg.solve(jac_rad.T, q_force)

    # Each servo's own horn and the rod half at its tip, acting on the shaft directly.
    alpha = np.radians(inverse_kinematics(geometry, pose).servo_angles_deg)
    a_m = geometry.horn_length / 1000.0
    tip_mass = links.horn_kg / 2 + links.rod_kg / 2  # horn as a bar: weight acts at a/2
    tau = tau + G_M_S2 * a_m * np.cos(alpha) * tip_mass
    pose_acc = np.concatenate(
        [np.asarray(linear_accel_mm_s2, float), np.asarray(angular_accel_deg_s2, float)]
    )
    alpha_acc = jac_rad @ pose_acc  # rad/s² (velocity-squared terms neglected)
    horn_inertia = (links.horn_kg / 3 + links.rod_kg / 2) * a_m**2
    return tau + horn_inertia * alpha_acc


# Servo table and the worst-case report ---------------------------------------------------------


@dataclass(frozen=True)
class ServoSpec:
    name: str
    torque_kgcm: float
    voltage_v: float
    speed_s_per_60deg: float
    maker: str = ""
    source: str = ""

    @property
    def torque_nm(self) -> float:
        return self.torque_kgcm * KGCM_TO_NM


def load_servo_specs() -> dict[str, ServoSpec]:
    """The shipped table of common servos (``resources/servos.toml``), by lower-case name."""
    from stewart_gui.data_files import resource_path

    data = tomllib.loads(resource_path("servos.toml").read_text(encoding="utf-8"))
    specs = {}
    for row in data.get("servo", []):
        spec = ServoSpec(
            name=row["name"],
            torque_kgcm=float(row["torque_kgcm"]),
            voltage_v=float(row["voltage_v"]),
            speed_s_per_60deg=float(row["speed_s_per_60deg"]),
            maker=row.get("maker", ""),
            source=row.get("source", ""),
        )
        specs[spec.name.lower()] = spec
    return specs


@dataclass
class SizingReport:
    """Worst-case torque per servo over a set of poses."""

    static_nm: np.ndarray  # worst |τ| holding, per servo
    dynamic_nm: np.ndarray  # worst |τ| holding and accelerating, per servo
    static_pose: list[Pose]
    dynamic_pose: list[Pose]
    poses_checked: int
    angular_accel_deg_s2: float
    servo: ServoSpec | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def worst_nm(self) -> float:
        return float(np.max(self.dynamic_nm))

    @property
    def margin(self) -> float | None:
        """Rated torque over the worst need (≥ 2 is comfortable for hobby servos)."""
        return None if self.servo is None else self.servo.torque_nm / self.worst_nm

    def to_dict(self) -> dict:
        return {
            "poses_checked": self.poses_checked,
            "angular_accel_deg_s2": self.angular_accel_deg_s2,
            "servos": [
                {
                    "servo": i + 1,  # numbered 1..6, as the GUI's s1..s6
                    "static_nm": float(self.static_nm[i]),
                    "static_pose": vars(self.static_pose[i]),
                    "dynamic_nm": float(self.dynamic_nm[i]),
                    "dynamic_pose": vars(self.dynamic_pose[i]),
                }
                for i in range(N_LEGS)
            ],
            "worst_nm": self.worst_nm,
            "rated": None
            if self.servo is None
            else {
                "name": self.servo.name,
                "torque_nm": self.servo.torque_nm,
                "torque_kgcm": self.servo.torque_kgcm,
                "voltage_v": self.servo.voltage_v,
                "source": self.servo.source,
            },
            "margin": self.margin,
            "notes": self.notes,
        }


def tilt_grid(geometry: PlatformGeometry, steps: int = 13, z: float = 0.0) -> list[Pose]:
    """Reachable poses on a roll × pitch grid spanning the tilt workspace at height z."""
    limits = tilt_limits(geometry, z)
    poses = []
    for roll in np.linspace(-limits.roll_deg, limits.roll_deg, steps):
        for pitch in np.linspace(-limits.pitch_deg, limits.pitch_deg, steps):
            pose = Pose(z=z, roll=float(roll), pitch=float(pitch))
            if inverse_kinematics(geometry, pose).reachable:
                poses.append(pose)
    return poses


def size_servos(
    geometry: PlatformGeometry,
    payload: Payload,
    links: LinkMasses | None = None,
    poses: list[Pose] | None = None,
    *,
    angular_accel_deg_s2: float = 1000.0,
    servo: ServoSpec | None = None,
) -> SizingReport:
    """Worst-case torque per servo over ``poses`` (default: the whole tilt workspace).

    The dynamic case adds an angular acceleration of ``angular_accel_deg_s2`` about the roll
    and the pitch axis, each sign, at every pose.
    """
    links = links or LinkMasses()
    poses = poses if poses is not None else tilt_grid(geometry)
    if not poses:
        raise ValueError("no reachable pose to size the servos for")
    static = np.zeros(N_LEGS)
    dynamic = np.zeros(N_LEGS)
    static_pose = [poses[0]] * N_LEGS
    dynamic_pose = [poses[0]] * N_LEGS
    accels = [
        (angular_accel_deg_s2 * sr, angular_accel_deg_s2 * sp, 0.0)
        for sr, sp in ((1, 0), (-1, 0), (0, 1), (0, -1))
    ]
    for pose in poses:
        hold = np.abs(servo_torques_nm(geometry, pose, payload, links))
        better = hold > static
        static = np.where(better, hold, static)
        static_pose = [pose if b else old for b, old in zip(better, static_pose)]
        for acc in accels:
            need = np.abs(
                servo_torques_nm(geometry, pose, payload, links, angular_accel_deg_s2=acc)
            )
            better = need > dynamic
            dynamic = np.where(better, need, dynamic)
            dynamic_pose = [pose if b else old for b, old in zip(better, dynamic_pose)]
    return SizingReport(
        static, dynamic, static_pose, dynamic_pose, len(poses), angular_accel_deg_s2, servo
    )
