"""The paper's four-case study (Sec. 5) in MuJoCo, in open and closed loop, with robustness runs.

``run_cases(cfg, out_dir, controls=...)`` plans Cases 1-4 with the same parameters, simulates
each in every requested loop (``open_loop``: the paper's verification; ``stabilized``: the
closed loop of :mod:`antislip.sim.stabilizer`) and writes ``cases.md``, ``cases.csv`` and
``cases.json`` (one row per case and loop, the paper's values beside ours) with the paper's
figures per loop: ZMP against the sole boundaries (Fig. 5), the sole's yaw moment against the
permissible band with floor friction 2 (Fig. 6), the yaw of all four cases (Fig. 7), snapshots
of Case 1 (Fig. 4), and the total foot slip against the floor's friction (0.5 to 2.0) for the
four cases in each loop: the paper's claim as a curve.

``robust=True`` repeats every case and loop over a grid of floors (μ_s 0.6, 0.75, 1.0, 2.0) and,
per floor, nine settings: three servo-gain pairs x three model/sensor variants (the exact model;
the simulated robot 10 % heavier, with sensor noise; 10 % lighter, with sensor noise). The
summary tells, per loop, in how many settings the paper's ordering 1 < 3 < 2 < 4 holds (by max
|yaw| and by total foot slip), in how many the quartic cases slip more than the friction cases
(Case 3 > Case 1 and Case 4 > Case 2; and the stricter min(3, 4) > max(1, 2)), and what the
ZMP compensation changes (Case 1 against 2, 3 against 4: slip, ZMP error, stabilizer effort).
A run that falls or ends early is never ranked as a walk: it counts as the worst.
"""

from __future__ import annotations

import csv
import io as _io
import statistics
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from .config import Config
from .errors import AntislipError
from .io import atomic_write, write_json
from .planner import CASES, GaitPlan, config_for_case, plan
from .provenance import provenance
from .sim.metrics import METRIC_KEYS

__all__ = [
    "PAPER_RESULTS",
    "CONTROLS",
    "CaseRun",
    "run_case",
    "run_cases",
    "robustness",
    "robustness_settings",
    "summarize_robustness",
    "slip_vs_friction",
    "run_jobs",
    "cases_markdown",
    "ROBUST_GAINS",
    "ROBUST_MU",
    "ROBUST_VARIANTS",
    "SLIP_MU",
    "PAPER_NOISE",
]

#: Section 5 / NOTES.md: max yaw and final yaw, deg.
PAPER_RESULTS: dict[int, dict[str, float]] = {
    1: {"max_yaw_deg": 0.36, "final_yaw_deg": -0.16},
    2: {"max_yaw_deg": -1.93, "final_yaw_deg": -1.93},
    3: {"max_yaw_deg": -1.66, "final_yaw_deg": -1.35},
    4: {"max_yaw_deg": -5.36, "final_yaw_deg": -3.47},
}
CONTROLS = ("stabilized", "open_loop")
#: The sensor noise of the robustness grid and the fault study: 0.2° IMU, 0.5°/s gyro,
#: 5 N / 0.5 N*m F/T, 1e-4 rad encoders (standard deviations per sample).
PAPER_NOISE = {
    "sim.noise.imu_rad": 0.0034907,
    "sim.noise.gyro_rad_s": 0.0087266,
    "sim.noise.force_n": 5.0,
    "sim.noise.torque_nm": 0.5,
    "sim.noise.encoder_rad": 1.0e-4,
}
#: Robustness grid: servo (kp N*m/rad, kv N*m*s/rad) ...
ROBUST_GAINS: tuple[tuple[float, float], ...] = ((2.0e4, 400.0), (4.0e4, 800.0), (8.0e4, 1600.0))
#: ... x model / sensor variants ...
ROBUST_VARIANTS: dict[str, dict[str, Any]] = {
    "exact": {},
    "heavier+noise": {"sim.model_error.mass_scale": 1.1, **PAPER_NOISE},
    "lighter+noise": {"sim.model_error.mass_scale": 0.9, **PAPER_NOISE},
}
#: ... x floors (static friction).
ROBUST_MU: tuple[float, ...] = (0.6, 0.75, 1.0, 2.0)
#: Floors of the slip-against-friction curve.
SLIP_MU: tuple[float, ...] = (0.5, 0.6, 0.75, 1.0, 1.5, 2.0)
#: Ordering the paper reports, by max |yaw|.
PAPER_ORDER = (1, 3, 2, 4)
#: The floors on which the paper's effect is checked (the issue's "0.6 and 0.75").
EFFECT_MU = (0.6, 0.75)
_EFFORT_KEYS = ("stabilizer_com_offset_rms_m", "stabilizer_foot_rotation_rms_rad")
#: what the replanning did (``sim.step_adjustment``), in every row
_REPLAN_KEYS = (
    "step_adjustment",
    "replans",
    "replans_failed",
    "steps_adjusted",
    "step_adjustment_max_m",
)


