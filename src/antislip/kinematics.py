"""Leg kinematics of a 6-DoF leg: forward kinematics and analytic inverse kinematics.

Joint order (the planner's ``q`` columns and the simulator's joints, per leg):
hip yaw (z), hip roll (x), hip pitch (y), knee pitch (y), ankle pitch (y), ankle roll (x).
Hip axes intersect at the hip joint centre; ankle axes at the ankle centre. Zero angles give a
straight leg hanging along the pelvis -z. Positive knee flexes the knee (shank swings back).

Frames: world x forward, y left, z up. The pelvis frame is at the midpoint of the hip joints;
``R_world_pelvis`` its orientation. The foot frame is at the ankle centre, z normal to the sole.

All functions are vectorised over a leading time axis (N, ...).
"""

from __future__ import annotations

import numpy as np

from .errors import UnreachablePose

__all__ = [
    "rot_x",
    "rot_y",
    "rot_z",
    "leg_fk",
    "leg_ik",
    "standing_thigh_com_offset",
    "range_violation",
    "JOINT_NAMES",
    "LEG_JOINTS",
]

LEG_JOINTS = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
#: Column names of the planner's q (N, 12): left leg then right leg.
JOINT_NAMES = tuple(f"{side}_{j}" for side in ("left", "right") for j in LEG_JOINTS)


def _rot(axis: int, q: np.ndarray) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    c, s = np.cos(q), np.sin(q)
    out = np.zeros(q.shape + (3, 3))
    i, j = [(1, 2), (2, 0), (0, 1)][axis]
    out[..., axis, axis] = 1.0
    out[..., i, i] = c
    out[..., j, j] = c
    out[..., i, j] = -s
    out[..., j, i] = s
    return out


