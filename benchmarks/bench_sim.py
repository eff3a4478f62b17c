"""Benchmark: the simulation's speed, open loop against the closed loop, in one run.

Simulates the default Case 1 plan (6 strides) ``--repeat`` times in each loop, alternating, and
prints the medians of the end-to-end wall time (what ``antislip.simulate`` takes: model build,
feed-forward, controller setup, stepping, metrics), their ratio (target: stabilized ≤ 1.5x the
open-loop replay), and the real-time factors (simulated time / wall time, end to end and of the
stepping loop alone; goal ≥ 5x on one core: pin it with ``taskset -c 0``).

``--wbc`` times the whole-body controller (``sim.control: wbc``) instead, on the Table 1 robot
and on the G1 (``examples/g1.yaml`` at a 1 s cycle), and prints the split of a control tick:
the estimator, the model update (pinocchio and the QP's assembly), the QP (DAQP), and the rest
(MuJoCo's step, the sensors, the recording). Targets: ≥ 1.5x real time on the Table 1 robot,
≥ 1x on the G1, on one core (``taskset -c 0``).

``--strides N --memory`` also reports the peak memory (tracemalloc) per simulated second of a
stabilized walk of N strides, against 6 strides: long walks run in the same memory per step.
"""

from __future__ import annotations

import argparse
import statistics
import time
import tracemalloc

import antislip
from antislip.sim import simulate


def _peak_per_s(strides: int) -> float:
    p = antislip.plan(antislip.load_config(overrides={"gait.steps": strides}), case=1)
    tracemalloc.start()
    r = simulate(p)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    return peak / 2**20 / (r.t.size * p.dt)


def _wbc(repeat: int) -> None:
    from pathlib import Path

    g1 = Path(__file__).resolve().parents[1] / "examples" / "g1.yaml"
    for name, path, over, target in (
        ("Table 1", None, {}, 1.5),
        ("G1 (1 s)", g1, {"gait.cycle": 1.0}, 1.0),
    ):
        cfg = antislip.load_config(path, overrides={"sim.control": "wbc", **over})
        p = antislip.plan(cfg)
        rtf, split = [], []
        for _ in range(repeat):
            m = simulate(p).metrics
            n = m["samples_simulated"]
            tick = m["wall_time_s"] / n
            est, mod, qp = (m[f"wbc_time_{k}_s"] for k in ("estimator", "model", "qp"))
            rtf.append(m["realtime_factor"])
            split.append((tick, est, mod, qp, tick - est - mod - qp))
        med = [statistics.median(col) for col in zip(*split, strict=True)]
        r = statistics.median(rtf)
        print(
            f"wbc, {name}: {r:.2f}x real time (target >= {target}x), median of {repeat}; "
            f"per tick {1e6 * med[0]:.0f} us: estimator {1e6 * med[1]:.0f}, model "
            f"{1e6 * med[2]:.0f}, QP {1e6 * med[3]:.0f}, MuJoCo step and the rest "
            f"{1e6 * med[4]:.0f}"
        )


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--case", type=int, default=1)
    ap.add_argument("--memory", action="store_true", help="peak memory per simulated second")
    ap.add_argument("--strides", type=int, default=50, help="long walk for --memory")
    ap.add_argument("--wbc", action="store_true", help="time the whole-body controller")
    args = ap.parse_args()
    if args.wbc:
        _wbc(args.repeat)
        return
    p = antislip.plan(antislip.load_config(), case=args.case)
    wall: dict[str, list[float]] = {"open_loop": [], "stabilized": []}
    loop_rtf: dict[str, list[float]] = {"open_loop": [], "stabilized": []}
    for _ in range(args.repeat):
        for ctrl in wall:
            t0 = time.perf_counter()
            r = simulate(p, control=ctrl)
            wall[ctrl].append(time.perf_counter() - t0)
            loop_rtf[ctrl].append(r.metrics["realtime_factor"])
    sim_s = p.t.size * p.dt
    print(f"case {args.case}: {p.t.size} steps ({sim_s:.2f} s simulated), median of {args.repeat}")
    for ctrl in wall:
        w = statistics.median(wall[ctrl])
        print(
            f"  {ctrl:10s}: {w:.3f} s end to end, {sim_s / w:.2f}x real time "
            f"(stepping loop alone {statistics.median(loop_rtf[ctrl]):.2f}x)"
        )
    ratio = statistics.median(wall["stabilized"]) / statistics.median(wall["open_loop"])
    print(f"stabilized / open loop wall time: {ratio:.2f}x (target <= 1.5x)")
    if args.memory:
        short, long = _peak_per_s(6), _peak_per_s(args.strides)
        print(
            f"peak memory per simulated second (stabilized): 6 strides {short:.2f} MiB/s, "
            f"{args.strides} strides {long:.2f} MiB/s"
        )


if __name__ == "__main__":
    main()
