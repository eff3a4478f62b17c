"""Parameter sweeps on Dask: every combination of a grid, one row per run, resumable.

A grid file (YAML)::

    config: base.yaml          # optional, relative to the grid file
    set: {gait.steps: 6}       # fixed overrides for every run
    zip:                       # lists varied together (equal lengths), optional
      robot.mass.trunk: [56.0, 50.0]
      robot.mass.shank_foot: [3.5, 5.0]
    grid:                      # the Cartesian product of these lists
      gait.swing_x: [friction, quartic]
      ground.mu_static: [0.65, 0.75]
    case: null                 # optional paper case 1-4 applied to every run
    task: simulate             # simulate (plan + MuJoCo) | plan | fastest (+ simulate it)

``task`` and ``case`` may also be listed under ``grid`` or ``zip`` to vary them per run.

Runs go to a ``dask.distributed`` cluster: a local one (loopback, one process per worker) or
an existing one by address. Each finished run is appended to ``results.csv`` at once (flushed
and fsync'ed), so an interrupted sweep resumes where it stopped: runs whose ``run_id`` is already
in the file are not computed again. A run that fails or falls is a row with its status and
error, never a crashed sweep.
"""

from __future__ import annotations

import csv
import hashlib
import itertools
import json
import os
import time
from pathlib import Path
from typing import Any

import yaml

from .config import read_yaml
from .errors import ConfigError
from .sim.metrics import METRIC_KEYS

__all__ = ["load_grid", "expand_grid", "run_one", "run_sweep", "OUTPUT_COLUMNS"]

OUTPUT_COLUMNS = (
    "status",
    "error",
    "wall_s",
    "speed_kmh",
    "cycle_s",
    "step_length_m",
    "double_support_ratio_used",
    "step_height_m",
    "plan_mz_ratio_max",
    "plan_zmp_err_max_x_m",
    "plan_zmp_err_max_y_m",
    "active_constraints",
    *METRIC_KEYS,
)
GRID_KEYS = {"config", "set", "zip", "grid", "case", "task"}
TASKS = ("simulate", "plan", "fastest")


def load_grid(path: str | Path) -> dict[str, Any]:
    """Read and check a grid file (one-line ConfigError on bad input)."""
    p = Path(path)
    if not p.is_file():
        raise ConfigError("GRID", str(path), "file not found")
    try:
        g = read_yaml(p.read_text()) or {}
    except yaml.YAMLError:
        raise ConfigError("GRID", str(path), "is not valid YAML") from None
    if not isinstance(g, dict):
        raise ConfigError("GRID", str(path), "must hold a mapping")
    for k in g:
        if k not in GRID_KEYS:
            raise ConfigError(
                f"grid.{k}", g[k], "unknown key (known: " + ", ".join(sorted(GRID_KEYS)) + ")"
            )
    for sec in ("set", "zip", "grid"):
        if g.get(sec) is not None and not isinstance(g[sec], dict):
            raise ConfigError(f"grid.{sec}", g[sec], "must be a mapping of dotted keys")
    for sec in ("zip", "grid"):
        for k, v in (g.get(sec) or {}).items():
            if not isinstance(v, list) or not v:
                raise ConfigError(f"grid.{sec}.{k}", v, "must be a non-empty list")
    lens = {len(v) for v in (g.get("zip") or {}).values()}
    if len(lens) > 1:
        raise ConfigError("grid.zip", sorted(lens), "lists must have equal lengths")
    task = g.get("task", "simulate")
    if task not in TASKS:
        raise ConfigError("grid.task", task, "must be one of " + " | ".join(TASKS))
    base = g.get("config")
    if base is not None:
        base = str((p.parent / base).resolve())
    return {
        "config": base,
        "set": g.get("set") or {},
        "zip": g.get("zip") or {},
        "grid": g.get("grid") or {},
        "case": g.get("case"),
        "task": task,
    }


def expand_grid(grid: dict[str, Any]) -> list[dict[str, Any]]:
    """Every run's overrides (zip rows x grid product), with a stable ``run_id``."""
    zkeys = list(grid["zip"])
    zrows = list(zip(*grid["zip"].values())) if zkeys else [()]
    gkeys = list(grid["grid"])
    runs = []
    for zr in zrows:
        for combo in itertools.product(*grid["grid"].values()) if gkeys else [()]:
            ov = dict(grid["set"])
            ov.update(dict(zip(zkeys, zr)))
            ov.update(dict(zip(gkeys, combo)))
            task = ov.pop("task", grid["task"])
            case = ov.pop("case", grid["case"])
            if task not in TASKS:
                raise ConfigError("grid.task", task, "must be one of " + " | ".join(TASKS))
            key = json.dumps(
                {"ov": ov, "case": case, "task": task, "config": grid["config"]},
                sort_keys=True,
                default=str,
            )
            runs.append(
                {
                    "run_id": hashlib.sha1(key.encode()).hexdigest()[:12],
                    "overrides": ov,
                    "task": task,
                    "case": case,
                }
            )
    return runs


