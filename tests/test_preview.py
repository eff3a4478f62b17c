"""Preview control (Kajita 2003; Eqs. 32-33): gains, vectorised tracking, accuracy."""

import numpy as np
import pytest
import scipy.linalg

from antislip.preview import cart_table, preview_gains, preview_track, preview_track_loop

DT, ZC, G = 0.001, 0.7, 9.81
LOOP_TOL = 1e-9  # m: the vectorised run equals the plain loop of Eq. 33


@pytest.fixture(scope="module")
def gains():
    return preview_gains(DT, ZC, G, 1.0, 1e-10, 1.6)


def test_gains_satisfy_the_riccati_equation_and_gp1_is_minus_gi(gains):
    assert gains.dare_residual < 1e-9
    assert gains.g_p[0] == pytest.approx(-gains.g_i, rel=1e-9)  # NOTES.md: G_p(1) = −G_i
    assert gains.g_p.size == 1600
    # preview gains decay: far-future reference matters little
    assert abs(gains.g_p[-1]) < 0.01 * abs(gains.g_p[0])


def test_closed_loop_is_stable(gains):
    A, B, C = cart_table(DT, ZC, G)
    At = np.zeros((4, 4))
    At[0, 0] = 1
    At[0, 1:] = C @ A
    At[1:, 1:] = A
    Bt = np.r_[C @ B, B][:, None]
    K = np.r_[gains.g_i, gains.g_x][None]
    assert np.max(np.abs(np.linalg.eigvals(At - Bt @ K))) < 1.0


def test_gains_against_an_independent_dare_solution():
    """Solve the incremental DARE directly in SI units at a milder R and compare."""
    dt, r = 0.005, 1e-6
    g5 = preview_gains(dt, ZC, G, 1.0, r, 1.0)
    A, B, C = cart_table(dt, ZC, G)
    At = np.block([[np.ones((1, 1)), (C @ A)[None]], [np.zeros((3, 1)), A]])
    Bt = np.r_[C @ B, B][:, None]
    P = scipy.linalg.solve_discrete_are(At, Bt, np.diag([1.0, 0, 0, 0]), np.array([[r]]))
    K = np.linalg.solve(r + Bt.T @ P @ Bt, Bt.T @ P @ At).ravel()
    assert g5.g_i == pytest.approx(K[0], rel=1e-6)
    np.testing.assert_allclose(g5.g_x, K[1:], rtol=1e-6)


def test_vectorised_run_equals_the_loop_of_eq_33(gains):
    t = np.arange(0, 6, DT)
    p = np.column_stack(
        [
            np.where(t > 2, 0.1, 0.0) + 0.02 * np.sin(3 * t),
            0.08 * np.sign(np.sin(2 * np.pi * t / 1.056)) * (t > 2.5),
        ]
    )
    vec = preview_track(gains, p)
    loop = np.stack([preview_track_loop(gains, p[:, i]) for i in range(2)], axis=2)
    np.testing.assert_allclose(vec[:, :3], loop[:, :3], atol=LOOP_TOL)
    single = preview_track(gains, p[:, 0])
    np.testing.assert_allclose(single, vec[:, :, 0], atol=1e-12)


def test_tracks_a_smooth_reference_closely(gains):
    t = np.arange(0, 8, DT)
    ref = np.interp(t, [0, 2, 2.5, 3.0, 3.5, 4, 8], [0, 0, 0.08, 0.08, -0.08, -0.08, -0.08])
    st = preview_track(gains, ref)
    zmp = st[:, 0] - ZC / G * st[:, 2]
    assert np.max(np.abs(zmp - ref)) < 2e-3
    assert abs(st[-1, 0] - ref[-1]) < 1e-3 and abs(st[-1, 1]) < 1e-3  # comes to rest


def test_textbook_weight_is_far_worse(gains):
    """R = 1e-6 at 1 ms (Kajita's textbook weight) tracks much worse than our R = 1e-10."""
    t = np.arange(0, 8, DT)
    ref = np.interp(t, [0, 2, 2.05, 2.5, 2.55, 8], [0, 0, 0.086, 0.086, -0.086, -0.086])
    coarse = preview_gains(DT, ZC, G, 1.0, 1e-6, 1.6)
    e_fine = np.abs(
        preview_track(gains, ref)[:, 0] - ZC / G * preview_track(gains, ref)[:, 2] - ref
    )
    st = preview_track(coarse, ref)
    e_coarse = np.abs(st[:, 0] - ZC / G * st[:, 2] - ref)
    assert e_coarse.max() > 5 * e_fine.max()
