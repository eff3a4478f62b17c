"""Swing-foot planning (Sec. 3.3 of Zhao & Gao 2019, corrected per NOTES.md).

Forward (x) motion, friction-constrained (Eqs. 20-25): with M_z^swg = −m_swg ẍ_swg Δy (Eq. 8,
ÿ_swg = 0, Δy = y_swg − y_sup) the yaw constraint |M_z^pend + M_z^swg| ≤ T_fcri (Eq. 9) bounds
the swing acceleration, for s = sign(Δy),

    −a_dn(t) ≤ ẍ_swg(t) ≤ a_up(t),
    a_up = (T_fcri + s M_z^pend) / (m_swg |Δy|),  a_dn = (T_fcri − s M_z^pend) / (m_swg |Δy|)

(Eq. 24 with the deceleration branch negative). The fastest profile is bang-coast-bang:
accelerate at a_up until T_ac, coast, brake at a_dn over the last T_de, with zero velocity at
both ends and travel D (Eqs. 20-23; D = 2S for a full stride). With constant bounds A it is
T_ac = T_de = v/A, v = [A T_swg − sqrt(A² T_swg² − 4 A D)]/2, feasible iff T_swg ≥ 2 sqrt(D/A).

Here the bounds vary per sample (T_fcri(t) through z̈_swg, M_z^pend(t)); accelerations are held
over each sample (zero-order hold) and the switching instants may fall inside a sample, so the
foot lands exactly at D with exactly zero velocity.

Baseline (Cases 3-4): two mirrored quartics with zero velocity and acceleration at both ends,
peak |ẍ| = 6 D / T_swg² (vs 4 D / T_swg² for the friction-limited profile).

Vertical (z) motion: lift over the first half of the swing by the quartic h(4τ³ − 3τ⁴),
τ = t / (T_swg/2), mirrored for the descent: zero velocity and acceleration at lift-off and
touch-down, peak h at mid-swing.

Landing (beyond the paper): with a landing phase the forward motion above takes only the first
T_x = T_swg − T_land of the swing, and the mirrored descent ends at the clearance c instead of 0
(h − (h − c)(4τ³ − 3τ⁴) over the second half of T_x: zero vertical velocity and acceleration
there). Over T_land the foot then moves straight down by the quintic of :func:`landing_z`, from
c to 0, at rest with zero acceleration at both ends. The paper's
profile brakes the foot forward until the touch-down itself, 1 mm above the floor 46 ms before
it at 0.8 m/s: any millimetre of height error then turns into a toe strike at speed. With the
landing phase a height error only moves the (vertical, slow) touch-down in time.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
from scipy.optimize import brentq

from .errors import InfeasibleGait

__all__ = [
    "SwingX",
    "bang_coast_bang",
    "bang_coast_bang_batch",
    "bang_coast_bang_rows",
    "max_bang_bang_distance",
    "min_swing_time",
    "min_swing_time_constant",
    "quartic_x",
    "lift_z",
    "landing_z",
    "swing_z",
    "landing_samples",
    "lift_samples",
    "acceleration_bounds",
    "least_acceleration_x",
]


@dataclass(frozen=True)
class SwingX:
    """Forward swing motion sampled on a grid of n intervals of dt.

    Attributes:
        x: (n+1,) position at the sample instants, from 0 to D, m.
        v: (n+1,) velocity, m/s.
        a: (n+1,) acceleration held from each instant to the next, m/s² (last entry 0).
        t_ac: acceleration time, s (friction profile; NaN for the quartic).
        t_de: deceleration time, s.
    """

    x: np.ndarray
    v: np.ndarray
    a: np.ndarray
    t_ac: float = float("nan")
    t_de: float = float("nan")


_UNIT = np.linspace(0.0, 1.0, 65)  # the root finder's grid on [lo, hi] (exact k/64)


@numba.njit(cache=True)
def _at(s, n):  # pragma: no cover - compiled
    """Index of the sample left of s (in samples, clipped to [0, n]) and its offset in it."""
    s = min(max(s, 0.0), float(n))
    i = min(int(s), n - 1)
    return i, s - i


@numba.njit(cache=True)
def _tau_of_v(v, scale, flat, rf, n, dt):  # pragma: no cover - compiled
    """Braking time that cancels the velocity v: the row's normalised v_dn table inverted."""
    q = min(v / scale, 1.0) + rf
    j = min(max(np.searchsorted(flat, q), 1), n)
    lo, hi = flat[j - 1], flat[j]
    f = (q - lo) / (hi - lo) if hi > lo else 0.0
    return ((j - 1) + f) * dt


