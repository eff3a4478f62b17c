"""The README's headline simulation results, pinned to the numbers the README states.

Each test names the README passage it pins. Where the README gives a measured value (e.g.
"0.010° of total foot slip"), the bound is twice that value, so that a rerun on another
machine or MuJoCo build passes, but a change of the result the README reports fails; no bound
is looser than the README's own headline (the issue's targets, such as ≤ 0.2° of slip, are
pinned elsewhere).

Already pinned elsewhere, not repeated here:

- ``tests/test_stabilizer.py::test_fifty_strides_at_the_landing_cycle_without_slip`` and the
  fault tests beside it: the 50-stride walk against the README's numbers (by the same rule as
  here) and each fault alone (the whole fault study, 12 walks, run once for all of them);
- ``tests/test_stabilizer.py::test_the_papers_effect_on_the_robustness_grid``: the grid's
  counts (Case 3 > Case 1 in 9 of 9 settings, and so on);
- ``tests/test_fastest.py``: the optimiser on a small budget (2 strides, 25 evaluations):
  constraints met, yaw friction binding, a loadable ``fastest.yaml``; not the README's speeds;
- ``tests/test_multibody.py``: the distributed robot's multibody plan (ZMP and yaw moment
  corrected, the paper's cycle infeasible); not its walk.

Every test here is ``slow``: each simulates whole walks. The fastest-gait rows of the multibody
model would rerun an optimiser of 1 to 3 minutes each (every evaluation a multibody search for
the slip-free minimum cycle), so those rows rerun the optimiser's own evaluation at the stored
optimum (the slip-free minimum cycle at its step length, double support and step height, and the
constraints there); the three-mass row reruns the optimiser whole (about 5 s). Add a row to
``FULL_OPTIMISER`` to rerun it whole. All runs the selected tests need are submitted at once to
two worker processes, longest first, so the file takes about as long as its longest run; a
test's own duration is the time it waited for its runs.
"""

from __future__ import annotations

import json
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

import pytest
from conftest import spread_pin

import antislip

RESULTS = Path(__file__).parents[1] / "docs" / "results"
WORKERS = 2

pytestmark = pytest.mark.slow


# ----------------------------------------------------------------- worker jobs (module level)
def _walk(job: tuple[dict[str, Any], int, str]) -> dict[str, Any]:
    """(overrides, case, loop) -> the plan's summary and the simulation's metrics."""
    overrides, case, loop = job
    p = antislip.plan(antislip.load_config(overrides=overrides), case=case)
    m = antislip.simulate(p, control=loop).metrics
    return {"summary": p.summary, "metrics": m}


def _fastest(overrides: dict[str, Any]) -> dict[str, Any]:
    """The optimiser on the default config (+ overrides), then its gait simulated, stabilized."""
    from antislip.fastest import fastest_gait

    f = fastest_gait(antislip.load_config(overrides=overrides))
    p = antislip.plan(f.config, case=1)
    return {
        "speed_kmh": f.speed_kmh,
        "cycle": f.cycle,
        "binds": f.active[0].startswith("yaw friction"),
        "constraints": f.constraints,
        "plan_speed_kmh": p.summary["speed_kmh"],
        "plan_mz_ratio_max": p.summary["mz_ratio_max"],
        "metrics": antislip.simulate(p, control="stabilized").metrics,
    }


def _fastest_at_stored(job: tuple[str, dict[str, Any]]) -> dict[str, Any]:
    """The optimiser's evaluation at the stored optimum of ``fastest_<name>/fastest.json``
    (:func:`antislip.fastest.fastest_gait`'s ``evaluate``: the slip-free minimum cycle at the
    stored step length, double support and step height, and the constraints on its plan), then
    that gait simulated, stabilized."""
    from antislip.fastest import gait_constraints, min_cycle

    name, overrides = job
    stored = json.loads((RESULTS / f"fastest_{name}" / "fastest.json").read_text())
    cfg = antislip.load_config(
        overrides={
            **overrides,
            "gait.step_length": stored["step_length"],
            "gait.double_support_ratio": stored["double_support_ratio"],
            "gait.step_height": stored["step_height"],
            "gait.cycle": 0.6,  # replaced by the search, as in fastest_gait
        }
    )
    cycle, _ = min_cycle(cfg)
    p = antislip.plan(cfg.with_overrides({"gait.cycle": cycle}), case=1)
    return {
        "speed_kmh": stored["step_length"] / cycle * 3.6,
        "cycle": cycle,
        # the stored optimum has no cycle stretch when its cycle is the slip-free minimum
        "binds": cycle == pytest.approx(stored["cycle"], abs=1e-9),
        "constraints": gait_constraints(p),
        "plan_speed_kmh": p.summary["speed_kmh"],
        "plan_mz_ratio_max": p.summary["mz_ratio_max"],
        "metrics": antislip.simulate(p, control="stabilized").metrics,
    }


