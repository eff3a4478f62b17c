"""Swing planning (Eqs. 20-25): friction bang-coast-bang, quartic baseline, quartic lift."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from antislip import InfeasibleGait
from antislip.swing import (
    _UNIT,
    _bang_coast_bang_rows,
    _reach_at_rest,
    acceleration_bounds,
    bang_coast_bang,
    landing_samples,
    landing_z,
    least_acceleration_x,
    lift_z,
    max_bang_bang_distance,
    min_swing_time,
    min_swing_time_constant,
    quartic_x,
    swing_z,
)

DT = 0.001
BOUND_TOL = 1e-12  # m/s², floating-point slack on the acceleration bounds
LAND_TOL = 1e-12  # m, m/s


def _integrate(a_held, dt):
    u = a_held[:-1]
    v = np.concatenate([[0.0], np.cumsum(u) * dt])
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * dt + 0.5 * u * dt * dt)])
    return x, v


def test_constant_bound_matches_the_closed_form_of_notes():
    A, n, D = 15.0, 475, 0.8
    sx = bang_coast_bang(np.full(n, A), np.full(n, A), D, DT)
    T = n * DT
    v = (A * T - np.sqrt(A * A * T * T - 4 * A * D)) / 2
    assert sx.t_ac == pytest.approx(v / A, abs=1e-5)
    assert sx.t_de == pytest.approx(v / A, abs=1e-5)
    assert np.max(sx.v) == pytest.approx(v, rel=1e-4)
    assert min_swing_time_constant(0.88, 15.564653927) == pytest.approx(0.4756, abs=1e-4)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(50, 600),
    seed=st.integers(0, 10_000),
    frac=st.floats(0.05, 1.0),
)
def test_property_lands_exactly_and_never_exceeds_the_bounds(n, seed, frac):
    rng = np.random.default_rng(seed)
    a_up = rng.uniform(5, 20, n)
    a_dn = rng.uniform(5, 20, n)
    d = frac * max_bang_bang_distance(a_up, a_dn, DT)
    sx = bang_coast_bang(a_up, a_dn, d, DT)
    u = sx.a[:-1]
    assert np.all(u <= a_up + BOUND_TOL) and np.all(u >= -a_dn - BOUND_TOL)
    x, v = _integrate(sx.a, DT)
    assert abs(x[-1] - d) < 1e-9 and abs(v[-1]) < 1e-9
    assert sx.x[-1] == d and sx.v[-1] == 0.0
    assert np.all(np.diff(sx.x) >= -1e-15)  # never walks backwards


def _rows(a_up, a_dn, d, bisect):
    m, n = a_up.shape
    out = [np.empty((m, n)), np.empty((m, n + 1)), np.empty((m, n + 1))]
    out += [np.empty(m), np.empty(m), np.empty(m)]
    _bang_coast_bang_rows(a_up, a_dn, d, DT, _UNIT, *out, bisect)
    return out


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(2, 600),
    m=st.integers(1, 8),
    seed=st.integers(0, 10_000),
    lo=st.floats(0.1, 20.0),
)
def test_property_the_bisected_root_search_is_the_full_grid_search_bit_for_bit(n, m, seed, lo):
    """Each level's bracket found by bisection (7 of the 65 grid points) is the full grid's
    count of negative points, so the swing is the same to the bit, whenever the travel is
    below the bang-bang distance (at it the travel is flat in t1 and the root ill-posed)."""
    rng = np.random.default_rng(seed)
    a_up, a_dn = rng.uniform(lo, 3 * lo, (m, n)), rng.uniform(lo, 3 * lo, (m, n))
    d_max = _rows(a_up, a_dn, np.zeros(m), True)[5]
    d = d_max * rng.uniform(0.0, 0.999, m)
    d[rng.random(m) < 0.1] = 0.0  # a swing that does not travel
    fast, full = _rows(a_up, a_dn, d, True), _rows(a_up, a_dn, d, False)
    for a, b in zip(fast, full):
        assert np.array_equal(a, b)


@settings(max_examples=40, deadline=None)
@given(
    tf=st.floats(10.0, 40.0),
    mz=st.floats(-5.0, 5.0),
    dy=st.sampled_from([0.172, -0.172, 0.25, -0.1]),
)
def test_property_planned_yaw_moment_never_exceeds_t_fcri(tf, mz, dy):
    """|M_z^pend + M_z^swg| ≤ T_fcri at every sample, with M_z^swg = −m ẍ Δy (Eq. 8)."""
    n, m = 470, 10.0
    t_fcri = np.full(n, tf) * (1 + 0.1 * np.sin(np.linspace(0, 3, n)))
    mz_pend = np.full(n, mz) * np.cos(np.linspace(0, 5, n))
    a_up, a_dn = acceleration_bounds(t_fcri, mz_pend, m, dy)
    d = 0.9 * max_bang_bang_distance(a_up, a_dn, DT)
    sx = bang_coast_bang(a_up, a_dn, d, DT)
    total = mz_pend - m * sx.a[:-1] * dy
    assert np.all(np.abs(total) <= t_fcri * (1 + 1e-12))


def test_too_short_a_swing_is_infeasible_and_says_so():
    with pytest.raises(InfeasibleGait, match="too short"):
        bang_coast_bang(np.full(100, 10.0), np.full(100, 10.0), 1.0, DT)
    with pytest.raises(InfeasibleGait, match="M_z"):
        bang_coast_bang(np.full(10, 1.0), np.full(10, -1.0), 0.001, DT)


def test_quartic_baseline_peak_is_six_d_over_t_squared():
    n, D = 475, 0.88
    sx = quartic_x(D, n, DT)
    T = n * DT
    assert sx.x[0] == 0.0 and sx.x[-1] == D and sx.v[0] == 0 and sx.v[-1] == 0
    assert sx.a[0] == 0 and sx.a[-1] == 0 and abs(sx.a[-2]) < 0.02 * np.max(np.abs(sx.a))
    assert np.max(np.abs(sx.a)) == pytest.approx(6 * D / T**2, rel=1e-3)
    # velocity is the derivative of the position
    np.testing.assert_allclose(np.gradient(sx.x, DT)[1:-1], sx.v[1:-1], atol=2e-3)
    # vs the friction-limited bang-bang: 4D/T²
    A = 4 * D / T**2
    bb = bang_coast_bang(np.full(n, A * 1.0001), np.full(n, A * 1.0001), D, DT)
    assert np.max(np.abs(sx.a)) / np.max(np.abs(bb.a)) == pytest.approx(1.5, rel=1e-3)


def test_lift_is_a_quartic_with_zero_velocity_and_acceleration_at_both_ends():
    n, h = 476, 0.05
    z, dz, ddz = lift_z(h, n, DT)
    assert z[0] == 0 and z[-1] == 0 and dz[0] == 0 and dz[-1] == 0
    assert ddz[0] == 0 and abs(ddz[-1]) < 1e-12
    assert z[n // 2] == pytest.approx(h)
    t = np.arange(n + 1) * DT
    np.testing.assert_allclose(np.gradient(z, t)[2:-2], dz[2:-2], atol=5e-4)
    np.testing.assert_allclose(np.gradient(dz, t)[2:-2], ddz[2:-2], atol=0.1)


def test_min_swing_time_with_constant_bounds_is_the_closed_form():
    A, D = 15.0, 0.88
    t = min_swing_time(lambda T, n: (np.full(n, A), np.full(n, A)), D, DT / 4, 0.4)
    assert t == pytest.approx(min_swing_time_constant(D, A), rel=1e-5)


# ----------------------------------------------------------------- the landing phase
QUINTIC_TOL = 1e-9  # m, m/s, m/s² (closed-form values sampled on the grid)
FD_TOL = 5e-3  # relative: sampled z against its own finite differences


def test_landing_descends_at_rest_at_both_ends_by_the_quintic():
    c, n = 0.003, 40
    z, dz, ddz = landing_z(c, n, DT)
    T = n * DT
    assert z[0] == c and z[-1] == 0.0
    for v in (dz[0], dz[-1], ddz[0], ddz[-1]):
        assert abs(v) < QUINTIC_TOL
    assert np.all(np.diff(z) <= 0.0)  # straight down, never up, never below the floor
    assert np.max(np.abs(dz)) == pytest.approx(15 * c / (8 * T), rel=1e-3)  # at mid-descent
    assert np.max(np.abs(ddz)) == pytest.approx(10 / np.sqrt(3) * c / T**2, rel=2e-2)
    # the returned derivatives are those of z (independent check by finite differences)
    np.testing.assert_allclose(np.gradient(z, DT)[2:-2], dz[2:-2], rtol=0, atol=FD_TOL * 0.2)


@settings(max_examples=30, deadline=None)
@given(
    h=st.floats(0.01, 0.08),
    c=st.floats(0.001, 0.01),
    n=st.integers(200, 600),
    n_land=st.integers(10, 80),
)
def test_property_swing_z_lifts_lands_and_holds_the_clearance(h, c, n, n_land):
    """The whole vertical swing: rises to h, comes down to the clearance c at rest when the
    forward motion ends (n − n_land), then straight to the floor; never below the floor."""
    z, dz, ddz = swing_z(h, n, DT, n_land=n_land, clearance_m=c)
    n_x = n - n_land
    assert z.shape == (n + 1,) and z[0] == 0.0 and z[-1] == 0.0
    # the apex, exactly h when it falls on a sample (n − n_land even), a hair below otherwise
    assert np.min(z) >= -1e-15 and h * (1 - 1e-3) <= np.max(z) <= h
    assert z[n_x] == pytest.approx(c, abs=1e-12) and abs(dz[n_x]) < 1e-12
    assert np.all(np.diff(z[n_x:]) <= 1e-15)
    # continuity at the join: velocity and acceleration of both pieces are 0 there
    assert abs(ddz[n_x]) < 1e-9


def test_lift_with_clearance_ends_at_the_clearance():
    z, dz, ddz = lift_z(0.05, 470, DT, clearance_m=0.003)
    assert z[-1] == 0.003 and dz[-1] == 0.0
    assert z[235] == pytest.approx(0.05)  # the apex, mid-way


def test_landing_samples_round_up():
    assert landing_samples(0.04, DT) == 40
    assert landing_samples(0.0405, DT) == 41
    assert landing_samples(0.0, DT) == 0
    assert swing_z(0.05, 100, DT)[0][-1] == 0.0  # no landing: the paper's lift


def test_a_landing_that_misses_is_a_named_error_not_an_assert():
    """Acceleration bounds far beyond what 1 ms samples resolve: an InfeasibleGait naming the
    numerical limit (it was an AssertionError)."""
    from antislip.errors import InfeasibleGait
    from antislip.swing import bang_coast_bang_batch

    n, dt = 500, 1e-3
    b = 4.3e13 + 0.7e13 * np.abs(np.cos(np.pi * np.arange(n) / n))  # a 1e12 m sole's bounds
    with pytest.raises(InfeasibleGait, match="numerical") as ei:
        bang_coast_bang_batch(np.vstack([b, b]), np.vstack([b, b]), [0.88, 0.44], dt)
    assert "\n" not in str(ei.value)


@settings(max_examples=60, deadline=None)
@given(
    n=st.integers(2, 400),
    seed=st.integers(0, 10_000),
    v0=st.floats(-0.5, 2.0),
    frac=st.floats(-0.2, 1.2),
)
def test_property_least_acceleration_lands_at_rest_within_the_bounds_or_says_why(n, seed, v0, frac):
    """The swing re-timed in the air: from speed v0 it lands at D at rest without leaving
    the bounds whenever D lies between the nearest and the farthest landing at rest (the
    bang-bang extremes); otherwise it is a named yaw-friction error, never a silent miss."""
    rng = np.random.default_rng(seed)
    dt = 1e-3
    up = rng.uniform(2.0, 12.0, n)
    dn = rng.uniform(2.0, 12.0, n)
    near, far = _reach_at_rest(up, dn, v0, dt)
    if not np.isfinite(far):
        with pytest.raises(InfeasibleGait, match="swing in the air"):
            least_acceleration_x(up, dn, v0, 0.1, dt)
        return
    d = near + frac * (far - near)
    if frac < -1e-9 or frac > 1 + 1e-9:
        with pytest.raises(InfeasibleGait, match="swing in the air"):
            least_acceleration_x(up, dn, v0, d, dt)
        return
    s = least_acceleration_x(up, dn, v0, d, dt)
    assert s.x[0] == 0.0 and s.x[-1] == d and s.v[0] == v0 and s.v[-1] == 0.0
    assert np.all(s.a[:-1] <= up * (1 + 1e-9)) and np.all(-s.a[:-1] <= dn * (1 + 1e-9))
    # the motion the held accelerations give really ends there
    v = v0 + np.cumsum(s.a[:-1]) * dt
    x = np.cumsum(np.concatenate([[v0], v[:-1]]) * dt + 0.5 * s.a[:-1] * dt * dt)
    assert abs(x[-1] - d) <= 1e-9 and abs(v[-1]) <= 1e-6
