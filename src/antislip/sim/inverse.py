"""Inverse dynamics of a plan in MuJoCo: the floor wrench it needs, and joint feed-forward.

Kinematic replay
----------------
Every sample of the plan becomes a MuJoCo state: the free joint at ``plan.pelvis`` with the
identity orientation (the planned trunk is upright; on a turning walk turned by the plan's
trunk yaw, ``plan.yaw[:, 2]``, with its rate and acceleration about z), the hinges at
``plan.q``, the pad slide joints at 0 (their rest position). Velocities and accelerations are
the finite differences of :mod:`antislip.multibody`: central first differences
``(x[k+1] − x[k−1]) / 2dt`` and second differences ``(x[k+1] − 2x[k] + x[k−1]) / dt²``, zero
at the first and last sample (the plan stands still there). The trunk's angular velocity and
acceleration are 0 (on a turning walk, its yaw rate's). With ``robot.waist_yaw`` and a plan
that moves the upper body (``plan.waist``), the ``waist_yaw`` hinge follows ``plan.waist`` with
the same differences (the plan's ``waist_acc`` is not read: the replay is one consistent set of
differences), so the legs' feed-forward and the floor wrench carry the upper body's turn, and
the waist's own row of ``qfrc_inverse`` is its servo's feed-forward (nothing touches the upper
body); without ``plan.waist`` the hinge stays at 0.

``mujoco.mj_inverse`` with the constraint solver disabled (``mjDSBL_CONSTRAINT``: no contacts,
no joint limits) then gives ``qfrc_inverse`` = M(q)q̈ + c(q, q̇) − qfrc_passive, the generalised
force that produces the motion with nothing touching the robot. With the model's discrete
integrator and its servos enabled, the hinge rows also hold the servos' implicit terms, which
the simulated servo must supply too (at the hip yaw of the fastest turn in place they are most
of its torque: README, "Turning"). Its free-joint rows are the total
wrench the floor must supply.

MuJoCo's free-joint convention (checked in ``tests/test_inverse.py`` by mapping a known world
wrench with ``mj_applyFT``): rows 0–2 are the force in the **world** frame; rows 3–5 are the
torque about the **body origin** (the pelvis), in the **body's local** frame. So

    F = qfrc[0:3],   M_pelvis = R_trunk · qfrc[3:6],   M_0 = M_pelvis + p_pelvis × F

(R_trunk = I in the replay, but the conversion is written out). The whole-body ZMP on the floor
(z = 0) is ``p_x = −M_0,y / F_z``, ``p_y = M_0,x / F_z`` and the moment about a point P is
``M_0 − P × F``, as in :class:`antislip.multibody.WholeBody`.

The MuJoCo robot carries 5 × 5 pads of 2 g per sole (0.1 kg in all) that the planner's model
does not have; ``include_pads=False`` gives the pads zero mass and inertia (a copy of the model)
for a like-for-like comparison with :func:`antislip.multibody.whole_body`.

Joint feed-forward (deflection compensation)
--------------------------------------------
For ``sim.feedforward: inverse_dynamics`` the joint torques the planned motion needs with the
floor supplying the wrench above:

    τ_ff = qfrc_inverse[hinges] − Σ_feet J_footᵀ w_foot,

with J_foot the 6 × nv Jacobian (translation and rotation) of the ankle site and w_foot the floor
wrench on that foot, force and moment about the ankle. In single support the support foot takes
the whole wrench. In double support the force is split by the position of the ZMP along the line
between the ankles: with p_line = the ZMP's projection on that line,
α = |p_line − a_R| / |a_L − a_R| (clipped to [0, 1]) goes to the left foot and 1 − α to the
right, and each foot's share acts at its ankle's floor point shifted by (p − p_line), with the
same share of the yaw moment about p. The shifted points average (weights α, 1 − α) to p, so
the two foot wrenches sum to the total exactly (the swing foot's free-joint residual is zero).
The ZMP used is the inverse-dynamics ZMP of the planned motion, i.e. the floor wrench the motion
really needs (it equals the plan's reference ZMP when the planner's model is exact; with the
three-mass planner on the ``distributed`` robot they differ by up to ~0.1 m, and only the
inverse-dynamics ZMP makes the feet's wrenches add up to the required total).

Optionally (``feedforward(..., pads=True)``) the known compression of the sole pads under the
planned foot loads is compensated too, by lengthening each loaded leg by that compression.

This is open loop: it uses the plan and the model only, never the robot's measured state.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from ..footsteps import DOUBLE, LEFT, RIGHT
from ..planner import GaitPlan
from .model import SIDES, WAIST_JOINT, build_model, has_waist, posture_qpos, trunk_body_name

__all__ = [
    "InverseDynamics",
    "inverse_dynamics",
    "inverse_dynamics_wrench",
    "feedforward_torques",
    "feedforward",
    "FeedForward",
    "foot_wrenches",
    "pad_stiffness_per_foot",
    "free_joint_wrench_world",
    "replay_states",
    "left_share",
]


def _first_difference(x: np.ndarray, dt: float) -> np.ndarray:
    v = np.zeros_like(x)
    v[1:-1] = (x[2:] - x[:-2]) / (2.0 * dt)
    return v


def _second_difference(x: np.ndarray, dt: float) -> np.ndarray:
    a = np.zeros_like(x)
    a[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (dt * dt)
    return a


def _pad_bodies(model: mujoco.MjModel) -> np.ndarray:
    slides = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE)
    return np.unique(model.jnt_bodyid[slides])


def replay_states(
    plan: GaitPlan, model: mujoco.MjModel
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """qpos (N, nq), qvel (N, nv), qacc (N, nv) of the kinematic replay (module docstring)."""
    dt = float(plan.dt)
    q = np.asarray(plan.q, dtype=float)
    pel = np.asarray(plan.pelvis, dtype=float)
    n = q.shape[0]
    jid = [model.joint(nm).id for nm in plan.joint_names]
    qadr = model.jnt_qposadr[jid]
    vadr = model.jnt_dofadr[jid]
    root = model.joint("root").id
    q0, v0 = int(model.jnt_qposadr[root]), int(model.jnt_dofadr[root])
    qpos = np.tile(posture_qpos(model), (n, 1))  # pads at their rest position 0
    qpos[:, q0 : q0 + 3] = pel
    qpos[:, q0 + 3 : q0 + 7] = (1.0, 0.0, 0.0, 0.0)
    qpos[:, qadr] = q
    qvel = np.zeros((n, model.nv))
    qacc = np.zeros((n, model.nv))
    qvel[:, v0 : v0 + 3] = _first_difference(pel, dt)
    qacc[:, v0 : v0 + 3] = _second_difference(pel, dt)
    if plan.yaw is not None:  # a turning walk: the trunk turns about z (local z = world z)
        yaw = np.asarray(plan.yaw[:, 2], dtype=float)
        qpos[:, q0 + 3] = np.cos(0.5 * yaw)
        qpos[:, q0 + 6] = np.sin(0.5 * yaw)
        qvel[:, v0 + 5] = _first_difference(yaw, dt)
        qacc[:, v0 + 5] = _second_difference(yaw, dt)
    qvel[:, vadr] = _first_difference(q, dt)
    qacc[:, vadr] = _second_difference(q, dt)
    if plan.waist is not None and has_waist(model):  # the upper body turns about the pelvis
        w = model.joint(WAIST_JOINT).id
        phi = np.asarray(plan.waist, dtype=float)
        if phi.shape != (n,):
            raise ValueError(f"plan.waist must be ({n},), got {phi.shape}")
        qpos[:, model.jnt_qposadr[w]] = phi
        qvel[:, model.jnt_dofadr[w]] = _first_difference(phi, dt)
        qacc[:, model.jnt_dofadr[w]] = _second_difference(phi, dt)
    return qpos, qvel, qacc


def free_joint_wrench_world(
    qfrc_free: np.ndarray, origin: np.ndarray, R: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World force and moment about the world origin of free-joint generalised forces.

    Args:
        qfrc_free: (..., 6) free-joint rows (force in the world frame, torque about the body
            origin in the body frame).
        origin: (..., 3) body frame origin in the world, m.
        R: (..., 3, 3) body orientation (local to world).

    Returns:
        F (..., 3) in N and M_0 (..., 3) in N*m.
    """
    F = qfrc_free[..., :3]
    M_body = np.einsum("...ij,...j->...i", R, qfrc_free[..., 3:6])
    return F, M_body + np.cross(origin, F)