# ----------------------------------------------------------------- the README's numbers
#: README, "Fastest slip-free gait": speed (km/h, as printed) and total slip of the
#: stabilized 6-stride walk (°), per row; docs/results/fastest_<name>/ holds the full result.
#: The rows whose optimiser this file reruns whole (see the module docstring).
FULL_OPTIMISER = {"lumped_three_mass"}
FASTEST_ROWS = {
    "lumped_three_mass": ({}, 3.33, 0.102),
    "lumped_multibody": ({"planner.model": "multibody"}, 3.10, 0.016),
    "distributed_multibody": (
        {"planner.model": "multibody", "robot.mass_distribution": "distributed"},
        2.48,
        0.031,
    ),
}

#: README, "Whole-body-accurate planning": the distributed robot's multibody minimum cycle
#: (0.699 s) and "Planned with the multibody model, the same robot walks Cases 1 and 3 with
#: 0.02° of slip"; planned with the three-mass model, Case 1 falls (FELL in both loops).
README_DISTRIBUTED_MB_CYCLE_S = 0.699
README_DISTRIBUTED_MB_SLIP_DEG = 0.02
DISTRIBUTED = {"robot.mass_distribution": "distributed", "gait.cycle": "min"}

# ----------------------------------------------------------------- the runs, by test
#: test name -> {run key: (function, argument)}; listed longest first within the pool's queue
JOBS: dict[str, dict[str, tuple]] = {
    "test_fastest_gait_row_is_reproduced_and_walks_without_slip": {
        f"fastest {name}": (
            (_fastest, FASTEST_ROWS[name][0])
            if name in FULL_OPTIMISER
            else (_fastest_at_stored, (name, FASTEST_ROWS[name][0]))
        )
        for name in ("distributed_multibody", "lumped_multibody", "lumped_three_mass")
    },
    "test_four_cases_stabilized_order_as_in_the_readme": {
        f"case {c}": (_walk, ({}, c, "stabilized")) for c in (1, 2, 3, 4)
    },
    "test_distributed_robot_walks_when_planned_with_the_multibody_model": {
        "distributed multibody": (
            _walk,
            ({**DISTRIBUTED, "planner.model": "multibody"}, 1, "stabilized"),
        ),
        "distributed three-mass": (
            _walk,
            ({**DISTRIBUTED, "planner.model": "three_mass"}, 1, "stabilized"),
        ),
    },
}
JOBS["test_uncompensated_cases_rock_on_the_sole_edge"] = JOBS[
    "test_four_cases_stabilized_order_as_in_the_readme"
]


@pytest.fixture(scope="module")
def runs(request):
    """Futures of every run the selected tests of this module need, all submitted at once."""
    wanted = {
        getattr(item, "originalname", item.name)
        for item in request.session.items
        if getattr(item, "module", None) is request.module
    }
    todo: dict[str, tuple] = {}
    for test, jobs in JOBS.items():
        if test in wanted:
            todo.update(jobs)
    with ProcessPoolExecutor(max_workers=WORKERS) as ex:
        yield {key: ex.submit(fn, arg) for key, (fn, arg) in todo.items()}


def _walked_every_stride(m: dict[str, Any]) -> bool:
    return bool(m["completed"]) and m["strides_completed"] == m["strides_planned"]


# ----------------------------------------------------------------- (b) the four cases' order
def _four_cases(runs) -> dict[int, dict[str, Any]]:
    return {c: runs[f"case {c}"].result()["metrics"] for c in (1, 2, 3, 4)}