def rot_x(q: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about x, shape q.shape + (3, 3)."""
    return _rot(0, q)


def rot_y(q: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about y, shape q.shape + (3, 3)."""
    return _rot(1, q)


def rot_z(q: np.ndarray | float) -> np.ndarray:
    """Rotation matrices about z, shape q.shape + (3, 3)."""
    return _rot(2, q)


def _mv(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.einsum("...ij,...j->...i", R, v)


def leg_fk(
    q: np.ndarray,
    p_world_hip: np.ndarray,
    R_world_pelvis: np.ndarray,
    thigh_length: float,
    shank_length: float,
) -> dict[str, np.ndarray]:
    """Forward kinematics of one leg.

    Args:
        q: (N, 6) joint angles in :data:`LEG_JOINTS` order, rad.
        p_world_hip: (N, 3) hip joint centre in the world, m.
        R_world_pelvis: (N, 3, 3) or (3, 3) pelvis orientation.
        thigh_length, shank_length: link lengths A and B, m.

    Returns:
        dict with ``p_world_knee``, ``p_world_ankle`` (N, 3) and the link orientations
        ``R_world_thigh`` (after hip pitch), ``R_world_shank`` (after the knee) and
        ``R_world_foot`` (after ankle roll), each (N, 3, 3).
    """
    q = np.atleast_2d(np.asarray(q, dtype=float))
    n = q.shape[0]
    # Work in a (3, 3, N) layout: batched 3x3 products are ~10x faster there than as (N, 3, 3).
    R0 = np.asarray(R_world_pelvis, dtype=float)
    R0 = (
        np.repeat(R0[:, :, None], n, axis=2)
        if R0.ndim == 2
        else np.ascontiguousarray(np.moveaxis(R0, 0, -1))
    )

    def mul(A: np.ndarray, B: np.ndarray) -> np.ndarray:
        return np.einsum("ijn,jkn->ikn", A, B)

    def rot(axis: int, ang: np.ndarray) -> np.ndarray:
        c, s = np.cos(ang), np.sin(ang)
        out = np.zeros((3, 3, ang.size))
        i, j = [(1, 2), (2, 0), (0, 1)][axis]
        out[axis, axis] = 1.0
        out[i, i] = c
        out[j, j] = c
        out[i, j] = -s
        out[j, i] = s
        return out

    R_thigh = mul(mul(mul(R0, rot(2, q[:, 0])), rot(0, q[:, 1])), rot(1, q[:, 2]))
    R_shank = mul(R_thigh, rot(1, q[:, 3]))
    R_foot = mul(mul(R_shank, rot(1, q[:, 4])), rot(0, q[:, 5]))
    p_knee = p_world_hip - thigh_length * R_thigh[:, 2, :].T  # R @ (0, 0, -1)
    p_ankle = p_knee - shank_length * R_shank[:, 2, :].T
    return {
        "p_world_knee": p_knee,
        "p_world_ankle": p_ankle,
        "R_world_thigh": np.moveaxis(R_thigh, -1, 0),
        "R_world_shank": np.moveaxis(R_shank, -1, 0),
        "R_world_foot": np.moveaxis(R_foot, -1, 0),
    }


def _is_identity(R: np.ndarray) -> bool:
    return R.shape == (3, 3) and bool(np.array_equal(R, _EYE3))


_EYE3 = np.eye(3)


def leg_ik(
    p_world_hip: np.ndarray,
    R_world_pelvis: np.ndarray,
    p_world_ankle: np.ndarray,
    R_world_foot: np.ndarray,
    thigh_length: float,
    shank_length: float,
    *,
    t_s: np.ndarray | None = None,
    leg: str = "leg",
) -> np.ndarray:
    """Analytic inverse kinematics of one leg (Kajita et al., *Introduction to Humanoid
    Robotics*, Sec. 2.5, for axes z-x-y-y-y-x).

    With r = R_footᵀ (p_hip − p_ankle) and C = |r|:
    knee = acos((C² − A² − B²) / 2AB), α = asin(A sin(knee) / C),
    ankle pitch = −atan2(r_x, sgn(r_z)·√(r_y² + r_z²)) − α, ankle roll = atan2(r_y, r_z); the hip
    angles follow from R = R_pelvisᵀ R_foot R_x(−roll) R_y(−knee − pitch).
    The branch returned has knee ≥ 0, |hip roll| < π/2 and the hip above the ankle in the foot
    frame (r_z > 0), which holds for every walking pose.

    Args:
        p_world_hip: (N, 3) hip joint centres, m.
        R_world_pelvis: (N, 3, 3) or (3, 3).
        p_world_ankle: (N, 3) ankle centres, m.
        R_world_foot: (N, 3, 3) or (3, 3).
        thigh_length, shank_length: A and B, m.
        t_s: (N,) sample times, used only to name the time of an unreachable pose.
        leg: name used in errors.

    Returns:
        (N, 6) joint angles in :data:`LEG_JOINTS` order, rad.

    Raises:
        UnreachablePose: the hip-ankle distance exceeds A + B at some sample.
    """
    p_hip = np.atleast_2d(np.asarray(p_world_hip, dtype=float))
    Rp = np.asarray(R_world_pelvis, dtype=float)
    Rf = np.asarray(R_world_foot, dtype=float)
    A, B = thigh_length, shank_length
    d = p_hip - p_world_ankle
    # r = R_footᵀ (hip − ankle): row-vector form d @ R_foot
    flat = _is_identity(Rf)
    r = d if flat else (d @ Rf if Rf.ndim == 2 else np.einsum("nj,nji->ni", d, Rf))
    C = np.sqrt(np.einsum("ni,ni->n", r, r))
    reach = A + B
    bad = C > reach
    if np.any(bad):
        i = int(np.argmax(bad))
        t = float(t_s[i]) if t_s is not None else float(i)
        raise UnreachablePose(leg, t, float(C[i]), reach)
    c_knee = np.clip((C * C - A * A - B * B) / (2.0 * A * B), -1.0, 1.0)
    knee = np.arccos(c_knee)
    alpha = np.arcsin(np.clip(A * np.sin(knee) / C, -1.0, 1.0))
    rx, ry, rz = r[:, 0], r[:, 1], r[:, 2]
    ankle_pitch = -np.arctan2(rx, np.sign(rz) * np.hypot(ry, rz)) - alpha
    ankle_roll = np.arctan2(ry, rz)
    beta = knee + ankle_pitch
    if flat and _is_identity(Rp):
        # Upright trunk, flat foot (the three-mass robot): R = Rx(−roll) Ry(−β) itself, so
        # hip yaw 0, hip roll −roll and hip pitch −β (cos roll > 0 as r_z > 0; |β| < π), the
        # closed form of the general branch below without its eight transcendentals.
        z = np.zeros_like(knee)
        return np.stack([z, -ankle_roll, -beta, knee, ankle_pitch, ankle_roll], axis=1)
    # R = Q Rx(−roll) Ry(−knee − pitch), Q = R_pelvisᵀ R_foot; only five entries are needed.
    ca, sa = np.cos(ankle_roll), np.sin(ankle_roll)
    cb, sb = np.cos(beta), np.sin(beta)
    Q = np.swapaxes(Rp, -1, -2) @ Rf
    Q = np.broadcast_to(Q, (p_hip.shape[0], 3, 3)) if Q.ndim == 3 else Q
    w0 = (cb, sa * sb, ca * sb)  # column 0 of Rx(−roll) Ry(−β)
    w1 = (0.0, ca, -sa)  # column 1
    w2 = (-sb, sa * cb, ca * cb)  # column 2

    def entry(i: int, w: tuple) -> np.ndarray:
        q = Q[..., i, :]
        return q[..., 0] * w[0] + q[..., 1] * w[1] + q[..., 2] * w[2]

    R01, R11, R21 = entry(0, w1), entry(1, w1), entry(2, w1)
    R20, R22 = entry(2, w0), entry(2, w2)
    hip_yaw = np.arctan2(-R01, R11) * np.ones_like(knee)
    cz, sz = np.cos(hip_yaw), np.sin(hip_yaw)
    hip_roll = np.arctan2(R21, -R01 * sz + R11 * cz)
    hip_pitch = np.arctan2(-R20, R22)
    return np.stack([hip_yaw, hip_roll, hip_pitch, knee, ankle_pitch, ankle_roll], axis=1)


def standing_thigh_com_offset(
    thigh_length: float, shank_length: float, hip_above_ankle: float, com_fraction: float
) -> tuple[float, float]:
    """Thigh mass centre relative to the hip joint in the walking posture (ankle right below
    the hip, knee bent), (x forward, z up), m."""
    q = leg_ik(
        np.array([[0.0, 0.0, hip_above_ankle]]),
        np.eye(3),
        np.zeros((1, 3)),
        np.eye(3),
        thigh_length,
        shank_length,
    )
    fk = leg_fk(q, np.array([[0.0, 0.0, hip_above_ankle]]), np.eye(3), thigh_length, shank_length)
    d = fk["p_world_knee"][0] - np.array([0.0, 0.0, hip_above_ankle])
    return float(com_fraction * d[0]), float(com_fraction * d[2])


def range_violation(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, tol: float = 1e-9
) -> tuple[int, int, float] | None:
    """The sample, joint and bound of the joint angle farthest outside ``[lower, upper]``
    (by more than ``tol``, rad), or ``None`` when every angle of ``q`` (N, J) is inside."""
    if np.all(q.max(axis=0) - upper <= tol) and np.all(lower - q.min(axis=0) <= tol):
        return None  # (column extremes first: no (N, J) temporaries on a long walk)
    over = np.maximum(q - upper, lower - q)  # > 0 outside the range
    k, j = np.unravel_index(int(np.argmax(over)), over.shape)
    if over[k, j] <= tol:
        return None
    return int(k), int(j), float(upper[j] if q[k, j] > upper[j] else lower[j])
