"""Sweeps on dask.distributed: same rows on 1 and 2 workers; kill and resume; results.parquet,
provenance columns, bad --scheduler addresses, file modes."""

import csv
import math
import os
import signal
import socket
import stat
import subprocess
import sys
import time

import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from antislip import ConfigError
from antislip.sweep import (
    LATER_COLUMNS,
    OUTPUT_COLUMNS,
    PROVENANCE_COLUMNS,
    expand_grid,
    load_grid,
    run_one,
    run_sweep,
)

GRID = """
set: {gait.steps: 1, planner.t_end_stand: 0.3, planner.t_final_ds: 0.5}
grid:
  gait.swing_x: [friction, quartic]
  ground.mu_static: [0.6, 0.9]
task: simulate
"""
VOLATILE = {"wall_s", "realtime_factor"}  # timing columns differ between runs


PLAN_GRID = "set: {gait.steps: 1}\ngrid:\n  gait.cycle: [0.5, 0.6]\ntask: plan\n"


def _rows(path):
    with open(path, newline="") as fh:
        return {
            r["run_id"]: {k: v for k, v in r.items() if k not in VOLATILE}
            for r in csv.DictReader(fh)
        }


def _check_parquet(out):
    """results.parquet holds the rows of results.csv, typed; returns its rows by run_id."""
    with open(out / "results.csv", newline="") as fh:
        header = next(csv.reader(fh))
        fh.seek(0)
        rows = {r["run_id"]: r for r in csv.DictReader(fh)}
    t = pq.read_table(out / "results.parquet")
    assert t.column_names == header
    sch = t.schema
    for c in ("run_id", "task", "status", "error", "antislip_version", "config_sha256"):
        assert pa.types.is_string(sch.field(c).type), c
    for c in ("completed", "fell", "unstable"):
        assert pa.types.is_boolean(sch.field(c).type), c
    for c in ("case", "strides_completed", "schema_version"):
        assert pa.types.is_integer(sch.field(c).type), c
    for c in ("wall_s", "speed_kmh", "max_abs_yaw_deg", "realtime_factor"):
        assert pa.types.is_floating(sch.field(c).type), c
    got = {r["run_id"]: r for r in t.to_pylist()}
    assert got.keys() == rows.keys()
    for rid, want in rows.items():
        for k, cell in want.items():
            v = got[rid][k]
            if cell == "":
                assert v is None, (rid, k)
            elif isinstance(v, bool):
                assert str(v) == cell, (rid, k)
            elif isinstance(v, float):
                assert v == float(cell) or (math.isnan(v) and math.isnan(float(cell))), (rid, k)
            else:
                assert str(v) == cell, (rid, k)
    return got


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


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
    for r in r1.values():
        assert r["status"] in ("ok", "fell", "unstable", "ended early")
        # status agrees with the simulation's columns, present in every row
        assert (r["status"] == "fell") == (r["fell"] == "True")
        assert (r["status"] == "unstable") == (r["unstable"] == "True" and r["fell"] == "False")
        assert (r["status"] == "ok") == (r["completed"] == "True")
        assert (r["instability"] != "") == (r["status"] == "unstable")
        assert all(r[k] != "" for k in PROVENANCE_COLUMNS if k != "git_commit")
    p1, p2 = _check_parquet(tmp_path / "one"), _check_parquet(tmp_path / "two")
    strip = lambda t: {i: {k: v for k, v in r.items() if k not in VOLATILE} for i, r in t.items()}  # noqa: E731
    assert strip(p1) == strip(p2)
    assert list(p1) == [r["run_id"] for r in expand_grid(load_grid(g))]  # in grid order


