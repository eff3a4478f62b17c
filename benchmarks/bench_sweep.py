"""Benchmark: sweep throughput on a local Dask cluster, 2 workers vs 1.

Runs the same grid (``--runs`` short plan + simulation jobs) with one and with two workers, each
into a fresh directory, ``--repeat`` times, and prints the median wall time of each and the
throughput ratio (target >= 1.7x on this 2-core machine). Wall times include starting the
cluster.

    python benchmarks/bench_sweep.py [--runs 16] [--repeat 3]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

from antislip.sweep import run_sweep


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--runs", type=int, default=16)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    mus = [round(0.6 + 0.3 * i / max(args.runs - 1, 1), 4) for i in range(args.runs)]
    with tempfile.TemporaryDirectory() as tmp:
        grid = Path(tmp) / "grid.yaml"
        grid.write_text("set: {gait.steps: 2}\ngrid:\n  ground.mu_static: " + str(mus) + "\n")
        times: dict[int, list[float]] = {1: [], 2: []}
        for rep in range(args.repeat):
            for w in (1, 2):
                t0 = time.perf_counter()
                s = run_sweep(grid, Path(tmp) / f"w{w}-{rep}", workers=w, progress=False)
                times[w].append(time.perf_counter() - t0)
                assert s["computed"] == args.runs, s
        t1, t2 = statistics.median(times[1]), statistics.median(times[2])
        print(f"{args.runs} runs (plan + MuJoCo, 2 strides each), median of {args.repeat}:")
        print(f"  1 worker : {t1:.1f} s  ({args.runs / t1:.3f} runs/s)")
        print(f"  2 workers: {t2:.1f} s  ({args.runs / t2:.3f} runs/s)")
        print(f"  throughput ratio 2/1: {t1 / t2:.2f}x")


if __name__ == "__main__":
    main()
