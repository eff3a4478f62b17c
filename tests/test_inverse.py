"""MuJoCo inverse dynamics of a plan (antislip.sim.inverse) against the planner's own
whole-body model (antislip.multibody), and the joint feed-forward built on it.

Both presets, Cases 1 and 3 (friction and quartic swing), 2-step plans. The comparison uses
massless pads (``include_pads=False``): the planner's model has no pads. Findings:

- ZMP (single support, max over samples): ~1.1 mm in x for Case 1, 0.02 mm for Case 3. Case 1's
  difference is one-sample spikes at the bang-coast-bang switches of the swing acceleration
  (a step in q̈): the two sides differentiate different quantities (MuJoCo: q̇, q̈ of the joints;
  multibody: second differences of the mass centres and ω̇ as the central difference of a
  central difference, a 5-sample stencil), so a step is smeared differently for one or two
  samples. Away from ±3 samples of those switches the difference is ~0.01 mm.
- Support-ankle yaw moment (single support): ≤ 0.3 % of its peak (max |ΔM_z| / max |M_z|).
- The pads' 0.1 kg (what the real MuJoCo robot carries): +1.16 N of vertical force, ZMP moved
  by ≤ 0.4 mm (x) / 0.23 mm (y), the yaw moment by ≤ 0.24 N*m (≤ 0.7 % of the peak).
"""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from antislip.config import load_config
from antislip.footsteps import DOUBLE, LEFT
from antislip.kinematics import JOINT_NAMES
from antislip.multibody import whole_body
from antislip.planner import plan
from antislip.sim import build_model
from antislip.sim.inverse import (
    feedforward_torques,
    foot_wrenches,
    free_joint_wrench_world,
    inverse_dynamics,
    inverse_dynamics_wrench,
    left_share,
)

# ----------------------------------------------------------------- named tolerances
ZMP_TOL_M = 2e-3  # MuJoCo vs multibody whole-body ZMP, single support, max
ZMP_SMOOTH_TOL_M = 1e-4  # ... away from the swing-acceleration switches
MZ_TOL_REL = 0.02  # support-ankle yaw moment, max |difference| / max |M_z|, single support
PADS_ZMP_EFFECT_M = 1e-3  # what the pads' 0.1 kg may move the ZMP by
PADS_MZ_EFFECT_REL = 0.01  # ... and the yaw moment, relative to its peak
CONVENTION_TOL = 1e-9
SWITCH_GUARD = 3  # samples either side of a step in the swing acceleration

PRESETS = ("lumped", "distributed")
CASES = (1, 3)


@pytest.fixture(
    scope="module",
    params=[(p, c) for p in PRESETS for c in CASES],
    ids=lambda pc: f"{pc[0]}-case{pc[1]}",
)
def compared(request):
    preset, case = request.param
    cfg = load_config(overrides={"gait.steps": 2, "robot.mass_distribution": preset})
    p = plan(cfg, case=case)
    inv = inverse_dynamics(p, include_pads=False)
    wb = whole_body(p.config, p.pelvis, p.q, p.dt)
    return p, inv, wb


def _support_ankle(p):
    return np.where((p.support == LEFT)[:, None], p.ankle_left, p.ankle_right)


def test_zmp_matches_multibody(compared):
    p, inv, wb = compared
    ss = p.support != DOUBLE
    err = np.abs(inv.zmp - wb.zmp)[ss]
    assert np.max(err) < ZMP_TOL_M
    # Away from the steps of the swing acceleration the two agree far closer.
    ok = ss.copy()
    for acc in (p.ankle_acc_left, p.ankle_acc_right):
        for j in np.flatnonzero(np.any(np.abs(np.diff(acc, axis=0)) > 0.5, axis=1)):
            ok[max(j - SWITCH_GUARD, 0) : j + SWITCH_GUARD + 1] = False
    assert np.max(np.abs(inv.zmp - wb.zmp)[ok]) < ZMP_SMOOTH_TOL_M


def test_support_yaw_moment_matches_multibody(compared):
    p, inv, wb = compared
    ss = p.support != DOUBLE
    a = _support_ankle(p)
    mz_mj = inv.moment_about(a)[ss, 2]
    mz_mb = wb.moment_about(a)[ss, 2]
    assert np.max(np.abs(mz_mj - mz_mb)) < MZ_TOL_REL * np.max(np.abs(mz_mb))


def test_force_matches_multibody(compared):
    _, inv, wb = compared
    # the same weight (standing still at the start), the same mean force (the two finite
    # differences of different quantities agree to O(dt²)), the dynamic part within the
    # one-sample spikes at the swing-acceleration switches (< 0.1 % of m g)
    np.testing.assert_allclose(inv.force[10], wb.force[10], atol=1e-9)
    np.testing.assert_allclose(np.mean(inv.force, axis=0), np.mean(wb.force, axis=0), atol=1e-3)
    assert np.max(np.abs(inv.force - wb.force)) < 1e-3 * 70.0 * 9.81


