"""Sweeps on dask.distributed: same rows on 1 and 2 workers; kill and resume."""

import csv
import os
import signal
import subprocess
import sys
import time

import pytest

from antislip import ConfigError
from antislip.sweep import expand_grid, load_grid, run_sweep

GRID = """
set: {gait.steps: 1, planner.t_end_stand: 0.3, planner.t_final_ds: 0.5}
grid:
  gait.swing_x: [friction, quartic]
  ground.mu_static: [0.6, 0.9]
task: simulate
"""
VOLATILE = {"wall_s", "realtime_factor"}  # timing columns differ between runs


def _rows(path):
    with open(path, newline="") as fh:
        return {
            r["run_id"]: {k: v for k, v in r.items() if k not in VOLATILE}
            for r in csv.DictReader(fh)
        }


def test_grid_expansion_and_validation(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text(GRID + "zip:\n  robot.mass.trunk: [30, 40]\n  robot.mass.thigh: [10, 5]\n")
    runs = expand_grid(load_grid(g))
    assert len(runs) == 8 and len({r["run_id"] for r in runs}) == 8
    assert {r["overrides"]["robot.mass.trunk"] for r in runs} == {30, 40}
    bad = tmp_path / "b.yaml"
    bad.write_text("grid: {gait.cycle: 0.5}\n")
    with pytest.raises(ConfigError, match="non-empty list"):
        load_grid(bad)
    bad.write_text("task: dance\n")
    with pytest.raises(ConfigError, match="simulate"):
        load_grid(bad)


def test_two_workers_give_the_same_rows_as_one(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text(GRID)
    s1 = run_sweep(g, tmp_path / "one", workers=1, progress=False)
    s2 = run_sweep(g, tmp_path / "two", workers=2, progress=False)
    assert s1["computed"] == s2["computed"] == 4 and s1["errors"] == 0
    r1, r2 = _rows(tmp_path / "one" / "results.csv"), _rows(tmp_path / "two" / "results.csv")
    assert r1 == r2
    assert all(r["status"] in ("ok", "fell", "unstable", "ended early") for r in r1.values())


def test_a_failing_run_is_a_row_not_a_crash(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text("set: {gait.steps: 1}\ngrid:\n  gait.cycle: [0.3, 0.6]\ntask: plan\n")
    s = run_sweep(g, tmp_path / "o", workers=1, progress=False)
    rows = list(_rows(tmp_path / "o" / "results.csv").values())
    assert s["errors"] == 1 and len(rows) == 2
    err = next(r for r in rows if r["status"] == "error")
    assert "minimum slip-free cycle" in err["error"]


def test_killed_sweep_resumes_without_recomputing(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text(GRID)
    out = tmp_path / "o"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "antislip.cli",
            "sweep",
            str(g),
            "--out",
            str(out),
            "--workers",
            "1",
            "--quiet",
        ],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
        start_new_session=True,
    )
    res = out / "results.csv"
    t0 = time.time()
    try:
        while time.time() - t0 < 120:
            if res.exists() and len(res.read_text().splitlines()) >= 3:  # header + 2 rows
                break
            time.sleep(0.2)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)
        proc.wait()
    before = _rows(res)
    assert 2 <= len(before) < 4
    s = run_sweep(g, out, workers=1, progress=False)
    assert s["done_before"] == len(before)
    assert s["computed"] == 4 - len(before)
    after = _rows(res)
    assert len(after) == 4
    for k, v in before.items():
        assert after[k] == v  # finished rows kept as they were
