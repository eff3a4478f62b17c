"""antislip.yaw: the turning swing's moment factor, the yaw tracks, the soles' gap, and the
turning walk they plan (footholds on the arc, |M_z| <= T_fcri with the rotations, IK, limits)."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from antislip import ConfigError, InfeasibleGait, UnreachablePose, load_config, plan
from antislip.footsteps import Swing, foothold_pose
from antislip.kinematics import leg_fk
from antislip.limits import gait_limits, sole_polygon
from antislip.multibody import whole_body
from antislip.planner import _support_point
from antislip.yaw import lever, moment_factor, sole_gap, yaw_inertias

CFG = load_config(None)
ARC = {"gait.turn_per_step": 0.3, "gait.step_length": 0.3, "gait.step_width": 0.25}
IN_PLACE = {"gait.turn_per_step": 0.3, "gait.step_length": 0.0, "gait.step_width": 0.25}


@pytest.fixture(scope="module")
def arc_plan():
    return plan(CFG.with_overrides(ARC), 1)


def test_straight_swing_factor_is_eq_8():
    """K = −m Δy D on a straight swing, and its lever is the planner's m|Δy| with sign(Δy)."""
    sw = Swing(1, 0, 10, np.array([0.0, -0.086, 0.08]), np.array([0.88, -0.086, 0.08]),
               np.array([0.44, 0.086, 0.08]))  # fmt: skip
    K = moment_factor(sw, 10.0, 0.4, 0.05)
    assert K == pytest.approx(-10.0 * (-0.172) * 0.88)
    sign, k, length = lever(sw, 10.0, 0.4, 0.05)
    assert (sign, length) == (-1.0, pytest.approx(0.88))
    assert k == pytest.approx(10.0 * 0.172)


def test_rotation_adds_its_inertia():
    """Turning the foot by Δψ adds (I_leg + I_trunk / 2) Δψ to K (trunk = mean of the feet)."""
    a = np.array([0.0, -0.1, 0.08])
    sw0 = Swing(1, 0, 10, a, a + [0.2, 0.0, 0.0], np.array([0.1, 0.1, 0.08]))
    sw1 = Swing(1, 0, 10, a, a + [0.2, 0.0, 0.0], np.array([0.1, 0.1, 0.08]), 0.0, 0.4, 0.2)
    diff = moment_factor(sw1, 10.0, 0.4, 0.05) - moment_factor(sw0, 10.0, 0.4, 0.05)
    assert diff == pytest.approx((0.05 + 0.2) * 0.4)


def test_yaw_inertias_from_segments():
    i_trunk, i_leg = yaw_inertias(CFG.robot)
    s = CFG.robot.segments
    assert i_trunk == s.trunk_inertia[2]
    assert i_leg > s.thigh_inertia[2] + s.shank_inertia[2] + s.foot_inertia[2] - 1e-12


def test_footholds_on_the_arc():
    """Every foothold's centre lies on the circle of radius S/θ about (0, S/θ), S apart in arc
    length, and its yaw is iθ; in place the centre stays at the origin."""
    S, th, w = 0.3, 0.3, 0.25
    R = S / th
    for i in range(1, 8):
        xl, yl, psi = foothold_pose(i, 0, S, w, th)
        xr, yr, psi_r = foothold_pose(i, 1, S, w, th)
        cx, cy = 0.5 * (xl + xr), 0.5 * (yl + yr)
        assert math.hypot(cx, cy - R) == pytest.approx(R)
        assert math.atan2(cx, R - cy) == pytest.approx(i * th)
        assert psi == psi_r == pytest.approx(i * th)
        assert math.hypot(xl - xr, yl - yr) == pytest.approx(w)
        x0, y0, _ = foothold_pose(i, 0, 0.0, w, th)
        x1, y1, _ = foothold_pose(i, 1, 0.0, w, th)
        assert (0.5 * (x0 + x1), 0.5 * (y0 + y1)) == pytest.approx((0.0, 0.0), abs=1e-15)


