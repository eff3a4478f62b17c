"""Linear inverted pendulum (Sec. 3.2, Eqs. 13-19 of Zhao & Gao 2019, corrected per NOTES.md).

With the CoM at constant height z_c, T_c = sqrt(z_c / g) and ẍ = (x − p_x) / T_c² for the
pendulum ZMP p. Eq. 26 (cart-table): p = x − (z_c / g) ẍ.

Eq. 16 as printed advances the CoM by 2 L_x per step; the corrected reading is
x(t) = (S/2)[sinh(t/T_c)(1 + cosh(T/T_c))/sinh(T/T_c) − cosh(t/T_c)], ẍ = x/T_c² (ZMP at x = 0).

The pendulum's yaw moment about a point O (Eq. 5 with the LIPM substituted, NOTES.md):
M_z^pend(O) = m_pend [(p_x − x_O) ÿ − (p_y − y_O) ẍ]; it is zero only while p is at O.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "time_constant",
    "lipm_free",
    "lipm_periodic_x",
    "lipm_periodic_y",
    "cart_table_zmp",
    "mz_pend",
]


def time_constant(z_c: float, g: float) -> float:
    """T_c = sqrt(z_c / g), s."""
    return float(np.sqrt(z_c / g))


def lipm_free(
    t: np.ndarray, x0: float, v0: float, Tc: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Free LIPM motion with the ZMP at the origin (Eqs. 13-15): x, ẋ, ẍ at times t (s)."""
    t = np.asarray(t, dtype=float)
    c, s = np.cosh(t / Tc), np.sinh(t / Tc)
    x = x0 * c + Tc * v0 * s
    v = x0 / Tc * s + v0 * c
    return x, v, x / Tc**2


def lipm_periodic_x(
    t: np.ndarray, step_length: float, T: float, Tc: float
) -> tuple[np.ndarray, np.ndarray]:
    """Periodic sagittal motion over one step (Eqs. 16-17, corrected): x (m) and ẍ (m/s²).

    Runs from −S/2 at t = 0 to +S/2 at t = T over the support ankle at x = 0.
    """
    t = np.asarray(t, dtype=float)
    x = (step_length / 2) * (
        np.sinh(t / Tc) * (1 + np.cosh(T / Tc)) / np.sinh(T / Tc) - np.cosh(t / Tc)
    )
    return x, x / Tc**2


def lipm_periodic_y(
    t: np.ndarray, width: float, T: float, Tc: float
) -> tuple[np.ndarray, np.ndarray]:
    """Periodic lateral motion over one step (Eqs. 18-19): y (m) and ÿ (m/s²).

    y(0) = y(T) = L_y/2 relative to the support ankle at y = 0.
    """
    t = np.asarray(t, dtype=float)
    y = (width / 2) * (np.sinh(t / Tc) * (1 - np.cosh(T / Tc)) / np.sinh(T / Tc) + np.cosh(t / Tc))
    return y, y / Tc**2


def cart_table_zmp(x: np.ndarray, xdd: np.ndarray, z_c: float, g: float) -> np.ndarray:
    """Pendulum ZMP p = x − (z_c / g) ẍ (Eqs. 26-27 with z̈_pend = 0), m."""
    return np.asarray(x) - (z_c / g) * np.asarray(xdd)


def mz_pend(
    m_pend: float, p_world_zmp: np.ndarray, a_world_com: np.ndarray, p_world_O: np.ndarray
) -> np.ndarray:
    """Pendulum yaw moment about O, N*m: m_pend [(p_x − x_O) ÿ − (p_y − y_O) ẍ] (NOTES.md).

    Args:
        m_pend: kg.
        p_world_zmp: (N, 2) pendulum ZMP, m.
        a_world_com: (N, 2) or (N, 3) CoM acceleration, m/s².
        p_world_O: (N, 2) or (N, 3) point O (the support ankle), m.
    """
    p = np.asarray(p_world_zmp, dtype=float)
    a = np.asarray(a_world_com, dtype=float)
    o = np.asarray(p_world_O, dtype=float)
    return m_pend * ((p[..., 0] - o[..., 0]) * a[..., 1] - (p[..., 1] - o[..., 1]) * a[..., 0])
