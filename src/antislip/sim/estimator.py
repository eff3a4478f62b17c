"""Floating-base state estimation from what the robot measures (IMU, ankle F/T, encoders).

A position-controlled humanoid knows its joint angles exactly and its trunk's orientation from
the chest IMU, but not where its trunk is: that comes from leg odometry (a foot on the floor
does not move, so the trunk is where the leg's forward kinematics puts it relative to that
foot), fused with the IMU's accelerometer. This is the kinematic-inertial estimator of humanoid
and legged robots (e.g. Bloesch et al. 2012, "State estimation for legged robots: consistent
fusion of leg kinematics and IMU"; Kuindersma et al. 2016 for Atlas), here as complementary
filters, which need no tuning beyond three time constants (``sim.estimator``):

1. **Attitude.** The gyro is integrated, q̂ ← q̂ ⊗ exp(ω dt / 2), and pulled towards the IMU's
   orientation output by nlerp with weight dt / τ_att (white orientation noise averages out;
   the gyro carries the fast motion).
2. **Contact.** Each foot's floor wrench comes from its F/T sensor, corrected for the foot's
   own weight (the controller's model: foot subtree mass and mass centre): in the foot frame
   F = −f − W_f and τ = −τ_s − c_f × W_f about the ankle. The foot is in contact while
   F_z > ``contact_force_n`` (and until it falls below half of that).
3. **Leg odometry.** When a foot touches down, its ankle's estimated world position becomes its
   anchor a_i. While it is loaded, the trunk is at b_i = a_i − R̂ r_i(q) (r_i: the ankle relative
   to the pelvis by forward kinematics in the trunk frame, from the encoders), and moves at
   v_i = −d(R̂ r_i)/dt. Loaded feet are averaged with their normal forces as weights.
4. **Velocity and position.** v̂ ← v̂ + (R̂ a_imu + g) dt (accelerometer: specific force), then
   v̂ ← v̂ + (dt/τ_v)(v_kin − v̂); p̂ ← p̂ + v̂ dt, then p̂ ← p̂ + (dt/τ_p)(p_kin − p̂).

The estimate's world frame is the plan's at the start (the robot knows where it stands); it
then drifts with any foot slip, as a real robot's does. Forward kinematics uses the
controller's own MuJoCo model of the robot (nominal masses; no simulator state).

Frames: world x forward, y left, z up; the pelvis (trunk frame origin) is the base. SI units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .model import SIDES, foot_body_name, posture_qpos, trunk_body_name
from .sensors import SensorReading

__all__ = ["LegKinematics", "EstimatedState", "StateEstimator"]


class LegKinematics:
    """Forward kinematics of the two ankles relative to the pelvis, on the controller's model.

    Args:
        model: the robot as the controller knows it (nominal masses).
        joint_names: the 12 hinges in ``plan.joint_names`` order.
    """

    def __init__(self, model: mujoco.MjModel, joint_names: tuple[str, ...]) -> None:
        self.model = model
        self.data = mujoco.MjData(model)
        self.data.qpos[:] = posture_qpos(model)
        root = model.joint("root").id
        a = int(model.jnt_qposadr[root])
        self.data.qpos[a : a + 7] = (0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0)
        self.qadr = np.array([model.jnt_qposadr[model.joint(n).id] for n in joint_names])
        self.sites = np.array([model.site(f"{s}_ankle").id for s in SIDES])
        trunk = model.body(trunk_body_name()).id
        if model.body_parentid[trunk] != 0:
            raise ValueError("the trunk must be the floating base")
        feet = [model.body(foot_body_name(s)).id for s in SIDES]
        #: foot subtree mass (kg) and its mass centre in the ankle-site frame (m), at q = 0
        mujoco.mj_kinematics(model, self.data)
        mujoco.mj_comPos(model, self.data)
        self.foot_mass = np.array([float(model.body_subtreemass[b]) for b in feet])
        com = []
        for i, b in enumerate(feet):
            R = self.data.site_xmat[self.sites[i]].reshape(3, 3)
            com.append(R.T @ (self.data.subtree_com[b] - self.data.site_xpos[self.sites[i]]))
        self.foot_com = np.array(com)

    def ankles(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Ankle positions (2, 3) and orientations (2, 3, 3) in the pelvis frame."""
        d = self.data
        d.qpos[self.qadr] = q
        mujoco.mj_kinematics(self.model, d)
        return d.site_xpos[self.sites].copy(), d.site_xmat[self.sites].reshape(2, 3, 3).copy()


