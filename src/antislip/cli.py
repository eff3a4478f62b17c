"""Command-line interface: ``antislip config|limits|plan|model|simulate|cases|faults|...``.

Every :class:`~antislip.errors.AntislipError` (bad config, infeasible gait, unreachable pose)
becomes one line on stderr and exit code 2 — never a traceback, never a partial output file.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml

from .config import Config, config_to_dict, load_config, parse_set_option
from .errors import AntislipError, ConfigError

__all__ = ["main"]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # one line, exit 2
        self.exit(2, f"{self.prog}: error: {message}\n")


def _add_config_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--config", metavar="F", help="YAML config file (default: Table 1)")
    p.add_argument(
        "--set",
        metavar="KEY=VALUE",
        action="append",
        default=[],
        help="override one value by dotted key, e.g. gait.step_height=0 (repeatable)",
    )


def _load(args: argparse.Namespace) -> Config:
    overrides: dict[str, Any] = {}
    for item in args.set:
        k, v = parse_set_option(item)
        overrides[k] = v
    return load_config(args.config, overrides or None)


def _case(value: str) -> int:
    try:
        c = int(value)
    except ValueError:
        raise ConfigError("--case", value, "must be 1, 2, 3 or 4") from None
    if c not in (1, 2, 3, 4):
        raise ConfigError("--case", value, "must be 1, 2, 3 or 4")
    return c


def cmd_config(args: argparse.Namespace) -> int:
    cfg = _load(args)
    print(yaml.safe_dump(config_to_dict(cfg), sort_keys=False, default_flow_style=False), end="")
    return 0


def cmd_limits(args: argparse.Namespace) -> int:
    from .cycle import min_slip_free_cycle
    from .limits import gait_limits

    cfg = _load(args)
    d: dict[str, Any] = dict(gait_limits(cfg).as_dict())
    found = min_slip_free_cycle(cfg, swing_x="friction")  # what gait.cycle: min gives
    d["step_cycle_min_s"] = found.cycle_s
    d["t_swing_min_s"] = found.n_single_support * cfg.planner.dt
    d["speed_max_kmh"] = found.speed_kmh
    d["model"] = cfg.planner.model
    d["friction_model"] = cfg.planner.friction_model
    # the fastest slip-free turning rate of this turn: |θ| over its minimum cycle
    d["turn_per_step_rad"] = cfg.gait.turn_per_step
    d["turn_rate_max_deg_s"] = math.degrees(abs(cfg.gait.turn_per_step)) / found.cycle_s
    for fm in ("moment_only", "limit_surface"):  # both yaw limits' minimum cycles
        if fm == cfg.planner.friction_model:
            d[f"step_cycle_min_{fm}_s"], d[f"speed_max_{fm}_kmh"] = found.cycle_s, found.speed_kmh
            continue
        try:
            other = min_slip_free_cycle(
                cfg.with_overrides({"planner.friction_model": fm}), swing_x="friction"
            )
            d[f"step_cycle_min_{fm}_s"], d[f"speed_max_{fm}_kmh"] = other.cycle_s, other.speed_kmh
        except AntislipError as exc:  # the other model's own limit: said, not raised
            d[f"step_cycle_min_{fm}_s"] = d[f"speed_max_{fm}_kmh"] = None
            d[f"{fm}_error"] = str(exc)
    if args.json:
        print(json.dumps(d, indent=2))
    else:
        width = max(len(k) for k in d)
        for k, v in d.items():
            print(f"{k:<{width}}  {v:.6g}" if isinstance(v, float) else f"{k:<{width}}  {v}")
    return 0


SIDES = ("left", "right")


def _table1_parameters(cfg: Config) -> dict[str, Any]:
    """The parametric Table 1 robot's parameters, in the keys of ``RobotParameters``."""
    from .limits import sole_polygon

    r, g = cfg.robot, cfg.robot.geometry
    one = {
        what: tuple(config_to_dict(getattr(r.actuators, what)).values())
        for what in ("torque_limit_nm", "velocity_limit_rad_s", "position_limit_rad")
    }
    return {
        "source": "Table 1 (parametric robot)",
        "total_mass_kg": r.m_total,
        "trunk_mass_kg": r.mass.trunk,
        "thigh_mass_kg": r.mass.thigh,
        "shank_foot_mass_kg": r.mass.shank_foot,
        "leg_share": (r.mass.thigh + r.mass.shank_foot) / r.m_total,
        "com_height_m": r.com_height,
        "hip_width_m": g.hip_width,
        "hip_height_m": g.hip_height,
        "thigh_length_m": g.thigh_length,
        "shank_length_m": g.shank_length,
        "ankle_height_m": g.ankle_height,
        "sole_polygon_m": sole_polygon(r.sole).tolist(),
        "sole_source": "config",
        "joint_axes": {s: ("yaw", "roll", "pitch", "pitch", "pitch", "roll") for s in SIDES},
        **{k: dict.fromkeys(SIDES, v) for k, v in one.items()},
    }


