"""The four-case study: table, figures, robustness summary, video (skipped without GL)."""

import json

import pytest

from antislip import load_config
from antislip.case_figures import render_available
from antislip.cases import PAPER_RESULTS, cases_markdown, run_cases, summarize_robustness


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    out = tmp_path_factory.mktemp("cases")
    cfg = load_config(overrides={"gait.steps": 1, "planner.t_end_stand": 0.3})
    runs, _ = run_cases(cfg, out, video=True, progress=False)
    return out, runs


def test_table_has_every_case_next_to_the_paper(study):
    out, runs = study
    rows = json.loads((out / "cases.json").read_text())["cases"]
    assert [r["case"] for r in rows] == [1, 2, 3, 4]
    for r in rows:
        assert r["paper_max_yaw_deg"] == PAPER_RESULTS[r["case"]]["max_yaw_deg"]
        assert r["max_abs_yaw_deg"] is not None and r["fell"] in (True, False)
    md = (out / "cases.md").read_text()
    assert "| 1 | friction | yes |" in md and "(+0.36)" in md
    assert (out / "cases.csv").read_text().count("\n") == 5


def test_figures_are_written(study):
    out, _ = study
    for f in ("fig5_zmp.png", "fig6_sole_moment_mu2.png", "fig7_yaw.png"):
        assert (out / f).stat().st_size > 5000


def test_snapshots_and_video_when_gl_is_available(study):
    out, _ = study
    why = render_available()
    if why:
        assert not (out / "fig4_snapshots.png").exists()
        pytest.skip(f"no offscreen GL: {why}")
    assert (out / "fig4_snapshots.png").stat().st_size > 5000
    assert (out / "case1.gif").stat().st_size > 10000


def test_robustness_summary_and_ordering():
    rows = []
    yaw = {1: 0.1, 3: 0.5, 2: 1.0, 4: 2.0}
    for mu in (0.65, 0.75):
        for c, y in yaw.items():
            rows.append({"case": c, "kp": 4e4, "kv": 800.0, "mu": mu, "max_abs_yaw_deg": y,
                         "fell": c == 4 and mu == 0.75})
    s = summarize_robustness(rows)
    assert s["per_case"][4]["falls"] == 1 and s["per_case"][1]["median_max_abs_yaw_deg"] == 0.1
    assert s["paper_order_holds_in"] == 2 and s["case1_smallest_in"] == 2
    assert "Ordering 1 < 3 < 2 < 4 holds in 2 of 2" in cases_markdown(
        [{"case": 1, "swing_x": "friction", "zmp_compensation": True, "signed_max_yaw_deg": 0.1,
          "paper_max_yaw_deg": 0.36, "final_yaw_deg": 0.0, "paper_final_yaw_deg": -0.16,
          "rms_zmp_error_m": 0.01, "max_zmp_error_m": 0.02, "min_zmp_margin_m": 0.05,
          "frac_single_support_mz_over_permissible": 0.0, "max_foot_yaw_slip_deg": 0.1,
          "fell": False}], s)
