"""Replanning from the measured state (beyond the paper).

``replan(plan, t, state, footholds=None)`` gives the rest of a planned walk, from sample t on,
starting from a measured CoM state, optionally with new footholds for the next swings. It keeps
each guarantee of :func:`antislip.plan`: the support foot's yaw moment within T_fcri at every
sample (Eq. 24), every swing landing on its foothold at rest, and the pendulum's ZMP reference
compensated for the legs (Eq. 31).

The plan is corrected, not planned again. Every change is a change δp(t) of the pendulum's
ZMP reference:

- Moved footholds change the whole-robot reference δr (its knots move with the feet). The
  swings that travel a new distance are re-solved. Eq. 31 is linear in the reference and in the
  legs' positions and accelerations, so

      δp = δr (1 + Σᵢ mᵢ(g + z̈ᵢ)/(m_pend g)) + Σᵢ mᵢ [zᵢ δẍᵢ − (g + z̈ᵢ) δxᵢ] / (m_pend g).

  Likewise for y; i runs over both legs.
- The measured DCM error δξ₀ = δc₀ + δċ₀/ω (ω = √(g/z_c)) gets a decaying offset of the
  reference, δp_ξ(t) = p₀ e^{−k t}. This is the DCM law p = p_ref + (1 + k/ω) δξ, whose error
  decays as e^{−kt} (Englsberger, Ott & Albu-Schäffer 2015), planned ahead rather than fed back.
  p₀ is whatever makes the corrected motion bounded.

The CoM's correction is the linear inverted pendulum's exact answer to δp = δp_feet + δp_ξ, and
it is bounded. The DCM runs backward from the end,

    δξ(t) = ω ∫_t^∞ e^{−ω(s−t)} δp(s) ds,

and p₀ is chosen so that δξ(t₀) is the measured error. The CoM then runs forward from the
measured position, δċ = ω(δξ − δc), with δc̈ = ω²(δc − δp). Both are first-order recursions,
exact for δp linear between samples (:func:`scipy.signal.lfilter`). So the corrected pendulum ZMP
is the plan's plus δp, and the corrected motion starts at the measured position and velocity.

The plan's own CoM comes from the preview controller (Eq. 33). The correction is added to it
unchanged, so replanning from the planned state gives back the plan exactly.

Yaw friction: the pendulum's yaw moment about each support ankle changes with the CoM. Any swing
whose planned acceleration leaves the bounds of Eq. 24 is re-solved (bang-coast-bang), and so
is any swing whose travel changed. A swing that moves sideways (a moved foothold's y) follows
the quartic of :func:`antislip.swing.quartic_x`. Its moment m (x − x_O) ÿ, and the Δy(t) it
changes, enter the bounds. As in :func:`antislip.plan`, this is a fixed point, iterated until
M_z^pend changes less than ``planner.mpend_tol``. A swing already in the air at t keeps its
motion; its moment is checked against the limit.

A multibody plan (``planner.model: multibody``) keeps its whole-body corrections. These are the
offset in its pendulum reference, and the differences between its whole-body ZMP and yaw moment
and the three-mass ones; they are carried over unchanged. The change itself is computed with the
three-mass model.

``horizon`` swings limit the returned samples and the swings solved (the control-rate use); the
rest of the walk beyond them is assumed translated with the last foothold's change.

At control rate (``bench_replan.py``: ~1 200 samples, 3–5 rounds) the cost was numpy's
overhead, so the rounds are compiled (:mod:`antislip._replan_kernels`, numba): per round one
call for δp (Eq. 31's change), p₀ and the two recursions, one per swing for M_z^pend and the
bounds of Eq. 24, and the solves (bang-coast-bang, the least-acceleration swing in the air);
then one for the corrected walk's yaw moment and three-mass ZMP, and the flat-foot IK's
arithmetic around numpy's own arcs (so the same joints). The legs' tracks are filled once
per call (a round rewrites only the re-solved swings' x), the temporaries are per-thread
scratch buffers, and :func:`replan` builds a moved foothold's static tracks over the window
only (:func:`replan_walk` still returns the walk's timeline). Each kernel keeps the numpy
code's order of operations; ``_FAST = False`` runs the numpy rounds
(:func:`_replan_walk_plain`), which the tests compare against: the same errors, the same rounds,
CoM and joints within ~1e-15 (the least-acceleration swing's Newton steps round differently).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import threading
from dataclasses import dataclass
from types import SimpleNamespace
from typing import Any

import numpy as np
import scipy.signal

from . import _replan_kernels as _k
from .errors import ConfigError, InfeasibleGait
from .footsteps import DOUBLE, Swing, Timeline, _knot_xy, move_footholds
from .limits import sole_inner_reach, sole_polygon
from .lipm import mz_pend
from .planner import SERIES, GaitPlan, _flat_hip_and_joints, _hip_and_joints
from .swing import (
    acceleration_bounds,
    bang_coast_bang_batch,
    bang_coast_bang_rows,
    landing_samples,
    least_acceleration_x,
    quartic_x,
)
from .three_mass import point_mass_yaw_moment, zmp_of_point_masses
from .zmp import reference_zmp

__all__ = ["CoMState", "Replanned", "replan", "replan_refusal", "replan_walk", "splice", "window"]

#: Default rate k at which the replan's ZMP offset returns the measured DCM error to the plan,
#: 1/s (δξ decays as e^{−kt}; the offset starts at (1 + k/ω) δξ₀).
DCM_GAIN_PER_S = 3.0
#: The replan's fixed-point tolerance and margin, N*m: 0.1 % of the default T_fcri (~27 N*m).
#: Larger than ``planner.mpend_tol`` (1e-3) to save rounds at control rate: the rounds change
#: M_z^pend by ~1, 0.3, 0.02, 1e-3 N*m, so it ends a round or two earlier.
REPLAN_MPEND_TOL_NM = 0.03
#: ``False`` runs :func:`_replan_walk_plain`, the numpy rounds the compiled ones replaced: the
#: reference the tests compare the fast path against. Not a setting.
_FAST = True


@dataclass(frozen=True)
class CoMState:
    """A measured state of the pendulum's CoM, in the plan's world frame.

    Attributes:
        p_world_com: (2,) or (3,) position, m (z is the pendulum's constant height; ignored).
        v_world_com: (2,) or (3,) velocity, m/s.
    """

    p_world_com: np.ndarray
    v_world_com: np.ndarray

    @classmethod
    def from_dcm(cls, plan: GaitPlan, t: float, xi_world: np.ndarray) -> CoMState:
        """The state with the plan's CoM position at t and the given DCM ξ = c + ċ/ω, m."""
        k = _sample(plan, t)
        omega = _omega(plan)
        c = plan.com[k, :2]
        return cls(c.copy(), omega * (np.asarray(xi_world, dtype=float)[:2] - c))


def _omega(plan: GaitPlan) -> float:
    return math.sqrt(plan.config.planner.gravity / plan.config.robot.com_height)


def _sample(plan: GaitPlan, t: float) -> int:
    t0, t1 = float(plan.t[0]), float(plan.t[-1])
    if not (isinstance(t, (int, float, np.floating)) and math.isfinite(t) and t0 <= t <= t1):
        raise ConfigError("t", t, f"must be a time within the plan, {t0:g} to {t1:g} s")
    return int(round((t - t0) / plan.dt))


def _vec2(name: str, v: Any) -> np.ndarray:
    a = np.asarray(v, dtype=float).ravel()
    if a.size not in (2, 3) or not np.all(np.isfinite(a)):
        raise ConfigError(name, v, "must be 2 or 3 finite numbers (x, y[, z]) in m or m/s")
    return a[:2]


def _backward_dcm(p: np.ndarray, end: np.ndarray, a: float, b0: float, b1: float) -> np.ndarray:
    """ξ_j = e^{−ωdt} ξ_{j+1} + b0 p_j + b1 p_{j+1} over the rows of p (L, k), ξ_{L−1} from
    the tail value ``end`` (ξ beyond the last sample): the exact recursion for p linear
    between samples."""
    last = a * end + (b0 + b1) * p[-1]  # the sample after the end holds p[-1]
    if p.shape[0] == 1:
        return last[None, :]
    rhs = b0 * p[:-1] + b1 * p[1:]
    y, _ = scipy.signal.lfilter([1.0], [1.0, -a], rhs[::-1], axis=0, zi=(a * last)[None, :])
    return np.concatenate([y[::-1], last[None, :]])


def _forward_com(xi: np.ndarray, c0: np.ndarray, a: float, b0: float, b1: float) -> np.ndarray:
    """c_{j+1} = e^{−ωdt} c_j + b0 ξ_{j+1} + b1 ξ_j from c_0 = c0 (exact for ξ linear between
    samples), rows of xi (L, k)."""
    if xi.shape[0] == 1:
        return c0[None, :]
    rhs = b0 * xi[1:] + b1 * xi[:-1]
    y, _ = scipy.signal.lfilter([1.0], [1.0, -a], rhs, axis=0, zi=(a * c0)[None, :])
    return np.concatenate([c0[None, :], y])


def _sole_boxes(plan: GaitPlan) -> np.ndarray:
    """(2, 4) each foot's sole box about its ankle (x_lo, x_hi, y_lo, y_hi), m."""
    poly = sole_polygon(plan.config.robot.sole)
    (x0, y0), (x1, y1) = poly.min(axis=0), poly.max(axis=0)
    return np.array([[x0, x1, y0, y1], [x0, x1, -y1, -y0]])


def _sole_bounds(plan: GaitPlan, support: np.ndarray, pos: np.ndarray):
    """(lo, hi), each (n, 2): the box the reference ZMP must stay in at each sample, the
    support sole's in single support, around both soles in double support, m."""
    n_out = support.size
    pos = pos[:, :n_out, :2]
    boxes = _sole_boxes(plan)
    lo_l, hi_l = pos[0] + boxes[0, [0, 2]], pos[0] + boxes[0, [1, 3]]
    lo_r, hi_r = pos[1] + boxes[1, [0, 2]], pos[1] + boxes[1, [1, 3]]
    left, right = (support == 1)[:, None], (support == 2)[:, None]
    lo = np.where(left, lo_l, np.where(right, lo_r, np.minimum(lo_l, lo_r)))
    hi = np.where(left, hi_l, np.where(right, hi_r, np.maximum(hi_l, hi_r)))
    return lo, hi


def _check_zmp_on_soles(plan, k, support, pos, zmp_ref, dxi0) -> None:
    """The reference ZMP on the support sole's box in single support, within both soles' in
    double support; else :class:`InfeasibleGait` (the DCM error needs a step)."""
    lo, hi = _sole_bounds(plan, support, pos)
    zmp_ref = zmp_ref[: support.size]
    excess = np.maximum(lo - zmp_ref, zmp_ref - hi)
    if np.any(excess > 1e-9):
        j, ax = np.unravel_index(int(np.argmax(excess)), excess.shape)
        raise InfeasibleGait(
            f"ZMP (replan): reference {'xy'[ax]} leaves the support sole",
            float(zmp_ref[j, ax]),
            float(hi[j, ax] if zmp_ref[j, ax] > hi[j, ax] else lo[j, ax]),
            "m",
            f"at t = {plan.t[k + j]:.3f} s: the DCM error {np.linalg.norm(dxi0):.4f} m needs "
            "a step (move the footholds)",
        )


@dataclass
class Replanned:
    """What :func:`replan_walk` found: the plan of the samples k..k1 and the whole walk's
    timeline with the moved footholds."""

    plan: GaitPlan
    k: int
    timeline: Timeline


def replan(
    plan: GaitPlan,
    t: float,
    state: CoMState,
    footholds: np.ndarray | None = None,
    *,
    horizon: int | None = None,
    dcm_gain_per_s: float = DCM_GAIN_PER_S,
    clip_zmp: bool = False,
    mpend_tol_nm: float | None = REPLAN_MPEND_TOL_NM,
) -> GaitPlan:
    """The rest of ``plan`` from time t and the measured CoM ``state`` (see the module
    docstring). The yaw limit is the plan's ``t_fcri``: with ``planner.friction_model:
    limit_surface`` the coupled limit of the planned motion, not re-evaluated for the
    corrected one.

    Args:
        plan: from :func:`antislip.plan` (the whole walk).
        t: the time of the measured state, s (rounded to the plan's sample).
        state: the pendulum CoM's measured position and velocity (:class:`CoMState`; or
            :meth:`CoMState.from_dcm`), plan world frame.
        footholds: (m, 2) new ankle positions (x, y) of the next m swings that have not
            lifted off at t, m; later footholds move by the last one's change. ``None`` keeps
            the plan's.
        horizon: replan this many swings (the one in the air at t counts) and return the
            samples up to the last one's touch-down; ``None``: the whole rest of the walk.
        dcm_gain_per_s: k, the rate at which the ZMP offset returns the DCM error, 1/s.
        mpend_tol_nm: the fixed point stops when M_z^pend changes less than this, N*m, and the
            re-solved swings keep that margin below T_fcri (``None``: ``planner.mpend_tol``).
        clip_zmp: when the DCM error needs more ZMP offset than the soles give, plan the share
            they can take (the replanned walk then starts from a smaller DCM error: the
            rest, ``summary["replan"]["dcm_error_left_m"]``, is left to feedback) instead of
            raising.

    Returns:
        A :class:`GaitPlan` of the samples from t to the end of the horizon: times ``t`` as in
        the plan; its timeline holds the swings that lift off in it (indices into its samples),
        and ``summary["replan"]`` what was replanned (``k0``, the first sample's index in
        ``plan``; the ZMP offset ``p0``; the swings re-solved; the fixed-point rounds).

    Raises:
        ConfigError: t outside the plan, a malformed state or foothold, a bad horizon.
        InfeasibleGait: the yaw limit cannot be kept (a swing too long for its time, or the
            swing in the air breaks it), or the reference ZMP leaves the support sole (the DCM
            error needs a step: move the footholds).
        UnreachablePose: a foothold out of the leg's reach.
    """
    _refuse_turning(plan)
    if _FAST:  # (the walk's moved timeline is not built)
        return _replan_walk_fast(
            plan, t, state, footholds, horizon, dcm_gain_per_s, clip_zmp, mpend_tol_nm, False
        ).plan
    return _replan_walk_plain(
        plan, t, state, footholds, horizon, dcm_gain_per_s, clip_zmp, mpend_tol_nm
    ).plan


def replan_walk(
    plan: GaitPlan,
    t: float,
    state: CoMState,
    footholds: np.ndarray | None,
    horizon: int | None,
    dcm_gain_per_s: float,
    clip_zmp: bool = False,
    mpend_tol_nm: float | None = REPLAN_MPEND_TOL_NM,
) -> Replanned:
    """:func:`replan`, also returning the walk's moved timeline (for :func:`splice`)."""
    _refuse_turning(plan)
    run = _replan_walk_fast if _FAST else _replan_walk_plain
    return run(plan, t, state, footholds, horizon, dcm_gain_per_s, clip_zmp, mpend_tol_nm)


def _checked_inputs(plan: GaitPlan, t: float, state, horizon, dcm_gain_per_s):
    """(k, c0, v0, k_gain) of a replan's arguments, each checked (a named error otherwise)."""
    if plan.summary.get("replan") is not None:
        raise ConfigError("plan", "a replanned part", "replan the whole walk's plan")
    k = _sample(plan, t)
    if not isinstance(state, CoMState):
        raise ConfigError("state", type(state).__name__, "must be an antislip.CoMState")
    c0 = _vec2("state.p_world_com", state.p_world_com)
    v0 = _vec2("state.v_world_com", state.v_world_com)
    if horizon is not None and not (isinstance(horizon, int) and horizon >= 1):
        raise ConfigError("horizon", horizon, "must be a whole number of swings >= 1, or None")
    kgain = float(dcm_gain_per_s)
    if not (math.isfinite(kgain) and 0.0 < kgain <= 100.0):
        raise ConfigError("dcm_gain_per_s", dcm_gain_per_s, "must be in (0, 100] 1/s")
    return k, c0, v0, kgain


def _check_knee(cfg, t: np.ndarray, q: np.ndarray, leg_limits) -> None:
    """A moved foot within the legs' reach: both knees bent at least
    ``fastest.knee_margin_rad`` (signed by :func:`antislip.fastest._leg_limits`), or a named
    error at the first sample (t from the returned part's first sample)."""
    knee = leg_limits(cfg)[1] * q[:, [3, 9]]
    j, leg = np.unravel_index(int(np.argmin(knee)), knee.shape)
    if knee[j, leg] < cfg.fastest.knee_margin_rad:
        raise InfeasibleGait(
            "leg reach: the knee nearly straight (fastest.knee_margin_rad)",
            float(knee[j, leg]),
            cfg.fastest.knee_margin_rad,
            "rad",
            f"{('left', 'right')[leg]} knee at t = {t[j]:.3f} s: the moved "
            "foothold is out of reach",
        )


def _part(
    plan: GaitPlan, k: int, k1: int, timeline: Timeline, record: dict, ratio, arrays: dict
) -> GaitPlan:
    """The replanned samples k to k1 as a :class:`GaitPlan` (``arrays``: its series) with the
    replan's ``record`` and peak |M_z| / T_fcri in its summary."""
    summary = {
        "replan": record,
        "mz_ratio_max": ratio,
        "case": plan.case,
        "model": plan.config.planner.model,
    }
    return GaitPlan(
        t=plan.t[k:k1],
        joint_names=plan.joint_names,
        case=plan.case,
        config=plan.config,
        timeline=timeline,
        limits=plan.limits,
        summary=summary,
        **arrays,
    )


def replan_refusal(plan: GaitPlan) -> ConfigError | None:
    """Why :func:`replan` cannot replan ``plan`` (the named error it would raise), or None.

    The corrections here are a straight walk's without a turning upper body: a turning plan
    (or one whose waist turns) is refused."""
    if getattr(plan, "waist", None) is not None:
        return ConfigError(
            "planner.yaw_strategy",
            plan.config.planner.yaw_strategy,
            "replanning does not move the upper body yet (use swing_shaping to replan)",
        )
    if getattr(plan, "yaw", None) is not None:
        return ConfigError(
            "gait.turn_per_step",
            plan.config.gait.turn_per_step,
            "replanning supports straight walks only (a turning plan cannot be replanned yet)",
        )
    return None


def _refuse_turning(plan: GaitPlan) -> None:
    """Raise :func:`replan_refusal`'s error, if any."""
    err = replan_refusal(plan)
    if err is not None:
        raise err


def _replan_walk_plain(
    plan: GaitPlan,
    t: float,
    state: CoMState,
    footholds: np.ndarray | None,
    horizon: int | None,
    dcm_gain_per_s: float,
    clip_zmp: bool = False,
    mpend_tol_nm: float | None = REPLAN_MPEND_TOL_NM,
) -> Replanned:
    """:func:`replan_walk` in numpy, round by round (``_FAST = False``): the reference the
    tests compare the compiled :func:`_replan_walk_fast` against."""
    cfg = plan.config
    r, pl, gait = cfg.robot, cfg.planner, cfg.gait
    g, dt = pl.gravity, plan.dt
    k, c0, v0, kgain = _checked_inputs(plan, t, state, horizon, dcm_gain_per_s)
    tl = plan.timeline
    n_all = plan.t.size
    swings = tl.swings
    free = next((i for i, sw in enumerate(swings) if sw.k0 >= k), len(swings))
    n_land = landing_samples(gait.landing_time, dt)
    # the swing in the air at t, while its forward motion lasts: re-timed from its state
    air = None
    if free > 0:
        sw = swings[free - 1]
        if sw.k0 < k < sw.k0 + sw.n - n_land:
            air = free - 1
    first = free if air is None else air  # the first swing whose foothold may move
    if footholds is not None:
        fh = np.atleast_2d(np.asarray(footholds, dtype=float))
        if fh.ndim != 2 or fh.shape[1] != 2 or not np.all(np.isfinite(fh)):
            raise ConfigError("footholds", footholds, "must be (m, 2) finite (x, y) in m")
        if fh.shape[0] > len(swings) - first:
            raise ConfigError(
                "footholds",
                f"{fh.shape[0]} rows",
                f"at most {len(swings) - first}: the swings still to land (one in its landing "
                "phase no longer moves)",
            )
        tl2 = move_footholds(tl, first, fh) if fh.shape[0] else tl
        half = sole_inner_reach(r.sole)  # the polygon's, not its bounding box's
        for i in range(first, len(swings)):
            sw = tl2.swings[i]
            side = 1.0 if sw.leg == 0 else -1.0  # the left foot lands left of its support
            if side * (sw.p_to[1] - sw.p_support[1]) < 2 * half:
                raise InfeasibleGait(
                    f"foot clearance: footholds[{i - first}] y",
                    float(sw.p_to[1]),
                    float(sw.p_support[1] + side * 2 * half),
                    "m",
                    f"the {('left', 'right')[sw.leg]} sole would overlap the support sole "
                    f"(each sole reaches {half:g} m towards the other)",
                )
    else:
        tl2 = tl
    # -- the samples: [k, k1) returned, [k, e) where the reference may change
    ahead = [i for i, sw in enumerate(swings) if sw.k0 + sw.n > k]
    if horizon is None or len(ahead) <= horizon:
        k1 = n_all
        last = len(swings) - 1
    else:
        last = ahead[horizon - 1]
        k1 = swings[last].k0 + swings[last].n + 1
    moved = [
        i
        for i in range(first, len(swings))
        if not (
            np.array_equal(tl2.swings[i].p_to, swings[i].p_to)
            and np.array_equal(tl2.swings[i].p_from, swings[i].p_from)
        )
    ]
    e = k1
    if moved and k1 < n_all:  # the reference settles once both feet have moved
        after = min(moved[0] + 1, len(swings) - 1)
        e = min(n_all, max(k1, swings[after].k0 + swings[after].n + 1))
    L = e - k
    sl = slice(k, e)
    friction = gait.swing_x == "friction"
    tol = pl.mpend_tol if mpend_tol_nm is None else float(mpend_tol_nm)
    margin = tol if friction else 0.0
    pos_old = np.stack([plan.ankle_left[sl], plan.ankle_right[sl]])
    acc_old = np.stack([plan.ankle_acc_left[sl], plan.ankle_acc_right[sl]])
    zmp_ref_old = plan.zmp_ref[sl]
    zmp_ref_new = reference_zmp(plan.t[sl], tl2.zmp_knots) if moved else zmp_ref_old
    d_mb = (plan.mz_required - plan.mz_three_mass)[sl] if plan.mz_three_mass is not None else 0
    comp = gait.zmp_compensation
    ms = (r.m_leg, r.m_leg)
    if comp:
        cz = 1.0 + sum(m * (g + acc_old[i, :, 2]) for i, m in enumerate(ms)) / (r.m_pend * g)
    else:
        cz = np.ones(L)
    # -- the swings in [k, e): in the air at t (kept), replanned (in the horizon), translated
    in_window = [i for i, sw in enumerate(swings) if sw.k0 < e and sw.k0 + sw.n > k]
    solvable = [i for i in in_window if i >= free and i <= last]
    # each solvable swing's forward motion runs over samples [s0, kx] from x_base (absolute)
    s0 = {i: tl2.swings[i].k0 for i in solvable}
    kx = {i: tl2.swings[i].k0 + tl2.swings[i].n - n_land for i in in_window}
    x_base = {i: float(tl2.swings[i].p_from[0]) for i in solvable}
    y_base = {i: float(tl2.swings[i].p_from[1]) for i in solvable}
    profiles: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # i -> (x − x_base, a) on [s0, kx]
    ylat: dict[int, tuple[np.ndarray, np.ndarray]] = {}  # i -> (y − y_base, ÿ) on [s0, kx]
    v_air = 0.0
    if air is not None:
        sw, new = swings[air], tl2.swings[air]
        solvable.insert(0, air)
        s0[air] = k
        x_base[air], y_base[air] = float(pos_old[sw.leg, 0, 0]), float(pos_old[sw.leg, 0, 1])
        a_hist = (plan.ankle_acc_right if sw.leg else plan.ankle_acc_left)[sw.k0 : k, :2]
        v_air, vy_air = (np.sum(a_hist, axis=0) * dt).tolist()
        if friction and abs(new.p_to[0] - sw.p_to[0]) > 1e-12:
            profiles[air] = (np.empty(0), np.empty(0))  # to solve, from its state
        elif abs(new.p_to[0] - sw.p_to[0]) > 1e-12:  # the quartic swing knows no yaw bound
            big = np.full(kx[air] - k, 1e3)
            lx = least_acceleration_x(big, big, v_air, new.p_to[0] - x_base[air], dt)
            profiles[air] = (lx.x, lx.a)
        if abs(new.p_to[1] - sw.p_to[1]) > 1e-12:
            # sideways from its state to the new y: least ÿ² (no yaw bound of its own)
            big = np.full(kx[air] - k, 1e3)
            ly = least_acceleration_x(big, big, vy_air, new.p_to[1] - y_base[air], dt)
            ylat[air] = (ly.x, ly.a)
    for i in solvable:
        if i == air:
            continue
        new, old = tl2.swings[i], swings[i]
        n_x = new.n - n_land
        if abs(new.distance - old.distance) > 1e-12:
            if friction:
                profiles[i] = (np.empty(0), np.empty(0))  # to solve
            else:
                qx = quartic_x(new.distance, n_x, dt)
                profiles[i] = (qx.x, qx.a)
        dyl = float(new.p_to[1] - new.p_from[1])
        if abs(dyl) > 1e-12:
            q = quartic_x(dyl, n_x, dt)
            ylat[i] = (q.x, q.a)

    def fill(prof: dict) -> tuple[np.ndarray, np.ndarray]:
        pos = tl2.p_world_ankle_static[:, sl].copy()
        acc = np.zeros_like(pos)
        for i in in_window:
            sw, new = swings[i], tl2.swings[i]
            a0, a1 = max(sw.k0, k), min(sw.k0 + sw.n + 1, e)
            w = slice(a0 - k, a1 - k)
            shift = new.p_to - sw.p_to  # a moved foothold: then its x and y are re-planned below
            pos[sw.leg, w] = pos_old[sw.leg, w] + shift
            acc[sw.leg, w] = acc_old[sw.leg, w]
            if i in prof and prof[i][0].size:
                x, a = prof[i]
                wx = slice(s0[i] - k, kx[i] - k + 1)
                pos[sw.leg, w, 0] = new.p_to[0]
                pos[sw.leg, wx, 0] = x_base[i] + x
                acc[sw.leg, w, 0] = 0.0
                acc[sw.leg, wx, 0] = a
            if i in ylat:
                y, ay = ylat[i]
                wx = slice(s0[i] - k, kx[i] - k + 1)
                pos[sw.leg, w, 1] = new.p_to[1]
                pos[sw.leg, wx, 1] = y_base[i] + y
                acc[sw.leg, w, 1] = 0.0
                acc[sw.leg, wx, 1] = ay
            if sw.k0 + sw.n - k < L:
                acc[sw.leg, sw.k0 + sw.n - k] = 0.0
        return pos, acc

    omega = _omega(plan)
    a_ = math.exp(-omega * dt)
    wdt = omega * dt
    b_lin = (1.0 - a_ * (1.0 + wdt)) / wdt  # ∫ω e^{−ωs} (s/dt) ds over one sample
    b0, b1 = (1.0 - a_) - b_lin, b_lin
    unit = np.exp(-kgain * dt * np.arange(L))
    tail_unit = math.exp(-kgain * dt * L) * omega / (omega + kgain)
    xi_unit = None
    support_out = plan.support[k:k1]
    dxi0 = (c0 - plan.com[k, :2]) + (v0 - plan.com_vel[k, :2]) / omega
    dc0 = c0 - plan.com[k, :2]

    def correction(pos, acc):
        """δp (L, 2), δc, δċ, δc̈ (L, 2) and p₀ (2,) for the legs' pos/acc."""
        nonlocal xi_unit
        dr = zmp_ref_new - zmp_ref_old
        d = dr * cz[:, None]
        if comp:
            for i, m in enumerate(ms):
                dpos, dacc = pos[i, :, :2] - pos_old[i, :, :2], acc[i, :, :2] - acc_old[i, :, :2]
                if dpos.any() or dacc.any():
                    d += m * (pos[i, :, 2:3] * dacc - (g + acc[i, :, 2:3]) * dpos) / (r.m_pend * g)
        cols = np.column_stack([d, unit])
        tail = np.array([d[-1, 0], d[-1, 1], tail_unit])
        if not d.any() and xi_unit is not None:
            xi = np.zeros((L, 3))
            xi[:, 2] = xi_unit
        else:
            xi = _backward_dcm(cols, tail, a_, b0, b1)
            xi_unit = xi[:, 2]
        p0 = (dxi0 - xi[0, :2]) / xi[0, 2]
        if clip_zmp:  # the largest share of p0 that keeps the reference on the soles
            lo, hi = _sole_bounds(plan, support_out, pos)
            n1 = lo.shape[0]
            r0 = zmp_ref_new[:n1]
            per = unit[:n1] / cz[:n1]  # the whole-robot offset per unit p0
            for ax in (0, 1):
                if p0[ax] != 0.0:
                    room = (hi[:, ax] - r0[:, ax]) if p0[ax] > 0 else (r0[:, ax] - lo[:, ax])
                    sc = float(np.min(np.maximum(room, 0.0) / (abs(p0[ax]) * per)))
                    p0[ax] *= min(1.0, sc * (1.0 - 1e-9))
        dp = d + np.outer(unit, p0)
        dxi = xi[:, :2] + np.outer(xi[:, 2], p0)
        dc = _forward_com(dxi, dc0, a_, b0, b1)
        return dp, dc, omega * (dxi - dc), omega * omega * (dc - dp), p0, dr

    # -- the fixed point of the swings and M_z^pend
    tf_nm = plan.t_fcri[sl]
    lim_nm = tf_nm - margin
    rounds, solved_any, mz_prev = 0, set(), None
    change = float("inf")
    while True:
        rounds += 1
        pos, acc = fill(profiles)
        dp, dc, dv, da, p0, dr = correction(pos, acc)
        if rounds == 1 and not clip_zmp:  # a DCM error the soles cannot take: say so first
            n1 = k1 - k
            zr1 = zmp_ref_new[:n1] + np.outer(unit[:n1], p0) / cz[:n1, None]
            _check_zmp_on_soles(plan, k, plan.support[k:k1], pos, zr1, dxi0)
        com_acc = plan.com_acc[sl, :2] + da
        zmp_pend = plan.zmp_pend[sl] + dp
        mzp = {}
        for i in solvable:
            sw = tl2.swings[i]
            w = slice(s0[i] - k, sw.k0 - k + sw.n + 1)
            mzp[i] = mz_pend(r.m_pend, zmp_pend[w], com_acc[w], sw.p_support[None, :2])
        if mz_prev is not None:
            change = max(
                (float(np.max(np.abs(mzp[i] - mz_prev[i]))) for i in solved_any), default=0.0
            )
        if rounds > pl.mpend_iterations:
            raise InfeasibleGait(
                "yaw friction (Eq. 24): replan's M_z^pend fixed point did not converge",
                change,
                tol,
                "N*m",
                f"after {pl.mpend_iterations} rounds; raise planner.mpend_iterations",
            )
        todo, violated = [], False
        for i in solvable if friction else ():
            sw = tl2.swings[i]
            n_x = kx[i] - s0[i]
            w = slice(s0[i] - k, kx[i] - k)
            extra = mzp[i][:n_x] + (d_mb[w] if np.ndim(d_mb) else 0.0)
            dy = pos[sw.leg, w, 1] - sw.p_support[1]
            if i in ylat:
                extra = extra + r.m_leg * (pos[sw.leg, w, 0] - sw.p_support[0]) * acc[sw.leg, w, 1]
            up, dn = acceleration_bounds(lim_nm[w], extra, r.m_leg, dy)
            if i in solved_any or (i in profiles and not profiles[i][0].size):
                todo.append((i, up, dn))
                continue
            # a planned swing is kept while the limit itself (no margin) holds
            up0, dn0 = acceleration_bounds(tf_nm[w], extra, r.m_leg, dy)
            ax = acc[sw.leg, w, 0]
            if np.any(ax > up0 + 1e-9) or np.any(-ax > dn0 + 1e-9):
                todo.append((i, up, dn))
                violated = True
        if not todo or (not violated and change < tol):
            break
        by_n: dict[int, list] = {}
        for item in todo:
            i = item[0]
            if i == air:
                sw = tl2.swings[i]
                sx = least_acceleration_x(item[1], item[2], v_air, sw.p_to[0] - x_base[i], dt)
                profiles[i] = (sx.x, sx.a)
                solved_any.add(i)
                continue
            by_n.setdefault(tl2.swings[i].n, []).append(item)
        for _, items in by_n.items():
            res = bang_coast_bang_batch(
                np.array([u for _, u, _ in items]),
                np.array([d for _, _, d in items]),
                np.array([tl2.swings[i].distance for i, _, _ in items]),
                dt,
            )
            for (i, _, _), sx in zip(items, res):
                profiles[i] = (sx.x, sx.a)
                solved_any.add(i)
        mz_prev = mzp
    # -- the corrected walk over [k, e); returned over [k, k1)
    n_out = k1 - k
    out = slice(0, n_out)
    com = plan.com[k:k1].copy()
    com[:, :2] += dc[out]
    com_vel = plan.com_vel[k:k1].copy()
    com_vel[:, :2] += dv[out]
    com_acc3 = plan.com_acc[k:k1].copy()
    com_acc3[:, :2] += da[out]
    pos, acc = pos[:, out], acc[:, out]
    dr_xi = np.outer(unit[out], p0) / cz[out, None]  # the whole-robot ZMP's share of the offset
    zmp_ref = zmp_ref_new[out] + dr_xi
    zmp_pend_ref = plan.zmp_pend_ref[k:k1] + dp[out]
    zmp_pend_new = plan.zmp_pend[k:k1] + dp[out]
    support = plan.support[k:k1]
    _check_zmp_on_soles(plan, k, support, pos, zmp_ref, dxi0)
    # yaw: Eq. 9 about O, with the plan's whole-body correction carried over
    o = 0.5 * (pos[0] + pos[1])
    legs = np.zeros(n_out)
    for i in in_window:
        sw = tl2.swings[i]
        a0, a1 = max(sw.k0, k), min(sw.k0 + sw.n, k1)
        if a1 <= a0:
            continue
        w = slice(a0 - k, a1 - k)
        o[w] = sw.p_support
        legs[w] = point_mass_yaw_moment(sw.p_support, pos[sw.leg, w], acc[sw.leg, w], r.m_leg)
    mz_pend_all = point_mass_yaw_moment(o, com, com_acc3, r.m_pend)
    mz_3m = mz_pend_all + legs
    mz_required = mz_3m + (d_mb[out] if np.ndim(d_mb) else 0.0)
    tf = plan.t_fcri[k:k1]
    ss = support != DOUBLE
    ratio = float(np.max(np.abs(mz_required[ss]) / tf[ss])) if ss.any() else 0.0
    if friction and ratio > 1.0 + 1e-9:
        j = int(np.argmax(np.where(ss, np.abs(mz_required) / tf, 0.0)))
        raise InfeasibleGait(
            "yaw friction (Eq. 24): the replanned yaw moment exceeds T_fcri",
            float(abs(mz_required[j])),
            float(tf[j]),
            "N*m",
            f"at t = {plan.t[k + j]:.3f} s"
            + (
                " (the swing in the air at t)"
                if free > 0 and j < swings[free - 1].k0 + swings[free - 1].n - k
                else ""
            ),
        )
    zmp_3m = zmp_of_point_masses(
        [r.m_pend, r.m_leg, r.m_leg], [com, pos[0], pos[1]], [com_acc3, acc[0], acc[1]], g
    )
    zmp_model = zmp_3m + (plan.zmp_model - plan.zmp_three_mass)[k:k1]
    window = SimpleNamespace(t=plan.t[k:k1])
    pelvis, q = _hip_and_joints(cfg, window, com, pos)
    if moved:  # a moved foot within the legs' reach, the knee still bent (fastest.knee_margin)
        from .fastest import _leg_limits

        _check_knee(cfg, plan.t[k:], q, _leg_limits)
    sub = [
        dataclasses.replace(sw, k0=sw.k0 - k)
        for i, sw in enumerate(tl2.swings)
        if i >= free and sw.k0 + sw.n < k1
    ]
    tl_out = Timeline(
        t=plan.t[k:k1],
        dt=dt,
        support=support,
        swings=tuple(sub),
        p_world_ankle_static=tl2.p_world_ankle_static[:, k:k1],
        zmp_knots=tl2.zmp_knots,
        t_ss=tl.t_ss,
        t_ds=tl.t_ds,
    )
    record = {
        "t_s": float(plan.t[k]),
        "k0": k,
        "samples": n_out,
        "horizon_swings": horizon,
        "dcm_error_m": dxi0.tolist(),
        "zmp_offset_p0_m": p0.tolist(),
        "dcm_error_left_m": (dxi0 - (dc[0] + dv[0] / omega)).tolist(),
        "dcm_gain_per_s": kgain,
        "footholds_moved": moved,
        "swings_resolved": sorted(solved_any),
        "rounds": rounds,
    }
    arrays = dict(
        com=com, com_vel=com_vel, com_acc=com_acc3, zmp_ref=zmp_ref,
        zmp_pend_ref=zmp_pend_ref, zmp_pend=zmp_pend_new, zmp_model=zmp_model,
        ankle_left=pos[0], ankle_right=pos[1], ankle_acc_left=acc[0], ankle_acc_right=acc[1],
        pelvis=pelvis, support=support, mz_required=mz_required, mz_pend=mz_pend_all,
        t_fcri=tf, q=q, zmp_three_mass=zmp_3m, mz_three_mass=mz_3m,
    )  # fmt: skip
    frag = _part(plan, k, k1, tl_out, record, ratio, arrays)
    return Replanned(frag, k, tl2)


class _Scratch(threading.local):
    """Each thread's reused buffers for a replan's temporaries (the rounds' arrays, the IK's),
    never part of what it returns: a fresh ~1 MB a call was mostly page faults."""

    def __init__(self) -> None:
        self.flat = np.empty(0)

    def take(self, *shapes: tuple[int, ...]) -> list[np.ndarray]:
        """Contiguous arrays of these shapes, one after another in one buffer (their values
        are whatever the last call left); a shape (m, ...) gives m arrays (...) unpacked."""
        sizes = [math.prod(sh) for sh in shapes]
        if self.flat.size < sum(sizes):
            self.flat = np.empty(2 * sum(sizes))
        out, at = [], 0
        for sh, n in zip(shapes, sizes):
            out.extend(self.flat[at : at + n].reshape(sh))
            at += n
        return out


_SCRATCH = _Scratch()
_IK_SCRATCH = _Scratch()


@functools.lru_cache(maxsize=64)
def _quartic_shape(n: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """:func:`antislip.swing.quartic_x`'s parts that do not depend on the travel D:
    τ³ − τ⁴/2, 6τ − 6τ², the first half's mask and (T/2)² (read-only)."""
    T = n * dt
    t = np.arange(n + 1) * dt
    h = T / 2
    tau = np.minimum(t, T - t) / h
    parts = (tau**3 - 0.5 * tau**4, 6 * tau - 6 * tau**2, t <= h)
    for a in parts:
        a.flags.writeable = False
    return (*parts, h**2)


def _quartic(distance: float, n: int, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """(x, ẍ) of :func:`antislip.swing.quartic_x` (the same arithmetic, its shape cached):
    x = D(τ³ − τ⁴/2) for τ = t/(T/2) ≤ 1, point-mirrored after."""
    poly_x, poly_a, first, h2 = _quartic_shape(n, dt)
    x, a = np.empty(n + 1), np.empty(n + 1)
    _k.quartic(float(distance), poly_x, poly_a, first, h2, x, a)
    return x, a


@functools.lru_cache(maxsize=16)
def _sole_boxes_of(sole) -> np.ndarray:
    """:func:`_sole_boxes` of a sole config (cached, read-only)."""
    poly = sole_polygon(sole)
    (x0, y0), (x1, y1) = poly.min(axis=0), poly.max(axis=0)
    boxes = np.array([[x0, x1, y0, y1], [x0, x1, -y1, -y0]])
    boxes.flags.writeable = False
    return boxes


def _moved_swings(tl: Timeline, first: int, xy: np.ndarray) -> SimpleNamespace:
    """The swings and ZMP knots of :func:`antislip.footsteps.move_footholds` (the same
    arithmetic), without the whole walk's static tracks (:func:`_static_window`)."""
    feet = tl.p_world_ankle_static[:, 0].copy()
    swings = []
    delta = np.zeros(3)
    for i, sw in enumerate(tl.swings):
        if i >= first:
            if i - first < xy.shape[0]:
                delta = np.array([*(xy[i - first] - sw.p_to[:2]), 0.0])
            p_to = sw.p_to + delta
        else:
            p_to = sw.p_to
        swings.append(
            Swing(sw.leg, sw.k0, sw.n, feet[sw.leg].copy(), p_to, feet[1 - sw.leg].copy())
        )
        feet[sw.leg] = p_to
    knots = tl.zmp_knots.copy()
    knots[3:, 1:] = _knot_xy(swings)
    return SimpleNamespace(swings=tuple(swings), zmp_knots=knots)


def _static_window(swings, start: np.ndarray, n: int, a: int, b: int) -> np.ndarray:
    """Samples [a, b) of ``footsteps._static_tracks(swings, start, n)``: each foot at its
    foothold from its touch-down until its next one, m (compiled: numpy's broadcast of a
    point over a track was most of its cost)."""
    legs = np.array([sw.leg for sw in swings], dtype=np.int64)
    td = np.array([sw.k0 + sw.n for sw in swings], dtype=np.int64)
    p_to = np.array([sw.p_to for sw in swings])
    ankles = np.empty((2, b - a, 3))
    _k.static_window(np.ascontiguousarray(start), legs, td, p_to, n, a, ankles)
    return ankles


def _bang_coast_bang(a_up: np.ndarray, a_dn: np.ndarray, distance: np.ndarray, dt: float):
    """(x, ẍ) rows of :func:`antislip.swing.bang_coast_bang_rows`, its compiled solve called
    at once (``_replan_kernels.bang_coast_bang``); where that raises, the plain call's
    error."""
    m, n = a_up.shape
    u, v, x, a = np.empty((m, n)), np.empty((m, n + 1)), np.empty((m, n + 1)), np.empty((m, n + 1))
    t1, tau, d_max = np.empty(m), np.empty(m), np.empty(m)
    if not _k.bang_coast_bang(a_up, a_dn, distance, float(dt), u, v, x, t1, tau, d_max, a):
        x, _, a, _, _ = bang_coast_bang_rows(a_up, a_dn, distance, dt)
    return x, a


def _least_x(a_up, a_dn, v0: float, distance: float, dt: float):
    """:func:`antislip.swing.least_acceleration_x` compiled (``_replan_kernels``): its
    (x − x₀, ẍ), each (n + 1,), and its errors."""
    a_up = np.ascontiguousarray(a_up, dtype=float)
    a_dn = np.ascontiguousarray(a_dn, dtype=float)
    n = a_up.size
    x, v, u, reach = np.empty(n + 1), np.empty(n + 1), np.empty(n + 1), np.empty(2)
    st = _k.least_acceleration(a_up, a_dn, float(v0), float(distance), float(dt), x, v, u, reach)
    if st == 1:
        raise InfeasibleGait(
            "yaw friction (Eq. 24): the pendulum's yaw moment M_z^pend exceeds T_fcri",
            float(reach[0]),
            0.0,
            "m/s^2",
            "no swing acceleration is admissible",
        )
    if st == 2:
        near, far = float(reach[0]), float(reach[1])
        if not np.isfinite(far):
            bound, what = far, "it cannot come to rest within the bounds"
        elif distance > far:
            bound, what = far, f"it lands at rest {far:.4f} m ahead at most"
        else:
            bound, what = near, f"it lands at rest {near:.4f} m ahead at least"
        raise InfeasibleGait(
            "yaw friction (Eq. 24): the travel of the swing in the air",
            float(distance),
            bound,
            "m",
            f"{n * dt:.3f} s left at {v0:.3f} m/s: {what}",
        )
    if st == 3:
        raise InfeasibleGait(
            "numerical: least-acceleration swing (Newton on its dual) landing",
            float(reach[0]),
            1e-9,
            "m",
            f"{n * dt:.3f} s left at {v0:.3f} m/s over {distance:.4g} m",
        )
    u[n] = 0.0
    return x, u


def _replan_walk_fast(
    plan: GaitPlan,
    t: float,
    state: CoMState,
    footholds: np.ndarray | None,
    horizon: int | None,
    dcm_gain_per_s: float,
    clip_zmp: bool = False,
    mpend_tol_nm: float | None = REPLAN_MPEND_TOL_NM,
    walk: bool = True,
) -> Replanned:
    """:func:`replan_walk` with its rounds compiled (``_replan_kernels``): the same steps and
    the same errors as :func:`_replan_walk_plain`, the legs' tracks filled once and only the
    re-solved swings' x rewritten per round. ``walk=False`` (:func:`replan`) leaves the
    walk's moved timeline out (``timeline`` None): moved footholds' static tracks are built
    over the window only."""
    cfg = plan.config
    r, pl, gait = cfg.robot, cfg.planner, cfg.gait
    g, dt = pl.gravity, plan.dt
    k, c0, v0, kgain = _checked_inputs(plan, t, state, horizon, dcm_gain_per_s)
    tl = plan.timeline
    n_all = plan.t.size
    swings = tl.swings
    free = next((i for i, sw in enumerate(swings) if sw.k0 >= k), len(swings))
    n_land = landing_samples(gait.landing_time, dt)
    air = None
    if free > 0:
        sw = swings[free - 1]
        if sw.k0 < k < sw.k0 + sw.n - n_land:
            air = free - 1
    first = free if air is None else air
    if footholds is not None:
        fh = np.atleast_2d(np.asarray(footholds, dtype=float))
        if fh.ndim != 2 or fh.shape[1] != 2 or not np.all(np.isfinite(fh)):
            raise ConfigError("footholds", footholds, "must be (m, 2) finite (x, y) in m")
        if fh.shape[0] > len(swings) - first:
            raise ConfigError(
                "footholds",
                f"{fh.shape[0]} rows",
                f"at most {len(swings) - first}: the swings still to land (one in its landing "
                "phase no longer moves)",
            )
        if not fh.shape[0]:
            tl2 = tl
        elif walk:
            tl2 = move_footholds(tl, first, fh)
        else:
            tl2 = _moved_swings(tl, first, fh)
        half = sole_inner_reach(r.sole)  # the polygon's, not its bounding box's
        for i in range(first, len(swings)):
            sw = tl2.swings[i]
            side = 1.0 if sw.leg == 0 else -1.0
            if side * (sw.p_to[1] - sw.p_support[1]) < 2 * half:
                raise InfeasibleGait(
                    f"foot clearance: footholds[{i - first}] y",
                    float(sw.p_to[1]),
                    float(sw.p_support[1] + side * 2 * half),
                    "m",
                    f"the {('left', 'right')[sw.leg]} sole would overlap the support sole "
                    f"(each sole reaches {half:g} m towards the other)",
                )
    else:
        tl2 = tl
    ahead = [i for i, sw in enumerate(swings) if sw.k0 + sw.n > k]
    if horizon is None or len(ahead) <= horizon:
        k1 = n_all
        last = len(swings) - 1
    else:
        last = ahead[horizon - 1]
        k1 = swings[last].k0 + swings[last].n + 1
    moved = (
        []
        if tl2 is tl
        else [
            i
            for i in range(first, len(swings))
            if not (  # (np.array_equal of the two points)
                tl2.swings[i].p_to.tolist() == swings[i].p_to.tolist()
                and tl2.swings[i].p_from.tolist() == swings[i].p_from.tolist()
            )
        ]
    )
    e = k1
    if moved and k1 < n_all:
        after = min(moved[0] + 1, len(swings) - 1)
        e = min(n_all, max(k1, swings[after].k0 + swings[after].n + 1))
    L = e - k
    sl = slice(k, e)
    friction = gait.swing_x == "friction"
    tol = pl.mpend_tol if mpend_tol_nm is None else float(mpend_tol_nm)
    margin = tol if friction else 0.0
    pos_old, acc_old, d, xi, dp, dc, dv, da, zmp_pend, com_acc, dr, cz, unit, xi_u, d_mb = (
        _SCRATCH.take((2, 2, L, 3), (9, L, 2), (4, L))
    )
    pos_old[0], pos_old[1] = plan.ankle_left[sl], plan.ankle_right[sl]
    acc_old[0], acc_old[1] = plan.ankle_acc_left[sl], plan.ankle_acc_right[sl]
    zmp_ref_old = plan.zmp_ref[sl]
    zmp_ref_new = reference_zmp(plan.t[sl], tl2.zmp_knots) if moved else zmp_ref_old
    has_mb = plan.mz_three_mass is not None
    if has_mb:
        np.subtract(plan.mz_required[sl], plan.mz_three_mass[sl], out=d_mb)
    else:
        d_mb[:] = 0.0
    if isinstance(tl2, Timeline):
        static = tl2.p_world_ankle_static[:, sl]
    else:
        static = _static_window(tl2.swings, tl.p_world_ankle_static[:, 0], n_all, k, e)
    comp = bool(gait.zmp_compensation)
    _k.compensation_factor(acc_old, r.m_leg, g, r.m_pend * g, comp, cz)
    in_window = [i for i, sw in enumerate(swings) if sw.k0 < e and sw.k0 + sw.n > k]
    solvable = [i for i in in_window if i >= free and i <= last]
    s0 = {i: tl2.swings[i].k0 for i in solvable}
    kx = {i: tl2.swings[i].k0 + tl2.swings[i].n - n_land for i in in_window}
    x_base = {i: float(tl2.swings[i].p_from[0]) for i in solvable}
    y_base = {i: float(tl2.swings[i].p_from[1]) for i in solvable}
    profiles: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    ylat: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    v_air = 0.0
    if air is not None:
        sw, new = swings[air], tl2.swings[air]
        solvable.insert(0, air)
        s0[air] = k
        x_base[air], y_base[air] = float(pos_old[sw.leg, 0, 0]), float(pos_old[sw.leg, 0, 1])
        a_hist = (plan.ankle_acc_right if sw.leg else plan.ankle_acc_left)[sw.k0 : k, :2]
        v_air, vy_air = (np.sum(a_hist, axis=0) * dt).tolist()
        if friction and abs(new.p_to[0] - sw.p_to[0]) > 1e-12:
            profiles[air] = (np.empty(0), np.empty(0))
        elif abs(new.p_to[0] - sw.p_to[0]) > 1e-12:
            big = np.full(kx[air] - k, 1e3)
            profiles[air] = _least_x(big, big, v_air, new.p_to[0] - x_base[air], dt)
        if abs(new.p_to[1] - sw.p_to[1]) > 1e-12:
            big = np.full(kx[air] - k, 1e3)
            ylat[air] = _least_x(big, big, vy_air, new.p_to[1] - y_base[air], dt)
    for i in solvable:
        if i == air:
            continue
        new, old = tl2.swings[i], swings[i]
        n_x = new.n - n_land
        if abs(new.distance - old.distance) > 1e-12:
            if friction:
                profiles[i] = (np.empty(0), np.empty(0))
            else:
                profiles[i] = _quartic(new.distance, n_x, dt)
        dyl = float(new.p_to[1] - new.p_from[1])
        if abs(dyl) > 1e-12:
            ylat[i] = _quartic(dyl, n_x, dt)

    # the legs' tracks but the x profiles (kept, translated, sideways), filled once
    pos = static.copy()
    acc = np.zeros_like(pos)
    wins = {}  # i -> (leg, w, wx): the swing's samples and its forward motion's, in [k, e)
    for i in in_window:
        sw, new = swings[i], tl2.swings[i]
        a0, a1 = max(sw.k0, k), min(sw.k0 + sw.n + 1, e)
        w = slice(a0 - k, a1 - k)
        _k.translated(pos[sw.leg], pos_old[sw.leg], acc[sw.leg], acc_old[sw.leg], w.start,
                      w.stop, new.p_to - sw.p_to)  # fmt: skip
        if i in s0:
            wins[i] = (sw.leg, w, slice(s0[i] - k, kx[i] - k + 1))
        if i in ylat:
            y, ay = ylat[i]
            wx = wins[i][2]
            pos[sw.leg, w, 1] = new.p_to[1]
            pos[sw.leg, wx, 1] = y_base[i] + y
            acc[sw.leg, w, 1] = 0.0
            acc[sw.leg, wx, 1] = ay
        if sw.k0 + sw.n - k < L:
            acc[sw.leg, sw.k0 + sw.n - k] = 0.0

    def fill() -> None:
        """The round's legs: each solved swing's x profile over its samples (the rest of
        the tracks is the same every round)."""
        for i, (x, a) in profiles.items():
            if x.size:
                leg, w, wx = wins[i]
                _k.x_profile(
                    pos[leg], acc[leg], w.start, w.stop, wx.start, tl2.swings[i].p_to[0],
                    x_base[i], x, a,
                )  # fmt: skip

    omega = _omega(plan)
    a_ = math.exp(-omega * dt)
    wdt = omega * dt
    b_lin = (1.0 - a_ * (1.0 + wdt)) / wdt
    b0, b1 = (1.0 - a_) - b_lin, b_lin
    np.exp(-kgain * dt * np.arange(L), out=unit)
    tail_unit = math.exp(-kgain * dt * L) * omega / (omega + kgain)
    _k.backward(unit, tail_unit, a_, b0, b1, xi_u)
    support_out = plan.support[k:k1]
    dxi0 = (c0 - plan.com[k, :2]) + (v0 - plan.com_vel[k, :2]) / omega
    dc0 = c0 - plan.com[k, :2]
    np.subtract(zmp_ref_new, zmp_ref_old, out=dr)
    mpg = r.m_pend * g
    zp_plan, ca_plan = plan.zmp_pend[sl], plan.com_acc[sl, :2]
    boxes = _sole_boxes_of(r.sole)

    def correction() -> np.ndarray:
        """δp, δc, δċ, δc̈ (into dp, dc, dv, da), the corrected pendulum ZMP and CoM
        acceleration (zmp_pend, com_acc) for the round's legs; returns p₀ (2,)."""
        if not clip_zmp:
            p0 = np.empty(2)
            _k.correction(
                dr, cz, pos, acc, pos_old, acc_old, comp, r.m_leg, g, mpg, a_, b0, b1, d, xi,
                xi_u, unit, dxi0, dc0, omega, zp_plan, ca_plan, dp, dc, dv, da, zmp_pend,
                com_acc, p0,
            )  # fmt: skip
            return p0
        _k.correction_d(
            dr, cz, pos, acc, pos_old, acc_old, comp, r.m_leg, g, mpg, a_, b0, b1, d, xi
        )
        p0 = (dxi0 - xi[0]) / xi_u[0]
        if clip_zmp:  # the largest share of p0 that keeps the reference on the soles
            lo, hi = _sole_bounds(plan, support_out, pos)
            n1 = lo.shape[0]
            r0 = zmp_ref_new[:n1]
            per = unit[:n1] / cz[:n1]
            for ax in (0, 1):
                if p0[ax] != 0.0:
                    room = (hi[:, ax] - r0[:, ax]) if p0[ax] > 0 else (r0[:, ax] - lo[:, ax])
                    sc = float(np.min(np.maximum(room, 0.0) / (abs(p0[ax]) * per)))
                    p0[ax] *= min(1.0, sc * (1.0 - 1e-9))
        _k.motion(
            d, xi, xi_u, unit, p0[0], p0[1], dc0[0], dc0[1], omega, a_, b0, b1,
            zp_plan, ca_plan, dp, dc, dv, da, zmp_pend, com_acc,
        )  # fmt: skip
        return p0

    # the swings' constants of the rounds: windows, support ankles, bounds' buffers
    tf_nm = plan.t_fcri[sl]
    lim_nm = tf_nm - margin
    rows = []
    for i in solvable:
        sw = tl2.swings[i]
        leg = sw.leg
        w0, w1 = s0[i] - k, min(sw.k0 - k + sw.n + 1, L)
        nx = (kx[i] - s0[i]) if friction else 0
        sup = (float(sw.p_support[0]), float(sw.p_support[1]))
        rows.append((i, leg, w0, w1, nx, sup, i in ylat, np.empty(max(nx, 0)), np.empty(nx)))
    pos_leg, acc_leg = (pos[0], pos[1]), (acc[0], acc[1])
    rounds, solved_any, mz_prev = 0, set(), None
    change = float("inf")
    while True:
        rounds += 1
        fill()
        p0 = correction()
        if rounds == 1 and not clip_zmp:  # a DCM error the soles cannot take: say so first
            n1 = k1 - k
            worst, _ = _k.sole_excess(
                pos, support_out, boxes, zmp_ref_new, unit, p0[0], p0[1], cz, n1
            )
            if worst > 1e-9:
                zr1 = zmp_ref_new[:n1] + np.outer(unit[:n1], p0) / cz[:n1, None]
                _check_zmp_on_soles(plan, k, support_out, pos, zr1, dxi0)
        mzp, bounds = {}, {}
        violated = False
        for i, leg, w0, w1, nx, (sx, sy), lat, up, dn in rows:
            check = friction and not (
                i in solved_any or (i in profiles and not profiles[i][0].size)
            )
            mz = np.empty(w1 - w0)
            hit = _k.swing_bounds(
                zmp_pend, com_acc, r.m_pend, sx, sy, w0, w1, nx, d_mb, pos_leg[leg],
                acc_leg[leg], sx, sy, lat, r.m_leg, lim_nm, tf_nm, check, mz, up, dn,
            )  # fmt: skip
            mzp[i] = mz
            bounds[i] = (up, dn, check, hit)
        if mz_prev is not None:
            change = max((_k.max_abs_diff(mzp[i], mz_prev[i]) for i in solved_any), default=0.0)
        if rounds > pl.mpend_iterations:
            raise InfeasibleGait(
                "yaw friction (Eq. 24): replan's M_z^pend fixed point did not converge",
                change,
                tol,
                "N*m",
                f"after {pl.mpend_iterations} rounds; raise planner.mpend_iterations",
            )
        todo = []
        for i in solvable if friction else ():
            up, dn, check, hit = bounds[i]
            if not check or hit:
                todo.append((i, up, dn))
                violated = violated or hit
        if not todo or (not violated and change < tol):
            break
        by_n: dict[int, list] = {}
        for item in todo:
            i = item[0]
            if i == air:
                sw = tl2.swings[i]
                profiles[i] = _least_x(item[1], item[2], v_air, sw.p_to[0] - x_base[i], dt)
                solved_any.add(i)
                continue
            by_n.setdefault(tl2.swings[i].n, []).append(item)
        for _, items in by_n.items():
            x, a = _bang_coast_bang(
                np.array([u for _, u, _ in items]),
                np.array([d for _, _, d in items]),
                np.array([tl2.swings[i].distance for i, _, _ in items]),
                dt,
            )
            for j, (i, _, _) in enumerate(items):
                profiles[i] = (x[j], a[j])
                solved_any.add(i)
        mz_prev = mzp
    # -- the corrected walk over [k, e); returned over [k, k1)
    n_out = k1 - k
    support = support_out
    com, com_vel, com_acc3 = np.empty((n_out, 3)), np.empty((n_out, 3)), np.empty((n_out, 3))
    zmp_ref, zmp_pend_ref, zmp_pend_new, zmp_3m, zmp_model = (
        np.empty((n_out, 2)) for _ in range(5)
    )
    mz_pend_all, mz_3m, mz_required = np.empty(n_out), np.empty(n_out), np.empty(n_out)
    legs_w = []  # the swings' samples in [k, k1): O is the support ankle there
    for i in in_window:
        sw = tl2.swings[i]
        a0, a1 = max(sw.k0, k), min(sw.k0 + sw.n, k1)
        if a1 > a0:
            legs_w.append((a0 - k, a1 - k, sw.leg, sw.p_support))
    tf = plan.t_fcri[k:k1]
    ss = support != DOUBLE
    zm_off = (
        (plan.zmp_model[k:k1] - plan.zmp_three_mass[k:k1])
        if plan.zmp_three_mass is not None
        else np.zeros((n_out, 2))
    )
    ox, oy, legs = _IK_SCRATCH.take((3, n_out))
    ratio, j_max = _k.finish(
        plan.com[k:k1], plan.com_vel[k:k1], plan.com_acc[k:k1], dc, dv, da, dp, unit,
        p0[0], p0[1], cz, zmp_ref_new, plan.zmp_pend_ref[k:k1], plan.zmp_pend[k:k1], zm_off,
        pos, acc, np.array([w[0] for w in legs_w], dtype=np.int64),
        np.array([w[1] for w in legs_w], dtype=np.int64),
        np.array([w[2] for w in legs_w], dtype=np.int64),
        np.array([w[3] for w in legs_w]).reshape(-1, 3), r.m_leg, r.m_pend, g, d_mb, tf, ss,
        com, com_vel, com_acc3, zmp_ref, zmp_pend_ref, zmp_pend_new, mz_pend_all, mz_3m,
        mz_required, zmp_3m, zmp_model, ox, oy, legs,
    )  # fmt: skip
    pos, acc = pos[:, :n_out], acc[:, :n_out]
    worst, _ = _k.sole_excess(pos, support, boxes, zmp_ref_new, unit, p0[0], p0[1], cz, n_out)
    if worst > 1e-9:
        _check_zmp_on_soles(plan, k, support, pos, zmp_ref, dxi0)
    if friction and ratio > 1.0 + 1e-9:
        j = int(j_max)
        raise InfeasibleGait(
            "yaw friction (Eq. 24): the replanned yaw moment exceeds T_fcri",
            float(abs(mz_required[j])),
            float(tf[j]),
            "N*m",
            f"at t = {plan.t[k + j]:.3f} s"
            + (
                " (the swing in the air at t)"
                if free > 0 and j < swings[free - 1].k0 + swings[free - 1].n - k
                else ""
            ),
        )
    window = SimpleNamespace(t=plan.t[k:k1])
    if r.description is None:
        pelvis, q = _flat_hip_and_joints(
            cfg, window, com, pos, _IK_SCRATCH.take((10, 2, com.shape[0]))
        )
    else:
        pelvis, q = _hip_and_joints(cfg, window, com, pos)
    if moved and (
        r.description is not None  # (fastest._leg_limits: the three-mass knee bends positive)
        or min(q[:, 3].min(), q[:, 9].min()) < cfg.fastest.knee_margin_rad
    ):
        from .fastest import _leg_limits

        _check_knee(cfg, plan.t[k:], q, _leg_limits)
    sub = [
        Swing(sw.leg, sw.k0 - k, sw.n, sw.p_from, sw.p_to, sw.p_support)  # (dataclasses.replace)
        for i, sw in enumerate(tl2.swings)
        if i >= free and sw.k0 + sw.n < k1
    ]
    tl_out = Timeline(
        t=plan.t[k:k1],
        dt=dt,
        support=support,
        swings=tuple(sub),
        p_world_ankle_static=static[:, :n_out],
        zmp_knots=tl2.zmp_knots,
        t_ss=tl.t_ss,
        t_ds=tl.t_ds,
    )
    record = {
        "t_s": float(plan.t[k]),
        "k0": k,
        "samples": n_out,
        "horizon_swings": horizon,
        "dcm_error_m": dxi0.tolist(),
        "zmp_offset_p0_m": p0.tolist(),
        "dcm_error_left_m": (dxi0 - (dc[0] + dv[0] / omega)).tolist(),
        "dcm_gain_per_s": kgain,
        "footholds_moved": moved,
        "swings_resolved": sorted(solved_any),
        "rounds": rounds,
    }
    arrays = dict(
        com=com, com_vel=com_vel, com_acc=com_acc3, zmp_ref=zmp_ref,
        zmp_pend_ref=zmp_pend_ref, zmp_pend=zmp_pend_new, zmp_model=zmp_model,
        ankle_left=pos[0], ankle_right=pos[1], ankle_acc_left=acc[0], ankle_acc_right=acc[1],
        pelvis=pelvis, support=support, mz_required=mz_required, mz_pend=mz_pend_all,
        t_fcri=tf, q=q, zmp_three_mass=zmp_3m, mz_three_mass=mz_3m,
    )  # fmt: skip
    frag = _part(plan, k, k1, tl_out, record, float(ratio), arrays)
    return Replanned(frag, k, tl2 if walk else None)


def splice(plan: GaitPlan, part: GaitPlan, timeline: Timeline) -> GaitPlan:
    """The whole walk: ``plan`` up to the first sample of ``part`` (a replan of the rest of
    it, ``horizon=None``), then ``part``; ``timeline`` is the walk's with the moved footholds
    (:func:`antislip.footsteps.move_footholds`). What a closed loop replans again."""
    k = part.summary["replan"]["k0"]
    if k + part.t.size != plan.t.size:
        raise ValueError("splice: the part must run to the end of the walk (horizon=None)")
    arrays = {}
    for name in SERIES:
        a, b = getattr(plan, name), getattr(part, name)
        arrays[name] = None if a is None or b is None else np.concatenate([a[:k], b])
    summary = {**plan.summary, "replans": plan.summary.get("replans", 0) + 1}
    return dataclasses.replace(plan, **arrays, timeline=timeline, summary=summary)


def window(plan: GaitPlan, a: int, b: int) -> GaitPlan:
    """Samples a..b−1 of a whole-walk plan as a plan (its timeline holds the swings inside,
    re-indexed), e.g. for the simulator's feed-forward of a replanned stretch."""
    tl = plan.timeline
    swings = tuple(
        dataclasses.replace(sw, k0=sw.k0 - a) for sw in tl.swings if sw.k0 >= a and sw.k0 + sw.n < b
    )
    sub = Timeline(
        t=tl.t[a:b],
        dt=tl.dt,
        support=tl.support[a:b],
        swings=swings,
        p_world_ankle_static=tl.p_world_ankle_static[:, a:b],
        zmp_knots=tl.zmp_knots,
        t_ss=tl.t_ss,
        t_ds=tl.t_ds,
    )
    arrays = {n: None if getattr(plan, n) is None else getattr(plan, n)[a:b] for n in SERIES}
    return dataclasses.replace(plan, **arrays, timeline=sub, summary={**plan.summary})
