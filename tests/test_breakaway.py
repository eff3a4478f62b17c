"""The simulated pad sole's yaw breakaway under a tangential load (antislip.sim.breakaway)
against the limit surface (antislip.limit_surface): the issue's "what it must show"."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from antislip import limit_surface as ls
from antislip.errors import ConfigError
from antislip.friction import mean_radius_rectangle
from antislip.sim import breakaway as ba

EXACT_TOL = 0.05  # measured breakaway within 5 % of the exact limit surface (issue 12)
MEASURED_EXACT = 0.005  # what it reads: within 0.1 % (0.5 % allowed here)
HOLD_BAND = 0.03  # the fast check: holds at (1 - band) x exact, slips at (1 + band) x exact
OFF_CENTRE_TOL = 0.05  # off-centre CoP: the soft contact creeps, reads 0.5-3.5 % below exact
PAD_LOAD_TOL = 1e-3  # settled pad loads vs the linear pressure model, in units of N
COP = (0.06, 0.0)  # m, beyond the kern (L/6 = 0.042 m): the heel pads lift off
MU = 0.75
RBAR = mean_radius_rectangle(0.25, 0.15)


@pytest.fixture(scope="module")
def scene300():
    return ba.build_foot(300.0, MU)


def test_the_scene_is_the_pad_sole_at_rest(scene300):
    s = scene300
    assert s.points_m.shape == (25, 2) and s.loads_n.sum() == pytest.approx(s.normal_n)
    assert s.normal_n == pytest.approx(300.0 + 25 * 0.002 * 9.81, rel=1e-6)
    assert s.half_lengths_m == pytest.approx((0.125, 0.075))
    assert not ba.slips(s, 0.0, (0.6 * MU * s.normal_n, 0.0))  # the force alone: no slip


@pytest.mark.parametrize("direction", ["x", "y"])
def test_breakaway_brackets_the_exact_surface_not_the_ellipse(scene300, direction):
    """Fast: at 0.6 mu N the foot holds 3 % below the exact tau_max and turns 3 % above it;
    the ellipse (3 % / 17 % above exact in x / y) and the wrench cone (2.6x) are beyond."""
    s = scene300
    f = 0.6 * MU * s.normal_n * np.asarray(ba.DIRECTIONS[direction])
    pred = ba.predicted_breakaway(s, f)
    assert not ba.slips(s, (1 - HOLD_BAND) * pred["exact"], f)
    assert ba.slips(s, (1 + HOLD_BAND) * pred["exact"], f)
    assert pred["wrench_cone"] > 2 * pred["exact"]
    if direction == "y":
        assert pred["ellipse"] > 1.15 * pred["exact"]


def test_short_bisection_at_0p3_mu_n(scene300):
    s = scene300
    f = np.array([0.0, 0.3 * MU * s.normal_n])
    pred = ba.predicted_breakaway(s, f)["exact"]
    got = ba.breakaway_yaw_torque(s, f, pred, iters=5)
    assert got == pytest.approx(pred, rel=EXACT_TOL)


def test_tilting_couple_gives_the_linear_pressure_of_the_model(scene300):
    """The settled pads under the CoP couple carry limit_surface's clipped linear pressure."""
    s = scene300
    m, bid = s.model, s.foot_id
    d = mujoco.MjData(m)
    mujoco.mj_copyData(d, m, s.data)
    for _ in range(1000):
        d.xfrc_applied[bid, 3:] = [-s.normal_n * COP[1], s.normal_n * COP[0], 0.0]
        mujoco.mj_step(m, d)
    ids = list(ba.contact.pad_geom_ids(m))
    pads = np.zeros(len(ids))
    f6 = np.zeros(6)
    for i in range(d.ncon):
        mujoco.mj_contactForce(m, d, i, f6)
        pads[ids.index(max(d.contact[i].geom1, d.contact[i].geom2))] = f6[0]
    model = ls.pressure_loads(s.points_m, s.loads_n / s.normal_n, s.normal_n, "linear", COP)
    assert np.sum(model == 0.0) == 5  # the heel row lifts off
    np.testing.assert_allclose(pads, model, atol=PAD_LOAD_TOL * s.normal_n)


def test_off_centre_cop_breakaway_brackets_the_linear_pressure_surface(scene300):
    s = scene300
    f = np.array([0.6 * MU * s.normal_n, 0.0])
    pred = ba.predicted_breakaway(s, f, cop_m=COP)["exact"]
    assert not ba.slips(s, (1 - OFF_CENTRE_TOL) * pred, f, cop_m=COP)
    assert ba.slips(s, (1 + OFF_CENTRE_TOL) * pred, f, cop_m=COP)
    uniform = ba.predicted_breakaway(s, f)["exact"]
    assert uniform > 1.4 * pred  # the uniform pressure's limit would be far on the unsafe side


def test_bad_input():
    with pytest.raises(ConfigError):
        ba.build_foot(0.0, MU)
    with pytest.raises(ConfigError):
        ba.breakaway_study(loads_n=[300.0], fractions=[1.0])
    with pytest.raises(ConfigError):
        ba.breakaway_study(loads_n=[300.0], directions=["z"])


@pytest.mark.slow
@pytest.mark.parametrize("load", [300.0, 700.0])
def test_measured_breakaway_matches_the_exact_limit_surface(load):
    """The full bisection at 0, 0.3 and 0.6 mu N in x and y (docs/results/limit_surface)."""
    rows = ba.breakaway_study(loads_n=[load], mu=MU)
    assert len(rows) == 5
    for r in rows:
        assert abs(r["error_exact_pct"]) <= 100 * EXACT_TOL, r
        assert abs(r["error_exact_pct"]) <= 100 * MEASURED_EXACT, r
        assert r["error_wrench_cone_pct"] > 100.0, r  # the vertex model is no yaw bound
    lateral = next(r for r in rows if r["direction"] == "y" and r["f_t_over_mu_n"] == 0.6)
    assert lateral["error_ellipse_pct"] > 15.0


@pytest.mark.slow
def test_off_centre_cop_breakaway_matches_the_exact_surface():
    rows = ba.breakaway_study(loads_n=[300.0], mu=MU, cop_m=COP)
    assert len(rows) == 5
    for r in rows:
        assert abs(r["error_exact_pct"]) <= 100 * OFF_CENTRE_TOL, r
        assert r["cop_m"] == list(COP)