def left_share(zmp: np.ndarray, ankle_left: np.ndarray, ankle_right: np.ndarray) -> np.ndarray:
    """α (N,): the left foot's share of the floor force, by the ZMP's position along the line
    from the right ankle to the left one (floor plane), clipped to [0, 1]."""
    d = ankle_left[:, :2] - ankle_right[:, :2]
    rel = zmp - ankle_right[:, :2]
    return np.clip(np.sum(rel * d, axis=1) / np.maximum(np.sum(d * d, axis=1), 1e-12), 0.0, 1.0)


@dataclass(frozen=True)
class InverseDynamics:
    """Floor wrench and joint forces of a plan's kinematic replay in MuJoCo.

    Attributes:
        force: (N, 3) total floor force, world, N.
        moment_origin: (N, 3) floor moment about the world origin, N*m.
        zmp: (N, 2) whole-body ZMP on the floor, m.
        qfrc_joints: (N, 12) ``qfrc_inverse`` of the hinges (``plan.joint_names`` order), N*m.
        ankle: (N, 2, 3) ankle sites (left, right) in the replay, m.
        jac: (N, 2, 6, 6) per foot, the ankle site's [translation; rotation] Jacobian over that
            leg's six hinges (``plan.joint_names[6i:6i+6]``); None unless requested.
        qfrc_waist: (N,) ``qfrc_inverse`` of the waist yaw hinge (``robot.waist_yaw``), N*m:
            the waist servo's feed-forward (no contact above the waist); None without a waist.
    """

    force: np.ndarray
    moment_origin: np.ndarray
    zmp: np.ndarray
    qfrc_joints: np.ndarray
    ankle: np.ndarray
    jac: np.ndarray | None = None
    qfrc_waist: np.ndarray | None = None

    def moment_about(self, p_world: np.ndarray) -> np.ndarray:
        """M_P = M_0 − P × F, (N, 3), N*m."""
        return self.moment_origin - np.cross(np.asarray(p_world, dtype=float), self.force)


