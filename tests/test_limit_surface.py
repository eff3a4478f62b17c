"""The limit surface of a sole (antislip.limit_surface): invariants, an independent primal LP,
the ellipse's and the wrench cone's statements, bad input."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import linprog

from antislip import limit_surface as ls
from antislip.errors import ConfigError, InfeasibleGait, SoleSlides
from antislip.friction import mean_radius_polygon, mean_radius_rectangle

# ----------------------------------------------------------------- named tolerances
QUADRATURE_TOL = 1e-4  # 41 x 41 Simpson grid: tau_max(0) vs mu N rbar, relative
PADS_RBAR = 1.0063  # the 5 x 5 pad grid's sum w_i |r_i| / rbar (sim/contact docstring)
PADS_RBAR_TOL = 1e-4
LP_SIDES = 96  # friction discs as 96-gons: the LP brackets the exact value within 0.05 %
LP_TOL = 1e-7  # N m, LP solver slack
MONOTONE_TOL = 1e-9  # N m
CONCAVE_TOL = 1e-9  # N m
ELLIPSE_OVER_Y_06 = (
    0.1730  # the ellipse (tau_max0 = the pads' exact 1.0063 mu N rbar) at 0.6 mu N in y
)
ELLIPSE_OVER_06_WORST = 0.1756  # its worst over 36 directions at 0.6 mu N (60 deg), 5 x 5 pads
ELLIPSE_OVER_06_CONTINUOUS = 0.1552  # the worst at 0.6 mu N (lateral) on the 41 x 41 sole
LINEAR_TOL = 1e-9  # relative

L, W = 0.25, 0.15  # m, the default sole
MU, N = 0.75, 300.0  # -, N
RBAR = mean_radius_rectangle(L, W)


@pytest.fixture(scope="module")
def pads():
    return ls.rectangle_sole(L, W, N, nx=5, ny=5)


@pytest.fixture(scope="module")
def fine():
    return ls.rectangle_sole(L, W, N, nx=41, ny=41)


def primal_lp(points, loads, mu, f_t, *, outer: bool) -> float:
    """max sum_i (x_i f_iy - y_i f_ix) s.t. sum f_i = f_t, f_i in a K-gon of radius mu N_i:
    inscribed (``outer=False``, a lower bound of tau_max) or circumscribed (an upper bound)."""
    n = len(points)
    th = 2 * np.pi * np.arange(LP_SIDES) / LP_SIDES
    radius = mu * np.asarray(loads) / (np.cos(np.pi / LP_SIDES) if outer else 1.0)
    # the K-gon of radius R: cos(th_k) f_x + sin(th_k) f_y <= R cos(pi / K)
    a_ub = np.zeros((n * LP_SIDES, 2 * n))
    b_ub = np.zeros(n * LP_SIDES)
    for i in range(n):
        a_ub[i * LP_SIDES : (i + 1) * LP_SIDES, 2 * i] = np.cos(th)
        a_ub[i * LP_SIDES : (i + 1) * LP_SIDES, 2 * i + 1] = np.sin(th)
        b_ub[i * LP_SIDES : (i + 1) * LP_SIDES] = radius[i] * np.cos(np.pi / LP_SIDES)
    a_eq = np.zeros((2, 2 * n))
    a_eq[0, 0::2] = 1.0
    a_eq[1, 1::2] = 1.0
    c = np.zeros(2 * n)
    c[0::2] = points[:, 1]  # minimise -tau = sum (y_i f_ix - x_i f_iy)
    c[1::2] = -points[:, 0]
    res = linprog(c, a_ub, b_ub, a_eq, np.asarray(f_t), bounds=(None, None), method="highs")
    assert res.status == 0, res.message
    return -res.fun


# ----------------------------------------------------------------- invariants
def test_no_tangential_force_gives_mu_n_rbar(fine, pads):
    assert ls.max_yaw_moment(*fine, MU, [0.0, 0.0]) == pytest.approx(
        MU * N * RBAR, rel=QUADRATURE_TOL
    )
    pts, loads = pads
    tau0 = ls.max_yaw_moment(pts, loads, MU, [0.0, 0.0])
    assert tau0 == pytest.approx(MU * float(loads @ np.hypot(*pts.T)), rel=1e-12)  # centre pad
    assert tau0 / (MU * N * RBAR) == pytest.approx(PADS_RBAR, abs=PADS_RBAR_TOL)


def test_pad_sole_values_of_the_colleagues_study(pads):
    """0.946 / 0.922 mu N rbar at 0.3 mu N in x / y, 0.775 / 0.687 at 0.6 (5 x 5 pads)."""
    f = MU * N * np.array([[0.3, 0], [0, 0.3], [0.6, 0], [0, 0.6]])
    got = ls.max_yaw_moment(*pads, MU, f) / (MU * N * RBAR)
    np.testing.assert_allclose(got, [0.9455, 0.9212, 0.7742, 0.6863], atol=5e-4)


@pytest.mark.parametrize("theta", [0.0, 0.4, np.pi / 2, 2.0, 3.5])
def test_monotone_in_the_tangential_force_and_zero_on_the_friction_circle(fine, theta):
    s = np.linspace(0.0, 1.0, 41)
    f = MU * N * s[:, None] * np.array([np.cos(theta), np.sin(theta)])
    tau = ls.max_yaw_moment(*fine, MU, f)
    assert np.all(np.diff(tau) <= MONOTONE_TOL)
    assert tau[-1] == pytest.approx(0.0, abs=1e-9)
    assert tau[-2] > 0.0
    near = ls.max_yaw_moment(*fine, MU, f[-1] * (1 - 1e-6))
    assert 0.0 < near < 0.01 * tau[0]


def test_symmetric_in_plus_minus_f_t_and_lower_sheet_is_minus_upper(pads):
    rng = np.random.default_rng(3)
    f = rng.uniform(-0.6, 0.6, (50, 2)) * MU * N
    a, b = ls.yaw_limit(*pads, MU, f), ls.yaw_limit(*pads, MU, -f)
    np.testing.assert_allclose(a.tau_max_nm, b.tau_max_nm, rtol=1e-10)
    np.testing.assert_allclose(a.tau_min_nm, -b.tau_max_nm, rtol=1e-10)
    mirrored = ls.yaw_limit(*pads, MU, f * [1, -1])  # the rectangle's mirror y -> -y
    np.testing.assert_allclose(mirrored.tau_max_nm, -a.tau_min_nm, rtol=1e-10)


def test_surface_is_concave_so_the_wrench_set_is_convex(fine):
    rng = np.random.default_rng(4)
    f1, f2 = (rng.uniform(-0.65, 0.65, (200, 2)) * MU * N for _ in range(2))
    t1, t2, tm = (ls.limit_surface(*fine, MU, f[:, 0], f[:, 1]) for f in (f1, f2, (f1 + f2) / 2))
    assert np.all(tm >= 0.5 * (t1 + t2) - CONCAVE_TOL)


def test_rotation_centre_is_the_minimiser_and_moves_across_the_force(pads):
    f = np.array([0.3 * MU * N, 0.0])
    res = ls.yaw_limit(*pads, MU, f)
    c = res.centre_max_m[0]
    pts, loads = pads
    g = MU * loads @ np.hypot(*(pts - c).T) + c[0] * f[1] - c[1] * f[0]
    assert g == pytest.approx(res.tau_max_nm[0], rel=1e-12)
    assert c[0] == pytest.approx(0.0, abs=1e-9) and c[1] > 0.0  # f_x > 0, ccw: centre to +y
    for dc in ([1e-4, 0], [0, 1e-4], [-1e-4, 0], [0, -1e-4]):
        cc = c + dc
        assert MU * loads @ np.hypot(*(pts - cc).T) + cc[0] * f[1] - cc[1] * f[0] >= g


def test_linear_pressure_with_the_cop_at_the_centre_is_uniform():
    xy, w = ls.pad_layout(L, W, 21, 21)
    uni = ls.pressure_loads(xy, w, N)
    lin = ls.pressure_loads(xy, w, N, "linear", cop_m=(0.0, 0.0))
    np.testing.assert_allclose(lin, uni, rtol=LINEAR_TOL)
    f = MU * N * np.array([[0.3, 0.1], [0.0, 0.5]])
    np.testing.assert_allclose(
        ls.max_yaw_moment(xy, lin, MU, f), ls.max_yaw_moment(xy, uni, MU, f), rtol=LINEAR_TOL
    )


@pytest.mark.parametrize("cop", [(0.02, 0.005), (0.03, 0.01), (0.1, 0.0), (0.11, -0.06)])
def test_linear_pressure_has_its_cop_and_clips_beyond_the_kern(cop):
    xy, w = ls.pad_layout(L, W, 21, 21)
    loads = ls.pressure_loads(xy, w, N, "linear", cop_m=cop)
    assert loads.sum() == pytest.approx(N) and np.all(loads >= 0)
    np.testing.assert_allclose(loads @ xy / N, cop, atol=1e-9)
    lifted = np.mean(loads == 0.0)
    assert (lifted == 0.0) == (abs(cop[0]) / L + abs(cop[1]) / W <= 1 / 6)  # the kern
    # the loaded part is still a plane: loads / w linear in the contact points there
    on = loads > 1e-9 * loads.max()
    design = np.column_stack([np.ones(on.sum()), xy[on]])
    coef, *_ = np.linalg.lstsq(design, loads[on] / w[on], rcond=None)
    np.testing.assert_allclose(design @ coef, loads[on] / w[on], rtol=1e-8)


def test_an_off_centre_cop_lowers_the_yaw_limit():
    xy, w = ls.pad_layout(L, W, 21, 21)
    uni = ls.max_yaw_moment(xy, ls.pressure_loads(xy, w, N), MU, [0.0, 0.0])
    off = ls.max_yaw_moment(xy, ls.pressure_loads(xy, w, N, "linear", (0.08, 0.0)), MU, [0, 0])
    assert off < uni


def test_polygon_sole_of_a_rectangle_and_of_an_off_centre_polygon():
    rect = np.array([[L / 2, W / 2], [-L / 2, W / 2], [-L / 2, -W / 2], [L / 2, -W / 2]])
    pts, loads = ls.polygon_sole(rect, N, subdivisions=40)
    assert loads.sum() == pytest.approx(N)
    assert ls.max_yaw_moment(pts, loads, MU, [0, 0]) == pytest.approx(MU * N * RBAR, rel=2e-4)
    # G1-like trapezoid, ankle off its centroid: the free sole turns about its load's geometric
    # median, so its limit is below mu N rbar(ankle) (the paper's r about the ankle)
    trap = np.array([[0.12, 0.03], [-0.05, 0.025], [-0.05, -0.025], [0.12, -0.03]])
    pts, loads = ls.polygon_sole(trap, N, subdivisions=40)
    tau0 = ls.max_yaw_moment(pts, loads, MU, [0, 0])
    rbar_ankle = mean_radius_polygon(trap)
    assert loads @ np.hypot(*pts.T) / N == pytest.approx(rbar_ankle, rel=1e-3)  # quadrature
    assert tau0 < MU * N * rbar_ankle


# ----------------------------------------------------------------- an independent check
def test_dual_minimum_agrees_with_the_primal_lp(pads):
    rng = np.random.default_rng(5)
    f = rng.uniform(-0.7, 0.7, (6, 2)) * MU * N
    f[0] = 0.0  # centre on the centre pad
    exact = ls.yaw_limit(*pads, MU, f).tau_max_nm
    for fi, e in zip(f, exact):
        assert primal_lp(*pads, MU, fi, outer=False) - LP_TOL <= e
        assert e <= primal_lp(*pads, MU, fi, outer=True) + LP_TOL


@settings(max_examples=25, deadline=None)
@given(
    n=st.integers(1, 9),
    seed=st.integers(0, 2**31 - 1),
    frac=st.floats(0.0, 0.97),
    theta=st.floats(0.0, 2 * np.pi),
)
def test_random_soles_match_the_primal_lp(n, seed, frac, theta):
    """Any points (incl. one, duplicates, zero loads), any load, any f_t inside the disc."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-0.1, 0.1, (n, 2))
    if n > 2:
        pts[1] = pts[0]  # a duplicate point
    loads = rng.uniform(0.0, 100.0, n)
    loads[0] += 1.0
    f = frac * MU * loads.sum() * np.array([np.cos(theta), np.sin(theta)])
    res = ls.yaw_limit(pts, loads, MU, f)
    lo, hi = primal_lp(pts, loads, MU, f, outer=False), primal_lp(pts, loads, MU, f, outer=True)
    assert lo - LP_TOL * (1 + abs(lo)) <= res.tau_max_nm[0] <= hi + LP_TOL * (1 + abs(hi))
    assert res.tau_min_nm[0] <= res.tau_max_nm[0] + 1e-9


