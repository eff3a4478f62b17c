"""The simulated robot: MuJoCo model and state, actuator limits, faults, ground-truth recording.

The plant is everything on the far side of the robot's sensors and motors. A controller hands
it one actuator target per joint and step; the plant applies the faults of ``sim.*``, limits
the motors, steps MuJoCo and records the ground truth (:class:`antislip.sim.metrics.Recording`)
that only the metrics read.

Actuators
---------
Each joint's servo gives τ = kp·(u − q) − kv·q̇ (MuJoCo's position actuator with damping,
:mod:`antislip.sim.model`), saturated at ±``torque_limit_nm``. Above its speed limit a motor
can only brake: while q̇ > v_max the upper torque bound is 0, while q̇ < −v_max the lower one.
The saturation is the motor driver's: each step the PD torque of the state at the start of
the step is clipped to those bounds and the target moved to give exactly that torque,
u = q + (clip(τ) + kv q̇)/kp. MuJoCo's own actuator clamp (``forcerange``) would do the same
but drop the damping from its implicit integration while clamped, and a stiff, light joint
(a foot, kv/I of 10⁴/s at 1 ms) then chatters between the two regimes at the limit; it stays
as a backstop at 1.5x the limit. Joint ranges are MuJoCo joint limits.

With ``sim.actuation: torque`` the legs' and the waist's drives are MuJoCo ``motor`` actuators
(force = ctrl, force range ± the effort) and a command is a joint torque. Each step it is
clipped to the drive's torque–speed line (:func:`torque_speed_bounds`: the effort in braking,
falling linearly to 0 at the speed limit in driving) at the speed at the start of the step;
the joint then receives exactly that torque (``actuator_force``), nothing implicit.

The waist yaw servo (``robot.waist_yaw``) is driven the same way, with the limits of
``robot.waist`` (torque, speed); its target comes with each step (:meth:`Plant.step`,
``waist``) and holds 0 when none does. Its angle, speed and torque are recorded
(``Recording.waist_q``, ``waist_qd``, ``waist_force``).

Faults (each off by default, ``sim.*``)
---------------------------------------
- ``push``: ``xfrc_applied`` on the trunk, i.e. the force at the trunk's mass centre, world
  frame, over [time, time + duration);
- ``floor_change``: from ``time`` the floor and the pads (whose friction MuJoCo uses: they
  have the higher priority) have ``mu_static``;
- ``model_error.mass_scale``: every body's mass and inertia of the *simulated* robot is
  scaled; the controller and the planner keep the nominal model.

Timing
------
Step k applies the command to the state at t_k. ``sensordata`` after the step holds the
sensors of the state at t_k (MuJoCo evaluates them in the step's forward pass, forces and
accelerations included), which is what the controller reads at step k + 1: the robot's sensors
arrive one step late, as on a real robot. The recorder stores that same ``sensordata`` as
sample k.

Initial state
-------------
Trunk upright at the plan's first pelvis, lowered by the static pad compression (each foot
carries half the weight on its springs in parallel) and raised by the planned pad
compensation; joints at the plan's first target; pads pre-compressed; zero velocity.
"""

from __future__ import annotations

import copy
import math

import mujoco
import numpy as np

from ..config import Config
from . import contact
from .inverse import pad_stiffness_per_foot
from .metrics import FT_MIN_FZ, Recording
from .model import (
    SIDES,
    WAIST_JOINT,
    foot_body_name,
    has_waist,
    is_torque_drive,
    leg_limits,
    posture_ctrl,
    posture_qpos,
    sensor_name,
    trunk_body_name,
)
from .sensors import SensorLayout

__all__ = ["Plant", "quat_to_mat", "torque_speed_bounds", "SATURATION_BACKSTOP"]

SATURATION_BACKSTOP = 1.5  # [-] MuJoCo's forcerange, in units of the torque limit

_BAD_WARNINGS = (
    mujoco.mjtWarning.mjWARN_BADQACC,
    mujoco.mjtWarning.mjWARN_BADQPOS,
    mujoco.mjtWarning.mjWARN_BADQVEL,
    mujoco.mjtWarning.mjWARN_BADCTRL,
)