@dataclass
class EstimatedState:
    """The controller's view of the robot at one step (world frame unless stated).

    Small vectors are plain tuples of floats (the control loop reads them one by one).

    Attributes:
        R_world_base: (3, 3) array, trunk orientation.
        p_world_base, v_world_base: pelvis position (m) and velocity (m/s), 3-tuples.
        omega_world: trunk angular velocity, rad/s, 3-tuple.
        p_world_ankle: the two ankles (left, right), m, 3-tuples.
        R_world_foot: (2, 3, 3) array, the feet's orientations.
        fz_n: floor normal force on each foot, N (foot frame z).
        cop_foot: each foot's centre of pressure relative to its ankle, foot frame, m, 2-tuples
            ((0, 0) when unloaded).
        contact: each foot's contact flag.
    """

    R_world_base: np.ndarray
    p_world_base: tuple[float, float, float]
    v_world_base: tuple[float, float, float]
    omega_world: tuple[float, float, float]
    p_world_ankle: tuple[tuple[float, float, float], tuple[float, float, float]]
    R_world_foot: np.ndarray
    fz_n: tuple[float, float]
    cop_foot: tuple[tuple[float, float], tuple[float, float]]
    contact: tuple[bool, bool]


class StateEstimator:
    """The estimator of the module docstring.

    Args:
        kin: the controller's forward kinematics.
        dt: control period, s.
        gravity: m/s^2.
        sole_z: height of the sole plane in the ankle frame (−ankle_height), m.
        p0_world_base: (3,) the pelvis at the start (standing, both feet down), m.
        attitude_time, velocity_time, position_time: filter time constants, s.
        contact_force_n: contact threshold, N.
    """

    def __init__(
        self,
        kin: LegKinematics,
        dt: float,
        gravity: float,
        sole_z: float,
        p0_world_base: np.ndarray,
        *,
        attitude_time: float,
        velocity_time: float,
        position_time: float,
        contact_force_n: float,
    ) -> None:
        self.kin = kin
        self.dt = dt
        self.gravity = gravity
        self.g2 = np.tile([0.0, 0.0, -gravity], (2, 1))
        self.sole_z = sole_z
        self.a_att = min(1.0, dt / attitude_time)
        self.a_vel = min(1.0, dt / velocity_time)
        self.a_pos = min(1.0, dt / position_time)
        self.f_on = contact_force_n
        self.f_off = 0.5 * contact_force_n
        self.foot_mass = kin.foot_mass[:, None]
        self.foot_com = kin.foot_com.tolist()
        self.quat: tuple[float, float, float, float] | None = None
        self.p = [float(v) for v in p0_world_base]
        self.v = [0.0, 0.0, 0.0]
        self.contact = [True, True]  # standing at the start
        self.anchor: list[list[float]] | None = None
        self.rel_prev: list[list[float]] | None = None

    def update(
        self,
        reading: SensorReading,
        truth: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
        acc_world_foot: np.ndarray | None = None,
    ) -> EstimatedState:
        """One step. ``truth`` = (quat_wxyz, p, v) of the trunk from the simulator replaces the
        attitude, position and velocity estimates (``sim.state: ground_truth``);
        ``acc_world_foot`` (2, 3): the feet's commanded accelerations.

        The floor wrench on each foot, in the foot frame: F = −f − W and τ = −τ_s − c_f × W,
        with f, τ_s the sensor's force and torque (what the foot receives from the shank) and
        W = m_f R_footᵀ(g − a_f) the load of the foot's own mass: its weight, and its inertia
        when the foot's acceleration a_f is known (the commanded swing), so that a swinging
        foot that brakes reads no floor force.

        Written with scalars: the loop runs at 1 kHz and numpy's overhead on 3-vectors would
        dominate its cost."""
        dt = self.dt
        gx, gy, gz = reading.gyro_rad_s.tolist()
        # 1. attitude: integrate the gyro, pull towards the IMU's orientation (nlerp)
        mw, mx, my, mz = reading.imu_quat_wxyz.tolist()
        if self.quat is None:
            w, x, y, z = mw, mx, my, mz
        else:
            w, x, y, z = self.quat
            hx, hy, hz = 0.5 * dt * gx, 0.5 * dt * gy, 0.5 * dt * gz
            w, x, y, z = (
                w - x * hx - y * hy - z * hz,
                x + w * hx + y * hz - z * hy,
                y + w * hy - x * hz + z * hx,
                z + w * hz + x * hy - y * hx,
            )
            if w * mw + x * mx + y * my + z * mz < 0.0:
                mw, mx, my, mz = -mw, -mx, -my, -mz
            a, b = self.a_att, 1.0 - self.a_att
            w, x, y, z = b * w + a * mw, b * x + a * mx, b * y + a * my, b * z + a * mz
            nrm = 1.0 / math.sqrt(w * w + x * x + y * y + z * z)
            w, x, y, z = w * nrm, x * nrm, y * nrm, z * nrm
        self.quat = (w, x, y, z)
        if truth is not None:
            w, x, y, z = truth[0].tolist()
        r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
        r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
        r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        R = np.array(((r00, r01, r02), (r10, r11, r12), (r20, r21, r22)))
        # 2. contact and CoP from the F/T sensors
        p_rel, R_rel = self.kin.ankles(reading.q_rad[: self.kin.qadr.size])
        R_foot = R @ R_rel  # (2, 3, 3)
        g_eff = self.g2 if acc_world_foot is None else self.g2 - acc_world_foot
        W = (self.foot_mass * np.einsum("nji,nj->ni", R_foot, g_eff)).tolist()
        f_s, t_s = reading.force_n.tolist(), reading.torque_nm.tolist()
        fz, cop, contact = [0.0, 0.0], [(0.0, 0.0), (0.0, 0.0)], [False, False]
        zs = self.sole_z
        for i in (0, 1):
            (wx, wy, wz), (cx, cy, cz), (fx_, fy_, fz_), (tx_, ty_, _) = (
                W[i],
                self.foot_com[i],
                f_s[i],
                t_s[i],
            )
            Fx, Fy, Fz = -fx_ - wx, -fy_ - wy, -fz_ - wz
            tau_x = -tx_ - (cy * wz - cz * wy)
            tau_y = -ty_ - (cz * wx - cx * wz)
            fz[i] = Fz
            contact[i] = Fz > (self.f_off if self.contact[i] else self.f_on)
            if Fz > self.f_off:
                cop[i] = ((zs * Fx - tau_y) / Fz, (tau_x + zs * Fy) / Fz)
        # 3. leg odometry: rel_i = R r_i, the ankle relative to the pelvis in the world
        rel = (p_rel @ R.T).tolist()
        p, v = self.p, self.v
        if self.anchor is None:
            self.anchor = [[p[c] + rel[i][c] for c in range(3)] for i in (0, 1)]
            self.rel_prev = rel
        for i in (0, 1):
            if contact[i] and not self.contact[i]:  # touch-down: a new anchor
                self.anchor[i] = [p[c] + rel[i][c] for c in range(3)]
        wl = fz[0] if contact[0] and fz[0] > 0.0 else 0.0
        wr = fz[1] if contact[1] and fz[1] > 0.0 else 0.0
        # 4. velocity and position: accelerometer, corrected by leg odometry
        ax_, ay_, az_ = reading.acc_m_s2.tolist()
        acc = (
            r00 * ax_ + r01 * ay_ + r02 * az_,
            r10 * ax_ + r11 * ay_ + r12 * az_,
            r20 * ax_ + r21 * ay_ + r22 * az_ - self.gravity,
        )
        tot = wl + wr
        an, rp = self.anchor, self.rel_prev
        for c in range(3):
            v[c] += acc[c] * dt
            p[c] += v[c] * dt
            if tot > 0.0:
                p_kin = (wl * (an[0][c] - rel[0][c]) + wr * (an[1][c] - rel[1][c])) / tot
                v_kin = -(wl * (rel[0][c] - rp[0][c]) + wr * (rel[1][c] - rp[1][c])) / (tot * dt)
                v[c] += self.a_vel * (v_kin - v[c])
                p[c] += self.a_pos * (p_kin - p[c])
        self.rel_prev = rel
        self.contact = contact
        if truth is None:
            pb, vb = (p[0], p[1], p[2]), (v[0], v[1], v[2])
        else:
            pb, vb = tuple(truth[1].tolist()), tuple(truth[2].tolist())
        om = (
            r00 * gx + r01 * gy + r02 * gz,
            r10 * gx + r11 * gy + r12 * gz,
            r20 * gx + r21 * gy + r22 * gz,
        )
        return EstimatedState(
            R_world_base=R,
            p_world_base=pb,
            v_world_base=vb,
            omega_world=om,
            p_world_ankle=tuple(
                (pb[0] + rel[i][0], pb[1] + rel[i][1], pb[2] + rel[i][2]) for i in (0, 1)
            ),
            R_world_foot=R_foot,
            fz_n=(fz[0], fz[1]),
            cop_foot=(cop[0], cop[1]),
            contact=(contact[0], contact[1]),
        )
