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
  torque-speed limit at the measured speed (:func:`antislip.sim.plant.torque_speed_bounds`).

Tasks (weighted least squares; gains are accelerations per metre or radian, ``sim.wbc``)
---------------------------------------------------------------------------------------
- **CoM: the DCM law** (Englsberger et al. 2015, with an integral term as in Caron et al.
  2019's LIPM walking controller). With ω = √(g/z_c) of the plan's CoM height,
  ξ = c + ċ/ω, e = ξ − ξ_ref: p_d = p_ref + (1 + k) e + k_i ∫e dt and c̈_xy = ω²(c − p_d),
  so that ė = −kω e; the CoM height by a PD. c_ref is the plan's whole-body CoM (pinocchio's
  forward kinematics of the plan's pelvis and joints), p_ref = c_ref − c̈_ref/ω² its LIPM ZMP;
- the swing foot's pose (position and orientation PD on the plan's ankle);
- the trunk's orientation (upright, the plan's trunk yaw);
- the posture: the plan's joint angles (low weight: it fixes the null space);
- the centroidal angular momentum about z, driven to zero (ḣ_z = −k_L h_z): the legs'
  yaw reaction goes to the trunk and any waist instead of the soles, within the yaw bound;
- small regularisation of q̈ and of f (scaled by m g).

Contacts follow the plan's support phases; a foot the plan puts down becomes a contact when
its F/T sensor reads its load (the estimator's contact flag), and stays a swing foot (tracking
its planned landing) until then.

