"""Fastest slip-free gait: a real optimiser over step length, cycle, double support, height."""

import numpy as np
import pytest

from antislip import load_config, plan
from antislip.fastest import fastest_gait, gait_constraints, min_cycle


def test_min_cycle_is_the_shortest_feasible():
    cfg = load_config(overrides={"gait.steps": 2})
    cycle, p = min_cycle(cfg)
    assert p.summary["mz_ratio_max"] <= 1.0
    assert cycle == pytest.approx(p.limits.step_cycle_bound_s, abs=0.003)
    q_cycle, q = min_cycle(cfg.with_overrides({"gait.swing_x": "quartic"}))
    assert q.summary["mz_ratio_max"] <= 1.0
    # one sample shorter breaks the yaw limit
    r = cfg.gait.double_support_ratio
    shorter = plan(
        cfg.with_overrides({"gait.swing_x": "quartic", "gait.cycle": q_cycle - 0.001 / (1 - r)})
    )
    assert shorter.summary["mz_ratio_max"] > 1.0
    # the quartic baseline needs ~sqrt(6/4) longer swings (NOTES.md)
    assert q_cycle / cycle == pytest.approx(np.sqrt(1.5), rel=0.06)


def test_constraint_slacks_of_the_default_plan():
    c = gait_constraints(plan(load_config(overrides={"gait.steps": 2}), case=1))
    assert set(c) == {"zmp_margin", "translational_friction", "knee_margin", "joint_velocity"}
    assert all(v > 0 for v in c.values())


@pytest.fixture(scope="module")
def fastest():
    cfg = load_config(overrides={"gait.steps": 2, "fastest.max_evaluations": 25})
    return fastest_gait(cfg)


def test_fastest_beats_the_paper_gait_and_respects_every_constraint(fastest):
    assert fastest.speed_kmh > 3.0
    assert all(v >= -1e-9 for v in fastest.constraints.values())
    assert fastest.active  # names what binds
    p = plan(fastest.config)
    assert p.summary["mz_ratio_max"] <= 1.0
    assert p.summary["speed_kmh"] == pytest.approx(fastest.speed_kmh, rel=1e-6)


def test_fastest_yaml_is_a_loadable_config(fastest, tmp_path):
    path = fastest.write_yaml(tmp_path / "fastest.yaml")
    cfg = load_config(path)
    assert cfg.gait.cycle == pytest.approx(fastest.cycle)
    assert cfg.gait.step_length == pytest.approx(fastest.step_length)
