"""The paper's four-case study (Sec. 5) in MuJoCo, with robustness runs and figures.

``run_cases(cfg, out_dir)`` plans and simulates Cases 1-4 with the same parameters and writes
``cases.md``, ``cases.csv``, ``cases.json`` (one row per case, the paper's values beside ours)
and the paper's figures: ZMP vs the sole boundaries (Fig. 5), the sole's yaw moment against the
permissible band in single support with floor friction 2 (Fig. 6), the yaw angle of all four
cases (Fig. 7) and snapshots of Case 1 (Fig. 4). ``robustness=True`` repeats every case over a
grid of servo gains and floor frictions and reports, per case, the median and worst max |yaw|,
the falls, and whether the ordering 1 < 3 < 2 < 4 holds in each setting.
"""

from __future__ import annotations

import csv
import io as _io
import itertools
import statistics
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .config import Config
from .errors import AntislipError
from .io import atomic_write, write_json
from .planner import CASES, GaitPlan, plan
from .sim.simulate import METRIC_KEYS

__all__ = ["PAPER_RESULTS", "CaseRun", "run_case", "run_cases", "ROBUST_GAINS", "ROBUST_MU"]

#: Section 5 / NOTES.md: max yaw and final yaw, deg.
PAPER_RESULTS: dict[int, dict[str, float]] = {
    1: {"max_yaw_deg": 0.36, "final_yaw_deg": -0.16},
    2: {"max_yaw_deg": -1.93, "final_yaw_deg": -1.93},
    3: {"max_yaw_deg": -1.66, "final_yaw_deg": -1.35},
    4: {"max_yaw_deg": -5.36, "final_yaw_deg": -3.47},
}
#: Robustness grid: servo (kp N*m/rad, kv N*m*s/rad) and floor friction.
ROBUST_GAINS: tuple[tuple[float, float], ...] = ((2.0e4, 400.0), (4.0e4, 800.0), (8.0e4, 1600.0))
ROBUST_MU: tuple[float, ...] = (0.65, 0.75, 0.85)
#: Ordering the paper reports, by max |yaw|.
PAPER_ORDER = (1, 3, 2, 4)


@dataclass
class CaseRun:
    """One case: its plan, its simulation and the metrics row."""

    case: int
    plan: GaitPlan
    sim: Any  # antislip.sim.SimResult
    row: dict[str, Any] = field(default_factory=dict)


def run_case(
    cfg: Config,
    case: int,
    *,
    mu: float | None = None,
    kp: float | None = None,
    kv: float | None = None,
    progress: Callable[[float], None] | None = None,
    planned: GaitPlan | None = None,
) -> CaseRun:
    """Plan (unless ``planned`` is given) and simulate one case."""
    from .sim import simulate

    p = planned if planned is not None else plan(cfg, case)
    res = simulate(p, mu=mu, kp=kp, kv=kv, progress=progress)
    row = {"case": case, "swing_x": CASES[case][0], "zmp_compensation": CASES[case][1]}
    row.update({k: res.metrics.get(k) for k in METRIC_KEYS})
    row["signed_max_yaw_deg"] = _signed_max(res.yaw_deg)
    row["paper_max_yaw_deg"] = PAPER_RESULTS[case]["max_yaw_deg"]
    row["paper_final_yaw_deg"] = PAPER_RESULTS[case]["final_yaw_deg"]
    row["plan_mz_ratio_max"] = p.summary["mz_ratio_max"]
    row["plan_zmp_err_rms_x_m"] = p.summary["zmp_model_err_rms_m"][0]
    return CaseRun(case, p, res, row)


def _signed_max(yaw: np.ndarray) -> float:
    y = np.asarray(yaw, dtype=float)
    y = y[np.isfinite(y)]
    return float(y[np.argmax(np.abs(y))]) if y.size else float("nan")


def _robust_one(args: tuple) -> dict[str, Any]:
    cfg, case, kp, kv, mu = args
    try:
        r = run_case(cfg, case, mu=mu, kp=kp, kv=kv)
        out = {"case": case, "kp": kp, "kv": kv, "mu": mu, **r.row}
    except AntislipError as exc:
        out = {"case": case, "kp": kp, "kv": kv, "mu": mu, "error": str(exc), "fell": True}
    return out


