"""Controllers behind one small interface, and the joint reference they share.

Every controller turns, at each control step, the robot's sensors into one actuator command per
joint, and says which plan sample it is playing (:class:`Controller`). Three implement it:

- :class:`OpenLoopPlayback` (``sim.control: open_loop``): the paper's verification. The plan's
  joint trajectory is replayed through the servos, whatever the sensors say;
- :class:`antislip.sim.stabilizer.Stabilizer` (``sim.control: stabilized``): a balance
  stabilizer that reads the IMU, the F/T sensors and the encoders;
- :class:`antislip.sim.wbc.WholeBodyController` (``sim.control: wbc``): joint torques from one
  QP per step, on the same sensors (torque drives, ``sim.actuation: torque``).

Servo targets
-------------
MuJoCo's position actuator gives τ = kp(u − q) − kv q̇ (``sim/model.py``). The target

    u = q_cmd + (kv/kp) q̇_cmd + τ_ff / kp

therefore gives exactly τ = kp(q_cmd − q) + kv(q̇_cmd − q̇) + τ_ff (the force is linear in u,
and MuJoCo still integrates the −kv q̇ term implicitly), below the torque limit. q_cmd is the
plan's ``q`` plus, with ``sim.compensate_pads``, the joint offsets that lengthen each loaded leg
by its pads' planned compression; q̇_cmd its central difference; τ_ff the inverse-dynamics
feed-forward of :func:`antislip.sim.inverse.feedforward` (``sim.feedforward:
inverse_dynamics``), which removes the servos' sag under the load. All are computed once from
the plan (:func:`joint_reference`); the controller reads only the sample it plays.

The waist yaw joint (``robot.waist_yaw``) has its own reference (:class:`WaistReference`, the
same law on φ_ref = ``plan.waist``, its central difference and the inverse dynamics' waist
torque), played open loop by the simulation loop at the sample the controller plays
(``plan_index``; the rate term dropped while the stabilizer's clock waits at a lift-off): no
controller feeds the waist back.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Protocol

import mujoco
import numpy as np

from ..planner import GaitPlan
from .inverse import feedforward
from .sensors import SensorReading

__all__ = [
    "Controller",
    "JointReference",
    "WaistReference",
    "joint_reference",
    "waist_reference",
    "OpenLoopPlayback",
]


@dataclass(frozen=True)
class WaistReference:
    """The waist yaw servo's reference (``robot.waist_yaw``), per plan sample; open loop (the
    stabilizer does not feed the waist back).

    Attributes:
        q: (N,) φ_ref, the plan's ``waist`` (zeros without it: the waist holds 0), rad.
        qd: (N,) its rate (central differences), rad/s.
        tau_ff: (N,) the waist's inverse-dynamics torque (``FeedForward.tau_waist``), N*m
            (zeros with ``sim.feedforward: none``).
        kv_over_kp: servo damping over stiffness, s. kp: servo stiffness, N*m/rad.
    """

    q: np.ndarray
    qd: np.ndarray
    tau_ff: np.ndarray
    kv_over_kp: float
    kp: float

    @functools.cached_property
    def u(self) -> np.ndarray:
        """(N,) servo targets u = φ_ref + (kv/kp) φ̇_ref + τ_ff/kp, rad."""
        return self.q + self.kv_over_kp * self.qd + self.tau_ff / self.kp

    @functools.cached_property
    def u_hold(self) -> np.ndarray:
        """(N,) the targets while the plan's clock holds a sample (no rate term), rad."""
        return self.q + self.tau_ff / self.kp

    def targets(self) -> tuple[list[float], list[float]]:
        """:attr:`u` and :attr:`u_hold` as lists (the simulation loop reads scalars)."""
        return self.u.tolist(), self.u_hold.tolist()


@dataclass(frozen=True)
class JointReference:
    """The plan's joint-space reference, per plan sample (N samples, 12 joints).

    Attributes:
        q: (N, 12) joint targets (the plan's ``q`` plus the pad compensation), rad.
        qd: (N, 12) their rate, rad/s.
        tau_ff: (N, 12) feed-forward torques, N*m (zeros with ``sim.feedforward: none``).
        jac_inv: (N, 2, 6, 6) the inverse of each ankle's Jacobian over its leg's joints (world
            frame, trunk fixed) at the planned configuration: Δq_leg = J⁻¹ Δx_ankle.
        lift0: pelvis raise of the pad compensation at t = 0, m.
        kv_over_kp: servo damping over stiffness, s.
        kp: servo stiffness, N*m/rad.
        waist: the waist yaw servo's reference (:class:`WaistReference`) on a model with the
            waist (``robot.waist_yaw``), else None.
    """

    q: np.ndarray
    qd: np.ndarray
    tau_ff: np.ndarray
    jac_inv: np.ndarray
    lift0: float
    kv_over_kp: float
    kp: float
    waist: WaistReference | None = None

    @functools.cached_property
    def u(self) -> np.ndarray:
        """(N, 12) servo targets u = q + (kv/kp) q̇ + τ_ff/kp (module docstring), rad."""
        return self.q + self.kv_over_kp * self.qd + self.tau_ff / self.kp

    @functools.cached_property
    def u_hold(self) -> np.ndarray:
        """(N, 12) the targets while the plan's clock holds a sample: u without the rate term."""
        return self.q + self.tau_ff / self.kp

    def ctrl(self, k: int) -> np.ndarray:
        """The servo target u of plan sample k."""
        return self.u[k]


