"""Breakaway of the simulated pad sole under a yaw torque and a tangential force (MuJoCo).

The check of :mod:`antislip.limit_surface` (``antislip limit-surface``): one free foot of mass
N / g on the sprung pad sole of :mod:`antislip.sim.contact`, settled on a floor of friction mu,
then held from the settled state under a constant tangential force f_t (world x or y, N) *and*
a constant yaw torque tau_z (N m), both through ``xfrc_applied``, for ``hold_s``. The foot
breaks away when it yaws by more than ``yaw_slip_rad``; the breakaway torque is bisected on
constant held loads, as :mod:`tests.test_contact` does for f_t = 0 (a ramp would read high: the
foot's inertia delays the detection).

The force is applied at the point of the sole plane (the floor, z = 0) under the foot's mass
centre: ``xfrc_applied`` acts at the mass centre, so the couple (p - x_com) x f_t is added.
Without it the force's height above the floor (about 1 cm) would tip the foot and move its
centre of pressure by f_t h / N (up to 5 mm at 0.6 mu N); with it the pressure stays the pads'
uniform (Simpson) one and f_t has no yaw moment about the sole centre, so the friction wrench
about the sole origin is (-f_t, -tau_z): the limit surface's tau_max(f_t) of the pad points with
loads w_i N is the prediction (:func:`predicted_breakaway`).

Units: SI (m, N, N m, s, rad).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import mujoco
import numpy as np

from ..errors import AntislipError, ConfigError
from ..friction import mean_radius_rectangle
from ..io import atomic_write, write_json
from ..limit_surface import (
    ellipse_accuracy,
    ellipse_yaw_moment,
    pressure_loads,
    rectangle_sole,
    wrench_cone_yaw_bounds,
    yaw_limit,
)
from . import contact

__all__ = [
    "BreakawayError",
    "FootScene",
    "breakaway_markdown",
    "breakaway_study",
    "breakaway_yaw_torque",
    "build_foot",
    "predicted_breakaway",
    "slips",
]

SOLE_Z = -0.08  # m, sole plane below the foot body's origin (the ankle)
SETTLE_S = 0.5  # s, settling before any load
HOLD_S = 1.0  # s, a constant load is held this long in each trial
YAW_SLIP_RAD = math.radians(1.0)  # rad, yaw that counts as breakaway
BISECT_ITERS = 14  # bisection steps: bracket [0.8, 1.2] x guess -> 0.0024 % resolution
BRACKET = (0.8, 1.2)  # bisection bracket, x the predicted breakaway
DIRECTIONS = {"x": (1.0, 0.0), "y": (0.0, 1.0)}  # tangential force directions (world = sole)


class BreakawayError(AntislipError):
    """The bisection found no bracket: the foot slips at the lowest or holds at the highest
    trial torque (``tau_nm``, N m) of the widened bracket."""

    def __init__(self, what: str, tau_nm: float) -> None:
        self.what, self.tau_nm = what, tau_nm
        super().__init__(f"breakaway: {what} at tau_z = {tau_nm:.6g} N m")

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.what, self.tau_nm))


@dataclass(frozen=True)
class FootScene:
    """A settled single foot on pads.

    Attributes:
        model, data: the MuJoCo model and its settled state (copied, never stepped, by
            :func:`slips`).
        foot_id: body id of the foot.
        points_m: (n, 2) pad positions, sole frame (origin at the sole centre), m.
        loads_n: (n,) pad loads w_i N of the uniform (Simpson) pressure, N.
        normal_n: N, the weight of foot and pads, N.
        mu: friction coefficient of pads and floor.
        half_lengths_m: (X, Y) half-lengths of the rectangle the pads span, m.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    foot_id: int
    points_m: np.ndarray
    loads_n: np.ndarray
    normal_n: float
    mu: float
    half_lengths_m: tuple[float, float]