@numba.njit(cache=True)
def _distance(t1, v_up, x_up, x_dn, scale, flat, rf, n, dt):  # pragma: no cover - compiled
    """Travel, rest to rest, accelerating until t1, coasting, braking over the last τ(t1)."""
    k, f = _at(t1 / dt, n)
    g = 1 - f
    tau = _tau_of_v(v_up[k] * g + v_up[k + 1] * f, scale, flat, rf, n, dt)
    xu = x_up[k] * g + x_up[k + 1] * f
    k, f = _at(tau / dt, n)
    return xu - (x_dn[k] * (1 - f) + x_dn[k + 1] * f)


@numba.njit(cache=True, inline="always")
def _grid_y(stage, x, v_up, x_up, x_dn, scale, flat, rf, n, dt, T):  # pragma: no cover
    """The root finder's function at t1 = x: t1 + τ(t1) − T (stage 0), the travel (stage 1)."""
    if stage == 0:
        k, f = _at(x / dt, n)
        v = v_up[k] * (1 - f) + v_up[k + 1] * f
        return (x + _tau_of_v(v, scale, flat, rf, n, dt)) - T
    return _distance(x, v_up, x_up, x_dn, scale, flat, rf, n, dt)


@numba.njit(cache=True)
def _bang_coast_bang_rows(
    a_up, a_dn, d, dt, unit, u, v_out, x_out, t1_out, tau_out, d_max, bisect=True
):  # pragma: no cover - compiled
    """Switching times (t1, τ), held accelerations u (m, n), velocity and position v, x (m, n + 1)
    of m bang-coast-bang profiles travelling d (m,) on n intervals, and each row's bang-bang
    travel d_max (compiled).

    Under zero-order hold with fractional switching inside a sample the velocity gained by
    accelerating until t1, and the travel it adds at the end, are piecewise linear in t1
    (likewise for braking over the last τ), so the tables below are exact; each root is found
    by 4 levels of a 65-point grid (which brackets it to T/65⁴) and linear interpolation,
    first for the bang-bang switch t1 + τ(t1) = T, then for the travel min(d, d_max).

    Both functions grow with t1 (the bounds are positive), so a level's bracket, the first
    grid point where the function is not negative, is found by bisection on the grid
    (``bisect``: 7 of the 65 points, the same points and values; ``bisect=False`` evaluates
    and counts all 65, the reference the tests compare it with).
    """
    m, n = a_up.shape
    T = n * dt
    pts = unit.size
    v_up = np.empty(n + 1)
    x_up = np.empty(n + 1)
    v_dn = np.empty(n + 1)
    x_dn = np.empty(n + 1)
    flat = np.empty(n + 1)
    xs = np.empty(pts)
    ys = np.empty(pts)
    for r in range(m):
        # [0, cumsum(a)] · dt (· dt): numpy's cumsum adds in order, as here
        s1 = s2 = s3 = s4 = 0.0
        v_up[0] = x_up[0] = v_dn[0] = x_dn[0] = 0.0
        for j in range(n):
            jr = n - 1 - j
            s1 += a_up[r, j]
            s2 += a_up[r, j] * (n - j - 0.5)
            s3 += a_dn[r, jr]
            s4 += a_dn[r, jr] * (n - jr - 0.5)
            v_up[j + 1], x_up[j + 1], v_dn[j + 1], x_dn[j + 1] = s1, s2, s3, s4
        for j in range(n + 1):
            v_up[j] *= dt
            x_up[j] = (x_up[j] * dt) * dt
            v_dn[j] *= dt
            x_dn[j] = (x_dn[j] * dt) * dt
        scale = v_dn[n]
        rf = float(r)  # (the rows' tables were offset by their index in one flat array)
        for j in range(n + 1):
            flat[j] = v_dn[j] / scale + rf
        for stage in range(2):
            lo, hi = 0.0, T if stage == 0 else t1_out[r]
            target = 0.0
            i = 1
            for _level in range(4):
                span = hi - lo
                for p in range(pts):
                    xs[p] = lo + span * unit[p]
                if stage == 1 and _level == 0:  # the first grid ends at t1_max: d_max
                    d_max[r] = _grid_y(1, xs[pts - 1], v_up, x_up, x_dn, scale, flat, rf, n, dt, T)
                    target = min(d[r], d_max[r])
                if bisect:  # ys[p] only where the bisection looks, and at the bracket
                    a, b = 0, pts  # the count of negative points lies in [a, b]
                    while a < b:
                        p = (a + b) // 2
                        y = _grid_y(stage, xs[p], v_up, x_up, x_dn, scale, flat, rf, n, dt, T)
                        ys[p] = y - target if stage == 1 else y
                        if ys[p] < 0:
                            a = p + 1
                        else:
                            b = p
                    cnt = a
                    i = min(max(cnt, 1), pts - 1)
                    for p in (i - 1, i):
                        y = _grid_y(stage, xs[p], v_up, x_up, x_dn, scale, flat, rf, n, dt, T)
                        ys[p] = y - target if stage == 1 else y
                else:
                    for p in range(pts):
                        y = _grid_y(stage, xs[p], v_up, x_up, x_dn, scale, flat, rf, n, dt, T)
                        ys[p] = y - target if stage == 1 else y
                    cnt = 0
                    for p in range(pts):
                        if ys[p] < 0:
                            cnt += 1
                    i = min(max(cnt, 1), pts - 1)
                lo, hi = xs[i - 1], xs[i]
            ylo, yhi = min(ys[i - 1], 0.0), max(ys[i], 0.0)
            den = yhi - ylo if yhi > ylo else 1.0
            t1_out[r] = lo - ylo * (hi - lo) / den
        if d[r] <= 0:
            t1_out[r] = 0.0
        k, f = _at(t1_out[r] / dt, n)
        v = v_up[k] * (1 - f) + v_up[k + 1] * f
        tau = _tau_of_v(v, scale, flat, rf, n, dt)
        tau_out[r] = tau
        for j in range(n):
            alpha = min(max(t1_out[r] / dt - j, 0.0), 1.0)
            beta = min(max(tau / dt - (n - 1 - j), 0.0), 1.0)
            u[r, j] = a_up[r, j] * alpha - a_dn[r, j] * beta
        # v = [0, cumsum(u) dt], x = [0, cumsum(v dt + u dt²/2)], in numpy's order
        su = sx = 0.0
        v_out[r, 0] = x_out[r, 0] = 0.0
        for j in range(n):
            su += u[r, j]
            sx += v_out[r, j] * dt + 0.5 * u[r, j] * dt * dt
            v_out[r, j + 1] = su * dt
            x_out[r, j + 1] = sx