def inverse_dynamics(
    plan: GaitPlan,
    model: mujoco.MjModel | None = None,
    *,
    include_pads: bool = True,
    jacobians: bool = False,
) -> InverseDynamics:
    """``mj_inverse`` of the plan's kinematic replay without constraints (module docstring).

    Args:
        plan: the gait plan.
        model: the robot (default ``build_model(plan.config)``); not modified (a copy is used).
        include_pads: keep the pads' 0.1 kg (False: massless pads, as the planner's model).
        jacobians: also return the ankle Jacobians (for :func:`feedforward_torques`).
    """
    m = build_model(plan.config) if model is None else model
    m = _copy_model(m)
    m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
    if not include_pads:
        pads = _pad_bodies(m)
        m.body_mass[pads] = 0.0
        m.body_inertia[pads] = 0.0
        # Keep M(q) regular (mj_inverse factorises it): the pad dofs have q̈ = 0, so an
        # armature on them changes no generalised force.
        slide_dofs = m.jnt_dofadr[m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE]
        m.dof_armature[slide_dofs] = np.maximum(m.dof_armature[slide_dofs], 1e-3)
    d = mujoco.MjData(m)
    qpos, qvel, qacc = replay_states(plan, m)
    n = qpos.shape[0]
    root = m.joint("root").id
    v0 = int(m.jnt_dofadr[root])
    trunk = m.body(trunk_body_name()).id
    vadr = m.jnt_dofadr[[m.joint(nm).id for nm in plan.joint_names]]
    sites = [m.site(f"{s}_ankle").id for s in SIDES]
    qfrc = np.empty((n, m.nv))
    xmat = np.empty((n, 9))
    xpos = np.empty((n, 3))
    ankle = np.empty((n, 2, 3))
    jac = np.empty((n, 2, 6, 6)) if jacobians else None
    jp = np.zeros((3, m.nv))
    jr = np.zeros((3, m.nv))
    leg_cols = [vadr[6 * i : 6 * i + 6] for i in (0, 1)]
    for k in range(n):
        d.qpos[:] = qpos[k]
        d.qvel[:] = qvel[k]
        d.qacc[:] = qacc[k]
        mujoco.mj_inverse(m, d)
        qfrc[k] = d.qfrc_inverse
        xmat[k] = d.xmat[trunk]
        xpos[k] = d.xpos[trunk]
        for i, sid in enumerate(sites):
            ankle[k, i] = d.site_xpos[sid]
            if jac is not None:
                mujoco.mj_jacSite(m, d, jp, jr, sid)
                jac[k, i, :3] = jp[:, leg_cols[i]]
                jac[k, i, 3:] = jr[:, leg_cols[i]]
    F, M0 = free_joint_wrench_world(qfrc[:, v0 : v0 + 6], xpos, xmat.reshape(n, 3, 3))
    zmp = np.column_stack([-M0[:, 1] / F[:, 2], M0[:, 0] / F[:, 2]])
    waist = qfrc[:, int(m.jnt_dofadr[m.joint(WAIST_JOINT).id])].copy() if has_waist(m) else None
    return InverseDynamics(
        force=F,
        moment_origin=M0,
        zmp=zmp,
        qfrc_joints=qfrc[:, vadr],
        ankle=ankle,
        jac=jac,
        qfrc_waist=waist,
    )


