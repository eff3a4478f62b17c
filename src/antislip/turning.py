"""The turning study (``antislip turning``): slip against the turning rate, in place and on an arc.

The fastest slip-free turning rate of a gait is |θ| / T_min: the turn per step θ
(``gait.turn_per_step``) over the minimum slip-free step cycle of that turn
(:func:`antislip.cycle.min_slip_free_cycle`, whose swings :mod:`antislip.yaw` shapes against the
friction limit). To show what the limit is worth, :func:`overdriven` keeps that plan's swing
timing, every swing's path parameter s(t), and turns by f·θ with steps of f·S instead: the same
arc (radius S/θ, or in place) at f times the rate, with the same cycle and the same
bang-coast-bang switching. The swing's moment factor K (translation and rotation) then scales
about as f, so for f < 1 the walk keeps the limit with room to spare and for f > 1 its planned
moment exceeds T_fcri about f-fold.

Each row of :func:`turn_study` is one stabilized simulation (``sim.control: stabilized``) of
such a walk; the slip is ``total_foot_yaw_slip_deg``, the feet's yaw change while loaded, so
the commanded turn (made in the air) is not counted in it.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .config import Config
from .errors import AntislipError, ConfigError
from .planner import GaitPlan, _plan, plan
from .swing import landing_samples, lift_samples

__all__ = ["overdriven", "swing_profiles", "turn_study", "turning_markdown", "TURN_FACTORS"]

#: The rate multiples of the study's table (1.0 is the fastest slip-free rate). The planner
#: designs for ``ground.mu_design`` (0.5) on a floor of ``ground.mu_static`` (0.75): a walk
#: f times as fast stays within the floor's friction up to about f = 1.5.
TURN_FACTORS = (0.5, 1.0, 1.3, 1.6, 2.0)


def swing_profiles(p: GaitPlan) -> list[tuple[np.ndarray, np.ndarray]]:
    """Per swing of ``p``, its path parameter s and s̈ (1/s²) over the forward motion's
    samples n_lift to n − n_land: (p − p_a)·d / L² and p̈·d / L² (:mod:`antislip.yaw`)."""
    n_land = landing_samples(p.config.gait.landing_time, p.dt)
    n_lift = lift_samples(p.config.gait.landing_time, p.dt, p.timeline.turns)
    pos = np.stack([p.ankle_left, p.ankle_right])
    acc = np.stack([p.ankle_acc_left, p.ankle_acc_right])
    out = []
    for sw in p.timeline.swings:
        sl = slice(sw.k0 + n_lift, sw.k0 + sw.n - n_land + 1)
        d = sw.p_to[:2] - sw.p_from[:2]
        l2 = float(d @ d)
        out.append(
            (((pos[sw.leg, sl, :2] - sw.p_from[:2]) @ d) / l2, (acc[sw.leg, sl, :2] @ d) / l2)
        )
    return out


def overdriven(p: GaitPlan, factor: float) -> GaitPlan:
    """``p``'s walk on the same arc at ``factor`` times the rate, with ``p``'s swing timing
    (module docstring). The returned plan's ``summary["mz_ratio_max"]`` says by how much it
    exceeds the friction limit; ``summary["overdrive_factor"]`` is ``factor``."""
    if not 0.0 < factor <= 3.0:
        raise ConfigError("factor", factor, "must be in (0, 3]")
    g = p.config.gait
    if g.turn_per_step == 0.0:
        raise ConfigError("gait.turn_per_step", 0.0, "overdriven() needs a turning plan")
    cfg = p.config.with_overrides(
        {
            "gait.turn_per_step": g.turn_per_step * factor,
            "gait.step_length": g.step_length * factor,
            "gait.cycle": p.summary["cycle_s"],
        }
    )
    q = _plan(cfg, profiles=swing_profiles(p))
    return dataclasses.replace(q, summary={**q.summary, "overdrive_factor": factor})


def turn_study(
    cfg: Config, factors=TURN_FACTORS, out_dir=None, progress=None
) -> list[dict[str, Any]]:
    """Rows (rate multiple, turn per step, cycle, rate, the plan's peak |M_z| / T_fcri, the
    simulated slip and how the run ended) of the walk ``cfg`` at its fastest slip-free rate
    and at ``factors`` of it with the same swing timing (:func:`overdriven`); with
    ``out_dir``, ``turning.json`` and ``turning.md`` there (written once all rows are in).
    The fastest rate comes from ``gait.cycle: min``; a numeric ``gait.cycle`` is refused."""
    from .io import atomic_write, write_json
    from .provenance import provenance
    from .sim import simulate

    if cfg.gait.turn_per_step == 0.0:
        raise ConfigError("gait.turn_per_step", 0.0, "the turning study needs a turning walk")
    if cfg.gait.cycle != "min":
        raise ConfigError(
            "gait.cycle", cfg.gait.cycle, "the turning study starts at the fastest rate: use min"
        )
    for f in factors:
        if not 0.0 < f <= 3.0:
            raise ConfigError("--factors", f, "each must be in (0, 3]")
    base = plan(cfg, 1)
    rows = []
    for f in factors:
        try:
            p = base if f == 1.0 else overdriven(base, f)
        except AntislipError as exc:  # e.g. the soles' clearance: said in the row, not raised
            rows.append({"rate_factor": f, "refused": str(exc)})
            if progress is not None:
                progress(f)
            continue
        res = simulate(p)
        m = res.metrics
        s = p.summary
        rows.append(
            {
                "rate_factor": f,
                "turn_per_step_rad": p.config.gait.turn_per_step,
                "step_length_m": p.config.gait.step_length,
                "radius_m": (
                    math.inf
                    if p.config.gait.turn_per_step == 0
                    else p.config.gait.step_length / abs(p.config.gait.turn_per_step)
                ),
                "cycle_s": s["cycle_s"],
                "turn_rate_deg_s": abs(s["turn_rate_deg_s"]),
                "plan_mz_ratio_max": s["mz_ratio_max"],
                "total_foot_yaw_slip_deg": m["total_foot_yaw_slip_deg"],
                "max_stance_foot_yaw_slip_deg": m["max_stance_foot_yaw_slip_deg"],
                "final_yaw_deg": m["final_yaw_deg"],
                "commanded_yaw_deg": math.degrees(p.yaw[-1, 2]),
                "torque_saturation_max_frac": m["torque_saturation_max_frac"],
                "completed": m["completed"],
                "fell": m["fell"],
                "unstable": m["unstable"],
                "strides_completed": m["strides_completed"],
                "strides_planned": m["strides_planned"],
            }
        )
        if progress is not None:
            progress(f)
    if out_dir is not None:
        from pathlib import Path

        out = Path(out_dir)
        write_json(out / "turning.json", {"provenance": provenance(cfg), "rows": rows})
        text = turning_markdown(rows)
        atomic_write(out / "turning.md", lambda p: p.write_text(text))
    return rows


def turning_markdown(rows: list[dict[str, Any]]) -> str:
    """The rate-against-slip table (a run that ended early says so in its ``walk`` column)."""
    lines = [
        "| rate × fastest | turn/step ° | radius m | cycle s | rate °/s | "
        "planned max \\|M_z\\|/T_fcri | foot slip total ° | largest stance ° | "
        "heading ° (commanded) | saturation % | walk |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if "refused" in r:
            lines.append(f"| {r['rate_factor']:g} | refused: {r['refused']} |" + " |" * 9)
            continue
        if r["completed"]:
            walk = "completed"
        elif r["fell"]:
            walk = f"fell ({r['strides_completed']}/{r['strides_planned']} strides)"
        else:
            walk = f"ended early ({r['strides_completed']}/{r['strides_planned']} strides)"
        radius = "in place" if r["step_length_m"] == 0 else f"{r['radius_m']:.2f}"
        lines.append(
            f"| {r['rate_factor']:g} | {math.degrees(r['turn_per_step_rad']):.2f} | {radius} | "
            f"{r['cycle_s']:.4f} | {r['turn_rate_deg_s']:.1f} | {r['plan_mz_ratio_max']:.3f} | "
            f"{r['total_foot_yaw_slip_deg']:.3f} | {r['max_stance_foot_yaw_slip_deg']:.3f} | "
            f"{r['final_yaw_deg']:.1f} ({r['commanded_yaw_deg']:.1f}) | "
            f"{100 * r['torque_saturation_max_frac']:.1f} | {walk} |"
        )
    return "\n".join(lines) + "\n"
