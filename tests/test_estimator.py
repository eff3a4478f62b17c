"""The floating-base estimator (antislip.sim.estimator) against the simulator's ground truth.

The robot stands and walks in the closed loop; the estimator reads only the IMU, the F/T
sensors and the encoders, and is compared here with what MuJoCo knows.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import planned_reference

from antislip import load_config, plan
from antislip.sim import simulate
from antislip.sim.estimator import LegKinematics, StateEstimator
from antislip.sim.plant import Plant
from antislip.sim.sensors import SensorModel

# ----------------------------------------------------------------- named tolerances
STAND_POS_TOL_M = 0.5e-3  # estimated pelvis vs truth while standing
WALK_COM_TOL_M = 5e-3  # estimated pendulum CoM vs truth over a 2-stride walk
COP_TOL_M = 1e-3  # F/T centre of pressure vs the pads' own, loaded stance feet
FT_GRAVITY_TOL_N = 2.0  # a standing foot's estimated normal force vs the pads'
SETTLE = 200  # steps of the initial contact transient


@pytest.fixture(scope="module")
def setup():
    return planned_reference(2)


def _run_open_loop(setup, n, noise=None):
    """Replay the plan and estimate along (the estimator never acts on the robot here)."""
    cfg, p, nominal, ref = setup
    plant = Plant(cfg, nominal, p.joint_names, n, cfg.ground.mu_static)
    plant.reset(ref.q[0], p.pelvis[0], ref.lift0, ref.ctrl(0))
    est = StateEstimator(
        LegKinematics(nominal, p.joint_names),
        p.dt,
        cfg.planner.gravity,
        -cfg.robot.geometry.ankle_height,
        p.pelvis[0] + [0.0, 0.0, ref.lift0],
        attitude_time=0.2,
        velocity_time=0.03,
        position_time=0.01,
        contact_force_n=40.0,
    )
    sensors = SensorModel(plant.layout, noise or cfg.sim.noise, 0)
    out = []
    for k in range(n):
        truth = plant.truth()
        acc = np.stack([p.ankle_acc_left[k], p.ankle_acc_right[k]])
        e = est.update(sensors.read(plant.sensordata), None, acc)
        out.append((e, truth))
        plant.step(ref.ctrl(k), k)
    return out, plant.recording()


def test_standing_estimate_matches_the_truth(setup):
    out, _ = _run_open_loop(setup, 1500)
    for e, (_, pos, vel) in out[SETTLE:]:
        assert np.max(np.abs(np.array(e.p_world_base) - pos)) < STAND_POS_TOL_M
        assert np.max(np.abs(np.array(e.v_world_base) - vel)) < 0.01
        assert e.contact == (True, True)
        R = e.R_world_base
        assert np.allclose(R @ R.T, np.eye(3), atol=1e-9)


def test_ft_centre_of_pressure_and_load_match_the_pads(setup):
    """Away from touch-down impacts (the foot's own inertia, 40 ms) the F/T sensor's CoP and
    load are the pads'."""
    out, rec = _run_open_loop(setup, 3200)  # standing, weight shift, first swing and landing
    loaded = rec.pad_force[:, :, 2] > 0.0
    impact = np.zeros_like(loaded)
    for i in (0, 1):
        for k0 in np.flatnonzero(loaded[1:, i] & ~loaded[:-1, i]) + 1:
            impact[k0 : k0 + 40, i] = True
    for k in range(SETTLE, 3199, 7):
        e = out[k + 1][0]  # the reading at step k+1 is the sensors of step k
        for i in (0, 1):
            fz_pad = rec.pad_force[k, i, 2]
            if fz_pad > 100.0 and not impact[k, i]:
                R = rec.foot_mat[k, i]
                rel = np.r_[rec.pad_cop[k, i] - rec.ankle_pos[k, i, :2], 0.0]
                cop_pad = (R.T @ rel)[:2]
                assert np.allclose(e.cop_foot[i], cop_pad, atol=COP_TOL_M), (k, i)
                assert e.fz_n[i] == pytest.approx(fz_pad, abs=FT_GRAVITY_TOL_N + 0.02 * fz_pad)
            elif fz_pad == 0.0:
                assert not e.contact[i], (k, i)  # a swinging, braking foot reads no contact


def test_attitude_filter_averages_the_imu_noise(setup):
    cfg = setup[0]
    noisy = cfg.with_overrides({"sim.noise.imu_rad": 0.0035, "sim.noise.gyro_rad_s": 0.0087})
    out, _ = _run_open_loop(setup, 1200, noise=noisy.sim.noise)
    err = []
    for e, (quat, _, _) in out[SETTLE:]:
        w, x, y, z = quat
        R_true = np.array(
            [
                [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
                [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
                [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
            ]
        )
        d = e.R_world_base @ R_true.T
        err.append(np.arccos(np.clip((np.trace(d) - 1) / 2, -1, 1)))
    # the IMU's own error is sqrt(3) * 3.5 mrad = 6 mrad RMS; the filter is ~10x better
    assert np.sqrt(np.mean(np.square(err))) < 0.1 * np.sqrt(3) * 0.0035


def test_closed_loop_com_estimate_tracks_the_truth():
    cfg = load_config(overrides={"gait.steps": 2})
    p = plan(cfg, case=1)
    r = simulate(p)
    off = np.array([0.0, 0.0, cfg.robot.com_height - cfg.robot.geometry.hip_height])
    com_true = r.base_pos + off  # the trunk tilts < 0.5°: R o = o to 0.2 mm
    err = np.linalg.norm(r.controller["com_estimated"] - com_true, axis=1)
    assert np.max(err[SETTLE:]) < WALK_COM_TOL_M
    assert np.max(np.abs(r.trunk_tilt_deg)) < 0.5
    # the ground-truth state gives the same walk quality
    gt = dataclasses.replace(p, config=cfg.with_overrides({"sim.state": "ground_truth"}))
    g = simulate(gt)
    assert g.metrics["state"] == "ground_truth" and g.metrics["completed"]
    assert (
        g.metrics["total_foot_yaw_slip_deg"] < 0.05 and r.metrics["total_foot_yaw_slip_deg"] < 0.05
    )