def cmd_robot(args: argparse.Namespace) -> int:
    import numpy as np

    from .friction import mean_radius_polygon, t_fcri

    cfg = _load(args)
    if cfg.robot.description is None:
        d = _table1_parameters(cfg)
    else:
        from dataclasses import replace

        from .config import SoleConfig
        from .robot_model import robot_parameters

        derived = robot_parameters(replace(cfg.robot, sole=SoleConfig()))  # the sole as found
        given = cfg.robot.sole.polygon != derived.sole_polygon_m
        d = (robot_parameters(cfg.robot) if given else derived).as_dict()
        d["source"] = cfg.robot.description  # as configured (package:// stays portable)
    # the sole's friction limit at rest in single support (Eqs. 10-12, ground.mu_design)
    rbar = mean_radius_polygon(np.asarray(d["sole_polygon_m"], dtype=float))
    m_pend = d["trunk_mass_kg"] + 2 * d["thigh_mass_kg"]
    m_leg = d["shank_foot_mass_kg"]
    g = cfg.planner.gravity
    d["sole_mean_radius_m"] = rbar
    d["t_fcri_nm"] = float(t_fcri(cfg.ground.mu_design, m_pend, m_leg, m_leg, 0.0, rbar, g))
    if args.json:
        from .io import to_jsonable

        print(json.dumps(to_jsonable(d), indent=2))
        return 0
    print(f"robot: {d['source']}")
    rows = [
        ("total mass", f"{d['total_mass_kg']:.3f} kg"),
        ("trunk (above the hip joints)", f"{d['trunk_mass_kg']:.3f} kg"),
        ("thigh (each)", f"{d['thigh_mass_kg']:.3f} kg"),
        ("shank + foot (each)", f"{d['shank_foot_mass_kg']:.3f} kg"),
        ("leg share (thigh + shank + foot)", f"{d['leg_share']:.3f}"),
        ("pendulum height (trunk + thighs)", f"{d['com_height_m']:.4f} m"),
        ("hip width / hip height", f"{d['hip_width_m']:.4f} / {d['hip_height_m']:.4f} m"),
        ("thigh / shank length", f"{d['thigh_length_m']:.4f} / {d['shank_length_m']:.4f} m"),
        ("ankle height", f"{d['ankle_height_m']:.4f} m"),
        ("sole", f"{len(d['sole_polygon_m'])} vertices, from {d['sole_source']}"),
        ("sole mean radius r̄ (Eq. 12)", f"{d['sole_mean_radius_m']:.4f} m"),
        (f"T_fcri at rest (μ_d {cfg.ground.mu_design:g})", f"{d['t_fcri_nm']:.3f} N*m"),
        ("leg joint axes", "-".join(d["joint_axes"]["left"])),
    ]
    if "leg_joints" in d:
        rows.insert(0, ("feet", f"{d['feet']['left']} / {d['feet']['right']}"))
        rows.append(("left leg joints", ", ".join(d["leg_joints"]["left"])))
    for what, unit in (("torque_limit_nm", "N*m"), ("velocity_limit_rad_s", "rad/s")):
        values = ", ".join(f"{x:g}" for x in d[what]["left"])
        rows.append((what.replace("_", " "), f"{values} {unit}"))
    w = d.get("waist")
    if w:  # a described robot's waist yaw joint (robot.waist_yaw)
        lo, hi = w["position_limit_rad"]
        rows.append((
            "waist yaw joint (robot.waist_yaw)",
            f"{w['joint']}: [{lo:g}, {hi:g}] rad, {w['torque_limit_nm']:g} N*m, "
            f"{w['velocity_limit_rad_s']:g} rad/s; upper body {w['upper_body_mass_kg']:.3f} kg, "
            f"I_u {w['upper_body_yaw_inertia_kgm2']:.4f} kg m^2",
        ))  # fmt: skip
    width = max(len(k) for k, _ in rows)
    for k, v in rows:
        print(f"  {k:<{width}}  {v}")
    return 0