def quat_to_mat(q: np.ndarray) -> np.ndarray:
    """Rotation matrices (..., 3, 3) of unit quaternions (..., 4), wxyz."""
    w, x, y, z = (q[..., i] for i in range(4))
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - w * z)
    R[..., 0, 2] = 2 * (x * z + w * y)
    R[..., 1, 0] = 2 * (x * y + w * z)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - w * x)
    R[..., 2, 0] = 2 * (x * z - w * y)
    R[..., 2, 1] = 2 * (y * z + w * x)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def torque_speed_bounds(tau_max, v_max, qd):
    """The torque a drive can give at joint speed ``qd`` (rad/s): the full effort ±``tau_max``
    (N·m) when braking, and in the direction of motion an effort falling linearly to 0 at the
    speed limit ``v_max`` (a DC drive's torque-speed line),

        hi = τ_max · clip(1 − max(q̇, 0)/v_max, 0, 1),
        lo = −τ_max · clip(1 − max(−q̇, 0)/v_max, 0, 1).

    Elementwise on arrays (or scalars). Returns (lo, hi), N·m."""
    qd = np.asarray(qd, dtype=float)
    # np.minimum/np.maximum: np.clip's Python wrapper costs more than the arithmetic at 1 kHz
    hi = tau_max * np.maximum(1.0 - np.maximum(qd, 0.0) / v_max, 0.0)
    lo = -tau_max * np.maximum(1.0 + np.minimum(qd, 0.0) / v_max, 0.0)
    return lo, hi


