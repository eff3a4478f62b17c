"""The planning pipeline: config → footsteps → swing → ZMP compensation → preview → IK.

``plan(config, case)`` runs Sections 3-4 of Zhao & Gao 2019 end to end at the planner's sample
period and returns a :class:`GaitPlan` that carries its own diagnostics (ZMP tracking errors,
friction margin). Pure numpy/scipy: no simulator is imported here.

The friction-constrained swing (Eq. 24) needs the pendulum's yaw moment M_z^pend(t), which
depends on the CoM motion, which depends (through the compensated ZMP, Sec. 4.1) on the swing.
The planner solves this fixed point by iteration: swing with the last M_z^pend → compensated
reference → preview control → new M_z^pend, until it changes less than ``planner.mpend_tol``.
Each round after the first re-tracks only the reference's x (the swing's y, z and ÿ = 0 do not
move between rounds, so neither does its y); without compensation the reference ignores the
swing, so it is tracked once. Neither changes a value: ``_FAST = False`` runs the plain loop
the tests compare against. The IK runs once, after the fixed point.
"""

from __future__ import annotations

import dataclasses
import functools
import threading
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numba
import numpy as np

from . import _replan_kernels as _rk
from .config import STRATEGY_SWING, Config, check_walk_size, config_to_dict
from .errors import ConfigError, InfeasibleGait
from .footsteps import DOUBLE, Timeline, build_timeline
from .friction import t_fcri as t_fcri_fn
from .io import write_json, write_npz
from .kinematics import JOINT_NAMES, leg_ik, range_violation, rot_z
from .limit_surface import SoleQuadrature, coupled_yaw_ratio, sole_quadrature
from .limits import GaitLimits, gait_limits, sole_mean_radius, sole_polygon
from .lipm import cart_table_zmp, mz_pend
from .preview import _closed_loop, _feedforward_rows, preview_gains, preview_track
from .provenance import provenance
from .swing import (
    _UNIT,
    _bang_coast_bang_rows,
    bang_coast_bang_rows,
    landing_samples,
    lift_samples,
    quartic_x,
    swing_z,
)
from .three_mass import point_mass_yaw_moment, zmp_of_point_masses
from .yaw import (
    check_clearance,
    check_waist,
    lever,
    upper_body_inertia,
    waist_schedule,
    waist_track,
    yaw_inertias,
    yaw_tracks,
)
from .zmp import _leg_factors, compensated_pendulum_zmp, reference_zmp

__all__ = [
    "GaitPlan",
    "plan",
    "CASES",
    "config_for_case",
]

#: The paper's four cases: (swing_x, zmp_compensation).
CASES: dict[int, tuple[str, bool]] = {
    1: ("friction", True),
    2: ("friction", False),
    3: ("quartic", True),
    4: ("quartic", False),
}


def config_for_case(cfg: Config, case: int | None) -> Config:
    """``cfg`` with the swing planner and ZMP compensation of the paper's case 1-4; a
    ``planner.yaw_strategy`` other than ``swing_shaping`` sets the swing itself."""
    forced = STRATEGY_SWING.get(cfg.planner.yaw_strategy)
    if case is None:
        if forced is None or cfg.gait.swing_x == forced:
            return cfg
        return _case_config(cfg, forced, cfg.gait.zmp_compensation)
    if case not in CASES:
        raise ConfigError("--case", case, "must be 1, 2, 3 or 4")
    swing_x, comp = CASES[case]
    swing_x = forced or swing_x
    if cfg.gait.swing_x == swing_x and cfg.gait.zmp_compensation == comp:
        return cfg  # already the case's: no re-validation
    return _case_config(cfg, swing_x, comp)


@functools.lru_cache(maxsize=32)
def _case_config(cfg: Config, swing_x: str, comp: bool) -> Config:
    """``cfg.with_overrides`` of the case's two keys, cached (configs are frozen and hashable;
    the validation of ``with_overrides`` is a tenth of a plan's time)."""
    return cfg.with_overrides({"gait.swing_x": swing_x, "gait.zmp_compensation": comp})


#: The per-sample arrays of a :class:`GaitPlan`, in ``plan.npz`` order (the last two may be
#: ``None``).
SERIES = (
    "t",
    "com",
    "com_vel",
    "com_acc",
    "zmp_ref",
    "zmp_pend_ref",
    "zmp_pend",
    "zmp_model",
    "ankle_left",
    "ankle_right",
    "ankle_acc_left",
    "ankle_acc_right",
    "pelvis",
    "support",
    "mz_required",
    "mz_pend",
    "t_fcri",
    "q",
    "zmp_three_mass",
    "mz_three_mass",
)


@dataclass(frozen=True)
class GaitPlan:
    """A planned walk sampled at ``dt``. World frame, SI units; N samples.

    Attributes:
        t: (N,) s.
        com, com_vel, com_acc: (N, 3) pendulum CoM, m, m/s, m/s².
        zmp_ref: (N, 2) whole-robot reference ZMP, m.
        zmp_pend_ref: (N, 2) pendulum ZMP reference given to the preview controller, m.
        zmp_pend: (N, 2) pendulum (cart-table) ZMP of the planned CoM, m.
        zmp_model: (N, 2) ZMP of the planned motion by ``planner.model`` (three-mass, or the
            whole-body model of :mod:`antislip.multibody`), m.
        ankle_left, ankle_right: (N, 3) ankle centres, m; ankle_acc_left/right (N, 3), m/s².
        pelvis: (N, 3) pelvis (midpoint of the hip joints), m; the trunk stays upright.
        support: (N,) 0 double, 1 left, 2 right.
        mz_required: (N,) yaw moment on the support foot, Eq. 9 (about the support ankle; about
            the ankle midpoint in double support) by ``planner.model``, N*m.
        zmp_three_mass, mz_three_mass: the same by the three-mass model (for comparison).
        mz_pend: (N,) its pendulum part, N*m.
        t_fcri: (N,) threshold friction moment, Eq. 11, N*m.
        q: (N, 12) joint angles, rad, columns ``joint_names``.
        case: paper case number or None.
        config: the resolved configuration used (cycle resolved when it was ``min``).
        summary: scalar diagnostics (see :func:`plan`).
        yaw, yaw_acc: (N, 3) yaw of the left foot, the right foot and the trunk, rad, and its
            acceleration, rad/s² (:mod:`antislip.yaw`); ``None`` on a straight walk (all 0).
        waist, waist_acc: (N,) the waist yaw joint's angle φ (the upper body against the
            pelvis, ``robot.waist_yaw``), rad, and its acceleration, rad/s²; ``None`` when the
            upper body does not move (no waist, or ``planner.yaw_strategy: swing_shaping``).
    """

    t: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp_ref: np.ndarray
    zmp_pend_ref: np.ndarray
    zmp_pend: np.ndarray
    zmp_model: np.ndarray
    ankle_left: np.ndarray
    ankle_right: np.ndarray
    ankle_acc_left: np.ndarray
    ankle_acc_right: np.ndarray
    pelvis: np.ndarray
    support: np.ndarray
    mz_required: np.ndarray
    mz_pend: np.ndarray
    t_fcri: np.ndarray
    q: np.ndarray
    joint_names: tuple[str, ...]
    case: int | None
    config: Config
    timeline: Timeline
    limits: GaitLimits
    summary: dict[str, Any] = field(default_factory=dict)
    zmp_three_mass: np.ndarray | None = None
    mz_three_mass: np.ndarray | None = None
    yaw: np.ndarray | None = None
    yaw_acc: np.ndarray | None = None
    waist: np.ndarray | None = None
    waist_acc: np.ndarray | None = None

    @property
    def dt(self) -> float:
        """Sample period, s."""
        return self.timeline.dt

    @property
    def single_support(self) -> np.ndarray:
        """(N,) bool mask of single-support samples."""
        return self.support != DOUBLE

    def save(self, out_dir: str | Path, *, plots: bool = True) -> list[Path]:
        """Write ``plan.npz``, ``plan.json`` (config, limits, summary) and the PNG plots."""
        out = Path(out_dir)
        paths = [
            write_npz(out / "plan.npz", self.arrays()),
            write_json(
                out / "plan.json",
                {
                    "provenance": provenance(self.config),
                    "config": config_to_dict(self.config),
                    "limits": self.limits.as_dict(),
                    "summary": self.summary,
                },
            ),
        ]
        if plots:
            from .plots import plot_plan  # matplotlib only when plotting

            paths += plot_plan(self, out)
        return paths

    def arrays(self) -> dict[str, np.ndarray]:
        """The time series as a dict of arrays (what ``plan.npz`` holds)."""
        names = SERIES
        out = {k: getattr(self, k) for k in names}
        if self.yaw is not None:
            out["yaw"], out["yaw_acc"] = self.yaw, self.yaw_acc
        if self.waist is not None:
            out["waist"], out["waist_acc"] = self.waist, self.waist_acc
        out["joint_names"] = np.array(self.joint_names)
        return out