def _print_plan_summary(plan) -> None:
    s = plan.summary
    print(
        f"case {s['case']}: cycle {s['cycle_s']:.4f} s, {s['speed_kmh']:.3f} km/h, "
        f"{s['samples']} samples\n"
        f"  pendulum preview error max x/y: {s['preview_err_max_m'][0] * 1e3:.2f} / "
        f"{s['preview_err_max_m'][1] * 1e3:.2f} mm\n"
        f"  {s['model'].replace('_', '-')} ZMP vs reference (single support) max x/y: "
        f"{s['zmp_model_err_max_m'][0] * 1e3:.2f} / {s['zmp_model_err_max_m'][1] * 1e3:.2f} mm, "
        f"RMS {s['zmp_model_err_rms_m'][0] * 1e3:.2f} / "
        f"{s['zmp_model_err_rms_m'][1] * 1e3:.2f} mm\n"
        f"  peak |M_z| / T_fcri in single support: {s['mz_ratio_max']:.4f}"
    )
    search = s.get("cycle_search")
    if search:
        print(
            f"  gait.cycle: min -> {search['cycle_s']:.4f} s, the shortest slip-free cycle of "
            f"the friction swing ({search['plans_tried']} plans searched from the M_z^pend = 0 "
            f"bound {search['bound_s']:.4f} s)"
        )


def cmd_plan(args: argparse.Namespace) -> int:
    from .planner import plan

    cfg = _load(args)
    p = plan(cfg, args.case)
    p.save(args.out, plots=not args.no_plots)
    _print_plan_summary(p)
    print(f"wrote {Path(args.out) / 'plan.npz'}, plan.json and plots")
    return 0


def cmd_model(args: argparse.Namespace) -> int:
    from .sim import write_mjcf

    path = write_mjcf(_load(args), args.out)
    print(f"wrote {path}  (view: python -m mujoco.viewer --mjcf {path})")
    return 0


def _sim_progress(desc: str, enabled: bool):
    from tqdm import tqdm

    bar = tqdm(
        total=1000,
        desc=desc,
        unit="‰",
        disable=not enabled,
        leave=False,
        bar_format="{desc}: {percentage:3.0f}%|{bar}| {elapsed}<{remaining}",
    )

    def cb(frac: float) -> None:
        bar.update(int(frac * 1000) - bar.n)

    return bar, cb


