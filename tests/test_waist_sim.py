"""The waist yaw joint in the simulator (``robot.waist_yaw``): model, servo, inverse dynamics,
the played waist and its metrics."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from antislip import load_config, plan
from antislip.sim import build_model, simulate
from antislip.sim.controllers import joint_reference
from antislip.sim.inverse import inverse_dynamics, replay_states
from antislip.sim.metrics import SATURATED
from antislip.sim.model import IMU_HEIGHT, UPPER_BODY, WAIST_JOINT, has_waist, sensor_name
from antislip.sim.plant import SATURATION_BACKSTOP, Plant

# ----------------------------------------------------------------- named tolerances
MASS_TOL = 1e-9  # kg
COM_TOL = 1e-9  # m
INERTIA_TOL = 1e-9  # kg*m², the whole robot's inertia at φ = 0 against the robot without
# the floor yaw moment's change against I_u φ̈: the upper body's mass centre is 1.4 cm off
# the waist axis (the trunk's), which adds f m_trunk |c_xy|² = 0.0045 kg m² to f I_zz = 0.305
YAW_MOMENT_REL_TOL = 0.05  # of max |I_u φ̈|
YAW_AXIS_FIT_REL_TOL = 1e-3  # the least-squares factor of φ̈ against f I_zz + f m |c_xy|²
TRACK_TOL = 2e-3  # rad, |φ − φ_ref| of a waist swing within the servo's limits
TRACK_TOL_WAIT = 3e-2  # rad, the same when the reference stops at the lift-offs' waits
TRACK_TOL_SATURATED = 1e-2  # rad, the same at ±0.4 rad, where the servo's torque saturates
AMPLITUDE = 0.3  # rad, the waist swing within the servo's limits (peak rate 1.85 rad/s)
AMPLITUDE_FAST = 0.4  # rad, the brief's swing (peak rate 2.5 rad/s: kp dt φ̇ ≈ 100 N*m)


def _cfg(**over):
    return load_config(overrides={"robot.waist_yaw": True, **over})


def _short_cfg():
    return _cfg(**{"gait.steps": 2, "planner.t_end_stand": 0.2})


def waist_track(p, amplitude: float) -> tuple[np.ndarray, np.ndarray]:
    """φ (N,) and φ̈ (N,): a sin² swing of ±``amplitude`` over each foot's swing (left swing
    −, right swing +), zero in double support and at both ends."""
    phi = np.zeros(p.t.size)
    for sw in p.timeline.swings:
        s = np.arange(sw.n) / (sw.n - 1)
        phi[sw.k0 : sw.k0 + sw.n] += (
            (1.0 if sw.leg == 1 else -1.0) * amplitude * np.sin(np.pi * s) ** 2
        )
    acc = np.zeros_like(phi)
    acc[1:-1] = (phi[2:] - 2.0 * phi[1:-1] + phi[:-2]) / p.dt**2
    return phi, acc


def with_waist(p, amplitude: float):
    phi, acc = waist_track(p, amplitude)
    return dataclasses.replace(p, waist=phi, waist_acc=acc)


@pytest.fixture(scope="module")
def models():
    return build_model(load_config()), build_model(_cfg())


@pytest.fixture(scope="module")
def short_plan():
    return plan(_short_cfg(), 1)


# ----------------------------------------------------------------- model
def test_mass_com_and_inertia_are_those_of_the_robot_without_the_waist(models):
    m0, mw = models
    assert not has_waist(m0) and has_waist(mw)
    d0, dw = mujoco.MjData(m0), mujoco.MjData(mw)
    for m, d in ((m0, d0), (mw, dw)):
        d.qpos[:3] = (0.1, -0.05, 0.7)
        mujoco.mj_forward(m, d)
    assert mw.body_subtreemass[1] == pytest.approx(m0.body_subtreemass[1], abs=MASS_TOL)
    np.testing.assert_allclose(dw.subtree_com[1], d0.subtree_com[1], atol=COM_TOL)
    # the whole robot's inertia about its mass centre (the free joint's block of M, φ = 0)
    M0, Mw = np.zeros((m0.nv, m0.nv)), np.zeros((mw.nv, mw.nv))
    mujoco.mj_fullM(m0, d0, M0)
    mujoco.mj_fullM(mw, dw, Mw)
    np.testing.assert_allclose(Mw[:6, :6], M0[:6, :6], atol=INERTIA_TOL)
    # and the split: (1 − f) on the pelvis, f on the upper body, at the trunk's mass centre
    cfg = _cfg()
    f, seg = cfg.robot.waist.upper_body_fraction, cfg.robot.segments
    trunk, ub = mw.body("trunk").id, mw.body(UPPER_BODY).id
    assert mw.body_parentid[ub] == trunk
    assert mw.body_mass[trunk] == pytest.approx((1.0 - f) * cfg.robot.mass.trunk)
    assert mw.body_mass[ub] == pytest.approx(f * cfg.robot.mass.trunk)
    np.testing.assert_allclose(mw.body_ipos[ub], seg.trunk_com, atol=1e-12)
    np.testing.assert_allclose(mw.body_pos[ub], 0.0, atol=0.0)
    np.testing.assert_allclose(
        np.sort(mw.body_inertia[ub]), np.sort(f * np.array(seg.trunk_inertia)), rtol=1e-12
    )


def test_waist_joint_servo_sensor_and_imu(models):
    _, m = models
    cfg = _cfg()
    w = cfg.robot.waist
    j = m.joint(WAIST_JOINT)
    assert m.jnt_type[j.id] == mujoco.mjtJoint.mjJNT_HINGE
    assert m.jnt_bodyid[j.id] == m.body(UPPER_BODY).id
    np.testing.assert_array_equal(m.jnt_axis[j.id], [0.0, 0.0, 1.0])
    assert m.jnt_limited[j.id] and tuple(m.jnt_range[j.id]) == tuple(w.position_limit_rad)
    dof = m.jnt_dofadr[j.id]
    assert m.dof_armature[dof] == pytest.approx(cfg.sim.armature)
    assert m.dof_damping[dof] == pytest.approx(cfg.sim.joint_damping)
    a = m.actuator(f"{WAIST_JOINT}_servo")
    assert m.nu == 13 and a.id == 12  # after the 12 leg servos: their ids are unchanged
    assert m.actuator_trnid[a.id, 0] == j.id
    assert m.actuator_gainprm[a.id, 0] == pytest.approx(cfg.sim.kp)
    assert m.actuator_biasprm[a.id, :3] == pytest.approx([0.0, -cfg.sim.kp, -cfg.sim.kv])
    assert tuple(m.actuator_forcerange[a.id]) == (-w.torque_limit_nm, w.torque_limit_nm)
    s = m.sensor(f"{WAIST_JOINT}_q")
    assert m.sensor_type[s.id] == mujoco.mjtSensor.mjSENS_JOINTPOS
    # the IMU stays on the pelvis (the trunk body): the yaw metrics are the pelvis's
    imu = m.site("imu")
    assert m.site_bodyid[imu.id] == m.body("trunk").id
    assert m.site_pos[imu.id][2] == pytest.approx(IMU_HEIGHT)
    assert m.sensor_objid[m.sensor(sensor_name("quat")).id] == imu.id


# ----------------------------------------------------------------- plant
def _plant(cfg, p, m, n=10):
    ref = joint_reference(
        p, m, feedforward_mode="inverse_dynamics", compensate_pads=True, kp=cfg.sim.kp,
        kv=cfg.sim.kv,
    )  # fmt: skip
    pl = Plant(cfg, m, p.joint_names, n, cfg.ground.mu_static)
    pl.reset(ref.q[0], p.pelvis[0], ref.lift0, ref.ctrl(0), (0.0, ref.waist.u[0]))
    return pl, ref


def test_waist_servo_saturates_at_its_torque_and_speed_limits(models, short_plan):
    _, m = models
    cfg = short_plan.config
    w = cfg.robot.waist
    pl, ref = _plant(cfg, short_plan, m)
    assert pl.model.actuator_forcerange[pl.waist_act, 1] == pytest.approx(
        SATURATION_BACKSTOP * w.torque_limit_nm
    )
    pl.step(ref.ctrl(0), 0, 0.3)  # kp * 0.3 = 12 kN*m asked
    assert pl.recording().waist_force[0] == pytest.approx(w.torque_limit_nm, rel=0.01)
    # above the speed limit: no driving torque, braking still available
    pl.data.qvel[pl.waist_dof] = w.velocity_limit_rad_s + 1.0
    pl.step(ref.ctrl(0), 0, 0.3)
    assert pl.recording().waist_force[1] <= 0.01 * w.torque_limit_nm
    pl.data.qvel[pl.waist_dof] = w.velocity_limit_rad_s + 1.0
    pl.step(ref.ctrl(0), 0, -0.3)
    rec = pl.recording()
    assert rec.waist_force[2] == pytest.approx(-w.torque_limit_nm, rel=0.01)
    assert rec.waist_qd[2] == pytest.approx(w.velocity_limit_rad_s + 1.0)
    # without a target the waist holds 0
    pl2, _ = _plant(cfg, short_plan, m)
    pl2.data.qpos[pl2.waist_qadr] = 0.001
    pl2.step(ref.ctrl(0), 0)
    assert pl2.recording().waist_force[0] == pytest.approx(-cfg.sim.kp * 0.001, rel=0.05)


# ----------------------------------------------------------------- inverse dynamics
def test_replay_turns_the_upper_body_and_the_floor_takes_its_reaction(models, short_plan):
    _, m = models
    pw = with_waist(short_plan, AMPLITUDE_FAST)
    qpos, qvel, qacc = replay_states(pw, m)
    j = m.joint(WAIST_JOINT).id
    np.testing.assert_array_equal(qpos[:, m.jnt_qposadr[j]], pw.waist)
    phi_dd = qacc[:, m.jnt_dofadr[j]]
    np.testing.assert_allclose(phi_dd, pw.waist_acc, atol=1e-9)
    assert np.all(replay_states(short_plan, m)[0][:, m.jnt_qposadr[j]] == 0.0)
    a, b = inverse_dynamics(short_plan, m), inverse_dynamics(pw, m)
    # the yaw moment about the vertical through the pelvis (the waist axis)
    P = short_plan.pelvis.copy()
    P[:, 2] = 0.0
    d_mz = b.moment_about(P)[:, 2] - a.moment_about(P)[:, 2]
    cfg = short_plan.config
    f, seg = cfg.robot.waist.upper_body_fraction, cfg.robot.segments
    i_u = f * seg.trunk_inertia[2]
    expected = i_u * phi_dd
    assert np.max(np.abs(expected)) > 5.0  # N*m: a motion that matters
    assert np.max(np.abs(d_mz - expected)) <= YAW_MOMENT_REL_TOL * np.max(np.abs(expected))
    # with the parallel axis term (the mass centre off the axis) it is closer still
    i_axis = i_u + f * cfg.robot.mass.trunk * (seg.trunk_com[0] ** 2 + seg.trunk_com[1] ** 2)
    fit = np.dot(d_mz, phi_dd) / np.dot(phi_dd, phi_dd)
    assert fit == pytest.approx(i_axis, rel=YAW_AXIS_FIT_REL_TOL)
    # the legs' hinge rows do not see it (the pelvis's motion is prescribed), the waist's does
    np.testing.assert_allclose(b.qfrc_joints, a.qfrc_joints, atol=1e-9)
    assert np.max(np.abs(b.qfrc_waist)) > np.max(np.abs(expected))
    assert np.max(np.abs(a.qfrc_waist)) < 2.0  # N*m: the waist only holds the upper body


def test_waist_reference_and_its_absence(models, short_plan):
    m0, m = models
    cfg = short_plan.config
    kw = dict(feedforward_mode="inverse_dynamics", compensate_pads=True, kp=cfg.sim.kp,
              kv=cfg.sim.kv)  # fmt: skip
    p0 = plan(load_config(overrides={"gait.steps": 2, "planner.t_end_stand": 0.2}), 1)
    assert joint_reference(p0, m0, **kw).waist is None
    r = joint_reference(short_plan, m, **kw).waist
    assert np.all(r.q == 0.0) and np.all(r.qd == 0.0)
    pw = with_waist(short_plan, AMPLITUDE)
    r = joint_reference(pw, m, **kw).waist
    np.testing.assert_array_equal(r.q, pw.waist)
    np.testing.assert_allclose(r.qd, np.gradient(pw.waist, pw.dt))
    np.testing.assert_allclose(r.u, r.q + cfg.sim.kv / cfg.sim.kp * r.qd + r.tau_ff / cfg.sim.kp)
    np.testing.assert_allclose(r.tau_ff, inverse_dynamics(pw, m).qfrc_waist)
    r_none = joint_reference(pw, m, **{**kw, "feedforward_mode": "none"}).waist
    assert np.all(r_none.tau_ff == 0.0)


# ----------------------------------------------------------------- simulation
def _check_run(r, pw, tol):
    mt = r.metrics
    assert r.completed, mt["instability"]
    assert mt["strides_completed"] == mt["strides_planned"]
    assert mt["yaw_metrics_body"] == "pelvis"
    assert mt["waist_max_tracking_error_rad"] <= tol
    assert mt["waist_max_abs_angle_rad"] == pytest.approx(np.max(np.abs(pw.waist)), abs=tol)
    assert "waist_yaw" in mt["torque_saturation_frac"]
    assert "waist_yaw" in mt["velocity_saturation_frac"]
    assert mt["max_abs_torque_nm"]["waist_yaw"] == pytest.approx(np.max(np.abs(r.waist["torque"])))
    np.testing.assert_allclose(r.waist["q_ref"], pw.waist[r.plan_index])
    assert r.arrays()["waist_q"].shape == r.t.shape


def test_stabilized_walk_plays_the_waist(short_plan):
    pw = with_waist(short_plan, AMPLITUDE)
    r = simulate(pw)
    _check_run(r, pw, TRACK_TOL)
    assert r.metrics["torque_saturation_frac"]["waist_yaw"] == 0.0
    assert r.metrics["velocity_saturation_frac"]["waist_yaw"] == 0.0
    assert r.metrics["max_abs_yaw_deg"] < 0.5  # the pelvis barely turns


def test_fast_waist_swing_saturates_but_tracks(short_plan):
    """±0.4 rad in 0.51 s: the servo's PD torque at the start of each step carries kp·dt·φ̇
    (the discrete integrator's implicit servo, ≈ 100 N*m at 2.5 rad/s), so it reaches the
    100 N*m limit for part of the swing; the walk and the waist still track."""
    pw = with_waist(short_plan, AMPLITUDE_FAST)
    r = simulate(pw)
    _check_run(r, pw, TRACK_TOL_SATURATED)
    w = short_plan.config.robot.waist
    frac = r.metrics["torque_saturation_frac"]["waist_yaw"]
    assert frac == pytest.approx(
        np.mean(np.abs(r.waist["torque"]) >= SATURATED * w.torque_limit_nm)
    )
    assert r.metrics["torque_saturation_max_frac"] >= frac
    assert np.max(np.abs(r.waist["torque"])) <= w.torque_limit_nm * 1.001


def test_waist_holds_zero_without_a_waist_motion(short_plan):
    r = simulate(short_plan, control="open_loop")
    assert r.completed
    assert r.metrics["waist_max_abs_angle_rad"] < 1e-4
    assert r.metrics["yaw_metrics_body"] == "pelvis"


def test_saved_run_has_the_waist_series_and_metrics(short_plan, tmp_path):
    import json

    pw = with_waist(short_plan, AMPLITUDE)
    r = simulate(pw, control="open_loop")
    npz, js = r.save(tmp_path)
    with np.load(npz) as z:
        assert {"waist_q", "waist_q_ref", "waist_target", "waist_torque"} <= set(z.files)
    mt = json.loads(js.read_text())
    assert mt["yaw_metrics_body"] == "pelvis" and mt["waist_yaw"] is True
    assert mt["waist_max_tracking_error_rad"] <= TRACK_TOL
    assert {"waist_max_abs_angle_rad", "max_abs_waist_feedforward_nm"} <= set(mt)
    assert "waist_yaw" in mt["max_abs_torque_nm"]


def test_waist_waits_with_the_plan_clock(short_plan, models):
    """While a lift-off waits for the load, the waist's target is the held sample's, without
    the rate term (a waist still turning at the lift-off)"""
    cfg = short_plan.config.with_overrides({"sim.stabilizer.liftoff_load_fraction": 0.999})
    p = dataclasses.replace(short_plan, config=cfg)
    phi = np.roll(waist_track(p, AMPLITUDE)[0], -60)  # turning at each lift-off
    pw = dataclasses.replace(p, waist=phi, waist_acc=np.gradient(np.gradient(phi, p.dt), p.dt))
    r = simulate(pw)
    assert r.completed and r.metrics["plan_waits"] >= 1
    wref = joint_reference(
        pw, models[1], feedforward_mode=cfg.sim.feedforward, compensate_pads=False,
        kp=cfg.sim.kp, kv=cfg.sim.kv,
    ).waist  # fmt: skip
    waiting = r.controller["waiting"]
    j = r.plan_index
    np.testing.assert_allclose(r.waist["target"][waiting], wref.u_hold[j[waiting]], atol=1e-12)
    np.testing.assert_allclose(r.waist["target"][~waiting], wref.u[j[~waiting]], atol=1e-12)
    assert np.max(np.abs(wref.qd[j[waiting]])) > 0.1  # rad/s: the hold matters
    # the reference stops dead at each wait, the upper body a little after it
    assert r.metrics["waist_max_tracking_error_rad"] <= TRACK_TOL_WAIT


def test_a_waist_motion_is_not_replanned(short_plan):
    """``sim.step_adjustment: true`` refuses a plan whose upper body turns; ``auto`` (the
    default) walks it with the stabilizer alone and says why."""
    from antislip.errors import ConfigError

    pw = with_waist(short_plan, AMPLITUDE)
    assert pw.config.sim.step_adjustment == "auto"
    on = dataclasses.replace(pw, config=pw.config.with_overrides({"sim.step_adjustment": True}))
    with pytest.raises(ConfigError, match="step_adjustment"):
        simulate(on)
    m = simulate(pw).metrics
    assert m["step_adjustment"] is False and "replans" not in m
    assert "planner.yaw_strategy" in m["step_adjustment_off"]
