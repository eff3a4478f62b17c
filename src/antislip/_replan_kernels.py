"""Compiled rounds of :func:`antislip.replanner.replan` (numba, ``cache=True``).

Each kernel does the arithmetic of the numpy code it stands for (:mod:`antislip.replanner`'s
``_FAST = False`` path), operation for operation where the order fixes the rounding, over the
~1 000 samples of a replan window; the replan's cost was the numpy overhead of its rounds, not
their arithmetic. The errors stay in Python: a kernel returns what the caller needs to raise
the named error.
"""

from __future__ import annotations

import numba
import numpy as np

from .swing import _UNIT, _bang_coast_bang_rows

__all__ = [
    "backward",
    "bang_coast_bang",
    "compensation_factor",
    "correction",
    "correction_d",
    "finish",
    "ik_alpha",
    "ik_joints",
    "ik_pre",
    "least_acceleration",
    "max_abs_diff",
    "motion",
    "quartic",
    "sole_excess",
    "static_window",
    "swing_bounds",
    "translated",
    "x_profile",
]


@numba.njit(cache=True)
def backward(p, end, a, b0, b1, out):  # pragma: no cover - compiled
    """The DCM backward, one column: ξ_{L−1} = a·end + (b0 + b1) p_{L−1} (p held after the
    end), ξ_j = (b0 p_j + b1 p_{j+1}) + a ξ_{j+1}: ``replanner._backward_dcm``'s
    ``lfilter([1], [1, −a])`` on the reversed right-hand side, with its zi = a ξ_{L−1}."""
    n = p.size
    last = a * end + (b0 + b1) * p[n - 1]
    out[n - 1] = last
    y = last
    for j in range(n - 2, -1, -1):
        y = (b0 * p[j] + b1 * p[j + 1]) + a * y
        out[j] = y


@numba.njit(cache=True)
def correction_d(
    dr, cz, pos, acc, pos_old, acc_old, comp, m_leg, g, mpg, a, b0, b1, d, xi,
):  # fmt: skip  # pragma: no cover - compiled
    """Eq. 31's linear change of the pendulum reference, d (L, 2), and its DCM backward, ξ
    (L, 2) (tail d_{L−1}):

        d = δr c_z + Σᵢ mᵢ [zᵢ δẍᵢ − (g + z̈ᵢ) δxᵢ] / (m_pend g)

    (the legs' sum only with ``comp``; a leg that did not change adds exact zeros)."""
    n = dr.shape[0]
    for j in range(n):
        for ax in range(2):
            v = dr[j, ax] * cz[j]
            if comp:
                for leg in range(2):
                    dpos = pos[leg, j, ax] - pos_old[leg, j, ax]
                    dacc = acc[leg, j, ax] - acc_old[leg, j, ax]
                    if dpos != 0.0 or dacc != 0.0:  # (else it adds an exact zero)
                        v = v + m_leg * (pos[leg, j, 2] * dacc - (g + acc[leg, j, 2]) * dpos) / mpg
            d[j, ax] = v
    for ax in range(2):  # backward(), on the columns
        last = a * d[n - 1, ax] + (b0 + b1) * d[n - 1, ax]
        xi[n - 1, ax] = last
        y = last
        for j in range(n - 2, -1, -1):
            y = (b0 * d[j, ax] + b1 * d[j + 1, ax]) + a * y
            xi[j, ax] = y


@numba.njit(cache=True)
def correction(
    dr, cz, pos, acc, pos_old, acc_old, comp, m_leg, g, mpg, a, b0, b1, d, xi, xi_u, unit,
    dxi0, dc0, omega, zp_plan, ca_plan, dp, dc, dv, da, zp, ca, p0,
):  # fmt: skip  # pragma: no cover - compiled
    """:func:`correction_d`, p₀ = (δξ₀ − ξ₀) / ξ_unit,₀ (what makes δξ(t₀) the measured
    error; into p0) and :func:`motion`, in one call."""
    correction_d(dr, cz, pos, acc, pos_old, acc_old, comp, m_leg, g, mpg, a, b0, b1, d, xi)
    p0[0] = (dxi0[0] - xi[0, 0]) / xi_u[0]
    p0[1] = (dxi0[1] - xi[0, 1]) / xi_u[0]
    motion(
        d, xi, xi_u, unit, p0[0], p0[1], dc0[0], dc0[1], omega, a, b0, b1, zp_plan, ca_plan,
        dp, dc, dv, da, zp, ca,
    )  # fmt: skip


