"""ZMP preview control (Kajita et al. 2003; Sec. 4.2, Eqs. 32-33 of Zhao & Gao 2019).

Cart-table model per axis, sampled at dt: state x = [x, ẋ, ẍ]ᵀ, input u = CoM jerk,
x(k+1) = A x(k) + B u(k), p(k) = C x(k) with C = [1, 0, −z_c/g].

Cost (Eq. 32): J = Σ Q_e e(i)² + Δxᵀ Q_x Δx + R Δu(i)², e = p − p_ref. Its optimum (Eq. 33):

    u(k) = −G_i Σ_{i≤k} e(i) − G_x x(k) − Σ_{j=1}^{N_L} G_p(j) p_ref(k+j),

with gains from the discrete algebraic Riccati equation of the incremental system
Ã = [[1, CA], [0, A]], B̃ = [CB; B], Q̃ = diag(Q_e, Q_x) (:func:`scipy.linalg.solve_discrete_are`),
K = (R + B̃ᵀPB̃)⁻¹B̃ᵀPÃ = [G_i, G_x], G_p(j) = −(R + B̃ᵀPB̃)⁻¹ B̃ᵀ (Ã_cᵀ)^{j−1} P Ĩ,
Ã_c = Ã − B̃K, Ĩ = [1, 0, 0, 0]ᵀ, so that G_p(1) = −G_i.

Vectorised tracking: the preview term is one FFT correlation; the closed loop
w(k+1) = M w(k) + d(k) with w = [Σe(k−1), x(k)] is brought to real Schur form (M = U T Uᵀ, U
orthogonal) and solved block by block, bottom up, each 1x1 / 2x2 block a first / second-order
IIR filter run by :func:`scipy.signal.lfilter` — no Python loop over samples.

To keep the Riccati equation well conditioned at small R (1e-10 at 1 ms), it is solved in scaled
units (time in units of dt, R normalised to 1); the relative residual (~1e-10) is stored with
the gains and tested.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import scipy.fft
import scipy.linalg
import scipy.signal

__all__ = ["PreviewGains", "preview_gains", "preview_track", "preview_track_loop"]


@dataclass(frozen=True, eq=False)  # identity hash: gains are cached singletons
class PreviewGains:
    """Gains of Eq. 33 and the model they belong to.

    Attributes:
        A, B, C: (3, 3), (3,), (3,) discrete cart-table model.
        g_i: integral gain G_i.
        g_x: (3,) state gain G_x.
        g_p: (N_L,) preview gains G_p(1..N_L).
        dt: s. z_c: m. g: m/s².
        dare_residual: relative residual of the Riccati solution.
    """

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    g_i: float
    g_x: np.ndarray
    g_p: np.ndarray
    dt: float
    z_c: float
    g: float
    dare_residual: float


def cart_table(dt: float, z_c: float, g: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Discrete cart-table model (A, B, C) at period dt."""
    A = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([dt**3 / 6, dt * dt / 2, dt])
    C = np.array([1.0, 0.0, -z_c / g])
    return A, B, C


