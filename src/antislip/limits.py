"""Speed limits set by the yaw friction of the support sole (Secs. 3.1 and 3.3).

At rest the floor gives at most T_fcri = μ_d m_total g r̄ (Eq. 12), so the swing acceleration is
bounded by A = T_fcri / (m_swg |Δy|) and a full stride D = 2S needs T_swg ≥ T_min = 2 sqrt(D/A)
(NOTES.md). The step cycle is then T_min / (1 − r_ds) and the speed S / cycle.

With a step height h > 0, T_fcri varies through z̈_swg of the quartic lift (Eq. 11). The lift
pushes the foot up early in each half-swing (z̈ > 0, more normal force) and decelerates it near
mid-swing (z̈ < 0, less), so the friction-limited profile accelerates harder at the start and
brakes harder at the end: the reachable travel grows and T_min shrinks slightly. Both values are
reported; M_z^pend is taken as 0 here (pendulum ZMP at the ankle), the planner then accounts for
it sample by sample.

With a landing phase (``gait.landing_time`` > 0, :mod:`antislip.swing`) the forward motion has
T_swg − T_land: the minimum single support is T_min of the forward motion plus T_land (in whole
samples), and the cycle grows by T_land / (1 − r_ds).

Turning (``gait.turn_per_step`` ≠ 0, :mod:`antislip.yaw`): the swing of the largest moment
factor |K| sets the bound, with m_swg|Δy| D replaced by |K| (T_min = 2 √(|K| / T_fcri) flat),
and its lift phase (as long as the landing phase) adds to the single support.
"""

from __future__ import annotations

import functools
import math
from dataclasses import asdict, dataclass

import numpy as np

from .config import Config, SoleConfig
from .friction import mean_radius_polygon, mean_radius_rectangle, t_fcri
from .swing import (
    acceleration_bounds,
    landing_samples,
    lift_z,
    min_swing_time,
    min_swing_time_constant,
)

__all__ = ["GaitLimits", "gait_limits", "sole_inner_reach", "sole_mean_radius", "sole_polygon"]


def sole_polygon(sole: SoleConfig) -> np.ndarray:
    """(n, 2) sole outline in the foot frame, counter-clockwise, m."""
    if sole.polygon is not None:
        return np.asarray(sole.polygon, dtype=float)
    a, b = sole.length / 2, sole.width / 2
    return np.array([[-a, -b], [a, -b], [a, b], [-a, b]])


def sole_inner_reach(sole: SoleConfig) -> float:
    """How far the sole reaches from the ankle towards the other foot, m: −min y of the left
    sole's outline (the right sole is its mirror image). Two soles clear each other when their
    ankles are at least twice this apart in y. A rectangle's half width; for a polygon, what
    the polygon reaches, not its bounding box's width."""
    return float(-np.min(sole_polygon(sole)[:, 1]))


def sole_mean_radius(sole: SoleConfig) -> float:
    """r̄ = (1/A) ∫ r dA about the ankle, m: closed form (Eq. 12) or numerical for a polygon."""
    if sole.polygon is not None:
        return mean_radius_polygon(np.asarray(sole.polygon, dtype=float))
    return mean_radius_rectangle(sole.length, sole.width)


@dataclass(frozen=True)
class GaitLimits:
    """Yaw-friction speed limits of a configuration (SI units; speeds in km/h).

    ``*_flat`` values take z̈_swg = 0 (a flat swing: the paper's closed form); the others use
    T_fcri(t) from the configured step height. Single-support minima include the landing phase
    (``landing_time_s``, 0 for the paper's swing).
    """

    rbar_m: float
    t_fcri_nm: float
    swing_acc_max: float
    swing_travel_m: float
    t_swing_bound_s: float
    step_cycle_bound_s: float
    speed_bound_kmh: float
    t_swing_bound_flat_s: float
    step_cycle_bound_flat_s: float
    speed_bound_flat_kmh: float
    landing_time_s: float = 0.0

    def as_dict(self) -> dict[str, float]:
        """Plain dict (for JSON)."""
        return asdict(self)


