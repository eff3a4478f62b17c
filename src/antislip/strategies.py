"""The three yaw strategies compared (``antislip strategies``): swing shaping (the paper),
counter-rotation of the upper body (the classical answer) and both (beyond the paper).

For a robot with a waist (``robot.waist_yaw``: the Table 1 robot's split trunk, or a
described robot's own waist joint, :class:`antislip.robot_model.WaistParameters`), each
strategy's minimum slip-free cycle of the configured gait
(:func:`antislip.cycle.min_slip_free_cycle`: the friction swing for ``swing_shaping`` and
``both``, the quartic's own minimum for ``counter_rotation``), the waist's peak angle, speed
and torque there, and a stabilized simulation of it (``total_foot_yaw_slip_deg``; yaw metrics
are the pelvis's); with ``--cycles`` every strategy also at given cycles (:func:`scan_cycles`:
the fastest slip-free walk where the minimum cycle's does not walk). Then the physical bound:
per swing the upper body can absorb at most I_u |Δφ| of the swing's moment factor K (its
range, speed and torque: :func:`antislip.yaw.waist_cap`), and :func:`inertia_for_speed`
finds the upper-body yaw inertia the strategy ``both`` would need for a target speed.
"""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np

from .config import Config
from .errors import AntislipError

__all__ = [
    "SLIP_FREE_DEG",
    "STRATEGIES",
    "scan_cycles",
    "compare_strategies",
    "inertia_for_speed",
    "plot_strategies",
    "strategies_markdown",
]

STRATEGIES = ("swing_shaping", "counter_rotation", "both")


def _with_strategy(cfg: Config, strategy: str) -> Config:
    return cfg.with_overrides(
        {"robot.waist_yaw": True, "planner.yaw_strategy": strategy, "gait.cycle": "min"}
    )


#: A walk is slip-free when it completes with at most this total foot slip, deg (the issue's).
SLIP_FREE_DEG = 0.2

_SIM_KEYS = (
    "completed",
    "fell",
    "unstable",
    "strides_completed",
    "strides_planned",
    "total_foot_yaw_slip_deg",
    "max_stance_foot_yaw_slip_deg",
    "torque_saturation_max_frac",
    "yaw_metrics_body",
    "waist_max_abs_angle_rad",
    "waist_max_tracking_error_rad",
)


def _simulated(p) -> dict[str, Any]:
    """The simulated walk's metrics of a row (stabilized or as configured)."""
    from .sim import simulate

    m = simulate(p).metrics
    row = {k: m.get(k) for k in _SIM_KEYS}
    row["max_abs_torque_nm"] = m.get("max_abs_torque_nm")
    row["max_abs_velocity_rad_s"] = m.get("max_abs_velocity_rad_s")
    row["waist_torque_saturation_frac"] = (m.get("torque_saturation_frac") or {}).get("waist_yaw")
    row["slip_free"] = (
        bool(m.get("completed")) and (m.get("total_foot_yaw_slip_deg") or 0.0) <= SLIP_FREE_DEG
    )
    return row


def scan_cycles(
    cfg: Config, cycles: list[float], *, simulate_walks: bool = True
) -> list[dict[str, Any]]:
    """Each strategy at each of ``cycles`` (s), planned and (``simulate_walks``) simulated:
    the plan's speed and peak |M_z|/T_fcri or the limit it breaks (one line), and the walk's
    metrics; the fastest slip-free cycle of a strategy is its shortest row with
    ``slip_free``."""
    from .planner import plan

    out = []
    for st in STRATEGIES:
        for cyc in cycles:
            c = _with_strategy(cfg, st).with_overrides({"gait.cycle": float(cyc)})
            row: dict[str, Any] = {"strategy": st, "cycle_s": float(cyc)}
            try:
                p = plan(c)
            except AntislipError as exc:
                row["plan_error"] = str(exc)
                out.append(row)
                continue
            row.update(
                speed_kmh=p.summary["speed_kmh"],
                plan_mz_ratio_max=p.summary["mz_ratio_max"],
                waist_max_abs_rad=p.summary.get("waist_max_abs_rad", 0.0),
            )
            if simulate_walks:
                row.update(_simulated(p))
            out.append(row)
    return out