@functools.lru_cache(maxsize=32)
def preview_gains(
    dt: float, z_c: float, g: float, q_e: float, r: float, horizon_s: float
) -> PreviewGains:
    """Preview-control gains (cached: the same arguments return the same object).

    Args:
        dt: sample period, s.
        z_c: CoM height, m.
        g: gravity, m/s².
        q_e: ZMP error weight Q_e (Q_x = 0).
        r: input-increment weight R.
        horizon_s: preview horizon, s (N_L = round(horizon_s / dt)).
    """
    A, B, C = cart_table(dt, z_c, g)
    # Scaled time tau = t / dt: state [x, x', x''] in m, m/tau, m/tau²; S = diag(1, dt, dt²).
    S = np.diag([1.0, dt, dt * dt])
    As = np.linalg.solve(S, A @ S)  # = A with dt = 1
    Bs = np.linalg.solve(S, B) / dt**3  # input in m/tau³
    Cs = C @ S
    rs = r / dt**6  # R u² = R (u_s/dt³)²
    At = np.zeros((4, 4))
    At[0, 0] = 1.0
    At[0, 1:] = Cs @ As
    At[1:, 1:] = As
    Bt = np.concatenate([[Cs @ Bs], Bs])[:, None]
    # Only Q_e/R matters: normalise R to 1 (Q_e/R ~ 1e8 here); this brings the relative residual
    # from ~1e-5 (R = 1e-10 as given) to ~1e-10.
    Q = np.diag([q_e / rs, 0.0, 0.0, 0.0])
    Rm = np.eye(1)
    P = scipy.linalg.solve_discrete_are(At, Bt, Q, Rm)
    s = (Rm + Bt.T @ P @ Bt).item()
    resid = At.T @ P @ At - P - (At.T @ P @ Bt) @ (Bt.T @ P @ At) / s + Q
    dare_residual = float(np.abs(resid).max() / max(np.abs(P).max(), 1e-300))
    K = (Bt.T @ P @ At) / s  # (1, 4)
    Ac = At - Bt @ K
    nl = int(round(horizon_s / dt))
    # X_j = (Ac^T)^(j-1) P I~, j = 1..N_L, via the eigen-decomposition of Ac^T (vectorised).
    X = np.empty((nl, 4))
    x = P[:, 0].copy()
    AcT = Ac.T
    for j in range(nl):  # 4x4 matvec; gains are cached, so this runs once per setting
        X[j] = x
        x = AcT @ x
    g_p_s = -(Bt.T @ X.T).ravel() / s
    # Back to SI: u = u_s / dt³; x_s = S⁻¹ x.
    g_i = K[0, 0] / dt**3
    g_x = (K[0, 1:] @ np.linalg.inv(S)) / dt**3
    g_p = g_p_s / dt**3
    return PreviewGains(
        A=A,
        B=B,
        C=C,
        g_i=float(g_i),
        g_x=g_x,
        g_p=g_p,
        dt=dt,
        z_c=z_c,
        g=g,
        dare_residual=dare_residual,
    )


@functools.lru_cache(maxsize=64)
def _gain_spectrum(gains: PreviewGains, nfft: int) -> np.ndarray:
    return scipy.fft.rfft(gains.g_p[::-1], nfft)


def _feedforward(gains: PreviewGains, P: np.ndarray) -> np.ndarray:
    """f(k) = Σ_{j=1}^{N_L} G_p(j) p_ref(k+j) for each column of P (N, k), by one FFT;
    p_ref is held at its last value beyond the end."""
    nl = gains.g_p.size
    n = P.shape[0]
    pad = np.concatenate([P[1:], np.repeat(P[-1:], nl, axis=0)], axis=0)  # pad[k+j-1] = p(k+j)
    nfft = scipy.fft.next_fast_len(pad.shape[0] + nl - 1, real=True)
    spec = scipy.fft.rfft(pad, nfft, axis=0) * _gain_spectrum(gains, nfft)[:, None]
    full = scipy.fft.irfft(spec, nfft, axis=0)
    return full[nl - 1 : nl - 1 + n]


@functools.lru_cache(maxsize=64)
def _schur(gains: PreviewGains):
    """Closed loop w(k+1) = M w(k) + d(k), w = [Σe(k−1), x(k)], in real Schur form M = U T Uᵀ.

    The loop has a near-double pole at exp(−dt/T_c) (the LIPM's stable pole), so an eigenvector
    basis is ill-conditioned; the orthogonal Schur basis is not. Returns U, T and the blocks
    (start, size) of T's diagonal, bottom block last.
    """
    A, B, C = gains.A, gains.B, gains.C
    M = np.zeros((4, 4))
    M[0, 0] = 1.0
    M[0, 1:] = C
    M[1:, 0] = -B * gains.g_i
    M[1:, 1:] = A - np.outer(B, gains.g_i * C + gains.g_x)
    T, U = scipy.linalg.schur(M, output="real")
    blocks, i = [], 0
    while i < 4:
        size = 2 if i < 3 and abs(T[i + 1, i]) > 0.0 else 1
        blocks.append((i, size))
        i += size
    return M, U, T, tuple(blocks)


