"""Reference ZMP and its compensation (Eqs. 26-31, corrected)."""

import numpy as np

from antislip.three_mass import zmp_of_point_masses
from antislip.zmp import compensated_pendulum_zmp, reference_zmp

G = 9.81
EXACT = 1e-12  # m


def test_reference_is_piecewise_linear_through_the_knots():
    knots = np.array([[0, 0, 0], [1, 0, 0], [2, 0.2, 0.1], [3, 0.2, 0.1]])
    t = np.array([0.5, 1.5, 2.5])
    np.testing.assert_allclose(reference_zmp(t, knots), [[0, 0], [0.1, 0.05], [0.2, 0.1]])


def test_three_mass_zmp_of_compensated_pendulum_equals_the_reference():
    """If the pendulum's own ZMP follows the compensated reference, the three masses' ZMP is the
    whole-robot reference — exactly (NOTES.md's check)."""
    rng = np.random.default_rng(3)
    n, zc, m_p, m_l = 300, 0.7, 50.0, 10.0
    ref = rng.normal(scale=0.1, size=(n, 2))
    legs_p = [rng.normal(size=(n, 3)) * [0.3, 0.1, 0.02] + [0, 0.086, 0.1] for _ in range(2)]
    legs_a = [rng.normal(size=(n, 3)) * [10, 0.0, 5] for _ in range(2)]
    pend = compensated_pendulum_zmp(ref, m_p, [m_l, m_l], legs_p, legs_a, G)
    # a pendulum whose cart-table ZMP is `pend`: any acceleration, x = p + (zc/g) a
    a = rng.normal(size=(n, 2))
    com = np.column_stack([pend + zc / G * a, np.full(n, zc)])
    com_a = np.column_stack([a, np.zeros(n)])
    total = zmp_of_point_masses([m_p, m_l, m_l], [com, *legs_p], [com_a, *legs_a], G)
    np.testing.assert_allclose(total, ref, atol=EXACT)


def test_static_legs_shift_the_pendulum_reference_by_the_lever_rule():
    ref = np.zeros((1, 2))
    legs_p = [np.array([[0.2, 0.1, 0.08]]), np.array([[0.2, -0.1, 0.08]])]
    legs_a = [np.zeros((1, 3))] * 2
    pend = compensated_pendulum_zmp(ref, 50.0, [10.0, 10.0], legs_p, legs_a, G)
    np.testing.assert_allclose(pend, [[-20 * 0.2 / 50, 0.0]], atol=EXACT)


def test_the_compensation_per_axis_is_the_two_axis_formula_bit_for_bit():
    """``compensated_pendulum_zmp`` and ``_compensated_axis`` from ``_leg_factors`` (the
    planner's later fixed-point rounds, x alone): bit for bit the compensation computed on both
    axes at once, x_r + Σ_i [m_i z_i ẍ_i − m_i (g + z̈_i)(x_i − x_r)] / (m_pend g)."""
    from antislip.zmp import _compensated_axis, _leg_factors

    rng = np.random.default_rng(3)
    n, masses, m_pend = 1000, [5.0, 6.0], 38.0
    ref = rng.normal(size=(n, 2))
    pos = [rng.normal(size=(n, 3)), rng.normal(size=(n, 3))]
    acc = [rng.normal(size=(n, 3)), rng.normal(size=(n, 3))]
    corr = np.zeros_like(ref)
    for m, p, a in zip(masses, pos, acc):
        corr += m * p[:, 2:3] * a[:, :2] - m * (G + a[:, 2:3]) * (p[:, :2] - ref)
    both = ref + corr / (m_pend * G)
    assert np.array_equal(compensated_pendulum_zmp(ref, m_pend, masses, pos, acc, G), both)
    factors = _leg_factors(masses, pos, acc, G)
    x = _compensated_axis(
        ref[:, 0], m_pend, factors, [p[:, 0] for p in pos], [a[:, 0] for a in acc], G
    )
    assert np.array_equal(x, both[:, 0])