def test_pads_effect_is_small(compared):
    """The pads' 0.1 kg moves the ZMP by < 1 mm and the yaw moment by < 1 %. Measured on the
    paper's swing (no landing phase): the landing phase brakes the foot's descent at up to
    32 m/s^2, and the pads then move the ZMP by up to 1.4 mm for those 30 ms."""
    p0, _, _ = compared
    cfg = p0.config.with_overrides({"gait.landing_time": 0, "gait.cycle": 0.528})
    p = plan(cfg, case=p0.case)
    inv = inverse_dynamics(p, include_pads=False)
    with_pads = inverse_dynamics(p, include_pads=True)
    ss = p.support != DOUBLE
    assert np.mean(with_pads.force[:, 2] - inv.force[:, 2]) == pytest.approx(0.1 * 9.81, rel=0.01)
    assert np.max(np.abs(with_pads.zmp - inv.zmp)[ss]) < PADS_ZMP_EFFECT_M
    a = _support_ankle(p)
    d = with_pads.moment_about(a)[ss, 2] - inv.moment_about(a)[ss, 2]
    assert np.max(np.abs(d)) < PADS_MZ_EFFECT_REL * np.max(np.abs(inv.moment_about(a)[ss, 2]))


def test_wrench_dict_api():
    p = plan(load_config(overrides={"gait.steps": 1}), case=1)
    w = inverse_dynamics_wrench(p)
    n = p.t.size
    assert w["force"].shape == (n, 3) and w["moment_origin"].shape == (n, 3)
    assert w["zmp"].shape == (n, 2)
    # standing still at the start: F = m g (with the pads), ZMP at the ankle midpoint
    m_total = p.config.robot.m_total + 0.1
    g = p.config.planner.gravity
    assert w["force"][10] == pytest.approx([0.0, 0.0, m_total * g], abs=1e-9)
    # ZMP of the standing robot: the multibody one (lumped: 4.1 mm ahead of the ankles, the
    # trunk's mass centre), midway between the feet in y
    wb = whole_body(p.config, p.pelvis, p.q, p.dt)
    assert w["zmp"][10] == pytest.approx(wb.zmp[10], abs=1e-4)
    assert w["zmp"][10, 1] == pytest.approx(
        0.5 * (p.ankle_left[10, 1] + p.ankle_right[10, 1]), abs=1e-9
    )


def test_free_joint_convention():
    """Free-joint rows: force in the world frame, torque about the body origin in the body's
    frame. Map a known world wrench at a point of the foot with mj_applyFT on a rotated,
    displaced trunk and convert back."""
    cfg = load_config()
    m = build_model(cfg)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(3)
    d.qpos[:3] = [0.3, -0.2, 0.8]
    quat = rng.normal(size=4)
    d.qpos[3:7] = quat / np.linalg.norm(quat)
    for nm in JOINT_NAMES:
        d.qpos[m.jnt_qposadr[m.joint(nm).id]] = rng.uniform(-0.3, 0.3)
    mujoco.mj_forward(m, d)
    f = rng.normal(size=3) * 50
    t = rng.normal(size=3) * 10
    body = m.body("left_foot").id
    point = d.xpos[body] + np.array([0.05, 0.02, -0.1])
    qfrc = np.zeros(m.nv)
    mujoco.mj_applyFT(m, d, f, t, point, body, qfrc)
    trunk = m.body("trunk").id
    F, M0 = free_joint_wrench_world(qfrc[:6], d.xpos[trunk], d.xmat[trunk].reshape(3, 3))
    np.testing.assert_allclose(F, f, atol=CONVENTION_TOL)
    np.testing.assert_allclose(M0, t + np.cross(point, f), atol=CONVENTION_TOL)
    # ... and the angular rows are not the world-frame torque (the rotation matters)
    M_pelvis_world = t + np.cross(point - d.xpos[trunk], f)
    assert np.max(np.abs(qfrc[3:6] - M_pelvis_world)) > 1e-3


def test_model_is_not_modified():
    cfg = load_config(overrides={"gait.steps": 1})
    p = plan(cfg, case=1)
    m = build_model(cfg)
    flags, mass = m.opt.disableflags, m.body_mass.copy()
    inverse_dynamics(p, m, include_pads=False)
    assert m.opt.disableflags == flags
    np.testing.assert_array_equal(m.body_mass, mass)


def test_feedforward_balances_the_free_joint():
    """The foot wrenches sum to the total floor wrench and τ_ff is finite; standing on both
    feet the load is shared equally and the swing leg gets no floor wrench."""
    p = plan(load_config(overrides={"gait.steps": 2}), case=1)
    inv = inverse_dynamics(p, jacobians=True)
    f, m_a = foot_wrenches(p, inv)
    np.testing.assert_allclose(f.sum(axis=1), inv.force, atol=1e-9)
    m0 = m_a + np.cross(inv.ankle, f)
    np.testing.assert_allclose(m0.sum(axis=1), inv.moment_origin, atol=1e-8)
    np.testing.assert_allclose(f[10, 0], f[10, 1], rtol=1e-6)
    ss_left = p.support == LEFT
    assert np.all(f[ss_left, 1] == 0.0) and np.all(m_a[ss_left, 1] == 0.0)
    tau = feedforward_torques(p)
    assert tau.shape == (p.t.size, 12) and np.all(np.isfinite(tau))
    # knees and hip pitches carry the weight: tens of N*m at most for this robot
    assert 1.0 < np.max(np.abs(tau)) < 500.0


def test_left_share():
    al = np.array([[0.0, 0.1, 0.1]] * 3)
    ar = np.array([[0.0, -0.1, 0.1]] * 3)
    z = np.array([[0.0, 0.1], [0.05, 0.0], [0.0, -0.3]])
    np.testing.assert_allclose(left_share(z, al, ar), [1.0, 0.5, 0.0])