def _check_cycle(cfg: Config, lim: GaitLimits) -> float:
    """The numeric ``gait.cycle``, s, checked against the slip-free minimum (friction swing).
    ``min`` is resolved before, by :func:`antislip.cycle.min_slip_free_cycle`."""
    gait, dt = cfg.gait, cfg.planner.dt
    r = gait.double_support_ratio
    if gait.cycle == "min":
        raise ValueError("gait.cycle 'min' is resolved by plan(), not _plan()")
    cycle = float(gait.cycle)
    if gait.swing_x == "friction":
        n_ss = int(round(cycle * (1 - r) / dt))
        if n_ss * dt < lim.t_swing_bound_s - 1e-12:
            raise InfeasibleGait(
                "yaw friction (Eqs. 20-25): step cycle",
                cycle,
                lim.step_cycle_bound_s,
                "s",
                f"below the slip-free bound {lim.step_cycle_bound_s:.4f} s (single support "
                f"{lim.t_swing_bound_s:.4f} s, M_z^pend = 0), {lim.speed_bound_kmh:.3f} km/h; "
                "gait.cycle = min finds the shortest slip-free cycle",
            )
    return cycle


def _lift_tables(cfg: Config, tl: Timeline, rbar: float) -> dict[int, tuple]:
    """Per swing length n: the lift z, z̈ (n+1,) and T_fcri(t) of Eq. 11 (n+1,), with the
    landing phase of ``gait.landing_*`` at the end (:func:`antislip.swing.swing_z`)."""
    r, g, ga = cfg.robot, cfg.planner.gravity, cfg.gait
    n_land = landing_samples(ga.landing_time, tl.dt)
    n_lift = lift_samples(ga.landing_time, tl.dt, tl.turns)
    out = {}
    for sw in tl.swings:
        if sw.n not in out:
            z, _, zdd = swing_z(
                ga.step_height,
                sw.n,
                tl.dt,
                n_land=n_land,
                clearance_m=ga.landing_clearance,
                n_lift=n_lift,
            )
            tf = t_fcri_fn(cfg.ground.mu_design, r.m_pend, r.m_leg, r.m_leg, zdd, rbar, g)
            out[sw.n] = (z, zdd, tf)
    return out


def _swing_tracks(
    cfg: Config,
    tl: Timeline,
    mz_pend_swings: list[np.ndarray],
    tf_rest: float,
    lifts: dict[int, tuple],
    margin_nm: float,
    scale: list[float] | None = None,
    into: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None,
    groups: list[tuple] | None = None,
    t_limit: list[np.ndarray] | None = None,
    profiles: list[tuple[np.ndarray, np.ndarray]] | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[dict[str, float]]]:
    """Ankle positions and accelerations (2, N, 3) with every swing filled in; T_fcri (N,).

    The friction swing keeps |M_z^pend + M_z^swg| ≤ T_fcri − ``margin_nm`` for the given
    M_z^pend, so a change of M_z^pend below the margin cannot break the friction limit. The
    multibody rounds shrink each swing's acceleration bounds by a factor ``scale[i]`` ≤ 1.
    The forward motion takes the first n − n_land intervals of each swing; the foot then holds
    its foothold's x through the landing phase.

    ``into``: the (pos, acc, T_fcri) this function returned for the same plan (another
    M_z^pend): only the swings' x and ẍ are rewritten, in place (y, z, z̈ and T_fcri do not
    depend on M_z^pend); the values are those of a fresh call. ``groups``: what
    :func:`_swing_groups` returned for the same arguments (computed when not given).
    ``t_limit``: per swing, the yaw limit (n + 1,) to plan against instead of Eq. 11's T_fcri
    (``planner.friction_model: limit_surface``), N*m. ``profiles``: per swing, a given
    motion along its path (s, s̈) on its first n − n_land intervals, each (n − n_land + 1,),
    played instead of solving the swing (:func:`antislip.turning.overdriven`: a swing's timing
    kept for a larger turn; the friction limit is then not enforced).
    """
    scale = scale or [1.0] * len(tl.swings)
    dt = tl.dt
    n_land = landing_samples(cfg.gait.landing_time, dt)
    n_lift = lift_samples(cfg.gait.landing_time, dt, tl.turns)
    if into is None:
        pos = tl.p_world_ankle_static.copy()
        acc = np.zeros_like(pos)
        tf_all = np.full(tl.t.size, tf_rest)
    else:
        pos, acc, tf_all = into
    info: list[dict[str, float]] = [{} for _ in tl.swings]
    if profiles is not None:
        for i, sw in enumerate(tl.swings):
            length = sw.chord if sw.turns else sw.distance
            u, udd = profiles[i]
            phases = (n_lift, n_land)
            _write_swing(sw, lifts, phases, pos, acc, tf_all, u * length, udd * length, into)
            info[i] = {"t_ac_s": float("nan"), "t_de_s": float("nan")}
    elif (
        _COMPILED
        and cfg.gait.swing_x == "friction"
        and into is not None
        and t_limit is None
        and not tl.turns
        and _later_swings(
            tl,
            mz_pend_swings,
            groups or _swing_groups(cfg, tl, lifts, margin_nm, scale),
            dt,
            n_land,
            pos,
            acc,
            info,
        )
    ):
        pass  # (a later round's swings, compiled; where one fails, the plain loop raises)
    elif cfg.gait.swing_x == "friction":
        for grp in groups or _swing_groups(cfg, tl, lifts, margin_nm, scale):
            idx, n, n_x, tf, sgn, k, sc, dist = grp
            sl = slice(n_lift, n_lift + n_x)  # the samples of the forward motion
            mz = np.array([mz_pend_swings[i][sl] for i in idx])
            if t_limit is not None:
                tf = np.array([t_limit[i][sl] for i in idx]) - margin_nm
            # acceleration_bounds for every swing of the group at once (the same arithmetic)
            x, _, a, t_ac, t_de = bang_coast_bang_rows(
                sc * ((tf + sgn * mz) / k), sc * ((tf - sgn * mz) / k), dist, dt
            )
            for row, i in enumerate(idx):
                _write_swing(
                    tl.swings[i], lifts, (n_lift, n_land), pos, acc, tf_all, x[row], a[row], into
                )
                info[i] = {"t_ac_s": float(t_ac[row]), "t_de_s": float(t_de[row])}
    else:
        for i, sw in enumerate(tl.swings):
            length = sw.chord if sw.turns else sw.distance
            sx = quartic_x(length, sw.n - n_land - n_lift, dt)
            _write_swing(sw, lifts, (n_lift, n_land), pos, acc, tf_all, sx.x, sx.a, into)
            info[i] = {"t_ac_s": sx.t_ac, "t_de_s": sx.t_de}
    return pos, acc, tf_all, info


def _later_swings(tl, mz_pend_swings, groups, dt, n_land, pos, acc, info) -> bool:
    """A later round's friction swings on a straight walk (:func:`_swing_tracks` with
    ``into``), each group in one compiled call (:func:`_later_swing_rows`); False, with the
    arrays part-written, where a swing fails a check (the plain loop then raises its error)."""
    for idx, n, n_x, tf, sgn, k, sc, dist in groups:
        sws = [tl.swings[i] for i in idx]
        t1, tau = np.empty(len(idx)), np.empty(len(idx))
        ok = _later_swing_rows(
            np.array([mz_pend_swings[i][:n_x] for i in idx]),
            tf,
            sgn[:, 0],
            k[:, 0],
            sc[:, 0],
            dist,
            float(dt),
            _UNIT,
            n,
            n_land,
            np.array([sw.leg for sw in sws]),
            np.array([sw.k0 for sw in sws]),
            np.array([sw.p_from[0] for sw in sws]),
            np.array([sw.p_to[0] for sw in sws]),
            pos,
            acc,
            t1,
            tau,
        )
        if not ok:
            return False
        for row, i in enumerate(idx):
            info[i] = {"t_ac_s": float(t1[row]), "t_de_s": float(tau[row])}
    return True


