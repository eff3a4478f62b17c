"""The controller interface, the shared joint reference and the open-loop playback
(antislip.sim.controllers)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from antislip import load_config, plan
from antislip.sim.controllers import OpenLoopPlayback, joint_reference
from antislip.sim.model import build_model
from antislip.sim.sensors import SensorReading

FORCE_TOL = 1e-6  # N*m


@pytest.fixture(scope="module")
def ref_and_model():
    cfg = load_config(overrides={"gait.steps": 1})
    p = plan(cfg, case=1)
    m = build_model(cfg)
    return (
        p,
        m,
        joint_reference(
            p, m, feedforward_mode="inverse_dynamics", compensate_pads=True, kp=4e4, kv=800.0
        ),
    )


def test_servo_target_gives_the_pd_plus_feedforward_torque(ref_and_model):
    """u = q + (kv/kp) q̇ + τ_ff/kp makes MuJoCo's position actuator give
    τ = kp (q_ref − q) + kv (q̇_ref − q̇) + τ_ff."""
    p, m, ref = ref_and_model
    d = mujoco.MjData(m)
    d.qpos[3:7] = (1.0, 0.0, 0.0, 0.0)
    k = 2500
    rng = np.random.default_rng(3)
    q = ref.q[k] + rng.normal(0, 1e-4, 12)
    qd = ref.qd[k] + rng.normal(0, 1e-3, 12)
    jid = [m.joint(n).id for n in p.joint_names]
    d.qpos[m.jnt_qposadr[jid]] = q
    d.qvel[m.jnt_dofadr[jid]] = qd
    act = [m.actuator(f"{n}_servo").id for n in p.joint_names]
    d.ctrl[act] = ref.ctrl(k)
    mujoco.mj_forward(m, d)
    expect = 4e4 * (ref.q[k] - q) + 800.0 * (ref.qd[k] - qd) + ref.tau_ff[k]
    limits = np.array(p.config.robot.actuators.per_joint("torque_limit_nm"))
    assert np.all(np.abs(expect) < limits)  # no saturation here
    np.testing.assert_allclose(d.actuator_force[act], expect, atol=FORCE_TOL)


def test_reference_is_the_plan_plus_the_pad_compensation(ref_and_model):
    p, m, ref = ref_and_model
    none = joint_reference(p, m, feedforward_mode="none", compensate_pads=False, kp=4e4, kv=800)
    np.testing.assert_array_equal(none.q, p.q)
    assert np.all(none.tau_ff == 0.0) and none.lift0 == 0.0
    assert 0.0 < np.max(np.abs(ref.q - p.q)) < 0.01  # the pads' compression, ~0.5 mm
    assert ref.lift0 > 0.0
    np.testing.assert_allclose(ref.qd[1:-1], (ref.q[2:] - ref.q[:-2]) / (2 * p.dt), atol=1e-9)


def test_jacobian_inverse_maps_ankle_motion_to_the_leg(ref_and_model):
    p, m, ref = ref_and_model
    from antislip.sim.estimator import LegKinematics

    kin = LegKinematics(m, p.joint_names)
    k = 3000
    p0, _ = kin.ankles(ref.q[k])

    def error(scale: float) -> float:
        dx = scale * np.array([0.004, -0.002, 0.003, 0.0, 0.0, 0.0])
        dq = np.concatenate([ref.jac_inv[k, 0] @ dx, ref.jac_inv[k, 1] @ dx])
        p1, _ = kin.ankles(ref.q[k] + dq)
        return float(np.max(np.abs(p1 - p0 - dx[:3])))

    # first-order exact: the error is second order in the step (halving it quarters the error)
    assert error(1.0) < 1e-4
    assert 3.0 < error(1.0) / error(0.5) < 5.0


def test_open_loop_plays_the_table_whatever_the_sensors(ref_and_model):
    p, _, ref = ref_and_model
    ctrl = OpenLoopPlayback(ref)
    junk = SensorReading(
        imu_quat_wxyz=np.array([0.0, 1.0, 0.0, 0.0]),
        gyro_rad_s=np.full(3, 9.0),
        acc_m_s2=np.zeros(3),
        force_n=np.full((2, 3), 1e4),
        torque_nm=np.zeros((2, 3)),
        q_rad=np.zeros(12),
    )
    for k in (0, 10, p.t.size - 1):
        np.testing.assert_array_equal(ctrl.command(k, junk), ref.ctrl(k))
        assert ctrl.plan_index == k
    assert ctrl.done and ctrl.log() == {} and ctrl.name == "open_loop"


def test_bad_plan_is_a_value_error(ref_and_model):
    import dataclasses

    p, m, _ = ref_and_model
    with pytest.raises(ValueError, match="non-finite"):
        q = p.q.copy()
        q[5, 2] = np.inf
        joint_reference(dataclasses.replace(p, q=q), m, feedforward_mode="none",
                        compensate_pads=False, kp=1.0, kv=1.0)  # fmt: skip