def _check_bounds(a_up: np.ndarray, a_dn: np.ndarray) -> None:
    worst = float(min(a_up.min(), a_dn.min()))
    if worst <= 0:
        raise InfeasibleGait(
            "yaw friction (Eq. 24): the pendulum's yaw moment M_z^pend exceeds T_fcri",
            -worst,
            0.0,
            "m/s^2",
            "no swing acceleration is admissible",
        )


def _solve_rows(a_up: np.ndarray, a_dn: np.ndarray, d: np.ndarray, dt: float):
    """(u (m, n), v, x (m, n + 1), t1, τ, d_max (m,)) of :func:`_bang_coast_bang_rows`."""
    m, n = a_up.shape
    u, v, x = np.empty((m, n)), np.empty((m, n + 1)), np.empty((m, n + 1))
    t1, tau, d_max = np.empty(m), np.empty(m), np.empty(m)
    _bang_coast_bang_rows(a_up, a_dn, d, float(dt), _UNIT, u, v, x, t1, tau, d_max)
    return u, v, x, t1, tau, d_max


def max_bang_bang_distance(a_up: np.ndarray, a_dn: np.ndarray, dt: float) -> float:
    """Largest travel, m, reachable from rest to rest within the bounds (pure bang-bang)."""
    a_up, a_dn = np.atleast_2d(a_up).astype(float), np.atleast_2d(a_dn).astype(float)
    _check_bounds(a_up, a_dn)
    return float(_solve_rows(a_up, a_dn, np.zeros(1), dt)[5][0])