# ----------------------------------------------------------------- the approximations
def test_ellipse_is_exact_at_both_ends_and_over_predicts_a_lateral_force(pads):
    pts, loads = pads
    tau0 = ls.max_yaw_moment(pts, loads, MU, [0, 0])
    assert ls.ellipse_yaw_moment(tau0, MU * N, [0, 0]) == pytest.approx(tau0)
    assert ls.ellipse_yaw_moment(tau0, MU * N, [MU * N, 0]) == 0.0
    assert np.isnan(ls.ellipse_yaw_moment(tau0, MU * N, [1.01 * MU * N, 0]))
    f = [0.0, 0.6 * MU * N]
    over = ls.ellipse_yaw_moment(tau0, MU * N, f) / ls.max_yaw_moment(pts, loads, MU, f) - 1
    assert over == pytest.approx(ELLIPSE_OVER_Y_06, abs=5e-4)
    acc = ls.ellipse_accuracy(pts, loads, MU, fractions=[0.3, 0.6])  # 36 directions
    assert acc["max_over"] == pytest.approx(ELLIPSE_OVER_06_WORST, abs=5e-4)
    assert acc["worst_fraction"] == 0.6 and acc["max_under"] == 0.0
    fine = ls.rectangle_sole(L, W, N)  # the continuous sole: worst lateral, 15.5 %
    acc = ls.ellipse_accuracy(*fine, MU, fractions=[0.3, 0.6], n_directions=8)
    assert acc["max_over"] == pytest.approx(ELLIPSE_OVER_06_CONTINUOUS, abs=5e-4)
    assert acc["worst_theta_rad"] in (pytest.approx(np.pi / 2), pytest.approx(3 * np.pi / 2))


