"""The simulation loop and its result (antislip.sim.simulation), in open and closed loop.

One short walk (2 strides + closing step, case 1, ~6 s of simulated time) is simulated once per
loop and module and shared; each extra simulation costs ~1 s. The long walks and the faults
that pin the closed loop's headline results are in tests/test_stabilizer.py.
"""

from __future__ import annotations

import dataclasses
import importlib
import json

import numpy as np
import pytest
from conftest import spread_pin

from antislip.config import load_config
from antislip.footsteps import DOUBLE
from antislip.planner import plan
from antislip.sim import SimResult, simulate
from antislip.sim.metrics import LOAD_FRACTION
from antislip.sim.simulation import ARRAY_NAMES, METRIC_KEYS

sim_mod = importlib.import_module("antislip.sim.simulation")

# ----------------------------------------------------------------- named tolerances
# the 2-stride walk: (max |yaw|, total foot slip) bounds, deg. Pure position servos sag ~2 mm
# and land early: 0.4° / 0.6°; the stabilizer (feed-forward + feedback): ~0.01° / ~0.005°.
SHORT_WALK_BOUNDS = {"short_result": (1.0, 1.5), "stabilized": (0.05, 0.05)}
FT_VS_PADS_STANDING_M = 1e-4  # F/T-sensor ZMP vs the pads' own CoP while standing still
SETTLE_S = 0.2  # s, initial transient of the pads' soft contacts
BASE_Z_STANDING_TOL_M = 1.5e-3  # pelvis height vs the plan while standing (pad + servo sag)
MZ_CORRELATION_MIN = 0.5  # sole yaw moment vs the plan's required moment, single support
TIMING_KEYS = {"setup_time_s", "realtime_factor", "steps_per_s", "wall_time_s"}
WEAK_KP = 200.0  # N*m/rad: cannot hold the robot up
WEIGHT_N = 70.1 * 9.81  # the simulated robot with its pads

REQUIRED_METRICS = {
    *METRIC_KEYS,
    "steps_per_s",
    "sim_time_s",
    "instability",
    "torque_saturation_frac",
    "velocity_saturation_frac",
    "control",
}


@pytest.fixture(scope="module")
def short_plan():
    return plan(load_config(overrides={"gait.steps": 2}), case=1)


@pytest.fixture(scope="module")
def short_result(short_plan):
    return simulate(short_plan, feedforward="none", control="open_loop")  # pure servos


@pytest.fixture(scope="module")
def stabilized(short_plan):
    return simulate(short_plan)  # the defaults: stabilized, estimated state


@pytest.mark.parametrize("which", ["short_result", "stabilized"])
def test_short_walk_completes_with_small_yaw_and_slip(which, short_plan, request):
    r = request.getfixturevalue(which)
    m = r.metrics
    assert not m["fell"] and not m["unstable"] and m["completed"]
    assert r.completed and not r.fell
    assert m["strides_completed"] == m["strides_planned"] == 2
    assert m["samples_simulated"] == r.t.size >= short_plan.t.size
    yaw_max, slip_max = SHORT_WALK_BOUNDS[which]
    assert m["max_abs_yaw_deg"] < yaw_max
    assert m["total_foot_yaw_slip_deg"] < slip_max
    assert m["min_cop_edge_margin_m"] > 0.03  # the CoP stays well inside the sole
    assert m["distance_m"] == pytest.approx(2 * short_plan.config.gait.step_length, abs=0.05)
    assert m["sim_time_s"] == pytest.approx(r.t.size * short_plan.dt)
    assert REQUIRED_METRICS <= set(m)
    assert m["control"] == ("open_loop" if which == "short_result" else "stabilized")