@dataclass
class CaseRun:
    """One case in one loop: its plan, its simulation and the metrics row."""

    case: int
    control: str
    plan: GaitPlan
    sim: Any  # antislip.sim.SimResult
    row: dict[str, Any] = field(default_factory=dict)


def _row(case: int, control: str, p: GaitPlan, metrics: dict[str, Any]) -> dict[str, Any]:
    row: dict[str, Any] = {
        "case": case,
        "control": control,
        "swing_x": CASES[case][0],
        "zmp_compensation": CASES[case][1],
    }
    row.update({k: metrics.get(k) for k in METRIC_KEYS})
    row.update({k: metrics.get(k) for k in (*_EFFORT_KEYS, "strides_planned", "plan_wait_s")})
    row.update({k: metrics.get(k) for k in _REPLAN_KEYS})
    row["signed_max_yaw_deg"] = metrics.get("signed_max_yaw_deg")
    row["paper_max_yaw_deg"] = PAPER_RESULTS[case]["max_yaw_deg"]
    row["paper_final_yaw_deg"] = PAPER_RESULTS[case]["final_yaw_deg"]
    row["plan_mz_ratio_max"] = p.summary["mz_ratio_max"]
    row["plan_zmp_err_rms_x_m"] = p.summary["zmp_model_err_rms_m"][0]
    row["cycle_s"] = p.summary["cycle_s"]
    row.update(metrics.get("provenance") or provenance(p.config))
    return row


def run_case(
    cfg: Config,
    case: int,
    *,
    control: str | None = None,
    mu: float | None = None,
    kp: float | None = None,
    kv: float | None = None,
    progress: Callable[[float], None] | None = None,
    planned: GaitPlan | None = None,
) -> CaseRun:
    """Plan (unless ``planned`` is given) and simulate one case in one loop."""
    from .sim import simulate

    p = planned if planned is not None else plan(cfg, case)
    res = simulate(p, mu=mu, kp=kp, kv=kv, control=control, progress=progress)
    ctrl = res.metrics["control"]
    return CaseRun(case, ctrl, p, res, _row(case, ctrl, p, res.metrics))


def robustness_settings(
    mus: Sequence[float] = ROBUST_MU,
    gains: Sequence[tuple[float, float]] = ROBUST_GAINS,
    variants: dict[str, dict[str, Any]] | None = None,
) -> list[dict[str, Any]]:
    """The grid's settings: per floor, every servo gain pair x model/sensor variant."""
    variants = ROBUST_VARIANTS if variants is None else variants
    return [
        {"mu": mu, "kp": kp, "kv": kv, "variant": name, "overrides": ov}
        for mu in mus
        for kp, kv in gains
        for name, ov in variants.items()
    ]


def _one(job: tuple) -> dict[str, Any]:
    """A worker's run: (cfg, case, control, setting) -> row (never raises)."""
    cfg, case, control, st = job
    head = {"case": case, "control": control, **{k: st[k] for k in ("mu", "kp", "kv", "variant")}}
    try:
        c = cfg.with_overrides(
            {
                "ground.mu_static": st["mu"],
                "sim.kp": st["kp"],
                "sim.kv": st["kv"],
                **st["overrides"],
            }
        )
        r = run_case(c, case, control=control)
        return {**r.row, **head}
    except AntislipError as exc:
        return {
            **head,
            "error": str(exc),
            "completed": False,
            "fell": False,
            "unstable": False,
            **provenance(cfg),
        }


