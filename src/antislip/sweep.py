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
error, never a crashed sweep. When every run has a row, the same rows are also written, typed
(numbers, booleans, strings; an empty cell is null), in grid order, to ``results.parquet``.

``status`` of a row: ``ok`` (walked the whole plan; for ``task: plan``, planned), ``fell``,
``unstable`` (MuJoCo instability, reason in ``instability``), ``ended early`` (stopped before the
plan's end without either), or ``error`` (planning or the run failed; the message is in
``error`` and the simulation columns are empty). Every row also records where it came from:
``antislip_version``, ``git_commit``, ``mujoco_version``, ``schema_version`` and
``config_sha256`` (SHA-256 of the resolved config the run used; empty when the config did not
load). A ``results.csv`` written before these columns existed resumes: its rows are kept, with
the new columns empty.

An address given with ``--scheduler`` is checked first (``SCHEME://HOST:PORT``; the scheme may
be left out for ``tcp``), then connected to within :data:`CONNECT_TIMEOUT_S`; a malformed or
unreachable address is a one-line :class:`~antislip.errors.ConfigError`, raised before any
output file is created.
"""

from __future__ import annotations

import asyncio
import csv
import hashlib
import itertools
import json
import math
import os
import time
from pathlib import Path
from typing import Any

import yaml

from .config import DuplicateKeyError, read_text_file, read_yaml
from .errors import ConfigError
from .io import atomic_write
from .sim.metrics import METRIC_KEYS

__all__ = [
    "load_grid",
    "expand_grid",
    "run_one",
    "run_sweep",
    "OUTPUT_COLUMNS",
    "PROVENANCE_COLUMNS",
    "CONNECT_TIMEOUT_S",
]

#: [s] how long connecting to a ``--scheduler`` may take before it counts as unreachable
CONNECT_TIMEOUT_S = 10.0
#: the provenance record of :func:`antislip.provenance.provenance`, one column each
PROVENANCE_COLUMNS = (
    "antislip_version",
    "git_commit",
    "mujoco_version",
    "schema_version",
    "config_sha256",
)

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
#: columns a results.csv of an older antislip may lack; it still resumes (they stay empty)
LATER_COLUMNS = frozenset({"instability", "strides_planned", *PROVENANCE_COLUMNS})
#: column types in results.parquet (other output columns are float64; the grid's own columns
#: take the type of their values). A column whose cells do not all parse falls back to string.
STRING_COLUMNS = frozenset(
    {"run_id", "task", "status", "error", "active_constraints", "instability"}
    | {"antislip_version", "git_commit", "mujoco_version", "config_sha256"}
)
BOOL_COLUMNS = frozenset({"completed", "fell", "unstable"})
INT_COLUMNS = frozenset({"case", "strides_completed", "strides_planned", "schema_version"})
GRID_KEYS = {"config", "set", "zip", "grid", "case", "task"}
TASKS = ("simulate", "plan", "fastest")


def load_grid(path: str | Path) -> dict[str, Any]:
    """Read and check a grid file (one-line ConfigError on bad input)."""
    p = Path(path)
    text = read_text_file(p, "GRID")
    try:
        g = read_yaml(text) or {}
    except DuplicateKeyError as exc:
        raise exc.as_config_error(str(path)) from None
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
    """Plan (+ simulate, or find the fastest gait and simulate it) one run; never raises.

    The row holds the provenance columns (``config_sha256`` of the config the run used: after
    the fastest-gait search and the case, with an automatic cycle resolved; of the config as
    loaded when planning failed; absent when the config did not load) and a ``status``: ``error``
    whenever anything raised, else ``fell`` / ``unstable`` / ``ended early`` / ``ok`` from the
    simulation's metrics.
    """
    from .config import load_config
    from .errors import AntislipError
    from .provenance import config_hash, provenance

    t0 = time.perf_counter()
    row: dict[str, Any] = {"status": "ok", "error": ""}
    try:
        row.update(provenance())
        cfg = load_config(config_path, overrides)
        row["config_sha256"] = config_hash(cfg)
        if task == "fastest":
            from .fastest import fastest_gait

            res = fastest_gait(cfg)
            cfg = res.config
            row.update(speed_kmh=res.speed_kmh, active_constraints="; ".join(res.active))
            row["config_sha256"] = config_hash(cfg)
        from .planner import plan

        p = plan(cfg, case)
        row["config_sha256"] = config_hash(p.config)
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
    if row["status"] == "error":  # a failed run never looks like a walk or a fall
        for k in METRIC_KEYS:
            row.pop(k, None)
        row.pop("instability", None)
    row["wall_s"] = time.perf_counter() - t0
    return row


def _write_csv(path: Path, header: list[str], rows: list[list[str]]) -> None:
    """Replace ``path`` with these rows, atomically (the user's umask gives the mode)."""

    def w(tmp: Path) -> None:
        with open(tmp, "w", newline="") as fh:
            wr = csv.writer(fh)
            wr.writerow(header)
            wr.writerows(rows)
            fh.flush()
            os.fsync(fh.fileno())

    atomic_write(path, w)


def _read_done(path: Path, columns: list[str]) -> dict[str, dict[str, str]]:
    """Complete rows already in results.csv (a torn last line is dropped and rewritten).

    A file from an older antislip that lacks only :data:`LATER_COLUMNS` is rewritten with
    ``columns`` (the missing cells empty), so the sweep resumes and appends full rows to it.
    """
    if not path.exists():
        return {}
    with open(path, newline="") as fh:
        rows = list(csv.reader(fh))
    if not rows:
        return {}
    header, body = rows[0], rows[1:]
    good = [r for r in body if len(r) == len(header)]
    missing = [c for c in columns if c not in header]
    extra = [c for c in header if c not in columns]
    if extra or not set(missing) <= LATER_COLUMNS or len(set(header)) != len(header):
        raise ConfigError(
            "--out",
            str(path.parent),
            "holds results of a different grid (results.csv columns differ: "
            + "; ".join(
                f"{what} {', '.join(cs)}"
                for what, cs in (("missing", missing), ("unexpected", extra))
                if cs
            )
            + ")",
        )
    if header != columns:  # older layout: same runs, fewer columns
        good = [[dict(zip(header, r)).get(c, "") for c in columns] for r in good]
        _write_csv(path, columns, good)
    elif len(good) != len(body):  # rewrite without the torn line
        _write_csv(path, columns, good)
    return {r[0]: dict(zip(columns, r)) for r in good}


def _check_address(address: Any) -> str:
    """``address`` stripped, or a one-line ConfigError when Dask could not parse it."""
    from distributed.comm import registry
    from distributed.comm.addressing import parse_address, parse_host_port

    expected = "malformed scheduler address (expected SCHEME://HOST:PORT, e.g. tcp://127.0.0.1:8786"
    if not isinstance(address, str) or not address.strip():
        raise ConfigError("--scheduler", address, expected + ")")
    address = address.strip()
    try:
        scheme, loc = parse_address(address)
        try:
            registry.get_backend(scheme)
        except (ValueError, ImportError):
            raise ValueError(f"unknown scheme {scheme!r}") from None
        if scheme in ("tcp", "tls", "ws", "wss"):
            if ":" not in loc.rpartition("]")[2]:
                raise ValueError("no port" if "://" in address else "no scheme and no port")
            host, port = parse_host_port(loc)
            if not host:
                raise ValueError("no host")
            if not 0 < port < 65536:
                raise ValueError(f"port {port} out of range 1-65535")
    except (ValueError, TypeError) as exc:
        msg = str(exc)
        if msg.startswith("invalid literal for int()"):
            msg = "the port is not a number"
        raise ConfigError("--scheduler", address, f"{expected}; {msg})") from None
    return address


def _os_reason(exc: BaseException) -> str | None:
    """The operating system's words (e.g. ``Connection refused``) from an exception's chain."""
    seen: set[int] = set()
    x: BaseException | None = exc
    while x is not None and id(x) not in seen:
        seen.add(id(x))
        if isinstance(x, OSError) and x.strerror:
            return str(x.strerror)
        x = x.__cause__ or x.__context__
    return None


def _connect(address: str, timeout_s: float) -> Any:
    """A Client of the scheduler at ``address``, or a one-line ConfigError within about
    ``timeout_s`` seconds."""
    from distributed import Client

    try:
        return Client(address, timeout=timeout_s)
    except (OSError, asyncio.TimeoutError) as exc:  # refused, no route, DNS, handshake timeout
        raise ConfigError(
            "--scheduler",
            address,
            f"scheduler unreachable at {address} after waiting {timeout_s:g} s"
            + (f" ({why})" if (why := _os_reason(exc)) else ""),
        ) from None
    except ValueError as exc:
        raise ConfigError("--scheduler", address, f"malformed scheduler address: {exc}") from None
    except Exception as exc:  # noqa: BLE001 - e.g. another server answered on that port
        raise ConfigError(
            "--scheduler",
            address,
            f"no Dask scheduler answered at {address} ({type(exc).__name__})",
        ) from None


def _column_kind(col: str, grid_values: dict[str, list[Any]]) -> str:
    """``string`` | ``bool`` | ``int`` | ``float`` for a results column."""
    if col in STRING_COLUMNS:
        return "string"
    if col in BOOL_COLUMNS:
        return "bool"
    if col in INT_COLUMNS:
        return "int"
    if col in grid_values:  # an input: the type of the grid's values
        vals = [v for v in grid_values[col] if v is not None]
        if vals and all(isinstance(v, bool) for v in vals):
            return "bool"
        if vals and all(isinstance(v, int) and not isinstance(v, bool) for v in vals):
            return "int"
        if vals and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in vals):
            return "float"
        return "string"
    return "float"


