"""Whole-body model in the planner (issue: multibody ZMP and yaw-moment correction)."""

import numpy as np
import pytest

from antislip import load_config, plan
from antislip.kinematics import rot_x, rot_z
from antislip.multibody import _angular_velocity, robot_links, whole_body
from antislip.three_mass import zmp_of_point_masses

FRICTION_TOL = 1e-9  # N*m


def test_links_carry_table_1_masses():
    for dist in ("lumped", "distributed"):
        links = robot_links(load_config(overrides={"robot.mass_distribution": dist}))
        assert sum(lk.mass for lk in links.values()) == pytest.approx(70.0)


def test_angular_velocity_of_a_known_rotation():
    dt = 1e-3
    t = np.arange(200) * dt
    R = rot_z(0.7 * t) @ rot_x(0.2)
    w = _angular_velocity(R, dt)
    np.testing.assert_allclose(w[1:-1], np.tile([0, 0, 0.7], (198, 1)), atol=1e-6)


def test_point_mass_robot_reduces_to_the_three_mass_model():
    """With the thigh mass at the hip joint, the shank + foot mass at the ankle and negligible
    inertias, the whole-body ZMP is the three-mass ZMP (up to how accelerations are sampled)."""
    cfg = load_config(
        overrides={
            "gait.steps": 2,
            "robot.segments.thigh_com_fraction": 0.0,
            "robot.segments.shank_com_fraction": 1.0,
            "robot.segments.foot_com": [0.0, 0.0, 0.0],
            "robot.segments.thigh_inertia": [1e-9, 1e-9, 1e-9],
            "robot.segments.shank_inertia": [1e-9, 1e-9, 1e-9],
            "robot.segments.foot_inertia": [1e-9, 1e-9, 1e-9],
            "robot.segments.trunk_inertia": [1e-9, 1e-9, 1e-9],
        }
    )
    p = plan(cfg, case=1)
    wb = whole_body(p.config, p.pelvis, p.q, p.dt)

    def fd(x):  # the same central second difference for the point masses
        a = np.zeros_like(x)
        a[1:-1] = (x[2:] - 2 * x[1:-1] + x[:-2]) / p.dt**2
        return a

    pts = [p.com, p.ankle_left, p.ankle_right]
    zmp3 = zmp_of_point_masses([50.0, 10.0, 10.0], pts, [fd(x) for x in pts], 9.81)
    np.testing.assert_allclose(wb.zmp, zmp3, atol=1e-9)
    # against the plan's own (zero-order-hold) accelerations: equal but at acceleration jumps
    d = (wb.zmp - p.zmp_model)[5:-5]
    assert np.median(np.abs(d)) < 1e-5
    assert wb.force[100, 2] == pytest.approx(70 * 9.81, rel=1e-6)


def test_distributed_masses_are_misjudged_by_the_three_mass_model():
    """The issue's premise: ~120 mm ZMP error and ~50 % more yaw moment."""
    p = plan(load_config(overrides={"robot.mass_distribution": "distributed"}), case=1)
    wb = whole_body(p.config, p.pelvis, p.q, p.dt)
    ss = p.single_support
    err = np.max(np.abs(wb.zmp - p.zmp_ref)[ss], axis=0)
    assert err[0] > 0.08 and err[1] > 0.03
    o = np.where((p.support == 1)[:, None], p.ankle_left, p.ankle_right)
    ratio = np.max(np.abs(wb.moment_about(o)[ss, 2]) / p.t_fcri[ss])
    assert ratio > 1.3


@pytest.fixture(scope="module")
def mb_distributed():
    cfg = load_config(
        overrides={
            "robot.mass_distribution": "distributed",
            "planner.model": "multibody",
            "gait.cycle": 0.7,
        }
    )
    return plan(cfg, case=1)


def test_multibody_plan_corrects_zmp_and_yaw(mb_distributed):
    p = mb_distributed
    s = p.summary
    assert max(s["zmp_model_err_max_m"]) <= 0.015  # the target
    assert np.all(
        np.abs(p.mz_required[p.single_support]) <= p.t_fcri[p.single_support] + FRICTION_TOL
    )
    rounds = s["multibody_rounds"]
    assert len(rounds) >= 2
    assert max(rounds[0]["zmp_err_max_m"]) > 5 * max(rounds[-1]["zmp_err_max_m"])
    # the arrays are the whole-body ones; the three-mass view is kept alongside
    wb = whole_body(p.config, p.pelvis, p.q, p.dt)
    np.testing.assert_allclose(wb.zmp, p.zmp_model, atol=1e-12)
    assert p.zmp_three_mass is not None