def compare_strategies(
    cfg: Config,
    *,
    simulate_walks: bool = True,
    out_dir: str | Path | None = None,
    cycles: list[float] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Rows per strategy (cycle, speed, the planned peak |M_z|/T_fcri, the waist's peaks, the
    simulated slip) and the plans; with ``cycles`` also every strategy planned and simulated
    at each of those cycles (:func:`scan_cycles`); with ``out_dir`` also
    ``strategies.json``/``.md`` and the figure ``yaw_moment_strategies.png`` (written once
    everything is in)."""
    from .planner import plan

    rows, plans = [], {}
    for st in STRATEGIES:
        c = _with_strategy(cfg, st)
        p = plan(c, 1 if st != "counter_rotation" else None)
        plans[st] = p
        s = p.summary
        row: dict[str, Any] = {
            "strategy": st,
            "swing_x": s["swing_x"],
            "model": s["model"],
            "cycle_s": s["cycle_s"],
            "speed_kmh": s["speed_kmh"],
            "plan_mz_ratio_max": s["mz_ratio_max"],
            "waist_max_abs_rad": s.get("waist_max_abs_rad", 0.0),
            "waist_max_abs_rate_rad_s": s.get("waist_max_abs_rate_rad_s", 0.0),
            "waist_max_abs_torque_nm": s.get("waist_max_abs_torque_nm", 0.0),
        }
        if simulate_walks:
            row.update(_simulated(p))
        rows.append(row)
    base = rows[0]["speed_kmh"]
    for r in rows:
        r["speed_vs_swing_shaping"] = r["speed_kmh"] / base - 1.0
    bound = _bound(cfg, plans)
    scan = scan_cycles(cfg, list(cycles), simulate_walks=simulate_walks) if cycles else []
    if out_dir is not None:
        from .io import atomic_write, write_json
        from .provenance import provenance

        out = Path(out_dir)
        plot_strategies(plans, out / "yaw_moment_strategies.png")
        write_json(
            out / "strategies.json",
            {"provenance": provenance(cfg), "rows": rows, "bound": bound, "scan": scan},
        )
        text = strategies_markdown(rows, bound, scan)
        atomic_write(out / "strategies.md", lambda p_: p_.write_text(text))
    return rows, {"plans": plans, "bound": bound, "scan": scan}


def _bound(cfg: Config, plans: dict[str, Any]) -> dict[str, Any]:
    """What the upper body can cancel: per full stride the share I_u |Δφ| / |K₀| of the swing's
    factor, the peak moment it takes (I_u φ̈), and the I_u ``both`` needs for 4 km/h."""
    from .yaw import moment_factor, upper_body_inertia, waist_schedule, yaw_inertias

    p = plans["both"]
    c = p.config
    r = c.robot
    sched = waist_schedule(c, p.timeline)
    inertia = yaw_inertias(r)
    i_u = upper_body_inertia(r)
    mid = len(p.timeline.swings) // 2  # a full stride
    sw = p.timeline.swings[mid]
    k0 = moment_factor(sw, r.m_leg, *inertia)
    a, b = sched[mid]
    out = {
        "upper_body_yaw_inertia_kgm2": i_u,
        "full_stride_K0_nms2": abs(k0),
        "full_stride_waist_swing_rad": abs(b - a),
        "share_of_K_cancelled": i_u * abs(b - a) / abs(k0),
        "peak_moment_cancelled_nm": float(np.max(np.abs(i_u * p.waist_acc))),
        "peak_swing_leg_moment_nm": float(
            np.max(np.abs(p.mz_three_mass - p.mz_pend)[p.single_support])
        ),
    }
    try:
        need = inertia_for_speed(cfg, 4.0)
        out["upper_body_yaw_inertia_for_4kmh_kgm2"] = need
        out["upper_body_yaw_inertia_for_4kmh_factor"] = need / i_u
    except AntislipError as exc:
        out["upper_body_yaw_inertia_for_4kmh_error"] = str(exc)
    return out


def inertia_for_speed(cfg: Config, speed_kmh: float, *, tol: float = 0.01) -> float:
    """The upper body's yaw inertia, kg m², at which ``both`` reaches ``speed_kmh`` with the
    configured gait (bisection on the trunk's z moment, its x and y moments raised with it to
    keep the inertia physical); :class:`~antislip.errors.InfeasibleGait` if 3× is not enough
    (the default gait's swing, that fast, leaves the legs' reach at about 4×)."""
    from .errors import InfeasibleGait
    from .planner import plan
    from .yaw import upper_body_inertia

    base = _with_strategy(cfg, "both")
    ix, iy, iz = base.robot.segments.trunk_inertia
    f = base.robot.waist.upper_body_fraction
    if base.robot.description is not None:  # the description's upper body, its I_u scaled
        f, iz = 1.0, upper_body_inertia(base.robot)

    def speed(scale: float) -> float:
        z = iz * scale
        if base.robot.description is not None:
            w = replace(base.robot.waist, upper_body_inertia=z)
            c = replace(base, robot=replace(base.robot, waist=w))
        else:
            c = base.with_overrides(
                {"robot.segments.trunk_inertia": [max(ix, z / 2), max(iy, z / 2), z]}
            )
        return plan(c, 1).summary["speed_kmh"]

    lo, hi = 1.0, 3.0
    if speed(lo) >= speed_kmh:
        return f * iz
    if speed(hi) < speed_kmh:
        raise InfeasibleGait(
            "upper-body yaw inertia for the speed", speed_kmh, speed(hi), "km/h",
            "3x the trunk's yaw inertia is not enough",
        )  # fmt: skip
    while hi / lo > 1.0 + tol:
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if speed(mid) < speed_kmh else (lo, mid)
    return f * iz * hi


def plot_strategies(plans: dict[str, Any], path: str | Path) -> Path:
    """The support foot's yaw moment of each strategy over one full stride's single support,
    against the friction band ±T_fcri (Eq. 11)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .io import atomic_write

    fig, ax = plt.subplots(figsize=(7.5, 4.2))
    for st, p in plans.items():
        sw = p.timeline.swings[len(p.timeline.swings) // 2]
        sl = slice(sw.k0, sw.k0 + sw.n)
        t = p.t[sl] - p.t[sw.k0]
        line = ax.plot(t, p.mz_required[sl], label=f"{st} ({p.summary['speed_kmh']:.2f} km/h)")
        ax.plot(t, p.t_fcri[sl], ls=":", color=line[0].get_color(), lw=1)
        ax.plot(t, -p.t_fcri[sl], ls=":", color=line[0].get_color(), lw=1)
    ax.set_xlabel("time from lift-off, s")
    ax.set_ylabel("support-foot yaw moment M_z, N·m")
    ax.set_title("yaw moment of each strategy, dotted: ±T_fcri")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    out = atomic_write(Path(path), lambda p_: fig.savefig(p_, dpi=120, format="png"))
    plt.close(fig)
    return out


def _walk(r: dict[str, Any]) -> str:
    if r["completed"]:
        return "completed"
    what = "fell" if r["fell"] else ("unstable" if r.get("unstable") else "ended early")
    return f"{what} ({r['strides_completed']}/{r['strides_planned']})"


def strategies_markdown(
    rows: list[dict[str, Any]], bound: dict[str, Any], scan: list[dict[str, Any]] | None = None
) -> str:
    """The comparison table, then the upper body's bound, then the cycle scan (if any)."""
    lines = [
        "| strategy | swing | cycle s | speed km/h | vs swing shaping | "
        "planned max \\|M_z\\|/T_fcri | waist max rad | rad/s | N·m | foot slip ° | "
        "waist saturated % | waist tracking mrad | walk |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "completed" not in r:
            walk, slip, sat, track = "not simulated", "—", "—", "—"
        else:
            slip = f"{r['total_foot_yaw_slip_deg']:.3f}"
            sat = f"{100 * (r['waist_torque_saturation_frac'] or 0.0):.1f}"
            track = f"{1000 * (r['waist_max_tracking_error_rad'] or 0.0):.1f}"
            walk = _walk(r)
        lines.append(
            f"| {r['strategy']} | {r['swing_x']} | {r['cycle_s']:.4f} | {r['speed_kmh']:.3f} | "
            f"{100 * r['speed_vs_swing_shaping']:+.1f} % | {r['plan_mz_ratio_max']:.3f} | "
            f"{r['waist_max_abs_rad']:.2f} | {r['waist_max_abs_rate_rad_s']:.2f} | "
            f"{r['waist_max_abs_torque_nm']:.1f} | {slip} | {sat} | {track} | {walk} |"
        )
    lines.append("")
    for k, v in bound.items():
        lines.append(f"- {k}: {v:.4g}" if isinstance(v, float) else f"- {k}: {v}")
    if scan:
        lines += [
            "",
            f"Each strategy at given cycles (slip-free: completed, total slip <= "
            f"{SLIP_FREE_DEG}°):",
            "",
            "| strategy | cycle s | speed km/h | planned max \\|M_z\\|/T_fcri | waist max rad | "
            "foot slip ° | walk | slip-free |",
            "|---|---|---|---|---|---|---|---|",
        ]
        for r in scan:
            if "plan_error" in r:
                lines.append(f"| {r['strategy']} | {r['cycle_s']:.3f} | refused: "
                             f"{r['plan_error']} | | | | | |")  # fmt: skip
                continue
            sim = "completed" in r
            lines.append(
                f"| {r['strategy']} | {r['cycle_s']:.3f} | {r['speed_kmh']:.3f} | "
                f"{r['plan_mz_ratio_max']:.3f} | {r['waist_max_abs_rad']:.3f} | "
                + (f"{r['total_foot_yaw_slip_deg']:.3f} | {_walk(r)} | "
                   f"{'yes' if r['slip_free'] else 'no'} |" if sim else "— | not simulated | — |")
            )  # fmt: skip
        lines.append("")
        for st in STRATEGIES if any("completed" in r for r in scan) else ():
            ok = [r for r in scan if r["strategy"] == st and r.get("slip_free")]
            best = min(ok, key=lambda r: r["cycle_s"]) if ok else None
            lines.append(
                f"- fastest slip-free {st}: "
                + (f"{best['speed_kmh']:.3f} km/h (cycle {best['cycle_s']:.3f} s)" if best
                   else "none of the cycles scanned")
            )  # fmt: skip
    return "\n".join(lines) + "\n"
