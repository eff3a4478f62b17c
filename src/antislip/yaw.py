"""Yaw motions of a turning walk (beyond the paper): the swing's yaw moment, the yaw tracks, the
soles' clearance.

A turning swing (``gait.turn_per_step`` ≠ 0, :mod:`antislip.footsteps`) carries its ankle along
the straight chord from lift-off p_a to the foothold p_b, and turns the foot from ψ_a to ψ_b, both
by one path parameter s(t) ∈ [0, 1]:

    p(t) = p_a + s(t) d,  d = p_b − p_a,     ψ_swg(t) = ψ_a + s(t) Δψ,  Δψ = ψ_b − ψ_a.

The trunk's yaw is the mean of the feet's, ψ_trunk = (ψ_L + ψ_R)/2 at every sample, so it turns by
Δψ/2 in each swing and holds in double support. About the support ankle P the swing leg's point
mass (Eq. 8, with ÿ ≠ 0) and the two rotations give

    M_z^swg = m_swg [(p − P) × p̈]_z + I_leg ψ̈_swg + I_trunk ψ̈_trunk = K s̈,
    K = m_swg [(p_a − P) × d]_z + (I_leg + I_trunk / 2) Δψ

(d × d = 0, so K is one number per swing). On a straight swing K = −m_swg Δy D, Eq. 8 itself.
The friction bound of Eq. 24 then bounds s̈ exactly as it bounds ẍ_swg, with the lever m|Δy|
replaced by |K| / L per metre of the chord L = |d| (:func:`lever`): the same bang-coast-bang
(Eqs. 20-25) plans translation and rotation together, and the closed-form minimum swing time is
2 √(|K| / T_fcri) (Eq. 25 with D/A = |K| / T_fcri). In place (S = 0) the chord is the arc's, and
the swing's time comes from that K alone.

Yaw inertias (:func:`yaw_inertias`): the trunk's principal z moment (``robot.segments``), and the
swing leg's thigh, shank and foot z moments with the foot's mass-centre offset (parallel axes);
the thigh's and shank's offsets from the leg's axis are neglected.

Counter-rotation (``robot.waist_yaw``, ``planner.yaw_strategy: counter_rotation | both``):
the upper body turns about the waist's vertical axis by the same path parameter, from φ_a to
φ_b over each swing (held in double support), so it adds I_u Δφ to K, I_u the upper body's yaw
inertia about the waist axis (the Table 1 robot: ``robot.waist.upper_body_fraction`` of the
trunk's; a described robot: its own bodies', ``robot.waist.upper_body_inertia``). Each swing
turns it against the leg, Δφ = −sign(K₀) min(room, |K₀| / I_u, cap), K₀ the swing's own
factor: to the joint's far limit (less :data:`WAIST_MARGIN_RAD`), as far as cancels K₀
exactly, or as far as the joint's speed and torque allow (:func:`waist_cap`); the last swing
brings it back to 0. With a monotone s(t) φ stays between φ_a and φ_b, so within the joint's
range at every sample; its speed Δφ ṡ and torque I_u Δφ s̈ are checked against the joint's
limits (:func:`check_waist`). The range bounds what it can cancel: over a swing the
moment's double integral ∫∫ M_z dt² = K, and the upper body absorbs at most I_u |Δφ| of it.

Clearance (``gait.foot_clearance``): at every sample of a swing the swing sole's outline, turned
by its yaw, keeps that gap from the support sole's (:func:`sole_gap`, exact for convex outlines).
Pure numpy.
"""

from __future__ import annotations

import numpy as np

from .errors import InfeasibleGait
from .footsteps import Swing, Timeline

__all__ = [
    "WAIST_LIMIT_MARGIN",
    "WAIST_MARGIN_RAD",
    "check_waist",
    "lever",
    "moment_factor",
    "upper_body_inertia",
    "waist_cap",
    "waist_schedule",
    "waist_track",
    "sole_gap",
    "check_clearance",
    "yaw_inertias",
    "yaw_tracks",
]