def test_sole_gap_known_cases():
    poly = sole_polygon(CFG.robot.sole)  # 0.25 x 0.15
    z = np.zeros(1)
    # side by side, 0.172 apart: 0.022
    g = sole_gap(poly, [[0.0, 0.086]], z, False, [[0.0, -0.086]], z, True)
    assert g[0] == pytest.approx(0.022)
    # toe to heel, 0.3 apart along x: 0.05
    g = sole_gap(poly, [[0.3, 0.0]], z, False, [[0.0, 0.0]], z, False)
    assert g[0] == pytest.approx(0.05)
    # one turned by 90 degrees, centres 0.3 apart in x: 0.3 - 0.125 - 0.075
    g = sole_gap(poly, [[0.3, 0.0]], [math.pi / 2], False, [[0.0, 0.0]], z, False)
    assert g[0] == pytest.approx(0.1)
    # corner to corner along the diagonal (vertex-vertex distance, not the separating axis)
    g = sole_gap(poly, [[0.35, 0.25]], z, False, [[0.0, 0.0]], z, False)
    assert g[0] == pytest.approx(math.hypot(0.1, 0.1))
    # overlapping: negative
    assert sole_gap(poly, [[0.1, 0.05]], z, False, [[0.0, 0.0]], z, False)[0] < 0


def test_turning_plan_keeps_the_yaw_limit_with_the_rotations(arc_plan):
    """|M_z| <= T_fcri at every single-support sample, M_z recomputed here from the plan's
    point masses and the rotations' I ψ̈ (trunk and swing leg)."""
    p = arc_plan
    r = p.config.robot
    i_trunk, i_leg = yaw_inertias(r)
    tl = p.timeline
    pos = np.stack([p.ankle_left, p.ankle_right])
    acc = np.stack([p.ankle_acc_left, p.ankle_acc_right])
    o = _support_point(tl, pos)
    c, a = p.com - o, p.com_acc
    mz = r.m_pend * (c[:, 0] * a[:, 1] - c[:, 1] * a[:, 0])
    for sw in tl.swings:
        sl = slice(sw.k0, sw.k0 + sw.n)
        d = pos[sw.leg, sl, :2] - sw.p_support[:2]
        a = acc[sw.leg, sl, :2]
        mz[sl] += r.m_leg * (d[:, 0] * a[:, 1] - d[:, 1] * a[:, 0])
        mz[sl] += i_leg * p.yaw_acc[sl, sw.leg] + i_trunk * p.yaw_acc[sl, 2]
    ss = p.single_support
    assert np.allclose(mz[ss], p.mz_required[ss], atol=1e-9)
    assert np.all(np.abs(mz[ss]) <= p.t_fcri[ss] * (1 + 1e-9))
    assert p.summary["mz_ratio_max"] > 0.999  # the fastest rate sits on the limit


def test_turning_plan_lands_on_the_turned_footholds(arc_plan):
    p = arc_plan
    th = p.config.gait.turn_per_step
    for sw in p.timeline.swings:
        k = sw.k0 + sw.n
        ank = (p.ankle_left, p.ankle_right)[sw.leg]
        vel = np.gradient(ank[:, :2], p.dt, axis=0)
        assert np.allclose(ank[k, :2], sw.p_to[:2], atol=1e-12)
        assert np.allclose(vel[k - 1 : k + 1], 0.0, atol=1e-6)
        assert p.yaw[k, sw.leg] == pytest.approx(sw.yaw_to)
        assert sw.yaw_to == pytest.approx(th * round(sw.yaw_to / th))
    assert np.allclose(p.yaw[:, 2], 0.5 * (p.yaw[:, 0] + p.yaw[:, 1]))
    assert p.yaw[-1, 2] == pytest.approx(p.config.gait.steps * th)


