"""The whole planning pipeline: the issue's acceptance figures, each able to fail."""

import re
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from antislip import InfeasibleGait, UnreachablePose, load_config, plan
from antislip.footsteps import DOUBLE
from antislip.kinematics import leg_fk

FRICTION_TOL = 1e-9  # N*m: floating-point slack on |M_z| <= T_fcri
ZMP_RMS_TARGET = 0.005  # m, single support, Cases 1 and 3
PREVIEW_TARGET = 0.005  # m, Case 2 (continuous reference)


@pytest.fixture(scope="module")
def plans():
    cfg = load_config()
    return {c: plan(cfg, case=c) for c in (1, 2, 3, 4)}


def test_arrays_have_the_documented_shapes(plans):
    p = plans[1]
    n = p.t.size
    a = p.arrays()
    for k, shape in [
        ("com", (n, 3)),
        ("zmp_ref", (n, 2)),
        ("zmp_pend_ref", (n, 2)),
        ("zmp_model", (n, 2)),
        ("ankle_left", (n, 3)),
        ("ankle_right", (n, 3)),
        ("support", (n,)),
        ("mz_required", (n,)),
        ("t_fcri", (n,)),
        ("q", (n, 12)),
    ]:
        assert a[k].shape == shape, k
    assert len(a["joint_names"]) == 12
    np.testing.assert_allclose(np.diff(p.t), 0.001)


def test_case1_yaw_moment_never_exceeds_t_fcri(plans):
    p = plans[1]
    assert np.all(np.abs(p.mz_required) <= p.t_fcri + FRICTION_TOL)
    ss = p.support != DOUBLE
    assert np.max(np.abs(p.mz_required[ss]) / p.t_fcri[ss]) > 0.99  # the limit is used


def test_case3_quartic_swing_exceeds_the_limit(plans):
    ratio = plans[3].summary["mz_ratio_max"]
    assert 1.25 < ratio < 1.6  # NOTES.md: ~6D/T² vs 4D/T²
    assert plans[4].summary["mz_ratio_max"] == pytest.approx(1.45, abs=0.05)


def test_compensated_cases_follow_the_reference(plans):
    for c in (1, 3):
        s = plans[c].summary
        assert max(s["zmp_model_err_rms_m"]) < ZMP_RMS_TARGET, c
        assert max(s["zmp_model_err_max_m"]) < 2 * ZMP_RMS_TARGET, c


def test_uncompensated_cases_visibly_do_not(plans):
    for c in (2, 4):
        s = plans[c].summary
        assert s["zmp_model_err_rms_m"][0] > 0.05, c  # tens of mm: the swing leg's effect
        assert s["zmp_model_err_max_m"][1] > 0.02, c


def test_preview_tracking_of_the_continuous_reference(plans):
    assert max(plans[2].summary["preview_err_max_m"]) < PREVIEW_TARGET
    # the compensated reference jumps where the swing acceleration switches; still small
    assert max(plans[1].summary["preview_err_max_m"]) < 2 * PREVIEW_TARGET


def test_swings_land_exactly_on_the_footholds(plans):
    p = plans[1]
    for sw in p.timeline.swings:
        ank = p.ankle_left if sw.leg == 0 else p.ankle_right
        k1 = sw.k0 + sw.n
        np.testing.assert_allclose(ank[k1], sw.p_to, atol=1e-15)
        np.testing.assert_allclose(ank[k1 - 1], sw.p_to, atol=2e-5)  # arrives at rest
        assert np.all(np.diff(ank[sw.k0 : k1 + 1, 0]) >= -1e-15)
    assert np.all(np.abs(p.com_vel[-1]) < 5e-3)  # comes to rest over the final ZMP
    np.testing.assert_allclose(p.com[-1, :2], p.zmp_ref[-1], atol=2e-3)


def test_joint_angles_reproduce_the_ankles_by_fk(plans):
    p = plans[1]
    g = p.config.robot.geometry
    for leg, sign, ank in ((0, 1.0, p.ankle_left), (1, -1.0, p.ankle_right)):
        hip = p.pelvis + [0.0, sign * g.hip_width / 2, 0.0]
        fk = leg_fk(p.q[:, 6 * leg : 6 * leg + 6], hip, np.eye(3), g.thigh_length, g.shank_length)
        np.testing.assert_allclose(fk["p_world_ankle"], ank, atol=1e-9)
        np.testing.assert_allclose(
            fk["R_world_foot"], np.broadcast_to(np.eye(3), fk["R_world_foot"].shape), atol=1e-9
        )


