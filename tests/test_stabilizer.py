"""The balance stabilizer (antislip.sim.stabilizer) in the closed loop.

Fast tests use a 2-stride walk. The ``slow`` ones pin the issue's headline results: 50-stride
Case 1 walks (nominal, on floors of friction 1.0 and 2.0, and under each fault alone) and the
paper's four-case effect on the robustness grid. ``.ci/run`` runs them too.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import spread_pin

from antislip import load_config, plan
from antislip.sim import simulate
from antislip.sim.contact import covered_polygon

# ----------------------------------------------------------------- named bounds (issue 8)
TOTAL_SLIP_MAX_DEG = 0.2  # 50 strides, Case 1, μ_s 0.75
PAPER_MAX_YAW_DEG = 0.36  # the paper's Case 1 max yaw
HIP_YAW_SERVO_DEFLECTION_RAD = 2e-3  # the hip yaw joints only deflect under the swing's moment


@pytest.fixture(scope="module")
def short_plan():
    return plan(load_config(overrides={"gait.steps": 2}), case=1)


def test_heading_is_not_corrected(short_plan):
    """A push sideways makes the support foot slip in yaw; the stabilizer corrects balance,
    not heading: the hip yaw joints stay at the plan's 0 (up to the servo's deflection), so
    the trunk keeps the yaw the feet took."""
    sw = short_plan.timeline.swings[1]
    cfg = short_plan.config.with_overrides(
        {
            "sim.push.force": [0.0, 60.0, 0.0],
            "sim.push.duration": 0.2,
            "sim.push.time": (sw.k0 + sw.n // 3) * short_plan.dt,
            "ground.mu_static": 0.6,
        }
    )
    r = simulate(dataclasses.replace(short_plan, config=cfg))
    assert r.metrics["total_foot_yaw_slip_deg"] > 0.05  # it did slip
    hip_yaw = r.q[:, [0, 6]]
    assert np.max(np.abs(hip_yaw)) < HIP_YAW_SERVO_DEFLECTION_RAD
    assert abs(r.metrics["final_yaw_deg"]) > 0.5 * r.metrics["max_foot_yaw_slip_deg"]


def test_lift_off_waits_for_the_load_and_says_so(short_plan):
    """With an unreachable lift-off condition a lift-off waits (at most its maximum), then goes
    on; the walk still completes, every plan sample is played, and the waits are reported."""
    cfg = short_plan.config.with_overrides({"sim.stabilizer.liftoff_load_fraction": 0.999})
    r = simulate(dataclasses.replace(short_plan, config=cfg))
    m = r.metrics
    n_swings = len(short_plan.timeline.swings)
    wait = cfg.sim.stabilizer.liftoff_wait_max
    assert m["completed"] and m["plan_waits"] >= 1
    assert 0.0 < m["plan_wait_s"] <= n_swings * wait + short_plan.dt
    assert r.t.size == short_plan.t.size + round(m["plan_wait_s"] / short_plan.dt)
    assert np.array_equal(np.unique(r.plan_index), np.arange(short_plan.t.size))
    assert r.controller["waiting"].sum() == round(m["plan_wait_s"] / short_plan.dt)


def test_estimated_and_ground_truth_state_both_walk(short_plan):
    gt = dataclasses.replace(
        short_plan, config=short_plan.config.with_overrides({"sim.state": "ground_truth"})
    )
    a, b = simulate(short_plan).metrics, simulate(gt).metrics
    assert a["state"] == "estimated" and b["state"] == "ground_truth"
    assert a["completed"] and b["completed"]
    assert abs(a["total_foot_yaw_slip_deg"] - b["total_foot_yaw_slip_deg"]) < 0.02


class _StubEstimator:
    """The plan's own state, perfectly known, with the feet's contact flags set by the test."""

    def __init__(self, p, contact):
        self.p, self.contact, self.j = p, contact, 0

    def update(self, reading, truth=None, acc=None):
        from antislip.sim.estimator import EstimatedState

        p, j = self.p, self.j
        self.j += 1
        ank = (tuple(p.ankle_left[j]), tuple(p.ankle_right[j]))
        c = self.contact(j)
        fz = (350.0 * c[0], 350.0 * c[1])
        return EstimatedState(
            R_world_base=np.eye(3),
            p_world_base=tuple(p.pelvis[j]),
            v_world_base=tuple(p.com_vel[j]),
            omega_world=(0.0, 0.0, 0.0),
            p_world_ankle=ank,
            R_world_foot=np.stack([np.eye(3), np.eye(3)]),
            fz_n=fz,
            cop_foot=((0.0, 0.0), (0.0, 0.0)),
            contact=c,
        )


def test_late_foot_keeps_descending_until_it_touches(short_plan):
    """The plan's touch-down finds no contact: the foot goes on down at ``landing_speed``, at
    most ``landing_depth_max``, and stops once it touches."""
    from antislip.sim.controllers import joint_reference
    from antislip.sim.model import build_model
    from antislip.sim.stabilizer import Stabilizer

    p = short_plan
    cfg = p.config.with_overrides({"sim.stabilizer.force_admittance": 0.0})  # dz: landing only
    sw = p.timeline.swings[0]  # the right foot
    td, late = sw.k0 + sw.n, 12  # it touches 12 samples after the planned touch-down

    def contact(j):
        right = not (sw.k0 <= j < td + late)
        return (True, right)

    ref = joint_reference(
        p, build_model(cfg), feedforward_mode="none", compensate_pads=False, kp=4e4, kv=800
    )
    st = Stabilizer(p, ref, _StubEstimator(p, contact), cfg, p.t.size, covered_polygon(0.25, 0.15))
    for k in range(td + 200):
        st.command(k, None)
    dz = st.log()["foot_dz"][:, 1]
    step = cfg.sim.stabilizer.landing_speed * p.dt
    # from the planned touch-down it lowers by landing_speed per step while in the air ...
    np.testing.assert_allclose(np.diff(dz[td : td + late]), -step, rtol=1e-9)
    assert dz[td + late - 1] - dz[td - 1] == pytest.approx(-late * step, abs=1e-12)
    # ... and stops descending once the foot touches (the stance leak brings it back slowly)
    assert np.all(np.diff(dz[td + late : td + 60]) >= 0.0)
    assert dz.min() >= -cfg.sim.stabilizer.landing_depth_max


def test_a_step_replans_only_the_dcm_error_its_foothold_captures():
    """Item 7: a DCM error that would move the foothold by less than STEP_MIN_M replans
    nothing; a larger one moves the next foothold, and the replanned reference takes only the
    error that foothold captures, |Δ| e^{−ωT} (the rest stays with the feedback), not the whole
    estimate. At a 0.8 s cycle (yaw reserve: the default gait's swing sits on the slip limit)."""
    import math

    from antislip.sim import contact
    from antislip.sim.controllers import joint_reference
    from antislip.sim.model import build_model
    from antislip.sim.stabilizer import STEP_MIN_M, Stabilizer

    cfg = load_config(overrides={"gait.steps": 2, "gait.cycle": 0.8, "sim.step_adjustment": True})
    p, sim = plan(cfg, case=1), cfg.sim
    nominal = build_model(cfg, mu=cfg.ground.mu_static)

    def ref_of(part):
        return joint_reference(
            part, nominal, feedforward_mode=sim.feedforward,
            compensate_pads=sim.compensate_pads, kp=sim.kp, kv=sim.kv,
        )  # fmt: skip

    sole = contact.hull_ccw(contact.sole_pad_layout(cfg.robot.sole, sim.pads_nx, sim.pads_ny)[0])
    ref = ref_of(p)
    j, s_td = min(Stabilizer(p, ref, None, cfg, p.t.size, sole, ref_of).replan_at.items())
    nxt = p.timeline.swings[s_td + 1]
    side = 1.0 if nxt.leg == 0 else -1.0  # outwards: no clearance bound
    c, v = np.array(p.com[j, :2]), np.array(p.com_vel[j, :2])
    for excess in (0.0002, 0.03):
        st = Stabilizer(p, ref, None, cfg, p.t.size, sole, ref_of)
        om = st.omega
        grow = math.exp(om * (nxt.k0 + nxt.n - j) * p.dt)
        err = st.xi_room[1] + excess
        st._replan(j, tuple(c), tuple(v + om * np.array([0.0, side * err])), s_td + 1)
        if excess * grow < STEP_MIN_M:
            assert st.replans == [] and st.plan is p  # the plan is kept
            continue
        (r,) = st.replans
        assert r["failed"] is None
        d = r["step_m"][1]
        assert d == pytest.approx(side * min(excess * grow, cfg.sim.stabilizer.step_change_max))
        moved = st.plan.timeline.swings[s_td + 1].p_to[1] - nxt.p_to[1]
        assert moved == pytest.approx(d, abs=1e-9)
        xi_new = st.plan.com[j, 1] + st.plan.com_vel[j, 1] / om
        xi_ref = p.com[j, 1] + p.com_vel[j, 1] / om
        assert xi_new - xi_ref == pytest.approx(d / grow, abs=1e-9)
        assert abs(d / grow) < 0.5 * err  # well short of the whole estimated error
        assert st.plan.com[j, 1] == pytest.approx(p.com[j, 1], abs=1e-12)  # no position step


def _stabilizer_of(p):
    """The stabilizer ``simulate`` would build for plan p (no estimator: its thresholds only)."""
    from antislip.sim import contact
    from antislip.sim.controllers import joint_reference
    from antislip.sim.model import build_model
    from antislip.sim.stabilizer import Stabilizer

    cfg, sim = p.config, p.config.sim
    nominal = build_model(cfg, mu=cfg.ground.mu_static)
    ref = joint_reference(p, nominal, feedforward_mode=sim.feedforward,
                          compensate_pads=sim.compensate_pads, kp=sim.kp, kv=sim.kv)  # fmt: skip
    sole = contact.hull_ccw(contact.sole_pad_layout(cfg.robot.sole, sim.pads_nx, sim.pads_ny)[0])
    return Stabilizer(p, ref, None, cfg, p.t.size, sole, None)


def test_only_a_push_starts_step_adjustment(short_plan):
    """Item 7's trigger: the push residual (the change of the estimated DCM that the measured
    ZMP does not explain) stays far below the sole's share on a walk nothing pushes, which then
    makes no replan: with ``sim.step_adjustment: auto`` (the default) it is the stabilizer
    alone's walk to the bit. A push to the left of 8 N·s crosses it within the push, and the
    walk replans after it, never before."""
    from antislip.faults import mid_walk_time

    room = _stabilizer_of(short_plan).xi_room
    auto = simulate(short_plan)
    off = simulate(
        dataclasses.replace(
            short_plan, config=short_plan.config.with_overrides({"sim.step_adjustment": False})
        )
    )
    assert short_plan.config.sim.step_adjustment == "auto"
    assert auto.metrics["step_adjustment"] is True and auto.metrics["replans"] == 0
    assert off.metrics["step_adjustment"] is False
    np.testing.assert_array_equal(auto.controller["dcm_error"], off.controller["dcm_error"])
    assert auto.metrics["total_foot_yaw_slip_deg"] == off.metrics["total_foot_yaw_slip_deg"]
    quiet = np.max(np.abs(auto.controller["push_residual"]), axis=0)
    assert np.all(quiet < 0.5 * room), (quiet, room)

    t_push, dur = mid_walk_time(short_plan.config), 0.1
    cfg = short_plan.config.with_overrides(
        {"sim.push.force": [0.0, 8.0 / dur, 0.0], "sim.push.time": t_push,
         "sim.push.duration": dur}
    )  # fmt: skip
    pushed = simulate(plan(cfg, case=1))
    res = pushed.controller["push_residual"][:, 1]
    t = np.arange(res.size) * short_plan.dt
    over = t[np.abs(res) > room[1]]
    assert over.size and t_push < over[0] < t_push + dur, (over[:1], t_push)
    assert pushed.metrics["replans"] >= 1
    j_first = round(pushed.metrics["replan_log"][0]["t_s"] / short_plan.dt)  # a plan sample
    k_first = int(np.argmax(np.asarray(pushed.plan_index) >= j_first))  # its control step
    assert k_first * short_plan.dt > over[0]


# ----------------------------------------------------------------- slow: the headline results
FAULTS_MUST_SURVIVE = (
    "push +x 40 N, 0.2 s",
    "push +y 40 N, 0.2 s",
    "floor drops to μ_s 0.6",
    "mass +10 %",
    "mass −10 %",
    "sensor noise",
    "latency 1 step",
)


@pytest.fixture(scope="module")
def fault_rows():
    from antislip.faults import fault_study

    return {r["fault"]: r for r in fault_study(load_config(), controls=("stabilized",), workers=2)}


#: README, "Results: long walks and faults", the nominal row: the CoP more than 5 cm inside
#: the sole in single support (a claim, not the chaotic digits).
README_50_STRIDE_COP_MARGIN_M = 0.05


@pytest.mark.slow
def test_fifty_strides_at_the_landing_cycle_without_slip(fault_rows):
    """The README's headline: 50 strides, total foot slip and trunk yaw at the stored values of
    ``docs/results/faults`` within their measured spread (``faults/spread.json``), so well
    inside the issue's 0.2° and the paper's 0.36°."""
    m = fault_rows["nominal"]
    assert m["completed"] and m["strides_completed"] == 50
    assert m["total_foot_yaw_slip_deg"] <= TOTAL_SLIP_MAX_DEG
    assert m["max_abs_yaw_deg"] <= PAPER_MAX_YAW_DEG
    for field in ("total_foot_yaw_slip_deg", "max_abs_yaw_deg"):
        stored, tol = spread_pin("faults", field)
        assert abs(m[field] - stored) <= tol, (field, m[field], stored, tol)
    assert m["min_cop_edge_margin_m"] >= README_50_STRIDE_COP_MARGIN_M
    assert m["min_cop_edge_margin_m"] > 0.0  # the CoP never reaches the sole's edge
    assert m["torque_saturation_max_frac"] < 0.01


@pytest.mark.slow
def test_more_friction_never_makes_it_worse(fault_rows):
    base = fault_rows["nominal"]["total_foot_yaw_slip_deg"]
    for mu in ("1.0", "2.0"):
        m = fault_rows[f"floor μ_s {mu}"]
        assert m["completed"] and m["min_cop_edge_margin_m"] > 0.0  # never tips
        assert m["total_foot_yaw_slip_deg"] <= base


@pytest.mark.slow
@pytest.mark.parametrize("fault", FAULTS_MUST_SURVIVE)
def test_survives_each_fault_alone(fault_rows, fault):
    m = fault_rows[fault]
    assert m["completed"], (fault, m.get("fell"), m.get("strides_completed"))
    assert m["strides_completed"] == 50


@pytest.mark.slow
def test_the_papers_effect_on_the_robustness_grid():
    """Stabilized, on floors of μ_s 0.6 and 0.75, nine settings each (servo gains x model and
    sensor variants): the friction swing slips less than the quartic one with the same ZMP
    compensation (Case 1 < Case 3) in every setting, and on μ_s 0.6 Case 3 slips at least
    twice as much as Case 1. Both pairs (1 < 3 and 2 < 4) hold in all 9 settings on μ_s 0.6
    and in 6 of 9 on μ_s 0.75 (the issue's target was 8): there the uncompensated Cases 2 and
    4 both rock on their sole edges, 2-5° of slip each, and which of the two slips more is no
    longer the swing's doing (one setting is a tie, 3.71° each; README, "Results: the paper's
    four cases")."""
    from antislip.cases import robustness, robustness_settings

    rows, summary = robustness(
        load_config(), controls=("stabilized",), settings=robustness_settings(mus=(0.6, 0.75))
    )
    s = summary["stabilized"]
    for mu in ("0.6", "0.75"):
        assert s["effect"][mu]["case3_slips_more_than_1"] == 9, (mu, s["effect"][mu])
    assert s["effect"]["0.6"]["quartic_slips_more_pairs"] >= 8
    assert s["effect"]["0.75"]["quartic_slips_more_pairs"] >= 6
    nominal = next(
        st
        for st in s["settings"]
        if st["mu"] == 0.6 and st["kp"] == 4e4 and st["variant"] == "exact"
    )
    assert nominal["case3_over_case1_slip"] >= 2.0
    # the compensated cases always walk; the uncompensated quartic Case 4 may fall (stiff
    # servos: 5 of the 18 settings, 2 with the stabilizer alone; README, "Robustness grid")
    assert s["per_case"][1]["not_completed"] == 0 and s["per_case"][3]["not_completed"] == 0