def _print_sim_metrics(m: dict) -> None:
    def f(k: str, scale: float = 1.0, unit: str = "", digits: int = 3) -> str:
        v = m.get(k)
        return "—" if v is None else f"{v * scale:.{digits}f}{unit}"

    if m.get("completed"):
        walked = f"completed {m.get('strides_completed')} of {m.get('strides_planned')} strides"
    elif m.get("fell"):
        walked = (
            f"FELL at t = {f('fall_time_s', unit=' s', digits=2)} after "
            f"{m.get('strides_completed')} of {m.get('strides_planned')} strides"
        )
    else:
        walked = f"ENDED EARLY ({m.get('instability')})"
    print(
        f"  {m.get('control', '').replace('_', ' ')}: {walked}\n"
        f"  yaw max |{f('max_abs_yaw_deg', unit='°')}|, final {f('final_yaw_deg', unit='°')}; "
        f"foot slip total {f('total_foot_yaw_slip_deg', unit='°')}, largest stance "
        f"{f('max_stance_foot_yaw_slip_deg', unit='°')}\n"
        f"  CoP margin min {f('min_cop_edge_margin_m', 1e3, ' mm', 1)}; ZMP error max/RMS "
        f"{f('max_zmp_error_m', 1e3, '', 1)}/{f('rms_zmp_error_m', 1e3, ' mm', 1)}; "
        f"torque saturation {f('torque_saturation_max_frac', 100, ' %', 2)}; "
        f"distance {f('distance_m', unit=' m', digits=2)}; "
        f"{f('realtime_factor', unit='x', digits=2)} real time"
    )


def cmd_simulate(args: argparse.Namespace) -> int:
    from .planner import plan
    from .sim import simulate

    cfg = _load(args)
    if args.control is not None:
        cfg = cfg.with_overrides({"sim.control": args.control})
    p = plan(cfg, args.case)
    bar, cb = _sim_progress("simulate", not args.quiet)
    res = simulate(p, progress=cb)
    bar.close()
    res.save(args.out)
    print(f"case {args.case}: wrote {Path(args.out) / 'sim.npz'} and metrics.json")
    _print_sim_metrics(res.metrics)
    return 0


def _controls(value: str) -> tuple[str, ...]:
    if value == "both":
        return ("stabilized", "open_loop")
    if value in ("stabilized", "open_loop", "wbc"):
        return (value,)
    raise ConfigError("--control", value, "must be stabilized, open_loop, wbc or both")


def _stage_bars(enabled: bool):
    """One tqdm bar per study stage; returns (callback, close)."""
    from tqdm import tqdm

    bars: dict[str, Any] = {}

    def cb(stage: str, done: int, total: int) -> None:
        if stage not in bars:
            bars[stage] = tqdm(
                total=total, desc=stage, unit="run", disable=not enabled, leave=False
            )
        bars[stage].update(done - bars[stage].n)

    def close() -> None:
        for b in bars.values():
            b.close()

    return cb, close


def cmd_cases(args: argparse.Namespace) -> int:
    from .cases import cases_markdown, run_cases

    cfg = _load(args)
    controls = _controls(args.control)
    if args.workers < 1:
        raise ConfigError("--workers", args.workers, "must be >= 1")
    cb, close = _stage_bars(not args.quiet)
    try:
        runs, robust = run_cases(
            cfg,
            args.out,
            controls=controls,
            video=args.video,
            robust=args.robustness,
            workers=args.workers,
            progress=cb,
        )
    finally:
        close()
    print(cases_markdown([r.row for r in runs], robust), end="")
    print(f"wrote {Path(args.out)}/cases.md, cases.csv, cases.json and the figures")
    return 0


def _at_least_one(args: argparse.Namespace, *names: str) -> None:
    """Each named whole-number option >= 1, or a one-line error naming it."""
    for name in names:
        if getattr(args, name) < 1:
            raise ConfigError(f"--{name}", getattr(args, name), "must be >= 1")


def cmd_faults(args: argparse.Namespace) -> int:
    from .faults import fault_study, faults_markdown

    cfg = _load(args)
    _at_least_one(args, "workers", "strides")
    cb, close = _stage_bars(not args.quiet)
    try:
        rows = fault_study(
            cfg,
            args.out,
            controls=_controls(args.control),
            strides=args.strides,
            workers=args.workers,
            progress=cb,
        )
    finally:
        close()
    print(faults_markdown(rows), end="")
    print(f"wrote {Path(args.out)}/faults.md and faults.json")
    return 0


