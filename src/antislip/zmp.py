"""Reference ZMP from the footsteps, and its compensation for the legs (Sec. 4.1).

Reference (whole robot): at the support ankle in single support, moving linearly between the
ankles in double support, at the midpoint while standing (:class:`~antislip.footsteps.Timeline`
knots).

Compensation (Eqs. 26-31, corrected per NOTES.md): the pendulum's ZMP reference is chosen so the
total moment of the three masses about the whole-robot reference ZMP r has no x and y part.
Taking moments about r with every leg point mass i (swing and support) included:

    x_zmp^pend = x_r + Σ_i [m_i z_i ẍ_i − m_i (g + z̈_i)(x_i − x_r)] / (m_pend g),

and likewise for y (z from the floor; z̈_pend = 0). Eq. 29 as printed has a sign error: it is
M_y^pend = −m_pend x_zmp^pend (z̈_pend + g).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["reference_zmp", "compensated_pendulum_zmp"]


def reference_zmp(t: np.ndarray, zmp_knots: np.ndarray) -> np.ndarray:
    """Piecewise-linear reference ZMP at times t, (N, 2), m.

    Args:
        t: (N,) sample times, s.
        zmp_knots: (K, 3) rows (t, x, y).
    """
    return np.column_stack(
        [
            np.interp(t, zmp_knots[:, 0], zmp_knots[:, 1]),
            np.interp(t, zmp_knots[:, 0], zmp_knots[:, 2]),
        ]
    )


def compensated_pendulum_zmp(
    zmp_ref: np.ndarray,
    m_pend: float,
    leg_masses: Sequence[float],
    p_world_legs: Sequence[np.ndarray],
    a_world_legs: Sequence[np.ndarray],
    g: float,
) -> np.ndarray:
    """Pendulum ZMP reference that puts the three-mass ZMP on ``zmp_ref``, (N, 2), m.

    Args:
        zmp_ref: (N, 2) whole-robot reference ZMP, m.
        m_pend: pendulum mass, kg.
        leg_masses: point masses of the legs (shank + foot), kg.
        p_world_legs: each (N, 3) leg mass position (the ankle centre), m.
        a_world_legs: each (N, 3) acceleration, m/s².
        g: gravity, m/s².
    """
    r = np.asarray(zmp_ref, dtype=float)
    factors = _leg_factors(leg_masses, p_world_legs, a_world_legs, g)
    return np.column_stack(
        [
            _compensated_axis(
                r[:, c],
                m_pend,
                factors,
                [p[:, c] for p in p_world_legs],
                [a[:, c] for a in a_world_legs],
                g,
            )
            for c in (0, 1)
        ]
    )


def _leg_factors(
    leg_masses: Sequence[float],
    p_world_legs: Sequence[np.ndarray],
    a_world_legs: Sequence[np.ndarray],
    g: float,
) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per leg, (m z, m (g + z̈)), each (N,): the factors of the leg's ẍ and x (and of ÿ and y)
    in :func:`compensated_pendulum_zmp` (they hold while the legs' heights do not change)."""
    return [
        (m * p[:, 2], m * (g + a[:, 2])) for m, p, a in zip(leg_masses, p_world_legs, a_world_legs)
    ]


def _compensated_axis(
    zmp_ref_x: np.ndarray,
    m_pend: float,
    factors: Sequence[tuple[np.ndarray, np.ndarray]],
    x_legs: Sequence[np.ndarray],
    xdd_legs: Sequence[np.ndarray],
    g: float,
) -> np.ndarray:
    """One axis of :func:`compensated_pendulum_zmp`, (N,), m, from :func:`_leg_factors` and the
    reference's and the legs' x and ẍ on that axis (x, or y and ÿ), each (N,):
    x_r + Σ_i [m_i z_i ẍ_i − m_i (g + z̈_i)(x_i − x_r)] / (m_pend g)."""
    corr = np.zeros_like(zmp_ref_x)
    for (mz, mg), x, xdd in zip(factors, x_legs, xdd_legs):
        corr += mz * xdd - mg * (x - zmp_ref_x)
    return zmp_ref_x + corr / (m_pend * g)