def test_arrays_have_documented_shapes(short_plan, short_result):
    n = short_plan.t.size
    a = short_result.arrays()
    assert set(a) == set(ARRAY_NAMES)  # open loop: no controller series
    shapes = {
        "t": (n,),
        "plan_index": (n,),
        "zmp_measured": (n, 2),
        "zmp_ref": (n, 2),
        "zmp_pads": (n, 2),
        "sole_mz": (n,),
        "sole_mz_feet": (n, 2),
        "mz_permissible": (n,),
        "mz_required": (n,),
        "yaw_deg": (n,),
        "trunk_tilt_deg": (n, 2),
        "base_pos": (n, 3),
        "ankle_pos": (n, 2, 3),
        "foot_yaw_deg": (n, 2),
        "foot_yaw_slip_deg": (n, 2),
        "normal_force": (n, 2),
        "support": (n,),
        "q": (n, 12),
        "q_ref": (n, 12),
        "actuator_force": (n, 12),
    }
    for k, shape in shapes.items():
        assert a[k].shape == shape, k
        assert not a[k].flags.writeable, k
    np.testing.assert_array_equal(a["plan_index"], np.arange(n))
    np.testing.assert_array_equal(a["support"], short_plan.support)
    np.testing.assert_array_equal(a["zmp_ref"], short_plan.zmp_ref)


def test_stabilized_result_carries_the_controller_series(stabilized):
    n = stabilized.t.size
    c = stabilized.controller
    assert c["zmp_desired"].shape == (n, 2) and c["foot_dtheta"].shape == (n, 2, 2)
    assert c["contact"].dtype == bool and c["waiting"].shape == (n,)
    assert {f"ctrl_{k}" for k in c} <= set(stabilized.arrays())
    # plan samples are played in order, each at least once
    j = stabilized.plan_index
    assert (
        np.all(np.diff(j) >= 0) and j[0] == 0 and j[-1] == stabilized.metrics["samples_planned"] - 1
    )
    assert stabilized.metrics["stabilizer_com_offset_rms_m"] < 0.02


def test_initial_state_rests_on_the_floor(short_plan, short_result):
    r = short_result
    k = int(SETTLE_S / short_plan.dt)
    weight = float(np.sum(r.normal_force[k + 10]))
    assert weight == pytest.approx(WEIGHT_N, rel=0.01)
    assert r.normal_force[k + 10, 0] == pytest.approx(weight / 2, rel=0.02)
    stand = slice(0, int(1.5 / short_plan.dt))
    dz = r.base_pos[stand, 2] - short_plan.pelvis[stand, 2]
    assert np.max(np.abs(dz)) < BASE_Z_STANDING_TOL_M
    assert np.max(np.abs(r.yaw_deg[stand])) < 1e-3


def test_ft_sensor_zmp_matches_pad_cop_while_standing(short_plan, short_result):
    """The ankle F/T formula (signs, foot weight) against the contact forces themselves."""
    r = short_result
    stand = slice(int(SETTLE_S / short_plan.dt), int(1.7 / short_plan.dt))
    err = np.abs(r.zmp_measured[stand] - r.zmp_pads[stand])
    assert np.max(err) < FT_VS_PADS_STANDING_M


def test_sole_moment_follows_the_planned_moment(short_plan, short_result):
    r = short_result
    ss = r.support != DOUBLE
    assert np.corrcoef(r.sole_mz[ss], r.mz_required[ss])[0, 1] > MZ_CORRELATION_MIN
    rbar = 0.07797  # m, 0.25 m x 0.15 m sole
    np.testing.assert_allclose(
        r.mz_permissible,
        0.75
        * np.where(
            r.support == 1,
            r.normal_force[:, 0],
            np.where(r.support == 2, r.normal_force[:, 1], r.normal_force.sum(1)),
        )
        * rbar,
        rtol=1e-4,
    )


def test_slip_is_zero_at_loading_and_nan_unloaded(short_result):
    slip = short_result.foot_yaw_slip_deg
    air = short_result.normal_force <= LOAD_FRACTION * WEIGHT_N
    assert np.all(np.isnan(slip[air]))
    assert np.all(np.isfinite(slip[~air]))
    for i in (0, 1):
        on = ~air[:, i]
        starts = np.flatnonzero(on & ~np.r_[False, on[:-1]])
        assert np.all(slip[starts, i] == 0.0)
    assert short_result.metrics["max_foot_yaw_slip_deg"] == pytest.approx(np.nanmax(np.abs(slip)))


@pytest.mark.parametrize("control", ["open_loop", "stabilized"])
def test_rerun_is_deterministic(short_plan, short_result, stabilized, control):
    first = short_result if control == "open_loop" else stabilized
    ff = "none" if control == "open_loop" else None
    again = simulate(short_plan, feedforward=ff, control=control)
    m0 = {k: v for k, v in first.metrics.items() if k not in TIMING_KEYS}
    m1 = {k: v for k, v in again.metrics.items() if k not in TIMING_KEYS}
    assert m0 == m1
    for k in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(again, k), getattr(first, k))


