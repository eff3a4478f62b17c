"""Push recovery: the largest push the stabilized Case 1 walk survives, with and without
replanning and step adjustment (``sim.step_adjustment``).

A push of ``duration`` on the trunk's mass centre, forward (+x) or to the left (+y), at mid-walk
(a third into the middle swing, as :mod:`antislip.faults`), over a grid of impulses. Each push
is simulated twice: the stabilizer alone on the plan as planned (``sim.step_adjustment:
false``), and with the replanning that the push detector opens (``true``: the next footholds
moved by the capture-point rule, :mod:`antislip.sim.stabilizer`, item 7). A run survives when
it completes the walk without a fall.

Survival is not monotone in the impulse (a walk is chaotic), so two numbers are reported per
direction and loop: the **threshold** (the largest impulse of the grid below which every push
was survived) and the **largest survived** anywhere on the grid.

``push_study`` writes ``pushes.md`` and ``pushes.json``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .cases import run_jobs
from .config import Config
from .errors import ConfigError
from .faults import mid_walk_time
from .io import atomic_write, write_json

__all__ = ["PUSH_AXES", "push_study", "pushes_markdown", "push_summary"]

#: direction name -> unit force
PUSH_AXES: dict[str, tuple[float, float, float]] = {
    "+x": (1.0, 0.0, 0.0),
    "+y": (0.0, 1.0, 0.0),
    "-y": (0.0, -1.0, 0.0),
}
#: default impulse grids, N*s
DEFAULT_IMPULSES: dict[str, tuple[float, ...]] = {
    "+x": tuple(float(i) for i in range(4, 62, 4)),
    "+y": tuple(float(i) for i in range(2, 31, 2)),
    "-y": tuple(float(i) for i in range(2, 31, 2)),
}
LOOPS = {"stabilizer alone": False, "replanning + step adjustment": True}


def push_study(
    cfg: Config,
    out_dir: str | Path | None = None,
    *,
    axes: Sequence[str] = ("+x", "+y"),
    impulses: dict[str, Sequence[float]] | None = None,
    duration_s: float = 0.1,
    strides: int = 6,
    workers: int = 2,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[list[dict[str, Any]], list[dict[str, Any]]]:
    """Simulate the pushes (module docstring); rows per run and the summary per direction and
    loop. With ``out_dir``, writes ``pushes.md`` and ``pushes.json`` there."""
    for a in axes:
        if a not in PUSH_AXES:
            raise ConfigError("--axes", a, f"must be one of {', '.join(PUSH_AXES)}")
    if not (0.0 < duration_s <= 2.0):
        raise ConfigError("--duration", duration_s, "must be in (0, 2] s")
    grids = {a: tuple((impulses or {}).get(a, DEFAULT_IMPULSES[a])) for a in axes}
    for g in grids.values():
        if not g or any(not (0.0 < i <= 1000.0) for i in g):
            raise ConfigError("--impulses", list(g), "each must be in (0, 1000] N*s")
    cfg = cfg.with_overrides({"gait.steps": int(strides), "sim.control": "stabilized"})
    t_push = mid_walk_time(cfg)
    jobs = []
    for a in axes:
        for imp in grids[a]:
            force = [u * imp / duration_s for u in PUSH_AXES[a]]
            for name, on in LOOPS.items():
                ov = {
                    "sim.push.force": force,
                    "sim.push.time": t_push,
                    "sim.push.duration": duration_s,
                    "sim.step_adjustment": on,
                }
                st = {"mu": cfg.ground.mu_static, "kp": cfg.sim.kp, "kv": cfg.sim.kv}
                jobs.append(
                    (cfg, 1, "stabilized", {**st, "variant": f"{a}|{imp}|{name}", "overrides": ov})
                )
    rows = run_jobs(jobs, workers, (lambda i, n: progress("pushes", i, n)) if progress else None)
    for r in rows:
        a, imp, name = r.pop("variant").split("|")
        r.update({"axis": a, "impulse_ns": float(imp), "loop": name, "push_time_s": t_push})
        r["survived"] = bool(r.get("completed")) and not r.get("fell")
    summary = push_summary(rows)
    if out_dir is not None:
        out = Path(out_dir)
        atomic_write(out / "pushes.md", lambda p: p.write_text(pushes_markdown(rows, summary)))
        write_json(
            out / "pushes.json",
            {
                "duration_s": duration_s,
                "push_time_s": t_push,
                "strides": strides,
                "summary": summary,
                "runs": rows,
            },
        )
    return rows, summary


def push_summary(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    """Per direction and loop: the threshold and the largest survived impulse, N*s."""
    out = []
    for a in dict.fromkeys(r["axis"] for r in rows):
        for name in LOOPS:
            runs = sorted(
                (r for r in rows if r["axis"] == a and r["loop"] == name),
                key=lambda r: r["impulse_ns"],
            )
            threshold = 0.0
            for r in runs:
                if not r["survived"]:
                    break
                threshold = r["impulse_ns"]
            survived = [r["impulse_ns"] for r in runs if r["survived"]]
            out.append(
                {
                    "axis": a,
                    "loop": name,
                    "threshold_ns": threshold,
                    "largest_survived_ns": max(survived) if survived else 0.0,
                    "grid_ns": [r["impulse_ns"] for r in runs],
                }
            )
    return out


def pushes_markdown(rows: list[dict[str, Any]], summary: list[dict[str, Any]]) -> str:
    """The summary table, then every run."""
    from .cases import _fmt

    lines = [
        "| push | loop | threshold N·s | largest survived N·s |",
        "|---|---|---|---|",
    ]
    for s in summary:
        lines.append(
            f"| {s['axis']} | {s['loop']} | {s['threshold_ns']:g} | {s['largest_survived_ns']:g} |"
        )
    lines += [
        "",
        "| push | impulse N·s | loop | survived | total foot slip ° | max \\|yaw\\| ° | "
        "steps moved | largest step change m (x, y) | replans refused |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        if r["survived"]:
            fate = "yes"
        elif r.get("fell"):
            fate = "fell"
        elif r.get("unstable"):
            fate = f"ended: {r.get('instability') or 'unstable'}"
        else:
            fate = r.get("error", "no")
        step = r.get("step_adjustment_max_m")
        lines.append(
            f"| {r['axis']} | {r['impulse_ns']:g} | {r['loop']} | {fate} | "
            f"{_fmt(r.get('total_foot_yaw_slip_deg'), 2)} | {_fmt(r.get('max_abs_yaw_deg'), 2)} | "
            f"{r.get('steps_adjusted', '—') if r.get('steps_adjusted') is not None else '—'} | "
            f"{'—' if step is None else f'{step[0]:.3f}, {step[1]:.3f}'} | "
            f"{r.get('replans_failed', '—') if r.get('replans_failed') is not None else '—'} |"
        )
    return "\n".join(lines) + "\n"
