"""Replanning from a measured state (antislip.replan): the plan's guarantees after the change."""

from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from antislip import AntislipError, ConfigError, InfeasibleGait, load_config, plan
from antislip.footsteps import DOUBLE
from antislip.planner import SERIES
from antislip.replanner import CoMState, replan
from antislip.swing import landing_samples
from antislip.zmp import compensated_pendulum_zmp

ROOT = Path(__file__).resolve().parents[1]
FIELDS = SERIES[:-2]  # the three-mass arrays are the model's own in a three-mass plan


@pytest.fixture(scope="module")
def plans():
    cfg = load_config()
    return {case: plan(cfg, case=case) for case in (1, 2, 3, 4)}


def _times(p):
    """Instants across the walk: standing, a lift-off, mid-swing, the landing phase, a
    touch-down, double support, the end."""
    sw = p.timeline.swings
    ks = [0, sw[0].k0, sw[1].k0 + sw[1].n // 2, sw[2].k0 + sw[2].n - 5, sw[3].k0 + sw[3].n]
    ks += [sw[3].k0 + sw[3].n + 20, sw[-1].k0 + 17, p.t.size - 1]
    return [float(p.t[k]) for k in ks]


def _planned_state(p, t):
    k = int(round(t / p.dt))
    return CoMState(p.com[k, :2], p.com_vel[k, :2])


@pytest.mark.parametrize("case", (1, 2, 3, 4))
@pytest.mark.parametrize("horizon", (None, 2))
def test_replanning_from_the_planned_state_reproduces_the_plan(plans, case, horizon):
    p = plans[case]
    for t in _times(p):
        f = replan(p, t, _planned_state(p, t), horizon=horizon)
        k = f.summary["replan"]["k0"]
        n = f.t.size
        assert n >= 1 and (horizon is not None or k + n == p.t.size)
        for name in FIELDS:
            a, b = getattr(f, name), getattr(p, name)[k : k + n]
            assert np.array_equal(a, b) or np.max(np.abs(a - b)) <= 1e-12, (case, t, name)
        assert f.summary["replan"]["swings_resolved"] == []


@pytest.mark.parametrize("src", ("examples/romeo.yaml", "examples/g1.yaml"))
def test_replanning_a_described_robot_from_its_planned_state(src):
    p = plan(load_config(ROOT / src), case=1)
    for t in _times(p)[1:4]:
        f = replan(p, t, _planned_state(p, t), horizon=2)
        k = f.summary["replan"]["k0"]
        for name in ("com", "ankle_left", "ankle_right", "q", "mz_required"):
            # the G1's batched Newton IK stops at 1e-6 (its FK tolerance) over the samples it
            # is given: another window, another last iterate
            tol = 1e-6 if name == "q" else 1e-12
            assert np.max(np.abs(getattr(f, name) - getattr(p, name)[k : k + f.t.size])) <= tol


def _check_guarantees(p, f, c0, v0, footholds=None):
    """What plan() guarantees, on the replanned part f of p."""
    cfg = p.config
    r, g = cfg.robot, cfg.planner.gravity
    # it starts at the measured state
    assert np.allclose(f.com[0, :2], c0, atol=1e-12)
    assert np.allclose(f.com_vel[0, :2], v0, atol=1e-12)
    # the yaw limit at every single-support sample (friction swing)
    ss = f.support != DOUBLE
    if cfg.gait.swing_x == "friction":
        assert np.all(np.abs(f.mz_required[ss]) <= f.t_fcri[ss] * (1 + 1e-9))
    # the compensated pendulum reference (Eq. 31) of its own feet and whole-robot reference
    if cfg.gait.zmp_compensation:
        ref = compensated_pendulum_zmp(
            f.zmp_ref,
            r.m_pend,
            [r.m_leg, r.m_leg],
            [f.ankle_left, f.ankle_right],
            [f.ankle_acc_left, f.ankle_acc_right],
            g,
        )
        assert np.max(np.abs(ref - f.zmp_pend_ref)) <= 1e-9
    # the pendulum's ZMP is its reference up to the plan's own preview error
    k = f.summary["replan"]["k0"]
    err_plan = p.zmp_pend[k : k + f.t.size] - p.zmp_pend_ref[k : k + f.t.size]
    assert np.max(np.abs(f.zmp_pend - f.zmp_pend_ref - err_plan)) <= 1e-9
    # the cart-table ZMP of the corrected CoM is the stated pendulum ZMP
    zp = f.com[:, :2] - r.com_height / g * f.com_acc[:, :2]
    assert np.max(np.abs(zp - f.zmp_pend)) <= 1e-9
    # every swing lands on its foothold at rest (its x is held through the landing phase)
    for sw in f.timeline.swings:
        ank = f.ankle_left if sw.leg == 0 else f.ankle_right
        acc = f.ankle_acc_left if sw.leg == 0 else f.ankle_acc_right
        td = sw.k0 + sw.n
        assert np.allclose(ank[td], sw.p_to, atol=1e-9)
        seg = slice(sw.k0, td)
        v_end = p.dt * np.sum(acc[seg, :2], axis=0)
        assert np.allclose(v_end, 0.0, atol=1e-9)


@settings(
    max_examples=30, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    frac=st.floats(0.0, 1.0),
    dc=st.tuples(st.floats(-0.01, 0.01), st.floats(-0.01, 0.01)),
    dv=st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)),
    step=st.one_of(st.none(), st.tuples(st.floats(-0.04, 0.04), st.floats(0.0, 0.03))),
    case=st.sampled_from((1, 3)),
)
def test_replanning_from_a_measured_state_keeps_the_guarantees(plans, frac, dc, dv, step, case):
    p = plans[case]
    sw = p.timeline.swings
    k = int(sw[0].k0 + frac * (sw[-1].k0 + sw[-1].n - sw[0].k0))
    c0 = p.com[k, :2] + np.array(dc)
    v0 = p.com_vel[k, :2] + np.array(dv)
    fh = None
    n_land = landing_samples(p.config.gait.landing_time, p.dt)
    # the first foothold that may move: the swing in the air while it still moves forward
    nxt = next((s for s in sw if s.k0 + s.n - n_land > k), None)
    if step is not None and nxt is not None:
        out = 1.0 if nxt.leg == 0 else -1.0  # outward: away from the support foot
        fh = np.array([[nxt.p_to[0] + step[0], nxt.p_to[1] + out * step[1]]])
    try:
        f = replan(p, float(p.t[k]), CoMState(c0, v0), fh, horizon=2)
    except InfeasibleGait as exc:  # a named limit, never anything else
        assert "yaw friction" in exc.limit or "ZMP" in exc.limit
        return
    _check_guarantees(p, f, c0, v0, fh)
    if fh is not None:  # the moved foot lands there, at rest
        ank = f.ankle_left if nxt.leg == 0 else f.ankle_right
        td = nxt.k0 + nxt.n - k
        assert np.allclose(ank[td, :2], fh[0], atol=1e-9)