def build_foot(
    load_n: float,
    mu: float,
    *,
    sole_length_m: float = 0.25,
    sole_width_m: float = 0.15,
    nx: int = 5,
    ny: int = 5,
    layout: tuple[np.ndarray, np.ndarray] | None = None,
    design_load_n: float | None = None,
    settle_s: float = SETTLE_S,
) -> FootScene:
    """Floor + one free foot of mass ``load_n`` / g on ``nx x ny`` sprung pads, settled.

    The foot as in ``tests/test_contact.py``: a box of the sole's size (collisions off, only
    the pads touch), its mass centre 1 cm above the sole plane. ``layout`` (pad positions about
    the sole centre and weights, e.g. :func:`contact.polygon_pad_layout`) replaces the rectangle
    grid; ``design_load_n`` sizes the pad springs (default ``load_n``).
    """
    for key, v in (("load_n", load_n), ("mu", mu), ("settle_s", settle_s)):
        if not np.isfinite(v) or v <= 0:
            raise ConfigError(key, v, "must be a finite number > 0")
    spec = mujoco.MjSpec()
    contact.configure_contact_options(spec)
    contact.add_floor(spec, mu)
    mass = load_n / contact.GRAVITY
    foot = spec.worldbody.add_body()
    foot.name = "foot"
    foot.pos = [0.0, 0.0, -SOLE_Z + 0.0005]
    foot.add_freejoint()
    box = foot.add_geom()
    box.type = mujoco.mjtGeom.mjGEOM_BOX
    box.size = [sole_length_m / 2, sole_width_m / 2, 0.01]
    box.pos = [0.0, 0.0, SOLE_Z + 0.01]
    foot.explicitinertial = True
    foot.mass = mass
    foot.ipos = [0.0, 0.0, SOLE_Z + 0.01]
    h2 = 0.1**2
    foot.inertia = [
        mass * (sole_width_m**2 + h2) / 12,
        mass * (sole_length_m**2 + h2) / 12,
        mass * (sole_length_m**2 + sole_width_m**2) / 12,
    ]
    xy, w = contact.pad_layout(sole_length_m, sole_width_m, nx, ny) if layout is None else layout
    contact.add_sole_pads(
        spec,
        foot,
        sole_length=sole_length_m,
        sole_width=sole_width_m,
        sole_z=SOLE_Z,
        foot_load_n=design_load_n or load_n,
        mu=mu,
        layout=(xy, w),
    )
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(int(round(settle_s / model.opt.timestep))):
        mujoco.mj_step(model, data)
    normal = float(model.body_mass.sum() * -model.opt.gravity[2])
    fid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "foot")
    half = (float(np.abs(xy[:, 0]).max()), float(np.abs(xy[:, 1]).max()))
    return FootScene(model, data, fid, np.asarray(xy), normal * np.asarray(w), normal, mu, half)


def _yaw(data: mujoco.MjData, bid: int) -> float:
    q = data.xquat[bid]
    return 2.0 * math.atan2(q[3], q[0])


def slips(
    scene: FootScene,
    tau_z_nm: float,
    f_t_n: Sequence[float] = (0.0, 0.0),
    *,
    cop_m: Sequence[float] = (0.0, 0.0),
    hold_s: float = HOLD_S,
    yaw_slip_rad: float = YAW_SLIP_RAD,
) -> bool:
    """Whether the foot yaws by more than ``yaw_slip_rad`` within ``hold_s`` under a constant
    yaw torque ``tau_z_nm`` (N m) and tangential force ``f_t_n`` (world (f_x, f_y), N) applied at
    the sole plane under the mass centre (module docstring), from the settled state.

    ``cop_m`` (sole frame, m) adds the tilting couple (-N c_y, N c_x, 0) that moves the pads'
    centre of pressure there (N the foot's weight): the pads, springs of stiffness w_i under a
    rigid foot, then carry :func:`antislip.limit_surface.pressure_loads`' ``linear`` pressure."""
    m, bid = scene.model, scene.foot_id
    d = mujoco.MjData(m)
    mujoco.mj_copyData(d, m, scene.data)
    yaw0 = _yaw(d, bid)
    force = np.array([float(f_t_n[0]), float(f_t_n[1]), 0.0])
    couple = np.array(
        [-scene.normal_n * float(cop_m[1]), scene.normal_n * float(cop_m[0]), float(tau_z_nm)]
    )
    for _ in range(int(round(hold_s / m.opt.timestep))):
        com = d.xipos[bid]
        arm = np.array([0.0, 0.0, -com[2]])  # from the mass centre down to the floor
        d.xfrc_applied[bid, :3] = force
        d.xfrc_applied[bid, 3:] = np.cross(arm, force) + couple
        mujoco.mj_step(m, d)
        if abs(_yaw(d, bid) - yaw0) > yaw_slip_rad:
            return True
    return False