def test_mz_pend_is_used_and_small(plans):
    s = plans[1].summary
    assert 0.5 < s["mz_pend_max_nm"] < 10.0  # "a few N·m" (NOTES.md)
    assert s["mpend_last_change_nm"] < plans[1].config.planner.mpend_tol


def test_deterministic():
    cfg = load_config(overrides={"gait.steps": 2})
    a, b = plan(cfg, 1), plan(cfg, 1)
    for k, v in a.arrays().items():
        np.testing.assert_array_equal(v, b.arrays()[k])


def test_distributed_preset_plans():
    p = plan(load_config(overrides={"robot.mass_distribution": "distributed"}), case=1)
    assert p.summary["mz_ratio_max"] <= 1.0 + FRICTION_TOL


def test_unreachable_step_names_time_and_distance():
    cfg = load_config(overrides={"gait.step_length": 0.8, "gait.cycle": 1.2})
    with pytest.raises(UnreachablePose) as ei:
        plan(cfg, case=3)
    assert ei.value.t_s > 1.8 and ei.value.distance_short_m > 0


@settings(max_examples=12, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    step=st.floats(0.2, 0.45),
    width=st.floats(0.14, 0.24),
    mu=st.floats(0.3, 0.7),
    shank=st.floats(4.0, 14.0),
    height=st.floats(0.0, 0.06),
    landing=st.sampled_from([0.0, 0.03]),
)
def test_property_fastest_friction_plan_keeps_the_limit(step, width, mu, shank, height, landing):
    """For any robot / floor, the friction-constrained plan at its minimum cycle keeps
    |M_z^pend + M_z^swg| ≤ T_fcri at every sample."""
    cfg = load_config(
        overrides={
            "gait.step_length": step,
            "gait.step_width": width,
            "ground.mu_design": mu,
            "ground.mu_static": 0.8,
            "robot.mass.shank_foot": shank,
            "gait.step_height": height,
            "gait.landing_time": landing if height >= 0.005 else 0.0,
            "gait.cycle": "min",
            "gait.steps": 3,
            "robot.geometry.hip_width": width,
        }
    )
    try:
        p = plan(cfg, case=1)
    except InfeasibleGait:
        return  # allowed: reported, not silently violated
    assert np.all(np.abs(p.mz_required) <= p.t_fcri + FRICTION_TOL)


def test_landing_phase_holds_the_foothold_and_descends_at_rest(plans):
    """The forward motion ends landing_time before touch-down; the foot then stands over its
    foothold, comes straight down from the clearance, and the yaw limit holds there too."""
    for case in (1, 3):
        p = plans[case]
        g = p.config.gait
        n_land = round(g.landing_time / p.dt)
        for sw in p.timeline.swings:
            ankle = p.ankle_left if sw.leg == 0 else p.ankle_right
            land = slice(sw.k0 + sw.n - n_land, sw.k0 + sw.n + 1)
            np.testing.assert_array_equal(ankle[land, 0], sw.p_to[0])
            z = ankle[land, 2] - sw.p_to[2]
            assert z[0] == pytest.approx(g.landing_clearance) and z[-1] == 0.0
            assert np.all(np.diff(z) <= 1e-15)
            acc = p.ankle_acc_left if sw.leg == 0 else p.ankle_acc_right
            assert np.all(acc[land, 0] == 0.0)
    p = plans[1]
    assert np.all(np.abs(p.mz_required) <= p.t_fcri + FRICTION_TOL)