def yaw_inertias(robot) -> tuple[float, float]:
    """(I_trunk, I_leg), kg m²: the trunk's z moment and the swing leg's (thigh + shank + foot
    about their own vertical axes, the foot's offset by parallel axes), from the resolved
    ``robot.segments`` (module docstring)."""
    s = robot.segments
    m_foot = robot.mass.shank_foot * s.foot_mass_fraction
    fx, fy = s.foot_com[0], s.foot_com[1]
    i_leg = s.thigh_inertia[2] + s.shank_inertia[2] + s.foot_inertia[2] + m_foot * (fx**2 + fy**2)
    return float(s.trunk_inertia[2]), float(i_leg)


#: The waist stops this short of its range's ends, rad.
WAIST_MARGIN_RAD = 0.02
#: The waist's planned peak speed and torque stay this share below its limits.
WAIST_LIMIT_MARGIN = 0.02


def moment_factor(
    sw: Swing, m_swg: float, i_trunk: float, i_leg: float, waist: float = 0.0
) -> float:
    """K of the module docstring, N·m·s²: the support ankle's yaw moment per unit s̈;
    ``waist`` is the upper body's I_u Δφ over the swing, N·m·s²."""
    ax, ay = sw.p_from[0] - sw.p_support[0], sw.p_from[1] - sw.p_support[1]
    dx, dy = sw.p_to[0] - sw.p_from[0], sw.p_to[1] - sw.p_from[1]
    turn = (i_leg + 0.5 * i_trunk) * (sw.yaw_to - sw.yaw_from)
    return float(m_swg * (ax * dy - ay * dx) + turn + waist)


def lever(
    sw: Swing, m_swg: float, i_trunk: float, i_leg: float, waist: float = 0.0
) -> tuple[float, float, float]:
    """(sign, k, L): the swing's bounds of Eq. 24 on ü (u = s L, m along the chord) are
    a_up = (T + sign M_z^pend) / k and a_dn = (T − sign M_z^pend) / k, with k = |K| / L and
    sign = −sign(K) (a straight swing: sign(Δy), m|Δy|, D)."""
    length = sw.chord
    if length <= 0.0:
        raise InfeasibleGait(
            "swing path: the swing foot does not move", 0.0, 1e-9, "m", "nothing to plan"
        )
    K = moment_factor(sw, m_swg, i_trunk, i_leg, waist)
    return (-1.0 if K > 0 else 1.0), abs(K) / length, length


def upper_body_inertia(robot) -> float:
    """I_u, kg m²: the upper body's yaw inertia about the waist axis (``robot.waist``): a
    described robot's, derived from its bodies; the Table 1 robot's share of the trunk's."""
    if robot.waist.upper_body_inertia is not None:
        return float(robot.waist.upper_body_inertia)
    return float(robot.waist.upper_body_fraction * robot.segments.trunk_inertia[2])


