"""The controller's rigid-body model of the robot: pinocchio, built from the simulator's own MJCF.

The whole-body controller (:mod:`antislip.sim.wbc`) needs the joint-space inertia M(q), the
bias forces h(q, v), frame Jacobians and their drifts, the CoM and the centroidal momentum
matrix of the robot at every control step. pinocchio computes them with the recursive
algorithms of Featherstone (CRBA, RNEA, CCRBA) in microseconds, so they are not written here.

One source of the model: the MJCF that :func:`antislip.sim.model.build_spec` writes for the
configuration (the Table 1 robot built from ``cfg.robot``, or a robot from its URDF), read by
``pinocchio.buildModelFromMJCF``. Then every joint but the free base, the 12 leg joints and the
waist is locked at its posture (``pinocchio.buildReducedModel``): the sole pads' slides (their
springs belong to the floor, not to the controller's model; their 2 g masses stay on the feet),
and a described robot's arms, head and fingers, which the simulator holds with position servos.
The controller's model has the nominal masses; ``sim.model_error`` changes only the plant.

Conventions: pinocchio's free-flyer configuration is (x, y, z, qx, qy, qz, qw), its velocity
(v_base, ω_base) in the base (trunk) frame. World x forward, y left, z up; SI units.
"""

from __future__ import annotations

import os
import tempfile
from dataclasses import dataclass

import mujoco
import numpy as np
import pinocchio as pin

from ..config import Config
from .model import WAIST_JOINT, build_spec, posture_qpos

__all__ = ["RobotDynamics", "robot_dynamics"]

_COMPOSITE = "Composite_"  # pinocchio's name for several MuJoCo hinges of one body


@dataclass(frozen=True)
class _JointMap:
    """Where each controlled MuJoCo joint sits in the reduced pinocchio model."""

    idx_q: np.ndarray  # (n,) into pinocchio's q
    idx_v: np.ndarray  # (n,) into pinocchio's v


class RobotDynamics:
    """pinocchio's model of the controller's robot (module docstring).

    Args:
        cfg: the configuration (the robot, ``robot.waist_yaw``).
        joint_names: the 12 leg joints in the plan's order.

    Attributes:
        model, data: the reduced pinocchio model and its data.
        joints: the actuated joints in order: ``joint_names``, then the waist when there is one.
        idx_q, idx_v: (n,) each actuated joint's index into q and v.
        foot_frames: (2,) the frame ids of the ankle sites (left, right): the ankle centres with
            the feet's orientations.
        mass_kg: total mass.
    """

    def __init__(self, cfg: Config, joint_names: tuple[str, ...]) -> None:
        spec = build_spec(cfg)
        mj = spec.compile()
        fd, path = tempfile.mkstemp(suffix=".xml")
        try:
            with os.fdopen(fd, "w") as fh:
                fh.write(spec.to_xml())
            full = pin.buildModelFromMJCF(path)
        finally:
            os.unlink(path)
        keep = list(joint_names) + ([WAIST_JOINT] if cfg.robot.waist_yaw else [])
        subjoints = self._subjoints(full, mj)
        q_post = self._pin_q(full, mj, subjoints, posture_qpos(mj))
        lock = [
            j
            for j in range(2, full.njoints)  # 1 is the free base
            if not set(subjoints[j]) & set(keep)
        ]
        self.model = pin.buildReducedModel(full, lock, q_post)
        self.data = self.model.createData()
        sub = self._subjoints(self.model, mj)
        where_q, where_v = {}, {}
        for j in range(2, self.model.njoints):
            jm = self.model.joints[j]
            for i, name in enumerate(sub[j]):
                where_q[name] = jm.idx_q + i
                where_v[name] = jm.idx_v + i
        missing = [n for n in keep if n not in where_v]
        if missing or self.model.nv != 6 + len(keep):
            raise ValueError(f"the controller's model lacks joints {missing} (nv {self.model.nv})")
        self.joints = tuple(keep)
        self.idx_q = np.array([where_q[n] for n in keep])
        self.idx_v = np.array([where_v[n] for n in keep])
        self.foot_frames = tuple(
            int(self.model.getFrameId(f"{s}_ankle")) for s in ("left", "right")
        )
        self.mass_kg = float(pin.computeTotalMass(self.model))
        self.q0 = pin.neutral(self.model)

    @staticmethod
    def _subjoints(model: pin.Model, mj: mujoco.MjModel) -> list[tuple[str, ...]]:
        """The MuJoCo joint names behind each pinocchio joint (a composite holds a body's
        hinges in MuJoCo's order)."""
        out: list[tuple[str, ...]] = [(), ()]
        for j in range(2, model.njoints):
            name = model.names[j]
            if name.startswith(_COMPOSITE):
                body = int(mj.joint(name[len(_COMPOSITE) :]).bodyid[0])
                names = tuple(
                    mj.joint(i).name for i in range(mj.njnt) if int(mj.jnt_bodyid[i]) == body
                )
            else:
                names = (name,)
            out.append(names)
        return out

    @staticmethod
    def _pin_q(model: pin.Model, mj: mujoco.MjModel, sub, qpos: np.ndarray) -> np.ndarray:
        """pinocchio's q of MuJoCo's ``qpos`` (free base: wxyz → xyzw)."""
        q = pin.neutral(model)
        for j in range(2, model.njoints):
            jm = model.joints[j]
            for i, name in enumerate(sub[j]):
                q[jm.idx_q + i] = qpos[mj.jnt_qposadr[mj.joint(name).id]]
        q[:3] = qpos[:3]
        q[3:7] = (qpos[4], qpos[5], qpos[6], qpos[3])
        return q

    def configuration(
        self,
        p_world_base: np.ndarray,
        R_world_base: np.ndarray,
        q_joints: np.ndarray,
    ) -> np.ndarray:
        """pinocchio's q of a base pose and the actuated joints' angles (``joints`` order)."""
        q = self.q0.copy()
        q[:3] = p_world_base
        q[3:7] = pin.Quaternion(np.asarray(R_world_base, dtype=float)).coeffs()
        q[self.idx_q] = q_joints
        return q

    def velocity(
        self,
        R_world_base: np.ndarray,
        v_world_base: np.ndarray,
        omega_world: np.ndarray,
        qd_joints: np.ndarray,
    ) -> np.ndarray:
        """pinocchio's v: the base's linear and angular velocity in the base frame, then the
        actuated joints' speeds."""
        v = np.zeros(self.model.nv)
        Rt = np.asarray(R_world_base).T
        v[:3] = Rt @ np.asarray(v_world_base)
        v[3:6] = Rt @ np.asarray(omega_world)
        v[self.idx_v] = qd_joints
        return v


def robot_dynamics(cfg: Config, joint_names: tuple[str, ...]) -> RobotDynamics:
    """The controller's model of ``cfg``'s robot (:class:`RobotDynamics`)."""
    return RobotDynamics(cfg, tuple(joint_names))