def test_turning_ik_reaches_the_turned_feet(arc_plan):
    """FK of the planned joints (hips turned with the trunk) lands on the planned ankles with
    the planned foot yaw."""
    p = arc_plan
    g = p.config.robot.geometry
    from antislip.kinematics import rot_z

    R_t = rot_z(p.yaw[:, 2])
    for leg, sign in ((0, 1.0), (1, -1.0)):
        hip = p.pelvis + R_t @ np.array([0.0, sign * g.hip_width / 2, 0.0])
        fk = leg_fk(p.q[:, 6 * leg : 6 * leg + 6], hip, R_t, g.thigh_length, g.shank_length)
        ank = (p.ankle_left, p.ankle_right)[leg]
        assert np.allclose(fk["p_world_ankle"], ank, atol=1e-9)
        R = fk["R_world_foot"]
        assert np.allclose(np.arctan2(R[:, 1, 0], R[:, 0, 0]), p.yaw[:, leg], atol=1e-9)


def test_turning_multibody_model_follows_the_turned_trunk(arc_plan):
    """The whole-body model with the trunk's yaw gives the plan's yaw moment within the limit
    after the multibody rounds (and the three-mass plan misses the swing thigh's share)."""
    p = arc_plan
    wb = whole_body(p.config, p.pelvis, p.q, p.dt, p.yaw[:, 2])
    mz = wb.moment_about(_support_point(p.timeline, np.stack([p.ankle_left, p.ankle_right])))
    ss = p.single_support
    assert np.max(np.abs(mz[ss, 2]) / p.t_fcri[ss]) > 1.05  # three-mass: under-predicted
    q = plan(CFG.with_overrides({**ARC, "planner.model": "multibody"}), 1)
    assert q.summary["mz_ratio_max"] <= 1.0
    assert q.summary["cycle_s"] > p.summary["cycle_s"]


def test_limits_turning_bound_is_the_largest_factor():
    """The closed-form flat bound is 2 √(|K| / T_fcri) of the swing with the largest |K|."""
    from antislip.footsteps import build_timeline

    cfg = CFG.with_overrides({**IN_PLACE, "gait.step_height": 0.0, "gait.landing_time": 0.0})
    lim = gait_limits(cfg)
    g = cfg.gait
    tl = build_timeline(step_length=g.step_length, step_width=g.step_width, steps=g.steps,
                        cycle=1.0, double_support_ratio=0.5, ankle_height=0.08, dt=0.05,
                        t_stand=0.1, t_start_shift=0.1, t_final_ds=0.1, t_end_stand=0.0,
                        turn_per_step=g.turn_per_step)  # fmt: skip
    inertia = yaw_inertias(cfg.robot)
    K = max(abs(moment_factor(sw, cfg.robot.m_leg, *inertia)) for sw in tl.swings)
    assert lim.t_swing_bound_flat_s == pytest.approx(2 * math.sqrt(K / lim.t_fcri_nm), rel=1e-9)


def test_in_place_turn_takes_its_time_from_the_turns_own_limit():
    p = plan(CFG.with_overrides(IN_PLACE), 1)
    assert p.summary["mz_ratio_max"] == pytest.approx(1.0, abs=1e-3)
    assert p.summary["speed_kmh"] == 0.0
    assert p.summary["turn_rate_deg_s"] == pytest.approx(math.degrees(0.3) / p.summary["cycle_s"])
    assert np.allclose(p.com[:, :2].mean(axis=0), 0.0, atol=0.02)


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    th=st.floats(-0.35, 0.35).filter(lambda v: abs(v) > 0.02),
    S=st.floats(0.0, 0.3),
    slow=st.floats(1.0, 1.5),
)
def test_property_turning_plans_keep_the_limit(th, S, slow):
    """Any turning walk the planner returns keeps |M_z| <= T_fcri at every single-support
    sample (the rotations included), at its minimum cycle or slower."""
    cfg = CFG.with_overrides({"gait.turn_per_step": th, "gait.step_length": S,
                              "gait.step_width": 0.28, "gait.steps": 3})  # fmt: skip
    cycle = gait_limits(cfg).step_cycle_bound_s * slow + 0.01
    try:
        p = plan(cfg.with_overrides({"gait.cycle": cycle}), 1)
    except InfeasibleGait as exc:
        assert exc.limit.startswith(("yaw friction", "foot clearance", "joint range"))
        return
    except UnreachablePose:
        return
    ss = p.single_support
    assert np.all(np.abs(p.mz_required[ss]) <= p.t_fcri[ss] * (1 + 1e-9))
    assert p.summary["sole_gap_min_m"] >= cfg.gait.foot_clearance


