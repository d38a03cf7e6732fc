"""Frames, units and quaternion conventions of trotlab — the single place they are stated.

Quaternions
    Hamilton product, scalar first ``(w, x, y, z)`` as in MuJoCo, dm_control, VQF and Fusion.
    ``q_ab`` rotates a vector from frame ``b`` into frame ``a``: ``v_a = q_ab ⊗ v_b ⊗ q_ab*``.
    So ``q_wb`` (body→world) is what MuJoCo stores in ``qpos[3:7]`` of a free joint.
    Functions here are batch-friendly: every quaternion argument may have shape ``(..., 4)``.

Frames
    world ``w``: x forward along the track, y left, z up; gravity is ``(0, 0, -9.80665)`` m/s².
    Estimators that only know gravity use the same z-up convention (like VQF's ENU frame);
    their heading is arbitrary.
    body ``b``: the Cheetah-cub trunk, x forward, y left, z up (MuJoCo Menagerie quadrupeds).
    sensor ``s``: the RM-G146 axes. On the robot of the 2012 report the IMU's **Y axis points
    forward and Z up**, so X points to the right. ``Q_BS_NOMINAL`` is that mounting.
    mocap ``m``: the OptiTrack rigid-body frame, unknown fixed rotation from the sensor frame.

Units
    SI everywhere inside the code: m, s, rad, rad/s, m/s², tesla, °C (temperature only).
    Degrees appear only at I/O edges (CLI, reports) and in names that say so (``_deg``).
    Names carry frame and unit: ``gyro_rad_s``, ``accel_mps2``, ``q_wb``, ``dt_s``.

Accelerometer
    An accelerometer measures *specific force* ``f_s = R_sw (a_w - g_w)``: lying still with
    its z axis up it reads ``+9.81`` m/s² on z (pinned by a test on the resting model).

Conversions to other libraries' conventions live here and only here: SciPy's
``Rotation`` (scalar-last by default), Euler angles (ZYX "aerospace" and the XYZ order that
MoCap software exports).
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.spatial.transform import Rotation

__all__ = [
    "GRAVITY_MPS2",
    "GRAVITY_W",
    "Q_BS_NOMINAL",
    "Q_IDENTITY",
    "euler_to_quat",
    "from_scipy",
    "inclination_error_rad",
    "heading_error_rad",
    "quat_angle_rad",
    "quat_conj",
    "quat_from_axis_angle",
    "quat_from_rotvec",
    "quat_integrate",
    "quat_mul",
    "quat_normalize",
    "quat_rotate",
    "quat_slerp",
    "quat_rotate_inverse",
    "quat_to_euler",
    "quat_to_rpy",
    "quat_to_mat",
    "mat_to_quat",
    "quat_to_rotvec",
    "roll_pitch_from_accel",
    "specific_force_from_quat",
    "to_scipy",
    "to_imufusion_units",
    "from_vqf_quat",
    "from_imufusion_quat",
]

GRAVITY_MPS2 = 9.80665  # Standard gravity (m/s²).
GRAVITY_W = np.array([0.0, 0.0, -GRAVITY_MPS2])  # Gravity in the world frame (m/s²).
Q_IDENTITY = np.array([1.0, 0.0, 0.0, 0.0])

# Sensor → body rotation of the RM-G146 as mounted on the 2012 robot: sensor Y = body x
# (forward), sensor Z = body z (up), sensor X = -body y (right). A -90° yaw.
Q_BS_NOMINAL = np.array([np.sqrt(0.5), 0.0, 0.0, -np.sqrt(0.5)])


def _as_quat(q: ArrayLike) -> NDArray[np.float64]:
    q = np.asarray(q, dtype=np.float64)
    if q.shape[-1] != 4:
        raise ValueError(f"quaternion array must have last dimension 4, got shape {q.shape}")
    return q


def quat_mul(p: ArrayLike, q: ArrayLike) -> NDArray[np.float64]:
    """Hamilton product ``p ⊗ q`` of scalar-first quaternions, shapes ``(..., 4)``."""
    p = _as_quat(p)
    q = _as_quat(q)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def quat_conj(q: ArrayLike) -> NDArray[np.float64]:
    """Conjugate (inverse of a unit quaternion), scalar first."""
    q = _as_quat(q)
    return q * np.array([1.0, -1.0, -1.0, -1.0])


def quat_normalize(q: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion with a non-negative scalar part (canonical sign)."""
    q = _as_quat(q)
    n = np.linalg.norm(q, axis=-1, keepdims=True)
    if np.any(n == 0.0):
        raise ValueError("cannot normalise a zero quaternion")
    q = q / n
    return np.where(q[..., :1] < 0.0, -q, q)


