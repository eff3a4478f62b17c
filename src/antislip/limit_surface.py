"""The coupled friction limit of a flat sole: the limit surface (beyond Sec. 3.1 of the paper).

Zhao & Gao 2019 bound the support foot's yaw friction moment by T_fcri = mu N rbar (Eq. 10,
:mod:`antislip.friction`), as if the sole carried no tangential force. A Coulomb sole that also
transmits a tangential force f_t has less yaw friction left; this module gives the exact coupled
limit (the *limit surface* of Goyal, Ruina & Papadopoulos 1991), its ellipsoidal approximation
(Howe & Cutkosky 1996) and the yaw bound of the contact wrench cone of a rectangle (Caron, Pham &
Nakamura 2015).

Model and frame
---------------
A sole is a set of contact points r_i (sole frame: origin at the sole centre / ankle, x forward,
z up; (n, 2) array, m) with normal loads N_i >= 0 (N), total N = sum N_i. Each point carries a
friction force f_i (N, horizontal) with |f_i| <= mu N_i. The friction wrench of the sole about its
origin is

    F = sum_i f_i,    tau = sum_i (r_i x f_i)_z = sum_i (x_i f_iy - y_i f_ix)        (N, N m).

The set W of wrenches (F, tau) static friction can give is convex (a Minkowski sum of discs mapped
linearly) and symmetric, W = -W, so the wrench the sole can *hold* (an applied one balanced by
friction) is the same set. Its support function in the direction (v, omega) is

    h(v, omega) = max_{(F, tau) in W} (v . F + omega tau) = sum_i mu N_i |v + omega z x r_i|,

the dissipation of the rigid sliding twist (v, omega): point r_i moves with velocity
v + omega z x r_i. For omega = 1 that twist is a rotation about the centre c with v = -z x c,
and |v + z x r_i| = |r_i - c|.

The dual form (what :func:`yaw_limit` computes)
-----------------------------------------------
For a tangential force f_t in the interior of the friction disc (|f_t| < mu N) the largest yaw
moment held together with it is the support function minimised over the twists with omega = 1
(convex duality: tau_max = min_v [h(v, 1) - v . f_t]); with v = -z x c, v . f_t = -(c x f_t)_z:

    tau_max(f_t) = min_c  g(c),   g(c) = sum_i mu N_i |r_i - c| + (c x f_t)_z
                                       = sum_i mu N_i |r_i - c| + c_x f_y - c_y f_x,

and, W being symmetric, tau_min(f_t) = -tau_max(-f_t). The minimiser c* is the centre the sole
starts to rotate about at breakaway (counter-clockwise for tau_max). g is convex, piecewise smooth
(a kink at every contact point) and coercive while |f_t| < mu N (g ~ (mu N - |f_t|)|c| far out),
so the minimum exists; it is found by checking the optimality condition at every contact point
(0 in the subdifferential: |sum_{i != k} mu N_i (r_k - r_i)/|r_k - r_i| + (f_y, -f_x)| <= mu N_k)
and, where no contact point is optimal, by damped Newton iterations in the smooth region. A root
search on grad g = 0 would fail exactly when the centre lands on a contact point, the common case
of a pad grid at small f_t. At f_t = 0 on a sole symmetric about its origin, c* = 0 and
tau_max = mu sum_i N_i |r_i| = mu N rbar under uniform pressure (Eq. 10).

At |f_t| = mu N every point's force is mu N_i f_t / |f_t| (the sole slides), the only moment is
tau = (r_cop x f_t)_z (r_cop the centre of pressure): the set of yaw moments is one point, no yaw
friction is left. Beyond mu N the sole slides: :func:`yaw_limit` raises
:class:`~antislip.errors.SoleSlides`, :func:`limit_surface` returns NaN.

Units: m, N, N m; mu dimensionless. All functions are vectorised over the tangential forces.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numba
import numpy as np

from .errors import ConfigError, SoleSlides

__all__ = [
    "SoleQuadrature",
    "YawLimit",
    "coupled_yaw_ratio",
    "ellipse_accuracy",
    "ellipse_yaw_moment",
    "limit_surface",
    "max_yaw_moment",
    "pad_layout",
    "polygon_pad_layout",
    "polygon_sole",
    "pressure_loads",
    "rectangle_sole",
    "simpson_weights_1d",
    "sole_quadrature",
    "wrench_cone_yaw_bounds",
    "yaw_limit",
]

Pressure = Literal["uniform", "linear"]

GRAD_TOL = 1e-12  # Newton stops at |grad g| <= GRAD_TOL * mu N (N)
MAX_NEWTON = 100  # Newton iterations
MAX_HALVINGS = 60  # backtracking steps per Newton iteration
ARMIJO = 1e-4  # sufficient decrease of the line search
SLIDE_RTOL = 1e-12  # |f_t| within this fraction of mu N counts as "on the friction circle"
COP_TOL = 1e-9  # m, residual of the centre of pressure of a clipped linear pressure


# --------------------------------------------------------------------------- the sole's points


def simpson_weights_1d(n: int) -> np.ndarray:
    """Quadrature weights on ``n`` equally spaced nodes covering [-1/2, 1/2], summing to 1.

    Composite Simpson (1, 4, 2, 4, ..., 4, 1) for odd ``n >= 3``; trapezoid
    (1, 2, ..., 2, 1) for even ``n``; ``[1]`` for ``n = 1``.
    """
    if n < 1:
        raise ValueError("n must be >= 1")
    if n == 1:
        return np.ones(1)
    w = np.ones(n)
    if n % 2 == 1:
        w[1:-1:2] = 4.0
        w[2:-1:2] = 2.0
    else:
        w[1:-1] = 2.0
    return w / w.sum()


def pad_layout(
    sole_length: float, sole_width: float, nx: int = 5, ny: int = 5
) -> tuple[np.ndarray, np.ndarray]:
    """Pad positions and load weights on a sole centred on the foot-frame origin.

    The ``nx x ny`` pads lie on an equally spaced grid that reaches the sole
    edges (``x`` in ``[-L/2, L/2]``, ``y`` in ``[-W/2, W/2]``).  The weights are
    the tensor product of :func:`simpson_weights_1d`; they sum to 1 and are the
    fraction of the normal load each pad carries under a centred load (the pad
    stiffness is made proportional to them).  With these weights
    ``sum_i w_i |p_i|`` approximates the mean radius ``rbar`` (5 x 5 on
    0.25 x 0.15 m: 1.0063 rbar).

    Args:
        sole_length: sole length along foot x (m).
        sole_width: sole width along foot y (m).
        nx, ny: number of pads along x and y (odd numbers use Simpson's rule).

    Returns:
        ``(xy, w)``: pad positions ``(nx*ny, 2)`` in m, x-major order
        (``i = ix * ny + iy``), and weights ``(nx*ny,)`` summing to 1.
    """
    if nx < 1 or ny < 1:
        raise ValueError("nx and ny must be >= 1")
    xs = np.linspace(-sole_length / 2, sole_length / 2, nx) if nx > 1 else np.zeros(1)
    ys = np.linspace(-sole_width / 2, sole_width / 2, ny) if ny > 1 else np.zeros(1)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    w = np.outer(simpson_weights_1d(nx), simpson_weights_1d(ny)).ravel()
    return xy, w / w.sum()


def polygon_pad_layout(
    polygon: np.ndarray, nx: int = 5, ny: int = 5
) -> tuple[np.ndarray, np.ndarray]:
    """Pad positions and weights on a convex sole polygon (foot frame, m, counter-clockwise).

    The :func:`pad_layout` grid of the polygon's bounding box (Simpson weights), with every
    node outside the polygon moved to its nearest point on the polygon's boundary, weight kept:
    the pads still reach the sole's extremes, and a polygon that fills its box (a rectangle)
    gives exactly :func:`pad_layout`. Moving a node changes ``sum_i w_i |p_i|`` a little against
    the polygon's own mean radius; :func:`antislip.friction.mean_radius_polygon` states that of
    the polygon (``antislip robot`` prints both).
    """
    poly = np.asarray(polygon, dtype=float)
    lo, hi = poly.min(axis=0), poly.max(axis=0)
    xy, w = pad_layout(float(hi[0] - lo[0]), float(hi[1] - lo[1]), nx, ny)
    xy = xy + (lo + hi) / 2
    return np.array([_into_polygon(p, poly) for p in xy]), w


def _into_polygon(p: np.ndarray, poly: np.ndarray) -> np.ndarray:
    """``p`` if inside the convex ccw polygon (1 µm tolerance), else its nearest boundary point."""
    a, b = poly, np.roll(poly, -1, axis=0)
    e = b - a
    cross = e[:, 0] * (p[1] - a[:, 1]) - e[:, 1] * (p[0] - a[:, 0])
    if np.all(cross >= -1e-6 * np.linalg.norm(e, axis=1)):
        return p
    t = np.clip(np.einsum("ij,ij->i", p - a, e) / np.einsum("ij,ij->i", e, e), 0.0, 1.0)
    near = a + t[:, None] * e
    return near[int(np.argmin(np.linalg.norm(near - p, axis=1)))]


def _positive(key: str, value: float) -> float:
    v = float(value)
    if not np.isfinite(v) or v <= 0.0:
        raise ConfigError(key, value, "must be a finite number > 0")
    return v


def _count(key: str, value: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < 1:
        raise ConfigError(key, value, "must be a whole number >= 1")
    return int(value)


def pressure_loads(
    points: np.ndarray,
    weights: np.ndarray,
    normal_n: float,
    pressure: Pressure = "uniform",
    cop_m: Sequence[float] | None = None,
) -> np.ndarray:
    """Normal loads N_i (N) of quadrature points under a pressure distribution, sum N_i = N.

    ``uniform``: N_i = N w_i / sum w. ``linear``: the pressure of a rigid foot on an elastic
    sole (Winkler foundation, like the sprung pads of :mod:`antislip.sim.contact`),

        p(r) ∝ max(0, 1 + a . (r - r_c)),    r_c = sum w_i r_i / sum w_i  (area centroid),

    normalised to N, with the gradient a (1/m) chosen so the centre of pressure
    sum N_i r_i / N equals ``cop_m``. While the unclipped plane stays >= 0 on the sole
    (the CoP within the sole's kern, e.g. the middle third along an axis of a rectangle) a is
    linear in the CoP, a = J^-1 (cop - r_c) with J = sum w (r - r_c)(r - r_c)^T / sum w. A CoP
    further out makes the plane negative on the far side: that part of the sole lifts off
    (p = 0 there), the pressure stays linear on the part in contact, and a is solved for
    so that the clipped distribution still has the requested CoP; the contact
    area shrinks towards the sole's edge as the CoP approaches it. A CoP on or outside the
    sole's support (the convex hull of its points) raises :class:`ConfigError`.

    The plane is found as the minimiser of the convex, once differentiable

        F(q) = 1/2 sum_i w_i max(0, q . x_i)² - q . (1, cop - r_c),   x_i = (1, r_i - r_c),

    whose gradient vanishes exactly when the loads w_i max(0, q . x_i) sum to 1 and have their
    centre at the CoP (the equilibrium of a rigid foot on unilateral springs of stiffness w_i,
    which is what the pads of :mod:`antislip.sim.contact` are); F is bounded below iff the CoP
    is inside the support. Semismooth Newton with backtracking.

    Args:
        points: (n, 2) quadrature points, sole frame, m.
        weights: (n,) quadrature weights (areas or fractions), > = 0.
        normal_n: N, total normal load, N (> 0).
        pressure: ``"uniform"`` or ``"linear"``.
        cop_m: (2,) centre of pressure, sole frame, m (``linear`` only; default the centroid,
            which gives the uniform loads).
    """
    r = _points(points)
    w = np.asarray(weights, dtype=float)
    if w.shape != (len(r),) or not np.all(np.isfinite(w)) or np.any(w < 0) or w.sum() <= 0:
        raise ConfigError("weights", weights, f"must be ({len(r)},) finite, >= 0, sum > 0")
    n_total = _positive("normal_n", normal_n)
    if pressure == "uniform":
        if cop_m is not None:
            raise ConfigError("cop_m", cop_m, "only with pressure='linear'")
        return n_total * w / w.sum()
    if pressure != "linear":
        raise ConfigError("pressure", pressure, "must be 'uniform' or 'linear'")
    centroid = w @ r / w.sum()
    cop = centroid if cop_m is None else np.asarray(cop_m, dtype=float)
    if cop.shape != (2,) or not np.all(np.isfinite(cop)):
        raise ConfigError("cop_m", cop_m, "must be a finite (x, y) pair, m")
    if not _strictly_inside_hull(cop, r):
        raise ConfigError("cop_m", cop_m, "must lie strictly inside the sole's support polygon")
    scale = float(np.ptp(r, axis=0).max())
    x = np.column_stack([np.ones(len(r)), (r - centroid) / scale])  # (1, r - r_c) per point
    target = np.concatenate([[1.0], (cop - centroid) / scale])
    q = np.array([1.0, 0.0, 0.0]) / w.sum()
    for _ in range(MAX_NEWTON):  # semismooth Newton on the convex F(q) (docstring)
        p = np.maximum(0.0, x @ q)
        grad = x.T @ (w * p) - target
        if np.linalg.norm(grad) <= 1e-13:
            break
        on = p > 0
        hess = (x[on] * w[on, None]).T @ x[on]
        step = -np.linalg.lstsq(hess, grad, rcond=None)[0]
        f0 = 0.5 * w @ p**2 - target @ q
        t = 1.0
        while t > 1e-12:
            qt = q + t * step
            if (
                0.5 * w @ np.maximum(0.0, x @ qt) ** 2 - target @ qt
                <= f0 + ARMIJO * t * grad @ step
            ):
                break
            t *= 0.5
        q = q + t * step
    p = w * np.maximum(0.0, x @ q)
    if np.linalg.norm(p @ r / p.sum() - cop) > COP_TOL:
        raise ConfigError("cop_m", cop_m, "no linear pressure on the sole has this CoP")
    return n_total * p / p.sum()


def _strictly_inside_hull(c: np.ndarray, r: np.ndarray) -> bool:
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = ConvexHull(r)
    except (QhullError, ValueError):  # collinear points: no interior
        return False
    scale = float(np.ptp(r, axis=0).max())
    return bool(np.all(hull.equations[:, :2] @ c + hull.equations[:, 2] < -1e-9 * scale))


def rectangle_sole(
    length_m: float,
    width_m: float,
    normal_n: float,
    *,
    nx: int = 41,
    ny: int = 41,
    pressure: Pressure = "uniform",
    cop_m: Sequence[float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Contact points and loads of a ``length_m`` x ``width_m`` rectangle centred on the origin.

    The points are :func:`pad_layout`'s ``nx x ny`` Simpson grid reaching the edges (5 x 5 is the
    simulated pad sole), the loads :func:`pressure_loads` of its weights.

    Returns:
        ``(points, loads)``: (nx*ny, 2) m and (nx*ny,) N.
    """
    length, width = _positive("length_m", length_m), _positive("width_m", width_m)
    xy, w = pad_layout(length, width, _count("nx", nx), _count("ny", ny))
    return xy, pressure_loads(xy, w, normal_n, pressure, cop_m)


def polygon_sole(
    vertices_m: np.ndarray,
    normal_n: float,
    *,
    subdivisions: int = 24,
    pressure: Pressure = "uniform",
    cop_m: Sequence[float] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Contact points and loads of a convex sole polygon (sole frame, counter-clockwise, m).

    The polygon is fanned into triangles from its vertex mean, each triangle cut into
    ``subdivisions²`` similar sub-triangles, and each sub-triangle's centroid carries its area
    (the centroid rule: exact for linear integrands, O(h²) otherwise).

    Returns:
        ``(points, loads)``: (k, 2) m and (k,) N.
    """
    v = np.asarray(vertices_m, dtype=float)
    if v.ndim != 2 or v.shape[1] != 2 or len(v) < 3 or not np.all(np.isfinite(v)):
        raise ConfigError("vertices_m", vertices_m, "must be a finite (n >= 3, 2) array, m")
    e = np.roll(v, -1, axis=0) - v
    turn = e[:, 0] * np.roll(e, -1, axis=0)[:, 1] - e[:, 1] * np.roll(e, -1, axis=0)[:, 0]
    if np.any(turn <= 0):
        raise ConfigError("vertices_m", vertices_m, "must be convex and counter-clockwise")
    m = _count("subdivisions", subdivisions)
    # sub-triangles of the unit triangle in barycentric (i, j) steps: up and down ones
    i, j = np.meshgrid(np.arange(m), np.arange(m), indexing="ij")
    up = (i + j) <= m - 1
    down = (i + j) <= m - 2
    bary = np.concatenate(
        [
            np.column_stack([i[up] + 1 / 3, j[up] + 1 / 3]),
            np.column_stack([i[down] + 2 / 3, j[down] + 2 / 3]),
        ]
    ) / float(m)
    o = v.mean(axis=0)
    pts, area = [], []
    for a, b in zip(v, np.roll(v, -1, axis=0)):
        pts.append(o + bary[:, :1] * (a - o) + bary[:, 1:] * (b - o))
        tri = 0.5 * float((a - o)[0] * (b - o)[1] - (a - o)[1] * (b - o)[0])
        area.append(np.full(len(bary), tri / m**2))
    xy, w = np.concatenate(pts), np.concatenate(area)
    return xy, pressure_loads(xy, w, normal_n, pressure, cop_m)


# --------------------------------------------------------------------------- the exact surface


@dataclass(frozen=True)
class YawLimit:
    """The yaw moments a sole can hold together with given tangential forces.

    Attributes:
        f_t_n: (m, 2) tangential forces, sole frame, N.
        tau_max_nm: (m,) largest yaw moment about the sole origin held with f_t, N m.
        tau_min_nm: (m,) smallest (most negative) one, N m; -tau_max(-f_t).
        centre_max_m: (m, 2) rotation centre c* of the breakaway at tau_max (counter-clockwise
            rotation), sole frame, m.
        centre_min_m: (m, 2) that at tau_min (clockwise).
    """

    f_t_n: np.ndarray
    tau_max_nm: np.ndarray
    tau_min_nm: np.ndarray
    centre_max_m: np.ndarray
    centre_min_m: np.ndarray

    @property
    def max_abs_nm(self) -> np.ndarray:
        """(m,) largest |tau_z| held with f_t: max(|tau_min|, |tau_max|), N m."""
        return np.maximum(np.abs(self.tau_min_nm), np.abs(self.tau_max_nm))


def _points(points: np.ndarray) -> np.ndarray:
    r = np.asarray(points, dtype=float)
    if r.ndim != 2 or r.shape[1] != 2 or len(r) < 1 or not np.all(np.isfinite(r)):
        raise ConfigError("points", points, "must be a finite (n >= 1, 2) array, m")
    return r


def _sole(points: np.ndarray, loads: np.ndarray, mu: float) -> tuple[np.ndarray, np.ndarray]:
    """Validated (points, mu N_i) of the loaded points, coincident points merged."""
    r = _points(points)
    n = np.asarray(loads, dtype=float)
    if n.shape != (len(r),) or not np.all(np.isfinite(n)) or np.any(n < 0) or n.sum() <= 0:
        raise ConfigError("loads", loads, f"must be ({len(r)},) finite, >= 0, with sum > 0 N")
    mu_v = _positive("mu", mu)
    keep = n > 0
    r, n = r[keep], n[keep]
    uniq, inv = np.unique(r, axis=0, return_inverse=True)
    return uniq, mu_v * np.bincount(inv.ravel(), weights=n, minlength=len(uniq))


def _forces(f_t: np.ndarray | Sequence[float]) -> tuple[np.ndarray, bool]:
    f = np.asarray(f_t, dtype=float)
    single = f.ndim == 1
    f2 = np.atleast_2d(f)
    if f2.ndim != 2 or f2.shape[1] != 2 or not np.all(np.isfinite(f2)):
        raise ConfigError("f_t", f_t, "must be a finite (2,) or (m, 2) array, N")
    return f2, single


def _g(c: np.ndarray, r: np.ndarray, w: np.ndarray, b: np.ndarray) -> np.ndarray:
    """g(c) = sum_i w_i |r_i - c| + b . c for (m, 2) centres and (m, 2) b = (f_y, -f_x)."""
    dist = np.hypot(c[:, 0:1] - r[None, :, 0], c[:, 1:2] - r[None, :, 1])
    return dist @ w + np.einsum("ij,ij->i", b, c)


def _point_terms(r: np.ndarray, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """At each contact point k: G_k = sum_{i != k} w_i (r_k - r_i)/|r_k - r_i| ((n, 2), N) and
    sum_i w_i |r_k - r_i| ((n,), N m), in chunks of rows (temporaries about 8 MB)."""
    n = len(r)
    g_pts, g0 = np.empty((n, 2)), np.empty(n)
    step = max(1, int(2**20 // n))
    for k0 in range(0, n, step):
        rk = r[k0 : k0 + step]
        dx = rk[:, 0:1] - r[None, :, 0]
        dy = rk[:, 1:2] - r[None, :, 1]
        dist = np.hypot(dx, dy)
        g0[k0 : k0 + step] = dist @ w
        inv = np.divide(w[None, :], dist, out=np.zeros_like(dist), where=dist > 0)
        g_pts[k0 : k0 + step] = np.column_stack([(inv * dx).sum(axis=1), (inv * dy).sum(axis=1)])
    return g_pts, g0


def _min_g(
    r: np.ndarray, w: np.ndarray, b: np.ndarray, terms: tuple[np.ndarray, np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """min_c g(c) and argmin, vectorised over the rows of b (requires |b| < sum w)."""
    g_pts, g0 = terms
    m = len(b)
    # 1. a contact point k is optimal iff |G_k + b| <= w_k (0 in the subdifferential)
    resid = np.hypot(g_pts[None, :, 0] + b[:, 0:1], g_pts[None, :, 1] + b[:, 1:2]) - w[None, :]
    at_point = resid <= 0.0
    found = at_point.any(axis=1)
    c = np.empty((m, 2))
    c[found] = r[np.argmax(at_point[found], axis=1)]
    # 2. elsewhere: damped Newton from the best contact point, pushed off it along -subgradient
    todo = np.flatnonzero(~found)
    if len(todo):
        bt = b[todo]
        k = np.argmin(g0[None, :] + bt @ r.T, axis=1)  # the contact point of least g
        sub = g_pts[k] + bt
        scale = float(np.ptp(r, axis=0).max()) if len(r) > 1 else 1.0
        x = r[k] - sub / np.linalg.norm(sub, axis=1, keepdims=True) * (1e-3 * scale)
        c[todo] = _newton(x, r, w, bt, scale)
    return _g(c, r, w, b), c


def _chunked_min_g(
    r: np.ndarray, w: np.ndarray, b: np.ndarray, terms
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_min_g` over chunks of b, each chunk's (m, n) temporaries about 8 MB."""
    step = max(1, int(2**20 // max(len(r), 1)))
    parts = [_min_g(r, w, b[i : i + step], terms) for i in range(0, len(b), step)]
    return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])


def _newton(x: np.ndarray, r: np.ndarray, w: np.ndarray, b: np.ndarray, scale: float):
    """Damped Newton with Armijo backtracking on the smooth part of g, for each row of x."""
    tol = GRAD_TOL * float(w.sum())
    active = np.ones(len(x), dtype=bool)
    gx = _g(x, r, w, b)
    for _ in range(MAX_NEWTON):
        idx = np.flatnonzero(active)
        if not len(idx):
            break
        xa, ba = x[idx], b[idx]
        dx = xa[:, 0:1] - r[None, :, 0]  # (k, n)
        dy = xa[:, 1:2] - r[None, :, 1]
        dn = np.maximum(np.hypot(dx, dy), 1e-300)
        ux, uy = dx / dn, dy / dn
        grad = np.column_stack([ux @ w, uy @ w]) + ba
        gnorm = np.linalg.norm(grad, axis=1)
        conv = gnorm <= tol
        active[idx[conv]] = False
        keep = ~conv
        idx, xa, grad = idx[keep], xa[keep], grad[keep]
        if not len(idx):
            break
        a = w[None, :] / dn[keep]  # H = sum_i w_i (I - u_i u_i^T) / |c - r_i|
        ux, uy = ux[keep], uy[keep]
        reg = 1e-12 * float(w.sum()) / scale  # collinear soles: keep H invertible
        hxx = (a * (1.0 - ux * ux)).sum(axis=1) + reg
        hyy = (a * (1.0 - uy * uy)).sum(axis=1) + reg
        hxy = -(a * ux * uy).sum(axis=1)
        det = hxx * hyy - hxy * hxy
        step = (
            -np.column_stack(
                [hyy * grad[:, 0] - hxy * grad[:, 1], hxx * grad[:, 1] - hxy * grad[:, 0]]
            )
            / det[:, None]
        )
        t = np.ones(len(idx))
        g0 = gx[idx]
        slope = np.einsum("ij,ij->i", grad, step)
        pending = np.ones(len(idx), dtype=bool)
        g_new = g0.copy()
        for _ in range(MAX_HALVINGS):
            p = np.flatnonzero(pending)
            if not len(p):
                break
            trial = xa[p] + t[p, None] * step[p]
            gt = _g(trial, r, w, b[idx[p]])
            ok = gt <= g0[p] + ARMIJO * t[p] * slope[p]
            g_new[p[ok]] = gt[ok]
            pending[p[ok]] = False
            t[p[~ok]] *= 0.5
        stuck = pending | (t * np.linalg.norm(step, axis=1) <= 1e-15 * scale)
        moved = ~pending
        x[idx[moved]] = xa[moved] + t[moved, None] * step[moved]
        gx[idx[moved]] = g_new[moved]
        active[idx[stuck]] = False
    return x


def yaw_limit(
    points: np.ndarray, loads: np.ndarray, mu: float, f_t: np.ndarray | Sequence[float]
) -> YawLimit:
    """The yaw moments (about the sole origin) a Coulomb sole holds with tangential forces f_t.

    tau_max(f_t) = min_c [ sum_i mu N_i |r_i - c| + c_x f_y - c_y f_x ] and
    tau_min(f_t) = -tau_max(-f_t) (the module docstring derives it), vectorised over f_t.

    Args:
        points: (n, 2) contact points r_i, sole frame, m.
        loads: (n,) normal loads N_i >= 0, N.
        mu: friction coefficient (> 0).
        f_t: (2,) or (m, 2) tangential forces (f_x, f_y) the sole transmits, sole frame, N.

    Raises:
        SoleSlides: some |f_t| exceeds mu N (no static friction at all).
        ConfigError: malformed points, loads, mu or f_t.
    """
    r, w = _sole(points, loads, mu)
    f, _ = _forces(f_t)
    mu_n = float(w.sum())
    mag = np.linalg.norm(f, axis=1)
    if np.any(mag > mu_n * (1.0 + SLIDE_RTOL)):
        raise SoleSlides(float(mag.max()), mu_n)
    return _yaw_limit(r, w, f)


def _yaw_limit(r: np.ndarray, w: np.ndarray, f: np.ndarray) -> YawLimit:
    mu_n = float(w.sum())
    mag = np.linalg.norm(f, axis=1)
    edge = mag >= mu_n * (1.0 - SLIDE_RTOL)
    tau_max, tau_min = np.empty(len(f)), np.empty(len(f))
    c_max, c_min = np.full((len(f), 2), np.nan), np.full((len(f), 2), np.nan)
    inner = np.flatnonzero(~edge)
    if len(inner):
        fi = f[inner]
        b = np.column_stack([fi[:, 1], -fi[:, 0]])
        terms = _point_terms(r, w)
        vmax, cmax = _chunked_min_g(r, w, b, terms)
        vmin, cmin = _chunked_min_g(r, w, -b, terms)
        tau_max[inner], c_max[inner] = vmax, cmax
        tau_min[inner], c_min[inner] = -vmin, cmin
    if np.any(edge):  # on the friction circle: every f_i = mu N_i f_t/|f_t|, one moment
        cop = w @ r / mu_n
        fe = f[edge] * (mu_n / mag[edge])[:, None]
        tau = cop[0] * fe[:, 1] - cop[1] * fe[:, 0]
        tau_max[edge], tau_min[edge] = tau, tau
    return YawLimit(f.copy(), tau_max, tau_min, c_max, c_min)


def max_yaw_moment(
    points: np.ndarray, loads: np.ndarray, mu: float, f_t: np.ndarray | Sequence[float]
) -> float | np.ndarray:
    """Largest |tau_z| (N m, about the sole origin) static friction holds together with f_t (N).

    max(|tau_min|, |tau_max|) of :func:`yaw_limit`; a float for one f_t of shape (2,), an (m,)
    array for (m, 2). At f_t = 0 under uniform pressure on a centred sole it is mu N rbar.

    Raises:
        SoleSlides: |f_t| > mu N.
    """
    single = np.asarray(f_t).ndim == 1
    out = yaw_limit(points, loads, mu, f_t).max_abs_nm
    return float(out[0]) if single else out


def limit_surface(
    points: np.ndarray, loads: np.ndarray, mu: float, fx_n: np.ndarray, fy_n: np.ndarray
) -> np.ndarray:
    """tau_max (N m) over a grid of tangential forces, NaN where |f_t| > mu N (the sole slides).

    Args:
        points, loads, mu: the sole, as in :func:`yaw_limit`.
        fx_n, fy_n: broadcastable arrays of f_x and f_y, N (e.g. from ``np.meshgrid``).

    Returns:
        tau_max of the broadcast shape; -tau_max(-f) is the lower sheet of the surface.
    """
    r, w = _sole(points, loads, mu)
    fx, fy = np.broadcast_arrays(np.asarray(fx_n, dtype=float), np.asarray(fy_n, dtype=float))
    f = np.column_stack([fx.ravel(), fy.ravel()])
    if not np.all(np.isfinite(f)):
        raise ConfigError("fx_n/fy_n", "non-finite", "must be finite, N")
    out = np.full(len(f), np.nan)
    ok = np.linalg.norm(f, axis=1) <= float(w.sum()) * (1.0 + SLIDE_RTOL)
    if np.any(ok):
        out[ok] = _yaw_limit(r, w, f[ok]).tau_max_nm
    return out.reshape(fx.shape)


# --------------------------------------------------------------------------- the approximations


def ellipse_yaw_moment(
    tau0_nm: float, mu_n: float, f_t: np.ndarray | Sequence[float]
) -> np.ndarray | float:
    """The ellipsoidal limit surface (Howe & Cutkosky 1996): largest |tau| with f_t, N m.

        (|f_t| / (mu N))² + (tau / tau_max0)² <= 1   =>   tau = tau_max0 sqrt(1 - (|f_t|/(mu N))²),

    tau_max0 = ``tau0_nm`` the f_t = 0 value (e.g. mu N rbar), ``mu_n`` = mu N (N); NaN where
    |f_t| > mu N. f_t: (2,) or (m, 2), N.
    """
    tau0, mun = _positive("tau0_nm", tau0_nm), _positive("mu_n", mu_n)
    f, single = _forces(f_t)
    s = np.linalg.norm(f, axis=1) / mun
    out = np.where(s <= 1.0, tau0 * np.sqrt(np.clip(1.0 - s * s, 0.0, None)), np.nan)
    return float(out[0]) if single else out


def ellipse_accuracy(
    points: np.ndarray,
    loads: np.ndarray,
    mu: float,
    *,
    n_directions: int = 36,
    fractions: Sequence[float] = tuple(np.linspace(0.05, 0.95, 19)),
) -> dict[str, float]:
    """How far the ellipse of :func:`ellipse_yaw_moment` is from the exact surface.

    Over f_t = s mu N (cos th, sin th) for the given fractions s and ``n_directions`` angles th,
    the relative error (tau_ellipse - tau_exact) / tau_exact of max |tau|, with tau_max0 the
    exact f_t = 0 value.

    Returns:
        ``max_over``, ``max_under`` (>= 0, fractions), ``rms`` and the angle ``worst_theta_rad``
        and fraction ``worst_fraction`` of the largest |error|.
    """
    r, w = _sole(points, loads, mu)
    mu_n = float(w.sum())
    th = np.linspace(0.0, 2 * np.pi, _count("n_directions", n_directions), endpoint=False)
    s = np.asarray(fractions, dtype=float)
    if s.ndim != 1 or not len(s) or np.any(s < 0) or np.any(s >= 1):
        raise ConfigError("fractions", fractions, "must be a non-empty list in [0, 1)")
    ss, tt = np.meshgrid(s, th, indexing="ij")
    f = mu_n * np.column_stack([(ss * np.cos(tt)).ravel(), (ss * np.sin(tt)).ravel()])
    exact = _yaw_limit(r, w, f).max_abs_nm
    tau0 = float(_yaw_limit(r, w, np.zeros((1, 2))).max_abs_nm[0])
    ell = np.asarray(ellipse_yaw_moment(tau0, mu_n, f))
    err = (ell - exact) / exact
    worst = int(np.argmax(np.abs(err)))
    return {
        "max_over": float(max(err.max(), 0.0)),
        "max_under": float(max(-err.min(), 0.0)),
        "rms": float(np.sqrt(np.mean(err**2))),
        "worst_theta_rad": float(tt.ravel()[worst]),
        "worst_fraction": float(ss.ravel()[worst]),
    }


def wrench_cone_yaw_bounds(
    half_length_x_m: float,
    half_width_y_m: float,
    mu: float,
    f_z_n: np.ndarray | float,
    f_x_n: np.ndarray | float = 0.0,
    f_y_n: np.ndarray | float = 0.0,
    tau_x_nm: np.ndarray | float = 0.0,
    tau_y_nm: np.ndarray | float = 0.0,
) -> tuple[np.ndarray, np.ndarray]:
    """Yaw bounds (tau_min, tau_max) of the contact wrench cone of a rectangle, N m.

    Caron, Pham & Nakamura 2015 (Stability of surface contacts for humanoid robots, ICRA), the
    rectangle's CWC as the span of its four vertices (±X, ±Y) with *pyramidal* friction cones
    |f_ix| <= mu f_iz, |f_iy| <= mu f_iz; its yaw rows read

        tau_min = -mu (X + Y) f_z + |Y f_x - mu tau_x| + |X f_y - mu tau_y|,
        tau_max = +mu (X + Y) f_z - |Y f_x + mu tau_x| - |X f_y + mu tau_y|,

    with the contact wrench (f, tau) the floor exerts on the foot, about the sole centre
    (sole frame: CoP = (-tau_y, tau_x) / f_z). With the CoP at the centre (tau_x = tau_y = 0):
    tau_max = mu (X + Y) f_z - Y |f_x| - X |f_y|, i.e. mu (X + Y) N at f_t = 0, 2.57 mu N rbar
    for 0.25 m x 0.15 m: the vertex model puts the whole load on the corners, and the pyramid
    lets each corner carry sqrt(2) mu f_iz, so it is no yaw bound of a flat Coulomb sole (the
    exact one is mu N rbar). The bounds are NaN where the wrench breaks the cone's other rows
    (|f_x|, |f_y| <= mu f_z, |tau_x| <= Y f_z, |tau_y| <= X f_z); all arguments broadcast.
    """
    x, y, m = (
        _positive("half_length_x_m", half_length_x_m),
        _positive("half_width_y_m", half_width_y_m),
        _positive("mu", mu),
    )
    fz, fx, fy, tx, ty = np.broadcast_arrays(
        *(np.asarray(a, dtype=float) for a in (f_z_n, f_x_n, f_y_n, tau_x_nm, tau_y_nm))
    )
    lo = -m * (x + y) * fz + np.abs(y * fx - m * tx) + np.abs(x * fy - m * ty)
    hi = m * (x + y) * fz - np.abs(y * fx + m * tx) - np.abs(x * fy + m * ty)
    tol = 1e-12 * np.maximum(np.abs(fz), 1.0)
    ok = (
        (fz >= 0)
        & (np.abs(fx) <= m * fz + tol)
        & (np.abs(fy) <= m * fz + tol)
        & (np.abs(tx) <= y * fz + tol)
        & (np.abs(ty) <= x * fz + tol)
        & (lo <= hi + tol)
    )
    return np.where(ok, lo, np.nan), np.where(ok, hi, np.nan)


# --------------------------------------------------------------------------- for the planner


@dataclass(frozen=True, eq=False)
class SoleQuadrature:
    """A sole's quadrature points for :func:`coupled_yaw_ratio` (built by :func:`sole_quadrature`).

    Attributes:
        points: (n, 2) sole frame (origin at the ankle), m.
        weights: (n,) normalised to sum 1 (uniform pressure).
        dist: (n, n) |r_k − r_i|, m.
        centroid: (2,) area centroid, m.
        j_inv: (2, 2) inverse of Σ w (r − r_c)(r − r_c)ᵀ (linear pressure's gradient), 1/m².
        tau0_m: min_c Σ w_i |r_i − c|, the yaw moment per μN at f_t = 0, uniform pressure, m.
    """

    points: np.ndarray
    weights: np.ndarray
    dist: np.ndarray
    centroid: np.ndarray
    j_inv: np.ndarray
    tau0_m: float


#: Simpson points per side of a rectangular sole in :func:`sole_quadrature` (9 x 9: the ratio
#: of :func:`coupled_yaw_ratio` within 0.15 % of a 41 x 41 grid's at 0.3 and 0.6 μN).
QUAD_SIDE = 9
#: Sub-triangles per side of a polygon sole's fan in :func:`sole_quadrature`.
QUAD_SUBDIVISIONS = 4


def sole_quadrature(
    length_m: float, width_m: float, polygon_m: np.ndarray | None = None
) -> SoleQuadrature:
    """Quadrature of a sole about its ankle: a ``QUAD_SIDE``² Simpson grid of the rectangle, or
    the centroid rule on ``QUAD_SUBDIVISIONS``² sub-triangles of each fan triangle of a convex
    polygon (counter-clockwise, m)."""
    if polygon_m is None:
        r, w = pad_layout(
            _positive("length_m", length_m), _positive("width_m", width_m), QUAD_SIDE, QUAD_SIDE
        )
    else:
        r, w = polygon_sole(polygon_m, 1.0, subdivisions=QUAD_SUBDIVISIONS)
    w = np.asarray(w, dtype=float) / float(np.sum(w))
    rc = w @ r
    d = r - rc
    j = (d * w[:, None]).T @ d
    dist = np.hypot(r[:, None, 0] - r[None, :, 0], r[:, None, 1] - r[None, :, 1])
    vals = np.empty(1)
    _min_g_rows(r, dist, w[None, :].copy(), np.zeros((1, 2)), np.empty((1, 2)), vals)
    return SoleQuadrature(r, w, dist, rc, np.linalg.inv(j), float(vals[0]))


def coupled_yaw_ratio(
    quad: SoleQuadrature, f_hat: np.ndarray, cop_m: np.ndarray | None = None
) -> np.ndarray:
    """Yaw friction left with a tangential load, per unit of the moment-only limit, (m,).

    ρ = min(τ_max, −τ_min)(f_t, CoP) / τ_max(0, uniform): the largest |τ_z| about the ankle
    that static friction holds together with f_t = f̂ μN (:func:`yaw_limit`'s dual form) under
    the linear pressure whose centre is the CoP, over the same sole's f_t = 0, uniform-pressure
    value. T_fcri ρ is then the coupled limit (Eq. 12's μ N r̄ times ρ); ρ = 1 at f̂ = 0 with
    the CoP at the centroid, ρ = 0 from |f̂| = 1 on (the sole slides).

    Args:
        quad: from :func:`sole_quadrature`.
        f_hat: (m, 2) tangential load over μN, sole frame (the force the floor must give).
        cop_m: (m, 2) centres of pressure, sole frame, m; ``None``: uniform pressure. A CoP
            outside the kern (the linear pressure would go negative) lifts that part of the sole
            (:func:`pressure_loads`, per sample).

    Raises:
        ConfigError: a CoP on or outside the sole.
    """
    f = np.asarray(f_hat, dtype=float).reshape(-1, 2)
    m = len(f)
    w = quad.weights
    if cop_m is None:
        P = np.broadcast_to(w, (m, len(w))).copy()
    else:
        a = (np.asarray(cop_m, dtype=float).reshape(-1, 2) - quad.centroid) @ quad.j_inv.T
        P = w[None, :] * (1.0 + a @ (quad.points - quad.centroid).T)
        out_k = np.flatnonzero(np.any(P < 0.0, axis=1))  # beyond the kern: a lifted part
        if len(out_k):
            cop = np.asarray(cop_m, dtype=float).reshape(-1, 2)[out_k]
            for i in out_k[~_inside(quad, cop)]:
                pressure_loads(quad.points, w, 1.0, "linear", cop_m[i])  # raises, naming it
            Pc = np.empty((len(out_k), len(w)))
            _clipped_pressure_rows(quad.points, w, quad.centroid, cop, Pc)
            P[out_k] = Pc
    mag = np.hypot(f[:, 0], f[:, 1])
    inner = mag < 1.0 - SLIDE_RTOL
    out = np.zeros(m)
    if np.any(inner):
        fi, Pi = f[inner], P[inner]
        b = np.column_stack([fi[:, 1], -fi[:, 0]])
        c = np.empty((len(fi), 2))
        hi, lo = np.empty(len(fi)), np.empty(len(fi))
        _min_g_rows(quad.points, quad.dist, Pi, b, c, hi)
        _min_g_rows(quad.points, quad.dist, Pi, -b, c, lo)  # −τ_min = min_c g with −b
        out[inner] = np.minimum(hi, lo) / quad.tau0_m
    return out


@numba.njit(cache=True)
def _min_g_rows(r, dist, P, B, c_out, val_out):  # pragma: no cover - compiled
    """min_c g_j(c) = Σ_i P_ji |r_i − c| + B_j · c per row j (compiled; see :func:`_min_g`):
    the best contact point is the minimiser iff |Σ_{i≠k} P_ji (r_k − r_i)/|r_k − r_i| + B_j|
    ≤ P_jk (0 in the subdifferential; no other point can be, g being convex); else damped
    Newton with Armijo backtracking, from the previous row's minimiser when that is lower than
    the best point (rows are consecutive samples), else from the best point pushed off it along
    −subgradient."""
    n = r.shape[0]
    scale = max(r[:, 0].max() - r[:, 0].min(), r[:, 1].max() - r[:, 1].min())
    px_prev, py_prev, have_prev = 0.0, 0.0, False
    for j in range(P.shape[0]):
        bx, by = B[j, 0], B[j, 1]
        best, kb = np.inf, 0
        for k in range(n):
            s = bx * r[k, 0] + by * r[k, 1]
            for i in range(n):
                s += P[j, i] * dist[k, i]
            if s < best:
                best, kb = s, k
        sx, sy = bx, by
        for i in range(n):
            d = dist[kb, i]
            if d > 0.0:
                sx += P[j, i] * (r[kb, 0] - r[i, 0]) / d
                sy += P[j, i] * (r[kb, 1] - r[i, 1]) / d
        sn = np.sqrt(sx * sx + sy * sy)
        if sn <= P[j, kb]:
            c_out[j, 0], c_out[j, 1] = r[kb, 0], r[kb, 1]
            val_out[j] = best
            have_prev = False
            continue
        cx = r[kb, 0] - sx / sn * (1e-3 * scale)
        cy = r[kb, 1] - sy / sn * (1e-3 * scale)
        gc = _g_at(cx, cy, r, P[j], bx, by)
        if have_prev:
            gp = _g_at(px_prev, py_prev, r, P[j], bx, by)
            if gp < gc:
                cx, cy, gc = px_prev, py_prev, gp
        for _ in range(MAX_NEWTON):
            gx, gy, hxx, hyy, hxy = bx, by, 0.0, 0.0, 0.0
            for i in range(n):
                dx, dy = cx - r[i, 0], cy - r[i, 1]
                d = max(np.sqrt(dx * dx + dy * dy), 1e-300)
                ux, uy = dx / d, dy / d
                gx += P[j, i] * ux
                gy += P[j, i] * uy
                a = P[j, i] / d
                hxx += a * (1.0 - ux * ux)
                hyy += a * (1.0 - uy * uy)
                hxy -= a * ux * uy
            if np.sqrt(gx * gx + gy * gy) <= GRAD_TOL:
                break
            reg = 1e-12 / scale
            hxx += reg
            hyy += reg
            det = hxx * hyy - hxy * hxy
            px = -(hyy * gx - hxy * gy) / det
            py = -(hxx * gy - hxy * gx) / det
            slope = gx * px + gy * py
            t, moved = 1.0, False
            for _h in range(MAX_HALVINGS):
                tx, ty = cx + t * px, cy + t * py
                gt = _g_at(tx, ty, r, P[j], bx, by)
                if gt <= gc + ARMIJO * t * slope:
                    cx, cy, gc, moved = tx, ty, gt, True
                    break
                t *= 0.5
            if not moved or t * np.sqrt(px * px + py * py) <= 1e-15 * scale:
                break
        c_out[j, 0], c_out[j, 1] = cx, cy
        val_out[j] = min(gc, best)
        px_prev, py_prev, have_prev = cx, cy, True


@numba.njit(cache=True, inline="always")
def _g_at(cx, cy, r, p, bx, by):  # pragma: no cover - compiled
    """g(c) = Σ_i p_i |r_i − c| + b · c."""
    g = bx * cx + by * cy
    for i in range(r.shape[0]):
        dx, dy = cx - r[i, 0], cy - r[i, 1]
        g += p[i] * np.sqrt(dx * dx + dy * dy)
    return g


def _inside(quad: SoleQuadrature, cop: np.ndarray) -> np.ndarray:
    """(m,) whether each CoP lies strictly inside the convex hull of the quadrature points."""
    from scipy.spatial import ConvexHull

    eq = ConvexHull(quad.points).equations
    scale = float(np.ptp(quad.points, axis=0).max())
    return np.all(cop @ eq[:, :2].T + eq[:, 2] < -1e-9 * scale, axis=1)


@numba.njit(cache=True)
def _clipped_pressure_rows(r, w, rc, cop, out):  # pragma: no cover - compiled
    """:func:`pressure_loads`' clipped linear pressure (normalised to 1) for each CoP row
    (strictly inside the support): semismooth Newton on the convex F(q) of its docstring, with
    backtracking, compiled."""
    n = r.shape[0]
    scale = max(r[:, 0].max() - r[:, 0].min(), r[:, 1].max() - r[:, 1].min())
    x = np.empty((n, 3))
    for i in range(n):
        x[i, 0] = 1.0
        x[i, 1] = (r[i, 0] - rc[0]) / scale
        x[i, 2] = (r[i, 1] - rc[1]) / scale
    wsum = w.sum()
    for j in range(cop.shape[0]):
        t0, t1, t2 = 1.0, (cop[j, 0] - rc[0]) / scale, (cop[j, 1] - rc[1]) / scale
        q0, q1, q2 = 1.0 / wsum, 0.0, 0.0
        for _ in range(MAX_NEWTON):
            g0, g1, g2 = -t0, -t1, -t2
            h = np.zeros((3, 3))
            f0 = -(q0 * t0 + q1 * t1 + q2 * t2)
            for i in range(n):
                p = q0 * x[i, 0] + q1 * x[i, 1] + q2 * x[i, 2]
                if p > 0.0:
                    f0 += 0.5 * w[i] * p * p
                    g0 += w[i] * p * x[i, 0]
                    g1 += w[i] * p * x[i, 1]
                    g2 += w[i] * p * x[i, 2]
                    for a in range(3):
                        for b in range(3):
                            h[a, b] += w[i] * x[i, a] * x[i, b]
            if np.sqrt(g0 * g0 + g1 * g1 + g2 * g2) <= 1e-13:
                break
            for a in range(3):
                h[a, a] += 1e-14
            st = -np.linalg.solve(h, np.array([g0, g1, g2]))
            slope = g0 * st[0] + g1 * st[1] + g2 * st[2]
            t = 1.0
            while t > 1e-12:
                a0, a1, a2 = q0 + t * st[0], q1 + t * st[1], q2 + t * st[2]
                ft = -(a0 * t0 + a1 * t1 + a2 * t2)
                for i in range(n):
                    p = a0 * x[i, 0] + a1 * x[i, 1] + a2 * x[i, 2]
                    if p > 0.0:
                        ft += 0.5 * w[i] * p * p
                if ft <= f0 + ARMIJO * t * slope:
                    break
                t *= 0.5
            q0, q1, q2 = q0 + t * st[0], q1 + t * st[1], q2 + t * st[2]
        tot = 0.0
        for i in range(n):
            p = w[i] * max(0.0, q0 * x[i, 0] + q1 * x[i, 1] + q2 * x[i, 2])
            out[j, i] = p
            tot += p
        for i in range(n):
            out[j, i] /= tot
