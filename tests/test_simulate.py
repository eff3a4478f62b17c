"""Tests of the open-loop MuJoCo playback (antislip.sim.simulate).

One short walk (2 steps + closing step, case 1, ~6 s of simulated time) is simulated once per
module and shared; each extra simulation costs ~1.5 s.
"""

from __future__ import annotations

import dataclasses
import importlib
import json

import numpy as np
import pytest

from antislip.config import load_config
from antislip.footsteps import DOUBLE
from antislip.planner import plan
from antislip.sim import SimResult, simulate
from antislip.sim.simulate import ARRAY_NAMES, METRIC_KEYS

# the package re-exports the function `simulate`, which hides the module of the same name
sim_mod = importlib.import_module("antislip.sim.simulate")

# ----------------------------------------------------------------- named tolerances
SHORT_WALK_MAX_YAW_DEG = 3.0  # the 2-step walk yaws ~1.7 deg (see the module report)
FT_VS_PADS_STANDING_M = 1e-4  # F/T-sensor ZMP vs the pads' own CoP while standing still
SETTLE_S = 0.2  # s, initial transient of the pads' soft contacts
BASE_Z_STANDING_TOL_M = 1.5e-3  # pelvis height vs the plan while standing (pad + servo sag)
MZ_CORRELATION_MIN = 0.5  # sole yaw moment vs the plan's required moment, single support
TIMING_KEYS = {"feedforward_time_s", "realtime_factor", "steps_per_s", "wall_time_s"}
WEAK_KP = 200.0  # N*m/rad: cannot hold the robot up

REQUIRED_METRICS = {
    *METRIC_KEYS,
    "steps_per_s",
    "sim_time_s",
    "unstable",
    "instability",
    "completed",
}


@pytest.fixture(scope="module")
def short_plan():
    return plan(load_config(overrides={"gait.steps": 2}), case=1)


@pytest.fixture(scope="module")
def short_result(short_plan):
    return simulate(short_plan, feedforward="none")  # pure position playback


def test_short_walk_completes_with_small_yaw(short_plan, short_result):
    m = short_result.metrics
    assert not m["fell"] and not m["unstable"] and m["completed"]
    assert short_result.completed and not short_result.fell
    assert m["samples_simulated"] == short_plan.t.size
    assert m["max_abs_yaw_deg"] < SHORT_WALK_MAX_YAW_DEG
    assert m["distance_m"] == pytest.approx(2 * short_plan.config.gait.step_length, abs=0.05)
    assert m["sim_time_s"] == pytest.approx(short_plan.t.size * short_plan.dt)
    assert REQUIRED_METRICS <= set(m)


def test_arrays_have_documented_shapes(short_plan, short_result):
    n = short_plan.t.size
    a = short_result.arrays()
    assert set(a) == set(ARRAY_NAMES)
    shapes = {
        "t": (n,),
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
        "foot_yaw_slip_deg": (n, 2),
        "normal_force": (n, 2),
        "support": (n,),
        "q": (n, 12),
        "q_ref": (n, 12),
    }
    for k, shape in shapes.items():
        assert a[k].shape == shape, k
        assert not a[k].flags.writeable, k
    np.testing.assert_array_equal(a["support"], short_plan.support)
    np.testing.assert_array_equal(a["zmp_ref"], short_plan.zmp_ref)


def test_initial_state_rests_on_the_floor(short_plan, short_result):
    r = short_result
    k = int(SETTLE_S / short_plan.dt)
    weight = float(np.sum(r.normal_force[k + 10]))
    assert weight == pytest.approx(70.1 * 9.81, rel=0.01)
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


def test_slip_is_zero_at_touchdown_and_nan_in_the_air(short_result):
    slip = short_result.foot_yaw_slip_deg
    air = short_result.normal_force < sim_mod.CONTACT_MIN_N
    assert np.all(np.isnan(slip[air]))
    assert np.all(np.isfinite(slip[~air]))
    for i in (0, 1):
        on = ~air[:, i]
        starts = np.flatnonzero(on & ~np.r_[False, on[:-1]])
        assert np.all(slip[starts, i] == 0.0)
    assert short_result.metrics["max_foot_yaw_slip_deg"] == pytest.approx(np.nanmax(np.abs(slip)))


def test_rerun_is_deterministic(short_plan, short_result):
    again = simulate(short_plan, feedforward="none")
    m0 = {k: v for k, v in short_result.metrics.items() if k not in TIMING_KEYS}
    m1 = {k: v for k, v in again.metrics.items() if k not in TIMING_KEYS}
    assert m0 == m1
    for k in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(again, k), getattr(short_result, k))


