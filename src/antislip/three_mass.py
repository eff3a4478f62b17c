"""The 3D three-mass model (Sec. 2, Eqs. 1-9 of Zhao & Gao 2019).

The robot is an inverted pendulum (trunk + thighs, mass m_pend at the CoM) plus two point masses
(shank + foot, at each ankle centre). The ground's reaction moment about a point P needed to
move a point mass i is (Eq. 2, order of the cross product per NOTES.md)

    M_i = PP_i × m_i (p̈_i + g e_z),

whose components are Eqs. 3-8; the total is their sum (Eq. 1). About the support ankle the
support leg gives no yaw moment, so M_z^total = M_z^pend + M_z^swg (Eq. 9).

Arrays are world-frame, shape (N, 3) (or (3,)), SI units.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["point_mass_moment", "point_mass_yaw_moment", "total_moment", "zmp_of_point_masses"]


def point_mass_moment(
    p_world_point: np.ndarray,
    p_world_mass: np.ndarray,
    a_world_mass: np.ndarray,
    mass: float,
    g: float,
) -> np.ndarray:
    """Moment about P needed to move one point mass, N*m (Eq. 2; components Eqs. 3-8).

    M_x = −m ÿ (z − z_P) + m (z̈ + g)(y − y_P)
    M_y =  m ẍ (z − z_P) − m (z̈ + g)(x − x_P)
    M_z = −m ẍ (y − y_P) + m ÿ (x − x_P)

    Args:
        p_world_point: P, (N, 3) or (3,), m.
        p_world_mass: mass position, (N, 3), m.
        a_world_mass: mass acceleration, (N, 3), m/s².
        mass: kg.
        g: gravity, m/s².

    Returns:
        (N, 3) moment, N*m.
    """
    r = np.asarray(p_world_mass, dtype=float) - np.asarray(p_world_point, dtype=float)
    f = mass * (np.asarray(a_world_mass, dtype=float) + np.array([0.0, 0.0, g]))
    return np.cross(r, f)


def point_mass_yaw_moment(
    p_world_point: np.ndarray, p_world_mass: np.ndarray, a_world_mass: np.ndarray, mass: float
) -> np.ndarray:
    """M_z of Eq. 2 alone (Eq. 8), (N,) N*m: M_z = −m ẍ (y − y_P) + m ÿ (x − x_P), with the
    arithmetic of :func:`point_mass_moment`'s z (so the same values) at a third of the work.

    Args:
        p_world_point: P, (N, 2+) or (2+,), m.
        p_world_mass: mass position, (N, 2+), m.
        a_world_mass: mass acceleration, (N, 2+), m/s².
        mass: kg.
    """
    p, q, a = (np.asarray(v, dtype=float) for v in (p_world_point, p_world_mass, a_world_mass))
    rx, ry = q[..., 0] - p[..., 0], q[..., 1] - p[..., 1]
    return rx * (mass * a[..., 1]) - ry * (mass * a[..., 0])


def total_moment(
    p_world_point: np.ndarray,
    masses: Sequence[float],
    p_world_masses: Sequence[np.ndarray],
    a_world_masses: Sequence[np.ndarray],
    g: float,
) -> np.ndarray:
    """Sum of Eq. 2 over the masses (Eq. 1), (N, 3), N*m."""
    return sum(
        point_mass_moment(p_world_point, p, a, m, g)
        for m, p, a in zip(masses, p_world_masses, a_world_masses)
    )


def zmp_of_point_masses(
    masses: Sequence[float],
    p_world_masses: Sequence[np.ndarray],
    a_world_masses: Sequence[np.ndarray],
    g: float,
) -> np.ndarray:
    """ZMP on the floor (z = 0) of a set of point masses, (N, 2), m.

    The point where M_x = M_y = 0 in Eq. 1:
    x_zmp = Σ m_i [(z̈_i + g) x_i − z_i ẍ_i] / Σ m_i (z̈_i + g), likewise y.
    """
    num = 0.0
    den = 0.0
    for m, p, a in zip(masses, p_world_masses, a_world_masses):
        p = np.asarray(p, dtype=float)
        a = np.asarray(a, dtype=float)
        fz = m * (a[..., 2] + g)
        num = num + fz[..., None] * p[..., :2] - m * p[..., 2:3] * a[..., :2]
        den = den + fz
    return num / den[..., None]