def cone_lp(x, y, mu, wrench, sense: float) -> float:
    """max sense * tau_z over the four vertices (±x, ±y) with pyramidal cones, for the given
    (f_x, f_y, f_z, tau_x, tau_y); NaN where infeasible. Variables (f_ix, f_iy, f_iz) x 4."""
    v = np.array([[x, y], [-x, y], [-x, -y], [x, -y]])
    c = np.zeros(12)
    a_eq = np.zeros((5, 12))
    a_ub = []
    for i, (xi, yi) in enumerate(v):
        c[3 * i : 3 * i + 2] = [sense * yi, -sense * xi]  # minimise -sense tau_z
        a_eq[:3, 3 * i : 3 * i + 3] = np.eye(3)
        a_eq[3, 3 * i + 2] = yi  # tau_x = sum y_i f_iz
        a_eq[4, 3 * i + 2] = -xi  # tau_y = -sum x_i f_iz
        for j in (0, 1):
            for s in (1.0, -1.0):
                row = np.zeros(12)
                row[3 * i + j], row[3 * i + 2] = s, -mu
                a_ub.append(row)
    res = linprog(c, np.array(a_ub), np.zeros(len(a_ub)), a_eq, wrench, bounds=[(None, None)] * 12)
    return -res.fun if res.status == 0 else np.nan