def bang_coast_bang(a_up: np.ndarray, a_dn: np.ndarray, distance_m: float, dt: float) -> SwingX:
    """Friction-constrained swing (Eqs. 20-25): travel ``distance_m`` from rest to rest.

    Args:
        a_up: (n,) largest admissible forward acceleration per sample interval, m/s² (> 0).
        a_dn: (n,) largest admissible deceleration magnitude per interval, m/s² (> 0).
        distance_m: travel D, m (>= 0).
        dt: sample period, s.

    Returns:
        :class:`SwingX` on the n intervals.

    Raises:
        InfeasibleGait: D exceeds the bang-bang distance (the swing is too short).
    """
    return bang_coast_bang_batch(np.atleast_2d(a_up), np.atleast_2d(a_dn), [distance_m], dt)[0]


def bang_coast_bang_batch(
    a_up: np.ndarray, a_dn: np.ndarray, distance_m: np.ndarray, dt: float
) -> list[SwingX]:
    """:func:`bang_coast_bang` for m swings of equal length at once (rows of (m, n) bounds)."""
    x, v, a, t1, tau = bang_coast_bang_rows(a_up, a_dn, distance_m, dt)
    return [
        SwingX(x=x[r], v=v[r], a=a[r], t_ac=float(t1[r]), t_de=float(tau[r]))
        for r in range(x.shape[0])
    ]


