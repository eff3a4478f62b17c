"""The spread of the stored numbers that come from a chaotic simulation or a local optimiser.

A walk in MuJoCo is chaotic at the level of its last digits: a change of rounding, from a new
numpy, MuJoCo or Python, or from a shift of the plan far below its accuracy, moves a slip in
degrees or the stride at which a robot falls. The fastest-gait optimiser (COBYQA, a local
method) turns a rounding difference into a different local optimum in the fourth digit. Such a
number is pinned within the spread that the same computation shows under a perturbation that
should not matter: here the plan's pelvis shifted by k nm in x (``planner.pelvis_offset_m =
k·1e-9``, k = 0…5), in each environment the suite passes in (the lock, and the newest versions
that ``pyproject.toml``'s ranges allow). The tolerance is 3× the largest deviation from the
stored value (the lock's k = 0), over both environments, and it is stored beside the result,
in ``spread.json``, where the tests read it (``tests/spread.py``).

Usage, from the repository root:

    python docs/results/spread.py measure --env lock --out /tmp/spread-lock.json [CLAIM ...]
    .venv-newest/bin/python docs/results/spread.py measure --env newest \\
        --out /tmp/spread-newest.json [CLAIM ...]
    python docs/results/spread.py store /tmp/spread-lock.json /tmp/spread-newest.json

``measure`` runs each claim at k = 0…5 (two worker processes) and writes the values;
``store`` writes ``docs/results/<claim's folder>/spread.json``. Rerun both after
``docs/results/reproduce.sh`` whenever the lock or a default changes.
"""

from __future__ import annotations

import argparse
import json
import sys
import warnings
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[2]
RESULTS = ROOT / "docs" / "results"
EXAMPLES = ROOT / "examples"
KS = (0, 1, 2, 3, 4, 5)
STEP_M = 1e-9
FACTOR = 3.0


def _offset(k: int) -> dict[str, Any]:
    return {"planner.pelvis_offset_m": k * STEP_M}


def _sim_metrics(cfg: Any, case: int = 1, control: str = "stabilized") -> dict[str, Any]:
    from antislip import plan, simulate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(plan(cfg, case=case), control=control).metrics


def _walk_fields(m: dict[str, Any]) -> dict[str, Any]:
    return {
        "total_foot_yaw_slip_deg": m["total_foot_yaw_slip_deg"],
        "max_abs_yaw_deg": m["max_abs_yaw_deg"],
        "strides_completed": m["strides_completed"],
        "fell": bool(m["fell"]),
    }


def fastest_robot(name: str) -> Callable[[int], dict[str, Any]]:
    """The optimiser on ``examples/<name>.yaml`` (``fastest_<name>/fastest.json``)."""

    def run(k: int) -> dict[str, Any]:
        from antislip import load_config
        from antislip.fastest import fastest_gait

        f = fastest_gait(load_config(EXAMPLES / f"{name}.yaml", _offset(k)))
        return {"speed_kmh": f.speed_kmh}

    return run


def romeo_slow(k: int) -> dict[str, Any]:
    """Romeo, 10 strides at a 1 s cycle, multibody plan, stabilized (``sim_romeo_slow``)."""
    from antislip import load_config

    over = {"gait.steps": 10, "gait.cycle": 1.0, "planner.model": "multibody", **_offset(k)}
    return _walk_fields(_sim_metrics(load_config(EXAMPLES / "romeo.yaml", over)))


def romeo_case1(k: int) -> dict[str, Any]:
    """Romeo's Case 1, 2 strides, 1 s cycle, 0.1 m steps, stabilized (``cases_romeo``)."""
    from antislip import load_config

    over = {"gait.steps": 2, "gait.cycle": 1.0, "gait.step_length": 0.1, **_offset(k)}
    return _walk_fields(_sim_metrics(load_config(EXAMPLES / "romeo.yaml", over)))


def default_50(k: int) -> dict[str, Any]:
    """The default Case 1 walk, 50 strides, stabilized (``faults``, the fault "none")."""
    from antislip import load_config

    return _walk_fields(_sim_metrics(load_config(overrides={"gait.steps": 50, **_offset(k)})))