def test_clearance_is_a_named_limit():
    with pytest.raises(InfeasibleGait, match="foot clearance gait.foot_clearance"):
        plan(CFG.with_overrides({"gait.turn_per_step": 0.3, "gait.step_length": 0.3}), 1)


def test_hip_yaw_range_and_reach_are_named():
    cfg = CFG.with_overrides({**ARC, "robot.actuators.position_limit_rad.hip_yaw": [-0.1, 0.1]})
    with pytest.raises(InfeasibleGait, match="hip_yaw"):
        plan(cfg, 1)
    with pytest.raises(UnreachablePose):
        plan(CFG.with_overrides({**ARC, "gait.step_length": 0.6, "gait.step_width": 0.35}), 1)


def test_bad_turning_input_is_one_line():
    with pytest.raises(ConfigError, match="gait.turn_per_step"):
        CFG.with_overrides({"gait.turn_per_step": 0.7})
    with pytest.raises(ConfigError, match="gait.step_length"):
        CFG.with_overrides({"gait.step_length": 0.0})
    with pytest.raises(ConfigError, match="sim.step_adjustment"):
        CFG.with_overrides({**ARC, "sim.step_adjustment": True})


def test_straight_walk_is_unchanged_by_the_turning_code():
    """A zero turn builds the straight timeline (no yaw tracks) and reports the straight gap."""
    p = plan(CFG, 1)
    assert p.yaw is None and p.timeline.yaw_static is None
    assert p.summary["sole_gap_min_m"] == pytest.approx(0.172 - 0.15)
    assert p.summary["turn_rate_deg_s"] == 0.0


def test_turning_swing_lifts_before_it_moves_or_turns(arc_plan):
    """Over the lift phase (the landing phase mirrored) the foot rises straight up from rest:
    no horizontal motion and no turn while it may still touch the floor; the same at landing."""
    from antislip.swing import landing_samples

    p = arc_plan
    n_l = landing_samples(p.config.gait.landing_time, p.dt)
    c = p.config.gait.landing_clearance
    for sw in p.timeline.swings:
        ank = (p.ankle_left, p.ankle_right)[sw.leg]
        lift = slice(sw.k0, sw.k0 + n_l + 1)
        land = slice(sw.k0 + sw.n - n_l, sw.k0 + sw.n + 1)
        assert np.allclose(ank[lift, :2], sw.p_from[:2], atol=1e-12)
        assert np.allclose(p.yaw[lift, sw.leg], sw.yaw_from, atol=1e-12)
        assert np.allclose(ank[land, :2], sw.p_to[:2], atol=1e-12)
        assert np.allclose(p.yaw[land, sw.leg], sw.yaw_to, atol=1e-12)
        z = ank[lift, 2] - sw.p_from[2]
        assert z[0] == pytest.approx(0.0, abs=1e-12) and z[-1] == pytest.approx(c)
        assert np.all(np.diff(z) >= -1e-15)


# ---------------------------------------------------------------- the upper body (issue 13)
WAIST = {"robot.waist_yaw": True}


