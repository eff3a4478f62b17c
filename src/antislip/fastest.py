"""The fastest slip-free gait of a robot: maximise S / T subject to the physical limits.

For a step length S, double-support ratio r and step height h, the shortest admissible cycle
T*(S, r, h) is found first:

:func:`antislip.cycle.min_slip_free_cycle` (the one meaning of the minimum slip-free cycle:
whole samples of single support, M_z^pend included, the configured swing and model).

The optimiser (:func:`scipy.optimize.minimize`, derivative-free COBYQA with bounds) then
maximises S / T over (S, r, h, α) with T = T*(S, r, h)·(1 + α), α ≥ 0, within ``fastest.*``
bounds, subject to, on the plan at T evaluated with the configured ``planner.model``:

- ZMP inside the support sole with ``fastest.zmp_margin`` (single support),
- translational friction |F_xy| ≤ μ_d F_z of the whole robot,
- leg reach (IK solvable) and the knee at least ``fastest.knee_margin_rad`` bent,
- joint speeds ≤ ``robot.actuators.velocity_limit_rad_s`` (each joint its own limit).

The yaw friction limit at every instant is built into T ≥ T*; it binds when α = 0 at the
optimum (then slip limits the speed), otherwise another constraint does.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from scipy.optimize import minimize

from .config import Config, config_to_dict
from .cycle import min_slip_free_cycle
from .errors import AntislipError, InfeasibleGait, UnreachablePose
from .footsteps import DOUBLE, LEFT
from .limits import sole_polygon
from .planner import GaitPlan, plan

__all__ = ["FastestGait", "min_cycle", "gait_constraints", "fastest_gait"]

CONSTRAINTS = ("zmp_margin", "translational_friction", "knee_margin", "joint_velocity")
ALPHA_MAX = 1.0  # the cycle may be up to twice the slip-free minimum


def min_cycle(cfg: Config) -> tuple[float, GaitPlan]:
    """Shortest slip-free cycle of ``cfg`` (its swing_x and planner.model) and its plan:
    :func:`antislip.cycle.min_slip_free_cycle`."""
    found = min_slip_free_cycle(cfg)
    return found.cycle_s, found.plan


def _polygon_margin(poly: np.ndarray, pts: np.ndarray) -> float:
    """Smallest signed distance of ``pts`` (k, 2) to the edges of the convex CCW polygon
    (> 0 inside), m."""
    a, b = poly, np.roll(poly, -1, axis=0)
    e = b - a
    n = np.stack([e[:, 1], -e[:, 0]], axis=1) / np.linalg.norm(e, axis=1)[:, None]  # outward
    d = (a * n).sum(axis=1)[None, :] - pts @ n.T
    return float(np.min(d))


def _leg_limits(cfg: Config) -> tuple[np.ndarray, float]:
    """The twelve leg joints' speed limits, rad/s, and the sign of a bent knee's angle."""
    if cfg.robot.description is None:
        return np.array(cfg.robot.actuators.per_joint("velocity_limit_rad_s")), 1.0
    from .robot_model import leg_ik_of

    ik = leg_ik_of(cfg.robot)
    p = ik.params
    v = np.array(p.velocity_limit_rad_s["left"] + p.velocity_limit_rad_s["right"])
    knee = float(ik.q_walk[ik.idx_q["left"][3]])
    return v, float(np.sign(knee) or 1.0)


def gait_constraints(p: GaitPlan) -> dict[str, float]:
    """Slack of each constraint (>= 0 feasible) on a plan, in the constraint's own unit."""
    cfg = p.config
    f = cfg.fastest
    ss = p.support != DOUBLE
    ank = np.where((p.support == LEFT)[:, None], p.ankle_left, p.ankle_right)
    rel = (p.zmp_model - ank[:, :2])[ss]
    rel[:, 1] *= np.where(p.support[ss] == LEFT, 1.0, -1.0)  # the right sole is mirrored
    margin = _polygon_margin(sole_polygon(cfg.robot.sole), rel)
    # whole-robot force of the three-mass model (the multibody one when planned with it)
    g = cfg.planner.gravity
    r = cfg.robot
    force = (
        r.m_pend * (p.com_acc + [0, 0, g])
        + r.m_leg * (p.ankle_acc_left + [0, 0, g])
        + r.m_leg * (p.ankle_acc_right + [0, 0, g])
    )
    fr = float(np.max(np.hypot(force[:, 0], force[:, 1]) / force[:, 2]))
    qd = np.gradient(p.q, p.dt, axis=0)
    v_max, knee_sign = _leg_limits(cfg)
    return {
        "zmp_margin": margin - f.zmp_margin,
        "translational_friction": cfg.ground.mu_design - fr,
        "knee_margin": float(np.min(knee_sign * p.q[:, [3, 9]])) - f.knee_margin_rad,
        "joint_velocity": float(np.min(v_max - np.max(np.abs(qd), axis=0))),
    }


@dataclass
class FastestGait:
    """Result of :func:`fastest_gait`."""

    speed_kmh: float
    step_length: float
    cycle: float
    cycle_stretch: float
    double_support_ratio: float
    step_height: float
    constraints: dict[str, float]
    active: list[str]
    config: Config
    evaluations: int
    success: bool
    message: str
    history: list[dict[str, Any]] = field(default_factory=list)

    def write_yaml(self, path: str | Path) -> Path:
        """The gait as a config that ``antislip simulate --config`` accepts."""
        import yaml

        from .io import atomic_write

        text = yaml.safe_dump(config_to_dict(self.config), sort_keys=False)
        return atomic_write(path, lambda p: p.write_text(text))