def inverse_dynamics_wrench(plan: GaitPlan, *, include_pads: bool = True) -> dict[str, np.ndarray]:
    """``dict(force (N, 3), moment_origin (N, 3), zmp (N, 2))`` of :func:`inverse_dynamics`."""
    r = inverse_dynamics(plan, include_pads=include_pads)
    return {"force": r.force, "moment_origin": r.moment_origin, "zmp": r.zmp}


def foot_wrenches(plan: GaitPlan, inv: InverseDynamics) -> tuple[np.ndarray, np.ndarray]:
    """Floor force (N, 2, 3) and moment about each ankle site (N, 2, 3) per foot (left, right):
    the whole wrench on the support foot in single support, split in double support (module
    docstring). The two always sum to the total wrench."""
    F, M0, p = inv.force, inv.moment_origin, inv.zmp
    n = F.shape[0]
    a = inv.ankle
    sup = np.asarray(plan.support)
    alpha = np.where(sup == LEFT, 1.0, np.where(sup == RIGHT, 0.0, 0.5))
    ds = sup == DOUBLE
    alpha[ds] = left_share(p[ds], a[ds, 0], a[ds, 1])
    share = np.stack([alpha, 1.0 - alpha], axis=1)  # (N, 2)
    # Moment about the ZMP (on the floor): only its z part is non-zero, by definition of p.
    P = np.column_stack([p, np.zeros(n)])
    Mp = M0 - np.cross(P, F)
    # Foot force points: ankle floor points shifted so that their weighted mean is p.
    a_floor = a.copy()
    a_floor[..., 2] = 0.0
    p_line = share[:, 0, None] * a_floor[:, 0] + share[:, 1, None] * a_floor[:, 1]
    c = a_floor + (P - p_line)[:, None, :]
    f = share[..., None] * F[:, None, :]
    m_c = share[..., None] * Mp[:, None, :]  # the share of the free moment about its point
    # In single support use the exact total wrench (no reliance on the ZMP: F_z may be small).
    for code, i in ((LEFT, 0), (RIGHT, 1)):
        s = sup == code
        c[s, i] = 0.0
        m_c[s, i] = M0[s]
    m_ankle = m_c + np.cross(c - a, f)
    return f, m_ankle


