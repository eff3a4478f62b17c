"""Benchmark: the full default 6-step plan at 1 ms (swing, compensation, preview, IK).

Prints the median wall time over repeated runs of Case 1 (with its M_z^pend fixed point) and
Case 3 (a single pass), with ``gait.cycle: min`` (the cycle search included) and at that cycle
as a number (the plan alone), the multibody plans, and the per-sample cost of Case 1 at 6, 96
and 384 strides (``--no-long`` skips the long walks). Preview gains are cached after the first
call (``preview_gains`` is an lru_cache); the cold first call is printed too. If pydrake is
installed (extra ``[bench]``), it also times Drake's ZmpPlanner on the same ZMP reference and
compares the CoM trajectories.

    python benchmarks/bench_plan.py [--repeat 30] [--no-long]

Run it with ``PYTHONPATH=<another checkout>/src`` to time another version of the planner with
the same script (it uses only the public API).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

import antislip
from antislip.preview import preview_gains


def _time(fn, repeat: int) -> list[float]:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return out


def bench_drake(plan) -> None:
    try:
        from pydrake.planning import ZmpPlanner  # type: ignore
        from pydrake.trajectories import PiecewisePolynomial  # type: ignore
    except ImportError:
        print("drake: not installed (pip install -e .[bench]); skipped")
        return
    t = plan.t
    ref = plan.zmp_pend_ref
    # Drake plans from a piecewise-polynomial ZMP; use a first-order hold through the samples.
    knots = np.arange(0, t.size, 10)
    zmp = PiecewisePolynomial.FirstOrderHold(t[knots], ref[knots].T)
    zc = plan.config.robot.com_height

    g = plan.config.planner.gravity
    # Drake's cost is ∫ |y − y_d|² Q_y + |ẍ|² R with the CoM acceleration as input; its default
    # R = 0.1 smooths heavily. R = 1e-6 s⁴ makes it a near-exact tracker like ours.
    r_drake = 1e-6

    def drake_plan():
        zp = ZmpPlanner()
        zp.Plan(
            zmp, np.array([ref[0, 0], ref[0, 1], 0.0, 0.0]), zc, g, np.eye(2), r_drake * np.eye(2)
        )
        return zp.get_nominal_com()

    def sample(traj) -> np.ndarray:
        # one vectorised call: a column-vector trajectory gives one column per time
        assert traj.cols() == 1
        return traj.vector_values(t).T

    def run():
        return sample(drake_plan())

    times = _time(run, 5)
    com_traj = drake_plan()
    t_plan = statistics.median(_time(drake_plan, 5))
    t_sample = statistics.median(_time(lambda: sample(com_traj), 5))
    com = sample(com_traj)
    ours = _median_plan_time
    from antislip.preview import preview_track

    cfg = plan.config
    gains = preview_gains(
        cfg.planner.dt, zc, g, cfg.planner.q_e, cfg.planner.r, cfg.planner.preview_horizon
    )
    ours_cp = statistics.median(_time(lambda: preview_track(gains, ref), 20))
    drake = statistics.median(times)
    print(
        f"drake ZmpPlanner + 1 ms sampling: median {drake * 1e3:.1f} ms "
        f"(Plan {t_plan * 1e3:.1f} ms, vector_values at {t.size} times {t_sample * 1e3:.2f} ms)"
    )
    print(
        f"ours, preview control only (same reference, x and y): {ours_cp * 1e3:.2f} ms; "
        f"ratio ours/drake {ours_cp / drake:.3f}"
    )
    print(
        f"ours, full plan (swing, compensation, preview, IK) / drake CoM only: {ours / drake:.3f}"
    )
    _paired_ratios(run, cfg)
    d = np.abs(com[:, :2] - plan.com[:, :2])
    print(
        f"max |CoM_ours - CoM_drake| (Drake R = {r_drake:g}): {d.max() * 1e3:.2f} mm, "
        f"RMS {np.sqrt(np.mean(d**2)) * 1e3:.2f} mm"
    )


_median_plan_time = float("nan")


def _paired_ratios(drake_run, cfg, pairs: int = 15, runs: int = 3) -> None:
    """Issue 11's ratios from interleaved timings: ``pairs`` times, the median of ``runs``
    back-to-back runs of Drake's dense plan, of our Case 1 plan at its cycle and of the lumped
    multibody plan (cycle 0.7 s), each warm (its first run is not the only one); the median
    of the per-pair ratios, with their range (a noisy VM slows all three alike, so the ratios
    scatter less than ratios of separate medians)."""
    fixed = cfg.with_overrides({"gait.cycle": antislip.plan(cfg, case=1).summary["cycle_s"]})
    over = {"gait.cycle": 0.7, "planner.model": "multibody", "robot.mass_distribution": "lumped"}
    mb = antislip.load_config(overrides=over)
    r1, rm = [], []
    for _ in range(pairs):
        td = statistics.median(_time(drake_run, runs))
        t1 = statistics.median(_time(lambda: antislip.plan(fixed, case=1), runs))
        tm = statistics.median(_time(lambda: antislip.plan(mb, case=1), runs))
        r1.append(t1 / td)
        rm.append(tm / td)
    for what, r, target in (("Case 1 plan", r1, 0.3), ("multibody plan", rm, 2.5)):
        print(
            f"paired ({pairs} x {runs} runs each): {what} / drake median "
            f"{statistics.median(r):.3f} (range {min(r):.3f}-{max(r):.3f}; "
            f"issue 11 target <= {target})"
        )


def main() -> None:
    global _median_plan_time
    ap = argparse.ArgumentParser()
    ap.add_argument("--repeat", type=int, default=30)
    ap.add_argument("--no-long", action="store_true", help="skip the 96- and 384-stride walks")
    args = ap.parse_args()
    print(f"antislip from {antislip.__file__}")
    cfg = antislip.load_config()
    preview_gains.cache_clear()
    t0 = time.perf_counter()
    p1 = antislip.plan(cfg, case=1)
    cold = time.perf_counter() - t0
    print(f"samples: {p1.t.size} at {cfg.planner.dt * 1e3:g} ms, {len(p1.timeline.swings)} swings")
    print(f"case 1 cold (gains computed): {cold * 1e3:.1f} ms")
    fixed = cfg.with_overrides({"gait.cycle": p1.summary["cycle_s"]})
    for case in (1, 3):
        for label, c in (("cycle min", cfg), (f"cycle {p1.summary['cycle_s']:.4f} s", fixed)):
            ts = _time(lambda c=c, k=case: antislip.plan(c, case=k), args.repeat)
            med = statistics.median(ts)
            if case == 1 and c is fixed:
                _median_plan_time = med
            what = f"{p1.summary['mpend_iterations']} rounds" if case == 1 else "single pass"
            print(f"case {case} median, {label}: {med * 1e3:.1f} ms ({what})")
    # Multibody planning (issue target: <= 5x the three-mass plan), distributed robot at 0.7 s
    for dist in ("lumped", "distributed"):
        over = {"robot.mass_distribution": dist, "gait.cycle": 0.7}
        c3 = antislip.load_config(overrides=over)
        cm = antislip.load_config(overrides={**over, "planner.model": "multibody"})
        pm = antislip.plan(cm, case=1)
        t3 = statistics.median(_time(lambda c=c3: antislip.plan(c, case=1), 5))
        tm = statistics.median(_time(lambda c=cm: antislip.plan(c, case=1), 5))
        print(
            f"{dist}, cycle 0.7 s, case 1: three-mass {t3 * 1e3:.1f} ms, multibody "
            f"{tm * 1e3:.1f} ms ({len(pm.summary['multibody_rounds'])} rounds), "
            f"ratio {tm / t3:.1f}x"
        )
    bench_strides(p1.summary["cycle_s"], (6,) if args.no_long else (6, 96, 384), args.repeat)
    bench_drake(p1)


def bench_strides(cycle_s: float, strides: tuple[int, ...], repeat: int) -> None:
    """Case 1 at a numeric cycle (no cycle search): median time per plan sample, µs."""
    for n in strides:
        cfg = antislip.load_config(overrides={"gait.steps": n, "gait.cycle": cycle_s})
        p = antislip.plan(cfg, case=1)  # warm-up (and the sample count)
        reps = max(3, repeat // max(1, n // 6)) if n > 6 else repeat
        med = statistics.median(_time(lambda c=cfg: antislip.plan(c, case=1), reps))
        print(
            f"{n} strides, cycle {cycle_s:.4f} s, case 1: {p.t.size} samples, median "
            f"{med * 1e3:.1f} ms, {med / p.t.size * 1e6:.2f} µs/sample "
            f"({p.summary['mpend_iterations']} rounds)"
        )


if __name__ == "__main__":
    main()
