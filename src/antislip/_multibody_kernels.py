"""Compiled whole-body model of the Table 1 robot (numba, ``cache=True``).

:func:`table1_dynamics` does, in one pass over the samples, the arithmetic of the numpy code it
stands for (:mod:`antislip.multibody`'s ``_COMPILED = False`` path: ``_table1_link_motion``
with :func:`antislip.kinematics.leg_fk`, ``_second_difference``, ``_angular_velocity``,
``_spin_rate`` and the sums of ``whole_body``), operation for operation in numpy's order, so
the same values (numpy's cost there was its (N, 3, 3) temporaries, not the arithmetic). A sum
of three non-zero products that numpy hands to BLAS (a mass centre with three non-zero
coordinates off a turned trunk or the upper body) may round differently in the last bit.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["table1_dynamics"]


@numba.njit(cache=True, inline="always")
def _times_rot(m, axis, c, s):  # pragma: no cover - compiled
    """M R_axis(q), c = cos q, s = sin q; 3 × 3 matrices as 9-tuples, row-major: the
    elementary rotation's two non-zero entries per column (its zero terms add nothing)."""
    m0, m1, m2, m3, m4, m5, m6, m7, m8 = m
    if axis == 0:  # [[1, 0, 0], [0, c, -s], [0, s, c]]
        return (
            m0, m1 * c + m2 * s, m1 * -s + m2 * c,
            m3, m4 * c + m5 * s, m4 * -s + m5 * c,
            m6, m7 * c + m8 * s, m7 * -s + m8 * c,
        )  # fmt: skip
    if axis == 1:  # [[c, 0, s], [0, 1, 0], [-s, 0, c]]
        return (
            m0 * c + m2 * -s, m1, m0 * s + m2 * c,
            m3 * c + m5 * -s, m4, m3 * s + m5 * c,
            m6 * c + m8 * -s, m7, m6 * s + m8 * c,
        )  # fmt: skip
    # [[c, -s, 0], [s, c, 0], [0, 0, 1]]
    return (
        m0 * c + m1 * s, m0 * -s + m1 * c, m2,
        m3 * c + m4 * s, m3 * -s + m4 * c, m5,
        m6 * c + m7 * s, m6 * -s + m7 * c, m8,
    )  # fmt: skip


@numba.njit(cache=True, inline="always")
def _store(R_out, c_out, lk, k, o0, o1, o2, m, com):  # pragma: no cover - compiled
    """R_out[lk, k] = M; c_out[lk, k] = o + M com (com (L, 3), link frame, m)."""
    for i in range(3):
        for j in range(3):
            R_out[lk, k, i, j] = m[3 * i + j]
    x, y, z = com[lk, 0], com[lk, 1], com[lk, 2]
    c_out[lk, k, 0] = o0 + ((m[0] * x + m[1] * y) + m[2] * z)
    c_out[lk, k, 1] = o1 + ((m[3] * x + m[4] * y) + m[5] * z)
    c_out[lk, k, 2] = o2 + ((m[6] * x + m[7] * y) + m[8] * z)


@numba.njit(cache=True, inline="always")
def _dot3(a0, a1, a2, b0, b1, b2):  # pragma: no cover - compiled
    """a · b, summed in order (numpy's einsum over the legs' strided rotations; the trunk's
    and the upper body's rotations about z have a zero in every product, so any order)."""
    return (a0 * b0 + a1 * b1) + a2 * b2


