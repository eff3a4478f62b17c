"""Tests of the MuJoCo robot built from the config (antislip.sim.model)."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from antislip.config import load_config
from antislip.errors import ConfigError
from antislip.kinematics import JOINT_NAMES, leg_fk
from antislip.planner import plan
from antislip.sim import build_model, build_spec, contact, write_mjcf
from antislip.sim.model import IMU_HEIGHT, foot_body_name, sensor_name

# ----------------------------------------------------------------- named tolerances
MASS_TOL = 1e-9  # kg
COM_TOL = 1e-9  # m, pendulum mass centre vs com_height
FK_TOL = 1e-9  # m and rotation-matrix entries, MuJoCo vs kinematics.leg_fk
XML_TOL = 1e-5  # relative, the written XML rounds numbers to ~6 digits
N_RANDOM_POSES = 20

PRESETS = ("lumped", "distributed")
N_PADS = 2 * 5 * 5


def _cfg(preset: str = "lumped"):
    return load_config(overrides={"robot.mass_distribution": preset})


def _set_pose(model, data, q12, p_world_pelvis, quat_wxyz=(1.0, 0.0, 0.0, 0.0)):
    data.qpos[:] = 0.0
    data.qpos[:3] = p_world_pelvis
    data.qpos[3:7] = quat_wxyz
    for name, value in zip(JOINT_NAMES, q12, strict=True):
        data.qpos[model.jnt_qposadr[model.joint(name).id]] = value
    mujoco.mj_kinematics(model, data)


@pytest.fixture(scope="module", params=PRESETS)
def preset_model(request):
    cfg = _cfg(request.param)
    return cfg, build_model(cfg)


def test_model_compiles_with_expected_structure(preset_model):
    cfg, m = preset_model
    assert m.nu == 12
    assert m.nv == 6 + 12 + N_PADS  # free joint, 12 hinges, one slide per pad
    assert m.opt.timestep == pytest.approx(cfg.sim.timestep)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    for side in ("left", "right"):
        assert len(contact.pad_geom_ids(m, f"{side}_")) == N_PADS // 2
    # Only the pads and the floor collide.
    pads = set(contact.pad_geom_ids(m, "left_")) | set(contact.pad_geom_ids(m, "right_"))
    floor = m.geom("floor").id
    for g in range(m.ngeom):
        if g not in pads and g != floor:
            assert m.geom_contype[g] == 0 and m.geom_conaffinity[g] == 0


def test_total_mass_is_table1_plus_pads(preset_model):
    cfg, m = preset_model
    expected = cfg.robot.m_total + N_PADS * contact.DEFAULT_PAD_MASS
    assert cfg.robot.m_total == pytest.approx(70.0)
    assert float(np.sum(m.body_mass)) == pytest.approx(expected, abs=MASS_TOL)
    r = cfg.robot
    m_foot = r.mass.shank_foot * r.segments.foot_mass_fraction
    assert m.body_mass[m.body("trunk").id] == pytest.approx(r.mass.trunk)
    assert m.body_mass[m.body("left_thigh").id] == pytest.approx(r.mass.thigh)
    assert m.body_mass[m.body("right_shank").id] == pytest.approx(r.mass.shank_foot - m_foot)
    assert m.body_mass[m.body(foot_body_name("left")).id] == pytest.approx(m_foot)
    sub = m.body_subtreemass[m.body("left_thigh").id]
    assert sub == pytest.approx(r.mass.thigh + r.mass.shank_foot + N_PADS / 2 * 0.002)


@pytest.mark.parametrize("preset", PRESETS)
def test_pendulum_com_at_com_height_in_first_posture(preset):
    """Trunk + thighs mass centre at com_height above the floor, right above the pelvis: this
    checks the derived trunk_com together with the thigh mass centres and the geometry."""
    cfg = _cfg(preset).with_overrides({"gait.steps": 2})
    p = plan(cfg, case=1)
    m = build_model(p.config)
    d = mujoco.MjData(m)
    _set_pose(m, d, p.q[0], p.pelvis[0])
    ids = [m.body(n).id for n in ("trunk", "left_thigh", "right_thigh")]
    masses = m.body_mass[ids]
    com = masses @ d.xipos[ids] / masses.sum()
    assert masses.sum() == pytest.approx(cfg.robot.m_pend)
    assert com[2] == pytest.approx(cfg.robot.com_height, abs=COM_TOL)
    assert com[:2] == pytest.approx(p.pelvis[0, :2], abs=COM_TOL)
    # The feet rest on the floor: the pads' lowest points are at z = 0.
    for side in ("left", "right"):
        gids = contact.pad_geom_ids(m, f"{side}_")
        bottoms = d.geom_xpos[gids, 2] - m.geom_size[gids, 0]
        assert bottoms == pytest.approx(np.zeros(len(gids)), abs=1e-9)


def test_bodies_match_leg_fk_for_random_joint_angles():
    cfg = _cfg()
    geo = cfg.robot.geometry
    m = build_model(cfg)
    d = mujoco.MjData(m)
    rng = np.random.default_rng(12345)
    for _ in range(N_RANDOM_POSES):
        q = rng.uniform(-1.2, 1.2, 12)
        quat = rng.normal(size=4)
        quat /= np.linalg.norm(quat)
        base = rng.uniform(-1.0, 1.0, 3)
        _set_pose(m, d, q, base, quat)
        R_wp = d.xmat[m.body("trunk").id].reshape(3, 3)
        for leg, (side, sign) in enumerate((("left", 1.0), ("right", -1.0))):
            hip = base + R_wp @ np.array([0.0, sign * geo.hip_width / 2, 0.0])
            fk = leg_fk(
                q[None, 6 * leg : 6 * leg + 6],
                hip[None],
                R_wp,
                geo.thigh_length,
                geo.shank_length,
            )
            for body, p_key, r_key in (
                (f"{side}_thigh", None, "R_world_thigh"),
                (f"{side}_shank", "p_world_knee", "R_world_shank"),
                (f"{side}_foot", "p_world_ankle", "R_world_foot"),
            ):
                bid = m.body(body).id
                if p_key is not None:
                    np.testing.assert_allclose(d.xpos[bid], fk[p_key][0], atol=FK_TOL)
                np.testing.assert_allclose(d.xmat[bid].reshape(3, 3), fk[r_key][0], atol=FK_TOL)
            site = m.site(f"{side}_ankle").id
            np.testing.assert_allclose(d.site_xpos[site], fk["p_world_ankle"][0], atol=FK_TOL)


def test_joint_and_actuator_order_and_servo_settings():
    cfg = _cfg()
    m = build_model(cfg)
    hinges = [
        mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_JOINT, j)
        for j in range(m.njnt)
        if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_HINGE
    ]
    assert tuple(hinges) == JOINT_NAMES
    axes = {
        "hip_yaw": 2,
        "hip_roll": 0,
        "hip_pitch": 1,
        "knee": 1,
        "ankle_pitch": 1,
        "ankle_roll": 0,
    }
    for name in JOINT_NAMES:
        j = m.joint(name).id
        axis = np.zeros(3)
        axis[axes[name.split("_", 1)[1]]] = 1.0
        np.testing.assert_array_equal(m.jnt_axis[j], axis)
        dof = m.jnt_dofadr[j]
        assert m.dof_armature[dof] == pytest.approx(cfg.sim.armature)
        assert m.dof_damping[dof] == pytest.approx(cfg.sim.joint_damping)
    for a, name in enumerate(JOINT_NAMES):
        assert m.actuator_trnid[a, 0] == m.joint(name).id
        assert m.actuator_gainprm[a, 0] == pytest.approx(cfg.sim.kp)
        assert m.actuator_biasprm[a, :3] == pytest.approx([0.0, -cfg.sim.kp, -cfg.sim.kv])
        assert m.actuator_ctrllimited[a] == 0


def _knee_at(cfg, q_knee: float):
    """The model of ``cfg`` standing upright with its left knee at ``q_knee`` (rad)."""
    m = build_model(cfg)
    d = mujoco.MjData(m)
    d.qpos[3] = 1.0
    j = m.joint("left_knee")
    d.qpos[m.jnt_qposadr[j.id]] = q_knee
    return m, d, j


def test_servo_force_law():
    """tau = kp (u - q) - kv qdot for the position actuators, below the torque limit."""
    cfg = _cfg()
    m, d, j = _knee_at(cfg, 0.3)
    d.qvel[m.jnt_dofadr[j.id]] = -0.07
    d.ctrl[3] = 0.302
    mujoco.mj_forward(m, d)
    tau = cfg.sim.kp * (0.302 - 0.3) + cfg.sim.kv * 0.07
    assert tau < cfg.robot.actuators.torque_limit_nm.knee
    assert d.actuator_force[3] == pytest.approx(tau)


def test_servo_saturates_at_the_torque_limit_and_joints_are_limited():
    """The model's own clamp (forcerange) is the torque limit; the plant saturates earlier,
    in the driver (tests/test_plant.py), and keeps this one as a backstop."""
    cfg = _cfg()
    m, d, j = _knee_at(cfg, 0.3)
    d.ctrl[3] = 0.5  # kp * 0.2 = 8000 N*m asked
    mujoco.mj_forward(m, d)
    assert d.actuator_force[3] == pytest.approx(cfg.robot.actuators.torque_limit_nm.knee)
    lo, hi = cfg.robot.actuators.position_limit_rad.knee
    assert m.jnt_limited[j.id] and tuple(m.jnt_range[j.id]) == (lo, hi)


def test_sensors_and_friction_override():
    cfg = _cfg()
    m = build_model(cfg, mu=0.42)
    for side in ("left", "right"):
        assert m.sensor(sensor_name("force", side)).type == mujoco.mjtSensor.mjSENS_FORCE
        assert m.sensor(sensor_name("torque", side)).type == mujoco.mjtSensor.mjSENS_TORQUE
        assert m.sensor(sensor_name("force", side)).objid == m.site(f"{side}_ankle").id
        ids = contact.pad_geom_ids(m, f"{side}_")
        assert np.allclose(m.geom_friction[ids, 0], 0.42)
    for kind in ("quat", "gyro", "acc"):
        assert m.sensor(sensor_name(kind)).objid == m.site("imu").id
    assert m.site_pos[m.site("imu").id] == pytest.approx([0.0, 0.0, IMU_HEIGHT])
    assert m.geom_friction[m.geom("floor").id, 0] == pytest.approx(0.42)
    m_default = build_model(cfg)
    assert m_default.geom_friction[m_default.geom("floor").id, 0] == pytest.approx(
        cfg.ground.mu_static
    )


def test_polygon_sole_and_negative_mu_are_rejected():
    cfg = load_config(
        overrides={
            "robot.sole.polygon": [[0.12, 0.07], [-0.12, 0.07], [-0.12, -0.07], [0.12, -0.07]]
        }
    )
    with pytest.raises(ConfigError):
        build_spec(cfg)
    with pytest.raises(ConfigError):
        build_spec(_cfg(), mu=-0.1)


@pytest.mark.parametrize("preset", PRESETS)
def test_written_mjcf_reloads(preset, tmp_path):
    cfg = _cfg(preset)
    path = write_mjcf(cfg, tmp_path / "sub" / "robot.xml")
    assert path.is_file()
    assert not [p for p in path.parent.iterdir() if p.name != "robot.xml"]  # no temp files
    text = path.read_text()
    assert 'angle="radian"' in text
    m1 = build_model(cfg)
    m2 = mujoco.MjModel.from_xml_path(str(path))
    assert (m2.nq, m2.nv, m2.nu, m2.nsensordata) == (m1.nq, m1.nv, m1.nu, m1.nsensordata)
    np.testing.assert_allclose(m2.body_mass, m1.body_mass, rtol=XML_TOL)
    np.testing.assert_allclose(m2.body_ipos, m1.body_ipos, rtol=XML_TOL, atol=1e-9)
    np.testing.assert_allclose(m2.body_inertia, m1.body_inertia, rtol=XML_TOL)
    np.testing.assert_allclose(m2.jnt_stiffness, m1.jnt_stiffness, rtol=XML_TOL)
    np.testing.assert_allclose(m2.actuator_biasprm, m1.actuator_biasprm, rtol=XML_TOL)
    assert m2.opt.integrator == m1.opt.integrator and m2.opt.cone == m1.opt.cone
    assert m2.opt.impratio == pytest.approx(m1.opt.impratio)
    d1, d2 = mujoco.MjData(m1), mujoco.MjData(m2)
    q = np.linspace(-0.5, 0.5, 12)
    _set_pose(m1, d1, q, [0.0, 0.0, 0.7])
    _set_pose(m2, d2, q, [0.0, 0.0, 0.7])
    np.testing.assert_allclose(d2.xpos, d1.xpos, atol=1e-6)