def breakaway_yaw_torque(
    scene: FootScene,
    f_t_n: Sequence[float],
    guess_nm: float,
    *,
    bracket: tuple[float, float] = BRACKET,
    iters: int = BISECT_ITERS,
    hold_s: float = HOLD_S,
    cop_m: Sequence[float] = (0.0, 0.0),
) -> float:
    """The smallest constant yaw torque (N m) that breaks the foot away under ``f_t_n`` (N),
    bisected in ``bracket`` x ``guess_nm`` (widened by 0.8x / 1.25x, up to 5 times, if the
    foot slips at the low end or holds at the high end); the bracket's midpoint after ``iters``
    halvings. ``cop_m``: see :func:`slips`."""
    lo, hi = bracket[0] * guess_nm, bracket[1] * guess_nm

    def turns(tau_nm: float) -> bool:
        return slips(scene, tau_nm, f_t_n, cop_m=cop_m, hold_s=hold_s)

    for _ in range(5):
        if not turns(lo):
            break
        lo, hi = 0.8 * lo, lo
    else:
        raise BreakawayError("slips at the lowest trial torque", lo)
    for _ in range(5):
        if turns(hi):
            break
        lo, hi = hi, 1.25 * hi
    else:
        raise BreakawayError("holds at the highest trial torque", hi)
    for _ in range(iters):
        mid = 0.5 * (lo + hi)
        if turns(mid):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def predicted_breakaway(
    scene: FootScene,
    f_t_n: Sequence[float],
    *,
    cop_m: Sequence[float] | None = None,
    continuous: bool = False,
) -> dict[str, float]:
    """The yaw torques (N m) the models predict for the scene's sole under ``f_t_n`` (N):
    ``exact`` (the limit surface on the pad points and loads), ``ellipse`` (Howe & Cutkosky,
    tau_max0 the exact f_t = 0 value), ``ellipse_t_fcri`` (the same with tau_max0 = mu N rbar,
    the paper's T_fcri) and ``wrench_cone`` (Caron et al.'s tau_max of the pads' rectangle, CoP at
    the centre); with ``continuous``, also ``exact_continuous``: the limit surface of the
    continuous rectangle the pads span (41 x 41 quadrature). With ``cop_m`` (sole frame, m) the
    loads are the ``linear`` pressure with that CoP (:func:`slips`), on the pads and on the
    continuous sole, and the wrench cone's moments are tau_x = N c_y, tau_y = -N c_x."""
    f = np.asarray(f_t_n, dtype=float)
    loads = scene.loads_n
    if cop_m is not None:
        weights = scene.loads_n / scene.normal_n
        loads = pressure_loads(scene.points_m, weights, scene.normal_n, "linear", cop_m)
    both = yaw_limit(scene.points_m, loads, scene.mu, np.vstack([np.zeros(2), f]))
    tau0, exact = both.tau_max_nm
    mu_n = scene.mu * scene.normal_n
    x, y = scene.half_lengths_m
    cx, cy = (0.0, 0.0) if cop_m is None else (float(cop_m[0]), float(cop_m[1]))
    n = scene.normal_n
    _, cone = wrench_cone_yaw_bounds(x, y, scene.mu, n, f[0], f[1], n * cy, -n * cx)
    t_fcri = mu_n * mean_radius_rectangle(2 * x, 2 * y)
    out = {
        "exact": float(exact),
        "ellipse": float(ellipse_yaw_moment(float(tau0), mu_n, f)),
        "ellipse_t_fcri": float(ellipse_yaw_moment(t_fcri, mu_n, f)),
        "wrench_cone": float(cone),
    }
    if continuous:
        pressure = "uniform" if cop_m is None else "linear"
        pts, loads_c = rectangle_sole(2 * x, 2 * y, n, pressure=pressure, cop_m=cop_m)
        out["exact_continuous"] = float(yaw_limit(pts, loads_c, scene.mu, f).tau_max_nm[0])
    return out