@numba.njit(cache=True)
def _later_swing_rows(
    mz, tf, sgn, k, sc, d, dt, unit, n, n_land, legs, k0, x_from, x_to, pos, acc, t1, tau,
):  # fmt: skip  # pragma: no cover - compiled
    """One group's friction swings (m rows of n samples, the forward motion on the first
    n_x = n − n_land intervals) for M_z^pend ``mz`` (m, n_x), N m, compiled with the
    arithmetic of the numpy calls they stand for: Eq. 24's bounds a_up, a_dn =
    sc ((T_fcri − margin ± sgn M_z^pend) / k) (``tf`` (n_x,), ``sgn``, ``k`` = m_leg |Δy|,
    ``sc`` (m,)), m/s²; :func:`antislip.swing.bang_coast_bang_rows` over ``d`` (m,), m (its
    checks: bounds > 0, the travel within reach, the landing at rest to 1e-9 m; False if one
    fails); each swing's x (from ``x_from`` to ``x_to``, m) and ẍ into ``pos``/``acc``
    (2, N, 3) as ``_write_swing`` with ``into``; its switching times into ``t1``, ``tau``, s."""
    m, n_x = mz.shape
    a_up = np.empty((m, n_x))
    a_dn = np.empty((m, n_x))
    worst = np.inf
    for r in range(m):
        for j in range(n_x):
            smz = sgn[r] * mz[r, j]
            a_up[r, j] = sc[r] * ((tf[j] + smz) / k[r])
            a_dn[r, j] = sc[r] * ((tf[j] - smz) / k[r])
            worst = min(worst, a_up[r, j], a_dn[r, j])
    if not worst > 0.0:  # (NaN too: the plain call decides)
        return False
    u = np.empty((m, n_x))
    v = np.empty((m, n_x + 1))
    x = np.empty((m, n_x + 1))
    d_max = np.empty(m)
    _bang_coast_bang_rows(a_up, a_dn, d, dt, unit, u, v, x, t1, tau, d_max)
    err = 0.0
    d_abs = 0.0
    for r in range(m):
        if not d[r] <= d_max[r] * (1 + 1e-12):
            return False
        err = max(err, abs(x[r, n_x] - max(d[r], 0.0)), abs(v[r, n_x]))
        d_abs = max(d_abs, abs(d[r]))
    if not err <= 1e-9 * max(1.0, d_abs):
        return False
    for r in range(m):
        leg, s = legs[r], k0[r]
        x[r, n_x] = max(d[r], 0.0)  # the landing exact
        for t in range(s, s + n + 1):
            pos[leg, t, 0] = x_to[r]  # the landing phase holds the foothold's x
        for j in range(n_x + 1):
            pos[leg, s + j, 0] = x_from[r] + x[r, j]
        for t in range(s, s + n + 1):
            acc[leg, t, 0] = 0.0
        for j in range(n_x):
            acc[leg, s + j, 0] = u[r, j]
        acc[leg, s + n_x, 0] = 0.0
        acc[leg, s + n, 0] = 0.0
        acc[leg, s + n, 1] = 0.0
    return True


def _swing_groups(
    cfg: Config, tl: Timeline, lifts: dict, margin_nm: float, scale: list[float]
) -> list[tuple]:
    """The friction swings grouped by length n, with what their bounds need that does not
    depend on M_z^pend: (indices, n, n_x, T_fcri − margin (n_x,), sign(Δy), m|Δy|, scale
    (each (m, 1)), travel (m,))."""
    r = cfg.robot
    n_land = landing_samples(cfg.gait.landing_time, tl.dt)
    n_lift = lift_samples(cfg.gait.landing_time, tl.dt, tl.turns)
    by_n: dict[int, list[int]] = {}
    for i, sw in enumerate(tl.swings):
        by_n.setdefault(sw.n, []).append(i)
    out = []
    waist = waist_schedule(cfg, tl)
    inertia = yaw_inertias(r) if (tl.turns or waist is not None) else None
    i_u = upper_body_inertia(r) if waist is not None else 0.0
    for n, idx in by_n.items():
        n_x = n - n_land - n_lift
        dy = np.array([tl.swings[i].dy for i in idx])[:, None]
        sgn, k = np.where(dy > 0, 1.0, -1.0), r.m_leg * np.abs(dy)
        dist = np.array([tl.swings[i].distance for i in idx])
        for row, i in enumerate(idx):  # turning, or the upper body turning: antislip.yaw
            if tl.swings[i].turns or waist is not None:
                w = 0.0 if waist is None else i_u * (waist[i][1] - waist[i][0])
                sgn[row, 0], k[row, 0], dist[row] = lever(tl.swings[i], r.m_leg, *inertia, w)
        out.append(
            (
                idx,
                n,
                n_x,
                lifts[n][2][n_lift : n_lift + n_x] - margin_nm,
                sgn,
                k,
                np.array([float(scale[i]) for i in idx])[:, None],
                dist,
            )
        )
    return out


def _write_swing(sw, lifts, phases, pos, acc, tf_all, x, a, into) -> None:
    """One swing's forward x, ẍ (its intervals n_lift to n − n_land, then the foothold's x)
    into the tracks, ``phases`` = (n_lift, n_land); on a first call (``into`` None) also its
    z, z̈ and T_fcri. A turning swing moves along its chord and holds its lift-off position
    through the lift phase."""
    n_lift, n_land = phases
    n = sw.n
    sl = slice(sw.k0, sw.k0 + n + 1)
    slx = slice(sw.k0 + n_lift, sw.k0 + n - n_land + 1)
    if sw.turns:  # x and a along the chord (antislip.yaw): both axes
        e = (sw.p_to[:2] - sw.p_from[:2]) / sw.chord
        pos[sw.leg, sl, :2] = sw.p_to[:2]
        pos[sw.leg, sw.k0 : sw.k0 + n_lift, :2] = sw.p_from[:2]
        pos[sw.leg, slx, :2] = sw.p_from[:2] + x[:, None] * e
        acc[sw.leg, sl, :2] = 0.0
        acc[sw.leg, slx, :2] = a[:, None] * e
    else:
        pos[sw.leg, sl, 0] = sw.p_to[0]  # the landing phase holds the foothold's x
        pos[sw.leg, slx, 0] = sw.p_from[0] + x
        acc[sw.leg, sl, 0] = 0.0
        acc[sw.leg, slx, 0] = a
    if into is None:
        z, zdd, tf = lifts[n]
        pos[sw.leg, sl, 2] = sw.p_from[2] + z
        acc[sw.leg, sl, 2] = zdd
        acc[sw.leg, sw.k0 + n] = 0.0
        tf_all[sw.k0 : sw.k0 + n] = tf[:-1]
    else:
        acc[sw.leg, sw.k0 + n, :2] = 0.0


def _support_point(tl: Timeline, pos: np.ndarray) -> np.ndarray:
    """(N, 3) point O of Eq. 9: the support ankle, or the ankle midpoint in double support."""
    o = 0.5 * (pos[0] + pos[1])
    for sw in tl.swings:
        o[sw.k0 : sw.k0 + sw.n] = sw.p_support
    return o


def _yaw_about(wb, p_world: np.ndarray) -> np.ndarray:
    """(N,) z of :meth:`antislip.multibody.WholeBody.moment_about` (M_0 − P × F), N m: the
    one component the rounds read, with ``np.cross``'s arithmetic for it (P_x F_y − P_y F_x)."""
    return wb.moment_origin[:, 2] - (
        p_world[:, 0] * wb.force[:, 1] - p_world[:, 1] * wb.force[:, 0]
    )


def _rms(x: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.square(x)))) if x.size else 0.0


#: ``False`` runs the fixed point of :func:`_three_mass_stage` as earlier versions did (every
#: round re-tracks both axes; an uncompensated plan solves a swing in its first round too):
#: the reference the tests compare the fast path against. Not a setting.
_FAST = True