def test_planning_never_imports_mujoco():
    import subprocess
    import sys

    code = (
        "import sys, antislip\n"
        "antislip.plan(antislip.load_config(overrides={'gait.steps': 1}), case=1)\n"
        "assert 'mujoco' not in sys.modules, 'planning imported mujoco'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True)


def test_a_joint_out_of_its_range_is_an_infeasible_gait_naming_the_joint():
    cfg = load_config(
        overrides={"gait.steps": 2, "robot.actuators.position_limit_rad.knee": [0.8, 2.4]}
    )
    with pytest.raises(
        InfeasibleGait, match=r"position_limit_rad\.knee \(\w+_knee\).*limit 0\.8 rad"
    ):
        plan(cfg, 1)


def test_a_riccati_failure_is_a_config_error_naming_the_weights(monkeypatch):
    """The preview gains' DARE without a stabilising solution (q_e / r or the CoM height far
    out) becomes a ConfigError naming planner.r, never a LinAlgError."""
    from antislip import ConfigError, planner

    def no_solution(*args, **kwargs):
        raise np.linalg.LinAlgError("eigenvalues too close to the unit circle")

    monkeypatch.setattr(planner, "preview_gains", no_solution)
    cfg = load_config(overrides={"gait.steps": 1, "gait.cycle": 0.7})
    with pytest.raises(ConfigError, match="planner.r") as ei:
        plan(cfg, case=1)
    assert "Riccati" in str(ei.value) and "\n" not in str(ei.value)


@pytest.mark.slow
def test_a_1000_stride_walk_plans_within_the_cap():
    """The cap keeps a real long walk: 1000 strides (9.5 minutes) plan, every sample within the
    friction limit."""
    cfg = load_config(overrides={"gait.steps": 1000, "gait.cycle": 0.5667})
    p = plan(cfg, case=1)
    assert p.t[-1] > 1000 * 0.5667
    assert np.all(np.abs(p.mz_required) <= p.t_fcri + FRICTION_TOL)


# The fast plan against today's plans. Two references: the plain fixed-point loop, still in
# the planner behind ``planner._FAST`` (always runs), and the planner as it was before the fast
# path (commit REFERENCE_COMMIT, checked out with ``git worktree`` and run in a subprocess;
# skipped without git or without that commit). The same plan to the fixed point's own
# tolerance, on every case and robot, and the friction limit at every sample.
FAST_COM_TOL = 1e-5  # m, CoM (M_z: planner.mpend_tol)
REFERENCE_COMMIT = "6f28863c537f8f5585620f3af7c520cf1887a81b"  # the planner before the fast path
ROOT = Path(__file__).resolve().parents[1]
ROBOTS = {"table1": None, "romeo": "examples/romeo.yaml", "g1": "examples/g1.yaml"}
FIELDS = ("com", "mz_required", "mz_pend", "t_fcri", "q")
_PLAN_ALL = """
import json, sys
import numpy as np
from antislip import AntislipError, load_config, plan
src, out = (None if sys.argv[1] == "-" else sys.argv[1]), sys.argv[2]
base = load_config(src)
cfg = base.with_overrides({"gait.cycle": plan(base, case=1).summary["cycle_s"]})
arrays, errors = {}, {}
for case in (1, 2, 3, 4):
    try:
        p = plan(cfg, case=case)
    except AntislipError as exc:
        errors[case] = str(exc)
        continue
    for k in sys.argv[3].split(","):
        arrays[f"{k}_{case}"] = getattr(p, k)
np.savez(out + ".npz", **arrays)
json.dump({"cycle_s": cfg.gait.cycle, "errors": errors}, open(out + ".json", "w"))
"""


def _plans_of(robot: str, out: Path, env: dict | None = None) -> tuple[dict, dict]:
    """Cases 1-4 at the robot's minimum cycle, planned in a subprocess by the ``antislip`` that
    ``env`` imports: (arrays by "field_case", {"cycle_s", "errors" by case})."""
    import json
    import subprocess
    import sys

    src = ROBOTS[robot]
    arg = "-" if src is None else str(ROOT / src)
    cmd = [sys.executable, "-c", _PLAN_ALL, arg, str(out), ",".join(FIELDS)]
    subprocess.run(cmd, check=True, env=env)
    with np.load(str(out) + ".npz") as z:
        arrays = dict(z)
    return arrays, json.loads(Path(str(out) + ".json").read_text())


def _assert_same_plans(robot: str, fast: tuple[dict, dict], ref: tuple[dict, dict], tol: float):
    (fa, fm), (ra, rm) = fast, ref
    assert fm["cycle_s"] == pytest.approx(rm["cycle_s"], abs=1e-12), robot
    assert fm["errors"] == rm["errors"], robot  # e.g. Romeo's Case 4 leaves an ankle's range
    for case in (1, 2, 3, 4):
        if str(case) in rm["errors"]:
            continue
        a = {k: fa[f"{k}_{case}"] for k in FIELDS}
        b = {k: ra[f"{k}_{case}"] for k in FIELDS}
        assert np.max(np.abs(a["com"] - b["com"])) <= FAST_COM_TOL, (robot, case)
        for k in ("mz_required", "mz_pend"):
            assert np.max(np.abs(a[k] - b[k])) <= tol, (robot, case, k)
        if case in (1, 2):  # the friction swing: |M_z| <= T_fcri at every sample
            assert np.all(np.abs(a["mz_required"]) <= a["t_fcri"] + FRICTION_TOL), (robot, case)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_fast_plan_equals_the_plain_fixed_point(robot, monkeypatch):
    import antislip.planner as planner

    src = ROBOTS[robot]
    base = load_config(None if src is None else ROOT / src)
    cfg = base.with_overrides({"gait.cycle": plan(base, case=1).summary["cycle_s"]})
    for case in (1, 2, 3, 4):
        with monkeypatch.context() as m:
            m.setattr(planner, "_FAST", False)
            try:
                ref = plan(cfg, case=case)
            except InfeasibleGait as exc:  # Romeo's Case 4 at Romeo's minimum cycle
                m.undo()
                with pytest.raises(InfeasibleGait, match=re.escape(str(exc))):
                    plan(cfg, case=case)
                continue
        fast = plan(cfg, case=case)
        assert np.max(np.abs(fast.com - ref.com)) <= FAST_COM_TOL, (robot, case)
        for k in ("mz_required", "mz_pend"):
            d = np.max(np.abs(getattr(fast, k) - getattr(ref, k)))
            assert d <= cfg.planner.mpend_tol, (robot, case, k)
        if case in (1, 2):
            assert np.all(np.abs(fast.mz_required) <= fast.t_fcri + FRICTION_TOL), (robot, case)
        assert fast.summary["mpend_iterations"] == ref.summary["mpend_iterations"]


@pytest.fixture(scope="module")
def reference_checkout(tmp_path_factory):
    """The source tree at REFERENCE_COMMIT (a detached ``git worktree``), removed afterwards."""
    import shutil
    import subprocess

    if shutil.which("git") is None or not (ROOT / ".git").exists():
        pytest.skip("not a git checkout")
    known = subprocess.run(
        ["git", "-C", str(ROOT), "cat-file", "-e", REFERENCE_COMMIT + "^{commit}"],
        capture_output=True,
    )
    if known.returncode != 0:
        pytest.skip(f"reference commit {REFERENCE_COMMIT[:7]} not in this clone")
    wt = tmp_path_factory.mktemp("reference") / "src-tree"
    subprocess.run(
        ["git", "-C", str(ROOT), "worktree", "add", "-q", "--detach", str(wt), REFERENCE_COMMIT],
        check=True,
    )
    yield wt
    subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(wt)], check=False)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_fast_plan_equals_the_plans_before_it(robot, reference_checkout, tmp_path):
    import os

    env = {**os.environ, "PYTHONPATH": str(reference_checkout / "src")}
    ref = _plans_of(robot, tmp_path / "ref", env)
    fast = _plans_of(robot, tmp_path / "fast", {**os.environ, "PYTHONPATH": str(ROOT / "src")})
    _assert_same_plans(robot, fast, ref, load_config().planner.mpend_tol)