def test_wrench_cone_yaw_bounds_match_the_vertex_lp():
    rng = np.random.default_rng(6)
    x, y, mu, fz = L / 2, W / 2, 0.7, 300.0
    for k in range(60):
        fx, fy = rng.uniform(-1.1, 1.1, 2) * mu * fz
        tx, ty = (0.0, 0.0) if k % 3 == 0 else rng.uniform(-1.1, 1.1, 2) * [y * fz, x * fz]
        lo, hi = ls.wrench_cone_yaw_bounds(x, y, mu, fz, fx, fy, tx, ty)
        w = [fx, fy, fz, tx, ty]
        assert hi == pytest.approx(cone_lp(x, y, mu, w, 1.0), abs=1e-6, nan_ok=True)
        assert lo == pytest.approx(-cone_lp(x, y, mu, w, -1.0), abs=1e-6, nan_ok=True)


def test_wrench_cone_centred_cop_form_and_its_over_prediction(pads):
    x, y = L / 2, W / 2
    f = MU * N * np.array([0.3, 0.2])
    lo, hi = ls.wrench_cone_yaw_bounds(x, y, MU, N, *f)
    assert hi == pytest.approx(MU * (x + y) * N - y * abs(f[0]) - x * abs(f[1]))
    assert lo == pytest.approx(-hi)
    _, hi0 = ls.wrench_cone_yaw_bounds(x, y, MU, N)
    assert hi0 / (MU * N * RBAR) == pytest.approx(2.565, abs=1e-3)  # no yaw bound of a sole
    assert hi > ls.max_yaw_moment(*pads, MU, f)


# ----------------------------------------------------------------- bad input
def test_a_tangential_force_beyond_mu_n_is_a_sliding_sole(pads):
    with pytest.raises(SoleSlides, match="the sole slides") as info:
        ls.yaw_limit(*pads, MU, [0.0, 1.01 * MU * N])
    assert isinstance(info.value, InfeasibleGait)
    assert info.value.available == pytest.approx(MU * N)
    import pickle

    assert pickle.loads(pickle.dumps(info.value)).required == info.value.required
    fx, fy = np.meshgrid(np.linspace(-1.2, 1.2, 7) * MU * N, [0.0])
    surf = ls.limit_surface(*pads, MU, fx, fy)
    assert surf.shape == fx.shape
    np.testing.assert_array_equal(np.isnan(surf), np.abs(fx) > MU * N)