def test_a_failing_run_is_a_row_not_a_crash(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text(
        "set: {gait.steps: 1}\n"
        "zip:\n  gait.cycle: [0.3, 0.6, 0.6]\n  ground.mu_static: [0.7, 0.7, -1.0]\n"
        "task: plan\n"
    )
    s = run_sweep(g, tmp_path / "o", workers=1, progress=False)
    rows = list(_rows(tmp_path / "o" / "results.csv").values())
    assert s["errors"] == 2 and len(rows) == 3
    by_cycle = {(r["gait.cycle"], r["ground.mu_static"]): r for r in rows}
    infeasible, ok, bad = by_cycle["0.3", "0.7"], by_cycle["0.6", "0.7"], by_cycle["0.6", "-1.0"]
    assert infeasible["status"] == "error" and "infeasible gait" in infeasible["error"]
    assert "slip-free" in infeasible["error"]
    assert bad["status"] == "error" and "ground.mu_static" in bad["error"]
    assert ok["status"] == "ok" and ok["error"] == ""
    for r in (infeasible, bad):  # never looks like a walk or a fall
        assert all(r[k] == "" for k in ("completed", "fell", "unstable", "speed_kmh"))
    for r in rows:  # provenance in every row; the config hash wherever the config loaded
        assert r["antislip_version"] and r["mujoco_version"] and r["schema_version"]
    assert len(infeasible["config_sha256"]) == len(ok["config_sha256"]) == 64
    assert infeasible["config_sha256"] != ok["config_sha256"]
    assert bad["config_sha256"] == ""
    _check_parquet(tmp_path / "o")


def test_run_one_planning_failure_is_an_error_row_not_a_fall():
    row = run_one(None, {"gait.steps": 1, "gait.cycle": 0.3}, None, "simulate")
    assert row["status"] == "error" and row["error"].startswith("infeasible gait")
    assert not {"completed", "fell", "unstable", "instability"} & row.keys()
    assert set(PROVENANCE_COLUMNS) <= row.keys()
    row = run_one(None, {"gait.nosuch": 1}, None, "simulate")
    assert row["status"] == "error" and "gait.nosuch" in row["error"]
    assert "config_sha256" not in row and row["antislip_version"]
    assert "instability" in OUTPUT_COLUMNS and {"completed", "unstable"} <= set(OUTPUT_COLUMNS)


def test_unreachable_scheduler_is_a_one_line_config_error(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text(PLAN_GRID)
    addr = f"tcp://127.0.0.1:{_free_port()}"
    t0 = time.perf_counter()
    with pytest.raises(ConfigError) as ei:
        run_sweep(g, tmp_path / "o", scheduler=addr, connect_timeout_s=0.5, progress=False)
    assert time.perf_counter() - t0 < 5.0
    msg = str(ei.value)
    assert ei.value.key == "--scheduler" and "\n" not in msg
    assert f"scheduler unreachable at {addr} after waiting 0.5 s" in msg
    assert not (tmp_path / "o").exists()  # nothing written
    with pytest.raises(ConfigError, match="connect_timeout_s"):
        run_sweep(g, tmp_path / "o", scheduler=addr, connect_timeout_s=0, progress=False)


@pytest.mark.parametrize(
    "addr, why",
    [
        ("foo", "no scheme and no port"),
        ("tcp://", "no port"),
        ("tcp://host:abc", "the port is not a number"),
        ("tcp://127.0.0.1:99999", "out of range"),
        ("http://127.0.0.1:8786", "unknown scheme 'http'"),
        ("  ", "expected SCHEME://HOST:PORT"),
    ],
)
def test_malformed_scheduler_address_is_a_config_error(tmp_path, addr, why):
    g = tmp_path / "g.yaml"
    g.write_text(PLAN_GRID)
    with pytest.raises(ConfigError, match="malformed scheduler address") as ei:
        run_sweep(g, tmp_path / "o", scheduler=addr, progress=False)
    assert why in str(ei.value) and ei.value.key == "--scheduler"
    assert not (tmp_path / "o").exists()


def test_cli_malformed_scheduler_prints_one_line(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text(PLAN_GRID)
    cmd = [sys.executable, "-m", "antislip.cli", "sweep", str(g), "--out", str(tmp_path / "o")]
    p = subprocess.run([*cmd, "--scheduler", "foo"], capture_output=True, text=True, timeout=60)
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        "antislip: config error: --scheduler = 'foo': malformed scheduler address (expected "
        "SCHEME://HOST:PORT, e.g. tcp://127.0.0.1:8786; no scheme and no port)"
    ]


def test_old_results_csv_without_the_new_columns_resumes(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text(PLAN_GRID)
    out = tmp_path / "o"
    out.mkdir()
    first, second = expand_grid(load_grid(g))
    cols = ["run_id", "task", "case", "gait.steps", "gait.cycle", *OUTPUT_COLUMNS]
    old_cols = [c for c in cols if c not in LATER_COLUMNS]  # a results.csv of antislip 0.1
    old_row = {"run_id": first["run_id"], "task": "plan", "case": "", "gait.steps": 1}
    old_row.update({"gait.cycle": 0.5, "status": "ok", "speed_kmh": 2.0, "wall_s": 0.1})
    with open(out / "results.csv", "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=old_cols, restval="")
        w.writeheader()
        w.writerow(old_row)
    s = run_sweep(g, out, workers=1, progress=False)
    assert s["done_before"] == 1 and s["computed"] == 1 and s["errors"] == 0
    with open(out / "results.csv", newline="") as fh:
        header = next(csv.reader(fh))
    assert header == [*cols, *PROVENANCE_COLUMNS]
    rows = _rows(out / "results.csv")
    old, new = rows[first["run_id"]], rows[second["run_id"]]
    assert old["speed_kmh"] == "2.0" and old["status"] == "ok"  # kept as it was
    assert all(old[k] == "" for k in LATER_COLUMNS)  # unknown provenance stays empty
    assert new["status"] == "ok" and len(new["config_sha256"]) == 64
    got = _check_parquet(out)
    assert got[first["run_id"]]["config_sha256"] is None
    assert got[second["run_id"]]["schema_version"] == int(new["schema_version"])


def test_output_files_follow_the_umask(tmp_path):
    g = tmp_path / "g.yaml"
    g.write_text(PLAN_GRID)
    out = tmp_path / "o"
    old = os.umask(0o022)
    try:
        run_sweep(g, out, workers=1, progress=False)
        mode = lambda name: stat.S_IMODE((out / name).stat().st_mode)  # noqa: E731
        assert mode("results.csv") == mode("results.parquet") == 0o644
        # the rewrite of a torn last line and the parquet are atomic and follow the umask too
        before = _rows(out / "results.csv")
        with open(out / "results.csv", "a") as fh:
            fh.write("abc,plan")
        os.umask(0o077)
        s = run_sweep(g, out, workers=1, progress=False)  # all done: no cluster
        assert s["computed"] == 0 and _rows(out / "results.csv") == before
        assert mode("results.csv") == mode("results.parquet") == 0o600
    finally:
        os.umask(old)
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "results.parquet"]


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