@pytest.mark.parametrize("swing_x", ["friction", "quartic"])
def test_swing_tracks_into_an_earlier_rounds_arrays_equal_a_fresh_call(swing_x):
    """``_swing_tracks(..., into=...)`` (the fixed point's later rounds rewrite only the swings'
    x and ẍ) gives bit for bit the arrays of a fresh call for the same M_z^pend."""
    import antislip.planner as planner
    from antislip.friction import t_fcri
    from antislip.limits import sole_mean_radius

    base = load_config(overrides={"gait.swing_x": swing_x})
    p = plan(base)
    cfg, tl, r = p.config, p.timeline, p.config.robot
    rbar = sole_mean_radius(r.sole)
    lifts = planner._lift_tables(cfg, tl, rbar)
    g = cfg.planner.gravity
    tf_rest = float(t_fcri(cfg.ground.mu_design, r.m_pend, r.m_leg, r.m_leg, 0.0, rbar, g))
    rng = np.random.default_rng(0)
    mz_a = [rng.uniform(-1, 1, sw.n + 1) for sw in tl.swings]
    mz_b = [rng.uniform(-1, 1, sw.n + 1) for sw in tl.swings]
    margin = cfg.planner.mpend_tol
    first = planner._swing_tracks(cfg, tl, mz_a, tf_rest, lifts, margin)
    fresh = planner._swing_tracks(cfg, tl, mz_b, tf_rest, lifts, margin)
    into = planner._swing_tracks(cfg, tl, mz_b, tf_rest, lifts, margin, into=first[:3])
    assert into[0] is first[0] and into[1] is first[1]  # rewritten in place
    for a, b in zip(fresh[:3], into[:3]):
        assert np.array_equal(a, b)
    assert fresh[3] == into[3]
    with pytest.MonkeyPatch.context() as m:  # the compiled later round (planner._COMPILED) off
        m.setattr(planner, "_COMPILED", False)
        plain = planner._swing_tracks(cfg, tl, mz_a, tf_rest, lifts, margin, into=fresh[:3])
    again = planner._swing_tracks(cfg, tl, mz_a, tf_rest, lifts, margin, into=into[:3])
    for a, b in zip(plain[:3], again[:3]):
        assert np.array_equal(a, b)
    assert plain[3] == again[3]


