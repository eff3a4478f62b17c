"""Play a :class:`~antislip.planner.GaitPlan` open loop on the MuJoCo robot and measure it.

No stabiliser (the paper has none): the joint trajectories of the plan go to the servos at the
plan's 1 ms period and the robot walks or falls on its own.

Servo law
---------
Each joint has MuJoCo's position actuator with damping (``model.py``):
τ = kp·(u − q) − kv·q̇. Feeding ``u = q_ref + (kv/kp)·q̇_ref`` gives exactly

    τ = kp·(q_ref − q) + kv·(q̇_ref − q̇),

the same force as adding kv·q̇_ref through ``qfrc_applied`` (the force is linear in u), with the
−kv·q̇ term still integrated implicitly by MuJoCo. q̇_ref is the central difference of
``plan.q`` (``np.gradient``). Sample k of the plan drives the step from t_k to t_k+1
(zero-order hold); everything recorded for sample k (sensors, contacts, poses) comes from the
forward pass of that step, i.e. the state at t_k.

Initial state
-------------
Trunk upright with the pelvis at ``plan.pelvis[0]`` lowered by the static pad compression, joints
at ``q[0]``, zero velocity, every pad slide joint pre-compressed by the same amount: standing on
both feet with the ZMP between them each pad carries its Simpson share w_i·N/2, so all pads
compress by (m g / 2) / (the foot's total pad stiffness), read from the model (0.25 mm). No
separate settling phase: the small residual (the contacts' own soft penetration, ~0.1 mm) dies
out within ~0.1 s of the plan's ≥ 1.8 s of standing.

Feed-forward (``sim.feedforward: inverse_dynamics``)
---------------------------------------------------
Deflection compensation, still open loop: the joint torques the planned motion needs,
τ_ff (:func:`antislip.sim.inverse.feedforward_torques`: MuJoCo inverse dynamics of the plan's
kinematic replay minus the floor wrench mapped through the foot Jacobians, the support foot
taking the wrench in single support, the two feet sharing it by the ZMP's position in double
support), are computed once before the run and added to the servo by shifting its target:
u = q_ref + (kv/kp)·q̇_ref + τ_ff/kp gives τ = kp(q_ref − q) + kv(q̇_ref − q̇) + τ_ff. With it
the servos no longer sag under the load (gravity, inertia); nothing is measured on the robot.
``none`` is pure position playback. ``sim.compensate_pads`` (default true) also lengthens
each loaded leg by the planned compression of its pads, δ = f_z / K_foot
(:func:`antislip.sim.inverse.feedforward`): Δq = J⁻¹(0, 0, −δ, 0, 0, 0) is added to the
target (and kv/kp·Δq̇), and the initial pelvis is raised by δ at t = 0 so the
robot starts in equilibrium. ``q_ref`` and the tracking error stay those of ``plan.q``.

Known sensitivity
-----------------
The planned swing height ends as z ∝ τ³ (zero velocity and acceleration at touch-down), so a
height error of the support side of 2 mm (pad compression ~0.5 mm under the full weight, servo
sag, ~0.3° trunk roll towards the swing side) moves the first touch-down ~50 ms early; the foot
bounces and the landing can end up late, with the ZMP near the toe, where the sole yaws. This is
the open-loop playback of the plan, kept as it is with ``feedforward: none``; the
``inverse_dynamics`` feed-forward removes the servo part of the sag.

Measured ZMP (ankle 6-axis F/T sensors)
---------------------------------------
MuJoCo's force/torque sensor at the ankle site (on the foot) reports, in the site frame, the
force f and torque τ (about the site) that the foot subtree receives from its parent, the shank
(a standing foot reads f_z ≈ −(weight above)). Rotated to the world (f_w, τ_w), static balance of
the foot subtree (mass m_f, centre c) under the shank's wrench, its weight W = −m_f g e_z and the
floor's force F acting at the foot's CoP p on the floor (z = 0; no horizontal floor moment there):

    F = −f_w − W,   (p − a) × F = K_h  with  K = −τ_w − (c − a) × W   (a: ankle site),

whose horizontal part gives, with d = a_z (ankle above the floor),

    p_x = a_x − (K_y + d F_x)/F_z,   p_y = a_y + (K_x − d F_y)/F_z.

With a massless foot (W = 0, K = −τ_w, F = −f_w) this is Kajita's formula
p_x = a_x − (τ_y + f_x d)/f_z, p_y = a_y − (−τ_x + f_y d)/f_z in the sensor's own signs; the
foot's weight (known statically) is included so that p is the true whole-robot CoP for a support
foot at rest. The two feet combine as p = Σ p_i F_z,i / Σ F_z,i over the feet with
F_z,i ≥ ``FT_MIN_FZ`` (20 N); NaN when neither foot is loaded. ``zmp_pads`` gives the CoP of the
pad contact forces themselves (ground truth) for comparison.

Sole yaw moment
---------------
``sole_mz_feet[:, i]``: the yaw moment the floor exerts on foot i through its pad contacts,
about the vertical axis through its ankle, M_z = Σ ((p_j − a) × f_j)_z (contact points p_j,
floor forces f_j). Its sign matches ``plan.mz_required`` (the moment the floor must supply, Eq. 2
of the paper). ``sole_mz``: the support foot's value in single support, the sum of both feet's
values (each about its own ankle) in double support. ``mz_permissible`` = μ_s·N·r̄ with N the
support foot's measured pad normal force (the sum of both in double support) and r̄ the sole's
mean radius (Eq. 12).

Slip
----
A foot is in contact while its pads carry ≥ ``CONTACT_MIN_N`` (20 N). ``foot_yaw_slip_deg`` is the
foot's yaw (about world z, from its orientation) minus its yaw at its last touch-down (the first
sample of the current contact; t = 0 for the initial stance), NaN while the foot is unloaded.

Fall and instability
--------------------
The run stops (without raising) when the pelvis is below ``cfg.sim.fall_height`` or the trunk tilts
more than ``cfg.sim.fall_tilt_deg`` (``fell: true``), or when MuJoCo becomes unstable (non-finite
state, or a bad-acceleration warning, after which MuJoCo resets the state; ``unstable: true`` and
``instability`` says why). Metrics then cover the samples simulated so far.

Determinism: a fresh model and ``MjData`` every run, no randomness; the same plan gives the same
arrays and metrics.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..footsteps import DOUBLE, LEFT, RIGHT
from ..friction import mean_radius_rectangle
from ..io import write_json, write_npz
from ..planner import GaitPlan
from . import contact
from .inverse import feedforward as _feedforward
from .model import SIDES, build_model, foot_body_name, sensor_name

__all__ = ["simulate", "SimResult", "FT_MIN_FZ", "CONTACT_MIN_N", "TOUCHDOWN_SKIP_S"]

FT_MIN_FZ = 20.0  # [N] a foot enters the F/T ZMP only with at least this normal force
CONTACT_MIN_N = 20.0  # [N] pad normal force above which a foot counts as on the floor
TOUCHDOWN_SKIP_S = 0.040  # [s] ZMP metrics leave out this long after each touch-down
PROGRESS_EVERY = 100  # [steps] between progress callbacks

#: The headline metrics of a run (the case table, sweep rows).
METRIC_KEYS = (
    "max_abs_yaw_deg",
    "final_yaw_deg",
    "max_zmp_error_m",
    "rms_zmp_error_m",
    "min_zmp_margin_m",
    "frac_single_support_mz_over_permissible",
    "max_foot_yaw_slip_deg",
    "distance_m",
    "fell",
    "realtime_factor",
)

ARRAY_NAMES = (
    "t",
    "zmp_measured",
    "zmp_ref",
    "zmp_pads",
    "sole_mz",
    "sole_mz_feet",
    "mz_permissible",
    "mz_required",
    "yaw_deg",
    "trunk_tilt_deg",
    "base_pos",
    "ankle_pos",
    "foot_yaw_slip_deg",
    "normal_force",
    "support",
    "q",
    "q_ref",
)


@dataclass(frozen=True)
class SimResult:
    """The simulated walk, sampled at the plan's dt (N samples simulated; N < plan length after
    a fall). World frame, SI units; arrays are read-only.

    Attributes:
        t: (N,) s.
        zmp_measured: (N, 2) ZMP from the two ankle F/T sensors, m (NaN: no foot loaded).
        zmp_ref: (N, 2) the plan's reference ZMP, m.
        zmp_pads: (N, 2) CoP of all pad contact forces (ground truth), m.
        sole_mz: (N,) floor yaw moment on the support sole(s) (module docstring), N*m.
        sole_mz_feet: (N, 2) per foot (left, right), about its own ankle, N*m.
        mz_permissible: (N,) μ_s·N_measured·r̄, N*m.
        mz_required: (N,) the plan's required yaw moment (Eq. 9), N*m.
        yaw_deg: (N,) trunk yaw from the IMU quaternion, deg.
        trunk_tilt_deg: (N, 2) trunk roll and pitch from the IMU quaternion (Z-Y-X Euler), deg.
        base_pos: (N, 3) pelvis (trunk frame origin), m.
        ankle_pos: (N, 2, 3) ankle centres (left, right), m.
        foot_yaw_slip_deg: (N, 2) each foot's yaw since its last touch-down, deg (NaN in the air).
        normal_force: (N, 2) pad normal force per foot, N.
        support: (N,) the plan's support phase (0 double, 1 left, 2 right).
        q, q_ref: (N, 12) measured and planned joint angles, rad (``plan.joint_names``).
        metrics: scalar results (see :func:`simulate`).
    """

    t: np.ndarray
    zmp_measured: np.ndarray
    zmp_ref: np.ndarray
    zmp_pads: np.ndarray
    sole_mz: np.ndarray
    sole_mz_feet: np.ndarray
    mz_permissible: np.ndarray
    mz_required: np.ndarray
    yaw_deg: np.ndarray
    trunk_tilt_deg: np.ndarray
    base_pos: np.ndarray
    ankle_pos: np.ndarray
    foot_yaw_slip_deg: np.ndarray
    normal_force: np.ndarray
    support: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray
    metrics: dict[str, Any] = field(default_factory=dict)

    @property
    def fell(self) -> bool:
        """True when the robot fell (pelvis too low or trunk tilted too far)."""
        return bool(self.metrics.get("fell"))

    @property
    def completed(self) -> bool:
        """True when the whole plan was played without a fall or an instability."""
        return bool(self.metrics.get("completed"))

    def arrays(self) -> dict[str, np.ndarray]:
        """The time series by name (what ``sim.npz`` holds)."""
        return {k: getattr(self, k) for k in ARRAY_NAMES}

    def save(self, out_dir: str | Path) -> tuple[Path, Path]:
        """Write ``sim.npz`` and ``metrics.json`` into ``out_dir`` (created if needed).

        Each file goes to a temporary file in ``out_dir`` first and is renamed into place, so a
        failure never leaves a partial output file. Returns the two paths.
        """
        out = Path(out_dir)
        return write_npz(out / "sim.npz", self.arrays()), write_json(
            out / "metrics.json", self.metrics
        )


def _first_diff(x: np.ndarray, dt: float) -> np.ndarray:
    return np.gradient(x, dt, axis=0) if x.shape[0] > 1 else np.zeros_like(x)


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


def _nanmax(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.max(x)) if x.size else float("nan")


def _rms(x: np.ndarray) -> float:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else float("nan")


# --------------------------------------------------------------------------- per-step read-out


class _Recorder:
    """Per-step raw copies (sensordata and the pad contacts) into preallocated buffers.

    Contacts go to a chunk buffer that is reduced to per-foot floor wrenches every ``CHUNK``
    steps (bounded memory); :meth:`reduce` turns the sensor rows into poses at the end."""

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
        self.q_adr = np.array([self.adr(f"{nm}_q") for nm in joint_names])
        self.pos_adr = [self.adr(sensor_name("pos", s)) for s in SIDES]
        c, cap = self.CHUNK, self.cap
        self.ncon = np.zeros(c, dtype=int)
        self.c_geom = np.zeros((c, cap, 2), dtype=np.int32)
        self.c_pos = np.zeros((c, cap, 3))
        self.c_frame = np.zeros((c, cap, 9))
        self.c_f = np.zeros((c, cap, 3))  # contact frame: normal, tangent1, tangent2
        self.c_start = 0  # first step held in the chunk buffer
        self.pad_f = np.zeros((n, 2, 3))  # floor force on each foot's pads, world
        self.pad_mz = np.zeros((n, 2))  # its yaw moment about the ankle's vertical axis
        self.pad_cop_num = np.zeros((n, 2, 2))  # sum of p_xy f_z
        self._ar3 = np.arange(3)
        if model.opt.cone != mujoco.mjtCone.mjCONE_ELLIPTIC:
            raise ValueError("the recorder reads elliptic-cone contact forces")

    def adr(self, name: str) -> int:
        return int(self.model.sensor_adr[self.model.sensor(name).id])

    def record(self, k: int, data: mujoco.MjData) -> None:
        """Copy what the forward pass of the last step computed (the state at t_k)."""
        self.sens[k] = data.sensordata
        j = k - self.c_start
        if j == self.CHUNK:
            self.flush(k)
            j = 0
        n = data.ncon
        self.ncon[j] = n
        if n == 0:
            return
        if n > self.cap:
            raise RuntimeError(f"{n} contacts, more than the {self.cap} pads")
        con = data.contact
        adr = con.efc_address
        # Elliptic cones: efc_force[adr : adr + 3] = the force of geom1 on geom2 in the contact
        # frame (what mj_contactForce returns); the rows of consecutive contacts are adjacent.
        a0 = int(adr[0])
        if int(adr[-1]) - a0 == 3 * (n - 1):
            self.c_f[j, :n] = data.efc_force[a0 : a0 + 3 * n].reshape(n, 3)
        else:
            self.c_f[j, :n] = data.efc_force[adr[:, None] + self._ar3]
        self.c_frame[j, :n] = con.frame
        self.c_pos[j, :n] = con.pos
        self.c_geom[j, :n] = con.geom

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

    def reduce(self, n: int) -> None:
        """Poses, joint angles and per-foot pad wrenches of the first ``n`` samples."""
        self.flush(n)
        sd = self.sens[:n]
        self.qj = sd[:, self.q_adr]
        a = self.adr("trunk_pos")
        self.base = sd[:, a : a + 3].copy()
        qa = self.adr(sensor_name("quat"))
        self.trunk_quat_wxyz = sd[:, qa : qa + 4]
        self.site_pos = np.stack([sd[:, a : a + 3] for a in self.pos_adr], axis=1)
        quat = np.stack([sd[:, self.adr(sensor_name("quat", s)) :][:, :4] for s in SIDES], axis=1)
        self.site_mat = _quat_to_mat(quat).reshape(n, 2, 9)
        self.foot_mat = self.site_mat  # the ankle site has the foot body's orientation
        self.sub_com = np.stack([sd[:, self.adr(f"{s}_foot_com") :][:, :3] for s in SIDES], 1)
        self.pad_f = self.pad_f[:n]
        self.pad_mz = self.pad_mz[:n]
        self.pad_cop_num = self.pad_cop_num[:n]


def _quat_to_mat(q: np.ndarray) -> np.ndarray:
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


def _ft_zmp(
    model: mujoco.MjModel, rec: _Recorder, n: int, g: float
) -> tuple[np.ndarray, np.ndarray]:
    """Per-foot CoP (n, 2, 2) and floor normal force (n, 2) from the ankle F/T sensors."""
    p_foot = np.full((n, 2, 2), np.nan)
    fz = np.zeros((n, 2))
    for i, side in enumerate(SIDES):
        fa = model.sensor_adr[model.sensor(sensor_name("force", side)).id]
        ta = model.sensor_adr[model.sensor(sensor_name("torque", side)).id]
        f_site = rec.sens[:n, fa : fa + 3]
        t_site = rec.sens[:n, ta : ta + 3]
        R = rec.site_mat[:n, i].reshape(n, 3, 3)
        f_w = np.einsum("nij,nj->ni", R, f_site)
        t_w = np.einsum("nij,nj->ni", R, t_site)
        m_sub = float(model.body_subtreemass[rec.foot_ids[i]])
        W = np.array([0.0, 0.0, -m_sub * g])
        a = rec.site_pos[:n, i]
        F = -f_w - W
        K = -t_w - np.cross(rec.sub_com[:n, i] - a, W)
        d = a[:, 2]
        with np.errstate(divide="ignore", invalid="ignore"):
            px = a[:, 0] - (K[:, 1] + d * F[:, 0]) / F[:, 2]
            py = a[:, 1] + (K[:, 0] - d * F[:, 1]) / F[:, 2]
        ok = F[:, 2] >= FT_MIN_FZ
        p_foot[ok, i, 0] = px[ok]
        p_foot[ok, i, 1] = py[ok]
        fz[:, i] = F[:, 2]
    return p_foot, fz


def _combine(p_foot: np.ndarray, fz: np.ndarray) -> np.ndarray:
    w = np.where(np.isfinite(p_foot[:, :, 0]) & (fz >= FT_MIN_FZ), fz, 0.0)
    tot = w.sum(axis=1)
    num = np.einsum("nf,nfc->nc", w, np.nan_to_num(p_foot))
    out = np.full((p_foot.shape[0], 2), np.nan)
    ok = tot > 0
    out[ok] = num[ok] / tot[ok, None]
    return out


def _rect_margin(local_xy: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """Signed distance (m) of points to the edge of [−hx, hx] x [−hy, hy]: > 0 inside."""
    dx = np.abs(local_xy[:, 0]) - hx
    dy = np.abs(local_xy[:, 1]) - hy
    inside = (dx <= 0) & (dy <= 0)
    out_d = np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))
    return np.where(inside, -np.maximum(dx, dy), -out_d)


def _yaw_from_mat(R9: np.ndarray) -> np.ndarray:
    return np.unwrap(np.arctan2(R9[..., 3], R9[..., 0]), axis=0)


# --------------------------------------------------------------------------- public


def simulate(
    plan: GaitPlan,
    *,
    mu: float | None = None,
    kp: float | None = None,
    kv: float | None = None,
    feedforward: str | None = None,
    compensate_pads: bool | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """Play ``plan`` open loop on the MuJoCo robot of ``plan.config`` (see module docstring).

    Args:
        plan: from :func:`antislip.plan`; its ``dt`` must equal ``config.sim.timestep``.
        mu: floor/pad friction coefficient (-); default ``ground.mu_static``.
        kp: servo stiffness, N*m/rad; default ``sim.kp``.
        kv: servo damping, N*m*s/rad; default ``sim.kv``.
        feedforward: ``none`` or ``inverse_dynamics`` (module docstring); default
            ``sim.feedforward``.
        compensate_pads: with ``inverse_dynamics``, also lengthen each loaded leg by its pads'
            planned compression (module docstring); ignored with ``none``; default
            ``sim.compensate_pads``.
        progress: called with the fraction simulated (0..1) every 100 steps and at the end.

    Returns:
        :class:`SimResult`. ``metrics`` holds: ``max_abs_yaw_deg``, ``final_yaw_deg`` (IMU);
        ``max_zmp_error_m``, ``rms_zmp_error_m`` (|zmp_measured − zmp_ref| over single support,
        leaving out ``TOUCHDOWN_SKIP_S`` after each planned or measured touch-down), also per
        axis (``*_xy_m``); ``min_zmp_margin_m`` (same samples: distance of the measured ZMP to the
        edge of the support foot's pad-covered rectangle, < 0 outside);
        ``frac_single_support_mz_over_permissible``, ``max_mz_ratio`` (|sole_mz| /
        mz_permissible, single support); ``max_foot_yaw_slip_deg``; ``distance_m`` (forward travel
        of the pelvis); ``fell``, ``fall_time_s``, ``unstable``, ``instability``, ``completed``;
        ``max_joint_tracking_error_rad`` (|q(t_k) − q_ref(t_k)|, includes the servo's one-sample
        lag ≈ q̇·dt); ``realtime_factor`` (sim time / wall time of the stepping loop),
        ``steps_per_s``, ``sim_time_s``, ``wall_time_s`` (the stepping loop only),
        ``feedforward_time_s`` (computing τ_ff, 0 without); ``max_abs_feedforward_nm``; and the
        settings used (``mu``, ``kp``, ``kv``, ``feedforward``, ``case``, ...).

    Raises:
        ValueError: ``plan.q`` has the wrong shape or non-finite values, or the plan's dt is not
            ``sim.timestep``. A fall or a MuJoCo instability never raises (see ``metrics``).
    """
    cfg = plan.config
    over: dict[str, float] = {}
    if kp is not None:
        over["sim.kp"] = float(kp)
    if kv is not None:
        over["sim.kv"] = float(kv)
    if feedforward is not None:
        over["sim.feedforward"] = feedforward
    if over:
        cfg = cfg.with_overrides(over)
    mu_used = cfg.ground.mu_static if mu is None else float(mu)
    kp_used, kv_used = cfg.sim.kp, cfg.sim.kv
    dt = float(plan.dt)
    if abs(dt - cfg.sim.timestep) > 1e-12:
        raise ValueError(f"plan dt {dt} s differs from sim.timestep {cfg.sim.timestep} s")
    g = cfg.planner.gravity
    model = build_model(cfg, mu=mu_used)
    data = mujoco.MjData(model)

    q_ref = np.asarray(plan.q, dtype=float)
    n_all = q_ref.shape[0]
    if q_ref.ndim != 2 or q_ref.shape[1] != len(plan.joint_names) or n_all < 1:
        raise ValueError(f"plan.q must be (N, {len(plan.joint_names)}), got {q_ref.shape}")
    if not (np.all(np.isfinite(q_ref)) and np.all(np.isfinite(plan.pelvis[0]))):
        raise ValueError("plan.q / plan.pelvis hold non-finite values")
    qd_ref = np.gradient(q_ref, dt, axis=0) if n_all > 1 else np.zeros_like(q_ref)
    ctrl = q_ref + (kv_used / kp_used) * qd_ref
    ff_used = cfg.sim.feedforward
    ff_time = 0.0
    ff_max = 0.0
    if compensate_pads is None:
        compensate_pads = cfg.sim.compensate_pads
    pads_used = bool(compensate_pads) and ff_used == "inverse_dynamics"
    dq_pads = np.zeros_like(q_ref)
    dz_pads0 = 0.0
    if ff_used == "inverse_dynamics":
        t_ff = time.perf_counter()
        tau_ff, dq_pads, delta = _feedforward(plan, model, pads=pads_used)
        ff_time = time.perf_counter() - t_ff
        ff_max = float(np.max(np.abs(tau_ff)))
        # kp·(u − q) is linear in u: the target shift adds exactly τ_ff
        ctrl = ctrl + tau_ff / kp_used + dq_pads + (kv_used / kp_used) * _first_diff(dq_pads, dt)
        dz_pads0 = float(np.mean(delta[0]))
    act_order = [model.actuator(f"{nm}_servo").id for nm in plan.joint_names]
    ctrl_act = np.empty_like(ctrl)
    ctrl_act[:, act_order] = ctrl
    jadr = np.array([model.jnt_qposadr[model.joint(nm).id] for nm in plan.joint_names])

    # ---------------------------------------------------------------- initial state
    # Static pad compression: each foot carries half the weight on its springs in parallel.
    slides = np.flatnonzero(model.jnt_type == mujoco.mjtJoint.mjJNT_SLIDE)
    k_foot = float(np.sum(model.jnt_stiffness[slides])) / 2.0  # [N/m] per foot
    weight = float(np.sum(model.body_mass)) * g
    defl = 0.5 * weight / k_foot
    data.qpos[:3] = plan.pelvis[0] - np.array([0.0, 0.0, defl - dz_pads0])
    data.qpos[3:7] = [1.0, 0.0, 0.0, 0.0]
    data.qpos[jadr] = q_ref[0] + dq_pads[0]
    data.qpos[model.jnt_qposadr[slides]] = defl
    mujoco.mj_forward(model, data)

    rec = _Recorder(model, n_all, tuple(plan.joint_names))
    cos_tilt = math.cos(math.radians(cfg.sim.fall_tilt_deg))
    fall_h = cfg.sim.fall_height
    bad_warn = (
        mujoco.mjtWarning.mjWARN_BADQACC,
        mujoco.mjtWarning.mjWARN_BADQPOS,
        mujoco.mjtWarning.mjWARN_BADQVEL,
        mujoco.mjtWarning.mjWARN_BADCTRL,
    )
    fell = False
    fall_time = None
    instability: str | None = None
    n_done = 0
    t0 = time.perf_counter()
    qpos = data.qpos
    for k in range(n_all):
        data.ctrl[:] = ctrl_act[k]
        mujoco.mj_step(model, data)
        rec.record(k, data)
        n_done = k + 1
        if data.time < (k + 0.5) * dt:  # MuJoCo reset the state after a bad acceleration
            instability = "MuJoCo reset the state (bad acceleration/position/velocity warning)"
            n_done = k  # the recorded sample is the reset state
            break
        if k % 50 == 0 or k == n_all - 1:
            if not np.all(np.isfinite(qpos)):
                instability = "non-finite state"
                break
            hit = [w for w in bad_warn if data.warning[w].number > 0]
            if hit:
                instability = "MuJoCo warning " + ", ".join(mujoco.mjtWarning(w).name for w in hit)
                break
        # Fall check on the state after the step (pelvis height, trunk tilt from its quaternion).
        qx, qy = qpos[4], qpos[5]
        if qpos[2] < fall_h or 1.0 - 2.0 * (qx * qx + qy * qy) < cos_tilt:
            fell = True
            fall_time = float(plan.t[k]) + dt
            break
        if progress is not None and k % PROGRESS_EVERY == 0:
            progress(k / n_all)
    wall = time.perf_counter() - t0
    rec.reduce(n_done)
    if progress is not None:
        progress(n_done / n_all)

    return _finish(
        plan,
        cfg,
        model,
        rec,
        n_done,
        g,
        mu_used,
        kp_used,
        kv_used,
        fell,
        fall_time,
        instability,
        wall,
        q_ref,
        {
            "feedforward": ff_used,
            "compensate_pads": pads_used,
            "feedforward_time_s": ff_time,
            "max_abs_feedforward_nm": ff_max,
        },
    )


def _finish(
    plan: GaitPlan,
    cfg,
    model: mujoco.MjModel,
    rec: _Recorder,
    n: int,
    g: float,
    mu: float,
    kp: float,
    kv: float,
    fell: bool,
    fall_time: float | None,
    instability: str | None,
    wall: float,
    q_ref: np.ndarray,
    extra: dict[str, Any] | None = None,
) -> SimResult:
    dt = plan.dt
    t = np.asarray(plan.t[:n], dtype=float)
    support = np.asarray(plan.support[:n])
    zmp_ref = np.asarray(plan.zmp_ref[:n], dtype=float)

    # ZMP from the ankle F/T sensors, and the pads' own CoP.
    p_foot, fz_ft = _ft_zmp(model, rec, n, g)
    zmp_measured = _combine(p_foot, fz_ft)
    nf = rec.pad_f[:n, :, 2]
    tot = nf.sum(axis=1)
    zmp_pads = np.full((n, 2), np.nan)
    okp = tot > 0
    zmp_pads[okp] = rec.pad_cop_num[:n].sum(axis=1)[okp] / tot[okp, None]

    # Yaw moment on the support sole(s) and its permissible band.
    mz_feet = rec.pad_mz[:n].copy()
    is_left, is_right = support == LEFT, support == RIGHT
    sole_mz = np.where(is_left, mz_feet[:, 0], np.where(is_right, mz_feet[:, 1], mz_feet.sum(1)))
    n_sup = np.where(is_left, nf[:, 0], np.where(is_right, nf[:, 1], tot))
    sole = cfg.robot.sole
    rbar = mean_radius_rectangle(sole.length, sole.width)
    mz_perm = mu * np.maximum(n_sup, 0.0) * rbar

    # IMU yaw (quaternion wxyz) and trunk tilt.
    w, x, y, z = rec.trunk_quat_wxyz.T
    yaw = np.unwrap(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    yaw_deg = np.degrees(yaw)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    tilt_deg = np.degrees(np.column_stack([roll, pitch]))

    # Foot contact, touch-downs and slip.
    in_contact = nf >= CONTACT_MIN_N
    foot_yaw = _yaw_from_mat(rec.foot_mat[:n]) if n else np.zeros((0, 2))
    slip = np.full((n, 2), np.nan)
    touchdowns: list[int] = []
    for i in (0, 1):
        ref = None
        for k in range(n):
            if in_contact[k, i]:
                if ref is None:
                    ref = foot_yaw[k, i]
                    if k > 0:
                        touchdowns.append(k)
                slip[k, i] = foot_yaw[k, i] - ref
            else:
                ref = None
    slip_deg = np.degrees(slip)

    # Single-support samples for the ZMP metrics.
    ss = support != DOUBLE
    mask = ss.copy()
    skip = int(round(TOUCHDOWN_SKIP_S / dt))
    planned_td = [sw.k0 + sw.n for sw in plan.timeline.swings]
    for k_td in planned_td + touchdowns:
        mask[k_td : min(k_td + skip, n)] = False
    err = zmp_measured - zmp_ref
    err_n = np.hypot(err[:, 0], err[:, 1])
    em = mask & np.isfinite(err_n)
    hx, hy = contact.covered_half_lengths(sole.length, sole.width, cfg.sim.pads_nx, cfg.sim.pads_ny)
    margin = np.full(n, np.nan)
    for i, code in ((0, LEFT), (1, RIGHT)):
        m = em & (support == code)
        if not np.any(m):
            continue
        R = rec.foot_mat[:n][m, i].reshape(-1, 3, 3)
        rel = np.column_stack([zmp_measured[m] - rec.site_pos[:n][m, i, :2], np.zeros(m.sum())])
        local = np.einsum("nji,nj->ni", R, rel)  # R^T rel
        margin[m] = _rect_margin(local[:, :2], hx, hy)
    ss_ok = ss & np.isfinite(sole_mz)
    over = np.abs(sole_mz[ss_ok]) > mz_perm[ss_ok]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(sole_mz[ss_ok]) / mz_perm[ss_ok]

    sim_time = n * dt
    metrics: dict[str, Any] = {
        "case": plan.case,
        "mass_distribution": cfg.robot.mass_distribution,
        "mu": mu,
        "kp": kp,
        "kv": kv,
        "samples_planned": int(q_ref.shape[0]),
        "samples_simulated": int(n),
        "completed": bool(n == q_ref.shape[0] and not fell and instability is None),
        "fell": bool(fell),
        "fall_time_s": fall_time,
        "unstable": instability is not None,
        "instability": instability,
        "max_abs_yaw_deg": _nanmax(np.abs(yaw_deg)),
        "final_yaw_deg": float(yaw_deg[-1]) if n else float("nan"),
        "max_zmp_error_m": _nanmax(err_n[em]),
        "rms_zmp_error_m": _rms(err_n[em]),
        "max_zmp_error_xy_m": [_nanmax(np.abs(err[em, j])) for j in (0, 1)],
        "rms_zmp_error_xy_m": [_rms(err[em, j]) for j in (0, 1)],
        "min_zmp_margin_m": float(np.nanmin(margin)) if np.any(np.isfinite(margin)) else None,
        "frac_single_support_mz_over_permissible": float(np.mean(over)) if over.size else None,
        "max_mz_ratio": _nanmax(ratio) if ratio.size else None,
        "max_abs_sole_mz_ss_nm": _nanmax(np.abs(sole_mz[ss_ok])) if np.any(ss_ok) else None,
        "max_foot_yaw_slip_deg": _nanmax(np.abs(slip_deg)),
        "distance_m": float(rec.base[-1, 0] - rec.base[0, 0]) if n else 0.0,
        "max_joint_tracking_error_rad": _nanmax(np.abs(rec.qj[:n] - q_ref[:n])) if n else None,
        "realtime_factor": sim_time / wall if wall > 0 else float("inf"),
        "steps_per_s": n / wall if wall > 0 else float("inf"),
        "sim_time_s": sim_time,
        "wall_time_s": wall,
        **(extra or {}),
    }
    return SimResult(
        t=_readonly(t),
        zmp_measured=_readonly(zmp_measured),
        zmp_ref=_readonly(zmp_ref),
        zmp_pads=_readonly(zmp_pads),
        sole_mz=_readonly(sole_mz),
        sole_mz_feet=_readonly(mz_feet),
        mz_permissible=_readonly(mz_perm),
        mz_required=_readonly(np.asarray(plan.mz_required[:n], dtype=float)),
        yaw_deg=_readonly(yaw_deg),
        trunk_tilt_deg=_readonly(tilt_deg),
        base_pos=_readonly(rec.base),
        ankle_pos=_readonly(rec.site_pos),
        foot_yaw_slip_deg=_readonly(slip_deg),
        normal_force=_readonly(nf.copy()),
        support=_readonly(support.copy()),
        q=_readonly(rec.qj),
        q_ref=_readonly(q_ref[:n].copy()),
        metrics=metrics,
    )