def run_jobs(jobs: list, workers: int, progress: Callable[[int, int], None] | None = None) -> list:
    """Rows of (cfg, case, control, setting) jobs (:func:`robustness_settings`), in order, on
    ``workers`` processes; ``progress(done, total)`` after each."""
    rows: list[dict[str, Any]] = []
    if workers > 1 and len(jobs) > 1:
        with ProcessPoolExecutor(max_workers=workers) as ex:
            for i, r in enumerate(ex.map(_one, jobs)):
                rows.append(r)
                if progress:
                    progress(i + 1, len(jobs))
    else:
        for i, j in enumerate(jobs):
            rows.append(_one(j))
            if progress:
                progress(i + 1, len(jobs))
    return rows


def robustness(
    cfg: Config,
    *,
    controls: Sequence[str] = CONTROLS,
    settings: list[dict[str, Any]] | None = None,
    workers: int = 2,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """Every case and loop over the grid (:func:`robustness_settings`): rows and summary."""
    settings = robustness_settings() if settings is None else settings
    jobs = [(cfg, c, ctrl, st) for ctrl in controls for st in settings for c in CASES]
    rows = run_jobs(jobs, workers, progress)
    return rows, summarize_robustness(rows)


def slip_vs_friction(
    cfg: Config,
    *,
    controls: Sequence[str] = CONTROLS,
    mus: Sequence[float] = SLIP_MU,
    workers: int = 2,
    progress: Callable[[int, int], None] | None = None,
) -> list[dict[str, Any]]:
    """Total foot slip of every case and loop on floors of friction ``mus`` (default gains)."""
    st = [{"mu": mu, "kp": cfg.sim.kp, "kv": cfg.sim.kv, "variant": "exact", "overrides": {}}
          for mu in mus]  # fmt: skip
    jobs = [(cfg, c, ctrl, s) for ctrl in controls for s in st for c in CASES]
    return run_jobs(jobs, workers, progress)


def _bad(r: dict[str, Any]) -> bool:
    return bool(r.get("fell")) or not r.get("completed") or r.get("error") is not None


def _score(r: dict[str, Any] | None, key: str) -> float:
    """A run's value for ranking: a fall or an early end ranks worst."""
    if r is None or _bad(r) or r.get(key) is None:
        return float("inf")
    return float(r[key])


def summarize_robustness(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Per loop and case: median / worst slip and yaw, falls; per loop and setting: the paper's
    ordering, the quartic-vs-friction effect and what the ZMP compensation changes."""
    out: dict[str, Any] = {}
    for ctrl in dict.fromkeys(r["control"] for r in rows):
        rs_c = [r for r in rows if r["control"] == ctrl]
        per_case: dict[int, dict[str, Any]] = {}
        for c in CASES:
            rs = [r for r in rs_c if r["case"] == c]
            ok = [r for r in rs if not _bad(r)]
            slips = [r["total_foot_yaw_slip_deg"] for r in ok]
            yaws = [r["max_abs_yaw_deg"] for r in ok]
            per_case[c] = {
                "runs": len(rs),
                "not_completed": sum(_bad(r) for r in rs),
                "median_total_slip_deg": statistics.median(slips) if slips else None,
                "worst_total_slip_deg": max(slips) if slips else None,
                "median_max_abs_yaw_deg": statistics.median(yaws) if yaws else None,
                "worst_max_abs_yaw_deg": max(yaws) if yaws else None,
            }
        settings = []
        keys = sorted({(r["mu"], r["kp"], r["kv"], r.get("variant", "")) for r in rs_c})
        for key in keys:
            rs = {
                r["case"]: r
                for r in rs_c
                if (r["mu"], r["kp"], r["kv"], r.get("variant", "")) == key
            }
            slip = {c: _score(rs.get(c), "total_foot_yaw_slip_deg") for c in CASES}
            yaw = {c: _score(rs.get(c), "max_abs_yaw_deg") for c in CASES}
            by_yaw = sorted(CASES, key=lambda c: yaw[c])
            by_slip = sorted(CASES, key=lambda c: slip[c])
            settings.append(
                {
                    "mu": key[0],
                    "kp": key[1],
                    "kv": key[2],
                    "variant": key[3],
                    "order_by_max_yaw": by_yaw,
                    "order_by_total_slip": by_slip,
                    "paper_order_by_yaw": tuple(by_yaw) == PAPER_ORDER,
                    "paper_order_by_slip": tuple(by_slip) == PAPER_ORDER,
                    "case3_slips_more_than_1": slip[3] > slip[1],
                    "case4_slips_more_than_2": slip[4] > slip[2],
                    "quartic_slips_more_pairs": slip[3] > slip[1] and slip[4] > slip[2],
                    "quartic_slips_more_strict": min(slip[3], slip[4]) > max(slip[1], slip[2]),
                    "case3_over_case1_slip": slip[3] / slip[1] if slip[1] > 0 else None,
                    "not_completed": [c for c in CASES if _bad(rs.get(c, {}))],
                }
            )
        effect = {}
        for mu in EFFECT_MU:
            ss = [s for s in settings if s["mu"] == mu]
            effect[str(mu)] = {
                "settings": len(ss),
                "case3_slips_more_than_1": sum(s["case3_slips_more_than_1"] for s in ss),
                "case4_slips_more_than_2": sum(s["case4_slips_more_than_2"] for s in ss),
                "quartic_slips_more_pairs": sum(s["quartic_slips_more_pairs"] for s in ss),
                "quartic_slips_more_strict": sum(s["quartic_slips_more_strict"] for s in ss),
            }
        out[ctrl] = {
            "per_case": per_case,
            "settings": settings,
            "n_settings": len(settings),
            "paper_order_by_yaw_in": sum(s["paper_order_by_yaw"] for s in settings),
            "paper_order_by_slip_in": sum(s["paper_order_by_slip"] for s in settings),
            "case1_least_slip_in": sum(s["order_by_total_slip"][0] == 1 for s in settings),
            "effect": effect,
            "compensation": _compensation_effect(rs_c),
        }
    return out


def _compensation_effect(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """Medians over the settings of slip, ZMP error and stabilizer effort, compensated against
    uncompensated (Case 1 vs 2, Case 3 vs 4)."""
    out = {}
    for with_c, without in ((1, 2), (3, 4)):
        d = {}
        for c in (with_c, without):
            rs = [r for r in rows if r["case"] == c and not _bad(r)]

            def med(k: str, rs: list = rs) -> float | None:
                v = [r[k] for r in rs if r.get(k) is not None]
                return statistics.median(v) if v else None

            d[c] = {
                "completed": len(rs),
                "median_total_slip_deg": med("total_foot_yaw_slip_deg"),
                "median_rms_zmp_error_m": med("rms_zmp_error_m"),
                "median_com_offset_rms_m": med("stabilizer_com_offset_rms_m"),
                "median_foot_rotation_rms_rad": med("stabilizer_foot_rotation_rms_rad"),
            }
        out[f"{with_c}_vs_{without}"] = d
    return out


# ------------------------------------------------------------------------------- reporting


def _fmt(v: Any, digits: int = 3) -> str:
    if v is None:
        return "—"
    if isinstance(v, bool):
        return "yes" if v else "no"
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def _mm(v: Any) -> float | None:
    return None if v is None else 1e3 * float(v)


def _pct(v: Any) -> float | None:
    return None if v is None else 100 * float(v)


def _walk(r: dict[str, Any]) -> str:
    """How the run ended: completed, or why not."""
    if r.get("error"):
        return "error"
    if r.get("fell"):
        return f"FELL ({r.get('strides_completed')}/{r.get('strides_planned', '?')})"
    if r.get("unstable"):
        return f"UNSTABLE ({r.get('instability') or 'MuJoCo'})"
    if not r.get("completed"):
        return "ended early"
    return f"yes ({r.get('strides_completed')})"


def cases_markdown(
    rows: list[dict[str, Any]],
    robust: dict[str, Any] | None = None,
    slip_rows: list[dict[str, Any]] | None = None,
) -> str:
    """The case table (ours next to the paper's), the robustness summary and the slip-against-
    friction table, as Markdown."""
    out = _io.StringIO()
    out.write(
        "| case | loop | walked (strides) | max yaw ° (paper) | final yaw ° (paper) | "
        "total foot slip ° | max stance slip ° | min CoP margin mm | ZMP err RMS / max mm | "
        "M_z > permissible (SS) | torque sat. |\n"
    )
    out.write("|---|---|---|---|---|---|---|---|---|---|---|\n")
    for r in rows:
        out.write(
            f"| {r['case']} | {r['control']} | {_walk(r)} | "
            f"{_fmt(r.get('signed_max_yaw_deg'), 2)} ({r['paper_max_yaw_deg']:+.2f}) | "
            f"{_fmt(r.get('final_yaw_deg'), 2)} ({r['paper_final_yaw_deg']:+.2f}) | "
            f"{_fmt(r.get('total_foot_yaw_slip_deg'), 3)} | "
            f"{_fmt(r.get('max_stance_foot_yaw_slip_deg'), 3)} | "
            f"{_fmt(_mm(r.get('min_cop_edge_margin_m')), 1)} | "
            f"{_fmt(_mm(r.get('rms_zmp_error_m')), 1)} / "
            f"{_fmt(_mm(r.get('max_zmp_error_m')), 1)} | "
            f"{_fmt(_pct(r.get('frac_single_support_mz_over_permissible')), 1)} % | "
            f"{_fmt(_pct(r.get('torque_saturation_max_frac')), 2)} % |\n"
        )
    if slip_rows:
        out.write("\n**Total foot slip (°) against the floor's static friction** (6 strides)\n\n")
        mus = sorted({r["mu"] for r in slip_rows})
        out.write("| loop | case | " + " | ".join(f"μ {m:g}" for m in mus) + " |\n")
        out.write("|---|---|" + "---|" * len(mus) + "\n")
        for ctrl in dict.fromkeys(r["control"] for r in slip_rows):
            for c in CASES:
                cells = []
                for m in mus:
                    r = next(
                        (x for x in slip_rows if x["control"] == ctrl and x["case"] == c
                         and x["mu"] == m), None)  # fmt: skip
                    if r is None:
                        cells.append("—")
                    elif _bad(r):
                        how = "fell" if r.get("fell") else _walk(r).lower()
                        cells.append(f"{_fmt(r.get('total_foot_yaw_slip_deg'), 2)} ({how})")
                    else:
                        cells.append(_fmt(r.get("total_foot_yaw_slip_deg"), 3))
                out.write(f"| {ctrl} | {c} | " + " | ".join(cells) + " |\n")
    if robust:
        for ctrl, s in robust.items():
            out.write(
                f"\n**Robustness, {ctrl}**: {s['n_settings']} settings (floors x servo gains x "
                "model/sensor variants); medians and worst over the walks that completed\n\n"
            )
            out.write(
                "| case | not completed | median / worst total slip ° | "
                "median / worst max \\|yaw\\| ° |\n|---|---|---|---|\n"
            )
            for c, pc in s["per_case"].items():
                out.write(
                    f"| {c} | {pc['not_completed']} of {pc['runs']} | "
                    f"{_fmt(pc['median_total_slip_deg'], 3)} / "
                    f"{_fmt(pc['worst_total_slip_deg'], 2)} | "
                    f"{_fmt(pc['median_max_abs_yaw_deg'], 3)} / "
                    f"{_fmt(pc['worst_max_abs_yaw_deg'], 2)} |\n"
                )
            out.write(
                f"\nThe paper's ordering 1 < 3 < 2 < 4 holds in {s['paper_order_by_yaw_in']} of "
                f"{s['n_settings']} settings by max |yaw| and in {s['paper_order_by_slip_in']} by "
                f"total foot slip; Case 1 slips least in {s['case1_least_slip_in']}.\n"
            )
            for mu, e in s["effect"].items():
                out.write(
                    f"On μ_s {mu}: the quartic cases slip more than the friction cases "
                    f"(3 > 1 and 4 > 2) in {e['quartic_slips_more_pairs']} of {e['settings']} "
                    f"settings (3 > 1 in {e['case3_slips_more_than_1']}, 4 > 2 in "
                    f"{e['case4_slips_more_than_2']}); min(3, 4) > max(1, 2) in "
                    f"{e['quartic_slips_more_strict']}.\n"
                )
            out.write("\nZMP compensation (medians over the completed walks):\n\n")
            out.write(
                "| case | completed | total slip ° | ZMP err RMS mm | CoM offset RMS mm | "
                "foot rotation RMS mrad |\n|---|---|---|---|---|---|\n"
            )
            for pair in s["compensation"].values():
                for c, d in pair.items():
                    out.write(
                        f"| {c} | {d['completed']} | {_fmt(d['median_total_slip_deg'], 3)} | "
                        f"{_fmt(_mm(d['median_rms_zmp_error_m']), 1)} | "
                        f"{_fmt(_mm(d['median_com_offset_rms_m']), 2)} | "
                        f"{_fmt(_mm(d['median_foot_rotation_rms_rad']), 2)} |\n"
                    )
            out.write(
                "\n| μ_s | kp | kv | variant | order by total slip (worst last) | "
                "by max \\|yaw\\| | not completed |\n|---|---|---|---|---|---|---|\n"
            )
            for st in s["settings"]:
                out.write(
                    f"| {st['mu']:g} | {st['kp']:.0f} | {st['kv']:.0f} | {st['variant']} | "
                    f"{' < '.join(map(str, st['order_by_total_slip']))} | "
                    f"{' < '.join(map(str, st['order_by_max_yaw']))} | "
                    f"{st['not_completed'] or '—'} |\n"
                )
    return out.getvalue()


def write_table(out: Path, rows: list[dict[str, Any]], robust: dict | None, extra: dict) -> None:
    """cases.md, cases.csv, cases.json."""
    atomic_write(
        out / "cases.md",
        lambda p: p.write_text(cases_markdown(rows, robust, extra.get("slip_vs_friction"))),
    )
    cols = list(dict.fromkeys(k for r in rows for k in r))

    def w(p: Path) -> None:
        with open(p, "w", newline="") as fh:
            wr = csv.DictWriter(fh, fieldnames=cols, extrasaction="ignore")
            wr.writeheader()
            wr.writerows(rows)

    atomic_write(out / "cases.csv", w)
    write_json(out / "cases.json", {"cases": rows, "robustness": robust, **extra})


def run_cases(
    cfg: Config,
    out_dir: str | Path,
    *,
    controls: Sequence[str] = CONTROLS,
    video: bool = False,
    robust: bool = False,
    friction_curve: bool = True,
    workers: int = 2,
    progress: Callable[[str, int, int], None] | None = None,
) -> tuple[list[CaseRun], dict[str, Any] | None]:
    """The four-case study into ``out_dir`` (see module docstring).

    ``progress(stage, done, total)`` is called as runs finish (the CLI draws the bars).
    """
    from . import case_figures

    out = Path(out_dir)
    if cfg.gait.cycle == "min":
        # same parameters for every case: the longer slip-free minimum of the two friction cases
        from .cycle import min_slip_free_cycle

        cycle = max(min_slip_free_cycle(config_for_case(cfg, c)).cycle_s for c in (1, 2))
        cfg = cfg.with_overrides({"gait.cycle": cycle})
    plans = {c: plan(cfg, c) for c in CASES}  # an infeasible case fails here, before any output
    runs: list[CaseRun] = []
    total = len(controls) * len(CASES)
    for ctrl in controls:
        for c in CASES:
            runs.append(run_case(cfg, c, control=ctrl, planned=plans[c]))
            if progress:
                progress("cases", len(runs), total)
    # Fig. 6: the paper measures the sole's moment with floor friction 2 (no slip), Cases 1, 3.
    high_mu = {
        ctrl: {c: run_case(cfg, c, control=ctrl, mu=2.0, planned=plans[c]) for c in (1, 3)}
        for ctrl in controls
    }
    extra: dict[str, Any] = {"cycle_s": cfg.gait.cycle}
    slip_rows = None
    if friction_curve:
        slip_rows = slip_vs_friction(
            cfg,
            controls=controls,
            workers=workers,
            progress=(lambda i, n: progress("friction curve", i, n)) if progress else None,
        )
        extra["slip_vs_friction"] = slip_rows
    robust_rows = robust_summary = None
    if robust:
        robust_rows, robust_summary = robustness(
            cfg,
            controls=controls,
            workers=workers,
            progress=(lambda i, n: progress("robustness", i, n)) if progress else None,
        )
        extra["robustness_runs"] = robust_rows
    rows = [r.row for r in runs]
    write_table(out, rows, robust_summary, extra)
    for ctrl in controls:
        sel = [r for r in runs if r.control == ctrl]
        case_figures.fig5_zmp(sel, out / f"fig5_zmp_{ctrl}.png")
        case_figures.fig6_sole_moment(high_mu[ctrl], out / f"fig6_sole_moment_mu2_{ctrl}.png")
        case_figures.fig7_yaw(sel, out / f"fig7_yaw_{ctrl}.png")
    if slip_rows:
        case_figures.fig_slip_vs_friction(slip_rows, out / "slip_vs_friction.png")
    first = runs[0]
    case_figures.fig4_snapshots(first, out / "fig4_snapshots.png")
    if video:
        case_figures.write_video(first, out / "case1.mp4")
    return runs, robust_summary