def fastest_gait(cfg: Config, *, progress=None) -> FastestGait:
    """Maximise the walking speed (see module docstring)."""
    f = cfg.fastest
    lo = np.array([f.step_length_min, f.double_support_min, f.step_height_min, 0.0])
    hi = np.array([f.step_length_max, f.double_support_max, f.step_height_max, ALPHA_MAX])
    if np.any(hi < lo):
        i = int(np.argmax(hi < lo))
        key = ("step_length", "double_support", "step_height")[i]
        from .errors import ConfigError

        raise ConfigError(f"fastest.{key}_max", float(hi[i]), f"must be >= fastest.{key}_min")
    cache: dict[tuple, dict[str, Any]] = {}
    history: list[dict[str, Any]] = []

    def evaluate(u: np.ndarray) -> dict[str, Any]:
        u = np.clip(np.asarray(u, dtype=float), 0.0, 1.0)
        key = tuple(np.round(u, 5))
        if key in cache:
            return cache[key]
        S, rds, h, alpha = lo + u * (hi - lo)
        c = cfg.with_overrides(
            {
                "gait.step_length": float(S),
                "gait.double_support_ratio": float(rds),
                "gait.step_height": float(h),
                "gait.cycle": 0.6,
            }
        )
        try:
            cycle, p = min_cycle(c)
            if alpha > 1e-6:
                n = int(round(cycle * (1 - rds) * (1 + alpha) / c.planner.dt))
                cycle = n * c.planner.dt / (1 - rds)
                p = plan(c.with_overrides({"gait.cycle": cycle}))
            cons = gait_constraints(p)
            speed = S / cycle * 3.6
        except UnreachablePose as exc:
            cycle, speed = float("nan"), 0.0
            cons = {k: -1.0 for k in CONSTRAINTS}
            cons["knee_margin"] = -exc.distance_short_m - 0.01
        except AntislipError:
            cycle, speed = float("nan"), 0.0
            cons = {k: -1.0 for k in CONSTRAINTS}
        rec = {
            "step_length": float(S),
            "double_support_ratio": float(rds),
            "step_height": float(h),
            "cycle_stretch": float(alpha),
            "cycle": cycle,
            "speed_kmh": speed,
            **{f"slack_{k}": v for k, v in cons.items()},
        }
        cache[key] = rec
        history.append(rec)
        if progress:
            progress(len(history), rec)
        return rec

    scale = {
        "zmp_margin": 0.01,
        "translational_friction": 0.05,
        "knee_margin": 0.05,
        "joint_velocity": 1.0,
    }
    cons = [
        {"type": "ineq", "fun": (lambda u, k=k: evaluate(u)[f"slack_{k}"] / scale[k])}
        for k in CONSTRAINTS
    ]
    x0 = np.array([0.4, 0.2, 0.3, 0.0])
    res = minimize(
        lambda u: -evaluate(u)["speed_kmh"],
        x0,
        method="COBYQA",
        bounds=[(0.0, 1.0)] * 4,
        constraints=cons,
        options={"maxfev": f.max_evaluations, "initial_tr_radius": 0.25, "final_tr_radius": 1e-3},
    )
    feasible = [
        h
        for h in history
        if all(h[f"slack_{k}"] >= -1e-9 for k in CONSTRAINTS) and h["speed_kmh"] > 0
    ]
    if not feasible:
        raise InfeasibleGait(
            "fastest gait: no evaluated gait meets every constraint",
            0,
            0,
            "",
            "widen the fastest.* bounds",
        )
    best = max(feasible, key=lambda h: h["speed_kmh"])
    slack = {k: best[f"slack_{k}"] for k in CONSTRAINTS}
    active = [k for k in CONSTRAINTS if slack[k] / scale[k] < 0.05]
    for name, v, a, b in (
        ("step_length", best["step_length"], lo[0], hi[0]),
        ("double_support_ratio", best["double_support_ratio"], lo[1], hi[1]),
        ("step_height", best["step_height"], lo[2], hi[2]),
    ):
        if abs(v - a) < 1e-3 * (b - a):
            active.append(f"{name} at its lower bound")
        elif abs(v - b) < 1e-3 * (b - a):
            active.append(f"{name} at its upper bound")
    if best["cycle_stretch"] < 1e-3 * ALPHA_MAX:
        active.insert(0, "yaw friction (the cycle is the slip-free minimum)")
    out_cfg = cfg.with_overrides(
        {
            "gait.step_length": best["step_length"],
            "gait.cycle": best["cycle"],
            "gait.double_support_ratio": best["double_support_ratio"],
            "gait.step_height": best["step_height"],
        }
    )
    return FastestGait(
        speed_kmh=best["speed_kmh"],
        step_length=best["step_length"],
        cycle=best["cycle"],
        cycle_stretch=best["cycle_stretch"],
        double_support_ratio=best["double_support_ratio"],
        step_height=best["step_height"],
        constraints=slack,
        active=active,
        config=out_cfg,
        evaluations=len(history),
        success=bool(res.success),
        message=str(res.message),
        history=history,
    )