def cmd_pushes(args: argparse.Namespace) -> int:
    from .pushes import push_study, pushes_markdown

    cfg = _load(args)
    _at_least_one(args, "workers", "strides")
    axes = [a.strip() for a in args.axes.split(",") if a.strip()]
    cb, close = _stage_bars(not args.quiet)
    try:
        rows, summary = push_study(
            cfg,
            args.out,
            axes=axes,
            duration_s=args.duration,
            strides=args.strides,
            workers=args.workers,
            progress=cb,
        )
    finally:
        close()
    print(pushes_markdown(rows, summary).split("\n\n")[0])
    print(f"wrote {Path(args.out)}/pushes.md and pushes.json")
    return 0


def cmd_turning(args: argparse.Namespace) -> int:
    from .turning import turn_study, turning_markdown

    cfg = _load(args)
    _at_least_one(args, "strides")
    cfg = cfg.with_overrides({"gait.steps": args.strides})
    factors = _floats("--factors", args.factors)
    from tqdm import tqdm

    bar = tqdm(desc="turning", total=len(factors), unit="walk", leave=False, disable=args.quiet)
    try:
        rows = turn_study(cfg, factors, out_dir=args.out, progress=lambda f: bar.update(1))
    finally:
        bar.close()
    print(turning_markdown(rows), end="")
    print(f"wrote {Path(args.out)}/turning.md and turning.json")
    return 0


def cmd_strategies(args: argparse.Namespace) -> int:
    from .strategies import compare_strategies, strategies_markdown

    cfg = _load(args)
    _at_least_one(args, "strides")
    cfg = cfg.with_overrides({"gait.steps": args.strides})
    cycles = _floats("--cycles", args.cycles) if args.cycles else None
    if cycles is not None and not all(0.0 < c <= 10.0 for c in cycles):
        raise ConfigError("--cycles", args.cycles, "each step cycle must be in (0, 10] s")
    rows, extra = compare_strategies(
        cfg, simulate_walks=not args.no_sim, out_dir=args.out, cycles=cycles
    )
    if not args.quiet:
        print(strategies_markdown(rows, extra["bound"]), end="")
    print(f"wrote {Path(args.out)}/strategies.md, strategies.json and yaw_moment_strategies.png")
    return 0


def _floats(key: str, value: str) -> list[float]:
    try:
        out = [float(v) for v in value.split(",") if v.strip()]
    except ValueError:
        raise ConfigError(key, value, "must be a comma-separated list of numbers") from None
    if not out:
        raise ConfigError(key, value, "must name at least one number")
    return out


def cmd_limit_surface(args: argparse.Namespace) -> int:
    from .sim.breakaway import breakaway_markdown, breakaway_study

    cfg = _load(args)
    sole = cfg.robot.sole
    if sole.polygon is not None:
        raise ConfigError("robot.sole.polygon", sole.polygon, "limit-surface measures a rectangle")
    mu = cfg.ground.mu_static if args.mu is None else float(args.mu)
    directions = [d.strip() for d in args.directions.split(",") if d.strip()]
    cop = None if args.cop is None else _floats("--cop", args.cop)
    if cop is not None and len(cop) != 2:
        raise ConfigError("--cop", args.cop, "must be X,Y (m, sole frame)")
    from tqdm import tqdm

    bar = tqdm(desc="breakaway", unit="case", leave=False, disable=args.quiet)

    def tick(done: int, total: int) -> None:
        bar.total = total
        bar.update(done - bar.n)

    try:
        rows = breakaway_study(
            _floats("--loads", args.loads),
            mu,
            _floats("--fractions", args.fractions),
            directions,
            sole_length_m=sole.length,
            sole_width_m=sole.width,
            cop_m=cop,
            out_dir=args.out,
            progress=tick,
        )
    finally:
        bar.close()
    print(breakaway_markdown(rows), end="")
    print(f"wrote {Path(args.out)}/limit_surface.json, .md and .png")
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    from .cases import cases_markdown, run_cases

    cfg = _load(args)
    out = Path(args.out)
    from .planner import plan
    from .sim import simulate

    p = plan(cfg, 1)
    p.save(out / "plan-case1")
    _print_plan_summary(p)
    bar, cb = _sim_progress("simulate case 1", True)
    res = simulate(p, progress=cb)
    bar.close()
    res.save(out / "sim-case1")
    print("simulated case 1:")
    _print_sim_metrics(res.metrics)
    cb2, close = _stage_bars(True)
    try:
        runs, robust = run_cases(cfg, out / "cases", controls=("stabilized", "open_loop"),
                                 video=False, robust=False, friction_curve=False,
                                 progress=cb2)  # fmt: skip
    finally:
        close()
    print(cases_markdown([r.row for r in runs], robust), end="")
    print(f"outputs in {out}/ (plan-case1, sim-case1, cases)")
    print(
        "slip against floor friction (48 walks) and the robustness grid: "
        "antislip cases --out DIR --robustness"
    )
    return 0