def run_one(
    config_path: str | None, overrides: dict[str, Any], case: int | None, task: str
) -> dict[str, Any]:
    """Plan (+ simulate, or find the fastest gait and simulate it) one run; never raises."""
    from .config import load_config
    from .errors import AntislipError

    t0 = time.perf_counter()
    row: dict[str, Any] = {"status": "ok", "error": ""}
    try:
        cfg = load_config(config_path, overrides)
        if task == "fastest":
            from .fastest import fastest_gait

            res = fastest_gait(cfg)
            cfg = res.config
            row.update(speed_kmh=res.speed_kmh, active_constraints="; ".join(res.active))
        from .planner import plan

        p = plan(cfg, case)
        s = p.summary
        row.update(
            speed_kmh=row.get("speed_kmh", s["speed_kmh"]),
            cycle_s=s["cycle_s"],
            step_length_m=p.config.gait.step_length,
            double_support_ratio_used=p.config.gait.double_support_ratio,
            step_height_m=p.config.gait.step_height,
            plan_mz_ratio_max=s["mz_ratio_max"],
            plan_zmp_err_max_x_m=s["zmp_model_err_max_m"][0],
            plan_zmp_err_max_y_m=s["zmp_model_err_max_m"][1],
        )
        if task in ("simulate", "fastest"):
            from .sim import simulate

            m = simulate(p).metrics
            for k in OUTPUT_COLUMNS:
                if k in m:
                    row[k] = m[k]
            if m.get("fell"):
                row["status"] = "fell"
            elif m.get("unstable"):
                row["status"] = "unstable"
            elif not m.get("completed"):
                row["status"] = "ended early"
    except AntislipError as exc:
        row.update(status="error", error=str(exc))
    except Exception as exc:  # noqa: BLE001 - a crashed run is a row, not a crashed sweep
        row.update(status="error", error=f"{type(exc).__name__}: {exc}")
    row["wall_s"] = time.perf_counter() - t0
    return row


def _read_done(path: Path, columns: list[str]) -> dict[str, dict[str, str]]:
    """Complete rows already in results.csv (a torn last line is dropped and rewritten)."""
    if not path.exists():
        return {}
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    good = [r for r in body if len(r) == len(header)]
    if header != columns:
        raise ConfigError("--out", str(path.parent), "holds results of a different grid")
    if len(good) != len(body):  # rewrite without the torn line
        tmp = path.with_suffix(".tmp")
        with open(tmp, "w", newline="") as fh:
            w = csv.writer(fh)
            w.writerow(header)
            w.writerows(good)
        os.replace(tmp, path)
    return {r[0]: dict(zip(header, r)) for r in good}


def run_sweep(
    grid_path: str | Path,
    out_dir: str | Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run (or resume) a sweep. Returns counts and the results path."""
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    grid = load_grid(grid_path)
    runs = expand_grid(grid)
    in_keys = list(dict.fromkeys(k for r in runs for k in r["overrides"]))
    columns = ["run_id", "task", "case", *in_keys, *OUTPUT_COLUMNS]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    path = out / "results.csv"
    done = _read_done(path, columns)
    todo = [r for r in runs if r["run_id"] not in done]
    if workers < 1:
        raise ConfigError("--workers", workers, "must be >= 1")
    computed = errors = 0
    new_file = not path.exists()
    with open(path, "a", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
        if new_file:
            w.writeheader()
            fh.flush()
        if todo:
            if scheduler:
                client = Client(scheduler)
                cluster = None
            else:
                # one BLAS/OpenMP thread per worker process: the workers are the parallelism
                for var in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
                    os.environ.setdefault(var, "1")
                cluster = LocalCluster(
                    n_workers=workers,
                    threads_per_worker=1,
                    processes=True,
                    host="127.0.0.1",
                    dashboard_address=None,
                )
                client = Client(cluster)
            try:
                futs = {
                    client.submit(
                        run_one,
                        grid["config"],
                        r["overrides"],
                        r["case"],
                        r["task"],
                        key=f"run-{r['run_id']}",
                        pure=False,
                    ): r
                    for r in todo
                }
                bar = tqdm(
                    total=len(runs),
                    initial=len(done),
                    desc="sweep",
                    unit="run",
                    disable=not progress,
                )
                for fut in as_completed(futs):
                    r = futs[fut]
                    try:
                        res = fut.result()
                    except Exception as exc:  # noqa: BLE001 - e.g. a worker died
                        res = {"status": "error", "error": f"{type(exc).__name__}: {exc}"}
                    row = {
                        "run_id": r["run_id"],
                        "task": r["task"],
                        "case": r["case"],
                        **r["overrides"],
                        **res,
                    }
                    w.writerow(row)
                    fh.flush()
                    os.fsync(fh.fileno())
                    computed += 1
                    errors += res.get("status") == "error"
                    bar.update(1)
                bar.close()
            finally:
                client.close()
                if cluster is not None:
                    cluster.close()
    return {
        "total": len(runs),
        "done_before": len(done),
        "computed": computed,
        "errors": errors,
        "results": str(path),
    }