@numba.njit(cache=True)
def quartic(dist, poly_x, poly_a, first, h2, x, a):  # pragma: no cover - compiled
    """``swing.quartic_x``'s x and ẍ from its cached shape: D·(τ³ − τ⁴/2) on the first half,
    D − that after; (D·(6τ − 6τ²))/(T/2)², negated after; the last sample D at rest."""
    n = x.size
    for j in range(n):
        xq = dist * poly_x[j]
        aq = dist * poly_a[j] / h2
        x[j] = xq if first[j] else dist - xq
        a[j] = aq if first[j] else -aq
    x[n - 1] = dist
    a[n - 1] = 0.0


@numba.njit(cache=True)
def motion(
    d, xi, xi_u, unit, p0x, p0y, dc0x, dc0y, omega, a, b0, b1, zp_plan, ca_plan, dp, dc, dv,
    da, zp, ca,
):  # fmt: skip  # pragma: no cover - compiled
    """The correction for the offset p₀: δp = d + e^{−kt} p₀, δξ = ξ + ξ_unit p₀, the CoM
    forward c_{j+1} = (b0 δξ_{j+1} + b1 δξ_j) + a c_j from δc₀ (``_forward_com``),
    δċ = ω(δξ − δc), δc̈ = ω²(δc − δp); and the pendulum ZMP and CoM acceleration (x, y) of
    the corrected motion (the plan's plus δp, δc̈)."""
    n = d.shape[0]
    w2 = omega * omega
    for ax in range(2):
        p0 = p0x if ax == 0 else p0y
        c = dc0x if ax == 0 else dc0y
        prev_xi = xi[0, ax] + xi_u[0] * p0
        for j in range(n):
            dpj = d[j, ax] + unit[j] * p0
            dxj = xi[j, ax] + xi_u[j] * p0
            if j > 0:
                c = (b0 * dxj + b1 * prev_xi) + a * c
            prev_xi = dxj
            dp[j, ax] = dpj
            dc[j, ax] = c
            dv[j, ax] = omega * (dxj - c)
            daj = w2 * (c - dpj)
            da[j, ax] = daj
            zp[j, ax] = zp_plan[j, ax] + dpj
            ca[j, ax] = ca_plan[j, ax] + daj


@numba.njit(cache=True)
def swing_bounds(
    zp, ca, m_pend, ox, oy, w0, w1, nx, dmb, pos_leg, acc_leg, sx, sy, ylat, m_leg, lim, tf,
    check, mz, up, dn,
):  # fmt: skip  # pragma: no cover - compiled
    """One swing's round: M_z^pend about its support ankle (x_O, y_O) on the window samples
    [w0, w1) (``lipm.mz_pend``: m_pend [(p_x − x_O) c̈_y − (p_y − y_O) c̈_x]) into mz, and on
    its first nx samples the bounds of Eq. 24 (``swing.acceleration_bounds``, Δy per sample,
    s = sign Δy) with the margin's limit ``lim``:

        a_up = (lim + s M)/(m|Δy|),  a_dn = (lim − s M)/(m|Δy|),

    M = M_z^pend (+ the multibody difference ``dmb``) (+ the sideways swing's m (x − x_O) ÿ
    with ``ylat``). Returns, with ``check``, whether the swing's held x acceleration leaves
    the bounds of the limit ``tf`` itself (no margin) by more than 1e-9."""
    for j in range(w1 - w0):
        q = w0 + j
        mz[j] = m_pend * ((zp[q, 0] - ox) * ca[q, 1] - (zp[q, 1] - oy) * ca[q, 0])
    violated = False
    for j in range(nx):
        q = w0 + j
        extra = mz[j] + dmb[q]
        if ylat:
            extra = extra + m_leg * (pos_leg[q, 0] - sx) * acc_leg[q, 1]
        dy = pos_leg[q, 1] - sy
        s = 1.0 if dy > 0 else (-1.0 if dy < 0 else 0.0)
        kk = m_leg * abs(dy)
        up[j] = (lim[q] + s * extra) / kk
        dn[j] = (lim[q] - s * extra) / kk
        if check:
            up0 = (tf[q] + s * extra) / kk
            dn0 = (tf[q] - s * extra) / kk
            axj = acc_leg[q, 0]
            if axj > up0 + 1e-9 or -axj > dn0 + 1e-9:
                violated = True
    return violated