def cmd_fastest(args: argparse.Namespace) -> int:
    from .fastest import fastest_gait

    cfg = _load(args)
    from tqdm import tqdm

    bars: list = []  # created at the first evaluation, after the input has been validated

    def tick(i: int, rec: dict) -> None:
        if not bars:
            bars.append(
                tqdm(
                    total=cfg.fastest.max_evaluations,
                    desc="fastest",
                    unit="plan",
                    leave=False,
                    disable=args.quiet,
                )
            )
        bars[0].update(1)

    try:
        res = fastest_gait(cfg, progress=tick)
    finally:
        for b in bars:
            b.close()
    out = Path(args.out)
    path = res.write_yaml(out / "fastest.yaml")
    from .io import write_json
    from .provenance import provenance

    write_json(
        out / "fastest.json",
        {
            "provenance": provenance(res.config),
            "speed_kmh": res.speed_kmh,
            "step_length": res.step_length,
            "cycle": res.cycle,
            "double_support_ratio": res.double_support_ratio,
            "step_height": res.step_height,
            "slack": res.constraints,
            "active": res.active,
            "evaluations": res.evaluations,
            "optimizer": res.message,
            "history": res.history,
        },
    )
    print(
        f"fastest slip-free gait ({cfg.gait.swing_x} swing, {cfg.planner.model} model): "
        f"{res.speed_kmh:.3f} km/h\n"
        f"  step length {res.step_length:.4f} m, cycle {res.cycle:.4f} s, double support "
        f"{res.double_support_ratio:.3f}, step height {res.step_height:.4f} m\n"
        f"  binding: {'; '.join(res.active)}\n"
        f"  slack: "
        + ", ".join(f"{k} {v:.4g}" for k, v in res.constraints.items())
        + f"\n  {res.evaluations} plans evaluated; wrote {path} (antislip simulate --config {path})"
    )
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import run_sweep

    summary = run_sweep(
        args.grid, args.out, workers=args.workers, scheduler=args.scheduler, progress=not args.quiet
    )
    print(
        f"{summary['total']} runs: {summary['done_before']} already done, "
        f"{summary['computed']} computed, {summary['errors']} with errors; "
        f"rows in {summary['results']}"
    )
    return 0


def cmd_legmass(args: argparse.Namespace) -> int:
    from .legmass import leg_mass_study

    res = leg_mass_study(args.results, args.out)
    print(res["conclusion"])
    print(f"wrote {res['plot']} and {res['table']}")
    return 0