def _block_response(T: np.ndarray, i: int, size: int, x: np.ndarray) -> np.ndarray:
    """States of s(k+1) = T_b s(k) + e(k) for inputs x = [s(0); e(0..n−2)], shape (size, n, k).

    1x1: 1/(1 − λz⁻¹); 2x2: adj(I − T_b z⁻¹)/det(I − T_b z⁻¹), second-order real IIR filters.
    """
    f = scipy.signal.lfilter
    if size == 1:
        return f([1.0], [1.0, -T[i, i]], x, axis=1)
    b11, b12, b21, b22 = T[i, i], T[i, i + 1], T[i + 1, i], T[i + 1, i + 1]
    den = [1.0, -(b11 + b22), b11 * b22 - b12 * b21]
    s1 = f([1.0, -b22], den, x[0], axis=0) + f([0.0, b12], den, x[1], axis=0)
    s2 = f([0.0, b21], den, x[0], axis=0) + f([1.0, -b11], den, x[1], axis=0)
    return np.stack([s1, s2])


def preview_track(
    gains: PreviewGains, p_ref: np.ndarray, x0: np.ndarray | None = None
) -> np.ndarray:
    """Run the preview controller over whole references (vectorised).

    Args:
        gains: from :func:`preview_gains`.
        p_ref: (N,) or (N, k) ZMP references (k axes sharing the gains), m.
        x0: initial state [x, ẋ, ẍ] (shape (3,) or (3, k)); default: at rest over p_ref[0].

    Returns:
        (N, 4) or (N, 4, k): per sample the state x, ẋ, ẍ and the jerk u held after it.
    """
    p_ref = np.asarray(p_ref, dtype=float)
    single = p_ref.ndim == 1
    P = p_ref[:, None] if single else p_ref
    n, k = P.shape
    if x0 is None:
        X0 = np.zeros((3, k))
        X0[0] = P[0]
    else:
        X0 = np.asarray(x0, dtype=float).reshape(3, -1) * np.ones((1, k))
    ff = _feedforward(gains, P)  # (n, k)
    _, U, T, blocks = _schur(gains)
    # d(k) = [−p_ref(k), B (G_i p_ref(k) − ff(k))]; in Schur coordinates Uᵀ d, layout (4, n, k).
    drive = gains.g_i * P - ff
    E = np.multiply.outer(-U[0], P) + np.multiply.outer(U[1:].T @ gains.B, drive)
    zeta0 = U.T @ np.concatenate([np.zeros((1, k)), X0], axis=0)  # (4, k)
    zeta = np.empty((4, n, k))
    for i, size in reversed(blocks):  # back-substitution: lower blocks drive upper ones
        j = i + size
        e = E[i:j]
        if j < 4:
            e = e + (T[i:j, j:] @ zeta[j:].reshape(4 - j, -1)).reshape(size, n, k)
        x = np.concatenate([zeta0[i:j, None, :], e[:, :-1]], axis=1)
        zeta[i:j] = _block_response(T, i, size, x)
    w = (U @ zeta.reshape(4, -1)).reshape(4, n, k)
    integ = w[0] + np.tensordot(gains.C, w[1:], axes=(0, 0)) - P  # Σ e up to k
    u = -gains.g_i * integ - np.tensordot(gains.g_x, w[1:], axes=(0, 0)) - ff
    out = np.concatenate([w[1:], u[None]], axis=0).transpose(1, 0, 2)  # (n, 4, k)
    return out[:, :, 0] if single else out


def preview_track_loop(
    gains: PreviewGains, p_ref: np.ndarray, x0: np.ndarray | None = None
) -> np.ndarray:
    """Reference implementation of Eq. 33 as a plain loop (for tests), same output."""
    p_ref = np.asarray(p_ref, dtype=float)
    n = p_ref.size
    nl = gains.g_p.size
    x = np.array([p_ref[0], 0.0, 0.0]) if x0 is None else np.asarray(x0, dtype=float).copy()
    pad = np.concatenate([p_ref, np.full(nl, p_ref[-1])])
    out = np.empty((n, 4))
    integ = 0.0
    for k in range(n):
        integ += gains.C @ x - p_ref[k]
        u = -gains.g_i * integ - gains.g_x @ x - gains.g_p @ pad[k + 1 : k + 1 + nl]
        out[k, :3] = x
        out[k, 3] = u
        x = gains.A @ x + gains.B * u
    return out
