"""Friction limit (Eqs. 10-12): closed form vs numerical integration, T_fcri(t)."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from antislip.friction import mean_radius_polygon, mean_radius_rectangle, normal_force, t_fcri

CLOSED_FORM_TOL = 1e-6  # relative, issue requirement


def test_rectangle_mean_radius_value_of_notes():
    assert mean_radius_rectangle(0.25, 0.15) == pytest.approx(0.07797, abs=5e-6)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 0.5), st.floats(0.05, 0.5))
def test_polygon_integration_matches_closed_form(a, b):
    poly = np.array([[-a / 2, -b / 2], [a / 2, -b / 2], [a / 2, b / 2], [-a / 2, b / 2]])
    assert mean_radius_polygon(poly) == pytest.approx(
        mean_radius_rectangle(a, b), rel=CLOSED_FORM_TOL
    )


def test_polygon_against_monte_carlo_for_an_off_centre_hexagon():
    poly = np.array(
        [[-0.1, -0.05], [0.08, -0.06], [0.13, 0.0], [0.09, 0.06], [-0.1, 0.05], [-0.12, 0.0]]
    )
    rng = np.random.default_rng(0)
    pts = rng.uniform([-0.13, -0.07], [0.14, 0.07], size=(400_000, 2))
    from matplotlib.path import Path

    inside = Path(poly).contains_points(pts)
    mc = np.linalg.norm(pts[inside], axis=1).mean()
    assert mean_radius_polygon(poly) == pytest.approx(mc, rel=2e-3)


def test_mean_radius_of_a_disc_like_polygon():
    th = np.linspace(0, 2 * np.pi, 721)[:-1]
    poly = 0.1 * np.column_stack([np.cos(th), np.sin(th)])
    assert mean_radius_polygon(poly) == pytest.approx(2 * 0.1 / 3, rel=1e-4)  # disc: 2R/3


def test_t_fcri_table_1_value_and_time_variation():
    g = 9.81
    rbar = mean_radius_rectangle(0.25, 0.15)
    tf0 = t_fcri(0.5, 50.0, 10.0, 10.0, 0.0, rbar, g)
    assert tf0 == pytest.approx(26.8, abs=0.05)  # NOTES.md
    zdd = np.array([-5.0, 0.0, 5.0])
    tf = t_fcri(0.5, 50.0, 10.0, 10.0, zdd, rbar, g)
    np.testing.assert_allclose(tf, 0.5 * rbar * (70 * g + 10 * zdd))
    assert normal_force(50, 10, 10, 0.0, g) == pytest.approx(70 * g)
