"""Friction limit of the support sole: the largest yaw moment the floor can give (Sec. 3.1).

Eq. (10)-(11) of Zhao & Gao 2019: with uniform pressure and rotation about the sole centre,

    T_fcri = mu_d * N * rbar,   rbar = (1/A) ∫ r dA,
    N = m_pend g + m_swg (g + z̈_swg) + m_sup g,

and for a rectangle a x b (Eq. 12; log is the natural log)

    rbar = (1/6) [ sqrt(a²+b²) + b²/(2a) ln((sqrt(a²+b²)+a)/b) + a²/(2b) ln((sqrt(a²+b²)+b)/a) ].

0.25 m x 0.15 m gives rbar = 0.07797 m.
"""

from __future__ import annotations

import numpy as np
from scipy import integrate

__all__ = ["mean_radius_rectangle", "mean_radius_polygon", "normal_force", "t_fcri"]


def mean_radius_rectangle(length: float, width: float) -> float:
    """Mean distance of a rectangle's points from its centre, m (Eq. 12's bracket / 6).

    Args:
        length: a, along x, m.
        width: b, along y, m.
    """
    a, b = float(length), float(width)
    d = np.hypot(a, b)
    return float(
        (d + b * b / (2 * a) * np.log((d + a) / b) + a * a / (2 * b) * np.log((d + b) / a)) / 6.0
    )


def mean_radius_polygon(vertices: np.ndarray, centre: tuple[float, float] = (0.0, 0.0)) -> float:
    """Mean distance from ``centre`` of the points of a polygon, m, by numerical integration.

    ∫ r dA is split into the triangles (centre, v_i, v_i+1). In polar coordinates about the centre
    a triangle gives ∫ ρ(θ)³/3 dθ; parametrising its edge p(s) = v_i + s e_i turns this into
    cross(v_i − c, e_i)/3 · ∫₀¹ |p(s) − c| ds, integrated with :func:`scipy.integrate.quad`.
    Signed triangle areas make it valid for any simple polygon (vertices counter-clockwise).

    Args:
        vertices: (n, 2) polygon vertices in the foot frame, counter-clockwise, m.
        centre: point the distances are measured from, m (the ankle: the origin).
    """
    v = np.asarray(vertices, dtype=float) - np.asarray(centre, dtype=float)
    e = np.roll(v, -1, axis=0) - v
    cross = v[:, 0] * e[:, 1] - v[:, 1] * e[:, 0]
    area = 0.5 * float(np.sum(cross))
    if area <= 0:
        raise ValueError("polygon must be counter-clockwise with positive area")
    total = 0.0
    for vi, ei, ci in zip(v, e, cross):
        val, _ = integrate.quad(
            lambda s, vi=vi, ei=ei: float(np.hypot(vi[0] + s * ei[0], vi[1] + s * ei[1])),
            0.0,
            1.0,
            epsabs=1e-13,
            epsrel=1e-12,
            limit=200,
        )
        total += ci * val / 3.0
    return total / area


def normal_force(
    m_pend: float, m_swg: float, m_sup: float, zdd_swg: np.ndarray | float, g: float
) -> np.ndarray:
    """Normal force of Eq. (11), N: m_pend g + m_swg (g + z̈_swg) + m_sup g (z̈_pend = 0)."""
    return m_pend * g + m_swg * (g + np.asarray(zdd_swg, dtype=float)) + m_sup * g


def t_fcri(
    mu_design: float,
    m_pend: float,
    m_swg: float,
    m_sup: float,
    zdd_swg: np.ndarray | float,
    rbar_m: float,
    g: float,
) -> np.ndarray:
    """Threshold friction moment T_fcri, N*m (Eqs. 11-12), vectorised over z̈_swg (m/s²)."""
    return mu_design * normal_force(m_pend, m_swg, m_sup, zdd_swg, g) * rbar_m