def test_a_moved_foothold_moves_the_rest_of_the_walk(plans):
    p = plans[1]
    sw = p.timeline.swings
    k = sw[2].k0 + sw[2].n  # the touch-down before swing 3
    target = sw[3].p_to[:2] + [-0.04, 0.02 * (1 if sw[3].leg == 0 else -1)]
    f = replan(p, float(p.t[k]), _planned_state(p, float(p.t[k])), [target])
    delta = target - sw[3].p_to[:2]
    got = {s.k0 + k: s for s in f.timeline.swings}
    for s in sw[3:]:
        assert np.allclose(got[s.k0].p_to[:2], s.p_to[:2] + delta, atol=1e-12)
    # the walk ends at the moved footholds' midpoint, and the CoM follows it there
    assert np.allclose(f.zmp_ref[-1], p.zmp_ref[-1] + delta, atol=1e-9)
    assert np.allclose(f.com[-1, :2], p.com[-1, :2] + delta, atol=1e-4)
    _check_guarantees(p, f, p.com[k, :2], p.com_vel[k, :2], [target])
    assert set(f.summary["replan"]["swings_resolved"]) >= {3, 4}


def test_the_dcm_error_decays_at_the_chosen_rate(plans):
    p = plans[3]  # the quartic swing: no swing is re-timed, the correction alone
    k = p.timeline.swings[1].k0
    omega = np.sqrt(p.config.planner.gravity / p.config.robot.com_height)
    c0, v0 = p.com[k, :2] + [0.0, 0.0], p.com_vel[k, :2] + [0.05, 0.0]
    f = replan(p, float(p.t[k]), CoMState(c0, v0), dcm_gain_per_s=4.0)
    dxi = (f.com[:, :2] - p.com[k:, :2]) + (f.com_vel[:, :2] - p.com_vel[k:, :2]) / omega
    j = int(round(0.5 / p.dt))
    assert dxi[j, 0] / dxi[0, 0] == pytest.approx(np.exp(-4.0 * 0.5), rel=1e-3)
    # the ZMP offset that does it starts at (1 + k/ω) δξ₀
    p0 = f.summary["replan"]["zmp_offset_p0_m"][0]
    assert p0 == pytest.approx((1 + 4.0 / omega) * dxi[0, 0], rel=2e-3)