@numba.njit(cache=True)
def table1_dynamics(
    pelvis, q, yaw, waist, turned, upper, hip_y, thigh_length, shank_length,
    mass, com, inertia, dt, g, c_out, R_out, f_out, m_out, F, M0,
):  # fmt: skip  # pragma: no cover - compiled
    """The Table 1 robot's links and their floor wrench, into the ``*_out`` arrays.

    Links, in this order: trunk, the upper body (``upper``), then per leg (left, right) thigh,
    shank and foot. Placement (world frame, m): the trunk R_p = R_z(ψ) (``yaw`` (N,), rad,
    read when ``turned``; otherwise the identity) at the pelvis (N, 3); the upper body
    R_z(ψ + φ) (``waist`` φ (N,), rad); each leg from its hip, pelvis + R_p (0, ``hip_y[leg]``,
    0), by the leg's forward kinematics (:func:`antislip.kinematics.leg_fk`, ``q`` (N, 12) rad,
    axes z-x-y-y-y-x): R_thigh = R_p R_z R_x R_y, R_shank = R_thigh R_y, R_foot = R_shank R_y
    R_x, knee = hip − A R_thigh e_z, ankle = knee − B R_shank e_z (A, B the thigh and shank
    lengths, m). Each link's mass centre c = origin + R ``com[l]`` (link frame, m).

    Dynamics per link (``mass`` (L,) kg, principal ``inertia`` (L, 3) kg m², central
    differences at ``dt`` s, zero at the first and last sample): c̈; F_l = m (c̈ + g e_z), N;
    [ω]× = Ṙ Rᵀ, rad/s; ḣ = I_w ω̇ + ω × I_w ω with I_w = R diag(I) Rᵀ, N m; the moment about
    the world origin M_0,l = c × F_l + ḣ, N m. Out: ``c_out`` (L, N, 3), ``R_out``
    (L, N, 3, 3), ``f_out`` and ``m_out`` (L, N, 3), and their sums over the links ``F`` and
    ``M0`` (N, 3, zero on entry).
    """
    n = pelvis.shape[0]
    first_leg = 2 if upper else 1
    for k in range(n):
        p0, p1, p2 = pelvis[k, 0], pelvis[k, 1], pelvis[k, 2]
        if turned:
            cz, sz = np.cos(yaw[k]), np.sin(yaw[k])
            Rp = (cz, -sz, 0.0, sz, cz, 0.0, 0.0, 0.0, 1.0)
        else:
            Rp = (1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0)
        if turned:
            _store(R_out, c_out, 0, k, p0, p1, p2, Rp, com)
        else:  # (pelvis + com, as the numpy path adds it)
            for i in range(3):
                for j in range(3):
                    R_out[0, k, i, j] = Rp[3 * i + j]
            c_out[0, k, 0] = p0 + com[0, 0]
            c_out[0, k, 1] = p1 + com[0, 1]
            c_out[0, k, 2] = p2 + com[0, 2]
        if upper:
            psi = (yaw[k] if turned else 0.0) + waist[k]
            cu, su = np.cos(psi), np.sin(psi)
            _store(R_out, c_out, 1, k, p0, p1, p2, (cu, -su, 0.0, su, cu, 0.0, 0.0, 0.0, 1.0), com)
        for leg in range(2):
            j0 = 6 * leg
            h = hip_y[leg]
            h0, h1, h2 = p0 + Rp[1] * h, p1 + Rp[4] * h, p2 + Rp[7] * h
            lt = first_leg + 3 * leg
            # (cos, sin) of the six joints; a walk with flat feet has hip yaw 0 (cos 0 = 1,
            # sin ±0 = ±0) and ankle roll = −hip roll (cos even, sin odd): those are not
            # computed again (the trigonometry is most of this pass)
            qy, qr, qa = q[k, j0], q[k, j0 + 1], q[k, j0 + 5]
            cy, sy = (1.0, qy) if qy == 0.0 else (np.cos(qy), np.sin(qy))
            cr, sr = np.cos(qr), np.sin(qr)
            ca, sa = (cr, -sr) if qa == -qr else (np.cos(qa), np.sin(qa))
            T = _times_rot(Rp, 2, cy, sy)
            T = _times_rot(T, 0, cr, sr)
            Rt = _times_rot(T, 1, np.cos(q[k, j0 + 2]), np.sin(q[k, j0 + 2]))
            Rs = _times_rot(Rt, 1, np.cos(q[k, j0 + 3]), np.sin(q[k, j0 + 3]))
            T = _times_rot(Rs, 1, np.cos(q[k, j0 + 4]), np.sin(q[k, j0 + 4]))
            Rf = _times_rot(T, 0, ca, sa)
            k0 = h0 - thigh_length * Rt[2]
            k1 = h1 - thigh_length * Rt[5]
            k2 = h2 - thigh_length * Rt[8]
            a0 = k0 - shank_length * Rs[2]
            a1 = k1 - shank_length * Rs[5]
            a2 = k2 - shank_length * Rs[8]
            _store(R_out, c_out, lt, k, h0, h1, h2, Rt, com)
            _store(R_out, c_out, lt + 1, k, k0, k1, k2, Rs, com)
            _store(R_out, c_out, lt + 2, k, a0, a1, a2, Rf, com)

    dt2 = dt * dt
    two_dt = 2.0 * dt
    w = np.zeros((n, 3))
    for lk in range(mass.size):
        m = mass[lk]
        i0, i1, i2 = inertia[lk, 0], inertia[lk, 1], inertia[lk, 2]
        for k in range(1, n - 1):  # ω from [ω]× = Ṙ Rᵀ (the mean of its skew pair)
            d = (
                (R_out[lk, k + 1, 0, 0] - R_out[lk, k - 1, 0, 0]) / two_dt,
                (R_out[lk, k + 1, 0, 1] - R_out[lk, k - 1, 0, 1]) / two_dt,
                (R_out[lk, k + 1, 0, 2] - R_out[lk, k - 1, 0, 2]) / two_dt,
                (R_out[lk, k + 1, 1, 0] - R_out[lk, k - 1, 1, 0]) / two_dt,
                (R_out[lk, k + 1, 1, 1] - R_out[lk, k - 1, 1, 1]) / two_dt,
                (R_out[lk, k + 1, 1, 2] - R_out[lk, k - 1, 1, 2]) / two_dt,
                (R_out[lk, k + 1, 2, 0] - R_out[lk, k - 1, 2, 0]) / two_dt,
                (R_out[lk, k + 1, 2, 1] - R_out[lk, k - 1, 2, 1]) / two_dt,
                (R_out[lk, k + 1, 2, 2] - R_out[lk, k - 1, 2, 2]) / two_dt,
            )
            r0, r1, r2 = R_out[lk, k, 0, 0], R_out[lk, k, 0, 1], R_out[lk, k, 0, 2]
            r3, r4, r5 = R_out[lk, k, 1, 0], R_out[lk, k, 1, 1], R_out[lk, k, 1, 2]
            r6, r7, r8 = R_out[lk, k, 2, 0], R_out[lk, k, 2, 1], R_out[lk, k, 2, 2]
            # (Ṙ Rᵀ)_ij: row i of Ṙ times row j of R (einsum("nk,nk->n"))
            w21 = _dot3(d[6], d[7], d[8], r3, r4, r5)
            w12 = _dot3(d[3], d[4], d[5], r6, r7, r8)
            w02 = _dot3(d[0], d[1], d[2], r6, r7, r8)
            w20 = _dot3(d[6], d[7], d[8], r0, r1, r2)
            w10 = _dot3(d[3], d[4], d[5], r0, r1, r2)
            w01 = _dot3(d[0], d[1], d[2], r3, r4, r5)
            w[k, 0] = 0.5 * (w21 - w12)
            w[k, 1] = 0.5 * (w02 - w20)
            w[k, 2] = 0.5 * (w10 - w01)
        for k in range(n):
            inner = 0 < k < n - 1
            if inner:  # c̈, then F = m (c̈ + g e_z)
                ax = ((c_out[lk, k + 1, 0] - 2.0 * c_out[lk, k, 0]) + c_out[lk, k - 1, 0]) / dt2
                ay = ((c_out[lk, k + 1, 1] - 2.0 * c_out[lk, k, 1]) + c_out[lk, k - 1, 1]) / dt2
                az = ((c_out[lk, k + 1, 2] - 2.0 * c_out[lk, k, 2]) + c_out[lk, k - 1, 2]) / dt2
            else:
                ax = ay = az = 0.0
            fx, fy, fz = m * (ax + 0.0), m * (ay + 0.0), m * (az + g)
            f_out[lk, k, 0], f_out[lk, k, 1], f_out[lk, k, 2] = fx, fy, fz
            r0, r1, r2 = R_out[lk, k, 0, 0], R_out[lk, k, 0, 1], R_out[lk, k, 0, 2]
            r3, r4, r5 = R_out[lk, k, 1, 0], R_out[lk, k, 1, 1], R_out[lk, k, 1, 2]
            r6, r7, r8 = R_out[lk, k, 2, 0], R_out[lk, k, 2, 1], R_out[lk, k, 2, 2]
            wx, wy, wz = w[k, 0], w[k, 1], w[k, 2]
            if inner:
                vx = (w[k + 1, 0] - w[k - 1, 0]) / two_dt
                vy = (w[k + 1, 1] - w[k - 1, 1]) / two_dt
                vz = (w[k + 1, 2] - w[k - 1, 2]) / two_dt
            else:
                vx = vy = vz = 0.0
            # I_w v = R (diag(I) (Rᵀ v)): Rᵀ v summed in order (einsum("nji,nj->ni")), R (…)
            # as einsum("nij,nj->ni") sums it; for ω̇ and for ω
            l0 = ((r0 * vx + r3 * vy) + r6 * vz) * i0
            l1 = ((r1 * vx + r4 * vy) + r7 * vz) * i1
            l2 = ((r2 * vx + r5 * vy) + r8 * vz) * i2
            hx = _dot3(r0, r1, r2, l0, l1, l2)
            hy = _dot3(r3, r4, r5, l0, l1, l2)
            hz = _dot3(r6, r7, r8, l0, l1, l2)
            l0 = ((r0 * wx + r3 * wy) + r6 * wz) * i0
            l1 = ((r1 * wx + r4 * wy) + r7 * wz) * i1
            l2 = ((r2 * wx + r5 * wy) + r8 * wz) * i2
            ux = _dot3(r0, r1, r2, l0, l1, l2)
            uy = _dot3(r3, r4, r5, l0, l1, l2)
            uz = _dot3(r6, r7, r8, l0, l1, l2)
            hx = hx + (wy * uz - wz * uy)  # ḣ = I_w ω̇ + ω × I_w ω
            hy = hy + (wz * ux - wx * uz)
            hz = hz + (wx * uy - wy * ux)
            cx, cy, cz = c_out[lk, k, 0], c_out[lk, k, 1], c_out[lk, k, 2]
            mx = (cy * fz - cz * fy) + hx  # c × F + ḣ
            my = (cz * fx - cx * fz) + hy
            mz = (cx * fy - cy * fx) + hz
            m_out[lk, k, 0], m_out[lk, k, 1], m_out[lk, k, 2] = mx, my, mz
            F[k, 0] += fx
            F[k, 1] += fy
            F[k, 2] += fz
            M0[k, 0] += mx
            M0[k, 1] += my
            M0[k, 2] += mz