def test_multibody_at_the_paper_cycle_is_infeasible_and_says_so():
    from antislip import InfeasibleGait

    cfg = load_config(
        overrides={
            "robot.mass_distribution": "distributed",
            "planner.model": "multibody",
            "gait.cycle": 0.528,
            "gait.landing_time": 0.0,
        }
    )
    with pytest.raises(InfeasibleGait, match="swing|T_fcri"):
        plan(cfg, case=1)


COMPILED_TOL = 1e-12  # relative and absolute: the compiled model against the numpy one


@pytest.mark.parametrize(
    "overrides",
    [
        {"robot.mass_distribution": "lumped"},
        {"robot.mass_distribution": "distributed"},
        {"robot.waist_yaw": True, "planner.yaw_strategy": "both"},
        {"gait.turn_per_step": 0.3, "gait.step_length": 0.3, "gait.step_width": 0.25},
    ],
    ids=["lumped", "distributed", "waist", "turning"],
)
def test_compiled_whole_body_equals_the_numpy_model(overrides, monkeypatch):
    """``multibody._COMPILED`` (the Table 1 robot in one compiled pass) against the numpy
    functions it replaced: every output, per link too, on a straight walk, a turned trunk and
    the waist's upper body."""
    from antislip import multibody

    p = plan(load_config(overrides={"gait.steps": 3, **overrides}))
    yaw = None if p.yaw is None else p.yaw[:, 2]
    args = (p.config, p.pelvis, p.q, p.dt, yaw, p.waist)
    monkeypatch.setattr(multibody, "_COMPILED", False)
    ref = whole_body(*args)
    monkeypatch.setattr(multibody, "_COMPILED", True)
    got = whole_body(*args)

    def close(a, b):
        np.testing.assert_allclose(a, b, rtol=COMPILED_TOL, atol=COMPILED_TOL)

    for name in ("zmp", "force", "moment_origin"):
        close(getattr(got, name), getattr(ref, name))
    assert [m.link.name for m in got.links] == [m.link.name for m in ref.links]
    for a, b in zip(got.links, ref.links):
        close(a.c, b.c)
        close(a.R, b.R)
    assert list(got.link_force) == list(ref.link_force)
    for k in ref.link_force:
        close(got.link_force[k], ref.link_force[k])
        close(got.link_moment_origin[k], ref.link_moment_origin[k])
    P = np.array([0.1, -0.05, 0.0])
    close(
        got.moment_about(P, ["left_foot", "right_shank"]),
        ref.moment_about(P, ["left_foot", "right_shank"]),
    )


def test_floor_wrench_of_the_planner_rounds_equals_whole_body():
    """``multibody._floor_wrench`` (the planner's rounds: no links kept, the links in a reused
    scratch) gives whole_body's ZMP and moments, and a kept result survives a later call."""
    from antislip.multibody import _floor_wrench

    p = plan(load_config(overrides={"gait.steps": 3, "robot.mass_distribution": "distributed"}))
    ref = whole_body(p.config, p.pelvis, p.q, p.dt)
    got = _floor_wrench(p.config, p.pelvis, p.q, p.dt)
    kept = (got.zmp.copy(), got.force.copy(), got.moment_origin.copy())
    _floor_wrench(p.config, p.pelvis + 0.01, p.q[::-1].copy(), p.dt)  # the scratch rewritten
    for a, b, c in zip(
        (got.zmp, got.force, got.moment_origin), (ref.zmp, ref.force, ref.moment_origin), kept
    ):
        np.testing.assert_allclose(a, b, rtol=COMPILED_TOL, atol=COMPILED_TOL)
        np.testing.assert_array_equal(a, c)
    P = np.array([0.1, -0.05, 0.0])
    np.testing.assert_allclose(
        got.moment_about(P), ref.moment_about(P), rtol=COMPILED_TOL, atol=COMPILED_TOL
    )