def robustness(
    cfg: Config,
    *,
    gains: Sequence[tuple[float, float]] = ROBUST_GAINS,
    mus: Sequence[float] = ROBUST_MU,
    workers: int = 2,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Every case over the gain x friction grid. Returns the rows and the summary."""
    jobs = [(cfg, c, kp, kv, mu) for (kp, kv), mu in itertools.product(gains, mus) for c in CASES]
    rows: list[dict[str, Any]] = []
    if workers > 1:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            for i, r in enumerate(ex.map(_robust_one, jobs)):
                rows.append(r)
                if progress:
                    progress(i + 1, len(jobs))
    else:
        for i, j in enumerate(jobs):
            rows.append(_robust_one(j))
            if progress:
                progress(i + 1, len(jobs))
    return rows, summarize_robustness(rows)


def summarize_robustness(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per case: median / worst max |yaw|, falls; per setting: does 1 < 3 < 2 < 4 hold?"""
    per_case: dict[int, dict[str, Any]] = {}
    for c in CASES:
        rs = [r for r in rows if r["case"] == c]
        yaws = [r["max_abs_yaw_deg"] for r in rs if r.get("max_abs_yaw_deg") is not None]
        per_case[c] = {
            "runs": len(rs),
            "falls": sum(bool(r.get("fell")) for r in rs),
            "median_max_abs_yaw_deg": statistics.median(yaws) if yaws else None,
            "worst_max_abs_yaw_deg": max(yaws) if yaws else None,
        }
    settings = []
    for key in sorted({(r["kp"], r["kv"], r["mu"]) for r in rows}):
        rs = {r["case"]: r for r in rows if (r["kp"], r["kv"], r["mu"]) == key}

        def score(c: int, rs: dict = rs) -> float:
            r = rs.get(c, {})
            return (
                float("inf")
                if r.get("fell") or r.get("max_abs_yaw_deg") is None
                else float(r["max_abs_yaw_deg"])
            )

        order = sorted(rs, key=score)
        settings.append(
            {
                "kp": key[0],
                "kv": key[1],
                "mu": key[2],
                "order_by_max_yaw": order,
                "paper_order_holds": tuple(order) == PAPER_ORDER,
                "case1_smallest": bool(order and order[0] == 1),
                "falls": [c for c in rs if rs[c].get("fell")],
            }
        )
    return {
        "per_case": per_case,
        "settings": settings,
        "paper_order_holds_in": sum(s["paper_order_holds"] for s in settings),
        "case1_smallest_in": sum(s["case1_smallest"] for s in settings),
        "n_settings": len(settings),
    }


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def cases_markdown(rows: list[dict[str, Any]], robust: dict[str, Any] | None = None) -> str:
    """The case table (ours next to the paper's) and the robustness summary as Markdown."""
    out = _io.StringIO()
    out.write(
        "| case | swing x | ZMP comp. | max yaw ° (paper) | final yaw ° (paper) | "
        "ZMP err RMS / max mm | min ZMP margin mm | M_z > permissible (SS) | "
        "foot slip ° | fell |\n"
    )
    out.write("|---|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        out.write(
            f"| {r['case']} | {r['swing_x']} | {_fmt(r['zmp_compensation'])} | "
            f"{_fmt(r['signed_max_yaw_deg'], 2)} ({r['paper_max_yaw_deg']:+.2f}) | "
            f"{_fmt(r['final_yaw_deg'], 2)} ({r['paper_final_yaw_deg']:+.2f}) | "
            f"{_fmt(_mm(r['rms_zmp_error_m']), 1)} / {_fmt(_mm(r['max_zmp_error_m']), 1)} | "
            f"{_fmt(_mm(r['min_zmp_margin_m']), 1)} | "
            f"{_fmt(_pct(r['frac_single_support_mz_over_permissible']), 1)} % | "
            f"{_fmt(r['max_foot_yaw_slip_deg'], 2)} | {_fmt(bool(r['fell']))} |\n"
        )
    if robust:
        out.write(
            "\n**Robustness** (servo gains x floor friction, "
            f"{robust['n_settings']} settings per case)\n\n"
        )
        out.write("| case | runs | falls | median max \\|yaw\\| ° | worst max \\|yaw\\| ° |\n")
        out.write("|---|---|---|---|---|\n")
        for c, s in robust["per_case"].items():
            out.write(
                f"| {c} | {s['runs']} | {s['falls']} | "
                f"{_fmt(s['median_max_abs_yaw_deg'], 2)} | "
                f"{_fmt(s['worst_max_abs_yaw_deg'], 2)} |\n"
            )
        out.write(
            f"\nOrdering 1 < 3 < 2 < 4 holds in {robust['paper_order_holds_in']} of "
            f"{robust['n_settings']} settings; Case 1 has the smallest yaw in "
            f"{robust['case1_smallest_in']}.\n\n"
        )
        out.write(
            "| kp | kv | μ | order by max \\|yaw\\| (fallen last) | falls |\n"
            "|---|---|---|---|---|\n"
        )
        for s in robust["settings"]:
            out.write(
                f"| {s['kp']:.0f} | {s['kv']:.0f} | {s['mu']:.2f} | "
                f"{' < '.join(map(str, s['order_by_max_yaw']))} | {s['falls'] or '—'} |\n"
            )
    return out.getvalue()


def _mm(v: Any) -> float | None:
    return None if v is None else 1e3 * float(v)


def _pct(v: Any) -> float | None:
    return None if v is None else 100 * float(v)


def write_table(
    out: Path, rows: list[dict[str, Any]], robust: dict | None, robust_rows: list | None
) -> None:
    """cases.md, cases.csv, cases.json."""
    atomic_write(out / "cases.md", lambda p: p.write_text(cases_markdown(rows, robust)))
    cols = list(rows[0].keys())

    def w(p: Path) -> None:
        with open(p, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=cols)
            wr.writeheader()
            wr.writerows(rows)

    atomic_write(out / "cases.csv", w)
    write_json(
        out / "cases.json", {"cases": rows, "robustness": robust, "robustness_runs": robust_rows}
    )


def run_cases(
    cfg: Config,
    out_dir: str | Path,
    *,
    video: bool = False,
    robust: bool = False,
    progress: bool = True,
    workers: int = 2,
) -> tuple[list[CaseRun], dict[str, Any] | None]:
    """The four-case study into ``out_dir`` (see module docstring)."""
    from tqdm import tqdm

    from . import case_figures

    out = Path(out_dir)
    if cfg.gait.cycle == "min":
        # same parameters for every case: the longer slip-free minimum of the two friction cases
        cycle = max(plan(cfg, c).summary["cycle_s"] for c in (1, 2))
        cfg = cfg.with_overrides({"gait.cycle": cycle})
    plans = {c: plan(cfg, c) for c in CASES}  # an infeasible case fails here, before any output
    runs: list[CaseRun] = []
    bar = tqdm(total=4, desc="cases", unit="case", disable=not progress, leave=False)
    for c in CASES:
        runs.append(run_case(cfg, c, planned=plans[c]))
        bar.update(1)
    bar.close()
    # Fig. 6: the paper measures the sole's moment with floor friction 2 (no slip), Cases 1, 3.
    high_mu = {c: run_case(cfg, c, mu=2.0, planned=plans[c]) for c in (1, 3)}
    robust_rows = robust_summary = None
    if robust:
        bar = tqdm(
            total=len(ROBUST_GAINS) * len(ROBUST_MU) * 4,
            desc="robustness",
            disable=not progress,
            leave=False,
        )
        robust_rows, robust_summary = robustness(
            cfg, workers=workers, progress=lambda i, n: bar.update(1)
        )
        bar.close()
    rows = [r.row for r in runs]
    write_table(out, rows, robust_summary, robust_rows)
    case_figures.fig5_zmp(runs, out / "fig5_zmp.png")
    case_figures.fig6_sole_moment(high_mu, out / "fig6_sole_moment_mu2.png")
    case_figures.fig7_yaw(runs, out / "fig7_yaw.png")
    case_figures.fig4_snapshots(runs[0], out / "fig4_snapshots.png")
    if video:
        case_figures.write_video(runs[0], out / "case1.mp4")
    return runs, robust_summary