def build_parser() -> argparse.ArgumentParser:
    ap = _Parser(prog="antislip", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="cmd", required=True, parser_class=_Parser)

    p = sub.add_parser("config", help="print the resolved configuration")
    _add_config_args(p)
    p.add_argument("--show", action="store_true", help="print the full resolved config (default)")
    p.set_defaults(func=cmd_config)

    p = sub.add_parser("robot", help="the robot's derived parameters (three masses, sole, limits)")
    _add_config_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_robot)

    p = sub.add_parser("limits", help="yaw-friction speed limits of a config")
    _add_config_args(p)
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(func=cmd_limits)

    p = sub.add_parser("plan", help="plan a walk and write plan.npz, plan.json and plots")
    _add_config_args(p)
    p.add_argument("--case", type=str, default=None, help="paper case 1-4")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=cmd_plan)

    p = sub.add_parser("model", help="write the MuJoCo model (MJCF with floor)")
    _add_config_args(p)
    p.add_argument("--out", required=True, metavar="robot.xml")
    p.set_defaults(func=cmd_model)

    p = sub.add_parser("simulate", help="plan and simulate one case in MuJoCo")
    _add_config_args(p)
    p.add_argument("--case", type=str, default="1", help="paper case 1-4 (default 1)")
    p.add_argument(
        "--control",
        choices=("stabilized", "open_loop", "wbc"),
        default=None,
        help="closed loop (stabilizer), torque-level whole-body control (wbc), or the paper's "
        "open-loop replay (default: sim.control)",
    )
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("cases", help="the paper's four-case study in MuJoCo")
    _add_config_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument(
        "--control",
        default="both",
        metavar="LOOP",
        help="stabilized | open_loop | both (default both)",
    )
    p.add_argument("--video", action="store_true", help="also render an MP4 of Case 1")
    p.add_argument(
        "--robustness",
        action="store_true",
        help="repeat every case over 4 floors x 3 servo gains x 3 model/sensor variants",
    )
    p.add_argument("--workers", type=int, default=2, help="processes for the repeated runs")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_cases)

    p = sub.add_parser("faults", help="long Case 1 walks under each fault alone")
    _add_config_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--strides", type=int, default=50, help="strides per walk (default 50)")
    p.add_argument(
        "--control", default="both", metavar="LOOP", help="stabilized | open_loop | both"
    )
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_faults)

    p = sub.add_parser(
        "pushes", help="largest push survived, with and without replanning + step adjustment"
    )
    _add_config_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--axes", default="+x,+y", help="push directions: +x, +y, -y (default +x,+y)")
    p.add_argument("--duration", type=float, default=0.1, help="push duration, s (default 0.1)")
    p.add_argument("--strides", type=int, default=6, help="strides per walk (default 6)")
    p.add_argument("--workers", type=int, default=2, help="processes (default 2)")
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.set_defaults(func=cmd_pushes)

    p = sub.add_parser(
        "limit-surface",
        help="the sole's yaw breakaway under a tangential load, against the limit surface",
    )
    _add_config_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--loads", default="300,700", help="normal loads, N (default 300,700)")
    p.add_argument("--mu", type=float, default=None, help="friction (default ground.mu_static)")
    p.add_argument("--fractions", default="0,0.3,0.6", help="f_t / (mu N) (default 0,0.3,0.6)")
    p.add_argument("--directions", default="x,y", help="f_t directions: x, y (default x,y)")
    p.add_argument(
        "--cop",
        default=None,
        metavar="X,Y",
        help="centre of pressure, m, sole frame (default the centre: uniform pressure)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_limit_surface)

    p = sub.add_parser(
        "turning", help="foot slip against the turning rate, up to 1.3x the fastest slip-free"
    )
    _add_config_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--strides", type=int, default=20, help="strides per walk (default 20)")
    p.add_argument(
        "--factors",
        default="0.5,1,1.3,1.6,2",
        help="rates as multiples of the fastest slip-free (default 0.5,1,1.3,1.6,2)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=cmd_turning)

    p = sub.add_parser(
        "strategies",
        help="swing shaping, upper-body counter-rotation and both, on the robot with a waist",
    )
    _add_config_args(p)
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--strides", type=int, default=20, help="strides per walk (default 20)")
    p.add_argument("--no-sim", action="store_true", help="plan only (no MuJoCo walks)")
    p.add_argument(
        "--cycles",
        default=None,
        metavar="C1,C2,...",
        help="also plan and simulate every strategy at these step cycles, s",
    )
    p.add_argument("--quiet", action="store_true", help="print only where the files went")
    p.set_defaults(func=cmd_strategies)

    p = sub.add_parser("fastest", help="fastest slip-free gait of the configured robot")
    _add_config_args(p)
    p.add_argument("--out", default="antislip-fastest", metavar="DIR")
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_fastest)

    p = sub.add_parser("sweep", help="plan + simulate a parameter grid on Dask")
    p.add_argument("grid", metavar="GRID.yaml")
    p.add_argument("--out", required=True, metavar="DIR")
    p.add_argument("--workers", type=int, default=2, help="local cluster workers (default 2)")
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="use an existing Dask cluster, e.g. tcp://127.0.0.1:8786",
    )
    p.add_argument("--quiet", action="store_true")
    p.set_defaults(func=cmd_sweep)

    p = sub.add_parser("legmass", help="plot the leg-mass study from a sweep's results")
    p.add_argument("results", metavar="DIR", help="the sweep's --out directory")
    p.add_argument("--out", default=None, metavar="DIR", help="default: the results directory")
    p.set_defaults(func=cmd_legmass)

    p = sub.add_parser("demo", help="the main job: plan, simulate and the four-case study")
    _add_config_args(p)
    p.add_argument("--out", default="antislip-demo", metavar="DIR")
    p.set_defaults(func=cmd_demo)
    return ap