def breakaway_study(
    loads_n: Sequence[float] = (300.0, 700.0),
    mu: float = 0.75,
    fractions: Sequence[float] = (0.0, 0.3, 0.6),
    directions: Sequence[str] = ("x", "y"),
    *,
    sole_length_m: float = 0.25,
    sole_width_m: float = 0.15,
    cop_m: Sequence[float] | None = None,
    out_dir: str | Path | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Measured yaw breakaway against the three predictions, one row per load, direction and
    f_t / (mu N) (f_t = 0 once per load, direction ``"-"``).

    Torques are given in units of mu N rbar (rbar of the continuous rectangle, Eq. 12) and the
    errors as (prediction - measured) / measured, %. ``cop_m`` (sole frame, m) moves the
    pads' centre of pressure off the centre (:func:`slips`; default centred, uniform
    pressure). With ``out_dir``, writes
    ``limit_surface.json`` (rows, the exact surface's ellipse accuracy and the provenance) and
    ``limit_surface.png`` there.
    """
    for key, v in (("mu", mu), *(("loads_n", x) for x in loads_n)):
        if not np.isfinite(v) or v <= 0:
            raise ConfigError(key, v, "must be a finite number > 0")
    for s in fractions:
        if not 0.0 <= s < 1.0:
            raise ConfigError("fractions", s, "must be in [0, 1) (at mu N the sole slides)")
    for d in directions:
        if d not in DIRECTIONS:
            raise ConfigError("directions", d, f"must be one of {sorted(DIRECTIONS)}")
    rbar = mean_radius_rectangle(sole_length_m, sole_width_m)
    jobs = [(load, "-", 0.0) for load in loads_n if 0.0 in fractions]
    jobs += [(load, d, s) for load in loads_n for d in directions for s in fractions if s > 0]
    rows: list[dict[str, Any]] = []
    scenes: dict[float, FootScene] = {}
    for i, (load, d, s) in enumerate(jobs):
        if load not in scenes:
            scenes[load] = build_foot(
                load, mu, sole_length_m=sole_length_m, sole_width_m=sole_width_m
            )
        scene = scenes[load]
        unit = mu * scene.normal_n * rbar
        f_t = s * mu * scene.normal_n * np.asarray(DIRECTIONS.get(d, (1.0, 0.0)))
        pred = predicted_breakaway(scene, f_t, cop_m=cop_m, continuous=True)
        cop = (0.0, 0.0) if cop_m is None else cop_m
        measured = breakaway_yaw_torque(scene, f_t, pred["exact"], cop_m=cop)
        row: dict[str, Any] = {
            "load_n": float(load),
            "normal_n": scene.normal_n,
            "mu": float(mu),
            "direction": d,
            "f_t_over_mu_n": float(s),
            "cop_m": [float(v) for v in cop],
            "measured": measured / unit,
        }
        for k, v in pred.items():
            row[k] = v / unit
        for k, v in pred.items():
            row[f"error_{k}_pct"] = 100.0 * (v - measured) / measured
        rows.append(row)
        if progress is not None:
            progress(i + 1, len(jobs))
    if out_dir is not None:
        _write_study(Path(out_dir), rows, mu, sole_length_m, sole_width_m, scenes, cop_m)
    return rows


def breakaway_markdown(rows: Sequence[dict[str, Any]]) -> str:
    """The study's rows as a Markdown table (torques in mu N rbar, errors in %)."""
    lines = [
        "| N (N) | mu | f_t along | f_t / mu N | measured | exact (pads) | exact err % "
        "| ellipse | ellipse err % | ellipse, mu N rbar | err % | wrench cone | cone err % "
        "| exact, continuous sole |",
        "|---:|---:|:---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for r in rows:
        lines.append(
            f"| {r['load_n']:g} | {r['mu']:g} | {r['direction']} | {r['f_t_over_mu_n']:g} "
            f"| {r['measured']:.4f} | {r['exact']:.4f} | {r['error_exact_pct']:+.3f} "
            f"| {r['ellipse']:.4f} | {r['error_ellipse_pct']:+.2f} "
            f"| {r['ellipse_t_fcri']:.4f} | {r['error_ellipse_t_fcri_pct']:+.2f} "
            f"| {r['wrench_cone']:.3f} | {r['error_wrench_cone_pct']:+.0f} "
            f"| {r['exact_continuous']:.4f} |"
        )
    return "\n".join(lines) + "\n"


def _soles(
    scene: FootScene, length: float, width: float, cop_m: Sequence[float] | None
) -> tuple[tuple[np.ndarray, np.ndarray], tuple[np.ndarray, np.ndarray]]:
    """(points, loads) of the pads and of the continuous sole, uniform or with the CoP."""
    if cop_m is None:
        return (scene.points_m, scene.loads_n), rectangle_sole(length, width, scene.normal_n)
    weights = scene.loads_n / scene.normal_n
    pads = scene.points_m, pressure_loads(scene.points_m, weights, scene.normal_n, "linear", cop_m)
    return pads, rectangle_sole(length, width, scene.normal_n, pressure="linear", cop_m=cop_m)


def _write_study(
    out: Path,
    rows: list[dict[str, Any]],
    mu: float,
    length: float,
    width: float,
    scenes: dict[float, FootScene],
    cop_m: Sequence[float] | None,
) -> None:
    from ..provenance import provenance

    scene = next(iter(scenes.values()))
    pads, cont = _soles(scene, length, width, cop_m)
    accuracy: dict[str, Any] = {
        "what": "(ellipse - exact) / exact of max |tau| over 36 directions of f_t and "
        "f_t / mu N in 0.05 steps up to the cap; tau_max0 the exact f_t = 0 value",
    }
    for name, sole in (("pads_5x5", pads), ("continuous_sole_41x41", cont)):
        accuracy[name] = {
            f"up_to_{cap:g}": ellipse_accuracy(
                *sole, mu, fractions=tuple(np.arange(0.05, cap + 1e-9, 0.05))
            )
            for cap in (0.3, 0.6, 0.9)
        }
    write_json(
        out / "limit_surface.json",
        {
            "sole_m": [length, width],
            "pads": [int(len(scene.points_m)), "5 x 5 Simpson"],
            "rbar_m": mean_radius_rectangle(length, width),
            "cop_m": [0.0, 0.0] if cop_m is None else [float(v) for v in cop_m],
            "pressure": "uniform" if cop_m is None else "linear",
            "units": "torques in mu N rbar; errors (prediction - measured) / measured, %",
            "rows": rows,
            "ellipse_accuracy": accuracy,
            "provenance": provenance(),
        },
    )
    atomic_write(out / "limit_surface.md", lambda p: p.write_text(breakaway_markdown(rows)))
    _figure(out / "limit_surface.png", rows, scene, length, width, cop_m)


def _figure(
    path: Path,
    rows,
    scene: FootScene,
    length: float,
    width: float,
    cop_m: Sequence[float] | None,
) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rbar = mean_radius_rectangle(length, width)
    n = scene.normal_n
    mu_n = scene.mu * n
    cx, cy = (0.0, 0.0) if cop_m is None else (float(cop_m[0]), float(cop_m[1]))
    s = np.linspace(0.0, 1.0, 201)
    fig, axes = plt.subplots(1, 2, figsize=(10, 4), sharey=True)
    pads, cont = _soles(scene, length, width, cop_m)
    for ax, d in zip(axes, ("x", "y")):
        f = mu_n * s[:, None] * np.asarray(DIRECTIONS[d])[None, :]
        exact = yaw_limit(*pads, scene.mu, f).tau_max_nm
        continuous = yaw_limit(*cont, scene.mu, f).tau_max_nm
        ell = ellipse_yaw_moment(float(exact[0]), mu_n, f)
        x, y = scene.half_lengths_m
        _, cone = wrench_cone_yaw_bounds(x, y, scene.mu, n, *f.T, n * cy, -n * cx)
        unit = mu_n * rbar
        ax.plot(s, exact / unit, "k-", label="exact, 5 x 5 pad points")
        ax.plot(s, continuous / unit, "k:", label="exact, continuous sole")
        ax.plot(s, np.asarray(ell) / unit, "b--", label="ellipse (Howe & Cutkosky)")
        ax.plot(s, cone / unit, "r-.", label="wrench cone (Caron et al.)")
        for load, marker in zip(sorted({r["load_n"] for r in rows}), ("o", "s", "^", "v")):
            pick = [r for r in rows if r["load_n"] == load and r["direction"] in (d, "-")]
            ax.plot(
                [r["f_t_over_mu_n"] for r in pick],
                [r["measured"] for r in pick],
                marker,
                mfc="none",
                color="g",
                ms=8,
                label=f"MuJoCo breakaway, N = {load:g} N",
            )
        ax.set_xlabel(f"f_{d} / (mu N)")
        ax.set_title(f"tangential force along {d}")
        ax.grid(alpha=0.3)
    axes[0].set_ylabel("largest yaw moment / (mu N rbar)")
    axes[0].legend(fontsize=7)
    where = "" if cop_m is None else f", CoP at ({cx:g}, {cy:g}) m"
    fig.suptitle(f"Limit surface of a {length:g} x {width:g} m sole, mu = {scene.mu:g}{where}")
    fig.tight_layout()
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    plt.close(fig)
