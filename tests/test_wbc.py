"""The torque-level whole-body controller (antislip.sim.wbc, sim.control: wbc)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from antislip import load_config, plan
from antislip.errors import ConfigError
from antislip.limits import sole_mean_radius
from antislip.sim import simulate

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"

# the QP's own feasibility tolerance on its constraints (DAQP's primal tolerance is 1e-6 on
# rows scaled in N and N*m; measured worst excess on the 2-step walk: 3.9e-9 N*m)
QP_TOL_NM = 1e-6


@pytest.fixture(scope="module")
def walks():
    cfg = load_config(overrides={"gait.steps": 2, "sim.control": "wbc"})
    p = plan(cfg)
    on = simulate(p)
    off = simulate(plan(cfg.with_overrides({"sim.wbc.yaw_limit": False})))
    return cfg, on, off


def test_wbc_pairs_with_torque_drives_only():
    assert load_config(overrides={"sim.control": "wbc"}).sim.actuation_used == "torque"
    assert load_config().sim.actuation_used == "position"
    with pytest.raises(ConfigError, match="sim.actuation = 'position': must be torque"):
        load_config(overrides={"sim.control": "wbc", "sim.actuation": "position"})
    with pytest.raises(ConfigError, match="must be position"):
        load_config(overrides={"sim.control": "open_loop", "sim.actuation": "torque"})


def test_wbc_walks_the_table_1_robot(walks):
    _, on, _ = walks
    m = on.metrics
    assert m["completed"] and not m["fell"] and m["actuation"] == "torque"
    assert m["wbc_qp_failed_share"] == 0.0


def test_each_stance_sole_stays_within_its_yaw_bound(walks):
    cfg, on, _ = walks
    c = on.controller
    on_feet = c["contact"]
    mz, bound = c["qp_mz"][on_feet], c["mz_bound"][on_feet]
    assert np.all(np.abs(mz) <= bound + QP_TOL_NM)
    # the bound is μ_d N r̄ of the plan's friction model, N the QP's own normal force
    rbar = sole_mean_radius(cfg.robot.sole)
    np.testing.assert_allclose(bound, cfg.ground.mu_design * rbar * c["qp_fz"][on_feet])
    # and it binds on this gait (the plan's required moment is at T_fcri in single support)
    assert on.metrics["wbc_yaw_bound_active_share"] > 0.01


def test_without_the_yaw_limit_the_qp_exceeds_it(walks):
    _, _, off = walks
    c = off.controller
    on_feet = c["contact"]
    assert off.metrics["wbc_yaw_limit"] is False
    assert off.metrics["wbc_yaw_bound_active_share"] == 0.0
    excess = np.abs(c["qp_mz"][on_feet]) - c["mz_bound"][on_feet]
    assert np.max(excess) > 1.0  # N*m beyond μ_d N r̄


def test_wbc_reruns_are_bit_identical():
    cfg = load_config(overrides={"gait.steps": 1, "sim.control": "wbc"})
    p = plan(cfg)
    a, b = simulate(p), simulate(p)
    np.testing.assert_array_equal(a.controller["tau"], b.controller["tau"])
    np.testing.assert_array_equal(a.q, b.q)


def test_wbc_torques_stay_within_the_drives_efforts(walks):
    _, on, _ = walks
    from antislip.sim.model import leg_limits

    tau_max, _ = leg_limits(walks[0])
    tau = on.controller["tau"][:, :12]
    assert np.all(np.abs(tau) <= tau_max + 1e-9)
    # what the joints received: the command, or the drive's torque-speed limit below it
    got = on.actuator_force
    assert np.all(np.abs(got) <= np.abs(tau) + 1e-9)
    assert np.mean(got == tau) > 0.99


def test_the_reference_unloads_a_foot_before_its_lift_off():
    from antislip.sim.dynamics import robot_dynamics
    from antislip.sim.wbc import wbc_reference

    cfg = load_config(overrides={"gait.steps": 2})
    p = plan(cfg)
    ref = wbc_reference(p, robot_dynamics(cfg, tuple(p.joint_names)), cfg.planner.gravity)
    for i in (0, 1):
        offs = np.flatnonzero(ref.down[:-1, i] & ~ref.down[1:, i]) + 1
        assert offs.size
        for k in offs:
            assert ref.unload[k - 1, i] < 0.05  # nearly nothing left at the lift-off
            assert ref.unload[k, i] == 1.0  # a swing foot carries nothing anyway
        # the share falls monotonically over each double support before a lift-off
        assert np.all(np.diff(ref.unload[: offs[0], i]) <= 0.0)
        # a swing foot counts down to its touchdown
        sw = ~ref.down[:, i]
        assert np.all(ref.until_down[sw, i] > 0) and np.all(ref.until_down[~sw, i] == 0)
    # the whole-body CoM of the plan: upright, at the plan's pelvis plus a fixed offset standing
    assert ref.omega == pytest.approx(np.sqrt(cfg.planner.gravity / np.mean(ref.com[:, 2])))


@pytest.mark.slow
def test_the_g1_walks_at_a_1_s_cycle_under_wbc_and_falls_under_the_stabilizer():
    """The README's headline of the whole-body controller (docs/results/wbc_robots)."""
    cfg = load_config(EXAMPLES / "g1.yaml", overrides={"gait.steps": 10, "gait.cycle": 1.0})
    wbc = simulate(plan(cfg.with_overrides({"sim.control": "wbc"})))
    m = wbc.metrics
    assert m["completed"] and not m["fell"]
    assert m["max_mz_ratio"] < 1.0  # the soles never reached μ_s N r̄
    assert m["total_foot_yaw_slip_deg"] < 1.0
    assert simulate(plan(cfg)).fell


def test_wbc_drives_the_waist_with_the_legs():
    """With ``robot.waist_yaw`` the waist is one of the QP's actuated joints (its encoder read,
    its torque commanded): the angular-momentum task turns the upper body against the swing."""
    cfg = load_config(overrides={"gait.steps": 1, "sim.control": "wbc", "robot.waist_yaw": True})
    r = simulate(plan(cfg))
    assert r.metrics["completed"]
    tau_w = r.controller["tau"][:, 12]
    assert np.max(np.abs(tau_w)) > 0.1  # N*m: the waist works
    np.testing.assert_allclose(r.waist["torque"], tau_w[: r.t.size], atol=1e-9)  # delivered