def test_from_dcm_sets_the_velocity(plans):
    p = plans[1]
    t = float(p.t[3000])
    omega = np.sqrt(p.config.planner.gravity / p.config.robot.com_height)
    xi = p.com[3000, :2] + p.com_vel[3000, :2] / omega + [0.01, 0.0]
    s = CoMState.from_dcm(p, t, xi)
    assert np.allclose(s.p_world_com + s.v_world_com / omega, xi)


def test_a_push_too_large_for_the_sole_asks_for_a_step(plans):
    p = plans[1]
    k = p.timeline.swings[2].k0 + p.timeline.swings[2].n
    with pytest.raises(InfeasibleGait, match="ZMP .*move the footholds"):
        replan(p, float(p.t[k]), CoMState(p.com[k, :2], p.com_vel[k, :2] + [0.0, 0.6]))


@pytest.mark.parametrize(
    "call, key",
    [
        (lambda p: replan(p, -1.0, _planned_state(p, 0.0)), "t"),
        (lambda p: replan(p, float("nan"), _planned_state(p, 0.0)), "t"),
        (lambda p: replan(p, 1e3, _planned_state(p, 0.0)), "t"),
        (lambda p: replan(p, 3.0, (0.0, 0.0)), "state"),
        (lambda p: replan(p, 3.0, CoMState([0.0, np.nan], [0.0, 0.0])), "state.p_world_com"),
        (lambda p: replan(p, 3.0, CoMState([0.0, 0.0], [0.0])), "state.v_world_com"),
        (lambda p: replan(p, 3.0, _planned_state(p, 3.0), horizon=0), "horizon"),
        (lambda p: replan(p, 3.0, _planned_state(p, 3.0), [[1.0]]), "footholds"),
        (lambda p: replan(p, 3.0, _planned_state(p, 3.0), np.zeros((40, 2))), "footholds"),
        (lambda p: replan(p, 3.0, _planned_state(p, 3.0), dcm_gain_per_s=0.0), "dcm_gain_per_s"),
    ],
)
def test_bad_input_names_the_field(plans, call, key):
    with pytest.raises(ConfigError) as exc:
        call(plans[1])
    assert exc.value.key == key
    assert "\n" not in str(exc.value)


def test_a_foothold_over_the_support_sole_is_refused(plans):
    p = plans[1]
    k = p.timeline.swings[2].k0 + p.timeline.swings[2].n
    nxt = p.timeline.swings[3]
    inward = -0.05 if nxt.leg == 0 else 0.05
    with pytest.raises(InfeasibleGait, match="foot clearance"):
        replan(p, float(p.t[k]), _planned_state(p, float(p.t[k])), [nxt.p_to[:2] + [0, inward]])