Solver: DAQP (Arnström, Bemporad & Axehill 2022), a dual active-set solver for small dense
QPs: it returns the exact solution of the active set, in a few tens of microseconds on these
problems of ~40 variables and ~80 constraints, and it is deterministic. proxsuite 0.8.0, tried
first, returned solutions that differed in the last bits between runs for bit-identical inputs,
and the closed loop amplifies such bits: reruns were not reproducible.
"""

from __future__ import annotations

import math
import time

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

    def __init__(self, **kw) -> None:
        self.__dict__.update(kw)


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


def _skew(r: np.ndarray) -> np.ndarray:
    """(k, 3, 3) cross-product matrices of (k, 3) vectors."""
    S = np.zeros(r.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -r[..., 2], r[..., 1]
    S[..., 1, 0], S[..., 1, 2] = r[..., 2], -r[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -r[..., 1], r[..., 0]
    return S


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
        M = np.triu(data.M)
        M = M + np.triu(M, 1).T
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
        acom = pin.centerOfMass(model, data, q, v, self.a0)
        acom = data.acom[0].copy()
        pin.computeCentroidalMomentumTimeVariation(model, data, q, v, self.a0)
        dh_z = float(data.dhg.angular[2])
        t1 = time.perf_counter()

        mode = self._contacts(j, est)
        feet = [i for i in (0, 1) if mode[i]]
        nv, na, nvert = self.nv, self.na, self.nvert
        nf = 3 * nvert * len(feet)
        n = nv + nf
        # contact points and their Jacobians
        Jc = np.zeros((nf, nv))
        r_all = []
        for b, i in enumerate(feet):
            a, Rf = pose[i]
            r = self.vert[i] @ Rf.T  # (k, 3) from the ankle, world
            r_all.append(r)
            Jp = J6[i][None, :3, :] - _skew(r) @ J6[i][None, 3:, :]  # (k, 3, nv)
            Jc[3 * nvert * b : 3 * nvert * (b + 1)] = Jp.reshape(-1, nv)
        # ---- equalities: floating base, stance feet
        n_eq = 6 + 6 * len(feet)
        A = np.zeros((n_eq, n))
        bvec = np.zeros(n_eq)
        A[:6, :nv] = M[:6]
        A[:6, nv:] = -Jc[:, :6].T
        bvec[:6] = -h[:6]
        for b, i in enumerate(feet):
            rows = slice(6 + 6 * b, 12 + 6 * b)
            A[rows, :nv] = J6[i]
            bvec[rows] = -drift[i] - _CONTACT_DAMPING * (J6[i] @ v)
        # ---- inequalities: friction pyramid, f_z >= fmin, yaw, torque
        n_yaw = (8 if self.coupled else 2) if self.yaw_limit else 0
        n_in = 5 * nvert * len(feet) + (n_yaw + 1) * len(feet) + na
        C = np.zeros((n_in, n))
        lo = np.full(n_in, -_INF)
        hi = np.zeros(n_in)
        row = 0
        mu_p = self.mu_p
        for b in range(len(feet)):
            for v_i in range(nvert):
                c0 = nv + 3 * (nvert * b + v_i)
                C[row, c0 + 2] = 1.0
                lo[row], hi[row] = self.fmin, _INF
                for s, ax in ((1.0, 0), (-1.0, 0), (1.0, 1), (-1.0, 1)):
                    row += 1
                    C[row, c0 + ax] = s
                    C[row, c0 + 2] = -mu_p
                row += 1
        yaw_rows = []
        for b in range(len(feet)):
            r = r_all[b]
            c0 = nv + 3 * nvert * b
            mz = np.zeros(n)
            fx = np.zeros(n)
            fy = np.zeros(n)
            fz = np.zeros(n)
            mz[c0 : c0 + 3 * nvert : 3] = -r[:, 1]
            mz[c0 + 1 : c0 + 3 * nvert : 3] = r[:, 0]
            fx[c0 : c0 + 3 * nvert : 3] = 1.0
            fy[c0 + 1 : c0 + 3 * nvert : 3] = 1.0
            fz[c0 + 2 : c0 + 3 * nvert : 3] = 1.0
            yaw_rows.append((mz, fz))
            C[row] = fz  # the unloading before a lift-off
            hi[row] = ref.unload[j, feet[b]] * _UNLOAD_N_PER_WEIGHT * self.weight
            row += 1
            if not self.yaw_limit:
                continue
            if self.coupled:
                for sx in (1.0, -1.0):
                    for sy in (1.0, -1.0):
                        for sm in (1.0, -1.0):
                            C[row] = (
                                (sx * fx + sy * fy) / self.mu + sm * mz / (self.mu * self.rbar) - fz
                            )
                            row += 1
            else:
                C[row] = mz - self.mu * self.rbar * fz
                C[row + 1] = -mz - self.mu * self.rbar * fz
                row += 2
        iv = dyn.idx_v - 6  # the actuated joints (dyn.joints order) in pinocchio's v
        t_lo, t_hi = np.empty(na), np.empty(na)
        t_lo[iv], t_hi[iv] = torque_speed_bounds(self.tau_max, self.v_max, self.qd)
        C[row:, :nv] = M[6:]
        C[row:, nv:] = -Jc[:, 6:].T
        lo[row:] = t_lo - h[6:]
        hi[row:] = t_hi - h[6:]
        # ---- cost
        e_dcm, p_d = self._dcm(j, com, vcom)
        cdd = ref.omega**2 * (com[:2] - p_d)
        # the pelvis height (not the CoM's: a lagging swing leg would have the QP lift the
        # pelvis to put the whole-body CoM where the planned leg would have it)
        z_acc = (
            ref.pelvis_acc[j]
            + self.kz[0] * (ref.pelvis_z[j] - q[2])
            + self.kz[1] * (ref.pelvis_vel[j] - v_base_z)
        )
        blocks_A = []
        blocks_b = []
        sw = self.sw

        def task(Ai: np.ndarray, bi: np.ndarray, wi: float) -> None:
            Af = np.zeros((Ai.shape[0], n))
            Af[:, :nv] = Ai
            blocks_A.append(wi * Af)
            blocks_b.append(wi * bi)

        task(Jcom[:2], cdd - acom[:2], sw["com"])
        task(J_base[2:3], np.array([z_acc - drift_base[2]]), sw["com"])
        for i in (0, 1):
            if mode[i]:
                continue
            a, Rf = pose[i]
            vf = J6[i] @ v
            kp, kd = self.ks
            acc = np.empty(6)
            p_ref = ref.foot_pos[j, i].copy()
            v_ref = ref.foot_vel[j, i].copy()
            dz, vz = self._landing(i)
            p_ref[2] -= dz
            v_ref[2] -= vz
            acc[:3] = ref.foot_acc[j, i] + kp * (p_ref - a) + kd * (v_ref - vf[:3])
            acc[3:] = kp * pin.log3(ref.foot_R[j, i] @ Rf.T) - kd * vf[3:]
            task(J6[i], acc - drift[i], sw["swing"])
        kp, kd = self.kt
        e_R = pin.log3(R.T @ ref.R_base[j])  # base frame
        St = np.zeros((3, nv))
        St[:, 3:6] = np.eye(3)
        task(St, kp * e_R - kd * v[3:6], sw["trunk"])
        kp, kd = self.kq
        Sq = np.zeros((na, nv))
        Sq[:, 6:] = np.eye(na)
        # pinocchio's v orders the actuated joints as dyn.idx_v; the reference is in dyn.joints
        qdd_post = np.empty(na)
        qdd_post[iv] = ref.qdd[j] + kp * (ref.q[j] - q_meas) + kd * (ref.qd[j] - self.qd)
        task(Sq, qdd_post, sw["posture"])
        task(Ag_z[None, :], np.array([-self.k_L * h_z - dh_z]), sw["L"])
        Areg = np.zeros((nf, n))
        Areg[:, nv:] = np.eye(nf) * sw["f"]
        blocks_A.append(Areg)
        blocks_b.append(np.zeros(nf))
        Q = np.vstack(blocks_A)
        H = Q.T @ Q
        H[np.diag_indices(nv)] += _REG_QDD
        g = -Q.T @ np.concatenate(blocks_b)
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
            self.tau = np.clip(tau, -self.tau_max, self.tau_max)  # rounding of the QP's bound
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

    def _dcm(self, j: int, com: np.ndarray, vcom: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The DCM error e and the desired ZMP p_d of the module docstring."""
        ref, w = self.ref, self.ref.omega
        xi = com[:2] + vcom[:2] / w
        xi_ref = ref.com[j, :2] + ref.com_vel[j, :2] / w
        e = xi - xi_ref
        self.dcm_int += e * self.dt * self.every
        lim = 0.05 / max(self.k_i, 1e-9)  # the integral's share of p_d stays within 5 cm
        np.clip(self.dcm_int, -lim, lim, out=self.dcm_int)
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
    control steps at which a stance sole's yaw bound was active (|M_z| ≥ 99 % of it), of those
    whose QP failed (the last torques held), and the time per control step of the estimator,
    the model update and the QP, s (medians are the benchmark's: ``benchmarks/bench_sim.py``).
    ``loaded``: (n, 2) the pads' ground-truth contact, for the yaw share among loaded feet."""
    contact = log["contact"][:n]
    active = log["yaw_bound_active"][:n]
    steps = max(n, 1)
    return {
        "wbc_yaw_bound_active_share": float(np.mean(np.any(active, axis=1))),
        "wbc_yaw_bound_active_share_of_stance": float(
            np.sum(active) / max(int(np.sum(contact)), 1)
        ),
        "wbc_qp_failed_share": float(np.mean(log["qp_failed"][:n])),
        "wbc_qp_failures": int(ctrl.qp_failures),
        "wbc_time_estimator_s": ctrl.timing["estimator"] / steps,
        "wbc_time_model_s": ctrl.timing["model"] / steps,
        "wbc_time_qp_s": ctrl.timing["qp"] / steps,
        "wbc_yaw_limit": bool(ctrl.yaw_limit),
        "wbc_loaded_share": float(np.mean(np.any(loaded, axis=1))),
    }