def waist_cap(cfg, tl: Timeline, sw: Swing, k0: float) -> float:
    """The largest |Δφ| of one swing that the waist's speed and torque allow, rad, each less
    :data:`WAIST_LIMIT_MARGIN`. The swing moves along s(t) over its forward motion's T
    (``gait.landing_time`` before and after excluded), and both swings reach their peak ṡ at
    most 2/T (a bang-coast-bang's coast speed lies in [1/T, 2/T]; the quartic's is 2/T), so
    |φ̇| = |Δφ| ṡ ≤ v_max when |Δφ| ≤ v_max T / 2. The torque I_u |Δφ| s̈: the quartic's peak
    s̈ is 6/T², so |Δφ| ≤ τ_max T² / (6 I_u); the friction swing's bang phases have
    s̈ = (T_fcri ± M_z^pend)/|K| ≤ 2 T_fcri,max / (|K₀| − I_u|Δφ|) (|M_z^pend| < T_fcri, or
    Eq. 24 has no bounds), so I_u |Δφ| ≤ τ_max |K₀| / (τ_max + 2 T_fcri,max)."""
    from .friction import t_fcri
    from .limits import sole_mean_radius
    from .swing import landing_samples, lift_samples, swing_z

    r, ga, w = cfg.robot, cfg.gait, cfg.robot.waist
    n_land = landing_samples(ga.landing_time, tl.dt)
    n_lift = lift_samples(ga.landing_time, tl.dt, tl.turns)
    T = (sw.n - n_land - n_lift) * tl.dt
    v_max = (1.0 - WAIST_LIMIT_MARGIN) * w.velocity_limit_rad_s
    tau_max = (1.0 - WAIST_LIMIT_MARGIN) * w.torque_limit_nm
    i_u = upper_body_inertia(r)
    if ga.swing_x == "quartic":
        torque = tau_max * T**2 / (6.0 * i_u)
    else:
        _, _, zdd = swing_z(ga.step_height, sw.n, tl.dt, n_land=n_land,
                            clearance_m=ga.landing_clearance, n_lift=n_lift)  # fmt: skip
        g = cfg.planner.gravity
        rbar = sole_mean_radius(r.sole)
        tf_max = float(np.max(t_fcri(cfg.ground.mu_design, r.m_pend, r.m_leg, r.m_leg, zdd,
                                     rbar, g)))  # fmt: skip
        torque = tau_max * abs(k0) / (tau_max + 2.0 * tf_max) / i_u
    return float(min(v_max * T / 2.0, torque))


def waist_schedule(cfg, tl: Timeline) -> list[tuple[float, float]] | None:
    """Per swing the waist angle (φ_a, φ_b) at lift-off and touch-down, rad (module
    docstring): |Δφ| the least of the range's room, |K₀| / I_u (all of the swing's factor)
    and :func:`waist_cap` (its speed and torque); ``None`` unless ``planner.yaw_strategy``
    turns the upper body."""
    r = cfg.robot
    if not r.waist_yaw or cfg.planner.yaw_strategy == "swing_shaping":
        return None
    i_trunk, i_leg = yaw_inertias(r)
    i_u = upper_body_inertia(r)
    lo, hi = r.waist.position_limit_rad
    lo, hi = min(lo + WAIST_MARGIN_RAD, 0.0), max(hi - WAIST_MARGIN_RAD, 0.0)
    phi, out = 0.0, []
    for i, sw in enumerate(tl.swings):
        k0 = moment_factor(sw, r.m_leg, i_trunk, i_leg)
        cap = waist_cap(cfg, tl, sw, k0)
        if i == len(tl.swings) - 1:
            end = 0.0  # back to the middle (the turn against the last swing's leg)
        else:
            room = (hi - phi) if k0 < 0 else (phi - lo)
            end = phi - np.sign(k0) * min(room, abs(k0) / i_u, cap)
        out.append((phi, float(end)))
        phi = float(end)
    return out


def waist_track(
    cfg, tl: Timeline, pos: np.ndarray, acc: np.ndarray
) -> tuple[np.ndarray, np.ndarray] | None:
    """(φ, φ̈), each (N,), rad and rad/s²: the waist along each swing's path parameter (as
    :func:`yaw_tracks`), held between swings; ``None`` without one (:func:`waist_schedule`)."""
    plan_ = waist_schedule(cfg, tl)
    if plan_ is None:
        return None
    n = tl.t.size
    phi = np.zeros(n)
    phi_dd = np.zeros(n)
    for sw, (a, b) in zip(tl.swings, plan_):
        sl = slice(sw.k0, sw.k0 + sw.n + 1)
        d = sw.p_to[:2] - sw.p_from[:2]
        l2 = float(d @ d)
        s = ((pos[sw.leg, sl, :2] - sw.p_from[:2]) @ d) / l2
        sdd = (acc[sw.leg, sl, :2] @ d) / l2
        phi[sw.k0 :] = b
        phi[sl] = a + s * (b - a)
        phi_dd[sl] = sdd * (b - a)
    return phi, phi_dd


