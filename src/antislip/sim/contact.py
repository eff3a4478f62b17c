"""Foot-sole contact model for MuJoCo that slips like a real, flat sole.

Why not a box?
--------------
A rigid box foot on a MuJoCo floor touches at its four corners only, so the
friction moment it can resist about the vertical axis is ``mu * N * r_corner``
(about 1.87x the value for a uniformly loaded sole, 0.25 m x 0.15 m), and a
grid of rigid spheres still reads ~1.15x because the constraint solver is free
to shift the normal load onto the outer contacts.

Design used here ("sprung Simpson pads")
----------------------------------------
* ``nx x ny`` (default 5 x 5) small spheres whose lowest points lie on the sole
  plane and *reach the sole edges* (x in [-L/2, L/2], y in [-W/2, W/2]).
* Each sphere sits on its own light child body with a vertical **slide joint**
  carrying a stiff linear spring and a damper.  Because the foot is rigid and the
  pads are springs in parallel, pad *i* carries ``N_i = k_i * delta_i``; with the
  stiffness proportional to the 2-D Simpson weight ``w_i``, a flat-loaded foot
  gives ``N_i = w_i * N`` and an off-centre load still gives a linear pressure
  distribution (``delta_i`` is linear in the pad position for a rigid foot), so
  the pads' centre of pressure follows the load like a real sole.
* Elliptic friction cone, ``condim = 3`` (no torsional friction), ``impratio``
  10, and the pads have a higher ``priority`` than the floor so their stiff
  ``solref`` / ``solimp`` and friction ``mu`` are used unmixed.
* ``integrator = discrete`` (MuJoCo >= 3.13 / 4.x): the constraint solve uses
  the metric ``M + h D + h^2 K``, so the stiff, light pad springs are integrated
  implicitly and stay stable at ``h = 1 ms`` (Euler / implicitfast blow up).
* Springs sized so the pads compress 0.5 mm under the design load (full robot
  weight); a hard stop (stiff joint limit) at 4x that travel keeps the foot
  from sinking under impacts or tipping loads.  Tilt under an off-centre load:
  ~0.7 deg with the CoP at (0.06, 0.03) m under 2x the design load.

Measured (1 ms, 0.25 x 0.15 m sole, N = 300/700 N, mu = 0.5/0.75): yaw
breakaway 1.007-1.009 mu N rbar, slide breakaway 1.001-1.002 mu N; a box reads
1.87 mu N rbar in yaw.  Sliding itself shows MuJoCo's usual normal-force
chatter (a plain box sliding does it too, worse); the mean friction is mu N.

With these, the yaw moment needed to start rotating the foot is
``sum_i mu N_i r_i ~= mu N rbar`` (Eq. 12 of Zhao & Gao 2019) and the horizontal
force needed to start sliding is ``sum_i mu N_i = mu N``.

All quantities are SI (m, N, kg, s, rad).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from ..friction import mean_radius_rectangle
from ..limit_surface import pad_layout, polygon_pad_layout, simpson_weights_1d

__all__ = [
    "DEFAULT_PAD_DEFLECTION",
    "DEFAULT_PAD_MASS",
    "DEFAULT_PAD_RADIUS",
    "DEFAULT_PAD_SOLIMP",
    "DEFAULT_PAD_SOLREF",
    "DEFAULT_TRAVEL_FACTOR",
    "DEFAULT_IMPRATIO",
    "GRAVITY",
    "add_floor",
    "add_sole_pads",
    "configure_contact_options",
    "covered_half_lengths",
    "covered_polygon",
    "hull_ccw",
    "polygon_pad_layout",
    "sole_pad_layout",
    "mean_sole_radius",
    "pad_geom_ids",
    "pad_layout",
    "pad_stiffness_damping",
    "simpson_weights_1d",
    "sole_center_of_pressure",
    "sole_wrench",
]

GRAVITY: float = 9.81
"""Gravitational acceleration used to convert a design load into a mass (m/s^2)."""

DEFAULT_PAD_RADIUS: float = 0.005
"""Radius of each pad sphere (m)."""

DEFAULT_PAD_MASS: float = 0.002
"""Mass of each pad body (kg); 25 pads add 0.05 kg per foot."""

DEFAULT_PAD_DEFLECTION: float = 0.5e-3
"""Spring compression of the pads under the design load ``foot_load_n`` (m)."""

DEFAULT_TRAVEL_FACTOR: float = 4.0
"""Pad travel before its slide joint hits the hard stop, in units of ``deflection`` (-)."""

DEFAULT_PAD_DAMPING_RATIO: float = 1.0
"""Damping ratio of the vertical mode 'design mass on the pad springs' (-)."""

DEFAULT_PAD_SOLREF: tuple[float, float] = (0.002, 1.0)
"""Contact ``solref`` (time constant s, damping ratio) of the pad spheres."""

DEFAULT_PAD_SOLIMP: tuple[float, float, float, float, float] = (0.95, 0.99, 0.001, 0.5, 2.0)
"""Contact ``solimp`` of the pad spheres."""

DEFAULT_IMPRATIO: float = 10.0
"""Ratio of frictional to normal constraint impedance (elliptic cones)."""

PAD_PRIORITY: int = 1
"""Geom priority of the pads; the floor keeps priority 0."""


# --------------------------------------------------------------------------- geometry
# The pad grid itself (simpson_weights_1d, pad_layout, polygon_pad_layout) is the sole's
# quadrature, pure numpy: it lives in antislip.limit_surface and is re-exported here.


def mean_sole_radius(sole_length: float, sole_width: float) -> float:
    """Mean distance ``rbar`` (m) of the points of a ``sole_length`` x ``sole_width`` rectangle
    (m) from its centre: Eq. 12 of Zhao & Gao 2019, computed by
    :func:`antislip.friction.mean_radius_rectangle` (one implementation of the formula).

    A uniformly loaded sole with normal load ``N`` and friction ``mu`` starts to yaw at
    ``mu * N * rbar``; for 0.25 m x 0.15 m, ``rbar = 0.07797 m``.
    """
    if sole_length <= 0.0 or sole_width <= 0.0:
        raise ValueError("sole dimensions must be positive")
    return mean_radius_rectangle(sole_length, sole_width)


def covered_half_lengths(
    sole_length: float, sole_width: float, nx: int = 5, ny: int = 5
) -> tuple[float, float]:
    """Half-lengths ``(hx, hy)`` (m) of the rectangle the pads' contact points span.

    This is the support polygon MuJoCo really has (the convex hull of the pad
    contact points); a ZMP stability margin should refer to it.  The default
    layout reaches the edges, so it equals ``(L/2, W/2)``.
    """
    xy, _ = pad_layout(sole_length, sole_width, nx, ny)
    return float(np.max(np.abs(xy[:, 0]))), float(np.max(np.abs(xy[:, 1])))


def covered_polygon(sole_length: float, sole_width: float, nx: int = 5, ny: int = 5) -> np.ndarray:
    """Counter-clockwise corners ``(4, 2)`` (m, foot frame) of the covered support rectangle."""
    hx, hy = covered_half_lengths(sole_length, sole_width, nx, ny)
    return np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]])


def sole_pad_layout(sole, nx: int = 5, ny: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """The pads of a config's sole (:class:`~antislip.config.SoleConfig`, the left foot's frame):
    :func:`polygon_pad_layout` of its polygon, or :func:`pad_layout` of its rectangle."""
    if sole.polygon is not None:
        return polygon_pad_layout(np.asarray(sole.polygon), nx, ny)
    return pad_layout(sole.length, sole.width, nx, ny)


def hull_ccw(xy: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull ``(k, 2)`` of points: the support polygon pads span."""
    from scipy.spatial import ConvexHull

    pts = np.asarray(xy, dtype=float)
    return pts[ConvexHull(pts).vertices]