def _pendulum_reference(cfg: Config, zmp_ref, pos, acc, offset) -> np.ndarray:
    """(N, 2) pendulum ZMP reference for the preview: compensated for the legs (Eq. 31) with
    ``gait.zmp_compensation``, plus the multibody ``offset``, m."""
    r, g = cfg.robot, cfg.planner.gravity
    if cfg.gait.zmp_compensation:
        pend_ref = compensated_pendulum_zmp(
            zmp_ref, r.m_pend, [r.m_leg, r.m_leg], [pos[0], pos[1]], [acc[0], acc[1]], g
        )
    else:
        pend_ref = zmp_ref
    return pend_ref if offset is None else pend_ref + offset


@numba.njit(cache=True)
def _x_round(
    ref, fac, x_legs, a_legs, off, naxes, mg, zc_g, m_pend, A, B, C, g_i, g_x,
    ff_c, ff_x1, ff_ac, ff_x_end, ff_x_sum, nl, sw_k, sw_o, pend_ref, st, zmp_pend, mz_out,
):  # fmt: skip  # pragma: no cover - compiled
    """A round of the fixed point on x (``naxes`` = 1: a later round) or on x and y (2: the
    first), compiled (these rounds' cost was array overhead), with the arithmetic of the
    numpy functions it stands for, into the round's arrays: the compensated reference
    (Eq. 31 as :func:`antislip.zmp._compensated_axis`, from the reference ``ref`` (N, 2) and
    the legs' factors ``fac`` (2 legs, (m z, m (g + z̈)), N) and their positions and
    accelerations (2, N, 3)), plus ``off`` (N, 2), m; its preview track
    (:func:`antislip.preview.preview_track`, the gains' fields); the pendulum ZMP
    (:func:`antislip.lipm.cart_table_zmp`, ``zc_g`` = z_c / g); and M_z^pend at the swings'
    samples ``sw_k`` about their support ankles ``sw_o`` (:func:`antislip.lipm.mz_pend`),
    N m. With one axis the y columns of ``st`` and ``zmp_pend`` are read.
    """
    n = ref.shape[0]
    P = pend_ref[:, :naxes]  # the round's columns, written in place
    for c in range(naxes):
        for i in range(n):
            r = ref[i, c]
            corr = 0.0
            for leg in range(2):
                corr += fac[leg, 0, i] * a_legs[leg, i, c] - fac[leg, 1, i] * (
                    x_legs[leg, i, c] - r
                )
            P[i, c] = (r + corr / mg) + off[i, c]
    ff = np.empty((n, naxes))
    _feedforward_rows(ff_c, ff_x1, ff_ac, ff_x_end, ff_x_sum, nl, P, ff)
    X0 = np.zeros((3, naxes))
    for c in range(naxes):
        X0[0, c] = P[0, c]
    out = st[:, :, :naxes]
    _closed_loop(A, B, C, g_i, g_x, P, ff, X0, out)
    for c in range(naxes):
        for i in range(n):
            zmp_pend[i, c] = out[i, 0, c] - zc_g * out[i, 2, c]
    for j in range(sw_k.size):
        k = sw_k[j]
        mz_out[j] = m_pend * (
            (zmp_pend[k, 0] - sw_o[j, 0]) * st[k, 2, 1]
            - (zmp_pend[k, 1] - sw_o[j, 1]) * st[k, 2, 0]
        )


@functools.lru_cache(maxsize=16)
def _sole_quadrature(sole) -> SoleQuadrature:
    """:func:`antislip.limit_surface.sole_quadrature` of a sole config (cached)."""
    poly = None if sole.polygon is None else np.asarray(sole.polygon, dtype=float)
    return sole_quadrature(sole.length, sole.width, poly)


def _coupled_limit(
    cfg, st, pos, acc, sw_k, sw_o, sw_leg, sw_t_fcri, zmp_ref=None, sw_yaw=None
) -> np.ndarray:
    """The coupled yaw limit (``planner.friction_model: limit_surface``) at the swings' samples
    ``sw_k``, N*m: Eq. 11-12's T_fcri times :func:`antislip.limit_surface.coupled_yaw_ratio`
    of the support sole (origin at the support ankle ``sw_o``) under the tangential force
    f_t = m_pend c̈ + m_swg ẍ_swg (the support leg is at rest) and the linear pressure centred
    on the planned ZMP of the motion (``st`` the preview track, ``pos``/``acc`` the legs): the
    three-mass ZMP, or, given ``zmp_ref`` (the multibody rounds, whose whole-body ZMP tracks
    the reference while the three-mass one is offset from it), the reference. f_t over μ_d N,
    with N of Eq. 11 (= T_fcri / (μ_d r̄)). ``sw_yaw``: the support foot's yaw at each sample (a
    turning walk): the force and the CoP are turned into its frame."""
    r, g = cfg.robot, cfg.planner.gravity
    mu = cfg.ground.mu_design
    a_com = st[sw_k, 2, :]
    f_t = r.m_pend * a_com + r.m_leg * acc[sw_leg, sw_k, :2]
    normal = sw_t_fcri / (mu * sole_mean_radius(r.sole))
    m = sw_k.size
    if zmp_ref is not None:
        zmp = zmp_ref[sw_k]
    else:
        com = np.column_stack([st[sw_k, 0, 0], st[sw_k, 0, 1], np.full(m, r.com_height)])
        com_acc = np.column_stack([a_com, np.zeros(m)])
        zmp = zmp_of_point_masses(
            [r.m_pend, r.m_leg, r.m_leg],
            [com, pos[0, sw_k], pos[1, sw_k]],
            [com_acc, acc[0, sw_k], acc[1, sw_k]],
            g,
        )
    cop = zmp - sw_o
    if sw_yaw is not None:  # world → support foot frame
        c, s = np.cos(sw_yaw)[:, None], np.sin(sw_yaw)[:, None]
        f_t = np.hstack([c * f_t[:, :1] + s * f_t[:, 1:], -s * f_t[:, :1] + c * f_t[:, 1:]])
        cop = np.hstack([c * cop[:, :1] + s * cop[:, 1:], -s * cop[:, :1] + c * cop[:, 1:]])
    try:
        rho = coupled_yaw_ratio(_sole_quadrature(r.sole), f_t / (mu * normal)[:, None], cop)
    except ConfigError:  # a CoP off the support sole: no linear pressure has it
        d = np.abs(cop) / np.array([r.sole.length / 2, r.sole.width / 2])
        j, ax = np.unravel_index(int(np.argmax(d)), d.shape)
        raise InfeasibleGait(
            f"ZMP (limit surface): the planned ZMP {'xy'[ax]} leaves the support sole",
            float(abs(cop)[j, ax]),
            float((r.sole.length, r.sole.width)[ax] / 2),
            "m",
            "no pressure on the sole has that centre (from the support ankle)",
        ) from None
    # ρ ≤ 0: a tangential force off the CoP that needs a yaw moment of its own (no moment
    # range about the ankle contains 0); kept at 1e-9 so the plan's ratios stay finite
    return sw_t_fcri * np.maximum(rho, RHO_FLOOR)


#: The smallest coupled-limit ratio kept (:func:`_coupled_limit`): a sample that holds no yaw
#: moment at all has T = 1e-9 T_fcri.
RHO_FLOOR = 1e-9