def check_waist(cfg, t: np.ndarray, phi: np.ndarray, phi_dd: np.ndarray) -> dict[str, float]:
    """The waist's peak angle, speed (central differences) and torque I_u φ̈ against
    ``robot.waist``: :class:`InfeasibleGait` naming the limit, else the peaks."""
    w = cfg.robot.waist
    dt = float(t[1] - t[0])
    rate = np.gradient(phi, dt)
    torque = upper_body_inertia(cfg.robot) * phi_dd
    lo, hi = w.position_limit_rad
    peaks = {
        "waist_max_abs_rad": float(np.max(np.abs(phi))),
        "waist_max_abs_rate_rad_s": float(np.max(np.abs(rate))),
        "waist_max_abs_torque_nm": float(np.max(np.abs(torque))),
    }
    for name, value, limit, k in (
        ("robot.waist.velocity_limit_rad_s", rate, w.velocity_limit_rad_s, "rad/s"),
        ("robot.waist.torque_limit_nm", torque, w.torque_limit_nm, "N*m"),
    ):
        j = int(np.argmax(np.abs(value)))
        if abs(value[j]) > limit:
            raise InfeasibleGait(
                f"waist yaw {name}", float(abs(value[j])), limit, k, f"at t = {t[j]:.3f} s"
            )
    j = int(np.argmax(np.maximum(phi - hi, lo - phi)))
    if phi[j] > hi + 1e-12 or phi[j] < lo - 1e-12:
        raise InfeasibleGait(
            "waist yaw robot.waist.position_limit_rad", float(phi[j]), hi if phi[j] > hi else lo,
            "rad", f"at t = {t[j]:.3f} s",
        )  # fmt: skip
    return peaks


