"""Three-mass model (Eqs. 1-9): moments of point masses and their ZMP."""

import numpy as np
import pytest

from antislip.three_mass import point_mass_moment, total_moment, zmp_of_point_masses

G = 9.81


def test_components_are_eqs_3_to_5():
    rng = np.random.default_rng(1)
    P, p, a, m = rng.normal(size=3), rng.normal(size=(5, 3)), rng.normal(size=(5, 3)), 7.0
    M = point_mass_moment(P, p, a, m, G)
    dx, dy, dz = (p - P).T
    ax, ay, az = a.T
    np.testing.assert_allclose(M[:, 0], -m * ay * dz + m * (az + G) * dy)  # Eq. 3
    np.testing.assert_allclose(M[:, 1], m * ax * dz - m * (az + G) * dx)  # Eq. 4
    np.testing.assert_allclose(M[:, 2], -m * ax * dy + m * ay * dx)  # Eq. 5


def test_zmp_is_where_the_horizontal_moment_vanishes():
    rng = np.random.default_rng(2)
    masses = [50.0, 10.0, 10.0]
    ps = [rng.normal(size=(4, 3)) + [0, 0, 1.0] for _ in masses]
    acs = [rng.normal(size=(4, 3)) for _ in masses]
    zmp = zmp_of_point_masses(masses, ps, acs, G)
    P = np.column_stack([zmp, np.zeros(4)])
    M = total_moment(P, masses, ps, acs, G)
    np.testing.assert_allclose(M[:, :2], 0.0, atol=1e-9)


def test_static_zmp_is_the_centre_of_mass_projection():
    masses = [50.0, 10.0, 10.0]
    ps = [np.array([[0.1, 0.0, 0.7]]), np.array([[0.3, 0.1, 0.08]]), np.array([[0.0, -0.1, 0.08]])]
    acs = [np.zeros((1, 3))] * 3
    zmp = zmp_of_point_masses(masses, ps, acs, G)
    com = sum(m * p for m, p in zip(masses, ps)) / 70.0
    np.testing.assert_allclose(zmp[0], com[0, :2])


def test_static_support_leg_has_no_yaw_moment_eq_9():
    """A mass at rest gives M_z = 0 about any point (Eq. 9: M_z^sup = 0)."""
    M = point_mass_moment(np.zeros(3), np.array([[0.2, 0.1, 0.08]]), np.zeros((1, 3)), 10.0, G)
    assert M[0, 2] == pytest.approx(0.0)