def test_a_replanned_part_is_not_replanned_again(plans):
    p = plans[1]
    f = replan(p, 3.0, _planned_state(p, 3.0), horizon=2)
    with pytest.raises(ConfigError, match="plan"):
        replan(f, 3.1, _planned_state(p, 3.1))


def test_errors_are_antislip_errors(plans):
    p = plans[1]
    with pytest.raises(AntislipError):
        replan(p, 3.0, CoMState([0.0, 0.0], [9.0, 0.0]))


def test_clip_zmp_plans_what_the_soles_take_and_leaves_the_rest(plans):
    p = plans[1]
    k = p.timeline.swings[2].k0 + p.timeline.swings[2].n
    st = CoMState(p.com[k, :2], p.com_vel[k, :2] + [0.0, 0.6])
    f = replan(p, float(p.t[k]), st, clip_zmp=True)
    left = f.summary["replan"]["dcm_error_left_m"]
    assert left[1] > 0.01 and abs(left[0]) < 1e-9
    # the reference stays within the soles (what raised without clip_zmp)
    from antislip.replanner import _sole_bounds

    pos = np.stack([f.ankle_left, f.ankle_right])
    lo, hi = _sole_bounds(p, f.support, pos)
    assert np.all(f.zmp_ref >= lo - 1e-9) and np.all(f.zmp_ref <= hi + 1e-9)


def test_splice_of_a_replan_from_the_planned_state_is_the_plan(plans):
    from antislip.replanner import replan_walk, splice, window

    p = plans[1]
    t = float(p.t[3100])
    res = replan_walk(p, t, _planned_state(p, t), None, None, 3.0)
    s = splice(p, res.plan, res.timeline)
    for name in FIELDS:
        assert np.array_equal(getattr(s, name), getattr(p, name)), name
    w = window(s, 3000, 3600)
    assert np.array_equal(w.q, p.q[3000:3600]) and w.t.size == 600
    assert all(0 <= sw.k0 and sw.k0 + sw.n < 600 for sw in w.timeline.swings)


def _bench_calls(p, n, rng, variant):
    """The calls of benchmarks/bench_replan.py: (t, state, footholds) at random samples from
    the first lift-off to the last touch-down, the state perturbed, the next foothold moved."""
    sw = p.timeline.swings
    n_land = landing_samples(p.config.gait.landing_time, p.dt)
    calls = []
    for _ in range(n):
        k = int(rng.integers(sw[0].k0, sw[-1].k0 + sw[-1].n))
        c, v = p.com[k, :2].copy(), p.com_vel[k, :2].copy()
        if variant != "planned":
            c += rng.normal(0.0, 0.005, 2)
            v += rng.normal(0.0, 0.03, 2)
        fh = None
        nxt = next((s for s in sw if s.k0 + s.n - n_land > k), None)
        if variant == "moved" and nxt is not None:
            out = 1.0 if nxt.leg == 0 else -1.0
            dx, dy = abs(rng.normal(0.0, 0.02)), abs(rng.normal(0.0, 0.01))
            fh = [[nxt.p_to[0] - dx, nxt.p_to[1] + out * dy]]
        calls.append((float(p.t[k]), CoMState(c, v), fh))
    return calls


def _replan_or_error(p, t, state, fh, **kw):
    try:
        return replan(p, t, state, fh, **kw)
    except AntislipError as exc:
        return exc


