"""Benchmark: replanning the next two swings from a measured CoM state (``antislip.replan``).

The default Case 1 plan is replanned at random instants of the walk (uniform over the samples
from the first lift-off to the last touch-down) from the planned CoM state perturbed by
δc ~ N(0, 5 mm) and δċ ~ N(0, 3 cm/s) per axis, with ``horizon=2`` (the control-rate use: the
swing in the air counts). Two variants: the footholds kept, and the next foothold moved by
~N(0, 2 cm) in x (a step adjustment). Prints the median and the 99th percentile of each, and
how often a replan raised (a DCM error the sole cannot take without a step, or a swing that the
yaw limit cannot re-time: these count as calls too).

    python benchmarks/bench_replan.py [--calls 2000] [--seed 1]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import antislip
from antislip.replanner import CoMState, replan


def _run(p, calls: int, rng: np.random.Generator, move: bool) -> tuple[np.ndarray, int, int]:
    tl = p.timeline
    k_lo, k_hi = tl.swings[0].k0, tl.swings[-1].k0 + tl.swings[-1].n
    out, failed, solved = [], 0, 0
    for _ in range(calls):
        k = int(rng.integers(k_lo, k_hi))
        st = CoMState(
            p.com[k, :2] + rng.normal(0.0, 0.005, 2), p.com_vel[k, :2] + rng.normal(0, 0.03, 2)
        )
        fh = None
        if move:
            nxt = next((sw for sw in tl.swings if sw.k0 >= k), None)
            if nxt is not None:
                fh = [[nxt.p_to[0] + rng.normal(0.0, 0.02), nxt.p_to[1]]]
        t0 = time.perf_counter()
        try:
            f = replan(p, float(p.t[k]), st, fh, horizon=2)
            solved += bool(f.summary["replan"]["swings_resolved"])
        except antislip.AntislipError:
            failed += 1
        out.append(time.perf_counter() - t0)
    return np.array(out), failed, solved


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    cfg = antislip.load_config()
    p = antislip.plan(cfg, case=1)
    print(f"antislip from {antislip.__file__}")
    print(f"plan: case 1, {p.t.size} samples, cycle {p.summary['cycle_s']:.4f} s")
    rng = np.random.default_rng(args.seed)
    _run(p, 20, rng, False)  # warm the caches (gains, lfilter)
    for label, move in (("footholds kept", False), ("next foothold moved", True)):
        ts, failed, solved = _run(p, args.calls, rng, move)
        print(
            f"{label}: replan median: {np.median(ts) * 1e3:.3f} ms, "
            f"p99: {np.percentile(ts, 99) * 1e3:.3f} ms "
            f"({args.calls} calls, {solved} re-solved a swing, {failed} raised)"
        )


if __name__ == "__main__":
    main()
