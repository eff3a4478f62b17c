"""Play a :class:`~antislip.planner.GaitPlan` on the MuJoCo robot, in closed or open loop.

The loop, at the plan's period (one MuJoCo step per control step)::

    plant (MuJoCo: robot, contacts, actuator limits, faults)  ── sensordata ──▶
    sensors (noise, latency)  ── SensorReading ──▶
    controller (stabilizer, or open-loop playback)  ── actuator targets ──▶  plant

- :mod:`antislip.sim.plant` owns the simulated robot and records the ground truth;
- :mod:`antislip.sim.sensors` turns MuJoCo's exact sensors into the robot's readings;
- :mod:`antislip.sim.controllers` holds the interface, the shared joint reference and the
  open-loop playback; :mod:`antislip.sim.stabilizer` the balance stabilizer, which gets its
  floating-base state from :mod:`antislip.sim.estimator`;
- :mod:`antislip.sim.metrics` turns the ground truth into the metrics (pure numpy).

``sim.control: stabilized`` (the default) closes the loop on the robot's sensors only;
``open_loop`` replays the plan through the servos as the paper does; ``wbc`` closes it on the
same sensors with the torque-level whole-body controller of :mod:`antislip.sim.wbc` (torque
drives; its own metrics ``wbc_*``, :func:`antislip.sim.wbc.wbc_metrics`). A fall or a MuJoCo
instability ends the run without raising (``fell``, ``unstable``, and ``completed: false`` in
the metrics); the arrays then cover the steps simulated. Reruns are bit-identical (fresh model
and data, seeded noise).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..errors import ConfigError
from ..io import write_json, write_npz
from ..limits import sole_mean_radius
from ..planner import GaitPlan
from ..provenance import provenance
from ..replanner import replan_refusal
from . import contact
from .controllers import OpenLoopPlayback, joint_reference
from .dynamics import RobotDynamics
from .estimator import LegKinematics, StateEstimator
from .metrics import METRIC_KEYS, compute_metrics
from .model import build_model, leg_limits
from .plant import Plant
from .sensors import SensorModel
from .stabilizer import Stabilizer
from .wbc import WholeBodyController, wbc_metrics

__all__ = ["simulate", "SimResult", "METRIC_KEYS", "ARRAY_NAMES"]

PROGRESS_EVERY = 100  # [steps] between progress callbacks

ARRAY_NAMES = (
    "t",
    "plan_index",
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
    "foot_yaw_deg",
    "foot_yaw_slip_deg",
    "normal_force",
    "support",
    "q",
    "q_ref",
    "actuator_force",
)


@dataclass(frozen=True)
class SimResult:
    """The simulated walk, one sample per simulation step (n steps; fewer than the plan's
    samples after a fall, more when the stabilizer's lift-offs waited). World frame, SI units;
    arrays are read-only.

    Attributes:
        t: (n,) simulated time, s.
        plan_index: (n,) the plan sample each step played.
        zmp_measured: (n, 2) ZMP from the two ankle F/T sensors, m (NaN: no foot loaded).
        zmp_ref: (n, 2) the plan's reference ZMP at ``plan_index``, m.
        zmp_pads: (n, 2) CoP of all pad contact forces (ground truth), m.
        sole_mz: (n,) floor yaw moment on the planned support sole(s), N*m.
        sole_mz_feet: (n, 2) per foot (left, right), about its own ankle, N*m.
        mz_permissible: (n,) μ_s·N·r̄ of the planned support, N*m.
        mz_required: (n,) the plan's required yaw moment (Eq. 9), N*m.
        yaw_deg: (n,) trunk yaw (IMU, ground truth), deg.
        trunk_tilt_deg: (n, 2) trunk roll and pitch (Z-Y-X Euler), deg.
        base_pos: (n, 3) pelvis, m. ankle_pos: (n, 2, 3) ankle centres, m.
        foot_yaw_deg: (n, 2) each sole's yaw, deg.
        foot_yaw_slip_deg: (n, 2) each foot's yaw since it was loaded, deg (NaN unloaded).
        normal_force: (n, 2) pad normal force per foot, N.
        support: (n,) the plan's support phase at ``plan_index`` (0 double, 1 left, 2 right).
        q, q_ref: (n, 12) measured and planned joint angles, rad (``plan.joint_names``).
        actuator_force: (n, 12) servo torques, N*m.
        controller: the stabilizer's own series (empty in open loop): ``zmp_desired`` (n, 2),
            ``dcm_error`` (n, 2), ``com_offset`` (n, 2), ``foot_dz`` (n, 2), ``foot_dtheta``
            (n, 2, 2), ``com_estimated`` (n, 3), ``contact`` (n, 2), ``waiting`` (n,).
        metrics: scalar results (:mod:`antislip.sim.metrics` and :func:`simulate`).
        waist: with ``robot.waist_yaw``, the waist yaw joint's ``q`` (n,) and ``q_ref`` (n,)
            (rad, φ and the plan's φ_ref at ``plan_index``), ``target`` (n,) (the servo target
            sent, before the driver's saturation, rad; under ``wbc`` the torque commanded,
            N*m) and ``torque`` (n,) (N*m); else empty.
    """

    t: np.ndarray
    plan_index: np.ndarray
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
    foot_yaw_deg: np.ndarray
    foot_yaw_slip_deg: np.ndarray
    normal_force: np.ndarray
    support: np.ndarray
    q: np.ndarray
    q_ref: np.ndarray
    actuator_force: np.ndarray
    controller: dict[str, np.ndarray] = field(default_factory=dict)
    metrics: dict[str, Any] = field(default_factory=dict)
    waist: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def fell(self) -> bool:
        """True when the robot fell (pelvis too low or trunk tilted too far)."""
        return bool(self.metrics.get("fell"))

    @property
    def completed(self) -> bool:
        """True when the whole plan was played without a fall or an instability."""
        return bool(self.metrics.get("completed"))

    def arrays(self) -> dict[str, np.ndarray]:
        """The time series by name (what ``sim.npz`` holds; the controller's as ``ctrl_*``)."""
        out = {k: getattr(self, k) for k in ARRAY_NAMES}
        out.update({f"ctrl_{k}": v for k, v in self.controller.items()})
        out.update({f"waist_{k}": v for k, v in self.waist.items()})
        return out

    def save(self, out_dir: str | Path) -> tuple[Path, Path]:
        """Write ``sim.npz`` and ``metrics.json`` into ``out_dir`` (created if needed).

        Each file goes to a temporary file in ``out_dir`` first and is renamed into place, so a
        failure never leaves a partial output file. Returns the two paths.
        """
        out = Path(out_dir)
        return write_npz(out / "sim.npz", self.arrays()), write_json(
            out / "metrics.json", self.metrics
        )


def _readonly(a: np.ndarray) -> np.ndarray:
    a = np.ascontiguousarray(a)
    a.flags.writeable = False
    return a


def simulate(
    plan: GaitPlan,
    *,
    mu: float | None = None,
    kp: float | None = None,
    kv: float | None = None,
    feedforward: str | None = None,
    compensate_pads: bool | None = None,
    control: str | None = None,
    progress: Callable[[float], None] | None = None,
) -> SimResult:
    """Play ``plan`` on the MuJoCo robot of ``plan.config`` (see the module docstring).

    Args:
        plan: from :func:`antislip.plan`; its ``dt`` must equal ``config.sim.timestep``.
        mu: floor/pad friction coefficient (-); default ``ground.mu_static``.
        kp: servo stiffness, N*m/rad; default ``sim.kp``.
        kv: servo damping, N*m*s/rad; default ``sim.kv``.
        feedforward: ``none`` or ``inverse_dynamics`` (:mod:`antislip.sim.controllers`);
            default ``sim.feedforward``.
        compensate_pads: with ``inverse_dynamics``, also lengthen each loaded leg by its pads'
            planned compression; ignored with ``none``; default ``sim.compensate_pads``.
        control: ``stabilized``, ``open_loop`` or ``wbc``; default ``sim.control``.
        progress: called with the fraction of the plan played (0..1) every 100 steps and at
            the end.

    Returns:
        :class:`SimResult`. ``metrics`` holds those of :mod:`antislip.sim.metrics` and:
        ``control``, ``state``; ``fall_time_s``, ``instability``; ``samples_planned``,
        ``samples_simulated``; ``max_joint_tracking_error_rad``; ``realtime_factor``
        (simulated time / wall time of the stepping loop), ``steps_per_s``, ``sim_time_s``,
        ``wall_time_s`` (the stepping loop), ``setup_time_s`` (model, feed-forward,
        controller); ``max_abs_feedforward_nm``; and the settings used. With
        ``robot.waist_yaw`` (``waist_yaw: true``): the waist servo's target each step is the
        plan's at the sample the controller plays, u = φ_ref + (kv/kp)φ̇_ref + τ_ff/kp
        (:class:`~antislip.sim.controllers.WaistReference`; the rate term dropped while the
        plan's clock holds a sample), open loop; ``max_abs_waist_feedforward_nm`` and the
        waist metrics of :mod:`antislip.sim.metrics`; :attr:`SimResult.waist`.

    Raises:
        ValueError: ``plan.q`` (or ``plan.waist``) has the wrong shape or non-finite values, or
            the plan's dt is not ``sim.timestep``. ConfigError: ``sim.step_adjustment: true`` for a
            plan the replanner cannot replan (a turning walk, a turning upper body; ``auto``
            turns it off there, and ``metrics["step_adjustment_off"]`` says why). A fall or a
            MuJoCo instability never raises (see ``metrics``).
    """
    t_setup = time.perf_counter()
    cfg = plan.config
    over: dict[str, Any] = {}
    if kp is not None:
        over["sim.kp"] = float(kp)
    if kv is not None:
        over["sim.kv"] = float(kv)
    if feedforward is not None:
        over["sim.feedforward"] = feedforward
    if compensate_pads is not None:
        over["sim.compensate_pads"] = bool(compensate_pads)
    if control is not None:
        over["sim.control"] = control
    if over:
        cfg = cfg.with_overrides(over)
    sim = cfg.sim
    dt = float(plan.dt)
    if abs(dt - sim.timestep) > 1e-12:
        raise ConfigError(
            "sim.timestep",
            sim.timestep,
            f"must equal the plan's sample period {dt:g} s (planner.dt; one plan sample a step)",
        )
    refusal = replan_refusal(plan) if sim.step_adjustment is not False else None
    if refusal is not None and sim.step_adjustment is True:
        raise ConfigError(
            "sim.step_adjustment",
            True,
            f"this plan cannot be replanned ({refusal.key} {refusal.value}: "
            f"{refusal.rule}); set it false or auto",
        )
    adjust = sim.control == "stabilized" and sim.step_adjustment is not False and not refusal
    mu_used = cfg.ground.mu_static if mu is None else float(mu)
    pads_used = sim.compensate_pads and sim.feedforward == "inverse_dynamics"
    nominal = build_model(cfg, mu=mu_used)

    def reference_of(part: GaitPlan):  # the plan's (or a replanned stretch's) joint reference
        return joint_reference(
            part,
            nominal,
            feedforward_mode=sim.feedforward,
            compensate_pads=pads_used,
            kp=sim.kp,
            kv=sim.kv,
        )

    ref = reference_of(plan)
    names = tuple(plan.joint_names)
    n_plan = plan.t.size
    sole = cfg.robot.sole
    sole_polygon = contact.hull_ccw(contact.sole_pad_layout(sole, sim.pads_nx, sim.pads_ny)[0])
    stabilized = sim.control == "stabilized"
    wbc = sim.control == "wbc"
    sensed = stabilized or wbc  # the closed loops read the sensors
    if sensed:
        st = sim.stabilizer
        waits = len(plan.timeline.swings) * int(round(st.liftoff_wait_max / dt))
        n_max = n_plan + waits if stabilized else n_plan
        est = StateEstimator(
            LegKinematics(nominal, names),
            dt,
            cfg.planner.gravity,
            -cfg.robot.geometry.ankle_height,
            plan.pelvis[0] + np.array([0.0, 0.0, ref.lift0]),
            attitude_time=sim.estimator.attitude_time,
            velocity_time=sim.estimator.velocity_time,
            position_time=sim.estimator.position_time,
            contact_force_n=st.contact_force_n,
        )

    if stabilized:
        ctrl = Stabilizer(
            plan, ref, est, cfg, n_max, sole_polygon, reference_of if adjust else None
        )
    elif wbc:
        dyn = RobotDynamics(cfg, names)
        tau_leg, v_leg = leg_limits(cfg)
        if len(dyn.joints) > len(names):  # the waist
            tau_leg = np.r_[tau_leg, cfg.robot.waist.torque_limit_nm]
            v_leg = np.r_[v_leg, cfg.robot.waist.velocity_limit_rad_s]
        ctrl = WholeBodyController(
            plan,
            cfg,
            dyn,
            est,
            sole_polygon,
            -cfg.robot.geometry.ankle_height,
            sole_mean_radius(sole),
            tau_leg,
            v_leg,
            n_max,
        )
    else:
        n_max = n_plan
        ctrl = OpenLoopPlayback(ref)
    plant = Plant(cfg, nominal, names, n_max, mu_used)
    wref = ref.waist  # the waist yaw servo's open-loop reference (robot.waist_yaw)
    ctrl0 = np.zeros(len(names)) if wbc else ref.ctrl(0)  # torques, or servo targets
    if wref is not None:
        w_move, w_hold = wref.targets()
        w_sent = np.zeros(n_max)
        w0 = 0.0 if wbc else w_move[0]
        plant.reset(ref.q[0], plan.pelvis[0], ref.lift0, ctrl0, (float(wref.q[0]), w0))
    else:
        plant.reset(ref.q[0], plan.pelvis[0], ref.lift0, ctrl0)
    sensors = SensorModel(plant.layout, sim.noise, sim.latency_steps)
    truth = sim.state == "ground_truth"
    setup = time.perf_counter() - t_setup

    why: str | None = None
    t0 = time.perf_counter()
    for k in range(n_max):
        reading = sensors.read(plant.sensordata) if sensed else None
        u = ctrl.command(k, reading, plant.truth() if truth else None)
        j = ctrl.plan_index
        if wref is not None:  # the plan's waist at the sample played; no rate while it waits
            # (the stabilizer counts the steps of a wait at a lift-off in `wait`, and plays its
            # legs' held targets then: the waist does the same); the wbc's own waist torque
            if wbc:
                uw = ctrl.waist_torque
            else:
                uw = w_hold[j] if getattr(ctrl, "wait", 0) > 0 else w_move[j]
            w_sent[k] = uw
            why = plant.step(u, j, uw)
        else:
            why = plant.step(u, j)
        if why is not None or ctrl.done:
            break
        if progress is not None and k % PROGRESS_EVERY == 0:
            progress(ctrl.plan_index / n_plan)
    if why is None:
        why = plant.final_check()
    wall = time.perf_counter() - t0
    fell = why == "fell"
    instability = None if fell else why
    rec = plant.recording()
    n = rec.n
    if progress is not None:
        progress((int(rec.plan_index[-1]) + 1) / n_plan if n else 0.0)

    played = getattr(ctrl, "plan", plan)  # the walk as replanned at its touch-downs
    metrics, series = compute_metrics(
        rec,
        played,
        sole_polygon=sole_polygon,
        rbar_m=sole_mean_radius(sole),
        joint_names=names,
        torque_limit_nm=plant.tau_max,
        velocity_limit_rad_s=plant.v_max,
        fell=fell,
        unstable=instability is not None,
        waist_torque_limit_nm=cfg.robot.waist.torque_limit_nm if wref is not None else None,
        waist_velocity_limit_rad_s=cfg.robot.waist.velocity_limit_rad_s
        if wref is not None
        else None,
    )
    log = {k: v[:n] for k, v in ctrl.log().items()}  # one row per recorded step
    if wbc and n:
        metrics.update(wbc_metrics(ctrl, log, rec.pad_force[:, :, 2] > 0.0, n))
    if stabilized and log and n:  # the stabilizer's effort: how far it moved the CoM, turned
        on = rec.pad_force[:, :, 2] > 0.0
        dth = np.linalg.norm(log["foot_dtheta"], axis=2)[on]
        metrics["stabilizer_com_offset_rms_m"] = float(
            np.sqrt(np.mean(np.sum(log["com_offset"] ** 2, axis=1)))
        )
        metrics["stabilizer_com_offset_max_m"] = float(np.max(np.abs(log["com_offset"])))
        metrics["stabilizer_foot_rotation_rms_rad"] = (
            float(np.sqrt(np.mean(dth**2))) if dth.size else 0.0
        )
        metrics["plan_waits"] = int(np.sum(np.diff(log["waiting"].astype(int)) == 1))
    replans = getattr(ctrl, "replans", None)
    metrics["step_adjustment"] = adjust
    if refusal is not None and sim.control == "stabilized":  # auto, on a plan it cannot replan
        metrics["step_adjustment_off"] = f"{refusal.key} {refusal.value}: {refusal.rule}"
    if replans is not None and metrics["step_adjustment"]:
        steps = np.array([r["step_m"] for r in replans if r["step_m"] is not None]).reshape(-1, 2)
        metrics["replans"] = len(replans)
        metrics["replans_failed"] = sum(r["failed"] is not None for r in replans)
        metrics["steps_adjusted"] = int(np.sum(np.any(steps != 0.0, axis=1)))
        metrics["step_adjustment_max_m"] = (
            np.max(np.abs(steps), axis=0).tolist() if steps.size else [0.0, 0.0]
        )
        metrics["replan_log"] = replans
    q_plan = np.asarray(played.q)[rec.plan_index]
    sim_time = n * dt
    metrics.update(
        {
            "case": plan.case,
            "control": sim.control,
            "state": sim.state if sensed else None,
            "actuation": sim.actuation_used,
            "mass_distribution": cfg.robot.mass_distribution,
            "mu": mu_used,
            "kp": sim.kp,
            "kv": sim.kv,
            "feedforward": sim.feedforward,
            "compensate_pads": bool(pads_used),
            "samples_planned": int(n_plan),
            "samples_simulated": int(n),
            "fall_time_s": sim_time if fell else None,
            "instability": instability,
            "max_joint_tracking_error_rad": float(np.max(np.abs(rec.q - q_plan))) if n else None,
            "max_abs_feedforward_nm": float(np.max(np.abs(ref.tau_ff))),
            "waist_yaw": wref is not None,
            "realtime_factor": sim_time / wall if wall > 0 else float("inf"),
            "steps_per_s": n / wall if wall > 0 else float("inf"),
            "sim_time_s": sim_time,
            "wall_time_s": wall,
            "setup_time_s": setup,
            "provenance": provenance(cfg),
        }
    )
    arrays = {
        "t": np.arange(n) * dt,
        "plan_index": rec.plan_index,
        "base_pos": rec.base_pos,
        "ankle_pos": rec.ankle_pos,
        "normal_force": rec.pad_force[:, :, 2],
        "q": rec.q,
        "q_ref": q_plan,
        "actuator_force": rec.actuator_force,
        **{k: series[k] for k in ARRAY_NAMES if k in series},
    }
    waist = {}
    if wref is not None:
        metrics["max_abs_waist_feedforward_nm"] = float(np.max(np.abs(wref.tau_ff)))
        waist = {
            "q": rec.waist_q,
            "q_ref": wref.q[rec.plan_index],
            "target": w_sent[:n],
            "torque": rec.waist_force,
        }
    return SimResult(
        **{k: _readonly(arrays[k]) for k in ARRAY_NAMES},
        controller={k: _readonly(v) for k, v in log.items()},
        metrics=metrics,
        waist={k: _readonly(v) for k, v in waist.items()},
    )
