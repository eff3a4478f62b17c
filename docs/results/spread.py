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
from dataclasses import dataclass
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


def romeo_short(k: int) -> dict[str, Any]:
    """Romeo, 2 strides at a 1 s cycle, multibody plan, stabilized (``sim_romeo_short``)."""
    from antislip import load_config

    over = {"gait.steps": 2, "gait.cycle": 1.0, "planner.model": "multibody", **_offset(k)}
    return _walk_fields(_sim_metrics(load_config(EXAMPLES / "romeo.yaml", over)))


def coupled_20(k: int) -> dict[str, Any]:
    """Case 1 at its minimum cycle, 20 strides, stabilized, by each friction model
    (``friction_model/metrics_*_20.json``)."""
    from antislip import load_config

    out: dict[str, Any] = {}
    for fm in ("moment_only", "limit_surface"):
        over = {"gait.steps": 20, "planner.friction_model": fm, **_offset(k)}
        m = _sim_metrics(load_config(overrides=over))
        out[f"{fm}_total_foot_yaw_slip_deg"] = m["total_foot_yaw_slip_deg"]
    return out


def fastest_default(k: int) -> dict[str, Any]:
    """The optimiser on the Table 1 robot (``fastest_lumped_three_mass``)."""
    from antislip import load_config
    from antislip.fastest import fastest_gait

    return {"speed_kmh": fastest_gait(load_config(overrides=_offset(k))).speed_kmh}


def strategies_fastest_both(k: int) -> dict[str, Any]:
    """The optimiser with the waist, both yaw strategies (``strategies/fastest_both``)."""
    from antislip import load_config
    from antislip.fastest import fastest_gait

    over = {"robot.waist_yaw": True, "planner.yaw_strategy": "both", **_offset(k)}
    return {"speed_kmh": fastest_gait(load_config(overrides=over)).speed_kmh}


def _json(rel: str) -> Any:
    return json.loads((RESULTS / rel).read_text())


def _case_row(rel: str, case: int, control: str = "stabilized") -> dict[str, Any]:
    return next(r for r in _json(rel)["cases"] if r["case"] == case and r["control"] == control)


def _fault_row(fault: str, control: str = "stabilized") -> dict[str, Any]:
    rows = _json("faults/faults.json")["faults"]
    return next(r for r in rows if r["fault"] == fault and r["control"] == control)


def _friction_model(field: str) -> float:
    fm = field.removesuffix("_total_foot_yaw_slip_deg")
    return _json(f"friction_model/metrics_{fm}_20.json")["total_foot_yaw_slip_deg"]


@dataclass(frozen=True)
class Claim:
    """A chaotic stored number: where its spread goes, how to recompute it at offset k, and
    where the stored result holds it (``stored(field)``)."""

    file: str
    run: Callable[[int], dict[str, Any]]
    stored: Callable[[str], Any]


CLAIMS: dict[str, Claim] = {
    "fastest_romeo": Claim(
        "fastest_romeo/spread.json",
        fastest_robot("romeo"),
        lambda f: _json("fastest_romeo/fastest.json")[f],
    ),
    "fastest_g1": Claim(
        "fastest_g1/spread.json", fastest_robot("g1"), lambda f: _json("fastest_g1/fastest.json")[f]
    ),
    "sim_romeo_slow": Claim(
        "sim_romeo_slow/spread.json", romeo_slow, lambda f: _json("sim_romeo_slow/metrics.json")[f]
    ),
    "cases_romeo_case1": Claim(
        "cases_romeo/spread_case1.json",
        romeo_case1,
        lambda f: _case_row("cases_romeo/cases.json", 1)[f],
    ),
    "faults_none_50": Claim("faults/spread.json", default_50, lambda f: _fault_row("nominal")[f]),
    "sim_romeo_short": Claim(
        "sim_romeo_short/spread.json",
        romeo_short,
        lambda f: _json("sim_romeo_short/metrics.json")[f],
    ),
    "friction_model_20": Claim("friction_model/spread_20.json", coupled_20, _friction_model),
    "fastest_lumped_three_mass": Claim(
        "fastest_lumped_three_mass/spread.json",
        fastest_default,
        lambda f: _json("fastest_lumped_three_mass/fastest.json")[f],
    ),
    "strategies_fastest_both": Claim(
        "strategies/fastest_both/spread.json",
        strategies_fastest_both,
        lambda f: _json("strategies/fastest_both/fastest.json")[f],
    ),
}


def _job(job: tuple[str, int]) -> tuple[str, int, dict[str, Any]]:
    name, k = job
    return name, k, CLAIMS[name].run(k)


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
    runs: dict[str, dict[str, Any]] = {}  # env -> {"provenance", "values": claim -> fields}
    for f in files:
        r = json.loads(f.read_text())
        env = runs.setdefault(r["env"], {"provenance": r["provenance"], "values": {}})
        env["values"].update(r["values"])
    for name, fields in runs["lock"]["values"].items():
        claim = CLAIMS[name]
        rel = claim.file
        doc: dict[str, Any] = {
            "claim": name,
            "what": " ".join((claim.run.__doc__ or rel).split()),
            "perturbation": f"planner.pelvis_offset_m = k * {STEP_M:g} m, k = {list(KS)}",
            "rule": f"tolerance = {FACTOR:g} x the largest deviation from the stored value "
            "(the lock's k = 0) over every k and environment",
            "command": "python docs/results/spread.py (its docstring)",
            "environments": {e: r["provenance"] for e, r in runs.items()},
            "fields": {},
        }
        for field, vals in fields.items():
            ref = vals[0]
            if claim.stored(field) != ref:  # the lock's k = 0 reruns the stored result
                raise SystemExit(
                    f"{name}.{field}: {ref!r} at k = 0, {claim.stored(field)!r} "
                    "stored: rerun reproduce.sh in the lock's environment first"
                )
            per_env = {e: r["values"][name][field] for e, r in runs.items() if name in r["values"]}
            dev = max(_deviation(v, ref) for v in per_env.values())
            entry: dict[str, Any] = {"stored": ref, "values": per_env}
            if isinstance(ref, bool):
                entry["always"] = dev == 0.0
            else:
                entry.update(max_deviation=dev, tolerance=FACTOR * dev)
            doc["fields"][field] = entry
        path = RESULTS / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(json.dumps(doc, indent=1) + "\n")
        print(f"wrote {path.relative_to(ROOT)} (environments: {', '.join(per_env)})")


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