#: Commands whose ``--out`` names a file (the others name a directory).
_OUT_FILE = {"model"}


def _check_out(cmd: str, value: str | None) -> None:
    """Refuse an ``--out`` that cannot be written before any work is done (nothing is
    created here: a refused run leaves no file or directory)."""
    if value is None:
        return
    path = Path(value)
    want_dir = cmd not in _OUT_FILE
    if path.exists():
        if want_dir and not path.is_dir():
            raise ConfigError("--out", value, "is an existing file, not a directory")
        if not want_dir and path.is_dir():
            raise ConfigError("--out", value, "is a directory, not a file")
    parent = path if want_dir and path.is_dir() else path.parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise ConfigError("--out", value, f"{parent} is a file, not a directory")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise ConfigError("--out", value, f"{parent} is not writable")


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``antislip`` command; returns the exit code.

    Exit codes: 0 done, 2 bad input / infeasible gait / a file that cannot be written (one line
    on stderr), 3 an internal error (one line; ``ANTISLIP_DEBUG=1`` shows the traceback), 130
    interrupted. Library warnings are kept off stderr while the command runs and printed, one
    line each, after it succeeds."""
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless offscreen rendering (before mujoco)
    ap = build_parser()
    args = ap.parse_args(argv)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        rc = _run(args)
    if rc == 0:
        for msg in dict.fromkeys(f"{w.category.__name__}: {w.message}" for w in caught):
            print(f"antislip: warning: {msg}", file=sys.stderr)
    return rc


def _run(args: argparse.Namespace) -> int:
    try:
        if getattr(args, "case", None) is not None:
            args.case = _case(args.case)
        _check_out(args.cmd, getattr(args, "out", None))
        return int(args.func(args) or 0)
    except AntislipError as exc:
        print(f"antislip: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("antislip: interrupted", file=sys.stderr)
        return 130
    except MemoryError:
        print("antislip: out of memory (a smaller walk: fewer gait.steps)", file=sys.stderr)
        return 2
    except OSError as exc:  # a file that cannot be written (disk full, permissions)
        where = f" {exc.filename}" if exc.filename else ""
        print(f"antislip: cannot write{where}: {exc.strerror or exc}", file=sys.stderr)
        return 2
    except Exception as exc:  # a bug: still one line, the traceback on request
        if os.environ.get("ANTISLIP_DEBUG"):
            raise
        print(
            f"antislip: internal error: {type(exc).__name__}: {exc} (please report it; "
            "ANTISLIP_DEBUG=1 shows the traceback)",
            file=sys.stderr,
        )
        return 3


if __name__ == "__main__":
    raise SystemExit(main())