def bang_coast_bang_rows(
    a_up: np.ndarray, a_dn: np.ndarray, distance_m: np.ndarray, dt: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """:func:`bang_coast_bang_batch` as arrays: x, v, a (m, n + 1) and t_ac, t_de (m,)."""
    a_up, a_dn = np.atleast_2d(a_up).astype(float), np.atleast_2d(a_dn).astype(float)
    d = np.atleast_1d(np.asarray(distance_m, dtype=float))
    _check_bounds(a_up, a_dn)
    m, n = a_up.shape
    u, v, x, t1, tau, d_max = _solve_rows(a_up, a_dn, d, dt)
    if np.any(d > d_max * (1 + 1e-12)):
        i = int(np.argmax(d - d_max))
        raise InfeasibleGait(
            "yaw friction (Eqs. 20-24): swing travel",
            float(d[i]),
            float(d_max[i]),
            "m",
            f"the swing of {n * dt:.4f} s is too short for this travel",
        )
    # The switching times are exact to ~1e-15 s; remove the last ulps so the landing is exact.
    d0 = np.maximum(d, 0.0)
    miss = np.abs(x[:, -1] - d0)
    err = max(float(miss.max()), float(np.abs(v[:, -1]).max()))
    if err > 1e-9 * max(1.0, float(np.abs(d).max())):
        i = int(np.argmax(miss + np.abs(v[:, -1])))
        raise InfeasibleGait(
            "numerical: bang-coast-bang swing (Eqs. 20-25) landing",
            float(err),
            1e-9,
            "m",
            f"the swing of {n * dt:.4f} s over {float(d[i]):.4g} m does not land at rest to "
            "1e-9 m in whole samples: the acceleration bounds are too large for the sample "
            "period (check the masses, sole and gravity)",
        )
    x[:, -1] = d0
    v[:, -1] = 0.0
    a_held = np.empty((m, n + 1))
    a_held[:, :n] = u
    a_held[:, n] = 0.0
    return x, v, a_held, t1, tau


def min_swing_time_constant(distance_m: float, acc_max: float) -> float:
    """T_min = 2 sqrt(D / A) for constant bounds A (NOTES.md), s."""
    return float(2.0 * np.sqrt(distance_m / acc_max))


def min_swing_time(bounds_of_duration, distance_m: float, dt: float, t_guess: float) -> float:
    """Shortest swing duration, s, for bounds that depend on the duration itself.

    Args:
        bounds_of_duration: callable (T_swg, n) -> (a_up (n,), a_dn (n,)) on n intervals of T/n.
        distance_m: travel D, m.
        dt: nominal sample period, s (the grid is refined to T/ceil(T/dt)).
        t_guess: a first guess (e.g. the constant-bound T_min), s.
    """

    def slack(T: float) -> float:
        n = max(int(np.ceil(T / dt - 1e-9)), 20)
        a_up, a_dn = bounds_of_duration(T, n)
        if min(a_up.min(), a_dn.min()) <= 0:  # e.g. a short lift unloads the sole: no swing
            return -distance_m
        return max_bang_bang_distance(a_up, a_dn, T / n) - distance_m

    lo, hi = 0.5 * t_guess, 1.5 * t_guess
    while slack(lo) > 0:
        lo *= 0.5
    while slack(hi) < 0:
        hi *= 1.5
        if hi > 100:
            raise InfeasibleGait("yaw friction: swing time", hi, 100.0, "s", "no swing time fits")
    return float(brentq(slack, lo, hi, xtol=1e-10))


def quartic_x(distance_m: float, n: int, dt: float) -> SwingX:
    """Baseline swing of Cases 3-4: x = D(τ³ − τ⁴/2) for τ = t/(T/2) ≤ 1, point-mirrored after.

    Zero velocity and acceleration at both ends; peak |ẍ| = 6 D / T² at T/4 and 3T/4.
    """
    T = n * dt
    t = np.arange(n + 1) * dt
    h = T / 2
    tau = np.minimum(t, T - t) / h
    first = t <= h
    xq = distance_m * (tau**3 - 0.5 * tau**4)
    vq = distance_m * (3 * tau**2 - 2 * tau**3) / h
    aq = distance_m * (6 * tau - 6 * tau**2) / h**2
    x = np.where(first, xq, distance_m - xq)
    v = vq
    a = np.where(first, aq, -aq)
    x[-1], v[-1], a[-1] = distance_m, 0.0, 0.0
    return SwingX(x=x, v=v, a=a)


def lift_z(
    height_m: float, n: int, dt: float, clearance_m: float = 0.0, start_m: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Vertical swing motion (quartic lift and mirrored descent): z, ż, z̈ at n+1 instants.

    The lift starts at ``start_m`` and the descent ends at ``clearance_m`` (0: on the floor),
    each at rest with zero acceleration.
    """
    T = n * dt
    t = np.arange(n + 1) * dt
    h = T / 2
    first = t <= h
    tau = np.minimum(t, T - t) / h
    amp = np.where(first, height_m - start_m, height_m - clearance_m)
    base = np.where(first, start_m, clearance_m)
    z = base + amp * (4 * tau**3 - 3 * tau**4)
    dz = amp * (12 * tau**2 - 12 * tau**3) / h * np.where(first, 1.0, -1.0)
    ddz = amp * (24 * tau - 36 * tau**2) / h**2
    z[-1] = clearance_m
    dz[-1] = 0.0
    return z, dz, ddz


def landing_z(clearance_m: float, n: int, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Straight descent of the landing phase: z, ż, z̈ at n+1 instants.

    From ``clearance_m`` to the floor, at rest at both ends (zero velocity and acceleration):
    z = c (1 − (10τ³ − 15τ⁴ + 6τ⁵)), τ = t / T_land; peak speed 15c / (8 T_land).
    """
    T = n * dt
    tau = np.arange(n + 1) / n
    s = 10 * tau**3 - 15 * tau**4 + 6 * tau**5
    z = clearance_m * (1.0 - s)
    dz = -clearance_m * (30 * tau**2 - 60 * tau**3 + 30 * tau**4) / T
    ddz = -clearance_m * (60 * tau - 180 * tau**2 + 120 * tau**3) / (T * T)
    z[-1] = 0.0
    return z, dz, ddz


def landing_samples(landing_time_s: float, dt: float) -> int:
    """Whole samples of the landing phase (rounded up, so the phase lasts at least as asked)."""
    return int(np.ceil(landing_time_s / dt - 1e-9)) if landing_time_s > 0 else 0


def lift_samples(landing_time_s: float, dt: float, turns: bool) -> int:
    """Whole samples of a turning swing's lift phase: the landing phase's, mirrored (0 on a
    straight walk, whose swing moves forward from lift-off as the paper's)."""
    return landing_samples(landing_time_s, dt) if turns else 0


def swing_z(
    height_m: float,
    n: int,
    dt: float,
    *,
    n_land: int = 0,
    clearance_m: float = 0.0,
    n_lift: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The whole vertical swing on n intervals: :func:`lift_z` over the first n − n_land
    intervals (down to the clearance), then :func:`landing_z` over the last n_land. With
    ``n_lift`` (a turning walk's swing, :mod:`antislip.yaw`) the foot first rises straight up to
    the clearance over n_lift intervals, the landing phase mirrored in time, and the lift then
    starts from there."""
    if n_land <= 0:
        return lift_z(height_m, n, dt)
    n_x = n - n_land - n_lift
    z0, d0, a0 = lift_z(height_m, n_x, dt, clearance_m, clearance_m if n_lift else 0.0)
    z1, d1, a1 = landing_z(clearance_m, n_land, dt)
    parts = [(z0, d0, a0), (z1[1:], d1[1:], a1[1:])]
    if n_lift:
        zl, dl, al = landing_z(clearance_m, n_lift, dt)
        parts[0] = (zl[::-1], -dl[::-1], al[::-1])
        parts.insert(1, (z0[1:], d0[1:], a0[1:]))
    return tuple(np.concatenate([p[i] for p in parts]) for i in range(3))


def acceleration_bounds(
    t_fcri_nm: np.ndarray, mz_pend_nm: np.ndarray, m_swg: float, dy: float
) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of Eq. 24 (corrected), s = sign(Δy):
    a_up = (T_fcri + s M_z^pend)/(m|Δy|), a_dn = (T_fcri − s M_z^pend)/(m|Δy|).

    Args:
        t_fcri_nm: (n,) threshold moment, N*m.
        mz_pend_nm: (n,) pendulum yaw moment about the support ankle, N*m.
        m_swg: swing mass, kg.
        dy: Δy = y_swg − y_sup, m (non-zero): a number, or (n,) per sample (a swing that
            also moves sideways; one sign throughout).

    Returns:
        (a_up, a_dn), each (n,), m/s².
    """
    if np.ndim(dy) == 0:
        s = 1.0 if dy > 0 else -1.0
        k = m_swg * abs(dy)
    else:
        dy = np.asarray(dy, dtype=float)
        s, k = np.sign(dy), m_swg * np.abs(dy)
    return (t_fcri_nm + s * mz_pend_nm) / k, (t_fcri_nm - s * mz_pend_nm) / k


def _reach_at_rest(
    a_up: np.ndarray, a_dn: np.ndarray, v0_m_s: float, dt: float
) -> tuple[float, float]:
    """(nearest, farthest) travel, m, that ends at rest within the bounds from speed v0 in the
    n intervals: bang-bang with the early samples at −a_dn / a_up (a greedy solution of the
    linear programme); NaN where it cannot come to rest."""
    n = a_up.size
    w = n - np.arange(n) - 0.5
    cum = np.cumsum(a_up + a_dn)
    reach = []
    for first, rest, need, sign in (
        (-a_dn, a_up, a_up.sum() + v0_m_s / dt, -1.0),
        (a_up, -a_dn, -v0_m_s / dt + a_dn.sum(), 1.0),
    ):
        if need < -1e-12 * cum[-1] or need > cum[-1] * (1 + 1e-12):
            reach.append(float("nan"))
            continue
        j = min(int(np.searchsorted(cum, need)), n - 1)
        ub = rest.copy()
        ub[:j] = first[:j]
        ub[j] += (need - (cum[j - 1] if j else 0.0)) * sign
        reach.append(float(v0_m_s * n * dt + dt * dt * ub @ w))
    return reach[0], reach[1]


def least_acceleration_x(
    a_up: np.ndarray, a_dn: np.ndarray, v0_m_s: float, distance_m: float, dt: float
) -> SwingX:
    """The swing of least Σ ẍ² within the bounds, from speed ``v0_m_s`` to rest after
    travelling ``distance_m`` in the n intervals (a swing re-timed in the air, by the replan).

    The zero-order-hold accelerations u_j solve min ½ Σ u_j² subject to −a_dn ≤ u ≤ a_up,
    v0 + dt Σ u_j = 0 and v0 T + dt² Σ u_j (n − j − ½) = D. Its optimum is the clipped line
    u_j = clip(λ₁ + λ₂ (n − j − ½), −a_dn,j, a_up,j) (the bounds' projection); the two
    multipliers come from Newton's method on the concave dual, with backtracking.

    Raises:
        InfeasibleGait: no motion within the bounds lands at D at rest in the time left.
    """
    a_up = np.asarray(a_up, dtype=float)
    a_dn = np.asarray(a_dn, dtype=float)
    _check_bounds(a_up[None, :], a_dn[None, :])
    n = a_up.size
    w = n - np.arange(n) - 0.5
    near, far = _reach_at_rest(a_up, a_dn, v0_m_s, dt)
    tol_d = 1e-12 * max(1.0, abs(distance_m))
    if not (near - tol_d <= distance_m <= far + tol_d):
        if not np.isfinite(far):
            bound, what = far, "it cannot come to rest within the bounds"
        elif distance_m > far:
            bound, what = far, f"it lands at rest {far:.4f} m ahead at most"
        else:
            bound, what = near, f"it lands at rest {near:.4f} m ahead at least"
        raise InfeasibleGait(
            "yaw friction (Eq. 24): the travel of the swing in the air",
            float(distance_m),
            bound,
            "m",
            f"{n * dt:.3f} s left at {v0_m_s:.3f} m/s: {what}",
        )
    b = np.array([-v0_m_s / dt, (distance_m - v0_m_s * n * dt) / (dt * dt)])
    basis = np.stack([np.ones(n), w])
    scale = np.array([1.0, 1.0 / n])  # λ₂ acts on weights up to n: balance the two

    def dual(lam):  # Σ H(s_j) − λ·b, H' = clip
        s = lam @ basis
        h = np.where(
            s > a_up,
            a_up * s - 0.5 * a_up**2,
            np.where(s < -a_dn, -a_dn * s - 0.5 * a_dn**2, 0.5 * s * s),
        )
        return float(h.sum() - lam @ b)

    G = basis @ basis.T
    # the unconstrained optimum (right when no bound is active; least squares: n may be 1)
    lam = np.linalg.lstsq(G, b, rcond=None)[0]
    f = None
    tol = 1e-13 * max(1.0, float(np.abs(b).max()))
    for _ in range(60):
        s = lam @ basis
        u = np.minimum(np.maximum(s, -a_dn), a_up)
        grad = basis @ u - b
        if float(np.abs(grad).max()) <= tol:
            break
        free = (s > -a_dn) & (s < a_up)
        H = (basis[:, free] @ basis[:, free].T) + 1e-12 * np.diag(1.0 / scale**2)
        step = -np.linalg.lstsq(H, grad, rcond=None)[0]
        if f is None:
            f = dual(lam)
        t = 1.0
        while t > 1e-12:  # backtracking on the dual (a full step is taken almost always)
            cand = lam + t * step
            fc = dual(cand)
            if fc <= f - 1e-4 * t * float(grad @ -step):
                break
            t *= 0.5
        if t <= 1e-12:
            break
        lam, f = cand, fc
    u = np.minimum(np.maximum(lam @ basis, -a_dn), a_up)
    v = np.concatenate([[v0_m_s], v0_m_s + np.cumsum(u) * dt])
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * dt + 0.5 * u * dt * dt)])
    err = max(abs(x[-1] - distance_m), abs(v[-1]) * dt)
    if err > 1e-9 * max(1.0, abs(distance_m)):
        raise InfeasibleGait(
            "numerical: least-acceleration swing (Newton on its dual) landing",
            float(err),
            1e-9,
            "m",
            f"{n * dt:.3f} s left at {v0_m_s:.3f} m/s over {distance_m:.4g} m",
        )
    x[-1], v[-1] = distance_m, 0.0
    return SwingX(x=x, v=v, a=np.concatenate([u, [0.0]]))