def yaw_tracks(tl: Timeline, pos: np.ndarray, acc: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(yaw, yaw_acc), each (3, N): the left foot's, the right foot's and the trunk's yaw, rad,
    and its acceleration, rad/s², from the planned ankle tracks ``pos``/``acc`` (2, N, 3) of a
    turning timeline: over each swing s = (p − p_a)·d / L², s̈ = p̈·d / L² (module docstring)."""
    n = tl.t.size
    yaw = np.zeros((3, n))
    yaw_acc = np.zeros((3, n))
    yaw[:2] = tl.yaw_static if tl.yaw_static is not None else 0.0
    for sw in tl.swings:
        sl = slice(sw.k0, sw.k0 + sw.n + 1)
        d = sw.p_to[:2] - sw.p_from[:2]
        l2 = float(d @ d)
        s = ((pos[sw.leg, sl, :2] - sw.p_from[:2]) @ d) / l2
        sdd = (acc[sw.leg, sl, :2] @ d) / l2
        dpsi = sw.yaw_to - sw.yaw_from
        yaw[sw.leg, sl] = sw.yaw_from + s * dpsi
        yaw_acc[sw.leg, sl] = sdd * dpsi
    yaw[2] = 0.5 * (yaw[0] + yaw[1])
    yaw_acc[2] = 0.5 * (yaw_acc[0] + yaw_acc[1])
    return yaw, yaw_acc


def _outline(poly: np.ndarray, p: np.ndarray, yaw: np.ndarray) -> np.ndarray:
    """(N, k, 2) world vertices of the sole ``poly`` (k, 2) at ankles p (N, 2), yaws (N,)."""
    c, s = np.cos(yaw)[:, None], np.sin(yaw)[:, None]
    x, y = poly[:, 0][None, :], poly[:, 1][None, :]
    return np.stack([p[:, :1] + c * x - s * y, p[:, 1:2] + s * x + c * y], axis=-1)


def _separation(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Per sample, the largest gap along A's outward edge normals: min_j n·(b_j − a_i)."""
    e = np.roll(a, -1, axis=1) - a  # (N, k, 2) edges, counter-clockwise
    nrm = np.stack([e[..., 1], -e[..., 0]], axis=-1)
    nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
    rel = b[:, None, :, :] - a[:, :, None, :]  # (N, k, m, 2)
    return np.max(np.min(np.einsum("nkc,nkmc->nkm", nrm, rel), axis=2), axis=1)


def _point_segment(p: np.ndarray, a: np.ndarray) -> np.ndarray:
    """Per sample, the least distance of the points p (N, m, 2) to the edges of a (N, k, 2)."""
    e = np.roll(a, -1, axis=1) - a
    rel = p[:, None, :, :] - a[:, :, None, :]  # (N, k, m, 2)
    t = np.einsum("nkmc,nkc->nkm", rel, e) / np.einsum("nkc,nkc->nk", e, e)[..., None]
    t = np.clip(t, 0.0, 1.0)
    close = rel - t[..., None] * e[:, :, None, :]
    return np.min(np.linalg.norm(close, axis=-1), axis=(1, 2))


def sole_gap(
    poly: np.ndarray,
    p_a: np.ndarray,
    yaw_a: np.ndarray,
    mirror_a: bool,
    p_b: np.ndarray,
    yaw_b: np.ndarray,
    mirror_b: bool,
) -> np.ndarray:
    """(N,) gap between two soles in the floor plane, m: the distance of their outlines when
    apart, minus the separating-axis overlap when they overlap. ``poly`` (k, 2) is the left
    sole in its ankle frame, counter-clockwise; ``mirror`` gives the right sole (y → −y)."""
    poly = np.asarray(poly, dtype=float)
    mir = poly[::-1] * np.array([1.0, -1.0])  # still counter-clockwise
    a = _outline(mir if mirror_a else poly, np.atleast_2d(p_a), np.atleast_1d(yaw_a))
    b = _outline(mir if mirror_b else poly, np.atleast_2d(p_b), np.atleast_1d(yaw_b))
    sep = np.maximum(_separation(a, b), _separation(b, a))
    dist = np.minimum(_point_segment(a, b), _point_segment(b, a))
    return np.where(sep > 0.0, dist, sep)


def check_clearance(
    tl: Timeline, pos: np.ndarray, yaw: np.ndarray | None, poly: np.ndarray, clearance: float
) -> float:
    """The least sole gap over every swing (each of its samples, the footholds included), m;
    :class:`InfeasibleGait` naming ``gait.foot_clearance`` below ``clearance``. A straight walk
    (``yaw`` None) has the closed form |Δy| + 2 min_y of the sole (the feet side by side)."""
    worst, where = np.inf, None
    y_min = float(np.min(np.asarray(poly)[:, 1]))
    for i, sw in enumerate(tl.swings):
        if yaw is None:
            gap = np.array([abs(sw.dy) + 2.0 * y_min])
            k = sw.k0 + sw.n // 2
        else:
            sl = slice(sw.k0, sw.k0 + sw.n + 1)
            m = sw.n + 1
            gap = sole_gap(
                poly,
                pos[sw.leg, sl, :2],
                yaw[sw.leg, sl],
                sw.leg == 1,
                np.tile(sw.p_support[:2], (m, 1)),
                np.full(m, sw.yaw_support),
                sw.leg == 0,
            )
            k = sw.k0 + int(np.argmin(gap))
        g = float(np.min(gap))
        if g < worst:
            worst, where = g, (i, k)
    if where is not None and worst < clearance:
        i, k = where
        raise InfeasibleGait(
            "foot clearance gait.foot_clearance: the soles' gap",
            worst,
            clearance,
            "m",
            f"swing {i + 1} at t = {tl.t[k]:.3f} s (a wider gait.step_width or a smaller "
            "gait.turn_per_step clears it)",
        )
    return worst
