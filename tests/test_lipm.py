"""LIPM (Eqs. 13-19, corrected) and the pendulum's yaw moment."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from antislip.lipm import (
    cart_table_zmp,
    lipm_free,
    lipm_periodic_x,
    lipm_periodic_y,
    mz_pend,
    time_constant,
)
from antislip.three_mass import point_mass_moment

G = 9.81


def test_time_constant_of_notes():
    assert time_constant(0.7, G) == pytest.approx(0.2671, abs=1e-4)


def test_free_motion_satisfies_the_pendulum_ode():
    Tc = time_constant(0.7, G)
    t = np.linspace(0, 0.5, 501)
    x, v, a = lipm_free(t, 0.05, -0.2, Tc)
    np.testing.assert_allclose(np.gradient(x, t)[1:-1], v[1:-1], atol=1e-5)
    np.testing.assert_allclose(a, x / Tc**2)


def test_corrected_eq_16_advances_one_step_length_and_is_periodic():
    Tc, T, S = time_constant(0.7, G), 0.528, 0.44
    x, a = lipm_periodic_x(np.array([0.0, T]), S, T, Tc)
    np.testing.assert_allclose(x, [-S / 2, S / 2], atol=1e-12)  # not ±S (Eq. 16 as printed)
    v = np.gradient(lipm_periodic_x(np.linspace(0, T, 10001), S, T, Tc)[0], T / 10000)
    assert v[0] == pytest.approx(v[-1], rel=1e-3)  # same speed at both ends: periodic
    y, _ = lipm_periodic_y(np.array([0.0, T]), 0.172, T, Tc)
    np.testing.assert_allclose(y, [0.086, 0.086], atol=1e-12)


def test_mz_pend_is_zero_with_the_zmp_at_the_ankle():
    """End of Sec. 3.2: Eqs. 16-19 in Eq. 5 give M_z^pend = 0 (ZMP at the support ankle O)."""
    Tc, T = time_constant(0.7, G), 0.528
    t = np.linspace(0, T, 200)
    x, ax = lipm_periodic_x(t, 0.44, T, Tc)
    y, ay = lipm_periodic_y(t, 0.172, T, Tc)
    p = np.column_stack([x, y, np.full_like(x, 0.7)])
    a = np.column_stack([ax, ay, np.zeros_like(x)])
    M = point_mass_moment(np.zeros(3), p, a, 50.0, G)
    np.testing.assert_allclose(M[:, 2], 0.0, atol=1e-10)
    zmp = np.column_stack([cart_table_zmp(x, ax, 0.7, G), cart_table_zmp(y, ay, 0.7, G)])
    np.testing.assert_allclose(zmp, 0.0, atol=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    st.lists(st.floats(-0.3, 0.3), min_size=4, max_size=4),
    st.lists(st.floats(-3, 3), min_size=2, max_size=2),
)
def test_general_formula_of_notes_equals_eq_5(pz, acc):
    """M_z^pend(O) = m[(p_x − x_O) ÿ − (p_y − y_O) ẍ] for any pendulum ZMP p (NOTES.md)."""
    zc, m = 0.7, 50.0
    p = np.array(pz[:2])
    o = np.array(pz[2:])
    a = np.array(acc)
    com = p + (zc / G) * a  # LIPM: x = p + (z_c/g) ẍ
    M = point_mass_moment(np.r_[o, 0.0], np.r_[com, zc][None], np.r_[a, 0.0][None], m, G)
    assert mz_pend(m, p[None], a[None], o[None])[0] == pytest.approx(M[0, 2], abs=1e-9)