@numba.njit(cache=True)
def sole_excess(pos, support, boxes, zref, unit, p0x, p0y, cz, n):  # pragma: no cover - compiled
    """``replanner._check_zmp_on_soles`` of the reference zref + e^{−kt} p₀ / c_z on the first
    n samples: the largest excess of the box of the support sole(s) (``_sole_bounds``) and
    its flat index (the first, as ``np.argmax``)."""
    best = -np.inf
    arg = 0
    for j in range(n):
        s = support[j]
        for ax in range(2):
            p0 = p0x if ax == 0 else p0y
            z = zref[j, ax] + unit[j] * p0 / cz[j]
            lo_l = pos[0, j, ax] + boxes[0, 2 * ax]
            hi_l = pos[0, j, ax] + boxes[0, 2 * ax + 1]
            lo_r = pos[1, j, ax] + boxes[1, 2 * ax]
            hi_r = pos[1, j, ax] + boxes[1, 2 * ax + 1]
            if s == 1:
                lo, hi = lo_l, hi_l
            elif s == 2:
                lo, hi = lo_r, hi_r
            else:
                lo, hi = min(lo_l, lo_r), max(hi_l, hi_r)
            ex = max(lo - z, z - hi)
            if ex > best:
                best = ex
                arg = 2 * j + ax
    return best, arg