def _parse(cell: str, kind: str) -> Any:
    if cell == "":
        return None
    if kind == "bool":
        low = cell.lower()
        if low not in ("true", "false"):
            raise ValueError(cell)
        return low == "true"
    if kind == "int":
        try:
            return int(cell)
        except ValueError:
            f = float(cell)
            if not f.is_integer():
                raise
            return int(f)
    if kind == "float":
        return float(cell)
    return cell


def _write_parquet(
    csv_path: Path, out_path: Path, runs: list[dict[str, Any]], grid_values: dict[str, list[Any]]
) -> Path:
    """results.csv typed into ``out_path`` (atomically), rows in grid order."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    with open(csv_path, newline="") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        body = [r for r in reader if len(r) == len(header)]
    order = {r["run_id"]: i for i, r in enumerate(runs)}
    body.sort(key=lambda r: order.get(r[0], len(order)))  # stable: stray rows keep csv order
    types = {"string": pa.string(), "bool": pa.bool_(), "int": pa.int64(), "float": pa.float64()}
    arrays = []
    for j, col in enumerate(header):
        cells = [r[j] for r in body]
        kind = _column_kind(col, grid_values)
        fallback = {"int": ["int", "float", "string"], "float": ["float", "string"]}
        for k in fallback.get(kind, [kind, "string"]):
            try:
                vals = [_parse(c, k) for c in cells]
            except ValueError:
                continue
            arrays.append(pa.array(vals, type=types[k]))
            break
    table = pa.Table.from_arrays(arrays, names=header)
    return atomic_write(out_path, lambda p: pq.write_table(table, str(p)))


def run_sweep(
    grid_path: str | Path,
    out_dir: str | Path,
    *,
    workers: int = 2,
    scheduler: str | None = None,
    progress: bool = True,
    connect_timeout_s: float = CONNECT_TIMEOUT_S,
) -> dict[str, Any]:
    """Run (or resume) a sweep. Returns counts and the results paths.

    Args:
        grid_path: the grid file (see the module docstring).
        out_dir: where ``results.csv`` (the resumable log) and ``results.parquet`` go.
        workers: processes of the local cluster (ignored with ``scheduler``).
        scheduler: address of an existing Dask scheduler, e.g. ``tcp://10.0.0.5:8786``.
        progress: show a progress bar.
        connect_timeout_s: how long connecting to ``scheduler`` may take.

    Raises:
        ConfigError: a bad grid, ``--workers``, ``--scheduler`` (malformed, or unreachable
            within ``connect_timeout_s``) or an ``--out`` holding another grid's results.
    """
    from dask.distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise ConfigError("--workers", workers, "must be an integer >= 1")
    if (
        isinstance(connect_timeout_s, bool)
        or not isinstance(connect_timeout_s, (int, float))
        or not math.isfinite(connect_timeout_s)
        or connect_timeout_s <= 0
    ):
        raise ConfigError("connect_timeout_s", connect_timeout_s, "must be a number > 0")
    if scheduler is not None:
        scheduler = _check_address(scheduler)
    grid = load_grid(grid_path)
    runs = expand_grid(grid)
    in_keys = list(dict.fromkeys(k for r in runs for k in r["overrides"]))
    columns = ["run_id", "task", "case", *in_keys, *OUTPUT_COLUMNS, *PROVENANCE_COLUMNS]
    out = Path(out_dir)
    if out.exists() and not out.is_dir():
        raise ConfigError("--out", str(out_dir), "is not a directory")
    path = out / "results.csv"
    done = _read_done(path, columns)
    todo = [r for r in runs if r["run_id"] not in done]
    computed = errors = 0
    client = cluster = None
    parquet = out / "results.parquet"
    try:
        if todo:  # connect before anything is written: a bad cluster leaves no files
            if scheduler:
                client = _connect(scheduler, connect_timeout_s)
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
        out.mkdir(parents=True, exist_ok=True)
        if todo and parquet.exists():  # it stands for a finished sweep: gone until this one is
            parquet.unlink()
        new_file = not path.exists() or path.stat().st_size == 0  # (no header yet)
        with open(path, "a", newline="") as fh:
            w = csv.DictWriter(fh, fieldnames=columns, extrasaction="ignore")
            if new_file:
                w.writeheader()
                fh.flush()
                os.fsync(fh.fileno())
            if client is not None:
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
                        from .provenance import provenance

                        # this process's provenance: the worker's is lost with it
                        res = {
                            **provenance(),
                            "status": "error",
                            "error": f"{type(exc).__name__}: {exc}",
                        }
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
        if client is not None:
            client.close()
        if cluster is not None:
            cluster.close()
    grid_values: dict[str, list[Any]] = {}
    for r in runs:
        for k, v in r["overrides"].items():
            grid_values.setdefault(k, []).append(v)
    _write_parquet(path, parquet, runs, grid_values)
    return {
        "total": len(runs),
        "done_before": len(done),
        "computed": computed,
        "errors": errors,
        "results": str(path),
        "parquet": str(parquet),
    }