#: claim -> (folder under docs/results, the computation at offset k)
CLAIMS: dict[str, tuple[str, Callable[[int], dict[str, Any]]]] = {
    "fastest_romeo": ("fastest_romeo", fastest_robot("romeo")),
    "fastest_g1": ("fastest_g1", fastest_robot("g1")),
    "sim_romeo_slow": ("sim_romeo_slow", romeo_slow),
    "cases_romeo_case1": ("cases_romeo", romeo_case1),
    "faults_none_50": ("faults", default_50),
}


def _job(job: tuple[str, int]) -> tuple[str, int, dict[str, Any]]:
    name, k = job
    return name, k, CLAIMS[name][1](k)


def measure(names: list[str], env: str, out: Path, workers: int) -> None:
    from antislip.provenance import provenance

    jobs = [(n, k) for n in names for k in KS]
    values: dict[str, dict[str, list]] = {n: {} for n in names}
    with ProcessPoolExecutor(max_workers=workers) as ex:
        for name, k, fields in ex.map(_job, jobs):
            for field, v in fields.items():
                values[name].setdefault(field, [None] * len(KS))[KS.index(k)] = v
            print(f"{env} {name} k={k}: {fields}", flush=True)
    prov = provenance()
    prov.pop("git_commit", None)
    out.write_text(json.dumps({"env": env, "provenance": prov, "values": values}, indent=1))


def _deviation(values: list, ref: Any) -> float:
    if isinstance(ref, bool):
        return float(any(v != ref for v in values))
    return max(abs(v - ref) for v in values)


def store(files: list[Path]) -> None:
    runs = [json.loads(f.read_text()) for f in files]
    lock = next(r for r in runs if r["env"] == "lock")
    for name, fields in lock["values"].items():
        folder = CLAIMS[name][0]
        doc: dict[str, Any] = {
            "claim": name,
            "what": CLAIMS[name][1].__doc__ or folder,
            "perturbation": f"planner.pelvis_offset_m = k * {STEP_M:g} m, k = {list(KS)}",
            "rule": f"tolerance = {FACTOR:g} x the largest deviation from the stored value "
            "(the lock's k = 0) over every k and environment",
            "environments": {r["env"]: r["provenance"] for r in runs},
            "fields": {},
        }
        for field, vals in fields.items():
            ref = vals[0]
            per_env = {r["env"]: r["values"][name][field] for r in runs if name in r["values"]}
            dev = max(_deviation(v, ref) for v in per_env.values())
            entry: dict[str, Any] = {"stored": ref, "values": per_env}
            if not isinstance(ref, bool):
                entry.update(max_deviation=dev, tolerance=FACTOR * dev)
            else:
                entry["always"] = dev == 0.0
            doc["fields"][field] = entry
        path = RESULTS / folder / "spread.json"
        if folder == "cases_romeo":
            path = RESULTS / folder / "spread_case1.json"
        path.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {path.relative_to(ROOT)}")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    sub = ap.add_subparsers(dest="cmd", required=True)
    m = sub.add_parser("measure")
    m.add_argument("claims", nargs="*", help="of: " + ", ".join(CLAIMS) + " (default: all)")
    m.add_argument("--env", required=True, choices=("lock", "newest"))
    m.add_argument("--out", required=True, type=Path)
    m.add_argument("--workers", type=int, default=2)
    s = sub.add_parser("store")
    s.add_argument("files", nargs="+", type=Path)
    args = ap.parse_args(argv)
    if args.cmd == "measure":
        unknown = sorted(set(args.claims) - set(CLAIMS))
        if unknown:
            ap.error(f"unknown claim {unknown[0]!r} (known: {', '.join(CLAIMS)})")
        measure(args.claims or list(CLAIMS), args.env, args.out, args.workers)
    else:
        store(args.files)
    return 0


if __name__ == "__main__":
    sys.exit(main())