def _three_mass_stage(
    cfg: Config,
    tl: Timeline,
    zmp_ref: np.ndarray,
    gains,
    lifts: dict,
    tf_rest: float,
    *,
    margin: float,
    scale: list[float] | None = None,
    offset: np.ndarray | None = None,
    mz_init: list[np.ndarray] | None = None,
    profiles: list[tuple[np.ndarray, np.ndarray]] | None = None,
) -> dict[str, Any]:
    """Swing ↔ M_z^pend fixed point of Eq. 24 → compensated reference → preview control.

    ``scale`` shrinks each swing's acceleration bounds (multibody yaw correction); ``offset`` is
    added to the pendulum reference (multibody ZMP correction); ``mz_init`` warm-starts the
    fixed point with the previous round's M_z^pend.

    Round k solves every swing for the input M_z^pend_k, tracks the reference and computes
    M_z^pend_{k+1}; it stops when max |M_z^pend_{k+1} − M_z^pend_k| < ``planner.mpend_tol`` and
    returns round k's arrays (planned with a margin of that tolerance, so the limit holds for
    the M_z^pend they produce). Rounds after the first rewrite only the swings' x and ẍ (y,
    z, z̈ and T_fcri do not depend on M_z^pend), so the reference's y and the legs' factors in
    its x are the first round's: they compensate and track x alone, with the same arithmetic
    (so the same values); an uncompensated reference is tracked once, and its first round
    (whose swing nothing reads) solves no swing.
    """
    r, gait, pl = cfg.robot, cfg.gait, cfg.planner
    g = pl.gravity
    friction = gait.swing_x == "friction"
    # a turning walk's swings move in y too: every round compensates and tracks both axes
    fast = _FAST and not tl.turns and profiles is None
    mz_sw = mz_init if mz_init is not None else [np.zeros(sw.n + 1) for sw in tl.swings]
    max_iter = pl.mpend_iterations if friction else 1
    fixed_ref = not gait.zmp_compensation  # then the reference ignores the swing
    st = pend_ref = zmp_pend = None
    pos = acc = tf_all = info = None
    iterations, change = 0, float("inf")
    # the samples of every swing (its n + 1), one after the other, with its support ankle
    sw_k = np.concatenate([np.arange(sw.k0, sw.k0 + sw.n + 1) for sw in tl.swings])
    sw_o = np.concatenate([np.tile(sw.p_support[:2], (sw.n + 1, 1)) for sw in tl.swings])
    sw_split = np.cumsum([sw.n + 1 for sw in tl.swings])[:-1]
    mz_prev = np.concatenate(mz_sw)
    coupled = pl.friction_model == "limit_surface"
    t_lim = t_lim_prev = None  # the coupled limit at the swings' samples, by round
    sw_leg = np.concatenate([np.full(sw.n + 1, sw.leg) for sw in tl.swings])
    sw_t_fcri = np.concatenate([lifts[sw.n][2] for sw in tl.swings])
    sw_yaw = (
        np.concatenate([np.full(sw.n + 1, sw.yaw_support) for sw in tl.swings])
        if tl.turns
        else None
    )
    off = np.zeros((tl.t.size, 2)) if offset is None else np.ascontiguousarray(offset, dtype=float)
    sc = scale or [1.0] * len(tl.swings)
    groups = _swing_groups(cfg, tl, lifts, margin, sc) if friction else None
    x_round_args = (
        r.m_pend * g,
        r.com_height / g,
        r.m_pend,
        gains.A,
        gains.B,
        gains.C,
        gains.g_i,
        gains.g_x,
        *gains.ff_terms,
        sw_k,
        sw_o,
    )
    for iterations in range(1, max_iter + 1):  # noqa: B007 - reported below
        mz_all = None
        if not (fast and fixed_ref and iterations == 1 and max_iter > 1 and not coupled):
            # (the uncompensated first round only needs the preview's M_z^pend; later rounds
            # rewrite only the swings' x and ẍ of the first round's arrays)
            into = (pos, acc, tf_all) if fast and pos is not None else None
            limit = None if t_lim is None else np.split(t_lim, sw_split)
            pos, acc, tf_all, info = _swing_tracks(
                cfg,
                tl,
                mz_sw,
                tf_rest,
                lifts,
                margin,
                scale,
                into=into,
                groups=groups,
                t_limit=limit,
                profiles=profiles,
            )
        if st is None or not fast:
            if fast and not fixed_ref:  # the legs' factors in the later rounds' x
                factors = _leg_factors([r.m_leg, r.m_leg], [pos[0], pos[1]], [acc[0], acc[1]], g)
                fac = np.array([[mz_f, mg_f] for mz_f, mg_f in factors])  # (2 legs, 2, N)
            if _COMPILED and fast and not fixed_ref:  # x and y in one compiled call
                n_all = tl.t.size
                pend_ref, st, zmp_pend = (
                    np.empty((n_all, 2)),
                    np.empty((n_all, 4, 2)),
                    np.empty((n_all, 2)),
                )
                mz_all = np.empty(sw_k.size)
                _x_round(
                    zmp_ref, fac, pos, acc, off, 2, *x_round_args, pend_ref, st, zmp_pend, mz_all
                )
            else:
                pend_ref = _pendulum_reference(cfg, zmp_ref, pos, acc, offset)
                st = preview_track(gains, pend_ref)  # (N, 4, 2)
        elif not fixed_ref:
            # The swing's y, z and ÿ = 0 do not change between rounds (_swing_tracks rewrites
            # only x and ẍ), so neither do the reference's y nor the legs' factors in its x:
            # only x is compensated and tracked again, with the same arithmetic as the whole
            # reference (so exactly), in one compiled call.
            mz_all = np.empty(sw_k.size)
            _x_round(zmp_ref, fac, pos, acc, off, 1, *x_round_args, pend_ref, st, zmp_pend, mz_all)
        if mz_all is None:
            zmp_pend = cart_table_zmp(st[:, 0, :], st[:, 2, :], r.com_height, g)
            # M_z^pend about each support ankle over its swing, every swing in one call
            mz_all = mz_pend(r.m_pend, zmp_pend[sw_k], st[sw_k, 2, :], sw_o)
        change = float(np.max(np.abs(mz_all - mz_prev)))
        if coupled and pos is not None:
            # the coupled limit of this round's motion; the next round plans against it, and
            # the margin must cover both changes: |ΔM_z^pend| + |ΔT| < tol
            t_lim_prev, t_lim = (
                t_lim,
                _coupled_limit(
                    cfg,
                    st,
                    pos,
                    acc,
                    sw_k,
                    sw_o,
                    sw_leg,
                    sw_t_fcri,
                    None if offset is None else zmp_ref,
                    sw_yaw,
                ),
            )
            base = sw_t_fcri if t_lim_prev is None else t_lim_prev
            change += float(np.max(np.abs(t_lim - base)))
        if change < pl.mpend_tol:
            break  # the arrays of this round already satisfy the limit (margin >= change)
        mz_sw, mz_prev = np.split(mz_all, sw_split), mz_all
    if pos is None:  # converged in the skipped first round: its swing, as the plain loop's
        pos, acc, tf_all, info = _swing_tracks(
            cfg, tl, mz_sw, tf_rest, lifts, margin, scale, profiles=profiles
        )
    if coupled:  # the plan's limit: the coupled one of the motion returned
        for sw, lim in zip(tl.swings, np.split(t_lim, sw_split)):
            tf_all[sw.k0 : sw.k0 + sw.n] = lim[:-1]
    if friction and change >= pl.mpend_tol:
        raise InfeasibleGait(
            "yaw friction (Eq. 24): M_z^pend fixed point did not converge",
            change,
            pl.mpend_tol,
            "N*m",
            f"after {iterations} rounds; raise planner.mpend_iterations",
        )
    n = tl.t.size
    com = np.column_stack([st[:, 0, 0], st[:, 0, 1], np.full(n, r.com_height)])
    com_acc = np.column_stack([st[:, 2, 0], st[:, 2, 1], np.zeros(n)])
    return {
        "pos": pos,
        "acc": acc,
        "tf_all": tf_all,
        "info": info,
        "st": st,
        "mz_sw": mz_sw,
        "pend_ref": pend_ref,
        "zmp_pend": zmp_pend,
        "iterations": iterations,
        "change": change,
        "com": com,
        "com_acc": com_acc,
    }


#: Samples per call of the analytic leg IK: its two dozen (N,) temporaries then stay in cache
#: (a 384-stride walk's IK ran 5x slower in one piece).
_IK_CHUNK = 4096