def test_weak_servo_falls_without_raising(short_plan):
    r = simulate(short_plan, kp=WEAK_KP, feedforward="none")
    m = r.metrics
    assert m["fell"] is True and r.fell
    assert not m["completed"]
    assert m["fall_time_s"] is not None and m["fall_time_s"] < short_plan.t[-1]
    assert m["samples_simulated"] < short_plan.t.size
    assert r.t.size == m["samples_simulated"]
    assert m["kp"] == WEAK_KP


def test_instability_ends_the_run_with_a_flag(short_plan, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # MuJoCo logs its warning to ./MUJOCO_LOG.TXT
    q = short_plan.q.copy()
    q[300:, 3] = 1e6  # rad: an absurd knee target makes MuJoCo's acceleration blow up
    r = simulate(dataclasses.replace(short_plan, q=q))
    m = r.metrics
    assert m["unstable"] is True and isinstance(m["instability"], str)
    assert not m["completed"]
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
    assert seen[-1] == pytest.approx(r.metrics["samples_simulated"] / short_plan.t.size)


def test_save_writes_required_keys(short_result, tmp_path):
    npz_path, json_path = short_result.save(tmp_path / "out")
    assert npz_path.name == "sim.npz" and json_path.name == "metrics.json"
    with np.load(npz_path) as z:
        assert {
            "t",
            "zmp_measured",
            "zmp_ref",
            "sole_mz",
            "mz_permissible",
            "yaw_deg",
            "base_pos",
            "foot_yaw_slip_deg",
            "normal_force",
            "support",
        } <= set(z.files)
        np.testing.assert_array_equal(z["yaw_deg"], short_result.yaw_deg)
    metrics = json.loads(json_path.read_text())
    assert REQUIRED_METRICS <= set(metrics)
    assert metrics["fell"] is False
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == ["metrics.json", "sim.npz"]


def test_failed_save_leaves_no_partial_file(short_result, tmp_path, monkeypatch):
    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(sim_mod.np, "savez_compressed", broken)
    with pytest.raises(OSError):
        short_result.save(tmp_path)
    assert list(tmp_path.iterdir()) == []


def test_result_is_frozen(short_result):
    assert isinstance(short_result, SimResult)
    with pytest.raises(dataclasses.FrozenInstanceError):
        short_result.metrics = {}  # type: ignore[misc]


# ----------------------------------------------------------------- inverse-dynamics feed-forward
FF_TRACKING_GAIN = 2.0  # the feed-forward at least halves the max joint tracking error
FF_STANDING_DZ_GAIN = 1.5  # ... and shrinks the standing pelvis-height error (servo sag gone)
FF_PADS_STANDING_DZ_M = 1e-4  # with the pads compensated too: pelvis height within 0.1 mm
STAND_S = 1.5


@pytest.fixture(scope="module")
def ff_result(short_plan):
    return simulate(short_plan, feedforward="inverse_dynamics", compensate_pads=False)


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
    assert m1["feedforward_time_s"] < 1.0


def test_feedforward_with_pad_compensation_stands_at_the_planned_height(short_plan):
    r = simulate(short_plan, feedforward="inverse_dynamics", compensate_pads=True)
    assert r.metrics["compensate_pads"] is True and r.metrics["completed"]
    assert _standing_dz(short_plan, r) < FF_PADS_STANDING_DZ_M


def test_feedforward_from_config_and_deterministic(short_plan, ff_result):
    cfg = short_plan.config.with_overrides(
        {"sim.feedforward": "inverse_dynamics", "sim.compensate_pads": False}
    )
    again = simulate(dataclasses.replace(short_plan, config=cfg))
    skip = TIMING_KEYS | {"feedforward_time_s"}
    m0 = {k: v for k, v in ff_result.metrics.items() if k not in skip}
    m1 = {k: v for k, v in again.metrics.items() if k not in skip}
    assert m0 == m1
    for k in ARRAY_NAMES:
        np.testing.assert_array_equal(getattr(again, k), getattr(ff_result, k))


def test_pad_compensation_needs_the_feedforward(short_plan, short_result):
    r = simulate(short_plan, feedforward="none", compensate_pads=True)  # ignored without ff
    assert r.metrics["compensate_pads"] is False
    np.testing.assert_array_equal(r.q, short_result.q)
