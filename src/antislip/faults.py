"""Long walks under faults: Case 1 over ``--strides`` strides, nominal and under each fault alone.

The faults (each alone, the rest nominal), at mid-walk where they have a time: a third into the
middle swing of the walk.

- floors of static friction 0.6, 1.0 and 2.0 (the whole walk), and a floor whose friction drops
  from 0.75 to 0.6 at mid-walk (``sim.floor_change``);
- a 40 N push for 0.2 s on the trunk's mass centre, forward (+x), to the left (+y) and to the
  right (−y) (``sim.push``);
- the simulated robot 10 % heavier and 10 % lighter than the model the planner and the
  stabilizer use (``sim.model_error.mass_scale``);
- sensor noise of 0.2° (IMU), 0.5°/s (gyro), 5 N and 0.5 N*m (F/T), 1e-4 rad (encoders), and
  one control step of sensor-to-command latency.

``fault_study`` runs them in each requested loop and writes ``faults.md`` and ``faults.json``.
A walk that falls or ends early says so in the table.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

from .cases import CONTROLS, PAPER_NOISE, run_jobs
from .config import Config
from .io import atomic_write, write_json
from .planner import plan

__all__ = ["FAULTS", "fault_settings", "fault_study", "faults_markdown", "mid_walk_time"]

_PUSH = 40.0  # [N]
_PUSH_S = 0.2  # [s]

#: name -> overrides; "MID" stands for the mid-walk time
FAULTS: dict[str, dict[str, Any]] = {
    "nominal": {},
    "floor μ_s 0.6": {"ground.mu_static": 0.6},
    "floor μ_s 1.0": {"ground.mu_static": 1.0},
    "floor μ_s 2.0": {"ground.mu_static": 2.0},
    "floor drops to μ_s 0.6": {"sim.floor_change.time": "MID", "sim.floor_change.mu_static": 0.6},
    "push +x 40 N, 0.2 s": {"sim.push.force": [_PUSH, 0.0, 0.0], "sim.push.time": "MID"},
    "push +y 40 N, 0.2 s": {"sim.push.force": [0.0, _PUSH, 0.0], "sim.push.time": "MID"},
    "push −y 40 N, 0.2 s": {"sim.push.force": [0.0, -_PUSH, 0.0], "sim.push.time": "MID"},
    "mass +10 %": {"sim.model_error.mass_scale": 1.1},
    "mass −10 %": {"sim.model_error.mass_scale": 0.9},
    "sensor noise": dict(PAPER_NOISE),
    "latency 1 step": {"sim.latency_steps": 1},
}


def mid_walk_time(cfg: Config) -> float:
    """A third into the middle swing of the walk, s."""
    p = plan(cfg, 1)
    sw = p.timeline.swings[len(p.timeline.swings) // 2]
    return (sw.k0 + sw.n // 3) * p.dt


def fault_settings(cfg: Config) -> list[dict[str, Any]]:
    """The settings of :data:`FAULTS` for ``cfg`` (mid-walk time resolved)."""
    t_mid = mid_walk_time(cfg)
    out = []
    for name, ov in FAULTS.items():
        ov = {k: (t_mid if v == "MID" else v) for k, v in ov.items()}
        if "sim.push.force" in ov:
            ov["sim.push.duration"] = _PUSH_S
        mu = ov.pop("ground.mu_static", cfg.ground.mu_static)
        out.append({"mu": mu, "kp": cfg.sim.kp, "kv": cfg.sim.kv, "variant": name, "overrides": ov})
    return out


def fault_study(
    cfg: Config,
    out_dir: str | Path | None = None,
    *,
    controls: Sequence[str] = CONTROLS,
    strides: int = 50,
    workers: int = 2,
    progress: Callable[[str, int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Run the faults of :data:`FAULTS` (Case 1, ``strides`` strides) in each loop.

    Returns one row per fault and loop (the case-table columns plus ``fault``); with
    ``out_dir``, also writes ``faults.md`` and ``faults.json`` there.
    """
    cfg = cfg.with_overrides({"gait.steps": int(strides)})
    settings = fault_settings(cfg)
    jobs = [(cfg, 1, ctrl, st) for ctrl in controls for st in settings]
    rows = run_jobs(jobs, workers, (lambda i, n: progress("faults", i, n)) if progress else None)
    for r in rows:
        r["fault"] = r.pop("variant")
    if out_dir is not None:
        out = Path(out_dir)
        atomic_write(out / "faults.md", lambda p: p.write_text(faults_markdown(rows)))
        write_json(out / "faults.json", {"strides": strides, "faults": rows})
    return rows


def faults_markdown(rows: list[dict[str, Any]]) -> str:
    """The fault table as Markdown."""
    from .cases import _fmt, _mm, _pct, _walk

    lines = [
        "| fault | loop | walked (strides) | total foot slip ° | max stance slip ° | "
        "max \\|yaw\\| ° | min CoP margin mm | ZMP err RMS mm | torque sat. |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for r in rows:
        lines.append(
            f"| {r['fault']} | {r['control']} | {_walk(r)} | "
            f"{_fmt(r.get('total_foot_yaw_slip_deg'), 3)} | "
            f"{_fmt(r.get('max_stance_foot_yaw_slip_deg'), 3)} | "
            f"{_fmt(r.get('max_abs_yaw_deg'), 3)} | "
            f"{_fmt(_mm(r.get('min_cop_edge_margin_m')), 1)} | "
            f"{_fmt(_mm(r.get('rms_zmp_error_m')), 1)} | "
            f"{_fmt(_pct(r.get('torque_saturation_max_frac')), 2)} % |"
        )
    return "\n".join(lines) + "\n"