def pad_stiffness_damping(
    weights: np.ndarray,
    foot_load_n: float,
    *,
    deflection: float = DEFAULT_PAD_DEFLECTION,
    damping_ratio: float = DEFAULT_PAD_DAMPING_RATIO,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pad spring stiffness (N/m) and damping (N s/m).

    Total stiffness ``K = foot_load_n / deflection`` so the pads compress by
    ``deflection`` under the design load; the damping is
    ``C = 2 zeta sqrt(K m)`` with ``m = foot_load_n / g`` (the design mass
    bouncing on the pads).  Both are split as ``k_i = w_i K``, ``c_i = w_i C``
    so each pad carries the load share ``w_i``.
    """
    if foot_load_n <= 0.0 or deflection <= 0.0:
        raise ValueError("foot_load_n and deflection must be positive")
    w = np.asarray(weights, dtype=float)
    k_total = foot_load_n / deflection
    c_total = 2.0 * damping_ratio * math.sqrt(k_total * foot_load_n / GRAVITY)
    return w * k_total, w * c_total


# --------------------------------------------------------------------------- spec building


def configure_contact_options(
    spec: mujoco.MjSpec,
    *,
    timestep: float = 0.001,
    impratio: float = DEFAULT_IMPRATIO,
) -> None:
    """Set the global options the sole model needs.

    timestep 1 ms, ``integrator = discrete`` (implicit in the pad springs and
    dampers: effective metric ``M + h D + h^2 K``), elliptic friction cone,
    ``impratio`` 10 and the Newton solver.  Euler / implicitfast chatter with the
    light, stiff pads.
    """
    opt = spec.option
    opt.timestep = timestep
    opt.integrator = mujoco.mjtIntegrator.mjINT_DISCRETE
    opt.cone = mujoco.mjtCone.mjCONE_ELLIPTIC
    opt.impratio = impratio
    opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
    opt.iterations = max(int(opt.iterations), 100)
    opt.ls_iterations = max(int(opt.ls_iterations), 50)


def add_floor(
    spec: mujoco.MjSpec, mu: float, *, name: str = "floor", size: float = 20.0
) -> mujoco.MjsGeom:
    """Add a horizontal plane at z = 0 with friction ``mu`` and priority 0."""
    g = spec.worldbody.add_geom()
    g.name = name
    g.type = mujoco.mjtGeom.mjGEOM_PLANE
    g.size = [size, size, 0.1]
    g.friction = [mu, 0.0, 0.0]
    g.condim = 3
    g.priority = 0
    return g


def add_sole_pads(
    spec: mujoco.MjSpec,
    foot_body: mujoco.MjsBody,
    *,
    sole_length: float,
    sole_width: float,
    sole_z: float,
    foot_load_n: float,
    mu: float,
    nx: int = 5,
    ny: int = 5,
    sole_center_xy: Sequence[float] = (0.0, 0.0),
    prefix: str = "",
    pad_radius: float = DEFAULT_PAD_RADIUS,
    pad_mass: float = DEFAULT_PAD_MASS,
    deflection: float = DEFAULT_PAD_DEFLECTION,
    damping_ratio: float = DEFAULT_PAD_DAMPING_RATIO,
    solref: Sequence[float] = DEFAULT_PAD_SOLREF,
    solimp: Sequence[float] = DEFAULT_PAD_SOLIMP,
    max_travel: float | None = None,
    disable_foot_collisions: bool = True,
    layout: tuple[np.ndarray, np.ndarray] | None = None,
) -> list[str]:
    """Add sprung contact pads under ``foot_body``.

    For each pad ``i`` (see :func:`pad_layout`) a child body ``f"{prefix}pad{i}_body"``
    is placed at ``(cx + x_i, cy + y_i, sole_z + pad_radius)`` in the foot frame
    with a vertical slide joint ``f"{prefix}pad{i}_slide"`` (spring ``k_i``,
    damper ``c_i`` from :func:`pad_stiffness_damping`, rest position 0) and a
    sphere geom ``f"{prefix}pad{i}"`` whose lowest point lies on the sole plane.
    The geoms use condim 3, friction ``mu``, priority 1 and the stiff
    ``solref``/``solimp`` given.  Call :func:`configure_contact_options` on the
    spec too (elliptic cone, discrete integrator).

    Adds ``nx * ny * pad_mass`` kg per foot (0.05 kg by default) and
    ``nx * ny`` degrees of freedom.

    Args:
        spec: model specification to edit.
        foot_body: the foot body (its frame need not be at the sole).
        sole_length, sole_width: sole rectangle size (m), along foot x / y.
        sole_z: height of the sole plane in the foot frame (m), e.g. -0.08.
        foot_load_n: design normal load (N), e.g. the full robot weight; the
            pads compress by ``deflection`` under it.
        mu: friction coefficient of the pads.
        nx, ny: pad grid.
        sole_center_xy: sole centre in the foot frame (m).
        prefix: name prefix, e.g. ``"left_"``.
        pad_radius, pad_mass: pad sphere radius (m) and body mass (kg).
        deflection, damping_ratio: see :func:`pad_stiffness_damping`.
        solref, solimp: pad contact parameters.
        max_travel: pad travel (m) before the hard stop; default
            ``DEFAULT_TRAVEL_FACTOR * deflection``.
        disable_foot_collisions: set ``contype = conaffinity = 0`` on geoms
            already on ``foot_body`` so that only the pads touch the floor (a
            box whose bottom is the sole plane would otherwise touch once the
            pads compress).
        layout: ``(xy, w)`` pad positions (foot frame, about ``sole_center_xy``) and weights
            instead of the rectangle's :func:`pad_layout` (e.g. :func:`polygon_pad_layout`).

    Returns:
        The pad geom names, in layout order.
    """
    if mu < 0.0:
        raise ValueError("mu must be non-negative")
    if disable_foot_collisions:
        for g in foot_body.geoms:
            g.contype = 0
            g.conaffinity = 0
    xy, w = pad_layout(sole_length, sole_width, nx, ny) if layout is None else layout
    k, c = pad_stiffness_damping(w, foot_load_n, deflection=deflection, damping_ratio=damping_ratio)
    cx, cy = float(sole_center_xy[0]), float(sole_center_xy[1])
    travel = DEFAULT_TRAVEL_FACTOR * deflection if max_travel is None else float(max_travel)
    names: list[str] = []
    for i, ((x, y), ki, ci) in enumerate(zip(xy, k, c, strict=True)):
        body = foot_body.add_body()
        body.name = f"{prefix}pad{i}_body"
        body.pos = [cx + x, cy + y, sole_z + pad_radius]
        joint = body.add_joint()
        joint.name = f"{prefix}pad{i}_slide"
        joint.type = mujoco.mjtJoint.mjJNT_SLIDE
        joint.axis = [0.0, 0.0, 1.0]
        joint.stiffness = [float(ki), 0.0, 0.0]
        joint.damping = [float(ci), 0.0, 0.0]
        joint.springref = 0.0
        joint.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        joint.range = [-deflection, travel]
        joint.solref_limit = list(solref)
        joint.solimp_limit = list(solimp)
        geom = body.add_geom()
        geom.name = f"{prefix}pad{i}"
        geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
        geom.size = [pad_radius, 0.0, 0.0]
        geom.mass = pad_mass
        geom.condim = 3
        geom.friction = [mu, 0.0, 0.0]
        geom.priority = PAD_PRIORITY
        geom.solref = list(solref)
        geom.solimp = list(solimp)
        geom.rgba = [0.2, 0.2, 0.2, 1.0]
        names.append(geom.name)
    return names


# --------------------------------------------------------------------------- read-out


def pad_geom_ids(model: mujoco.MjModel, prefix: str = "") -> np.ndarray:
    """Ids of the geoms named ``f"{prefix}pad<i>"`` (sorted by ``i``)."""
    found: list[tuple[int, int]] = []
    stem = f"{prefix}pad"
    for gid in range(model.ngeom):
        name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_GEOM, gid)
        if name and name.startswith(stem) and name[len(stem) :].isdigit():
            found.append((int(name[len(stem) :]), gid))
    return np.array([gid for _, gid in sorted(found)], dtype=int)


def _pad_contacts(
    model: mujoco.MjModel, data: mujoco.MjData, geom_ids: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """World positions ``(k, 3)`` and world forces ``(k, 3)`` on the pads of their contacts."""
    ids = set(int(g) for g in np.asarray(geom_ids).ravel())
    pos: list[np.ndarray] = []
    frc: list[np.ndarray] = []
    f6 = np.zeros(6)
    for i in range(data.ncon):
        con = data.contact[i]
        g1, g2 = int(con.geom1), int(con.geom2)
        if g1 in ids and g2 in ids:
            continue  # pad-pad (not expected)
        if g2 in ids:
            sign = 1.0  # force of geom1 on geom2 along +normal
        elif g1 in ids:
            sign = -1.0
        else:
            continue
        mujoco.mj_contactForce(model, data, i, f6)
        frame = np.asarray(con.frame).reshape(3, 3)  # rows: normal, tangent1, tangent2
        pos.append(np.array(con.pos))
        frc.append(sign * frame.T @ f6[:3])
    if not pos:
        return np.zeros((0, 3)), np.zeros((0, 3))
    return np.array(pos), np.array(frc)


def sole_wrench(
    model: mujoco.MjModel,
    data: mujoco.MjData,
    geom_ids: np.ndarray,
    point: Sequence[float],
) -> tuple[np.ndarray, float]:
    """Total contact force on the pads and its yaw moment about ``point``.

    ``F = sum_i f_i`` (world frame, N) and ``M_z = sum_i ((p_i - point) x f_i)_z``
    (N m), where ``f_i`` is the force the floor exerts on pad ``i`` at contact
    point ``p_i`` (from ``mujoco.mj_contactForce``).
    """
    pos, frc = _pad_contacts(model, data, geom_ids)
    if len(pos) == 0:
        return np.zeros(3), 0.0
    r = pos - np.asarray(point, dtype=float)[None, :]
    mz = float(np.sum(r[:, 0] * frc[:, 1] - r[:, 1] * frc[:, 0]))
    return frc.sum(axis=0), mz


def sole_center_of_pressure(
    model: mujoco.MjModel, data: mujoco.MjData, geom_ids: np.ndarray
) -> np.ndarray | None:
    """World (x, y) of the pads' centre of pressure ``sum p_i f_iz / sum f_iz`` (m).

    Returns None when the pads carry no load.
    """
    pos, frc = _pad_contacts(model, data, geom_ids)
    if len(pos) == 0 or frc[:, 2].sum() <= 0.0:
        return None
    return (pos[:, :2] * frc[:, 2:3]).sum(axis=0) / frc[:, 2].sum()