def _turning_lever(cfg: Config) -> tuple[float, float]:
    """(Δy equivalent k / m_swg, chord L) of the turning walk's (or the turning upper body's)
    swing with the largest |K|
    (:func:`antislip.yaw.lever`): its closed-form minimum time is the walk's."""
    from .footsteps import build_timeline
    from .yaw import lever, upper_body_inertia, waist_schedule, yaw_inertias

    r, gait = cfg.robot, cfg.gait
    tl = build_timeline(
        step_length=gait.step_length,
        step_width=gait.step_width,
        steps=gait.steps,
        cycle=1.0,
        double_support_ratio=0.5,
        ankle_height=r.geometry.ankle_height,
        dt=0.05,
        t_stand=0.1,
        t_start_shift=0.1,
        t_final_ds=0.1,
        t_end_stand=0.0,
        closing_step=gait.closing_step,
        turn_per_step=gait.turn_per_step,
    )
    inertia = yaw_inertias(r)
    waist = waist_schedule(cfg, tl)
    i_u = upper_body_inertia(r)
    levers = [
        lever(sw, r.m_leg, *inertia, 0.0 if waist is None else i_u * (w[1] - w[0]))
        for sw, w in zip(tl.swings, waist or [(0.0, 0.0)] * len(tl.swings))
    ]
    _, k, length = max(levers, key=lambda v: v[1] * v[2])
    return k / r.m_leg, length


@functools.lru_cache(maxsize=256)
def gait_limits(cfg: Config) -> GaitLimits:
    """Compute the yaw-friction limits of ``cfg`` (M_z^pend = 0; cached per config)."""
    r, gait, g = cfg.robot, cfg.gait, cfg.planner.gravity
    rbar = sole_mean_radius(r.sole)
    m_leg = r.m_leg
    dy = gait.step_width
    travel = 2.0 * gait.step_length if gait.steps > 1 else gait.step_length
    turned = r.waist_yaw and cfg.planner.yaw_strategy != "swing_shaping"
    if gait.turn_per_step != 0.0 or turned:  # the swing of the largest |K| (antislip.yaw)
        dy, travel = _turning_lever(cfg)
    tf0 = float(t_fcri(cfg.ground.mu_design, r.m_pend, m_leg, m_leg, 0.0, rbar, g))
    cancelled = dy == 0.0  # the upper body takes all of the swing's K: no yaw bound
    acc = math.inf if cancelled else tf0 / (m_leg * abs(dy))
    t_flat = 0.0 if cancelled else min_swing_time_constant(travel, acc)

    t_land = landing_samples(gait.landing_time, cfg.planner.dt) * cfg.planner.dt
    clearance = gait.landing_clearance if t_land > 0 else 0.0
    if gait.step_height > 0 and not cancelled:

        def bounds(T: float, n: int):
            _, _, zdd = lift_z(gait.step_height, n, T / n, clearance)
            tf = t_fcri(cfg.ground.mu_design, r.m_pend, m_leg, m_leg, zdd[:-1], rbar, g)
            return acceleration_bounds(tf, np.zeros(n), m_leg, dy)

        t_min = min_swing_time(bounds, travel, cfg.planner.dt / 4, t_flat)
    else:
        t_min = t_flat
    # a turning swing also lifts straight up first, as long as it lands (antislip.swing)
    t_lift = t_land if gait.turn_per_step != 0.0 else 0.0
    t_min += t_land + t_lift
    t_flat += t_land + t_lift
    ds = gait.double_support_ratio
    return GaitLimits(
        rbar_m=rbar,
        t_fcri_nm=tf0,
        swing_acc_max=acc,
        swing_travel_m=travel,
        t_swing_bound_s=t_min,
        step_cycle_bound_s=t_min / (1 - ds),
        speed_bound_kmh=gait.step_length / (t_min / (1 - ds)) * 3.6,
        t_swing_bound_flat_s=t_flat,
        step_cycle_bound_flat_s=t_flat / (1 - ds),
        speed_bound_flat_kmh=gait.step_length / (t_flat / (1 - ds)) * 3.6,
        landing_time_s=t_land,
    )
