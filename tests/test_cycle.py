"""The minimum slip-free cycle (`antislip.cycle`): one meaning, checked against brute force."""

import math

import pytest

from antislip import InfeasibleGait, load_config, plan
from antislip.cycle import min_slip_free_cycle
from antislip.limits import gait_limits
from antislip.planner import _plan


def _feasible(cfg, n: int, swing: str) -> bool:
    """Brute force: plan at n samples of single support; slip-free or not."""
    r = cfg.gait.double_support_ratio
    c = cfg.with_overrides({"gait.swing_x": swing, "gait.cycle": n * cfg.planner.dt / (1 - r)})
    try:
        p = _plan(c)
    except InfeasibleGait as exc:
        assert exc.limit.startswith("yaw friction"), exc
        return False
    return swing == "friction" or p.summary["mz_ratio_max"] <= 1.0


@pytest.mark.parametrize(
    "overrides, swing",
    [
        ({}, "friction"),
        ({"robot.mass.shank_foot": 20.0, "robot.mass.trunk": 20.0}, "friction"),
        ({"gait.zmp_compensation": False, "gait.step_width": 0.3}, "friction"),
        ({}, "quartic"),  # 86 samples above the bound: the grow-and-bisect part
        ({"planner.model": "multibody"}, "friction"),  # 23 samples above the bound
    ],
    ids=["default", "heavy-leg", "uncompensated-wide", "quartic", "multibody"],
)
def test_min_cycle_is_the_first_feasible_cycle_of_a_brute_force_scan(overrides, swing):
    cfg = load_config(overrides={"gait.steps": 2, **overrides})
    found = min_slip_free_cycle(cfg, swing_x=swing)
    n0 = math.ceil(gait_limits(cfg).t_swing_bound_s / cfg.planner.dt - 1e-9)
    n = found.n_single_support
    assert _feasible(cfg, n, swing)
    # every cycle from 3 samples below the closed-form bound up to the found one is infeasible
    assert not any(_feasible(cfg, k, swing) for k in range(n0 - 3, n))
    # and the next two are feasible (the monotonicity the bisection relies on, locally)
    assert _feasible(cfg, n + 1, swing) and _feasible(cfg, n + 2, swing)
    assert found.cycle_s == pytest.approx(n * cfg.planner.dt / (1 - cfg.gait.double_support_ratio))
    assert found.bound_s <= found.cycle_s + 1e-12
    assert found.plan.summary["cycle_s"] == pytest.approx(found.cycle_s)


def test_gait_cycle_min_is_the_friction_minimum_for_both_swings():
    """`min` resolves to the friction swing's minimum; the quartic swing is planned at that same
    cycle (so the cases compare at one speed), and the search is recorded in the summary."""
    cfg = load_config(overrides={"gait.steps": 2})
    found = min_slip_free_cycle(cfg, swing_x="friction")
    for case in (1, 3):
        s = plan(cfg, case=case).summary
        assert s["cycle_s"] == pytest.approx(found.cycle_s)
        assert s["cycle_search"]["cycle_s"] == pytest.approx(found.cycle_s)
        assert s["cycle_search"]["plans_tried"] >= 1
    r = cfg.gait.double_support_ratio
    shorter = cfg.with_overrides({"gait.cycle": found.cycle_s - cfg.planner.dt / (1 - r)})
    with pytest.raises(InfeasibleGait):
        plan(shorter, case=1)


def test_a_numeric_cycle_is_planned_as_given_never_searched():
    cfg = load_config(overrides={"gait.steps": 2, "gait.cycle": 0.7})
    s = plan(cfg, case=1).summary
    assert s["cycle_s"] == pytest.approx(0.7) and s["cycle_search"] is None


def test_limits_report_the_same_minimum_as_gait_cycle_min(capsys):
    import json

    from antislip.cli import main

    assert main(["limits", "--json", "--set", "gait.steps=2"]) == 0
    d = json.loads(capsys.readouterr().out)
    cfg = load_config(overrides={"gait.steps": 2})
    assert d["step_cycle_min_s"] == pytest.approx(plan(cfg, case=1).summary["cycle_s"])
    assert d["step_cycle_bound_s"] <= d["step_cycle_min_s"]


def test_an_uncurable_limit_is_raised_not_searched_past():
    """A joint range that binds at every cycle is raised at once, naming the joint."""
    cfg = load_config(
        overrides={"gait.steps": 2, "robot.actuators.position_limit_rad.knee": [0.0, 0.2]}
    )
    with pytest.raises(InfeasibleGait, match="knee"):
        min_slip_free_cycle(cfg)
