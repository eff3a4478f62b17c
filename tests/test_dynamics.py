"""The controller's pinocchio model (antislip.sim.dynamics) against the simulator's MuJoCo model."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from antislip import load_config
from antislip.kinematics import JOINT_NAMES
from antislip.robot_model import robot_parameters
from antislip.sim.dynamics import robot_dynamics
from antislip.sim.model import build_model, posture_qpos

# float64 rounding of the MJCF's printed numbers: MuJoCo writes %g-style values (measured
# 5e-9 m on the G1; 1e-16 m on the Table 1 robot, built in code)
FK_TOL_M = 1e-7


def _leg_names(cfg):
    if cfg.robot.description is None:
        return JOINT_NAMES
    p = robot_parameters(cfg.robot)
    return tuple(p.leg_joints["left"]) + tuple(p.leg_joints["right"])


@pytest.mark.parametrize("config", [None, "examples/g1.yaml"])
def test_pinocchio_model_is_the_simulated_robot(config):
    cfg = load_config(config)
    names = _leg_names(cfg)
    dyn = robot_dynamics(cfg, names)
    mj = build_model(cfg)
    d = mujoco.MjData(mj)
    d.qpos[:] = posture_qpos(mj)
    R = pin.rpy.rpyToMatrix(0.1, -0.2, 0.3)
    p = np.array([0.1, 0.2, 0.9])
    qj = np.random.default_rng(0).uniform(-0.3, 0.3, len(dyn.joints))
    quat = pin.Quaternion(R)
    d.qpos[:7] = [*p, quat.w, quat.x, quat.y, quat.z]
    for n, v in zip(dyn.joints, qj, strict=True):
        d.qpos[mj.jnt_qposadr[mj.joint(n).id]] = v
    mujoco.mj_forward(mj, d)
    q = dyn.configuration(p, R, qj)
    pin.framesForwardKinematics(dyn.model, dyn.data, q)
    for side, f in zip(("left", "right"), dyn.foot_frames, strict=True):
        site = d.site(f"{side}_ankle")
        np.testing.assert_allclose(dyn.data.oMf[f].translation, site.xpos, atol=FK_TOL_M)
        np.testing.assert_allclose(dyn.data.oMf[f].rotation, site.xmat.reshape(3, 3), atol=1e-7)
    np.testing.assert_allclose(
        pin.centerOfMass(dyn.model, dyn.data, q), d.subtree_com[1], atol=FK_TOL_M
    )
    # the MJCF prints masses to 6-7 significant digits: 1e-6 kg of 33 kg measured on the G1
    assert dyn.mass_kg == pytest.approx(float(mj.body_subtreemass[1]), rel=1e-7)
    assert dyn.joints[: len(names)] == tuple(names) and dyn.model.nv == 6 + len(dyn.joints)


def test_pinocchio_mass_matrix_is_mujocos():
    """M(q) of the reduced model against MuJoCo's on the unlocked joints (the pads' 2 g masses,
    locked on the feet, are the difference: measured 7e-7 kg*m^2)."""
    cfg = load_config()
    dyn = robot_dynamics(cfg, JOINT_NAMES)
    mj = build_model(cfg)
    d = mujoco.MjData(mj)
    d.qpos[:] = posture_qpos(mj)
    qj = np.random.default_rng(0).uniform(-0.3, 0.3, 12)
    d.qpos[:7] = [0.0, 0.0, 0.8, 1.0, 0.0, 0.0, 0.0]
    dofs = []
    for n, v in zip(dyn.joints, qj, strict=True):
        d.qpos[mj.jnt_qposadr[mj.joint(n).id]] = v
        dofs.append(mj.jnt_dofadr[mj.joint(n).id])
    mujoco.mj_forward(mj, d)
    full = np.zeros((mj.nv, mj.nv))
    mujoco.mj_fullM(mj, d, full)
    idx = np.r_[0:6, dofs]
    q = dyn.configuration(np.array([0.0, 0.0, 0.8]), np.eye(3), qj)
    pin.crba(dyn.model, dyn.data, q)
    M = np.triu(dyn.data.M)
    M = M + np.triu(M, 1).T
    perm = np.r_[0:6, dyn.idx_v]  # the armature is in both (sim.armature)
    np.testing.assert_allclose(M[np.ix_(perm, perm)], full[np.ix_(idx, idx)], atol=2e-6)
