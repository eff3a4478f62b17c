"""Benchmark: a 6-stride dense plan with IK of each example URDF robot (three-mass model).

Prints, per robot of ``examples/`` (Romeo, G1) and for the Table 1 robot, the median wall time
of ``antislip.plan`` at a fixed cycle (the cycle search excluded), the samples, the time per
sample, and how much of it the leg IK (``LegIK.solve``) takes. The description is loaded and
the IK model built before timing (both are cached per config). The comparison with placo's
walk pattern generator on the same URDF, asked for in issue 10, is not written yet.

    python benchmarks/bench_robot.py [--repeat 7]
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import antislip

EXAMPLES = Path(__file__).parents[1] / "examples"


def _median(fn, repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    args = ap.parse_args()
    robots = {"Table 1": None, "Romeo": EXAMPLES / "romeo.yaml", "G1": EXAMPLES / "g1.yaml"}
    print(f"{'robot':<8} {'samples':>8} {'plan ms':>9} {'us/sample':>10} {'IK ms':>8}")
    for name, path in robots.items():
        cfg = antislip.load_config(path)
        cycle = antislip.plan(cfg, case=1).summary["cycle_s"]  # warm: gains, model, IK
        cfg = cfg.with_overrides({"gait.cycle": cycle})
        p = antislip.plan(cfg, case=1)
        t_plan = _median(lambda c=cfg: antislip.plan(c, case=1), args.repeat)
        t_ik = float("nan")
        if path is not None:
            from antislip.robot_model import leg_ik_of

            ik = leg_ik_of(cfg.robot)
            ankles = {"left": p.ankle_left, "right": p.ankle_right}
            t_ik = _median(
                lambda ik=ik, p=p, a=ankles: ik.solve(p.t, p.pelvis, a), args.repeat
            )
        n = p.t.size
        print(
            f"{name:<8} {n:>8} {t_plan * 1e3:>9.1f} {t_plan / n * 1e6:>10.2f} {t_ik * 1e3:>8.1f}"
        )


if __name__ == "__main__":
    main()
