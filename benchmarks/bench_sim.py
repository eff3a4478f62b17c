"""Benchmark: MuJoCo walking simulation speed (steps per second, real-time factor).

Simulates the default Case 1 plan (8044 steps at 1 ms) ``--repeat`` times and prints the median
steps/s and real-time factor (sim time / wall time). Target: >= 5x real time on one core; pin it
with ``taskset -c 0 python benchmarks/bench_sim.py``.
"""

from __future__ import annotations

import argparse
import statistics
import time

import antislip
from antislip.sim import simulate


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--case", type=int, default=1)
    args = ap.parse_args()
    p = antislip.plan(antislip.load_config(), case=args.case)
    sps, rtf = [], []
    for _ in range(args.repeat):
        t0 = time.perf_counter()
        res = simulate(p)
        wall = time.perf_counter() - t0
        n = res.t.size
        sps.append(n / wall)
        rtf.append(n * p.dt / wall)
    print(f"case {args.case}: {res.t.size} steps, fell={res.fell}")
    print(
        f"steps per second (median of {args.repeat}, incl. model build and recording): "
        f"{statistics.median(sps):.0f}"
    )
    print(f"real-time factor (median): {statistics.median(rtf):.2f}x")
    print(f"simulator's own figure (last run): {res.metrics.get('realtime_factor'):.2f}x")


if __name__ == "__main__":
    main()