def _hip_and_joints(
    cfg: Config, tl: Timeline, com: np.ndarray, pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Pelvis (CoM minus the fixed offset, upright trunk) and the joint angles by IK.

    A described robot (``robot.description``): the base at the pendulum's mass centre plus its
    walking-posture offset, and :class:`antislip.robot_model.LegIK` for the legs; the pelvis
    returned is the base.

    ``planner.pelvis_offset_m`` shifts the pelvis (and so the joints) in x, not the CoM the ZMP
    and the yaw moments were planned on: a perturbation below the plan's own accuracy."""
    if cfg.planner.pelvis_offset_m:
        com = com + np.array([cfg.planner.pelvis_offset_m, 0.0, 0.0])
    if cfg.robot.description is not None:
        from .robot_model import leg_ik_of

        ik = leg_ik_of(cfg.robot)
        base = com + np.asarray(ik.params.base_from_pendulum_m)
        q = ik.solve(tl.t, base, {"left": pos[0], "right": pos[1]})
        ik.check_ranges(tl.t, q)
        return base, q
    if _COMPILED and not getattr(tl, "turns", False):
        return _flat_hip_and_joints(cfg, tl, com, pos)
    return _plain_hip_and_joints(cfg, tl, com, pos)


#: ``False`` solves the Table 1 robot's straight-walk leg IK with :func:`leg_ik` (numpy, in
#: chunks) and checks the joint ranges after it, solves and writes a later round's friction
#: swings with :func:`antislip.swing.bang_coast_bang_rows` and ``_write_swing``, compensates
#: and tracks the fast fixed point's first round in numpy (the later ones are always
#: :func:`_x_round`), and computes the plan's three-mass ZMP and its largest hip-ankle
#: distance in numpy: the reference the tests compare the compiled :func:`_flat_hip_and_joints`,
#: :func:`_later_swings`, :func:`_x_round` (both axes), :func:`_zmp_three_mass` and
#: :func:`_max_hip_ankle` against. Not a setting.
_COMPILED = True


def _plain_hip_and_joints(
    cfg: Config, tl: Timeline, com: np.ndarray, pos: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_hip_and_joints` of the Table 1 robot by :func:`leg_ik` (numpy), straight or
    turning; it raises the named errors of a pose out of reach or a joint out of range."""
    geo = cfg.robot.geometry
    pelvis = com - np.array([0.0, 0.0, cfg.robot.com_height - geo.hip_height])
    q = np.empty((tl.t.size, 12))
    # (the replanner's window carries only t: a straight walk)
    yaw = yaw_tracks(tl, pos, np.zeros_like(pos))[0] if getattr(tl, "turns", False) else None
    rot = None if yaw is None else rot_z(yaw)  # (3, N, 3, 3): left foot, right foot, trunk
    for leg, (sign, name) in enumerate(((1.0, "left"), (-1.0, "right"))):
        if yaw is None:
            hip = pelvis + np.array([0.0, sign * geo.hip_width / 2, 0.0])
        else:  # the hips turn with the trunk
            hip = pelvis + rot[2] @ np.array([0.0, sign * geo.hip_width / 2, 0.0])
        for k in range(0, tl.t.size, _IK_CHUNK):  # per sample: the chunks change no value
            c = slice(k, k + _IK_CHUNK)
            q[c, 6 * leg : 6 * leg + 6] = leg_ik(
                hip[c],
                np.eye(3) if rot is None else rot[2, c],
                pos[leg, c],
                np.eye(3) if rot is None else rot[leg, c],
                geo.thigh_length,
                geo.shank_length,
                t_s=tl.t[c],
                leg=name,
            )
    _check_joint_ranges(cfg, tl.t, q)
    return pelvis, q


class _IKScratch(threading.local):
    """Each thread's reused (10, 2, N) temporaries of :func:`_flat_hip_and_joints`, never part
    of what it returns (fresh, ~1.3 MB a call on a 6-step walk, they were page faults). Past
    ``MAX`` floats (a long walk's) a call gets a fresh array, so none is kept."""

    MAX = 1 << 22  # floats, 32 MB

    def __init__(self) -> None:
        self.block = np.empty(0)

    def take(self, n: int) -> np.ndarray:
        """(10, 2, n) float64, its values whatever the last call left."""
        if 20 * n > self.MAX:
            return np.empty((10, 2, n))
        if self.block.size < 20 * n:
            self.block = np.empty(20 * n)
        return self.block[: 20 * n].reshape(10, 2, n)


_IK_SCRATCH = _IKScratch()


@functools.lru_cache(maxsize=16)
def _joint_range(actuators) -> tuple[np.ndarray, np.ndarray]:
    """The twelve joints' position limits (lower, upper), rad, of an actuators config."""
    lo, hi = np.array(actuators.per_joint("position_limit_rad"), dtype=float).T.copy()
    lo.flags.writeable = hi.flags.writeable = False
    return lo, hi


def _flat_hip_and_joints(
    cfg: Config, tl, com: np.ndarray, pos: np.ndarray, buffers=None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_hip_and_joints` of the Table 1 robot on a straight walk (upright trunk, flat
    feet), its arithmetic compiled (``_replan_kernels.ik_pre``, ``ik_alpha``, ``ik_joints``)
    and its transcendentals numpy's, so the angles of :func:`leg_ik`; its errors (a pose out
    of reach, a joint out of range) by the plain call. ``buffers``: ten (2, N) arrays for the
    temporaries (the replanner's reused ones), this thread's reused ones if None."""
    r = cfg.robot
    geo = r.geometry
    n = com.shape[0]
    dz = r.com_height - geo.hip_height
    rx, ry, rz, C, ck, hyp, knee, sk, a1, a2 = _IK_SCRATCH.take(n) if buffers is None else buffers
    A, B = geo.thigh_length, geo.shank_length
    pelvis = np.empty((n, 3))
    if _rk.ik_pre(com, dz, geo.hip_width, A, B, pos, rx, ry, rz, C, ck, hyp, pelvis):
        return _plain_hip_and_joints(cfg, tl, com, pos)
    np.arccos(ck, out=knee)
    _rk.ik_alpha(np.sin(knee, out=sk), C, A, C)  # (asin's argument in C's place)
    np.arcsin(C, out=ck)
    lo, hi = _joint_range(r.actuators)
    q = np.empty((n, 12))
    np.arctan2(rx, hyp, out=a1)
    if _rk.ik_joints(knee, ck, a1, np.arctan2(ry, rz, out=a2), lo, hi, q):
        return _plain_hip_and_joints(cfg, tl, com, pos)
    return pelvis, q


def _joint_names(cfg: Config) -> tuple[str, ...]:
    """The twelve leg joints' names, left leg then right, hip first."""
    if cfg.robot.description is None:
        return JOINT_NAMES
    from .robot_model import leg_ik_of

    return leg_ik_of(cfg.robot).names


def _check_joint_ranges(cfg: Config, t: np.ndarray, q: np.ndarray) -> None:
    """Every planned joint angle within ``robot.actuators.position_limit_rad``, or
    :class:`InfeasibleGait` naming the joint, the angle, the bound and the time."""
    lo, hi = np.array(cfg.robot.actuators.per_joint("position_limit_rad"), dtype=float).T
    hit = range_violation(q, lo, hi)
    if hit is not None:
        k, j, bound = hit
        joint = JOINT_NAMES[j].split("_", 1)[1]
        raise InfeasibleGait(
            f"joint range robot.actuators.position_limit_rad.{joint} ({JOINT_NAMES[j]})",
            float(q[k, j]),
            float(bound),
            "rad",
            f"at t = {t[k]:.3f} s",
        )


def _three_mass_yaw(cfg, tl, com, com_acc, pos, acc) -> tuple[np.ndarray, np.ndarray]:
    """Eq. 9 about O: (M_z^pend + M_z^swg, M_z^pend), each (N,)."""
    r = cfg.robot
    o = _support_point(tl, pos)
    mzp = point_mass_yaw_moment(o, com, com_acc, r.m_pend)
    legs = np.zeros(tl.t.size)
    for sw in tl.swings:
        sl = slice(sw.k0, sw.k0 + sw.n)
        legs[sl] = point_mass_yaw_moment(sw.p_support, pos[sw.leg, sl], acc[sw.leg, sl], r.m_leg)
    if tl.turns:  # the rotations' I ψ̈: the swing leg's and the trunk's (antislip.yaw)
        i_trunk, i_leg = yaw_inertias(r)
        _, yaw_acc = yaw_tracks(tl, pos, acc)
        for sw in tl.swings:
            sl = slice(sw.k0, sw.k0 + sw.n)
            legs[sl] += i_leg * yaw_acc[sw.leg, sl] + i_trunk * yaw_acc[2, sl]
    waist = waist_track(cfg, tl, pos, acc)
    if waist is not None:  # the upper body's I_u φ̈ (held between swings)
        legs += upper_body_inertia(r) * waist[1]
    return mzp + legs, mzp


def _multibody_rounds(cfg, tl, zmp_ref, gains, lifts, tf_rest, stage, pelvis, q, profiles=None):
    """Correct the plan with the whole-body model (``planner.model: multibody``).

    Each round computes the whole-body ZMP and support-ankle yaw moment of the current joint
    motion (:mod:`antislip.multibody`), then
    - ZMP (with ``gait.zmp_compensation``): feeds the error back into the pendulum reference
      (Kajita 2003's second stage);
    - yaw (friction swing): scales each swing's acceleration bounds by T_fcri / max|M_z| of
      that swing (slightly less), so the multibody moment meets T_fcri at its peak;
    and re-plans swing, preview and IK. It stops when the single-support ZMP error is below
    ``planner.mb_tol`` with the yaw limit kept, when the error stops improving, or after
    ``planner.mb_iterations`` rounds; the best round that keeps the yaw limit is returned.
    """
    from .multibody import _floor_wrench

    pl = cfg.planner
    friction = cfg.gait.swing_x == "friction"
    ss = tl.support != DOUBLE
    offset = np.zeros_like(zmp_ref)
    margin = pl.mpend_tol if friction else 0.0
    scale = [1.0] * len(tl.swings)
    rounds: list[dict[str, Any]] = []
    best = None
    for rnd in range(1, pl.mb_iterations + 1):
        yaw = _yaw_of(tl, stage)
        waist = waist_track(cfg, tl, stage["pos"], stage["acc"])
        wb = _floor_wrench(
            cfg,
            pelvis,
            q,
            tl.dt,
            None if yaw is None else yaw[2],
            None if waist is None else waist[0],
        )
        err = wb.zmp - zmp_ref
        err_ss = err[ss]
        err_max = np.max(np.abs(err_ss), axis=0)
        e_max = float(np.max(err_max))
        mz_mb = _yaw_about(wb, _support_point(tl, stage["pos"]))
        tf = stage["tf_all"]
        per_swing = [
            float(np.max(np.abs(mz_mb[sw.k0 : sw.k0 + sw.n]) / tf[sw.k0 : sw.k0 + sw.n]))
            for sw in tl.swings
        ]
        ratio = float(np.max(np.abs(mz_mb[ss]) / tf[ss]))
        rounds.append(
            {
                "round": rnd,
                "zmp_err_max_m": err_max.tolist(),
                "zmp_err_rms_m": np.sqrt(np.mean(err_ss**2, axis=0)).tolist(),
                "mz_ratio_max": ratio,
                "swing_bound_scale": list(scale),
            }
        )
        ok_yaw = (not friction) or ratio <= 1.0 or profiles is not None  # (given swings)
        if ok_yaw and (best is None or e_max < best[0]):
            best = (e_max, stage, pelvis, q, wb)
        if ok_yaw and (e_max < pl.mb_tol or not cfg.gait.zmp_compensation):
            break
        settled = rnd > 2 and rounds[-2]["swing_bound_scale"] == scale
        if settled and ok_yaw and e_max > 0.98 * max(rounds[-2]["zmp_err_max_m"]):
            break  # stopped improving (and the yaw scaling has settled)
        if rnd == pl.mb_iterations:
            break
        if cfg.gait.zmp_compensation:  # Cases 2 and 4 stay plain LIPM preview control
            offset = offset - err
        if friction:
            scale = [
                s * min(1.0, (1.0 - 2e-3) / r) if r > 1.0 - 2e-3 else s
                for s, r in zip(scale, per_swing)
            ]
        stage = _three_mass_stage(
            cfg,
            tl,
            zmp_ref,
            gains,
            lifts,
            tf_rest,
            margin=margin,
            scale=scale,
            offset=offset,
            mz_init=stage["mz_sw"],
            profiles=profiles,
        )
        pelvis, q = _hip_and_joints(cfg, tl, stage["com"], stage["pos"])
    if best is None:
        raise InfeasibleGait(
            "yaw friction, multibody model: |M_z| exceeds T_fcri",
            rounds[-1]["mz_ratio_max"],
            1.0,
            "x T_fcri",
            f"after {len(rounds)} rounds; lengthen gait.cycle",
        )
    _, stage, pelvis, q, wb = best
    return stage, pelvis, q, wb, rounds


def plan(config: Config, case: int | None = None) -> GaitPlan:
    """Plan a walk (Sections 3-4 of Zhao & Gao 2019).

    Args:
        config: from :func:`antislip.load_config`.
        case: 1-4 sets ``gait.swing_x`` / ``gait.zmp_compensation`` as the paper's cases;
            ``None`` uses the config as it is.

    Returns:
        The :class:`GaitPlan`. ``summary`` holds: cycle and speed, the pendulum's preview
        tracking error (``preview_err_*``), the three-mass ZMP error against the reference in
        single support (``zmp_model_err_*``), the peak ``mz_required / t_fcri`` in single support
        (``mz_ratio_max``), and the fixed-point iterations.

    Raises:
        InfeasibleGait: the cycle is below the slip-free minimum (the message names it), or
            M_z^pend leaves no admissible swing acceleration.
        UnreachablePose: an ankle leaves the leg's reach.
    """
    cfg = config_for_case(config, case)
    search: dict[str, Any] | None = None
    if cfg.gait.cycle == "min":  # resolved by the one search, and recorded as such
        from .cycle import min_slip_free_cycle

        # counter-rotation's own fastest quartic; otherwise the friction swing's cycle
        own = "quartic" if cfg.planner.yaw_strategy == "counter_rotation" else "friction"
        found = min_slip_free_cycle(cfg, swing_x=own)
        search = found.as_dict()
        if cfg.gait.swing_x == own:
            p = found.plan
        else:  # the quartic swing at the friction swing's cycle (the cases compare at one speed)
            p = _plan(cfg.with_overrides({"gait.cycle": found.cycle_s}))
    else:
        p = _plan(cfg)
    return dataclasses.replace(
        p, case=case, summary={**p.summary, "case": case, "cycle_search": search}
    )


def _plan(cfg: Config, profiles: list | None = None) -> GaitPlan:
    """:func:`plan` at a numeric ``gait.cycle`` (``case`` is set by :func:`plan`); ``profiles``
    plays given swing motions (:func:`_swing_tracks`)."""
    r, gait, pl = cfg.robot, cfg.gait, cfg.planner
    g = pl.gravity
    lim = gait_limits(cfg)
    rbar = sole_mean_radius(r.sole)
    # given swings are played as they are, not shaped by the limit (turning.overdriven)
    cycle = _check_cycle(cfg, lim) if profiles is None else float(cfg.gait.cycle)
    check_walk_size(cfg, cycle)  # before anything the walk's length sizes is allocated
    tl = build_timeline(
        step_length=gait.step_length,
        step_width=gait.step_width,
        steps=gait.steps,
        cycle=cycle,
        double_support_ratio=gait.double_support_ratio,
        ankle_height=r.geometry.ankle_height,
        dt=pl.dt,
        t_stand=pl.t_stand,
        t_start_shift=pl.t_start_shift,
        t_final_ds=pl.t_final_ds,
        t_end_stand=pl.t_end_stand,
        closing_step=gait.closing_step,
        turn_per_step=gait.turn_per_step,
    )
    n_all = tl.t.size
    zmp_ref = reference_zmp(tl.t, tl.zmp_knots)
    try:
        gains = preview_gains(pl.dt, r.com_height, g, pl.q_e, pl.r, pl.preview_horizon)
    except (np.linalg.LinAlgError, ValueError) as exc:  # no stabilising Riccati solution
        raise ConfigError(
            "planner.r",
            pl.r,
            f"the preview controller's Riccati equation (Eq. 32) has no stabilising solution "
            f"for q_e / r = {pl.q_e / pl.r:.3g}, com_height {r.com_height:g} m, dt {pl.dt:g} s "
            f"({exc}); the default q_e / r is 1e10",
        ) from None
    lifts = _lift_tables(cfg, tl, rbar)
    tf_rest = float(t_fcri_fn(cfg.ground.mu_design, r.m_pend, r.m_leg, r.m_leg, 0.0, rbar, g))
    friction = gait.swing_x == "friction"
    ss = tl.support != DOUBLE
    stage = _three_mass_stage(
        cfg,
        tl,
        zmp_ref,
        gains,
        lifts,
        tf_rest,
        margin=pl.mpend_tol if friction else 0.0,
        profiles=profiles,
    )
    gap = check_clearance(
        tl, stage["pos"], _yaw_of(tl, stage), sole_polygon(r.sole), gait.foot_clearance
    )
    pelvis, q = _hip_and_joints(cfg, tl, stage["com"], stage["pos"])
    mb_rounds: list[dict[str, Any]] = []
    wb = None
    if pl.model == "multibody":
        stage, pelvis, q, wb, mb_rounds = _multibody_rounds(
            cfg, tl, zmp_ref, gains, lifts, tf_rest, stage, pelvis, q, profiles
        )
    pos, acc, tf_all, swing_info = stage["pos"], stage["acc"], stage["tf_all"], stage["info"]
    st, pend_ref, zmp_pend = stage["st"], stage["pend_ref"], stage["zmp_pend"]
    iterations, change = stage["iterations"], stage["change"]
    com, com_acc = stage["com"], stage["com_acc"]
    com_vel = np.column_stack([st[:, 1, 0], st[:, 1, 1], np.zeros(n_all)])
    if _COMPILED:
        zmp_3m = _zmp_three_mass(r.m_pend, r.m_leg, com, com_acc, pos, acc, g, np.empty((n_all, 2)))
    else:
        zmp_3m = zmp_of_point_masses(
            [r.m_pend, r.m_leg, r.m_leg], [com, pos[0], pos[1]], [com_acc, acc[0], acc[1]], g
        )
    mz_3m, mz_pend_all = _three_mass_yaw(cfg, tl, com, com_acc, pos, acc)
    yaw, yaw_acc = yaw_tracks(tl, pos, acc) if tl.turns else (None, None)
    waist = waist_track(cfg, tl, pos, acc)
    waist_peaks = {} if waist is None else check_waist(cfg, tl.t, *waist)
    if wb is not None:
        zmp_model = wb.zmp
        mz_required = _yaw_about(wb, _support_point(tl, pos))
    else:
        zmp_model, mz_required = zmp_3m, mz_3m
    geo = r.geometry
    hw = geo.hip_width / 2

    err_pend = zmp_pend - pend_ref
    err_model = (zmp_model - zmp_ref)[ss]
    reach = geo.thigh_length + geo.shank_length
    if _COMPILED:
        d_hip = _max_hip_ankle(np.ascontiguousarray(pelvis, dtype=float), pos, hw)
    else:
        d_hip = max(
            float(np.max(np.linalg.norm(pelvis + np.array([0, s * hw, 0]) - pos[i], axis=1)))
            for i, s in ((0, 1.0), (1, -1.0))
        )
    summary: dict[str, Any] = {
        "case": None,
        "swing_x": gait.swing_x,
        "zmp_compensation": gait.zmp_compensation,
        "cycle_s": cycle,
        "t_single_support_s": tl.t_ss,
        "t_double_support_s": tl.t_ds,
        "speed_kmh": gait.step_length / cycle * 3.6,
        "duration_s": float(tl.t[-1]),
        "samples": int(n_all),
        "preview_err_max_m": [float(np.max(np.abs(err_pend[:, i]))) for i in (0, 1)],
        "preview_err_rms_m": [_rms(err_pend[:, i]) for i in (0, 1)],
        "zmp_model_err_max_m": [float(np.max(np.abs(err_model[:, i]))) for i in (0, 1)],
        "zmp_model_err_rms_m": [_rms(err_model[:, i]) for i in (0, 1)],
        "mz_required_max_nm": float(np.max(np.abs(mz_required[ss]))),
        "mz_pend_max_nm": float(np.max(np.abs(mz_pend_all[ss]))),
        "mz_ratio_max": float(np.max(np.abs(mz_required[ss]) / tf_all[ss])),
        "t_fcri_min_nm": float(np.min(tf_all[ss])),
        "mpend_iterations": iterations,
        "mpend_last_change_nm": change,
        "knee_min_rad": float(np.min(q[:, [3, 9]])),
        "leg_extension_max": d_hip / reach,
        "preview_gains_dare_residual": gains.dare_residual,
        "model": pl.model,
        "multibody_rounds": mb_rounds,
        "zmp_three_mass_err_max_m": np.max(np.abs((zmp_3m - zmp_ref)[ss]), axis=0).tolist(),
        "mz_three_mass_ratio_max": float(np.max(np.abs(mz_3m[ss]) / tf_all[ss])),
        "swings": swing_info,
        "sole_gap_min_m": gap,
        "turn_per_step_rad": gait.turn_per_step,
        "turn_rate_deg_s": float(np.degrees(gait.turn_per_step) / cycle),
        "yaw_strategy": pl.yaw_strategy,
        **waist_peaks,
    }
    return GaitPlan(
        t=tl.t,
        com=com,
        com_vel=com_vel,
        com_acc=com_acc,
        zmp_ref=zmp_ref,
        zmp_pend_ref=pend_ref,
        zmp_pend=zmp_pend,
        zmp_model=zmp_model,
        ankle_left=pos[0],
        ankle_right=pos[1],
        ankle_acc_left=acc[0],
        ankle_acc_right=acc[1],
        pelvis=pelvis,
        support=tl.support,
        mz_required=mz_required,
        mz_pend=mz_pend_all,
        t_fcri=tf_all,
        q=q,
        joint_names=_joint_names(cfg),
        case=None,
        config=cfg,
        timeline=tl,
        limits=lim,
        summary=summary,
        zmp_three_mass=zmp_3m,
        mz_three_mass=mz_3m,
        yaw=None if yaw is None else yaw.T.copy(),
        yaw_acc=None if yaw_acc is None else yaw_acc.T.copy(),
        waist=None if waist is None else waist[0],
        waist_acc=None if waist is None else waist[1],
    )


@numba.njit(cache=True)
def _zmp_three_mass(m_pend, m_leg, com, com_acc, pos, acc, g, out):  # pragma: no cover
    """Eq. 1's ZMP (N, 2), m, of the three masses (the pendulum m_pend at the CoM (N, 3), each
    leg m_leg at its ankle, ``pos``/``acc`` (2, N, 3)), into ``out``: x = Σ m_i [(z̈_i + g) x_i
    − z_i ẍ_i] / Σ m_i (z̈_i + g), likewise y; :func:`zmp_of_point_masses`'s arithmetic
    (compiled)."""
    for k in range(com.shape[0]):
        fz = m_pend * (com_acc[k, 2] + g)
        den = 0.0 + fz
        nx = (0.0 + fz * com[k, 0]) - (m_pend * com[k, 2]) * com_acc[k, 0]
        ny = (0.0 + fz * com[k, 1]) - (m_pend * com[k, 2]) * com_acc[k, 1]
        for leg in range(2):
            fz = m_leg * (acc[leg, k, 2] + g)
            nx = (nx + fz * pos[leg, k, 0]) - (m_leg * pos[leg, k, 2]) * acc[leg, k, 0]
            ny = (ny + fz * pos[leg, k, 1]) - (m_leg * pos[leg, k, 2]) * acc[leg, k, 1]
            den = den + fz
        out[k, 0] = nx / den
        out[k, 1] = ny / den
    return out


@numba.njit(cache=True)
def _max_hip_ankle(pelvis, pos, hw):  # pragma: no cover - compiled
    """max over both legs and every sample of |hip − ankle|, m, the hips at the pelvis
    (N, 3) ± ``hw`` in y (left +), the ankles ``pos`` (2, N, 3): numpy's norm in its order."""
    best = -np.inf
    for leg in range(2):
        side = (1.0 if leg == 0 else -1.0) * hw
        for k in range(pelvis.shape[0]):
            x = (pelvis[k, 0] + 0.0) - pos[leg, k, 0]
            y = (pelvis[k, 1] + side) - pos[leg, k, 1]
            z = (pelvis[k, 2] + 0.0) - pos[leg, k, 2]
            d = np.sqrt((x * x + y * y) + z * z)
            if d > best or np.isnan(d):
                best = d
    return best


def _yaw_of(tl: Timeline, stage: dict) -> np.ndarray | None:
    """(3, N) yaw tracks of a turning stage (left, right, trunk), rad; None when straight."""
    return yaw_tracks(tl, stage["pos"], stage["acc"])[0] if tl.turns else None