@pytest.mark.parametrize(
    ("call", "key"),
    [
        (lambda p, n: ls.yaw_limit(p, n, 0.0, [0, 0]), "mu"),
        (lambda p, n: ls.yaw_limit(p, n, -1.0, [0, 0]), "mu"),
        (lambda p, n: ls.yaw_limit(p, -n, MU, [0, 0]), "loads"),
        (lambda p, n: ls.yaw_limit(p, n[:3], MU, [0, 0]), "loads"),
        (lambda p, n: ls.yaw_limit(p[:, :1], n, MU, [0, 0]), "points"),
        (lambda p, n: ls.yaw_limit(p, n, MU, [np.nan, 0]), "f_t"),
        (lambda p, n: ls.yaw_limit(p, n, MU, [1.0, 2.0, 3.0]), "f_t"),
        (lambda p, n: ls.pressure_loads(p, n, N, "parabolic"), "pressure"),
        (lambda p, n: ls.pressure_loads(p, n, N, "linear", (0.2, 0.0)), "cop_m"),
        (lambda p, n: ls.pressure_loads(p, n, N, "uniform", (0.0, 0.0)), "cop_m"),
        (lambda p, n: ls.pressure_loads(p, n, 0.0), "normal_n"),
        (lambda p, n: ls.rectangle_sole(-0.1, W, N), "length_m"),
        (lambda p, n: ls.rectangle_sole(L, W, N, nx=0), "nx"),
        (lambda p, n: ls.polygon_sole(p[:4][::-1], N), "vertices_m"),
        (lambda p, n: ls.ellipse_yaw_moment(0.0, MU * N, [0, 0]), "tau0_nm"),
        (lambda p, n: ls.wrench_cone_yaw_bounds(0.0, W / 2, MU, N), "half_length_x_m"),
        (lambda p, n: ls.ellipse_accuracy(p, n, MU, fractions=[1.0]), "fractions"),
    ],
)
def test_bad_input_is_a_config_error_naming_the_field(pads, call, key):
    pts, loads = pads
    with pytest.raises(ConfigError) as info:
        call(pts, loads)
    assert info.value.key == key


# ------------------------------------------------------------------ the planner's coupled ratio


@pytest.fixture(scope="module")
def quad():
    return ls.sole_quadrature(0.25, 0.15)


@settings(max_examples=40, deadline=None)
@given(
    fx=st.floats(-0.65, 0.65),
    fy=st.floats(-0.65, 0.65),
    cx=st.floats(-0.1, 0.1),
    cy=st.floats(-0.06, 0.06),
)
def test_coupled_ratio_is_the_dual_minimum_under_the_linear_pressure(quad, fx, fy, cx, cy):
    # the compiled per-sample solve equals yaw_limit's min(τ_max, −τ_min) over the f_t = 0,
    # uniform value, at any CoP (inside the kern or beyond it, where the sole lifts)
    f = np.array([[fx, fy]])
    rho = ls.coupled_yaw_ratio(quad, f, np.array([[cx, cy]]))[0]
    loads = ls.pressure_loads(quad.points, quad.weights, 1.0, "linear", (cx, cy))
    y = ls.yaw_limit(quad.points, loads, 1.0, f)
    assert rho == pytest.approx(min(y.tau_max_nm[0], -y.tau_min_nm[0]) / quad.tau0_m, abs=1e-9)


def test_coupled_ratio_is_one_unloaded_and_falls_to_zero_on_the_friction_circle(quad):
    ray = np.linspace(0.0, 1.0, 21)[:, None] * np.array([[0.6, 0.8]])
    rho = ls.coupled_yaw_ratio(quad, ray)
    assert rho[0] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(rho) < 0) and rho[-1] == 0.0
    # the 9 x 9 quadrature's f_t = 0 value is μN r̄ of the continuous sole within 0.1 %
    assert quad.tau0_m == pytest.approx(mean_radius_rectangle(0.25, 0.15), rel=1e-3)


def test_coupled_ratio_refuses_a_cop_off_the_sole(quad):
    with pytest.raises(ConfigError, match="cop_m"):
        ls.coupled_yaw_ratio(quad, np.zeros((1, 2)), np.array([[0.2, 0.0]]))
