"""Benchmark: replanning the next two swings from a measured CoM state (``antislip.replan``).

The default Case 1 plan is replanned at random instants of the walk (uniform over the samples
from the first lift-off to the last touch-down) with ``horizon=2`` (the control-rate use:
the swing in the air counts). Three variants: from the planned state (nothing to change: the
plan's remainder); from the planned CoM state perturbed by δc ~ N(0, 5 mm) and δċ ~ N(0, 3 cm/s)
per axis, footholds kept; and the same with the next foothold that may move (the swing in the
air, or the next) moved back by |N(0, 2 cm)| and outward by |N(0, 1 cm)| (this walk sits on the
slip limit: a longer step is refused). Prints the median and the 99th percentile of each, over
all calls and over those that returned a plan, and how often a replan raised (a swing that the
yaw limit cannot re-time in the time left, a foothold out of reach). ``--plain`` times the
numpy rounds the compiled ones replaced (``replanner._FAST = False``, the tests' reference).

    python benchmarks/bench_replan.py [--calls 2000] [--seed 1] [--plain]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import antislip
from antislip.replanner import CoMState, replan
from antislip.swing import landing_samples


def _run(p, calls: int, rng: np.random.Generator, variant: str) -> tuple[np.ndarray, np.ndarray]:
    """Per call: the wall time, s, and whether it returned a plan."""
    tl = p.timeline
    n_land = landing_samples(p.config.gait.landing_time, p.dt)
    k_lo, k_hi = tl.swings[0].k0, tl.swings[-1].k0 + tl.swings[-1].n
    out, ok = [], []
    for _ in range(calls):
        k = int(rng.integers(k_lo, k_hi))
        c, v = p.com[k, :2].copy(), p.com_vel[k, :2].copy()
        if variant != "planned":
            c += rng.normal(0.0, 0.005, 2)
            v += rng.normal(0.0, 0.03, 2)
        fh = None
        if variant == "moved":
            nxt = next((sw for sw in tl.swings if sw.k0 + sw.n - n_land > k), None)
            if nxt is not None:
                out_y = 1.0 if nxt.leg == 0 else -1.0
                dx, dy = abs(rng.normal(0.0, 0.02)), abs(rng.normal(0.0, 0.01))
                fh = [[nxt.p_to[0] - dx, nxt.p_to[1] + out_y * dy]]
        t0 = time.perf_counter()
        try:
            replan(p, float(p.t[k]), CoMState(c, v), fh, horizon=2)
            ok.append(True)
        except antislip.AntislipError:
            ok.append(False)
        out.append(time.perf_counter() - t0)
    return np.array(out), np.array(ok)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--calls", type=int, default=2000)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--plain", action="store_true", help="the numpy rounds (_FAST = False)")
    args = ap.parse_args()
    if args.plain:
        import antislip.replanner as rp

        rp._FAST = False
    cfg = antislip.load_config()
    p = antislip.plan(cfg, case=1)
    print(f"antislip from {antislip.__file__}")
    print(f"plan: case 1, {p.t.size} samples, cycle {p.summary['cycle_s']:.4f} s")
    if args.plain:
        print("replan: the numpy rounds (--plain)")
    rng = np.random.default_rng(args.seed)
    _run(p, 20, rng, "perturbed")  # warm the caches (gains, lfilter)
    for label, variant in (
        ("from the planned state", "planned"),
        ("perturbed state, footholds kept", "perturbed"),
        ("perturbed state, next foothold moved", "moved"),
    ):
        ts, ok = _run(p, args.calls, rng, variant)
        print(
            f"{label}: replan median: {np.median(ts) * 1e3:.3f} ms, "
            f"p99: {np.percentile(ts, 99) * 1e3:.3f} ms; of the {int(ok.sum())} that returned a "
            f"plan: median {np.median(ts[ok]) * 1e3:.3f} ms, p99 "
            f"{np.percentile(ts[ok], 99) * 1e3:.3f} ms ({args.calls - int(ok.sum())} raised)"
        )


if __name__ == "__main__":
    main()