@pytest.mark.parametrize(
    "case, variant, n, kw",
    [
        (1, "planned", 100, {"horizon": 2}),
        (1, "perturbed", 300, {"horizon": 2}),
        (1, "moved", 300, {"horizon": 2}),
        (1, "perturbed", 40, {"horizon": 2, "clip_zmp": True}),
        (1, "moved", 20, {"horizon": None}),
        (3, "moved", 60, {"horizon": 2}),
        (2, "moved", 60, {"horizon": 2}),  # (no compensation)
        (4, "moved", 40, {"horizon": 2}),
    ],
)
def test_the_compiled_rounds_replan_as_the_numpy_ones(plans, monkeypatch, case, variant, n, kw):
    """``replanner._FAST`` (the compiled rounds) against the numpy rounds it replaced: the
    same error type and message where one raises, else the same walk to rounding (CoM 1e-9 m,
    joints 1e-9 rad) and the same rounds and re-solved swings."""
    p = plans[case]
    calls = _bench_calls(p, n, np.random.default_rng(7 + case), variant)
    raised = _compare_fast_and_plain(p, calls, kw, monkeypatch)
    assert variant == "planned" or case in (3, 4) or raised > 0  # the error paths compared


def test_the_compiled_rounds_replan_a_multibody_plan_as_the_numpy_ones(monkeypatch):
    """The same with the multibody model's corrections carried over (ZMP and yaw moment)."""
    p = plan(load_config().with_overrides({"planner.model": "multibody"}), case=1)
    rng = np.random.default_rng(5)
    calls = _bench_calls(p, 60, rng, "perturbed") + _bench_calls(p, 40, rng, "moved")
    assert _compare_fast_and_plain(p, calls, {"horizon": 2}, monkeypatch) > 0


def _compare_fast_and_plain(p, calls, kw, monkeypatch) -> int:
    """Replan each call with and without ``replanner._FAST`` and compare; how many raised."""
    import antislip.replanner as rp

    monkeypatch.setattr(rp, "_FAST", True)
    got = [_replan_or_error(p, *c, **kw) for c in calls]
    monkeypatch.setattr(rp, "_FAST", False)
    want = [_replan_or_error(p, *c, **kw) for c in calls]
    monkeypatch.setattr(rp, "_FAST", True)
    raised = 0
    for a, b in zip(got, want):
        if isinstance(b, AntislipError):
            assert type(a) is type(b) and str(a) == str(b)
            raised += 1
            continue
        assert not isinstance(a, AntislipError), a
        for name in SERIES:
            x, y = getattr(a, name), getattr(b, name)
            tol = 1e-9 if name in ("com", "q", "pelvis", "ankle_left", "ankle_right") else 1e-6
            assert x.shape == y.shape and np.max(np.abs(x - y), initial=0.0) <= tol, name
        sa, sb = a.summary["replan"], b.summary["replan"]
        assert sa["rounds"] == sb["rounds"] and sa["swings_resolved"] == sb["swings_resolved"]
        assert np.allclose(sa["zmp_offset_p0_m"], sb["zmp_offset_p0_m"], rtol=0, atol=1e-12)
        ta, tb = a.timeline, b.timeline
        assert [(s.k0, s.n, s.leg) for s in ta.swings] == [(s.k0, s.n, s.leg) for s in tb.swings]
        for sa, sb in zip(ta.swings, tb.swings):
            assert all(np.array_equal(getattr(sa, f), getattr(sb, f)) for f in _POINTS)
        assert np.array_equal(ta.p_world_ankle_static, tb.p_world_ankle_static)
        assert np.array_equal(ta.zmp_knots, tb.zmp_knots)
    return raised


_POINTS = ("p_from", "p_to", "p_support")


def test_the_compiled_replan_walk_moves_the_walk_as_the_numpy_one(plans, monkeypatch):
    import antislip.replanner as rp

    p = plans[1]
    calls = _bench_calls(p, 30, np.random.default_rng(3), "moved")
    got, want = [], []
    for fast, out in ((True, got), (False, want)):
        monkeypatch.setattr(rp, "_FAST", fast)
        for t, state, fh in calls:
            try:
                out.append(rp.replan_walk(p, t, state, fh, None, 3.0, clip_zmp=True))
            except AntislipError as exc:
                out.append(exc)
    assert sum(isinstance(a, rp.Replanned) for a in got) > 5
    for a, b in zip(got, want):
        if isinstance(b, AntislipError):
            assert type(a) is type(b) and str(a) == str(b)
            continue
        assert a.k == b.k and np.max(np.abs(a.plan.com - b.plan.com)) <= 1e-9
        ta, tb = a.timeline, b.timeline
        for sa, sb in zip(ta.swings, tb.swings, strict=True):
            assert all(np.array_equal(getattr(sa, f), getattr(sb, f)) for f in _POINTS)
        assert np.array_equal(ta.p_world_ankle_static, tb.p_world_ankle_static)
        assert np.array_equal(ta.zmp_knots, tb.zmp_knots)