class _Recorder:
    """Per-step raw copies (sensordata, pad contacts, actuator forces) in preallocated buffers.

    Contacts go to a chunk buffer that is reduced to per-foot floor wrenches every ``CHUNK``
    steps (bounded memory); :meth:`recording` turns the sensor rows into poses at the end."""

    CHUNK = 1024  # [steps]

    def __init__(self, model: mujoco.MjModel, n: int, joint_names: tuple[str, ...]) -> None:
        self.model = model
        self.n = n
        self.foot_ids = np.array([model.body(foot_body_name(s)).id for s in SIDES])
        self.geom_foot = np.full(model.ngeom, -1, dtype=int)
        for i, s in enumerate(SIDES):
            self.geom_foot[contact.pad_geom_ids(model, f"{s}_")] = i
        self.cap = int(np.sum(self.geom_foot >= 0))  # one sphere-plane contact per pad at most
        self.sens = np.zeros((n, model.nsensordata))
        self.act = np.zeros((n, 12))
        self.qd = np.zeros((n, 12))
        self.waist = has_waist(model)
        self.waist_f = np.zeros(n) if self.waist else None
        self.waist_qd = np.zeros(n) if self.waist else None
        self.plan_index = np.zeros(n, dtype=np.int64)
        self.mu = np.zeros(n)
        self.q_adr = np.array([self.adr(f"{nm}_q") for nm in joint_names])
        self.pos_adr = [self.adr(sensor_name("pos", s)) for s in SIDES]
        c, cap = self.CHUNK, self.cap
        self.ncon = np.zeros(c, dtype=int)
        self.c_geom = np.zeros((c, cap, 2), dtype=np.int32)
        self.c_pos = np.zeros((c, cap, 3))
        self.c_frame = np.zeros((c, cap, 9))
        self.c_f = np.zeros((c, cap, 3))  # contact frame: normal, tangent1, tangent2
        self.c_start = 0  # first step held in the chunk buffer
        self.overflow = 0  # contacts at the step that had more than the pads
        self.pad_f = np.zeros((n, 2, 3))  # floor force on each foot's pads, world
        self.pad_mz = np.zeros((n, 2))  # its yaw moment about the ankle's vertical axis
        self.pad_cop_num = np.zeros((n, 2, 2))  # sum of p_xy f_z
        self._ar3 = np.arange(3)
        if model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            raise ValueError("the recorder reads elliptic-cone contact forces")

    def adr(self, name: str) -> int:
        return int(self.model.sensor_adr[self.model.sensor(name).id])

    def record(self, k: int, data: mujoco.MjData, act_ids: np.ndarray, qd: np.ndarray) -> None:
        """Copy what the forward pass of the last step computed (the state at t_k); ``qd``:
        the joint speeds at t_k (read before the step: ``data.qvel`` is already t_{k+1})."""
        self.sens[k] = data.sensordata
        self.act[k] = data.actuator_force[act_ids]
        self.qd[k] = qd
        j = k - self.c_start
        if j == self.CHUNK:
            self.flush(k)
            j = 0
        n = data.ncon
        if n > self.cap:  # a contact that is not a pad on the floor: the run ends (Plant.step)
            self.overflow = n
            n = self.cap
        self.ncon[j] = n
        if n == 0:
            return
        con = data.contact
        adr = con.efc_address[:n]
        # Elliptic cones: efc_force[adr : adr + 3] = the force of geom1 on geom2 in the contact
        # frame (what mj_contactForce returns); the rows of consecutive contacts are adjacent.
        a0 = int(adr[0])
        if int(adr[-1]) - a0 == 3 * (n - 1):
            self.c_f[j, :n] = data.efc_force[a0 : a0 + 3 * n].reshape(n, 3)
        else:
            self.c_f[j, :n] = data.efc_force[adr[:, None] + self._ar3]
        self.c_frame[j, :n] = con.frame[:n]
        self.c_pos[j, :n] = con.pos[:n]
        self.c_geom[j, :n] = con.geom[:n]

    def flush(self, k_end: int) -> None:
        """Reduce the buffered contacts of steps [c_start, k_end) to per-foot wrenches."""
        k0 = self.c_start
        m = k_end - k0
        if m <= 0:
            return
        nc = self.ncon[:m]
        valid = np.arange(self.cap)[None, :] < nc[:, None]
        g1 = self.geom_foot[self.c_geom[:m, :, 0]]
        g2 = self.geom_foot[self.c_geom[:m, :, 1]]
        foot = np.where(valid, np.where(g2 >= 0, g2, g1), -1)
        sign = np.where(g2 >= 0, 1.0, -1.0)  # force on the pad
        frame = self.c_frame[:m].reshape(m, self.cap, 3, 3)
        f = np.einsum("mcj,mcji->mci", self.c_f[:m], frame) * sign[..., None]
        pos = self.c_pos[:m]
        for i in (0, 1):
            fi = np.where((foot == i)[..., None], f, 0.0)
            a = self.sens[k0:k_end, self.pos_adr[i] : self.pos_adr[i] + 3]
            r = pos - a[:, None, :]
            self.pad_f[k0:k_end, i] = fi.sum(axis=1)
            self.pad_mz[k0:k_end, i] = np.sum(r[..., 0] * fi[..., 1] - r[..., 1] * fi[..., 0], 1)
            self.pad_cop_num[k0:k_end, i] = np.sum(pos[..., :2] * fi[..., 2:3], axis=1)
        self.ncon[:] = 0
        self.c_start = k_end

    def recording(self, n: int, dt: float, gravity: float, weight_n: float) -> Recording:
        """The ground truth of the first ``n`` steps."""
        self.flush(n)
        sd = self.sens[:n]
        a = self.adr("trunk_pos")
        qa = self.adr(sensor_name("quat"))
        site_pos = np.stack([sd[:, p : p + 3] for p in self.pos_adr], axis=1)
        quat = np.stack([sd[:, self.adr(sensor_name("quat", s)) :][:, :4] for s in SIDES], axis=1)
        foot_mat = quat_to_mat(quat)  # the ankle site has the foot body's orientation
        sub_com = np.stack([sd[:, self.adr(f"{s}_foot_com") :][:, :3] for s in SIDES], axis=1)
        ft_cop, ft_fz = self._ft_cop(sd, site_pos, foot_mat, sub_com, gravity)
        fz = self.pad_f[:n, :, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            pad_cop = np.where((fz > 0)[..., None], self.pad_cop_num[:n] / fz[..., None], np.nan)
        return Recording(
            dt=dt,
            plan_index=self.plan_index[:n].copy(),
            trunk_quat_wxyz=sd[:, qa : qa + 4].copy(),
            base_pos=sd[:, a : a + 3].copy(),
            ankle_pos=site_pos,
            foot_mat=foot_mat,
            pad_force=self.pad_f[:n].copy(),
            pad_mz=self.pad_mz[:n].copy(),
            pad_cop=pad_cop,
            ft_cop=ft_cop,
            ft_fz=ft_fz,
            q=sd[:, self.q_adr].copy(),
            qd=self.qd[:n].copy(),
            actuator_force=self.act[:n].copy(),
            weight_n=weight_n,
            mu=self.mu[:n].copy(),
            **(
                dict(
                    waist_q=sd[:, self.adr(f"{WAIST_JOINT}_q")].copy(),
                    waist_qd=self.waist_qd[:n].copy(),
                    waist_force=self.waist_f[:n].copy(),
                )
                if self.waist
                else {}
            ),
        )

    def _ft_cop(self, sd, site_pos, foot_mat, sub_com, g) -> tuple[np.ndarray, np.ndarray]:
        """Per-foot CoP (n, 2, 2) and floor normal force (n, 2) from the ankle F/T sensors.

        MuJoCo's force/torque sensor at the ankle site reports, in the site frame, the force f
        and torque τ (about the site) that the foot subtree receives from the shank. Rotated to
        the world (f_w, τ_w), static balance of the foot subtree (mass m_f, centre c) under the
        shank's wrench, its weight W and the floor's force F at its CoP p (z = 0):
        F = −f_w − W and (p − a) × F = K_h with K = −τ_w − (c − a) × W, so
        p_x = a_x − (K_y + d F_x)/F_z, p_y = a_y + (K_x − d F_y)/F_z, d = a_z.
        """
        n = sd.shape[0]
        model = self.model
        p_foot = np.full((n, 2, 2), np.nan)
        fz = np.zeros((n, 2))
        for i, side in enumerate(SIDES):
            fa = self.adr(sensor_name("force", side))
            ta = self.adr(sensor_name("torque", side))
            R = foot_mat[:, i]
            f_w = np.einsum("nij,nj->ni", R, sd[:, fa : fa + 3])
            t_w = np.einsum("nij,nj->ni", R, sd[:, ta : ta + 3])
            W = np.array([0.0, 0.0, -float(model.body_subtreemass[self.foot_ids[i]]) * g])
            a = site_pos[:, i]
            F = -f_w - W
            K = -t_w - np.cross(sub_com[:, i] - a, W)
            d = a[:, 2]
            with np.errstate(divide="ignore", invalid="ignore"):
                px = a[:, 0] - (K[:, 1] + d * F[:, 0]) / F[:, 2]
                py = a[:, 1] + (K[:, 0] - d * F[:, 1]) / F[:, 2]
            ok = F[:, 2] >= FT_MIN_FZ
            p_foot[ok, i, 0] = px[ok]
            p_foot[ok, i, 1] = py[ok]
            fz[:, i] = F[:, 2]
        return p_foot, fz


class Plant:
    """The simulated robot (module docstring).

    Args:
        cfg: the configuration (robot, ``sim.*`` faults and settings).
        model: the nominal robot (``build_model(cfg, mu=mu)``); copied, never modified.
        joint_names: the 12 joints, in the order of the commands.
        n_max: steps to record at most.
        mu: the floor's friction at the start.
    """

    def __init__(
        self,
        cfg: Config,
        model: mujoco.MjModel,
        joint_names: tuple[str, ...],
        n_max: int,
        mu: float,
    ) -> None:
        m = copy.copy(model)
        s = cfg.sim.model_error.mass_scale
        if s != 1.0:
            m.body_mass[1:] *= s
            m.body_inertia[1:] *= s
            mujoco.mj_setConst(m, mujoco.MjData(m))
        self.model = m
        self.data = mujoco.MjData(m)
        self.dt = float(m.opt.timestep)
        self.gravity = float(-m.opt.gravity[2])
        self.weight_n = float(np.sum(m.body_mass)) * self.gravity
        self.joint_names = tuple(joint_names)
        self.act_ids = np.array([m.actuator(f"{nm}_servo").id for nm in joint_names])
        jids = [m.joint(nm).id for nm in joint_names]
        self.qadr = m.jnt_qposadr[jids]
        self.dof = m.jnt_dofadr[jids]
        self.tau_max, self.v_max = leg_limits(cfg)
        self._ctrl = posture_ctrl(m)  # the servos of joints the plan does not move hold this
        self.kp = m.actuator_gainprm[self.act_ids, 0].copy()
        self.kv = -m.actuator_biasprm[self.act_ids, 2].copy()
        self.torque = is_torque_drive(m, int(self.act_ids[0]))  # sim.actuation: torque
        if not self.torque:
            # MuJoCo's own clamp (forcerange) only as a backstop: a clamped actuator loses its
            # implicit damping, and a stiff, light joint then chatters between the two regimes
            m.actuator_forcerange[self.act_ids, 0] = -SATURATION_BACKSTOP * self.tau_max
            m.actuator_forcerange[self.act_ids, 1] = SATURATION_BACKSTOP * self.tau_max
        self.waist_act = None  # the waist yaw servo (robot.waist_yaw)
        if has_waist(m):
            w = cfg.robot.waist
            self.waist_act = int(m.actuator(f"{WAIST_JOINT}_servo").id)
            jw = m.joint(WAIST_JOINT).id
            self.waist_qadr, self.waist_dof = int(m.jnt_qposadr[jw]), int(m.jnt_dofadr[jw])
            self.waist_kp = float(m.actuator_gainprm[self.waist_act, 0])
            self.waist_kv = float(-m.actuator_biasprm[self.waist_act, 2])
            self.waist_tau_max = float(w.torque_limit_nm)
            self.waist_v_max = float(w.velocity_limit_rad_s)
            self.waist_hold = float(self._ctrl[self.waist_act])
            if not self.torque:
                m.actuator_forcerange[self.waist_act] = (
                    -SATURATION_BACKSTOP * self.waist_tau_max,
                    SATURATION_BACKSTOP * self.waist_tau_max,
                )
        self.trunk = m.body(trunk_body_name()).id
        adr = lambda nm: int(m.sensor_adr[m.sensor(nm).id])  # noqa: E731
        self.layout = SensorLayout(
            imu_quat=adr(sensor_name("quat")),
            imu_gyro=adr(sensor_name("gyro")),
            imu_acc=adr(sensor_name("acc")),
            force=(adr(sensor_name("force", "left")), adr(sensor_name("force", "right"))),
            torque=(adr(sensor_name("torque", "left")), adr(sensor_name("torque", "right"))),
            # the waist's encoder too where a torque controller drives the waist
            q=tuple(adr(f"{nm}_q") for nm in joint_names)
            + ((adr(f"{WAIST_JOINT}_q"),) if self.torque and self.waist_act is not None else ()),
        )
        self.truth_adr = (adr("trunk_pos"), adr("trunk_linvel"))
        # faults, in steps
        push = cfg.sim.push
        self.push_k = (
            (int(round(push.time / self.dt)), int(round((push.time + push.duration) / self.dt)))
            if push.duration > 0
            else (-1, -1)
        )
        self.push_f = np.array(push.force, dtype=float)
        fc = cfg.sim.floor_change
        self.floor_k = int(round(fc.time / self.dt)) if fc.time is not None else -1
        self.floor_mu = fc.mu_static
        self.mu = float(mu)
        self.pads = np.concatenate([contact.pad_geom_ids(m, f"{s}_") for s in SIDES])
        self.floor = m.geom("floor").id
        self.rec = _Recorder(m, n_max, self.joint_names)
        self.k = 0
        self.cos_tilt = math.cos(math.radians(cfg.sim.fall_tilt_deg))
        self.fall_h = cfg.sim.fall_height

    def reset(
        self,
        q0: np.ndarray,
        pelvis0: np.ndarray,
        lift0: float,
        ctrl0: np.ndarray,
        waist0: tuple[float, float] | None = None,
    ) -> None:
        """The initial state (module docstring): standing at ``pelvis0`` with joints ``q0``;
        ``lift0`` (m) raises the pelvis (the planned pad compensation at t = 0); ``ctrl0`` is
        the first command (so the initial sensor readings see the servos holding the pose);
        ``waist0``: the waist's angle and first target (default: held at its posture)."""
        m, d = self.model, self.data
        self._ctrl[self.act_ids] = ctrl0
        if self.waist_act is not None and waist0 is not None:
            self._ctrl[self.waist_act] = waist0[1]
        d.ctrl[:] = self._ctrl
        d.qpos[:] = posture_qpos(m)
        slides = np.flatnonzero(m.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE)
        defl = 0.5 * self.weight_n / pad_stiffness_per_foot(m)
        d.qpos[:3] = np.asarray(pelvis0) - np.array([0.0, 0.0, defl - lift0])
        d.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
        d.qpos[self.qadr] = q0
        if self.waist_act is not None and waist0 is not None:
            d.qpos[self.waist_qadr] = waist0[0]
        d.qpos[m.jnt_qposadr[slides]] = defl
        mujoco.mj_forward(m, d)

    @property
    def sensordata(self) -> np.ndarray:
        """The sensors of the last evaluated state (see Timing)."""
        return self.data.sensordata

    def truth(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Trunk orientation (wxyz), pelvis position and velocity at the same instant as
        :attr:`sensordata` (for ``sim.state: ground_truth`` only)."""
        sd = self.data.sensordata
        L, (pa, va) = self.layout, self.truth_adr
        return (
            sd[L.imu_quat : L.imu_quat + 4].copy(),
            sd[pa : pa + 3].copy(),
            sd[va : va + 3].copy(),
        )

    def step(self, ctrl: np.ndarray, plan_index: int, waist: float | None = None) -> str | None:
        """Apply one command (actuator targets in joint order; ``waist``: the waist yaw
        servo's target, None: hold its posture) and step. Returns None, or why the run must
        stop: ``"fell"`` or the instability."""
        m, d, k = self.model, self.data, self.k
        if k == self.floor_k:
            m.geom_friction[self.pads, 0] = self.floor_mu
            m.geom_friction[self.floor, 0] = self.floor_mu
            self.mu = float(self.floor_mu)
        if self.push_k[0] <= k < self.push_k[1]:
            d.xfrc_applied[self.trunk, :3] = self.push_f
        elif k == self.push_k[1]:
            d.xfrc_applied[self.trunk, :3] = 0.0
        v = d.qvel[self.dof]
        if self.torque:  # the drives' torque-speed limit on the commanded torques
            lo, hi = torque_speed_bounds(self.tau_max, self.v_max, v)
            ctrl = np.minimum(np.maximum(ctrl, lo), hi)
        else:
            # servos: the driver saturates the PD torque at the limits (no driving torque above
            # the speed limit) by saturating the target, u = q + (clip(τ) + kv q̇) / kp
            q = d.qpos[self.qadr]
            hi = np.where(v > self.v_max, 0.0, self.tau_max)
            lo = np.where(v < -self.v_max, 0.0, -self.tau_max)
            tau = self.kp * (ctrl - q) - self.kv * v
            if np.any(tau > hi) or np.any(tau < lo):
                ctrl = q + (np.clip(tau, lo, hi) + self.kv * v) / self.kp
        self._ctrl[self.act_ids] = ctrl
        wa = self.waist_act
        if wa is not None:  # the same driver saturation, scalar
            vw = float(d.qvel[self.waist_dof])
            tw = self.waist_tau_max
            if self.torque:
                uw = 0.0 if waist is None else float(waist)
                lo_w, hi_w = torque_speed_bounds(tw, self.waist_v_max, vw)
                uw = min(max(uw, float(lo_w)), float(hi_w))
            else:
                uw = self.waist_hold if waist is None else float(waist)
                qw = float(d.qpos[self.waist_qadr])
                kpw, kvw = self.waist_kp, self.waist_kv
                hi_w = 0.0 if vw > self.waist_v_max else tw
                lo_w = 0.0 if vw < -self.waist_v_max else -tw
                tau_w = kpw * (uw - qw) - kvw * vw
                if tau_w > hi_w or tau_w < lo_w:
                    uw = qw + (min(max(tau_w, lo_w), hi_w) + kvw * vw) / kpw
            self._ctrl[wa] = uw
        d.ctrl[:] = self._ctrl
        mujoco.mj_step(m, d)
        rec = self.rec
        rec.record(k, d, self.act_ids, v)
        if wa is not None:
            rec.waist_f[k] = d.actuator_force[wa]
            rec.waist_qd[k] = vw
        rec.plan_index[k] = plan_index
        rec.mu[k] = self.mu
        self.k = k + 1
        if rec.overflow:
            return (
                f"{rec.overflow} contacts, more than the {rec.cap} pads (the feet touched each "
                "other)"
            )
        if d.time < (k + 0.5) * self.dt:  # MuJoCo reset the state after a bad acceleration
            self.k = k  # the recorded sample is the reset state
            return "MuJoCo reset the state (bad acceleration/position/velocity warning)"
        if k % 50 == 0:
            bad = self.final_check()
            if bad:
                return bad
        qpos = d.qpos
        qx, qy = qpos[4], qpos[5]
        if qpos[2] < self.fall_h or 1.0 - 2.0 * (qx * qx + qy * qy) < self.cos_tilt:
            return "fell"
        return None

    def final_check(self) -> str | None:
        """Why the state is unusable (non-finite, or a MuJoCo warning), or None; :meth:`step`
        runs it every 50 steps, the simulation once more on the last state."""
        d = self.data
        if not np.all(np.isfinite(d.qpos)):
            return "non-finite state"
        hit = [w for w in _BAD_WARNINGS if d.warning[w].number > 0]
        if hit:
            return "MuJoCo warning " + ", ".join(mujoco.mjtWarning(w).name for w in hit)
        return None

    def recording(self) -> Recording:
        """The ground truth of the steps taken."""
        return self.rec.recording(self.k, self.dt, self.gravity, self.weight_n)