@pytest.mark.parametrize("control", ["open_loop", "stabilized"])
def test_weak_servo_falls_without_raising(short_plan, control):
    r = simulate(short_plan, kp=WEAK_KP, feedforward="none", control=control)
    m = r.metrics
    assert m["fell"] is True and r.fell
    assert not m["completed"]
    assert m["fall_time_s"] is not None and m["fall_time_s"] < short_plan.t[-1]
    assert m["samples_simulated"] < short_plan.t.size
    assert r.t.size == m["samples_simulated"]
    assert m["kp"] == WEAK_KP


def test_instability_ends_the_run_with_a_flag(short_plan, monkeypatch):
    """A non-finite state (what a numerical blow-up leaves) ends the run, flagged, without
    raising. The blow-up is injected: with torque and joint limits the robot cannot be driven
    to one through its commands any more."""
    plant_mod = importlib.import_module("antislip.sim.plant")
    real_step = plant_mod.mujoco.mj_step
    calls = {"n": 0}

    def step(m, d):
        real_step(m, d)
        calls["n"] += 1
        if calls["n"] == 301:
            d.qpos[0] = np.nan

    monkeypatch.setattr(plant_mod.mujoco, "mj_step", step)
    r = simulate(short_plan, control="open_loop")
    m = r.metrics
    assert m["unstable"] is True and m["instability"] == "non-finite state"
    assert not m["completed"] and not m["fell"]
    assert m["samples_simulated"] <= 301


def test_non_finite_plan_is_rejected(short_plan):
    q = short_plan.q.copy()
    q[10, 0] = np.nan
    with pytest.raises(ValueError):
        simulate(dataclasses.replace(short_plan, q=q))


def test_progress_reports_up_to_one(short_plan):
    seen = []
    r = simulate(short_plan, kp=WEAK_KP, feedforward="none", progress=seen.append)
    assert seen and seen[0] == 0.0
    assert all(b >= a for a, b in zip(seen, seen[1:]))
    assert seen[-1] == pytest.approx((r.plan_index[-1] + 1) / short_plan.t.size)


def test_save_writes_required_keys(stabilized, tmp_path):
    npz_path, json_path = stabilized.save(tmp_path / "out")
    assert npz_path.name == "sim.npz" and json_path.name == "metrics.json"
    with np.load(npz_path) as z:
        assert {
            "t",
            "plan_index",
            "zmp_measured",
            "zmp_ref",
            "sole_mz",
            "mz_permissible",
            "yaw_deg",
            "base_pos",
            "foot_yaw_slip_deg",
            "normal_force",
            "support",
            "ctrl_zmp_desired",
            "ctrl_dcm_error",
        } <= set(z.files)
        np.testing.assert_array_equal(z["yaw_deg"], stabilized.yaw_deg)
    metrics = json.loads(json_path.read_text())
    assert REQUIRED_METRICS <= set(metrics)
    assert metrics["fell"] is False and metrics["completed"] is True
    # without robot.waist_yaw the IMU's yaw is the whole trunk's, and there is no waist servo
    assert metrics["yaw_metrics_body"] == "trunk" and metrics["waist_yaw"] is False
    assert "waist_yaw" not in metrics["torque_saturation_frac"]
    assert "waist_max_abs_angle_rad" not in metrics and not stabilized.waist
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["metrics.json", "sim.npz"]