@numba.njit(cache=True)
def finish(
    com_p, vel_p, acc_p, dc, dv, da, dp, unit, p0x, p0y, cz, zref_new, zpr_p, zp_p, zm_off,
    pos, acc, sw_a, sw_b, sw_leg, sw_sup, m_leg, m_pend, g, dmb, tf, ss, com, vel, acc3,
    zmp_ref, zpr, zpn, mz_pend, mz_3m, mz_req, zmp_3m, zmp_model, ox, oy, legs,
):  # fmt: skip  # pragma: no cover - compiled
    """The corrected walk's samples (the plan's plus the correction), its yaw moment Eq. 9
    about O (the support ankle; the ankles' midpoint in double support) as
    ``three_mass.point_mass_yaw_moment`` (M_z = m [ÿ (x − x_O) − ẍ (y − y_O)]) and its
    three-mass ZMP (``three_mass.zmp_of_point_masses``: x = Σ mᵢ [(z̈ᵢ + g) xᵢ − zᵢ ẍᵢ] /
    Σ mᵢ (z̈ᵢ + g)). Returns the largest |M_z| / T_fcri over the single-support samples
    ``ss`` (0 without one) and its first index."""
    n = com.shape[0]
    for j in range(n):
        for c in range(3):
            com[j, c] = com_p[j, c]
            vel[j, c] = vel_p[j, c]
            acc3[j, c] = acc_p[j, c]
        for ax in range(2):
            com[j, ax] = com_p[j, ax] + dc[j, ax]
            vel[j, ax] = vel_p[j, ax] + dv[j, ax]
            acc3[j, ax] = acc_p[j, ax] + da[j, ax]
            p0 = p0x if ax == 0 else p0y
            zmp_ref[j, ax] = zref_new[j, ax] + unit[j] * p0 / cz[j]
            zpr[j, ax] = zpr_p[j, ax] + dp[j, ax]
            zpn[j, ax] = zp_p[j, ax] + dp[j, ax]
    for j in range(n):  # (ox, oy, legs: scratch (n,))
        legs[j] = 0.0
        ox[j] = 0.5 * (pos[0, j, 0] + pos[1, j, 0])
        oy[j] = 0.5 * (pos[0, j, 1] + pos[1, j, 1])
    for i in range(sw_a.size):
        leg = sw_leg[i]
        sx, sy = sw_sup[i, 0], sw_sup[i, 1]
        for j in range(sw_a[i], sw_b[i]):
            ox[j] = sx
            oy[j] = sy
            rx, ry = pos[leg, j, 0] - sx, pos[leg, j, 1] - sy
            legs[j] = rx * (m_leg * acc[leg, j, 1]) - ry * (m_leg * acc[leg, j, 0])
    ratio = 0.0
    arg = -1
    for j in range(n):
        rx, ry = com[j, 0] - ox[j], com[j, 1] - oy[j]
        mp = rx * (m_pend * acc3[j, 1]) - ry * (m_pend * acc3[j, 0])
        mz_pend[j] = mp
        m3 = mp + legs[j]
        mz_3m[j] = m3
        mr = m3 + dmb[j]
        mz_req[j] = mr
        if ss[j]:
            rt = abs(mr) / tf[j]
            if arg < 0 or rt > ratio:
                ratio = rt
                arg = j
        # the three masses' ZMP: pendulum, left leg, right leg, in that order
        fz0 = m_pend * (acc3[j, 2] + g)
        fz1 = m_leg * (acc[0, j, 2] + g)
        fz2 = m_leg * (acc[1, j, 2] + g)
        den = ((0.0 + fz0) + fz1) + fz2
        for ax in range(2):
            num = (0.0 + fz0 * com[j, ax]) - m_pend * com[j, 2] * acc3[j, ax]
            num = (num + fz1 * pos[0, j, ax]) - m_leg * pos[0, j, 2] * acc[0, j, ax]
            num = (num + fz2 * pos[1, j, ax]) - m_leg * pos[1, j, 2] * acc[1, j, ax]
            z3 = num / den
            zmp_3m[j, ax] = z3
            zmp_model[j, ax] = z3 + zm_off[j, ax]
    return ratio, max(arg, 0)


@numba.njit(cache=True)
def ik_pre(com, dz, hip_width, A, B, pos, rx, ry, rz, C, ck, hyp, pelvis):  # noqa: E501 # pragma: no cover - compiled
    """The arithmetic of ``kinematics.leg_ik`` before its first arc cosine, for the
    three-mass robot of ``planner._hip_and_joints`` (upright trunk, flat feet; the hips at the
    pelvis, the CoM less dz, ± hip_width / 2 in y), both legs (rows): r = hip − ankle,
    C = |r|, the knee's cosine (C² − A² − B²) / 2AB clipped to [−1, 1], sgn(r_z)·√(r_y² + r_z²),
    and the pelvis (the CoM less dz).
    The transcendentals stay numpy's (its SIMD arcs round differently from libm's).
    Returns whether a pose is out of reach (C > A + B; the caller raises the named error)."""
    n = com.shape[0]
    reach = A + B
    AA, BB, AB2 = A * A, B * B, 2.0 * A * B
    far = False
    for j in range(n):
        pelvis[j, 0] = com[j, 0] - 0.0
        pelvis[j, 1] = com[j, 1] - 0.0
        pelvis[j, 2] = com[j, 2] - dz
    for leg in range(2):
        side = (1.0 if leg == 0 else -1.0) * hip_width / 2
        for j in range(n):
            x = (com[j, 0] - 0.0 + 0.0) - pos[leg, j, 0]
            y = (com[j, 1] - 0.0 + side) - pos[leg, j, 1]
            z = (com[j, 2] - dz + 0.0) - pos[leg, j, 2]
            c = np.sqrt((x * x + z * z) + y * y)  # the order of numpy's einsum here
            far = far or c > reach
            rx[leg, j], ry[leg, j], rz[leg, j], C[leg, j] = x, y, z, c
            ck[leg, j] = min(max((c * c - AA - BB) / AB2, -1.0), 1.0)
            sg = 1.0 if z > 0 else (-1.0 if z < 0 else 0.0)
            hyp[leg, j] = sg * np.hypot(y, z)
    return far