def test_four_cases_stabilized_order_as_in_the_readme(runs):
    """README, "Results: the paper's four cases" (6 strides, default 0.567 s, stabilized):
    every case walks all six strides; by total foot slip Case 1 (0.004°) < Case 3 (0.059°) <
    Case 4 (2.713°) < Case 2 (4.140°), so Case 1 slips least and both compensated cases slip
    less than both uncompensated ones; by max |yaw| the paper's order 1 < 3 < 2 < 4 (0.01°,
    0.06°, 2.60°, 3.80°)."""
    m = _four_cases(runs)
    for c in (1, 2, 3, 4):
        assert _walked_every_stride(m[c]), (c, m[c]["strides_completed"], m[c].get("fell"))
    slip = {c: m[c]["total_foot_yaw_slip_deg"] for c in m}
    yaw = {c: m[c]["max_abs_yaw_deg"] for c in m}
    assert sorted(slip, key=slip.get) == [1, 3, 4, 2], slip
    assert sorted(yaw, key=yaw.get) == [1, 3, 2, 4], yaw
    assert max(slip[1], slip[3]) < min(slip[2], slip[4])


def test_uncompensated_cases_rock_on_the_sole_edge(runs):
    """README: the uncompensated cases (2, 4) "rock onto the sole's edge (CoP margin < 1 mm)";
    the compensated ones keep the CoP well inside (56.1 and 56.7 mm in the table)."""
    margin = {c: m["min_cop_edge_margin_m"] for c, m in _four_cases(runs).items()}
    assert margin[2] < 1e-3 and margin[4] < 1e-3, margin
    assert margin[1] > 0.05 and margin[3] > 0.05, margin


# ----------------------------------------------------------------- (c) the fastest gaits
@pytest.mark.parametrize("name", list(FASTEST_ROWS))
def test_fastest_gait_row_is_reproduced_and_walks_without_slip(runs, name):
    """The optimiser finds the README's speed again (within its measured spread of the stored
    ``fastest.json``, ``spread.json`` beside it, and to the README's two decimals; for the rows
    not in ``FULL_OPTIMISER`` its evaluation at the stored optimum gives that speed), yaw
    friction binds (the cycle is
    the slip-free minimum, the plan's |M_z| ≤ T_fcri), every constraint holds, and the gait
    walks all six strides stabilized with at most twice the README's total slip ("All walk
    every stride in both loops")."""
    _, readme_kmh, readme_slip = FASTEST_ROWS[name]
    stored = json.loads((RESULTS / f"fastest_{name}" / "fastest.json").read_text())
    r = runs[f"fastest {name}"].result()
    if name in FULL_OPTIMISER:  # a local optimiser: within its measured spread
        kmh, tol = spread_pin(f"fastest_{name}", "speed_kmh")
        assert kmh == stored["speed_kmh"] and abs(r["speed_kmh"] - kmh) <= tol, (r, kmh, tol)
    else:  # the optimiser's own evaluation at the stored optimum, rerun
        assert r["speed_kmh"] == pytest.approx(stored["speed_kmh"], rel=1e-9)
    assert r["speed_kmh"] == pytest.approx(readme_kmh, abs=0.005)
    assert r["plan_speed_kmh"] == pytest.approx(r["speed_kmh"], rel=1e-6)
    assert r["binds"] and r["plan_mz_ratio_max"] <= 1.0, (r["cycle"], r["plan_mz_ratio_max"])
    assert all(v >= -1e-9 for v in r["constraints"].values()), r["constraints"]
    m = r["metrics"]
    assert _walked_every_stride(m), (name, m["strides_completed"], m.get("fell"))
    assert m["total_foot_yaw_slip_deg"] <= 2 * readme_slip, (name, m["total_foot_yaw_slip_deg"])


# ----------------------------------------------------------------- (d) the distributed robot
def test_distributed_robot_walks_when_planned_with_the_multibody_model(runs):
    """Case 1, stabilized, 6 strides at ``gait.cycle=min``: with ``planner.model=multibody``
    the cycle is the README's 0.699 s and the walk completes every stride with total foot
    slip ≤ 0.04° (twice the README's 0.02°); with the three-mass model the same robot falls."""
    mb = runs["distributed multibody"].result()
    tm = runs["distributed three-mass"].result()["metrics"]
    assert mb["summary"]["cycle_s"] == pytest.approx(README_DISTRIBUTED_MB_CYCLE_S, abs=5e-4)
    m = mb["metrics"]
    assert _walked_every_stride(m), (m["strides_completed"], m.get("fell"))
    slip = m["total_foot_yaw_slip_deg"]
    assert slip <= 2 * README_DISTRIBUTED_MB_SLIP_DEG, slip
    assert not tm["completed"] and tm["fell"], tm
