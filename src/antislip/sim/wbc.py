"""The torque-level whole-body controller (``sim.control: wbc``): one QP per control step.

At every control step the controller reads the robot's sensors only (IMU, ankle F/T,
encoders; the floating base from :mod:`antislip.sim.estimator`), updates pinocchio's rigid-body
model of the same robot (:mod:`antislip.sim.dynamics`) and solves one quadratic program for the
joint accelerations q̈ (nv) and the floor forces f_i (world frame) at the vertices of each
stance sole's contact polygon. The joint torques follow from the dynamics and go to the torque
drives (``sim.actuation: torque``).

Constraints (hard)
------------------
- floating-base dynamics, the 6 unactuated rows of M q̈ + h = Sᵀτ + Σ J_iᵀ f_i;
- each stance foot fixed: J_foot q̈ + J̇_foot v = −k_c v_foot (6 rows, k_c damps drift);
- friction: each vertex force in the pyramid inscribed in the cone of the plan's μ_d
  (``ground.mu_design``), |f_x|, |f_y| ≤ μ_d f_z/√2, and f_z ≥ ``contact_force_min_n``;
  vertex forces with f_z ≥ 0 put the CoP inside the polygon;
- **the yaw limit** (``sim.wbc.yaw_limit``): each stance sole's yaw moment about its ankle's
  vertical axis, M_z = Σ (r_i × f_i)_z (r_i from the ankle), within the limit of the plan's
  friction model at the sole's current normal force N = Σ f_iz:
  ``moment_only``: |M_z| ≤ T_fcri = μ_d N r̄ (Eqs. 10-12, r̄ about the ankle: the planner's
  limit, now a control constraint); ``limit_surface``: the octahedron
  |F_x|/(μ_d N) + |F_y|/(μ_d N) + |M_z|/(μ_d N r̄) ≤ 1 (8 facets), a convex inner
  approximation of the coupled force-moment limit (the ellipsoid of
  :func:`antislip.limit_surface.ellipse_yaw_moment`);
- every actuated joint's torque τ = M_a q̈ + h_a − Σ J_{i,a}ᵀ f_i within the drive's
  torque-speed limit at the measured speed (:func:`antislip.sim.plant.torque_speed_bounds`);
- a foot's normal force, over the double support before its lift-off, below a bound that
  falls linearly from 1.5 m g to 0 (:attr:`WbcReference.unload`): the load has left it when
  it lifts.

Tasks (weighted least squares; gains are accelerations per metre or radian, ``sim.wbc``)
---------------------------------------------------------------------------------------
- **CoM: the DCM law** (Englsberger et al. 2015, with an integral term as in Caron et al.
  2019's LIPM walking controller). With ω = √(g/z_c) of the plan's CoM height,
  ξ = c + ċ/ω, e = ξ − ξ_ref: p_d = p_ref + (1 + k) e + k_i ∫e dt and c̈_xy = ω²(c − p_d),
  so that ė = −kω e. c_ref is the plan's whole-body CoM (pinocchio's forward kinematics of the
  plan's pelvis and joints), p_ref = c_ref − c̈_ref/ω² its LIPM ZMP;
- the pelvis height by a PD (not the CoM's: a lagging swing leg would have the QP lift the
  pelvis to put the CoM where the planned leg would have it);
- the swing foot's pose (position and orientation PD on the plan's ankle);
- the trunk's orientation (upright, the plan's trunk yaw);
- the posture: the plan's joint angles (low weight: it fixes the null space);
- the centroidal angular momentum about z, driven to zero (ḣ_z = −k_L h_z): the legs'
  yaw reaction goes to the trunk and any waist instead of the soles, within the yaw bound;
- small regularisation of q̈ and of f (scaled by m g).

Contacts follow the plan's support phases; a foot the plan puts down becomes a contact when
its F/T sensor reads its load (the estimator's contact flag), and stays a swing foot until
then, descending below its planned landing at ``sim.stabilizer.landing_speed`` (up to
``landing_depth_max``); a swing foot loaded within 50 ms of its planned touchdown is a contact
at once. The QP runs every ``sim.wbc.qp_every`` control steps (2: 500 Hz), the torques held
between.

Solver: DAQP (Arnström, Bemporad & Axehill 2022), a dual active-set solver for small dense
QPs: it returns the exact solution of the active set, in a few tens of microseconds on these
problems of ~40 variables and ~80 constraints, and it is deterministic. proxsuite 0.8.0, tried
first, returned solutions that differed in the last bits between runs for bit-identical inputs,
and the closed loop amplifies such bits: reruns were not reproducible.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import daqp
import numpy as np
import pinocchio as pin

from ..config import Config
from ..planner import GaitPlan
from .dynamics import RobotDynamics
from .estimator import StateEstimator
from .plant import torque_speed_bounds
from .sensors import SensorReading

__all__ = [
    "WholeBodyController",
    "WbcReference",
    "wbc_reference",
    "wbc_metrics",
    "YAW_ACTIVE_FRACTION",
]

#: a yaw bound counts as active when |M_z| reaches this fraction of it
YAW_ACTIVE_FRACTION = 0.99
_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_INF = 1e20
_VEL_FILTER_S = 0.002  # [s] low-pass of the encoders' finite-difference speeds
_UNLOAD_N_PER_WEIGHT = 1.5  # the unloading bound at the start of a double support, in m g
_CONTACT_DAMPING = 0.0  # [1/s] k_c of the stance feet's acceleration constraint (0: the pads damp)
_REG_QDD = 1e-6
_QP_ITER_LIMIT = 1000
_EARLY_S = 0.05  # [s] a swing foot loaded this close to its planned touchdown is a contact


@dataclass(frozen=True)
class WbcReference:
    """The plan's references for the whole-body controller, per plan sample (N).

    Attributes:
        q: (N, n) the actuated joints' angles (``RobotDynamics.joints``), rad; qd, qdd their
            rates.
        R_base: (N, 3, 3) the trunk's orientation (upright, the plan's trunk yaw).
        com, com_vel, com_acc: (N, 3) the whole-body CoM of the plan, m, m/s, m/s².
        foot_pos, foot_vel, foot_acc: (N, 2, 3) the ankles (left, right), m, m/s, m/s².
        foot_R: (N, 2, 3, 3) the feet's orientations.
        omega: the pendulum rate √(g/z_c) of the plan's mean CoM height, 1/s.
        zmp: (N, 2) the LIPM ZMP of ``com``, c_xy − c̈_xy/ω², m.
        support: (N,) the plan's support phase (0 double, 1 left, 2 right).
        pelvis_z, pelvis_vel, pelvis_acc: (N,) the plan's pelvis height, m, and its rates.
        down: (N, 2) whether the plan has each foot down.
        until_down: (N, 2) samples until a swing foot's planned touchdown (0 when down).
        unload: (N, 2) the share of 1.5 m g that a foot may carry: 1, but over a double
            support that ends with the foot's lift-off, falling linearly to 0 at it, so that
            the load has left the foot when it lifts.
    """

    q: np.ndarray
    qd: np.ndarray
    qdd: np.ndarray
    R_base: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    foot_pos: np.ndarray
    foot_vel: np.ndarray
    foot_acc: np.ndarray
    foot_R: np.ndarray
    omega: float
    zmp: np.ndarray
    support: np.ndarray
    down: np.ndarray
    until_down: np.ndarray
    unload: np.ndarray
    pelvis_z: np.ndarray
    pelvis_vel: np.ndarray
    pelvis_acc: np.ndarray


def _rate(x: np.ndarray, dt: float) -> np.ndarray:
    return np.gradient(x, dt, axis=0) if x.shape[0] > 2 else np.zeros_like(x)


def wbc_reference(plan: GaitPlan, dyn: RobotDynamics, gravity: float) -> WbcReference:
    """The references of :class:`WbcReference` by pinocchio's forward kinematics of every
    plan sample (setup; rates by central differences)."""
    n = plan.t.size
    q = np.asarray(plan.q, dtype=float)
    if len(dyn.joints) > q.shape[1]:
        w = np.zeros(n) if plan.waist is None else np.asarray(plan.waist, dtype=float)
        q = np.column_stack([q, w])
    yaw = np.zeros(n) if plan.yaw is None else np.asarray(plan.yaw, dtype=float)[:, 2]
    c, s = np.cos(yaw), np.sin(yaw)
    R = np.zeros((n, 3, 3))
    R[:, 0, 0], R[:, 0, 1], R[:, 1, 0], R[:, 1, 1], R[:, 2, 2] = c, -s, s, c, 1.0
    model, data = dyn.model, dyn.data
    com = np.empty((n, 3))
    foot_p = np.empty((n, 2, 3))
    foot_R = np.empty((n, 2, 3, 3))
    pel = np.asarray(plan.pelvis, dtype=float)
    for j in range(n):  # pinocchio's FK is per configuration
        qq = dyn.configuration(pel[j], R[j], q[j])
        com[j] = pin.centerOfMass(model, data, qq, False)
        pin.updateFramePlacements(model, data)
        for i, f in enumerate(dyn.foot_frames):
            M = data.oMf[f]
            foot_p[j, i] = M.translation
            foot_R[j, i] = M.rotation
    dt = float(plan.dt)
    sup = np.asarray(plan.support, dtype=int)
    down = np.column_stack([np.isin(sup, (0, 1)), np.isin(sup, (0, 2))])
    until = np.zeros((n, 2), dtype=int)  # samples until each swing foot's planned touchdown
    for i in (0, 1):
        nxt = np.where(down[:, i], np.arange(n), n)
        nxt = np.minimum.accumulate(nxt[::-1])[::-1]
        until[:, i] = np.where(down[:, i], 0, nxt - np.arange(n))
    unload = np.ones((n, 2))  # the share of its load a foot may keep before its lift-off
    for i in (0, 1):
        for k_off in np.flatnonzero(down[:-1, i] & ~down[1:, i]) + 1:  # lift-offs
            k_on = k_off
            while k_on > 0 and sup[k_on - 1] == 0:  # back to the start of the double support
                k_on -= 1
            if k_off > k_on:
                unload[k_on:k_off, i] = np.linspace(1.0, 0.0, k_off - k_on, endpoint=False)
    pz = pel[:, 2]
    pz_vel = _rate(pz, dt)
    com_vel = _rate(com, dt)
    com_acc = _rate(com_vel, dt)
    omega = math.sqrt(gravity / float(np.mean(com[:, 2])))
    foot_vel = _rate(foot_p, dt)
    qd = _rate(q, dt)
    return WbcReference(
        q=q,
        qd=qd,
        qdd=_rate(qd, dt),
        R_base=R,
        com=com,
        com_vel=com_vel,
        com_acc=com_acc,
        foot_pos=foot_p,
        foot_vel=foot_vel,
        foot_acc=_rate(foot_vel, dt),
        foot_R=foot_R,
        omega=omega,
        zmp=com[:, :2] - com_acc[:, :2] / omega**2,
        support=sup,
        down=down,
        until_down=until,
        unload=unload,
        pelvis_z=pz,
        pelvis_vel=pz_vel,
        pelvis_acc=_rate(pz_vel, dt),
    )


def _pd(frequency_hz: float) -> tuple[float, float]:
    """Critically damped PD gains of a natural frequency: (ω_n², 2ω_n)."""
    wn = 2.0 * math.pi * frequency_hz
    return wn * wn, 2.0 * wn


class WholeBodyController:
    """The controller of the module docstring, behind the simulator's controller interface.

    Args:
        plan: the walk.
        cfg: the configuration (``sim.wbc``, ``ground.mu_design``, ``planner.friction_model``).
        dyn: the controller's pinocchio model.
        est: the floating-base estimator.
        sole_polygon: (k, 2) the sole's contact polygon about the left ankle, foot frame, m
            (the right foot's is its mirror image).
        sole_z: the sole plane's height in the ankle frame, m.
        rbar_m: the sole's mean radius about the ankle (Eq. 12), m.
        tau_max, v_max: (n,) the drives' effort (N·m) and speed limit (rad/s), ``dyn.joints``.
        n_max: control steps at most (the log's length).
    """

    name = "wbc"

    def __init__(
        self,
        plan: GaitPlan,
        cfg: Config,
        dyn: RobotDynamics,
        est: StateEstimator,
        sole_polygon: np.ndarray,
        sole_z: float,
        rbar_m: float,
        tau_max: np.ndarray,
        v_max: np.ndarray,
        n_max: int,
    ) -> None:
        w = cfg.sim.wbc
        self.plan = plan
        self.dyn = dyn
        self.est = est
        self.dt = float(plan.dt)
        self.g = float(cfg.planner.gravity)
        self.ref = wbc_reference(plan, dyn, self.g)
        self.n_plan = plan.t.size
        self.mu = float(cfg.ground.mu_design)
        self.mu_p = self.mu / math.sqrt(2.0)
        self.rbar = float(rbar_m)
        self.coupled = cfg.planner.friction_model == "limit_surface"
        self.yaw_limit = bool(w.yaw_limit)
        self.fmin = float(w.contact_force_min_n)
        self.tau_max = np.asarray(tau_max, dtype=float)
        self.v_max = np.asarray(v_max, dtype=float)
        poly = np.asarray(sole_polygon, dtype=float)
        centre = poly.mean(axis=0)
        poly = centre + w.support_scale * (poly - centre)  # where the CoP may go
        vl = np.column_stack([poly, np.full(len(poly), sole_z)])
        vr = vl * np.array([1.0, -1.0, 1.0])
        self.vert = (vl, vr[::-1].copy())  # foot-frame vertices about each ankle
        self.nvert = len(poly)
        self.k_dcm = w.dcm_gain
        self.k_i = w.dcm_integral
        self.kz = _pd(w.com_height_frequency_hz)
        self.ks = _pd(w.swing_frequency_hz)
        self.kt = _pd(w.trunk_frequency_hz)
        self.kq = _pd(w.posture_frequency_hz)
        self.k_L = w.angular_momentum_rate
        self.sw = {
            "com": math.sqrt(w.weight_com),
            "swing": math.sqrt(w.weight_swing),
            "trunk": math.sqrt(w.weight_trunk),
            "posture": math.sqrt(w.weight_posture),
            "L": math.sqrt(w.weight_angular_momentum),
            "f": math.sqrt(w.weight_force) / (dyn.mass_kg * self.g),
        }
        self.every = int(w.qp_every)
        self.weight = dyn.mass_kg * self.g
        nv = dyn.model.nv
        self.nv = nv
        self.na = nv - 6
        # actuated joint order of the commands: dyn.joints (legs in the plan's order, waist)
        self.n_legs = len(plan.joint_names)
        self.contact = [True, True]
        self.late = [0, 0]  # control steps a planned landing has waited for its load
        st = cfg.sim.stabilizer
        self.landing_speed = float(st.landing_speed)
        self.landing_depth = float(st.landing_depth_max)
        self.early = int(round(_EARLY_S / self.dt))
        self._sense: dict[tuple, np.ndarray] = {}
        self._templates: dict[tuple[bool, bool], dict] = {}
        self._tril = np.tril_indices(nv, -1)
        self.iv = dyn.idx_v - 6  # the actuated joints (dyn.joints order) in pinocchio's v
        self.q_prev: np.ndarray | None = None
        self.qd = np.zeros(self.na)
        self.dcm_int = np.zeros(2)
        self.tau = np.zeros(self.na)
        self._k = -1
        self.a0 = np.zeros(nv)
        self.timing = {"estimator": 0.0, "model": 0.0, "qp": 0.0}
        self.qp_failures = 0
        n = n_max
        self._log = {
            "dcm_error": np.zeros((n, 2)),
            "zmp_desired": np.zeros((n, 2)),
            "contact": np.zeros((n, 2), dtype=bool),
            "qp_fz": np.zeros((n, 2)),
            "qp_mz": np.zeros((n, 2)),
            "mz_bound": np.zeros((n, 2)),
            "yaw_bound_active": np.zeros((n, 2), dtype=bool),
            "qp_failed": np.zeros(n, dtype=bool),
            "qp_tick": np.zeros(n, dtype=bool),
            "tau": np.zeros((n, self.na)),
        }
        self.waist_torque: float | None = None

    # ------------------------------------------------------------------ interface
    @property
    def plan_index(self) -> int:
        return min(self._k, self.n_plan - 1)

    @property
    def done(self) -> bool:
        return self._k >= self.n_plan - 1

    def log(self) -> dict[str, np.ndarray]:
        return self._log

    def command(self, k: int, reading: SensorReading, truth=None) -> np.ndarray:
        """The leg joints' torques (plan order) of control step ``k``; the waist's in
        :attr:`waist_torque`."""
        self._k = k
        j = self.plan_index
        t0 = time.perf_counter()
        est = self.est.update(reading, truth)
        q_meas = np.asarray(reading.q_rad, dtype=float)[: self.na]
        if self.q_prev is None:
            self.q_prev = q_meas.copy()
        a = self.dt / (self.dt + _VEL_FILTER_S)
        self.qd += a * ((q_meas - self.q_prev) / self.dt - self.qd)
        self.q_prev = q_meas.copy()
        t1 = time.perf_counter()
        self.timing["estimator"] += t1 - t0
        if k % self.every == 0:
            self._solve(k, j, est, q_meas)
            self._log["qp_tick"][k] = True
        self.waist_torque = float(self.tau[self.n_legs]) if self.na > self.n_legs else None
        self._log["tau"][k] = self.tau
        return self.tau[: self.n_legs]

    # ------------------------------------------------------------------ the QP
    def _contacts(self, j: int, est) -> tuple[bool, bool]:
        """Which feet are contacts of the QP: those the plan puts down once their F/T sensor
        reads the load (a late foot keeps landing, :meth:`_landing`), and a swing foot loaded
        within ``_EARLY_S`` of its planned touchdown (an early landing)."""
        ref = self.ref
        out = []
        for i in (0, 1):
            planned = bool(ref.down[j, i])
            if planned:
                c = self.contact[i] or bool(est.contact[i])
                self.late[i] = 0 if c else self.late[i] + 1
            else:
                c = bool(est.contact[i]) and 0 < ref.until_down[j, i] <= self.early
                self.late[i] = 0
            out.append(c)
        self.contact = out
        return out[0], out[1]

    def _landing(self, i: int) -> tuple[float, float]:
        """A late foot's extra descent below its planned landing, m, and its speed, m/s: it
        keeps descending at ``sim.stabilizer.landing_speed`` up to ``landing_depth_max``."""
        if self.late[i] == 0:
            return 0.0, 0.0
        depth = self.landing_speed * self.late[i] * self.dt
        if depth >= self.landing_depth:
            return self.landing_depth, 0.0
        return depth, self.landing_speed

    def _solve(self, k: int, j: int, est, q_meas: np.ndarray) -> None:
        t0 = time.perf_counter()
        dyn, model, data, ref = self.dyn, self.dyn.model, self.dyn.data, self.ref
        R = np.asarray(est.R_world_base)
        q = dyn.configuration(np.asarray(est.p_world_base), R, q_meas)
        v = dyn.velocity(R, np.asarray(est.v_world_base), np.asarray(est.omega_world), self.qd)
        pin.computeAllTerms(model, data, q, v)
        M = data.M.copy()  # CRBA fills the upper triangle
        M[self._tril] = M.T[self._tril]
        h = data.nle.copy()
        Jcom = data.Jcom.copy()
        com, vcom = data.com[0].copy(), data.vcom[0].copy()
        Ag_z = data.Ag[5].copy()
        h_z = float(data.hg.angular[2])
        pin.updateFramePlacements(model, data)
        J6 = [pin.getFrameJacobian(model, data, f, _LWA) for f in dyn.foot_frames]
        pose = [
            (data.oMf[f].translation.copy(), data.oMf[f].rotation.copy()) for f in dyn.foot_frames
        ]
        J_base = pin.getJointJacobian(model, data, 1, _LWA)
        v_base_z = float(J_base[2] @ v)
        pin.forwardKinematics(model, data, q, v, self.a0)
        drift_base = pin.getClassicalAcceleration(model, data, 1, _LWA).linear
        drift = [
            pin.getFrameClassicalAcceleration(model, data, f, _LWA).vector for f in dyn.foot_frames
        ]
        pin.centerOfMass(model, data, q, v, self.a0)  # its drift: data.acom
        acom = data.acom[0].copy()
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, self.a0)
        dh_z = float(data.dhg.angular[2])
        t1 = time.perf_counter()

        mode = self._contacts(j, est)
        T = self._template(mode)
        feet, nv, na, nvert, n = T["feet"], self.nv, self.na, self.nvert, T["n"]
        nf = n - nv
        # contact points (from the ankle, world) and their Jacobians J_p = J_v − [r]× J_ω
        Jc = np.empty((nf, nv))
        r_all = []
        for b, i in enumerate(feet):
            r = self.vert[i] @ pose[i][1].T
            r_all.append(r)
            Jx, Jy, Jz = J6[i][3], J6[i][4], J6[i][5]
            rx, ry, rz = r[:, 0:1], r[:, 1:2], r[:, 2:3]
            Jp = np.empty((nvert, 3, nv))
            Jp[:, 0] = J6[i][0] - (ry * Jz - rz * Jy)
            Jp[:, 1] = J6[i][1] - (rz * Jx - rx * Jz)
            Jp[:, 2] = J6[i][2] - (rx * Jy - ry * Jx)
            Jc[3 * nvert * b : 3 * nvert * (b + 1)] = Jp.reshape(-1, nv)
        # ---- equalities: floating base, stance feet
        A = T["A"].copy()
        bvec = np.empty(A.shape[0])
        A[:6, :nv] = M[:6]
        A[:6, nv:] = -Jc[:, :6].T
        bvec[:6] = -h[:6]
        for b, i in enumerate(feet):
            A[6 + 6 * b : 12 + 6 * b, :nv] = J6[i]
            bvec[6 + 6 * b : 12 + 6 * b] = -drift[i] - _CONTACT_DAMPING * (J6[i] @ v)
        # ---- inequalities: the template's friction rows; unloading, yaw, torque
        C, lo, hi = T["C"].copy(), T["lo"].copy(), T["hi"].copy()
        for b, i in enumerate(feet):
            r = r_all[b]
            row = T["foot_rows"][b]
            cols = slice(nv + 3 * nvert * b, nv + 3 * nvert * (b + 1))
            mzc = np.zeros((nvert, 3))
            mzc[:, 0], mzc[:, 1] = -r[:, 1], r[:, 0]
            mzc = mzc.ravel()
            hi[row] = ref.unload[j, i] * _UNLOAD_N_PER_WEIGHT * self.weight
            if self.yaw_limit:
                sm = T["yaw_sign"]
                C[row + 1 : row + 1 + sm.size, cols] += sm[:, None] * mzc[None, :] * T["yaw_scale"]
            T["mz"][b][cols] = mzc
        t_lo, t_hi = np.empty(na), np.empty(na)
        iv = self.iv
        t_lo[iv], t_hi[iv] = torque_speed_bounds(self.tau_max, self.v_max, self.qd)
        tr = T["torque_row"]
        C[tr:, :nv] = M[6:]
        C[tr:, nv:] = -Jc[:, 6:].T
        lo[tr:] = t_lo - h[6:]
        hi[tr:] = t_hi - h[6:]
        # ---- cost: the template's constant part (trunk and posture selections, the force
        # regularisation) plus the rows that move with the state
        e_dcm, p_d = self._dcm(j, com, vcom)
        cdd = ref.omega**2 * (com[:2] - p_d)
        # the pelvis height (not the CoM's: a lagging swing leg would have the QP lift the
        # pelvis to put the whole-body CoM where the planned leg would have it)
        z_acc = (
            ref.pelvis_acc[j]
            + self.kz[0] * (ref.pelvis_z[j] - q[2])
            + self.kz[1] * (ref.pelvis_vel[j] - v_base_z)
        )
        sw = self.sw
        nd = T["n_dyn"]
        Qd = np.zeros((nd, nv))
        bd = np.empty(nd)
        Qd[:2] = sw["com"] * Jcom[:2]
        bd[:2] = sw["com"] * (cdd - acom[:2])
        Qd[2] = sw["com"] * J_base[2]
        bd[2] = sw["com"] * (z_acc - drift_base[2])
        Qd[3] = sw["L"] * Ag_z
        bd[3] = sw["L"] * (-self.k_L * h_z - dh_z)
        row = 4
        kp, kd = self.ks
        for i in T["swing"]:
            a, Rf = pose[i]
            vf = J6[i] @ v
            p_ref = ref.foot_pos[j, i].copy()
            v_ref = ref.foot_vel[j, i].copy()
            dz, vz = self._landing(i)
            p_ref[2] -= dz
            v_ref[2] -= vz
            acc = np.empty(6)
            acc[:3] = ref.foot_acc[j, i] + kp * (p_ref - a) + kd * (v_ref - vf[:3])
            acc[3:] = kp * pin.log3(ref.foot_R[j, i] @ Rf.T) - kd * vf[3:]
            Qd[row : row + 6] = sw["swing"] * J6[i]
            bd[row : row + 6] = sw["swing"] * (acc - drift[i])
            row += 6
        H = T["H"].copy()
        H[:nv, :nv] += Qd.T @ Qd
        g = np.zeros(n)
        g[:nv] = -Qd.T @ bd
        kp, kd = self.kt
        e_R = pin.log3(R.T @ ref.R_base[j])  # base frame
        g[3:6] -= sw["trunk"] ** 2 * (kp * e_R - kd * v[3:6])
        kp, kd = self.kq
        # pinocchio's v orders the actuated joints as dyn.idx_v; the reference is in dyn.joints
        qdd_post = np.empty(na)
        qdd_post[iv] = ref.qdd[j] + kp * (ref.q[j] - q_meas) + kd * (ref.qd[j] - self.qd)
        g[6:nv] -= sw["posture"] ** 2 * qdd_post
        yaw_rows = [(T["mz"][b], T["fz"][b]) for b in range(len(feet))]
        t2 = time.perf_counter()
        x, ok = self._qp_solve(mode, H, g, A, bvec, C, lo, hi)
        t3 = time.perf_counter()
        self.timing["model"] += (t1 - t0) + (t2 - t1)
        self.timing["qp"] += t3 - t2
        log = self._log
        if ok:
            qdd, f = x[:nv], x[nv:]
            tau_v = M[6:] @ qdd + h[6:] - Jc[:, 6:].T @ f
            tau = np.empty(na)
            tau[:] = tau_v[iv]  # reorder: dyn.idx_v → dyn.joints
            # the QP's bound holds to its tolerance: clip the rounding
            self.tau = np.minimum(np.maximum(tau, -self.tau_max), self.tau_max)
            for b, i in enumerate(feet):
                mzr, fzr = yaw_rows[b]
                mz_i, fz_i = float(mzr @ x), float(fzr @ x)
                bound = self.mu * self.rbar * fz_i
                log["qp_fz"][k, i] = fz_i
                log["qp_mz"][k, i] = mz_i
                log["mz_bound"][k, i] = bound
                log["yaw_bound_active"][k, i] = (
                    self.yaw_limit and bound > 0 and abs(mz_i) >= YAW_ACTIVE_FRACTION * bound
                )
        else:
            self.qp_failures += 1
            log["qp_failed"][k] = True
        log["dcm_error"][k] = e_dcm
        log["zmp_desired"][k] = p_d
        log["contact"][k] = mode

    def _template(self, mode: tuple[bool, bool]) -> dict:
        """The parts of the QP of a contact mode that do not move with the state (cached):
        sizes, the friction pyramids and f_z bounds, the unloading and yaw rows' force
        coefficients, and the cost's constant Hessian (trunk and posture selections, the
        force and q̈ regularisations)."""
        T = self._templates.get(mode)
        if T is not None:
            return T
        feet = [i for i in (0, 1) if mode[i]]
        nv, na, nvert = self.nv, self.na, self.nvert
        nf = 3 * nvert * len(feet)
        n = nv + nf
        n_yaw = (8 if self.coupled else 2) if self.yaw_limit else 0
        n_fric = 5 * nvert * len(feet)
        n_in = n_fric + (1 + n_yaw) * len(feet) + na
        C = np.zeros((n_in, n))
        lo = np.full(n_in, -_INF)
        hi = np.zeros(n_in)
        row = 0
        for b in range(len(feet)):
            for v_i in range(nvert):
                c0 = nv + 3 * (nvert * b + v_i)
                C[row, c0 + 2] = 1.0
                lo[row], hi[row] = self.fmin, _INF
                for sgn, ax in ((1.0, 0), (-1.0, 0), (1.0, 1), (-1.0, 1)):
                    row += 1
                    C[row, c0 + ax] = sgn
                    C[row, c0 + 2] = -self.mu_p
                row += 1
        mu, rb = self.mu, self.rbar
        if self.coupled:  # ±F_x/μ ± F_y/μ ± M_z/(μ r̄) ≤ N
            signs = np.array([(a, b_, c) for a in (1, -1) for b_ in (1, -1) for c in (1, -1)])
            yaw_sign, yaw_scale = signs[:, 2].astype(float), 1.0 / (mu * rb)
        else:  # ±M_z ≤ μ r̄ N
            signs = None
            yaw_sign, yaw_scale = np.array([1.0, -1.0]), 1.0
        foot_rows, mz, fz = [], [], []
        for b in range(len(feet)):
            c0 = nv + 3 * nvert * b
            fzb = np.zeros(n)
            fzb[c0 + 2 : c0 + 3 * nvert : 3] = 1.0
            fxb = np.zeros(n)
            fxb[c0 : c0 + 3 * nvert : 3] = 1.0
            fyb = np.zeros(n)
            fyb[c0 + 1 : c0 + 3 * nvert : 3] = 1.0
            foot_rows.append(row)
            C[row] = fzb  # the unloading before a lift-off: Σ f_z ≤ its bound
            row += 1
            if self.yaw_limit:
                for m in range(n_yaw):
                    if signs is None:
                        C[row] = -mu * rb * fzb
                    else:
                        C[row] = (signs[m, 0] * fxb + signs[m, 1] * fyb) / mu - fzb
                    row += 1
            mz.append(np.zeros(n))
            fz.append(fzb)
        swing = [i for i in (0, 1) if not mode[i]]
        w2 = {k: v * v for k, v in self.sw.items()}
        H = np.zeros((n, n))
        H[3:6, 3:6] += w2["trunk"] * np.eye(3)
        H[6:nv, 6:nv] += w2["posture"] * np.eye(na)
        H[nv:, nv:] += w2["f"] * np.eye(nf)
        H[np.diag_indices(nv)] += _REG_QDD
        A = np.zeros((6 + 6 * len(feet), n))
        T = {
            "feet": feet,
            "swing": swing,
            "n": n,
            "A": A,
            "C": C,
            "lo": lo,
            "hi": hi,
            "H": H,
            "foot_rows": foot_rows,
            "torque_row": row,
            "yaw_sign": yaw_sign,
            "yaw_scale": yaw_scale,
            "mz": mz,
            "fz": fz,
            "n_dyn": 4 + 6 * len(swing),
        }
        self._templates[mode] = T
        return T

    def _dcm(self, j: int, com: np.ndarray, vcom: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The DCM error e and the desired ZMP p_d of the module docstring."""
        ref, w = self.ref, self.ref.omega
        xi = com[:2] + vcom[:2] / w
        xi_ref = ref.com[j, :2] + ref.com_vel[j, :2] / w
        e = xi - xi_ref
        self.dcm_int += e * self.dt * self.every
        lim = 0.05 / max(self.k_i, 1e-9)  # the integral's share of p_d stays within 5 cm
        np.minimum(np.maximum(self.dcm_int, -lim, out=self.dcm_int), lim, out=self.dcm_int)
        p_d = ref.zmp[j] + (1.0 + self.k_dcm) * e + self.k_i * self.dcm_int
        return e, p_d

    def _qp_solve(self, mode, H, g, A, b, C, lo, hi) -> tuple[np.ndarray, bool]:
        """min ½xᵀHx + gᵀx s.t. A x = b, lo ≤ C x ≤ hi, by DAQP (its exit flag 1: optimal)."""
        n_eq = A.shape[0]
        sense = self._sense.get((mode, n_eq, C.shape[0]))
        if sense is None:
            sense = np.zeros(n_eq + C.shape[0], dtype=np.int32)
            sense[:n_eq] = 5  # DAQP: an equality row
            self._sense[(mode, n_eq, C.shape[0])] = sense
        x, _, flag, _ = daqp.solve(
            H,
            g,
            np.vstack([A, C]),
            np.concatenate([b, hi]),
            np.concatenate([b, lo]),
            sense.copy(),
            iter_limit=_QP_ITER_LIMIT,
        )
        return np.asarray(x), flag == 1


def wbc_metrics(ctrl: WholeBodyController, log: dict[str, np.ndarray], loaded: np.ndarray, n: int):
    """The whole-body controller's own metrics over the ``n`` steps simulated: the share of
    QP solves at which a stance sole's yaw bound was active (|M_z| ≥ 99 % of it), of those that
    failed (the last torques held), and the time per control step of the estimator,
    the model update and the QP, s (medians are the benchmark's: ``benchmarks/bench_sim.py``).
    ``loaded``: (n, 2) the pads' ground-truth contact, for the yaw share among loaded feet."""
    ticks = log["qp_tick"][:n]  # the control steps that solved the QP (sim.wbc.qp_every)
    contact = log["contact"][:n][ticks]
    active = log["yaw_bound_active"][:n][ticks]
    steps = max(n, 1)
    return {
        "wbc_yaw_bound_active_share": float(np.mean(np.any(active, axis=1)))
        if active.size
        else 0.0,
        "wbc_yaw_bound_active_share_of_stance": float(
            np.sum(active) / max(int(np.sum(contact)), 1)
        ),
        "wbc_qp_failed_share": float(np.sum(log["qp_failed"][:n]) / max(int(np.sum(ticks)), 1)),
        "wbc_qp_failures": int(ctrl.qp_failures),
        "wbc_time_estimator_s": ctrl.timing["estimator"] / steps,
        "wbc_time_model_s": ctrl.timing["model"] / steps,
        "wbc_time_qp_s": ctrl.timing["qp"] / steps,
        "wbc_yaw_limit": bool(ctrl.yaw_limit),
        "wbc_loaded_share": float(np.mean(np.any(loaded, axis=1))),
    }
