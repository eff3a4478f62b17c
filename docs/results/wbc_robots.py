"""The whole-body controller against the stabilizer on the example robots (issue 25's table).

Each row is one simulated walk of ``gait.steps: 10`` in MuJoCo: a robot, a gait, a controller.

- robots: the Table 1 robot (the default config), Romeo and the G1 (``examples/``);
- gaits: the robot's example steps at a 1 s cycle, and at its minimum slip-free cycle
  (``gait.cycle: min``, three-mass and, for the G1, multibody);
- controllers: ``stabilized`` (position servos), ``wbc`` (torque drives, the yaw limit a QP
  constraint) and ``wbc`` without the yaw limit (``sim.wbc.yaw_limit: false``, the ablation).

Usage, from the repository root (about 10 minutes on 2 cores):

    python docs/results/wbc_robots.py [--out docs/results/wbc_robots] [--steps 10]

It writes ``table.md`` and ``rows.json``; a walk that falls says so (``FELL at t s``).
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[2]
EXAMPLES = ROOT / "examples"

#: (robot, config file or None, gait name, overrides)
GAITS = [
    ("Table 1", None, "example steps, minimum cycle", {}),
    ("Romeo", "romeo.yaml", "example steps, 1 s cycle", {"gait.cycle": 1.0}),
    ("Romeo", "romeo.yaml", "example steps, minimum cycle", {}),
    ("G1", "g1.yaml", "example steps, 1 s cycle", {"gait.cycle": 1.0}),
    ("G1", "g1.yaml", "example steps, minimum cycle", {}),
    (
        "G1",
        "g1.yaml",
        "example steps, multibody minimum cycle",
        {"planner.model": "multibody", "gait.cycle": "min"},
    ),
]
CONTROLS = [
    ("stabilized", {"sim.control": "stabilized"}),
    ("wbc", {"sim.control": "wbc"}),
    ("wbc, no yaw limit", {"sim.control": "wbc", "sim.wbc.yaw_limit": False}),
]


def run_one(job: tuple) -> dict:
    robot, config, gait, over, control, cover, steps = job
    warnings.simplefilter("ignore")
    from antislip import load_config, plan
    from antislip.sim import simulate

    cfg = load_config(
        None if config is None else EXAMPLES / config,
        overrides={"gait.steps": steps, **over, **cover},
    )
    p = plan(cfg)
    r = simulate(p)
    m = r.metrics
    # the plan's own demand on the drives: its inverse-dynamics torques and its joint speeds
    # over the drives' limits (MuJoCo's inverse dynamics, the feed-forward of sim/inverse.py)
    from antislip.sim.controllers import joint_reference
    from antislip.sim.model import build_model, leg_limits

    ref = joint_reference(
        p,
        build_model(cfg.with_overrides({"sim.control": "stabilized", "sim.actuation": "auto"})),
        feedforward_mode="inverse_dynamics",
        compensate_pads=False,
        kp=cfg.sim.kp,
        kv=cfg.sim.kv,
    )
    tau_max, v_max = leg_limits(cfg)
    tau_share = np.abs(ref.tau_ff).max(axis=0) / tau_max
    j_tau = int(np.argmax(tau_share))
    return {
        "robot": robot,
        "gait": gait,
        "control": control,
        "cycle_s": float(p.config.gait.cycle),
        "speed_kmh": float(p.summary["speed_kmh"]),
        "steps": steps,
        "completed": bool(m["completed"]),
        "fell": bool(m["fell"]),
        "fall_time_s": m["fall_time_s"],
        "instability": m["instability"],
        "sim_time_s": float(m["sim_time_s"]),
        "planned_time_s": float(p.t.size * p.dt),
        "total_foot_yaw_slip_deg": float(m["total_foot_yaw_slip_deg"]),
        "max_mz_ratio": float(m["max_mz_ratio"]),
        "yaw_bound_active_share": m.get("wbc_yaw_bound_active_share"),
        "realtime_factor": float(m["realtime_factor"]),
        "plan_torque_over_effort": float(tau_share[j_tau]),
        "plan_torque_joint": p.joint_names[j_tau],
        "plan_speed_over_limit": float(np.max(np.abs(ref.qd) / v_max)),
        "provenance": m["provenance"],
    }


def markdown(rows: list[dict]) -> str:
    head = (
        "| robot | gait | cycle (s) | km/h | plan's peak τ / effort | control | walk | "
        "total foot slip (°) | max M_z / μ_s N r̄ | yaw bound active | real time |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    out = []
    for r in rows:
        if r["completed"]:
            walk = f"walked {r['steps']} steps"
        elif r["fell"]:
            walk = f"**FELL at {r['fall_time_s']:.2f} s** of {r['planned_time_s']:.2f}"
        else:
            walk = f"**ENDED EARLY at {r['sim_time_s']:.2f} s** ({r['instability']})"
        act = r["yaw_bound_active_share"]
        out.append(
            f"| {r['robot']} | {r['gait']} | {r['cycle_s']:.3f} | {r['speed_kmh']:.2f} | "
            f"{r['plan_torque_over_effort']:.2f} ({r['plan_torque_joint']}) | "
            f"{r['control']} | {walk} | {r['total_foot_yaw_slip_deg']:.3f} | "
            f"{r['max_mz_ratio']:.2f} | {'—' if act is None else f'{100 * act:.1f} %'} | "
            f"{r['realtime_factor']:.2f}x |"
        )
    return head + "\n".join(out) + "\n"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "results" / "wbc_robots"))
    ap.add_argument("--steps", type=int, default=10)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    jobs = [
        (robot, config, gait, over, name, cover, args.steps)
        for robot, config, gait, over in GAITS
        for name, cover in CONTROLS
    ]
    with ProcessPoolExecutor(args.workers) as ex:
        rows = list(ex.map(run_one, jobs))
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    (out / "rows.json").write_text(json.dumps(rows, indent=1) + "\n")
    (out / "table.md").write_text(markdown(rows))
    print(markdown(rows), end="")
    return 0


if __name__ == "__main__":
    sys.exit(main())