def test_waist_schedule_turns_against_each_swing_and_returns():
    """Each swing turns the upper body against its leg (Δφ of the sign that shrinks |K|), to
    the range less the margin at most; the last swing brings it back to 0."""
    from antislip.footsteps import build_timeline
    from antislip.yaw import WAIST_MARGIN_RAD, waist_schedule

    cfg = CFG.with_overrides({**WAIST, "planner.yaw_strategy": "both"})
    g = cfg.gait
    tl = build_timeline(step_length=g.step_length, step_width=g.step_width, steps=g.steps,
                        cycle=0.6, double_support_ratio=0.1, ankle_height=0.08, dt=0.01,
                        t_stand=0.1, t_start_shift=0.1, t_final_ds=0.1,
                        t_end_stand=0.0)  # fmt: skip
    sched = waist_schedule(cfg, tl)
    inertia = yaw_inertias(cfg.robot)
    lim = 0.5 - WAIST_MARGIN_RAD
    assert sched[0][0] == 0.0 and sched[-1][1] == 0.0
    for (a, b), sw in zip(sched, tl.swings):
        k0 = moment_factor(sw, cfg.robot.m_leg, *inertia)
        assert np.sign(b - a) == -np.sign(k0)
        assert -lim - 1e-12 <= min(a, b) and max(a, b) <= lim + 1e-12
    assert abs(sched[2][1] - sched[2][0]) == pytest.approx(2 * lim)  # a full stride
    assert waist_schedule(CFG.with_overrides(WAIST), tl) is None  # swing_shaping


def test_both_keeps_the_limit_with_the_upper_body_and_is_faster():
    """M_z with the upper body's I_u φ̈ stays within T_fcri; ``both`` walks faster than the
    paper's swing shaping at the same gait, counter-rotation (quartic) slower."""
    from antislip.yaw import upper_body_inertia

    plans = {
        st: plan(CFG.with_overrides({**WAIST, "planner.yaw_strategy": st}), 1)
        for st in ("swing_shaping", "counter_rotation", "both")
    }
    p = plans["both"]
    ss = p.single_support
    assert p.waist is not None and plans["swing_shaping"].waist is None
    mz_no_waist = p.mz_required - upper_body_inertia(p.config.robot) * p.waist_acc
    assert np.max(np.abs(mz_no_waist[ss]) / p.t_fcri[ss]) > 1.05  # the upper body is needed
    assert np.all(np.abs(p.mz_required[ss]) <= p.t_fcri[ss] * (1 + 1e-9))
    v = {st: q.summary["speed_kmh"] for st, q in plans.items()}
    assert v["both"] / v["swing_shaping"] - 1 == pytest.approx(0.106, abs=0.005)
    assert v["counter_rotation"] < v["swing_shaping"]
    assert plans["counter_rotation"].summary["swing_x"] == "quartic"
    assert plans["counter_rotation"].summary["mz_ratio_max"] <= 1.0


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    S=st.floats(0.2, 0.5),
    rds=st.floats(0.05, 0.3),
    hi=st.floats(0.1, 0.8),
    strategy=st.sampled_from(["counter_rotation", "both"]),
)
def test_property_the_waist_stays_within_its_limits(S, rds, hi, strategy):
    """At every sample of any plan returned, the waist is within its range, speed and torque,
    and the support foot's yaw moment within T_fcri."""
    from antislip.yaw import upper_body_inertia

    cfg = CFG.with_overrides({**WAIST, "planner.yaw_strategy": strategy, "gait.steps": 3,
                              "gait.step_length": S, "gait.double_support_ratio": rds,
                              "robot.waist.position_limit_rad": [-hi, hi]})  # fmt: skip
    try:
        p = plan(cfg, 1)
    except (InfeasibleGait, UnreachablePose):
        return
    w = cfg.robot.waist
    assert np.all(np.abs(p.waist) <= hi)
    assert np.max(np.abs(np.gradient(p.waist, p.dt))) <= w.velocity_limit_rad_s
    assert np.max(np.abs(upper_body_inertia(cfg.robot) * p.waist_acc)) <= w.torque_limit_nm
    ss = p.single_support
    assert np.max(np.abs(p.mz_required[ss]) / p.t_fcri[ss]) <= 1.0 + 1e-9