@numba.njit(cache=True)
def ik_alpha(sin_knee, C, A, out):  # pragma: no cover - compiled
    """asin's argument of ``leg_ik``: A sin(knee) / C clipped to [−1, 1]; out may be C."""
    for leg in range(2):
        for j in range(C.shape[1]):
            out[leg, j] = min(max(A * sin_knee[leg, j] / C[leg, j], -1.0), 1.0)


@numba.njit(cache=True)
def ik_joints(knee, alpha, atan_pitch, roll, lo, hi, q):  # pragma: no cover - compiled
    """``leg_ik``'s joints (hip yaw, roll, pitch, knee, ankle pitch, roll) = (0, −roll,
    −(knee + pitch), knee, pitch, roll), pitch = −atan2(r_x, ·) − α, left leg then right, into
    q (n, 12). Returns whether a joint leaves [lo, hi] by more than 1e-9
    (``kinematics.range_violation``; the caller raises the named error)."""
    n = q.shape[0]
    for leg in range(2):
        c0 = 6 * leg
        for j in range(n):
            kn = knee[leg, j]
            pitch = -atan_pitch[leg, j] - alpha[leg, j]
            rl = roll[leg, j]
            q[j, c0] = 0.0
            q[j, c0 + 1] = -rl
            q[j, c0 + 2] = -(kn + pitch)
            q[j, c0 + 3] = kn
            q[j, c0 + 4] = pitch
            q[j, c0 + 5] = rl
    for j in range(n):
        for c in range(12):
            if q[j, c] - hi[c] > 1e-9 or lo[c] - q[j, c] > 1e-9:
                return True
    return False