@dataclass(frozen=True)
class FeedForward:
    """What :func:`feedforward` computes from a plan, all (N, ...) at the plan's samples.

    Attributes:
        tau: (N, 12) joint torques the planned motion needs, N*m.
        dq_pads: (N, 12) joint offsets that lengthen each loaded leg by its pads' planned
            compression, rad (zeros unless requested).
        delta: (N, 2) that compression per foot, m.
        jac: (N, 2, 6, 6) each ankle's [translation; rotation] Jacobian over its leg's hinges
            at the planned configuration (world frame, trunk fixed).
        tau_waist: (N,) the waist yaw servo's torque, N*m (``InverseDynamics.qfrc_waist``:
            nothing touches the upper body); None without a waist.
    """

    tau: np.ndarray
    dq_pads: np.ndarray
    delta: np.ndarray
    jac: np.ndarray
    tau_waist: np.ndarray | None = None


def feedforward_torques(plan: GaitPlan, model: mujoco.MjModel | None = None) -> np.ndarray:
    """τ_ff (N, 12), N*m, in ``plan.joint_names`` order (module docstring).

    ``model`` is the robot to compensate (default ``build_model(plan.config)``; the pads' mass
    is kept, as the simulated robot has it)."""
    return feedforward(plan, model).tau


def pad_stiffness_per_foot(model: mujoco.MjModel) -> float:
    """Total vertical stiffness of one foot's pads (springs in parallel), N/m."""
    slides = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE)
    return float(np.sum(model.jnt_stiffness[slides])) / 2.0


def feedforward(
    plan: GaitPlan, model: mujoco.MjModel | None = None, *, pads: bool = False
) -> FeedForward:
    """τ_ff (N, 12) and, with ``pads``, the pad-compression compensation of the joint targets.

    Pad compensation: foot i carries the planned normal force f_z,i (:func:`foot_wrenches`), so
    its pads compress δ_i = f_z,i / K_foot (K_foot from the model). The leg is lengthened by δ_i
    (ankle lowered by δ_i relative to the pelvis, orientation kept):
    Δq_i = J_i⁻¹ (0, 0, −δ_i, 0, 0, 0) with J_i the ankle's 6 × 6 Jacobian over the leg's
    hinges. Zero for a swing foot; it follows the load share in double support.

    Returns:
        :class:`FeedForward`: tau (N, 12) N*m, dq_pads (N, 12) rad (zeros without ``pads``),
        delta (N, 2) m and the ankle Jacobians.
    """
    inv = inverse_dynamics(plan, model, include_pads=True, jacobians=True)
    f, m_a = foot_wrenches(plan, inv)
    w = np.concatenate([f, m_a], axis=2)  # (N, 2, 6)
    jtw = np.einsum("nfij,nfi->nfj", inv.jac, w)  # (N, 2, 6): J_footᵀ w per leg
    tau = inv.qfrc_joints - jtw.reshape(-1, 12)
    n = tau.shape[0]
    dq = np.zeros((n, 12))
    delta = np.zeros((n, 2))
    if pads:
        m = build_model(plan.config) if model is None else model
        delta = np.maximum(f[:, :, 2], 0.0) / pad_stiffness_per_foot(m)
        dx = np.zeros((n, 2, 6, 1))
        dx[:, :, 2, 0] = -delta
        dq = np.linalg.solve(inv.jac, dx)[..., 0].reshape(n, 12)
    return FeedForward(tau=tau, dq_pads=dq, delta=delta, jac=inv.jac, tau_waist=inv.qfrc_waist)


def _copy_model(m: mujoco.MjModel) -> mujoco.MjModel:
    import copy

    return copy.copy(m)