def _rate(x: np.ndarray, dt: float) -> np.ndarray:
    return np.gradient(x, dt, axis=0) if x.shape[0] > 1 else np.zeros_like(x)


def joint_reference(
    plan: GaitPlan,
    model: mujoco.MjModel,
    *,
    feedforward_mode: str,
    compensate_pads: bool,
    kp: float,
    kv: float,
) -> JointReference:
    """The reference of the module docstring for ``plan`` on the nominal ``model``."""
    q = np.asarray(plan.q, dtype=float)
    if q.ndim != 2 or q.shape[1] != len(plan.joint_names) or q.shape[0] < 1:
        raise ValueError(f"plan.q must be (N, {len(plan.joint_names)}), got {q.shape}")
    if not (np.all(np.isfinite(q)) and np.all(np.isfinite(plan.pelvis))):
        raise ValueError("plan.q / plan.pelvis hold non-finite values")
    ff = feedforward(plan, model, pads=compensate_pads)
    tau = ff.tau if feedforward_mode == "inverse_dynamics" else np.zeros_like(q)
    qc = q + ff.dq_pads
    return JointReference(
        q=qc,
        qd=_rate(qc, plan.dt),
        tau_ff=tau,
        jac_inv=np.linalg.inv(ff.jac),
        lift0=float(np.mean(ff.delta[0])),
        kv_over_kp=kv / kp,
        kp=kp,
        waist=waist_reference(plan, ff.tau_waist, feedforward_mode=feedforward_mode, kp=kp, kv=kv),
    )


def waist_reference(
    plan: GaitPlan,
    tau_waist: np.ndarray | None,
    *,
    feedforward_mode: str,
    kp: float,
    kv: float,
) -> WaistReference | None:
    """The waist servo's reference: φ_ref = ``plan.waist`` (0 without it), its central
    difference, and ``tau_waist`` (the inverse dynamics' waist row; None: the model has no
    waist, and neither has the reference) as the feed-forward with ``inverse_dynamics``."""
    if tau_waist is None:
        return None
    n = plan.t.size
    if plan.waist is None:
        phi = np.zeros(n)
    else:
        phi = np.asarray(plan.waist, dtype=float)
        if phi.shape != (n,) or not np.all(np.isfinite(phi)):
            raise ValueError(f"plan.waist must be ({n},) finite values, got {phi.shape}")
    tau = (
        np.asarray(tau_waist, dtype=float)
        if feedforward_mode == "inverse_dynamics"
        else np.zeros(n)
    )
    return WaistReference(q=phi, qd=_rate(phi, plan.dt), tau_ff=tau, kv_over_kp=kv / kp, kp=kp)


class Controller(Protocol):
    """What the simulation loop needs from a controller."""

    #: ``open_loop`` or ``stabilized``
    name: str

    def command(self, k: int, reading: SensorReading, truth=None) -> np.ndarray:
        """The actuator targets u (12,) of control step k, from this step's sensor reading
        (``truth``: the simulator's trunk state, for ``sim.state: ground_truth`` only)."""
        ...

    @property
    def plan_index(self) -> int:
        """The plan sample the last command played."""
        ...

    @property
    def done(self) -> bool:
        """True once the last plan sample has been played."""
        ...

    def log(self) -> dict[str, np.ndarray]:
        """The controller's own time series (what it estimated and commanded), per step."""
        ...


class OpenLoopPlayback:
    """The plan replayed through the servos: u_k of plan sample k at step k (no feedback)."""

    name = "open_loop"

    def __init__(self, ref: JointReference) -> None:
        self.table = ref.u
        self.n = self.table.shape[0]
        self._k = -1

    def command(self, k: int, reading: SensorReading, truth=None) -> np.ndarray:
        self._k = k
        return self.table[k]

    @property
    def plan_index(self) -> int:
        return self._k

    @property
    def done(self) -> bool:
        return self._k >= self.n - 1

    def log(self) -> dict[str, np.ndarray]:
        return {}