@numba.njit(cache=True)
def least_acceleration(a_up, a_dn, v0, dist, dt, x, v, u, reach):  # pragma: no cover - compiled
    """``swing.least_acceleration_x``: the clipped line u_j = clip(λ₁ + λ₂ (n − j − ½), −a_dn,
    a_up) of least Σ u² from v0 to rest over ``dist``, λ by Newton on the dual with
    backtracking (the same steps, ``lstsq`` with numpy's rcond), into x, v (n + 1) and u (n).
    Returns 0; 1 where a bound is not positive; 2 where dist is outside the travels that end
    at rest (nearest, farthest into ``reach``, ``_reach_at_rest``); 3 where the landing misses
    by more than 1e-9 (its error in reach[0])."""
    n = a_up.size
    worst = np.inf
    for j in range(n):
        worst = min(worst, a_up[j], a_dn[j])
    if worst <= 0:
        reach[0] = -worst
        return 1
    w = np.empty(n)
    cum = np.empty(n)
    s_up = 0.0
    s_dn = 0.0
    acc_c = 0.0
    for j in range(n):
        w[j] = (n - j) - 0.5
        acc_c += a_up[j] + a_dn[j]
        cum[j] = acc_c
        s_up += a_up[j]
        s_dn += a_dn[j]
    for side in range(2):
        if side == 0:
            need, sign = s_up + v0 / dt, -1.0
        else:
            need, sign = -v0 / dt + s_dn, 1.0
        if need < -1e-12 * cum[n - 1] or need > cum[n - 1] * (1 + 1e-12):
            reach[side] = np.nan
            continue
        j0 = min(np.searchsorted(cum, need), n - 1)
        tot = 0.0
        for j in range(n):
            if side == 0:
                ub = -a_dn[j] if j < j0 else a_up[j]
            else:
                ub = a_up[j] if j < j0 else -a_dn[j]
            if j == j0:
                ub += (need - (cum[j0 - 1] if j0 else 0.0)) * sign
            tot += dt * dt * ub * w[j]
        reach[side] = v0 * n * dt + tot
    near, far = reach[0], reach[1]
    tol_d = 1e-12 * max(1.0, abs(dist))
    if not (near - tol_d <= dist <= far + tol_d):
        return 2
    b = np.array([-v0 / dt, (dist - v0 * n * dt) / (dt * dt)])
    sc1 = 1.0 / n
    reg = np.array([1e-12 * (1.0 / (1.0 * 1.0)), 1e-12 * (1.0 / (sc1 * sc1))])
    rcond = 2.0 * np.finfo(np.float64).eps  # numpy's default: eps · max(M, N)
    G = np.zeros((2, 2))
    for j in range(n):
        G[0, 0] += 1.0
        G[0, 1] += w[j]
        G[1, 1] += w[j] * w[j]
    G[1, 0] = G[0, 1]
    lam = np.linalg.lstsq(G, b, rcond)[0]
    have_f = False
    f = 0.0
    tol = 1e-13 * max(1.0, max(abs(b[0]), abs(b[1])))
    H = np.zeros((2, 2))
    grad = np.empty(2)
    for _ in range(60):
        g0 = 0.0
        g1 = 0.0
        H[0, 0] = H[0, 1] = H[1, 0] = H[1, 1] = 0.0
        for j in range(n):
            s = lam[0] + lam[1] * w[j]
            uj = min(max(s, -a_dn[j]), a_up[j])
            g0 += uj
            g1 += w[j] * uj
            if s > -a_dn[j] and s < a_up[j]:
                H[0, 0] += 1.0
                H[0, 1] += w[j]
                H[1, 1] += w[j] * w[j]
        grad[0] = g0 - b[0]
        grad[1] = g1 - b[1]
        if max(abs(grad[0]), abs(grad[1])) <= tol:
            break
        H[1, 0] = H[0, 1]
        H[0, 0] += reg[0]
        H[1, 1] += reg[1]
        step = -np.linalg.lstsq(H, grad, rcond)[0]
        if not have_f:
            f = _dual(lam, w, a_up, a_dn, b)
            have_f = True
        t = 1.0
        dec = grad[0] * -step[0] + grad[1] * -step[1]
        cand = lam.copy()
        fc = 0.0
        while t > 1e-12:
            cand[0] = lam[0] + t * step[0]
            cand[1] = lam[1] + t * step[1]
            fc = _dual(cand, w, a_up, a_dn, b)
            if fc <= f - 1e-4 * t * dec:
                break
            t *= 0.5
        if t <= 1e-12:
            break
        lam = cand
        f = fc
    v[0] = v0
    su = 0.0
    sx = 0.0
    x[0] = 0.0
    for j in range(n):
        uj = min(max(lam[0] + lam[1] * w[j], -a_dn[j]), a_up[j])
        u[j] = uj
        su += uj
        v[j + 1] = v0 + su * dt
        sx += v[j] * dt + 0.5 * uj * dt * dt
        x[j + 1] = sx
    err = max(abs(x[n] - dist), abs(v[n]) * dt)
    if err > 1e-9 * max(1.0, abs(dist)):
        reach[0] = err
        return 3
    x[n] = dist
    v[n] = 0.0
    return 0


@numba.njit(cache=True)
def _dual(lam, w, a_up, a_dn, b):  # pragma: no cover - compiled
    """The dual of :func:`least_acceleration`: Σ H(s_j) − λ·b, H' = clip."""
    h = 0.0
    for j in range(w.size):
        s = lam[0] + lam[1] * w[j]
        if s > a_up[j]:
            h += a_up[j] * s - 0.5 * a_up[j] ** 2
        elif s < -a_dn[j]:
            h += -a_dn[j] * s - 0.5 * a_dn[j] ** 2
        else:
            h += 0.5 * s * s
    return h - (lam[0] * b[0] + lam[1] * b[1])