def test_the_waists_limits_are_named():
    from antislip.yaw import WAIST_LIMIT_MARGIN, check_waist

    cfg = CFG.with_overrides({**WAIST, "planner.yaw_strategy": "both",
                              "robot.waist.velocity_limit_rad_s": 1.0})  # fmt: skip
    p = plan(cfg.with_overrides({"gait.cycle": 0.6}), 1)
    t = p.t
    with pytest.raises(InfeasibleGait, match="waist yaw robot.waist.velocity_limit_rad_s"):
        check_waist(cfg, t, 2.0 * p.waist, 2.0 * p.waist_acc)  # twice as fast: named
    with pytest.raises(InfeasibleGait, match="waist yaw robot.waist.torque_limit_nm"):
        check_waist(cfg.with_overrides({"robot.waist.velocity_limit_rad_s": 6.0}), t,
                    p.waist, 1e3 * p.waist_acc)  # fmt: skip
    with pytest.raises(InfeasibleGait, match="waist yaw robot.waist.position_limit_rad"):
        check_waist(cfg, t, 0.55 * t / t[-1], 0 * t)  # a slow drift past the range
    # the schedule keeps the slow waist's speed (waist_cap) and so cancels less
    assert p.summary["waist_max_abs_rate_rad_s"] <= (1.0 - WAIST_LIMIT_MARGIN) + 1e-9
    fast = plan(cfg.with_overrides({"gait.cycle": 0.6, "robot.waist.velocity_limit_rad_s": 6.0}))
    assert np.max(np.abs(p.waist)) < 0.7 * np.max(np.abs(fast.waist))
    slow = plan(cfg, 1)  # gait.cycle: min
    assert slow.summary["waist_max_abs_rate_rad_s"] <= 1.0
    with pytest.raises(ConfigError, match="robot.waist_yaw"):
        CFG.with_overrides({**WAIST, "planner.yaw_strategy": "both", **ARC})
    with pytest.raises(ConfigError, match="planner.yaw_strategy"):
        CFG.with_overrides({"planner.yaw_strategy": "both"})
    with pytest.raises(ConfigError, match="robot.waist.position_limit_rad"):
        CFG.with_overrides({**WAIST, "robot.waist.position_limit_rad": [0.1, 0.5]})


def test_multibody_model_turns_the_upper_body():
    """The whole-body model splits the trunk at the waist: the same total moment with φ = 0,
    and the upper body's I_u φ̈ added with it (its mass centre put on the waist's axis here;
    the default's 14 mm offset adds its own moment, which the three-mass model leaves out);
    the multibody plan keeps the limit."""
    from antislip.yaw import upper_body_inertia

    on_axis = {"robot.segments.trunk_com": [0.0, 0.0, -0.012]}
    p = plan(CFG.with_overrides({**WAIST, **on_axis, "planner.yaw_strategy": "both"}), 1)
    P = _support_point(p.timeline, np.stack([p.ankle_left, p.ankle_right]))
    one = whole_body(CFG.with_overrides(on_axis), p.pelvis, p.q, p.dt).moment_about(P)
    split = whole_body(p.config, p.pelvis, p.q, p.dt).moment_about(P)
    turned = whole_body(p.config, p.pelvis, p.q, p.dt, None, p.waist).moment_about(P)
    assert np.allclose(one, split, atol=1e-9)
    i_u = upper_body_inertia(p.config.robot)
    # the model's central differences spread a switch of φ̈ over a few samples: compare the
    # angular momentum it adds (the running integral), and the bulk of the samples
    d, e = (turned - split)[:, 2], i_u * p.waist_acc
    assert np.allclose(np.cumsum(d) * p.dt, np.cumsum(e) * p.dt, atol=1e-2)  # of ~1.07
    assert np.percentile(np.abs(d - e), 90) < 0.05
    q = plan(CFG.with_overrides({**WAIST, "planner.yaw_strategy": "both",
                                 "planner.model": "multibody"}), 1)  # fmt: skip
    assert q.summary["mz_ratio_max"] <= 1.0 and q.waist is not None