def test_a_replan_keeps_its_arrays_through_the_next(plans):
    """The compiled path reuses its scratch buffers from call to call: nothing it returns
    may be one of them."""
    p = plans[1]
    calls = _bench_calls(p, 12, np.random.default_rng(11), "moved")
    kept = []
    for t, state, fh in calls:
        f = _replan_or_error(p, t, state, fh, horizon=2)
        if not isinstance(f, AntislipError):
            kept.append((f, {n: getattr(f, n).copy() for n in SERIES}))
    assert len(kept) > 3
    for f, arrays in kept:
        for name, a in arrays.items():
            assert np.array_equal(getattr(f, name), a), name


def test_the_compiled_replan_names_a_foothold_out_of_reach_as_the_numpy_one(plans, monkeypatch):
    """Footholds moved ever farther (the quartic swing: no yaw limit stops them first): the
    knee's margin, then the leg's reach, the same errors as the numpy rounds'."""
    p = plans[3]
    sw = p.timeline.swings
    k = sw[2].k0 + sw[2].n
    nxt = sw[3]
    out = 1.0 if nxt.leg == 0 else -1.0
    state = CoMState(p.com[k, :2], p.com_vel[k, :2])
    calls = [
        (float(p.t[k]), state, [[nxt.p_to[0] + dx, nxt.p_to[1] + out * dy]])
        for dy in (0.1,)
        for dx in [0.0, 0.04, *np.linspace(0.07, 0.08, 11), 0.1, 0.3]
    ]
    _compare_fast_and_plain(p, calls, {"horizon": 2}, monkeypatch)
    errors = {type(_replan_or_error(p, *c, horizon=2)).__name__ for c in calls}
    limits = {getattr(_replan_or_error(p, *c, horizon=2), "limit", "") for c in calls}
    assert "UnreachablePose" in errors and any("knee" in s for s in limits), (errors, limits)


@pytest.mark.parametrize("src", ("examples/romeo.yaml", "examples/g1.yaml"))
def test_the_compiled_rounds_replan_a_described_robot_as_the_numpy_ones(src, monkeypatch):
    p = plan(load_config(ROOT / src), case=1)
    rng = np.random.default_rng(2)
    calls = _bench_calls(p, 40, rng, "perturbed") + _bench_calls(p, 30, rng, "moved")
    assert _compare_fast_and_plain(p, calls, {"horizon": 2}, monkeypatch) > 0


def test_a_turning_plan_is_refused_by_name():
    """The replanner corrects straight walks only; a turning plan gets one named error."""
    from antislip import ConfigError, load_config, plan
    from antislip.replanner import CoMState, replan

    p = plan(load_config(None).with_overrides({"gait.turn_per_step": 0.2, "gait.steps": 2,
                                               "gait.step_width": 0.25}), 1)  # fmt: skip
    k = p.timeline.swings[0].k0 + 10
    with pytest.raises(ConfigError, match="gait.turn_per_step"):
        replan(p, float(p.t[k]), CoMState(p.com[k, :2], p.com_vel[k, :2]))
    # the same reason, without raising, for whoever must decide whether to replan (the
    # stabilizer's step adjustment), and none for a straight walk
    from antislip.replanner import replan_refusal

    assert replan_refusal(p).key == "gait.turn_per_step"
    assert replan_refusal(plan(load_config(None), 1)) is None