def quat_rotate(q_ab: ArrayLike, v_b: ArrayLike) -> NDArray[np.float64]:
    """Rotate ``v_b`` (``(..., 3)``) into frame a: ``v_a = q_ab ⊗ v_b ⊗ q_ab*``."""
    q = _as_quat(q_ab)
    v = np.asarray(v_b, dtype=np.float64)
    w = q[..., :1]
    u = q[..., 1:]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def quat_rotate_inverse(q_ab: ArrayLike, v_a: ArrayLike) -> NDArray[np.float64]:
    """Rotate ``v_a`` into frame b: ``v_b = q_ab* ⊗ v_a ⊗ q_ab``."""
    return quat_rotate(quat_conj(q_ab), v_a)


def quat_to_mat(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix ``R_ab`` (``(..., 3, 3)``) of ``q_ab``; ``v_a = R_ab @ v_b``."""
    q = _as_quat(q)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)], -1),
            np.stack([2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)], -1),
            np.stack([2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)], -1),
        ],
        axis=-2,
    )


def to_scipy(q: ArrayLike) -> Rotation:
    """SciPy ``Rotation`` of scalar-first quaternion(s) ``q_ab`` (the only SciPy entry point)."""
    return Rotation.from_quat(_as_quat(q), scalar_first=True)


def from_scipy(rot: Rotation) -> NDArray[np.float64]:
    """Scalar-first quaternion(s) of a SciPy ``Rotation``, canonical sign (w ≥ 0)."""
    return quat_normalize(rot.as_quat(scalar_first=True))


def mat_to_quat(mat: ArrayLike) -> NDArray[np.float64]:
    """Quaternion ``q_ab`` of rotation matrix ``R_ab`` (``(..., 3, 3)``), w ≥ 0."""
    return from_scipy(Rotation.from_matrix(np.asarray(mat, dtype=np.float64)))


def quat_from_rotvec(rotvec_rad: ArrayLike) -> NDArray[np.float64]:
    """Quaternion of a rotation vector (axis × angle, rad), shape ``(..., 3)`` → ``(..., 4)``.

    Unlike :func:`from_scipy` the sign is not canonicalised, so angles above π keep their
    continuity (``|rotvec| = 2π`` gives ``-1``), which integration needs.
    """
    r = np.asarray(rotvec_rad, dtype=np.float64)
    angle = np.linalg.norm(r, axis=-1, keepdims=True)
    half = 0.5 * angle
    # sin(half)/angle with a series expansion near zero.
    small = angle < 1e-8
    safe = np.where(small, 1.0, angle)
    k = np.where(small, 0.5 - angle**2 / 48.0, np.sin(half) / safe)
    return np.concatenate([np.cos(half), k * r], axis=-1)


def quat_from_axis_angle(axis: ArrayLike, angle_rad: ArrayLike) -> NDArray[np.float64]:
    """Quaternion for a rotation of ``angle_rad`` about unit ``axis``."""
    axis = np.asarray(axis, dtype=np.float64)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    return quat_from_rotvec(axis * np.asarray(angle_rad, dtype=np.float64)[..., None])


def quat_slerp(q0: ArrayLike, q1: ArrayLike, u: ArrayLike) -> NDArray[np.float64]:
    """Spherical linear interpolation ``q0 ⊗ (q0* ⊗ q1)^u`` along the shorter arc.

    Written as ``sin((1 − u)θ)/sin θ · q0 + sin(uθ)/sin θ · q1`` with ``cos θ = |q0 · q1|``
    (``q1`` sign-flipped onto ``q0``'s hemisphere); for ``sin θ < 1e-6`` the linear weights,
    then renormalised, are exact to ~1e-13.

    Args:
        q0, q1: unit quaternions, ``(..., 4)`` scalar first.
        u: interpolation fraction(s) in [0, 1], broadcastable to ``(..., 1)``.

    Returns:
        ``(..., 4)`` unit quaternions (``q0`` at u = 0, ±``q1`` at u = 1).
    """
    q0 = _as_quat(q0)
    q1 = _as_quat(q1)
    u = np.asarray(u, dtype=np.float64)
    dot = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(dot < 0.0, -q1, q1)
    theta = np.arccos(np.clip(np.abs(dot), 0.0, 1.0))
    sin_t = np.sin(theta)
    small = sin_t < 1e-6
    safe = np.where(small, 1.0, sin_t)
    w0 = np.where(small, 1.0 - u, np.sin((1.0 - u) * theta) / safe)
    w1 = np.where(small, u, np.sin(u * theta) / safe)
    q = w0 * q0 + w1 * q1
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def quat_to_rotvec(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector (rad) of a quaternion, angle in [0, π]."""
    return to_scipy(q).as_rotvec()


def quat_angle_rad(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation angle of ``q`` in [0, π] (rad), insensitive to the sign of q."""
    q = _as_quat(q)
    w = np.abs(q[..., 0]) / np.linalg.norm(q, axis=-1)
    return 2.0 * np.arccos(np.clip(w, 0.0, 1.0))


def quat_integrate(q_wb: ArrayLike, gyro_rad_s: ArrayLike, dt_s: float) -> NDArray[np.float64]:
    """One exact step of ``q̇ = ½ q ⊗ (0, ω)`` with body rate ω held constant over ``dt_s``."""
    return quat_mul(q_wb, quat_from_rotvec(np.asarray(gyro_rad_s) * dt_s))


def euler_to_quat(angles_rad: ArrayLike, order: str = "zyx") -> NDArray[np.float64]:
    """Quaternion ``q_wb`` from intrinsic Euler angles.

    Args:
        angles_rad: ``(..., 3)`` angles in the order the sequence names them. For the default
            ``"zyx"`` that is (yaw, pitch, roll), the aerospace convention the 2012 report's
            analysis uses; ``"xyz"`` is what the MoCap software exports (roll, pitch, yaw
            applied about x, then y, then z of the moving frame).
        order: three letters of ``xyz``; lowercase = intrinsic (SciPy uppercase convention).
    """
    return from_scipy(Rotation.from_euler(order.upper(), np.asarray(angles_rad, dtype=float)))


def quat_to_euler(q_wb: ArrayLike, order: str = "zyx") -> NDArray[np.float64]:
    """Intrinsic Euler angles (rad) of ``q_wb`` in the order of ``order`` (see euler_to_quat)."""
    rot = to_scipy(q_wb)
    return rot.as_euler(order.upper())


def quat_to_rpy(q_wb: ArrayLike) -> tuple[float, float, float]:
    """Roll, pitch, yaw (rad) of one quaternion: the ZYX angles of :func:`quat_to_euler`
    (``[yaw, pitch, roll]`` there), by formula — for a controller's once-per-tick view, where
    SciPy's per-call cost would show. Pitch is clipped to ±90° at the singularity."""
    w, x, y, z = np.asarray(q_wb, dtype=np.float64).reshape(4).tolist()
    n = w * w + x * x + y * y + z * z
    roll = math.atan2(2.0 * (w * x + y * z), n - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x) / n)))
    yaw = math.atan2(2.0 * (w * z + x * y), n - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def roll_pitch_from_accel(accel_mps2: ArrayLike) -> NDArray[np.float64]:
    """Roll and pitch (rad, ZYX convention) implied by a specific-force vector at rest.

    Returns ``(..., 2)``: roll = atan2(f_y, f_z), pitch = atan2(-f_x, sqrt(f_y² + f_z²)).
    """
    f = np.asarray(accel_mps2, dtype=np.float64)
    roll = np.arctan2(f[..., 1], f[..., 2])
    pitch = np.arctan2(-f[..., 0], np.hypot(f[..., 1], f[..., 2]))
    return np.stack([roll, pitch], axis=-1)


def specific_force_from_quat(
    q_wb: ArrayLike, accel_w_mps2: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Specific force in frame b: ``R_bw (a_w - g_w)``; with no ``accel_w`` the static reading."""
    a = np.zeros(3) if accel_w_mps2 is None else np.asarray(accel_w_mps2, dtype=np.float64)
    return quat_rotate_inverse(q_wb, a - GRAVITY_W)


def inclination_error_rad(q_est: ArrayLike, q_ref: ArrayLike) -> NDArray[np.float64]:
    """Inclination (roll/pitch) error of BROAD (Laidig et al. 2021), heading-invariant.

    With ``q_e = q_est ⊗ q_ref*`` (error in the earth frame), ``2·acos(sqrt(w_e² + z_e²))``.
    Both quaternions map sensor to a z-up earth frame.
    """
    qe = quat_mul(q_est, quat_conj(q_ref))
    qe = qe / np.linalg.norm(qe, axis=-1, keepdims=True)
    return 2.0 * np.arccos(np.clip(np.sqrt(qe[..., 0] ** 2 + qe[..., 3] ** 2), 0.0, 1.0))


def heading_error_rad(q_est: ArrayLike, q_ref: ArrayLike) -> NDArray[np.float64]:
    """Heading error of BROAD: ``2·atan(|z_e / w_e|)`` with ``q_e = q_est ⊗ q_ref*``.

    Computed as ``2·atan2(|z_e|, |w_e|)``: the same angle, and π (not a division by zero)
    for a half-turn error with ``w_e = 0``.
    """
    qe = quat_mul(q_est, quat_conj(q_ref))
    return 2.0 * np.arctan2(np.abs(qe[..., 3]), np.abs(qe[..., 0]))


def to_imufusion_units(
    gyro_rad_s: ArrayLike, accel_mps2: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Gyro and accelerometer in x-io Fusion's units: (°/s, g), shapes unchanged ``(..., 3)``.

    Fusion (``imufusion``) takes degrees per second and standard gravities; axes are kept.
    """
    gyro_deg_s = np.degrees(np.asarray(gyro_rad_s, dtype=np.float64))
    accel_g = np.asarray(accel_mps2, dtype=np.float64) / GRAVITY_MPS2
    return gyro_deg_s, accel_g


def from_vqf_quat(q_vqf: ArrayLike) -> NDArray[np.float64]:
    """``q_ws`` from a VQF 6D/9D quaternion ``(..., 4)``.

    VQF returns the sensor→ENU orientation, scalar first, Hamilton: the same convention as
    ours with world = ENU (z up), so only the sign is canonicalised (w ≥ 0).
    """
    return quat_normalize(np.asarray(q_vqf, dtype=np.float64))


def from_imufusion_quat(q_fusion: ArrayLike) -> NDArray[np.float64]:
    """``q_ws`` from an ``imufusion.Ahrs`` quaternion run with ``CONVENTION_ENU``.

    Fusion's quaternion is ``(w, x, y, z)`` and maps the sensor frame to the earth frame
    (checked: a sensor tilted +30° about x gives ``(cos 15°, sin 15°, 0, 0)``).
    """
    return quat_normalize(np.asarray(q_fusion, dtype=np.float64))