def test_failed_save_leaves_no_partial_file(short_result, tmp_path, monkeypatch):
    import antislip.io as io_mod

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(io_mod.np, "savez_compressed", broken)
    with pytest.raises(OSError):
        short_result.save(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_result_is_frozen(short_result):
    assert isinstance(short_result, SimResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        short_result.metrics = {}  # type: ignore[misc]


def test_plan_dt_must_match_the_simulator(short_plan):
    cfg = short_plan.config
    bad = dataclasses.replace(
        short_plan, timeline=dataclasses.replace(short_plan.timeline, dt=0.002)
    )
    with pytest.raises(ValueError, match="sim.timestep"):
        simulate(bad)
    assert cfg.sim.timestep == short_plan.dt


# ----------------------------------------------------------------- inverse-dynamics feed-forward
FF_TRACKING_GAIN = 2.0  # the feed-forward at least halves the max joint tracking error
FF_STANDING_DZ_GAIN = 1.5  # ... and shrinks the standing pelvis-height error (servo sag gone)
FF_PADS_STANDING_DZ_M = 1e-4  # with the pads compensated too: pelvis height within 0.1 mm
STAND_S = 1.5


@pytest.fixture(scope="module")
def ff_result(short_plan):
    return simulate(
        short_plan, feedforward="inverse_dynamics", compensate_pads=False, control="open_loop"
    )


def _standing_dz(plan_, res):
    st = slice(int(SETTLE_S / plan_.dt), int(STAND_S / plan_.dt))
    return float(np.max(np.abs(res.base_pos[st, 2] - plan_.pelvis[st, 2])))


def test_feedforward_reduces_tracking_error_and_sag(short_plan, short_result, ff_result):
    m0, m1 = short_result.metrics, ff_result.metrics
    assert m0["feedforward"] == "none" and m1["feedforward"] == "inverse_dynamics"
    assert m1["completed"]
    assert (
        m1["max_joint_tracking_error_rad"] < m0["max_joint_tracking_error_rad"] / FF_TRACKING_GAIN
    )
    dz0, dz1 = _standing_dz(short_plan, short_result), _standing_dz(short_plan, ff_result)
    assert dz1 < dz0 / FF_STANDING_DZ_GAIN
    # the stance leg's sag in single support shrinks too (pelvis height vs the plan)
    ss = short_plan.support != DOUBLE
    sag0 = np.mean(short_plan.pelvis[ss, 2] - short_result.base_pos[ss, 2])
    sag1 = np.mean(short_plan.pelvis[ss, 2] - ff_result.base_pos[ss, 2])
    assert abs(sag1) < abs(sag0) / FF_STANDING_DZ_GAIN
    assert m1["setup_time_s"] < 2.0


def test_feedforward_with_pad_compensation_stands_at_the_planned_height(short_plan):
    r = simulate(
        short_plan, feedforward="inverse_dynamics", compensate_pads=True, control="open_loop"
    )
    assert r.metrics["compensate_pads"] is True and r.metrics["completed"]
    assert _standing_dz(short_plan, r) < FF_PADS_STANDING_DZ_M


def test_feedforward_from_config_and_deterministic(short_plan, ff_result):
    cfg = short_plan.config.with_overrides(
        {
            "sim.feedforward": "inverse_dynamics",
            "sim.compensate_pads": False,
            "sim.control": "open_loop",
        }
    )
    again = simulate(dataclasses.replace(short_plan, config=cfg))
    m0 = {k: v for k, v in ff_result.metrics.items() if k not in TIMING_KEYS}
    m1 = {k: v for k, v in again.metrics.items() if k not in TIMING_KEYS}
    assert m0 == m1
    for k in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(again, k), getattr(ff_result, k))


def test_pad_compensation_needs_the_feedforward(short_plan, short_result):
    r = simulate(short_plan, feedforward="none", compensate_pads=True, control="open_loop")
    assert r.metrics["compensate_pads"] is False
    np.testing.assert_array_equal(r.q, short_result.q)


def test_simulation_module_is_the_loop():
    assert sim_mod.simulate is simulate


@pytest.mark.slow
def test_the_readme_coupled_limit_walks_twenty_strides_slip_free():
    """README, "In the planner: planner.friction_model": Case 1 at each model's minimum cycle
    (the same, 0.5667 s), stabilized, 20 strides (docs/results/friction_model/)."""
    slip = {}
    for fm in ("moment_only", "limit_surface"):
        cfg = load_config(None).with_overrides(
            {"gait.steps": 20, "planner.friction_model": fm, "sim.control": "stabilized"}
        )
        m = simulate(plan(cfg, case=1)).metrics
        assert not m["fell"] and m["strides_completed"] == 20, fm
        slip[fm] = m["total_foot_yaw_slip_deg"]
    for fm, value in slip.items():  # chaotic: within the measured spread
        stored, tol = spread_pin(
            "friction_model", f"{fm}_total_foot_yaw_slip_deg", "spread_20.json"
        )
        assert abs(value - stored) <= tol, (fm, value, stored, tol)
    assert max(slip.values()) <= 0.2