# ------------------------------------------------------ planner.friction_model: limit_surface


@pytest.fixture(scope="module")
def coupled_plans():
    base = load_config(None)
    return plan(base, case=1), plan(
        base.with_overrides({"planner.friction_model": "limit_surface"}), case=1
    )


def test_the_coupled_limit_is_kept_and_only_removes_friction(coupled_plans):
    mo, p = coupled_plans
    # the closed-form floor (M_z^pend = 0) binds both at the default walk: the same cycle
    assert p.summary["cycle_s"] == mo.summary["cycle_s"]
    assert np.all(np.abs(p.mz_required) <= p.t_fcri + FRICTION_TOL)
    assert np.all(p.t_fcri <= mo.t_fcri + 1e-12)
    ss = p.support != DOUBLE
    rho = p.t_fcri[ss] / mo.t_fcri[ss]
    # the swing's bang phases load the sole: 4-9 % less yaw friction there, so the swing
    # accelerates for longer (its coast shrinks); the compensated pendulum cancels most of the
    # leg's tangential force (f_t ≈ 50 kg × −4 m/s² + 10 kg × 15 m/s²)
    assert 0.85 < np.median(rho) < 0.99
    coast = [sw["t_ac_s"] + sw["t_de_s"] for sw in p.summary["swings"]]
    coast0 = [sw["t_ac_s"] + sw["t_de_s"] for sw in mo.summary["swings"]]
    assert all(a > b for a, b in zip(coast, coast0))


def test_the_coupled_limit_is_that_of_the_plans_own_motion(coupled_plans):
    # recomputed per sample with the slow reference (pressure_loads + yaw_limit) from the
    # returned plan: tangential force from its accelerations, CoP its three-mass ZMP
    from antislip import limit_surface as ls

    mo, p = coupled_plans
    cfg = p.config
    r, mu = cfg.robot, cfg.ground.mu_design
    q = ls.sole_quadrature(r.sole.length, r.sole.width)
    rbar = mo.limits.rbar_m
    for sw in p.timeline.swings[1:4]:
        acc = (p.ankle_acc_left, p.ankle_acc_right)[sw.leg]
        for k in range(sw.k0, sw.k0 + sw.n, 37):
            normal = mo.t_fcri[k] / (mu * rbar)
            f = (r.m_pend * p.com_acc[k, :2] + r.m_leg * acc[k, :2]) / (mu * normal)
            cop = p.zmp_three_mass[k] - sw.p_support[:2]
            loads = ls.pressure_loads(q.points, q.weights, 1.0, "linear", cop)
            y = ls.yaw_limit(q.points, loads, 1.0, f[None, :])
            rho = min(y.tau_max_nm[0], -y.tau_min_nm[0]) / q.tau0_m
            assert p.t_fcri[k] == pytest.approx(mo.t_fcri[k] * rho, rel=1e-9), (sw.leg, k)


