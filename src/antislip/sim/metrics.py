"""Metrics of a simulated walk, from the simulator's ground truth (pure numpy, no MuJoCo).

The plant records, per simulation step, the trunk and foot poses, the floor force on each
sole's pads and the ankle F/T readings (:class:`Recording`); this module turns that into the
numbers of ``metrics.json``, the case tables and the sweep rows. The case and sweep modules
import :data:`METRIC_KEYS` from here without loading MuJoCo.

**Slip, told apart from tipping.** A foot is *loaded* while its pads carry more than
``LOAD_FRACTION`` (5 %) of the robot's weight. Over each loaded interval the sole's yaw (about
world z, from its orientation) changes by |ψ(unloading) − ψ(loading)|: that is slip, since a
sole that carries load and only rocks on an edge keeps its yaw.

- ``total_foot_yaw_slip_deg``: the sum of those changes over every loaded interval of both
  feet. A bounce splits an interval, but the two parts still add up the whole slip; contact
  jitter inside an interval (yaw moving back and forth) does not add up.
- ``max_stance_foot_yaw_slip_deg``: the largest change over one loaded interval.
- ``max_foot_yaw_slip_deg``: the largest |ψ − ψ(loading)| at any sample (it restarts at every
  touch-down, so it does not grow over a long walk).
- ``min_cop_edge_margin_m``: over the samples with exactly one foot loaded (measured single
  support), the distance of that foot's CoP to the nearest edge of the sole area the pads cover
  (> 0 inside). The CoP is that of the sole's contact forces, what a pressure-sensing sole
  measures; the ankle F/T sensor's CoP adds the foot's own inertia and is not used here. A
  foot that tips, rocking on an edge, reads ≈ 0.
- ``strides_completed``: swings whose foot lifted off (unloaded during the swing) and touched
  down again (loaded after that, by the next planned lift-off), of the first ``gait.steps`` (the
  closing step is not a stride).
- ``completed``: the whole plan was played, without a fall and without an instability;
  ``unstable``: MuJoCo warned or the state went non-finite. A run that ends early is never a
  completed walk.
- ``torque_saturation_frac``: per joint, the fraction of steps its actuator was at its torque
  limit (above ``SATURATED`` of it); ``velocity_saturation_frac``: ... above its speed limit.
  ``*_max_frac``: the largest.
- With the waist yaw joint (``robot.waist_yaw``): the waist servo in those per-joint dicts
  (and in ``max_abs_torque_nm``) as ``waist_yaw``, its largest |φ| ``waist_max_abs_angle_rad``
  and its tracking error max |φ − φ_ref| ``waist_max_tracking_error_rad`` (φ_ref the plan's
  ``waist`` at the played sample, 0 without it). ``yaw_metrics_body`` says whose yaw the IMU
  metrics are: ``trunk``, or ``pelvis`` with the waist (the IMU stays on the pelvis; the upper
  body turns on it).

The older metrics keep their meaning: IMU yaw (``max_abs_yaw_deg``, ``final_yaw_deg``); the
F/T-sensor ZMP against the plan's reference over planned single support, leaving out
``TOUCHDOWN_SKIP_S`` after each planned or measured touch-down (``*_zmp_error_*``,
``min_zmp_margin_m`` to the planned support foot's sole); the fraction of planned single support
in which the sole's |M_z| exceeds μ_s N r̄.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..footsteps import DOUBLE, LEFT, RIGHT
from ..planner import GaitPlan

__all__ = [
    "METRIC_KEYS",
    "LOAD_FRACTION",
    "FT_MIN_FZ",
    "TOUCHDOWN_SKIP_S",
    "SATURATED",
    "Recording",
    "loaded_intervals",
    "yaw_slip",
    "rect_margin",
    "polygon_margin",
    "compute_metrics",
    "yaw_of",
]

LOAD_FRACTION = 0.05  # [-] of the robot's weight: a foot above it is loaded
FT_MIN_FZ = 20.0  # [N] a foot enters the F/T ZMP only with at least this normal force
TOUCHDOWN_SKIP_S = 0.040  # [s] ZMP-error metrics leave out this long after each touch-down
SATURATED = 0.99  # [-] of its torque limit: an actuator above this counts as saturated
WAIST_KEY = "waist_yaw"  # the waist yaw joint's key in the per-joint saturation metrics

#: The headline metrics of a run (the case tables, sweep rows).
METRIC_KEYS = (
    "completed",
    "fell",
    "unstable",
    "instability",
    "strides_completed",
    "strides_planned",
    "max_abs_yaw_deg",
    "final_yaw_deg",
    "total_foot_yaw_slip_deg",
    "max_stance_foot_yaw_slip_deg",
    "max_foot_yaw_slip_deg",
    "min_cop_edge_margin_m",
    "max_zmp_error_m",
    "rms_zmp_error_m",
    "min_zmp_margin_m",
    "frac_single_support_mz_over_permissible",
    "torque_saturation_max_frac",
    "distance_m",
    "realtime_factor",
)


@dataclass(frozen=True)
class Recording:
    """Ground truth of a run, per simulation step (n steps), world frame, SI units.

    Attributes:
        dt: step, s.
        plan_index: (n,) the plan sample each step played (it waits while a lift-off waits).
        trunk_quat_wxyz: (n, 4) trunk (IMU) orientation. base_pos: (n, 3) pelvis, m.
        ankle_pos: (n, 2, 3) ankle centres (left, right), m. foot_mat: (n, 2, 3, 3).
        pad_force: (n, 2, 3) floor force on each foot's pads, N. pad_mz: (n, 2) its yaw
            moment about the ankle's vertical axis, N*m. pad_cop: (n, 2, 2) its CoP, m (NaN
            unloaded).
        ft_cop: (n, 2, 2) each foot's CoP from its ankle F/T sensor, m (NaN below
            ``FT_MIN_FZ``). ft_fz: (n, 2) the floor normal force by the F/T sensor, N.
        q: (n, 12) joint angles, rad. qd: (n, 12) joint speeds, rad/s.
        actuator_force: (n, 12) servo torques, N*m (joint order).
        weight_n: the simulated robot's weight, N.
        mu: (n,) the floor's static friction at each step.
        waist_q, waist_qd, waist_force: (n,) the waist yaw joint's angle (rad), speed (rad/s)
            and servo torque (N*m) with ``robot.waist_yaw``; None without a waist.
    """

    dt: float
    plan_index: np.ndarray
    trunk_quat_wxyz: np.ndarray
    base_pos: np.ndarray
    ankle_pos: np.ndarray
    foot_mat: np.ndarray
    pad_force: np.ndarray
    pad_mz: np.ndarray
    pad_cop: np.ndarray
    ft_cop: np.ndarray
    ft_fz: np.ndarray
    q: np.ndarray
    qd: np.ndarray
    actuator_force: np.ndarray
    weight_n: float
    mu: np.ndarray
    waist_q: np.ndarray | None = None
    waist_qd: np.ndarray | None = None
    waist_force: np.ndarray | None = None

    @property
    def n(self) -> int:
        """Steps recorded."""
        return int(self.plan_index.size)


def _nanmax(x: np.ndarray) -> float | None:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.max(x)) if x.size else None


def _rms(x: np.ndarray) -> float | None:
    x = np.asarray(x, dtype=float)
    x = x[np.isfinite(x)]
    return float(np.sqrt(np.mean(x * x))) if x.size else None


def yaw_of(R: np.ndarray) -> np.ndarray:
    """Unwrapped yaw about world z (rad) of rotation matrices (n, ..., 3, 3), along axis 0."""
    return np.unwrap(np.arctan2(R[..., 1, 0], R[..., 0, 0]), axis=0)


def loaded_intervals(loaded: np.ndarray) -> np.ndarray:
    """(m, 2) first and last sample of each run of True in the (n,) bool array."""
    x = np.r_[False, np.asarray(loaded, dtype=bool), False]
    d = np.diff(x.astype(np.int8))
    return np.column_stack([np.flatnonzero(d == 1), np.flatnonzero(d == -1) - 1])


def yaw_slip(yaw_rad: np.ndarray, loaded: np.ndarray) -> tuple[float, float, np.ndarray]:
    """Slip of one foot (module docstring).

    Args:
        yaw_rad: (n,) the sole's unwrapped yaw, rad.
        loaded: (n,) bool.

    Returns:
        (total, largest interval, since-loading (n,)), degrees; since-loading is NaN unloaded.
    """
    iv = loaded_intervals(loaded)
    since = np.full(yaw_rad.shape, np.nan)
    if not iv.size:
        return 0.0, 0.0, since
    change = np.abs(yaw_rad[iv[:, 1]] - yaw_rad[iv[:, 0]])
    on = np.asarray(loaded, dtype=bool)
    run = np.cumsum(on & ~np.r_[False, on[:-1]]) - 1  # interval of each sample
    ref = yaw_rad[iv[np.maximum(run, 0), 0]]
    since[on] = (yaw_rad - ref)[on]
    return float(np.degrees(change.sum())), float(np.degrees(change.max())), np.degrees(since)


def rect_margin(local_xy: np.ndarray, hx: float, hy: float) -> np.ndarray:
    """Signed distance (m) of points to the edge of [−hx, hx] x [−hy, hy]: > 0 inside."""
    dx = np.abs(local_xy[:, 0]) - hx
    dy = np.abs(local_xy[:, 1]) - hy
    inside = (dx <= 0) & (dy <= 0)
    out_d = np.hypot(np.maximum(dx, 0.0), np.maximum(dy, 0.0))
    return np.where(inside, -np.maximum(dx, dy), -out_d)


def polygon_margin(local_xy: np.ndarray, polygon: np.ndarray) -> np.ndarray:
    """Signed distance (m) of points to the edge of a convex counter-clockwise polygon: > 0
    inside (the distance to the nearest edge line), < 0 outside (minus the distance to the
    polygon). For the rectangle [−hx, hx] x [−hy, hy] it equals :func:`rect_margin`."""
    p = np.asarray(local_xy, dtype=float)[:, None, :]  # (n, 1, 2)
    a = np.asarray(polygon, dtype=float)[None]  # (1, k, 2)
    e = np.roll(a, -1, axis=1) - a
    le = np.linalg.norm(e, axis=2)
    d = p - a
    line = (e[..., 0] * d[..., 1] - e[..., 1] * d[..., 0]) / le  # (n, k), > 0 inside
    inside = np.all(line >= 0.0, axis=1)
    t = np.clip(np.einsum("nkj,nkj->nk", d, np.broadcast_to(e, d.shape)) / le**2, 0.0, 1.0)
    seg = np.linalg.norm(d - t[..., None] * e, axis=2).min(axis=1)
    return np.where(inside, line.min(axis=1), -seg)


def mirrored(polygon: np.ndarray) -> np.ndarray:
    """The right foot's polygon from the left foot's (y → −y, still counter-clockwise)."""
    return (np.asarray(polygon, dtype=float) * [1.0, -1.0])[::-1]


def _margin_in_foot(
    cop: np.ndarray, ankle: np.ndarray, R: np.ndarray, polygon: np.ndarray
) -> np.ndarray:
    rel = np.column_stack([cop - ankle[:, :2], np.zeros(len(cop))])
    local = np.einsum("nji,nj->ni", R, rel)  # Rᵀ rel
    return polygon_margin(local[:, :2], polygon)


def combine_cop(cop: np.ndarray, fz: np.ndarray, min_fz: float = FT_MIN_FZ) -> np.ndarray:
    """Whole-robot CoP (n, 2) of per-foot CoPs (n, 2, 2) weighted by their normal forces."""
    w = np.where(np.isfinite(cop[:, :, 0]) & (fz >= min_fz), fz, 0.0)
    tot = w.sum(axis=1)
    num = np.einsum("nf,nfc->nc", w, np.nan_to_num(cop))
    out = np.full((cop.shape[0], 2), np.nan)
    ok = tot > 0
    out[ok] = num[ok] / tot[ok, None]
    return out


def compute_metrics(
    rec: Recording,
    plan: GaitPlan,
    *,
    sole_polygon: np.ndarray,
    rbar_m: float,
    joint_names: tuple[str, ...],
    torque_limit_nm: np.ndarray,
    velocity_limit_rad_s: np.ndarray,
    fell: bool,
    unstable: bool,
    waist_torque_limit_nm: float | None = None,
    waist_velocity_limit_rad_s: float | None = None,
) -> tuple[dict[str, Any], dict[str, np.ndarray]]:
    """The metrics of the module docstring, and the derived time series.

    Args:
        rec: the ground truth.
        plan: the plan that was played.
        sole_polygon: (k, 2) the support polygon the pads cover, the left foot's ankle frame
            (counter-clockwise), m; the right foot's is its mirror image.
        rbar_m: the sole's mean radius (Eq. 12), m.
        joint_names: the 12 joints in ``rec.q`` order.
        torque_limit_nm, velocity_limit_rad_s: (12,) actuator limits.
        fell, unstable: how the run ended.
        waist_torque_limit_nm, waist_velocity_limit_rad_s: the waist yaw servo's limits
            (``robot.waist``), needed when ``rec`` has the waist.

    Returns:
        (metrics, series): ``series`` holds ``zmp_measured`` (n, 2), ``zmp_pads`` (n, 2),
        ``sole_mz`` (n,), ``mz_permissible`` (n,), ``yaw_deg`` (n,), ``trunk_tilt_deg``
        (n, 2), ``foot_yaw_deg`` (n, 2), ``foot_yaw_slip_deg`` (n, 2), ``loaded`` (n, 2),
        ``zmp_ref`` (n, 2), ``support`` (n,), ``mz_required`` (n,).
    """
    n, dt = rec.n, rec.dt
    j = rec.plan_index
    polys = (np.asarray(sole_polygon, dtype=float), mirrored(sole_polygon))
    support = np.asarray(plan.support)[j]
    zmp_ref = np.asarray(plan.zmp_ref)[j]

    # IMU yaw and tilt (wxyz)
    w, x, y, z = rec.trunk_quat_wxyz.T
    yaw = np.unwrap(np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)))
    yaw_deg = np.degrees(yaw)
    roll = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    tilt_deg = np.degrees(np.column_stack([roll, pitch]))

    # loading, slip
    nf = rec.pad_force[:, :, 2]
    loaded = nf > LOAD_FRACTION * rec.weight_n
    foot_yaw = yaw_of(rec.foot_mat) if n else np.zeros((0, 2))
    total = largest = 0.0
    since = np.full((n, 2), np.nan)
    for i in (0, 1):
        t_i, m_i, since[:, i] = yaw_slip(foot_yaw[:, i], loaded[:, i])
        total += t_i
        largest = max(largest, m_i)

    # measured single support: exactly one foot loaded; its contact CoP to the sole's edge
    one = loaded.sum(axis=1) == 1
    cop_margin = np.full(n, np.nan)
    for i in (0, 1):
        m = one & loaded[:, i] & np.isfinite(rec.pad_cop[:, i, 0])
        if np.any(m):
            cop_margin[m] = _margin_in_foot(
                rec.pad_cop[m, i], rec.ankle_pos[m, i], rec.foot_mat[m, i], polys[i]
            )

    # strides: each of the first gait.steps swings lifted its foot off (unloaded during the
    # swing) and put it down again (loaded after that, by the next lift-off)
    swings = plan.timeline.swings
    strides = 0
    for s, sw in enumerate(swings[: plan.config.gait.steps]):
        k_next = swings[s + 1].k0 if s + 1 < len(swings) else plan.t.size - 1
        up = np.flatnonzero((j >= sw.k0) & (j < sw.k0 + sw.n) & ~loaded[:, sw.leg])
        if up.size and np.any(loaded[up[0] :, sw.leg] & (j[up[0] :] <= k_next)):
            strides += 1

    # ZMP (F/T) against the reference over planned single support
    zmp_measured = combine_cop(rec.ft_cop, rec.ft_fz)
    pad_tot = nf.sum(axis=1)
    zmp_pads = combine_cop(rec.pad_cop, nf, 1e-9)
    ss = support != DOUBLE
    mask = ss.copy()
    skip = int(round(TOUCHDOWN_SKIP_S / dt))
    k_planned = np.searchsorted(j, [sw.k0 + sw.n for sw in swings])
    starts = [int(k) for k in k_planned if k < n]
    for i in (0, 1):
        starts += list(loaded_intervals(loaded[:, i])[1:, 0])
    for k in starts:
        mask[k : min(k + skip, n)] = False
    err = zmp_measured - zmp_ref
    err_n = np.hypot(err[:, 0], err[:, 1])
    em = mask & np.isfinite(err_n)
    margin = np.full(n, np.nan)
    for i, code in ((0, LEFT), (1, RIGHT)):
        m = em & (support == code)
        if np.any(m):
            margin[m] = _margin_in_foot(
                zmp_measured[m], rec.ankle_pos[m, i], rec.foot_mat[m, i], polys[i]
            )

    # sole yaw moment on the planned support foot and its permissible band μ_s N r̄
    mz_feet = rec.pad_mz
    is_l, is_r = support == LEFT, support == RIGHT
    sole_mz = np.where(is_l, mz_feet[:, 0], np.where(is_r, mz_feet[:, 1], mz_feet.sum(1)))
    n_sup = np.where(is_l, nf[:, 0], np.where(is_r, nf[:, 1], pad_tot))
    mz_perm = rec.mu * np.maximum(n_sup, 0.0) * rbar_m
    ss_ok = ss & np.isfinite(sole_mz)
    over = np.abs(sole_mz[ss_ok]) > mz_perm[ss_ok]
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.abs(sole_mz[ss_ok]) / mz_perm[ss_ok]

    # actuator saturation
    # at the limit (the driver saturates the PD torque of the state at the start of each step;
    # the implicit damping over the step may end a hair away from it)
    tau_sat = np.abs(rec.actuator_force) >= np.asarray(torque_limit_nm) * SATURATED
    vel_sat = np.abs(rec.qd) > np.asarray(velocity_limit_rad_s)
    tsf = tau_sat.mean(axis=0) if n else np.zeros(len(joint_names))
    vsf = vel_sat.mean(axis=0) if n else np.zeros(len(joint_names))
    sat_names = tuple(joint_names)
    max_tau = np.max(np.abs(rec.actuator_force), 0) if n else np.zeros(0)
    max_qd = np.max(np.abs(rec.qd), 0) if n else np.zeros(0)
    waist = rec.waist_q is not None
    if waist:  # the waist servo alongside the legs
        if waist_torque_limit_nm is None or waist_velocity_limit_rad_s is None:
            raise ValueError("a recording with the waist needs the waist's limits")
        wt = np.abs(rec.waist_force) >= waist_torque_limit_nm * SATURATED
        wv = np.abs(rec.waist_qd) > waist_velocity_limit_rad_s
        tsf = np.r_[tsf, wt.mean() if n else 0.0]
        vsf = np.r_[vsf, wv.mean() if n else 0.0]
        sat_names += (WAIST_KEY,)
        if n:
            max_tau = np.r_[max_tau, np.max(np.abs(rec.waist_force))]
            max_qd = np.r_[max_qd, np.max(np.abs(rec.waist_qd))]

    completed = bool(n and j[-1] == plan.t.size - 1 and not fell and not unstable)
    metrics: dict[str, Any] = {
        "completed": completed,
        "fell": bool(fell),
        "unstable": bool(unstable),
        "strides_completed": int(strides),
        "strides_planned": int(plan.config.gait.steps),
        "max_abs_yaw_deg": _nanmax(np.abs(yaw_deg)),
        "signed_max_yaw_deg": float(yaw_deg[np.argmax(np.abs(yaw_deg))]) if n else None,
        "final_yaw_deg": float(yaw_deg[-1]) if n else None,
        "total_foot_yaw_slip_deg": total,
        "max_stance_foot_yaw_slip_deg": largest,
        "max_foot_yaw_slip_deg": _nanmax(np.abs(since)) or 0.0,
        "min_cop_edge_margin_m": float(np.nanmin(cop_margin))
        if np.any(np.isfinite(cop_margin))
        else None,
        "max_zmp_error_m": _nanmax(err_n[em]),
        "rms_zmp_error_m": _rms(err_n[em]),
        "max_zmp_error_xy_m": [_nanmax(np.abs(err[em, c])) for c in (0, 1)],
        "rms_zmp_error_xy_m": [_rms(err[em, c]) for c in (0, 1)],
        "min_zmp_margin_m": float(np.nanmin(margin)) if np.any(np.isfinite(margin)) else None,
        "frac_single_support_mz_over_permissible": float(np.mean(over)) if over.size else None,
        "max_mz_ratio": _nanmax(ratio) if ratio.size else None,
        "max_abs_sole_mz_ss_nm": _nanmax(np.abs(sole_mz[ss_ok])) if np.any(ss_ok) else None,
        "torque_saturation_frac": {nm: float(f) for nm, f in zip(sat_names, tsf)},
        "torque_saturation_max_frac": float(np.max(tsf)) if tsf.size else 0.0,
        "velocity_saturation_frac": {nm: float(f) for nm, f in zip(sat_names, vsf)},
        "velocity_saturation_max_frac": float(np.max(vsf)) if vsf.size else 0.0,
        "max_abs_torque_nm": {nm: float(v) for nm, v in zip(sat_names, max_tau)} if n else {},
        "max_abs_velocity_rad_s": {nm: float(v) for nm, v in zip(sat_names, max_qd)} if n else {},
        "yaw_metrics_body": "pelvis" if waist else "trunk",
        "distance_m": float(rec.base_pos[-1, 0] - rec.base_pos[0, 0]) if n else 0.0,
        "plan_wait_s": float(max(n - (j[-1] + 1), 0) * dt) if n else 0.0,
    }
    if waist:
        phi_ref = np.zeros(n) if plan.waist is None else np.asarray(plan.waist, dtype=float)[j]
        metrics["waist_max_abs_angle_rad"] = float(np.max(np.abs(rec.waist_q))) if n else None
        metrics["waist_max_tracking_error_rad"] = (
            float(np.max(np.abs(rec.waist_q - phi_ref))) if n else None
        )
    series = {
        "zmp_measured": zmp_measured,
        "zmp_pads": zmp_pads,
        "zmp_ref": zmp_ref,
        "support": support,
        "mz_required": np.asarray(plan.mz_required)[j],
        "sole_mz": sole_mz,
        "sole_mz_feet": mz_feet,
        "mz_permissible": mz_perm,
        "yaw_deg": yaw_deg,
        "trunk_tilt_deg": tilt_deg,
        "foot_yaw_deg": np.degrees(foot_yaw),
        "foot_yaw_slip_deg": since,
        "loaded": loaded,
        "cop_edge_margin_m": cop_margin,
    }
    return metrics, series