@numba.njit(cache=True)
def bang_coast_bang(a_up, a_dn, d, dt, u, v, x, t1, tau, d_max, a):  # pragma: no cover - compiled
    """``swing.bang_coast_bang_rows`` of m rows (its compiled ``_bang_coast_bang_rows``): x, v,
    a (m, n + 1) with the landing's last ulps removed. Returns False where that raises
    (a bound not positive, a travel beyond the bang-bang one, a landing off by 1e-9): the
    caller repeats the plain call for its error."""
    m, n = a_up.shape
    worst = np.inf
    for r in range(m):
        for j in range(n):
            worst = min(worst, a_up[r, j], a_dn[r, j])
    if worst <= 0:
        return False
    _bang_coast_bang_rows(a_up, a_dn, d, dt, _UNIT, u, v, x, t1, tau, d_max)
    err = 0.0
    d_abs = 0.0
    for r in range(m):
        if d[r] > d_max[r] * (1 + 1e-12):
            return False
        err = max(err, abs(x[r, n] - max(d[r], 0.0)), abs(v[r, n]))
        d_abs = max(d_abs, abs(d[r]))
    if err > 1e-9 * max(1.0, d_abs):
        return False
    for r in range(m):
        x[r, n] = max(d[r], 0.0)
        v[r, n] = 0.0
        for j in range(n):
            a[r, j] = u[r, j]
        a[r, n] = 0.0
    return True


@numba.njit(cache=True)
def max_abs_diff(a, b):  # pragma: no cover - compiled
    """max |a − b| (``float(np.max(np.abs(a − b)))``, NaN too; a and b not empty)."""
    m = abs(a[0] - b[0])
    for j in range(a.size):
        d = abs(a[j] - b[j])
        if d != d:
            return d
        m = max(m, d)
    return m


@numba.njit(cache=True)
def static_window(start, legs, td, p_to, n, a, out):  # pragma: no cover - compiled
    """Samples [a, a + len) of ``footsteps._static_tracks``: each foot (rows of out) at
    ``start`` until its first touch-down td (of the swings of that leg, in order), then at
    each foothold p_to until its next touch-down (the last one to the walk's end n)."""
    m = out.shape[1]
    for leg in range(2):
        for j in range(m):
            for c in range(3):
                out[leg, j, c] = start[leg, c]
        for i in range(legs.size):
            if legs[i] != leg:
                continue
            nxt = n
            for i2 in range(i + 1, legs.size):
                if legs[i2] == leg:
                    nxt = td[i2]
                    break
            lo = max(td[i], a)
            hi = min(nxt, a + m)
            for j in range(lo, hi):
                for c in range(3):
                    out[leg, j - a, c] = p_to[i, c]


@numba.njit(cache=True)
def translated(pos, pos_old, acc, acc_old, a, b, shift):  # pragma: no cover - compiled
    """A swing kept, translated by ``shift`` over samples [a, b): its old positions plus the
    shift, its old accelerations (one leg's (L, 3) tracks)."""
    for j in range(a, b):
        for c in range(3):
            pos[j, c] = pos_old[j, c] + shift[c]
            acc[j, c] = acc_old[j, c]


@numba.njit(cache=True)
def x_profile(pos, acc, w0, w1, wx0, x_to, x_base, x, a):  # pragma: no cover - compiled
    """A re-solved swing's x over its samples [w0, w1) of one leg's (L, 3) tracks: the foothold
    x_to, the profile x_base + x with its ẍ from wx0 on (x's length), at rest elsewhere."""
    for j in range(w0, w1):
        pos[j, 0] = x_to
        acc[j, 0] = 0.0
    for j in range(x.size):
        pos[wx0 + j, 0] = x_base + x[j]
        acc[wx0 + j, 0] = a[j]


@numba.njit(cache=True)
def compensation_factor(acc, m_leg, g, mpg, comp, cz):  # pragma: no cover - compiled
    """Eq. 31's factor of the whole-robot reference, c_z = 1 + Σᵢ mᵢ (g + z̈ᵢ) / (m_pend g)
    over both legs (acc (2, L, 3)); 1 without ``comp``."""
    for j in range(cz.size):
        if comp:
            cz[j] = 1.0 + (m_leg * (g + acc[0, j, 2]) + m_leg * (g + acc[1, j, 2])) / mpg
        else:
            cz[j] = 1.0