def test_the_coupled_limit_refuses_the_uncompensated_walk_at_the_default_cycle():
    # without the compensation the leg's tangential force reaches the sole (ρ ~ 0.5): the
    # friction swing no longer fits the cycle the moment-only limit allows
    cfg = load_config(None).with_overrides(
        {"planner.friction_model": "limit_surface", "gait.cycle": 0.51 / 0.9}
    )
    plan(cfg, case=1)  # compensated: fits
    with pytest.raises(InfeasibleGait, match="yaw friction"):
        plan(cfg, case=2)


@pytest.mark.slow
def test_the_readme_coupled_minimum_cycle_of_the_uncompensated_walk():
    from antislip.cycle import min_slip_free_cycle

    cfg = load_config(None).with_overrides(
        {"planner.friction_model": "limit_surface", "gait.zmp_compensation": False}
    )
    found = min_slip_free_cycle(cfg, swing_x="friction")
    assert found.cycle_s == pytest.approx(0.79, abs=1e-9)  # moment-only: 0.5667 s


COMPILED_TOL = 1e-12  # rad, m: a compiled path against the numpy one it replaced


@pytest.mark.parametrize(
    "overrides",
    [{}, {"robot.mass_distribution": "distributed"}, {"robot.waist_yaw": True}],
    ids=["lumped", "distributed", "waist"],
)
def test_compiled_leg_ik_equals_leg_ik(overrides, monkeypatch):
    """``planner._COMPILED`` (the straight walk's IK, its arithmetic compiled) against
    :func:`antislip.kinematics.leg_ik` in chunks: the same pelvis and joint angles."""
    import antislip.planner as planner

    p = plan(load_config(overrides={"gait.steps": 3, **overrides}), case=1)
    pos = np.stack([p.ankle_left, p.ankle_right])
    monkeypatch.setattr(planner, "_COMPILED", False)
    ref = planner._hip_and_joints(p.config, p.timeline, p.com, pos)
    monkeypatch.setattr(planner, "_COMPILED", True)
    got = planner._hip_and_joints(p.config, p.timeline, p.com, pos)
    for a, b in zip(got, ref):
        np.testing.assert_allclose(a, b, rtol=0.0, atol=COMPILED_TOL)
    np.testing.assert_allclose(p.q, got[1], rtol=0.0, atol=COMPILED_TOL)


@pytest.mark.parametrize("robot", sorted(ROBOTS))
def test_compiled_plan_equals_the_numpy_plan(robot, monkeypatch):
    """``planner._COMPILED`` off and on (the IK, the three-mass ZMP, the hip distance): the
    same plan, every array and the summary's numbers."""
    import antislip.planner as planner

    src = ROBOTS[robot]
    cfg = load_config(None if src is None else ROOT / src, overrides={"gait.steps": 3})
    monkeypatch.setattr(planner, "_COMPILED", False)
    ref = plan(cfg, case=1)
    monkeypatch.setattr(planner, "_COMPILED", True)
    got = plan(cfg, case=1)
    for k in ("com", "q", "pelvis", "zmp_three_mass", "zmp_model", "mz_required"):
        np.testing.assert_allclose(getattr(got, k), getattr(ref, k), rtol=0.0, atol=COMPILED_TOL)
    for k in ("leg_extension_max", "zmp_three_mass_err_max_m", "knee_min_rad"):
        np.testing.assert_allclose(got.summary[k], ref.summary[k], rtol=0.0, atol=COMPILED_TOL)


def test_the_rounds_yaw_moment_is_the_whole_body_moments_z_to_the_bit():
    """The multibody rounds read only M_z about the support point (``_yaw_about``): the same
    arithmetic as ``WholeBody.moment_about``'s cross product, so the same values."""
    from antislip.multibody import whole_body
    from antislip.planner import _support_point, _yaw_about

    cfg = load_config(overrides={"gait.cycle": 0.7})
    p = plan(cfg, case=1)
    wb = whole_body(cfg, p.pelvis, p.q, p.dt)
    o = _support_point(p.timeline, np.stack([p.ankle_left, p.ankle_right]))
    assert np.array_equal(_yaw_about(wb, o), wb.moment_about(o)[:, 2])
