"""The four-case study: tables in both loops, figures, robustness summary, video (skipped
without GL). The study's headline comparisons on the full grid are pinned in
tests/test_stabilizer.py (slow)."""

import json

import pytest

from antislip import load_config
from antislip.case_figures import render_available
from antislip.cases import (
    PAPER_RESULTS,
    cases_markdown,
    robustness_settings,
    run_cases,
    summarize_robustness,
)


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("cases")
    cfg = load_config(overrides={"gait.steps": 1, "planner.t_end_stand": 0.3})
    runs, _ = run_cases(cfg, out, video=True, friction_curve=False, workers=1)
    return out, runs


def test_table_has_every_case_in_both_loops_next_to_the_paper(study):
    out, runs = study
    rows = json.loads((out / "cases.json").read_text())["cases"]
    assert [(r["case"], r["control"]) for r in rows] == [
        (c, loop) for loop in ("stabilized", "open_loop") for c in (1, 2, 3, 4)
    ]
    for r in rows:
        assert r["paper_max_yaw_deg"] == PAPER_RESULTS[r["case"]]["max_yaw_deg"]
        assert r["total_foot_yaw_slip_deg"] is not None and r["completed"] in (True, False)
        assert r["cycle_s"] == rows[0]["cycle_s"]  # one cycle for every case
    md = (out / "cases.md").read_text()
    assert "| 1 | stabilized | yes (1) |" in md and "(+0.36)" in md
    assert (out / "cases.csv").read_text().count("\n") == 9


def test_figures_are_written_per_loop(study):
    out, _ = study
    for loop in ("stabilized", "open_loop"):
        for f in ("fig5_zmp", "fig6_sole_moment_mu2", "fig7_yaw"):
            assert (out / f"{f}_{loop}.png").stat().st_size > 5000


def test_snapshots_and_video_when_gl_is_available(study):
    out, _ = study
    why = render_available()
    if why:
        assert not (out / "fig4_snapshots.png").exists()
        pytest.skip(f"no offscreen GL: {why}")
    assert (out / "fig4_snapshots.png").stat().st_size > 5000
    import imageio_ffmpeg

    frames, secs = imageio_ffmpeg.count_frames_and_secs(str(out / "case1.mp4"))
    assert frames > 30 and secs > 1.0


def _row(case, control, mu, kp, variant, slip, yaw=None, **kw):
    r = {
        "case": case,
        "control": control,
        "mu": mu,
        "kp": kp,
        "kv": kp / 50,
        "variant": variant,
        "total_foot_yaw_slip_deg": slip,
        "max_abs_yaw_deg": slip if yaw is None else yaw,
        "completed": True,
        "fell": False,
        "rms_zmp_error_m": 0.01 * case,
        "stabilizer_com_offset_rms_m": 0.001,
        "stabilizer_foot_rotation_rms_rad": 0.002,
    }
    r.update(kw)
    return r


def test_robustness_summary_orders_and_counts():
    slips = {1: 0.01, 3: 0.5, 2: 1.0, 4: 2.0}  # the paper's order
    rows = []
    for mu in (0.6, 0.75):
        for kp in (2e4, 4e4):
            for c, s in slips.items():
                rows.append(_row(c, "stabilized", mu, kp, "exact", s))
    # one setting where Case 4 fell: it ranks last, and the fall is reported
    rows = [r for r in rows if not (r["mu"] == 0.75 and r["kp"] == 4e4 and r["case"] == 4)]
    rows.append(_row(4, "stabilized", 0.75, 4e4, "exact", 0.001, fell=True, completed=False))
    # and one where Case 2 slips less than Case 4 (4 > 2 holds) but more than Case 3 ...
    s = summarize_robustness(rows)["stabilized"]
    assert s["n_settings"] == 4
    assert (
        s["per_case"][4]["not_completed"] == 1 and s["per_case"][1]["median_total_slip_deg"] == 0.01
    )
    assert s["paper_order_by_slip_in"] == 4 and s["case1_least_slip_in"] == 4
    assert s["effect"]["0.6"] == {
        "settings": 2,
        "case3_slips_more_than_1": 2,
        "case4_slips_more_than_2": 2,
        "quartic_slips_more_pairs": 2,
        "quartic_slips_more_strict": 0,  # Case 2 (1.0) slips more than Case 3 (0.5)
    }
    fallen = [st for st in s["settings"] if st["not_completed"]]
    assert len(fallen) == 1 and fallen[0]["not_completed"] == [4]
    assert fallen[0]["order_by_total_slip"][-1] == 4
    comp = s["compensation"]["1_vs_2"]
    assert comp[1]["median_total_slip_deg"] == 0.01 and comp[2]["median_rms_zmp_error_m"] == 0.02
    md = cases_markdown([], {"stabilized": s})
    assert "holds in 4 of 4 settings by max |yaw|" in md.replace("\\|", "|")
    assert "On μ_s 0.6: the quartic cases slip more" in md


def test_quartic_slipping_less_breaks_the_effect():
    rows = [
        _row(c, "open_loop", 0.6, 4e4, "exact", s) for c, s in {1: 0.5, 2: 1, 3: 0.1, 4: 2}.items()
    ]
    s = summarize_robustness(rows)["open_loop"]
    assert s["effect"]["0.6"]["quartic_slips_more_pairs"] == 0
    assert s["settings"][0]["case3_over_case1_slip"] == pytest.approx(0.2)


def test_robustness_grid_has_nine_settings_per_floor():
    st = robustness_settings()
    by_mu = {}
    for x in st:
        by_mu.setdefault(x["mu"], []).append(x)
    assert sorted(by_mu) == [0.6, 0.75, 1.0, 2.0]
    assert all(len(v) == 9 for v in by_mu.values())
    noisy = [x for x in st if x["variant"] != "exact"]
    assert all(x["overrides"]["sim.noise.force_n"] == 5.0 for x in noisy)
    assert {x["overrides"]["sim.model_error.mass_scale"] for x in noisy} == {0.9, 1.1}


def test_studies_know_the_metric_names_without_mujoco():
    """The case, fault and sweep modules read METRIC_KEYS from the pure-numpy metrics module;
    importing them loads no MuJoCo (it is loaded only to simulate)."""
    import subprocess
    import sys

    code = (
        "import sys, antislip.cases, antislip.faults, antislip.sweep\n"
        "sys.exit('mujoco' in sys.modules)"
    )
    assert subprocess.run([sys.executable, "-c", code]).returncode == 0
