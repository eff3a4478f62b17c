"""The simulated robot of a URDF (`antislip.sim.described`): the same robot as the planner's,
the whole-body ZMP of both against each other, and a short stabilized walk."""

from __future__ import annotations

import json
import warnings
from pathlib import Path

import mujoco
import numpy as np
import pytest

pytest.importorskip("pinocchio")

from conftest import spread_pin  # noqa: E402

from antislip import InfeasibleGait, load_config, plan  # noqa: E402
from antislip.cli import main  # noqa: E402
from antislip.multibody import whole_body  # noqa: E402
from antislip.robot_model import leg_ik_of, robot_parameters  # noqa: E402
from antislip.sim import contact  # noqa: E402
from antislip.sim.inverse import inverse_dynamics  # noqa: E402
from antislip.sim.model import build_model, posture_ctrl, posture_qpos  # noqa: E402

EXAMPLES = Path(__file__).parents[1] / "examples"
ROBOTS = ("romeo", "g1")
ZMP_TOL_M = 2e-3  # the bound on |ZMP_planner − ZMP_MuJoCo| (measured 1.9 / 0.5 mm)
SITE_TOL_M = 1e-9  # the ankle site against pinocchio's ankle joint, same posture


def _cfg(name: str, **over):
    return load_config(EXAMPLES / f"{name}.yaml").with_overrides(over)


def _model(cfg):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return build_model(cfg)


@pytest.mark.parametrize("name", ROBOTS)
def test_the_simulated_robot_is_the_described_one(name):
    """MuJoCo's compile of the URDF has pinocchio's total mass plus the pads, the twelve leg
    servos first, a posture servo on every other hinge, and its ankle sites where pinocchio
    puts the legs' last joints in the walking posture, level."""
    import pinocchio as pin

    cfg = _cfg(name)
    m = _model(cfg)
    p = robot_parameters(cfg.robot)
    ik = leg_ik_of(cfg.robot)
    n_pads = 2 * cfg.sim.pads_nx * cfg.sim.pads_ny
    assert float(np.sum(m.body_mass)) == pytest.approx(
        p.total_mass_kg + n_pads * contact.DEFAULT_PAD_MASS, rel=1e-12
    )
    hinge = mujoco.mjtJoint.mjJNT_HINGE
    hinges = [m.joint(j).name for j in range(m.njnt) if m.jnt_type[j] == hinge]
    assert [m.actuator(a).name for a in range(12)] == [f"{n}_servo" for n in ik.names]
    assert m.nu == len(hinges)
    for s, limits in p.position_limit_rad.items():
        for jn, (lo, hi) in zip(ik.names[:6] if s == "left" else ik.names[6:], limits, strict=True):
            np.testing.assert_allclose(m.jnt_range[m.joint(jn).id], (lo, hi), atol=1e-12)
    # the walking posture in MuJoCo: the base at its planned pose, every joint from pinocchio
    d = mujoco.MjData(m)
    d.qpos[:] = posture_qpos(m)
    q = np.asarray(p.q_walking)
    d.qpos[:3] = q[:3]
    pm = ik.model
    for jn in ik.names:
        d.qpos[m.jnt_qposadr[m.joint(jn).id]] = q[_full_idx(cfg, jn)]
    mujoco.mj_kinematics(m, d)
    data = pm.createData()
    pin.forwardKinematics(pm, data, ik.q_walk)
    for s in ("left", "right"):
        site = m.site(f"{s}_ankle").id
        np.testing.assert_allclose(
            d.site_xpos[site], data.oMi[ik.ankle[s]].translation, atol=SITE_TOL_M
        )
        np.testing.assert_allclose(d.site_xmat[site].reshape(3, 3), np.eye(3), atol=1e-9)
    # the posture servos hold what the keyframe sets
    ctrl = posture_ctrl(m)
    for a in range(12, m.nu):
        j = m.actuator_trnid[a, 0]
        assert ctrl[a] == d.qpos[m.jnt_qposadr[j]]


def _full_idx(cfg, joint: str) -> int:
    from antislip.robot_model import load_description

    r = cfg.robot
    desc = load_description(r.description, {"left": r.feet.left, "right": r.feet.right})
    return desc.model.joints[desc.model.getJointId(joint)].idx_q


def test_meshes_mujoco_cannot_read_are_left_out_with_a_message():
    """Romeo's visuals are COLLADA: the simulated robot leaves them out and says so."""
    with pytest.warns(UserWarning, match=r"20 visual meshes left out"):
        build_model(_cfg("romeo"))


@pytest.mark.parametrize("name", ROBOTS)
def test_whole_body_zmp_of_the_planner_matches_mujoco_inverse_dynamics(name):
    """The planner's whole-body model (pinocchio's bodies) and MuJoCo's inverse dynamics of
    the same kinematic replay (massless pads, as the planner) give the same ZMP: ≤ 2 mm."""
    cfg = _cfg(name, **{"gait.steps": 2})
    p = plan(cfg, case=1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        inv = inverse_dynamics(p, include_pads=False)
    wb = whole_body(cfg, p.pelvis, p.q, p.dt)
    err = np.linalg.norm(inv.zmp - wb.zmp, axis=1)
    assert float(err.max()) <= ZMP_TOL_M


def test_a_short_stabilized_walk_of_romeo(tmp_path):
    """`antislip simulate` of a described robot: two strides of Romeo at a 1 s cycle, planned
    with the multibody model, stabilized on its own sensors: no fall, both strides, the joints
    reported by their URDF names. Its total foot slip is about 0.2 deg, the issue's target
    (touch-down transients, not the swing's moment: max |M_z| / μN r̄ < 1), pinned within its
    measured spread (``docs/results/sim_romeo_short/spread.json``)."""
    out = tmp_path / "run"
    argv = ["simulate", "--config", str(EXAMPLES / "romeo.yaml"), "--quiet", "--out", str(out)]
    for kv in ("gait.steps=2", "gait.cycle=1.0", "planner.model=multibody"):
        argv += ["--set", kv]
    assert main(argv) == 0
    m = json.loads((out / "metrics.json").read_text())
    assert m["control"] == "stabilized" and not m["fell"] and m["instability"] is None
    assert m["strides_completed"] == 2
    stored, tol = spread_pin("sim_romeo_short", "total_foot_yaw_slip_deg")
    assert abs(m["total_foot_yaw_slip_deg"] - stored) <= tol, (m, stored, tol)
    assert m["max_mz_ratio"] < 1.0
    assert "LHipYaw" in m["torque_saturation_frac"]


def _walk(config: Path, **over) -> dict:
    from antislip.sim import simulate

    cfg = load_config(config).with_overrides({"gait.steps": 10, **over})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return simulate(plan(cfg, case=1)).metrics


@pytest.mark.slow
def test_the_readme_romeo_walks_ten_strides_at_a_1s_cycle():
    """README, walking in the simulator: Romeo, 1 s cycle, multibody plan, stabilized."""
    m = _walk(EXAMPLES / "romeo.yaml", **{"gait.cycle": 1.0, "planner.model": "multibody"})
    assert not m["fell"] and m["strides_completed"] == 10
    # docs/results/sim_romeo_slow; the walk is chaotic at this level, so the slip and the yaw
    # are pinned within their measured spread (spread.json beside the result)
    for field in ("total_foot_yaw_slip_deg", "max_abs_yaw_deg"):
        stored, tol = spread_pin("sim_romeo_slow", field)
        assert abs(m[field] - stored) <= tol, (field, m[field], stored, tol)
    assert m["max_mz_ratio"] < 1.0


@pytest.mark.parametrize("fastest", ["fastest_romeo", "fastest_g1", "fastest_g1_multibody"])
@pytest.mark.slow
def test_the_readme_fastest_gaits_fall_in_simulation(fastest):
    """README, walking in the simulator: each robot's fastest slip-free gait, by the three-mass
    and by the multibody model (`docs/results/FASTEST/fastest.yaml`), falls within 10 strides;
    the three-mass gaits with their sole moment past μN r̄ (the G1's multibody one tips, its
    peak 0.93 μN r̄ in the stored run). Which stride it falls in is chaotic (MuJoCo 4.1 → 4.2
    moved it by one or two strides on each robot), so the claim pinned is the fall, before the
    walk's end."""
    results = Path(__file__).parents[1] / "docs" / "results"
    m = _walk(results / fastest / "fastest.yaml")
    assert m["fell"] and m["strides_completed"] < m["strides_planned"] == 10, m
    if not fastest.endswith("_multibody"):
        assert m["max_mz_ratio"] > 1.0, m["max_mz_ratio"]


@pytest.mark.slow
def test_the_readme_romeo_multibody_fastest_gait_does_not_walk_ten_strides():
    """README, walking in the simulator: Romeo's fastest gait by the multibody model sits on the
    yaw limit of the walk it was found on; planned over 10 strides it ends on that limit too,
    on one side or the other by rounding (refused just over it under earlier versions, just
    inside under the lock's). Either way it does not walk: refused within 1e-4 of T_fcri, or
    planned and then fallen within 10 strides with the sole's moment past μN r̄."""
    from antislip.sim import simulate

    results = Path(__file__).parents[1] / "docs" / "results"
    cfg = load_config(results / "fastest_romeo_multibody" / "fastest.yaml")
    try:
        p = plan(cfg.with_overrides({"gait.steps": 10}), case=1)
    except InfeasibleGait as exc:
        assert "yaw friction, multibody model" in str(exc)
        assert exc.required <= exc.available * (1 + 1e-4), (exc.required, exc.available)
        return
    assert p.summary["mz_ratio_max"] <= 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = simulate(p).metrics
    assert m["fell"] and m["strides_completed"] < 10 and m["max_mz_ratio"] > 1.0, m


@pytest.mark.slow
def test_the_readme_zmp_compensation_on_romeo():
    """README: at a 1 s cycle and 0.1 m steps, Romeo's Case 1 (friction swing, compensated ZMP)
    walks and Case 2 (the same swing, no compensation) falls, both stabilized
    (`docs/results/cases_romeo`)."""
    from antislip.sim import simulate

    cfg = load_config(EXAMPLES / "romeo.yaml").with_overrides(
        {"gait.steps": 2, "gait.cycle": 1.0, "gait.step_length": 0.1}
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m1 = simulate(plan(cfg, case=1)).metrics
        m2 = simulate(plan(cfg, case=2)).metrics
    assert not m1["fell"] and m1["strides_completed"] == 2
    # step adjustment (the default) reads a false push here (README, "The four cases on
    # Romeo"); the slip is chaotic, pinned within its measured spread
    stored, tol = spread_pin("cases_romeo", "total_foot_yaw_slip_deg", "spread_case1.json")
    assert abs(m1["total_foot_yaw_slip_deg"] - stored) <= tol, (m1, stored, tol)
    assert m2["fell"] and m2["total_foot_yaw_slip_deg"] > 20.0


# ---------------------------------------------------------------------------------------------
# a described robot's waist (robot.waist_yaw): Romeo's TrunkYaw played from the plan

TRACK_TOL_RAD = 5e-3  # |φ − φ_ref| of Romeo's waist servo over a short open-loop walk


def _romeo_waist(**over):
    return _cfg("romeo", **{"robot.waist_yaw": True, "gait.steps": 2, "gait.cycle": 1.0,
                            "planner.yaw_strategy": "both", **over})  # fmt: skip


def test_romeo_s_trunk_yaw_is_the_simulated_waist():
    """The URDF's TrunkYaw becomes the hinge ``waist_yaw`` (about +z, its URDF range), with
    its servo right after the twelve leg servos (force limit the URDF's effort) and encoder;
    the IMU stays on the base link below it; the whole robot is still the URDF's."""
    from antislip.sim.model import WAIST_JOINT, has_waist

    cfg = _romeo_waist()
    m = _model(cfg)
    assert has_waist(m)
    j = m.joint(WAIST_JOINT)
    assert m.body(m.jnt_bodyid[j.id]).name == "torso"
    np.testing.assert_array_equal(m.jnt_axis[j.id], [0.0, 0.0, 1.0])
    np.testing.assert_allclose(m.jnt_range[j.id], cfg.robot.waist.position_limit_rad)
    a = m.actuator(f"{WAIST_JOINT}_servo")
    assert a.id == 12 and m.actuator_trnid[a.id, 0] == j.id
    assert m.actuator_forcerange[a.id, 1] == pytest.approx(cfg.robot.waist.torque_limit_nm)
    assert m.sensor(f"{WAIST_JOINT}_q") is not None
    assert m.site_bodyid[m.site("imu").id] == m.body("trunk").id
    pads = sum(m.body_mass[b] for b in range(m.nbody) if "pad" in m.body(b).name)
    assert float(np.sum(m.body_mass)) - pads == pytest.approx(
        robot_parameters(cfg.robot).total_mass_kg, rel=1e-9
    )
    assert "TrunkYaw" not in [m.joint(i).name for i in range(m.njnt)]


def test_the_planned_upper_body_s_yaw_moment_is_mujoco_s():
    """The multibody model's floor moment with the waist turning (planner side, pinocchio's
    bodies) equals MuJoCo's inverse dynamics of the same motion (the URDF compiled by MuJoCo):
    the yaw moment about the pelvis's vertical in RMS within 2 % of its largest value (the
    two difference schemes disagree for a sample where the bang-coast-bang's s̈ jumps), six
    times closer than the model that leaves the waist at 0, and the ZMP within the bound of
    the robot without the waist but at those few samples."""
    cfg = _romeo_waist(**{"gait.steps": 1})
    p = plan(cfg)
    assert np.max(np.abs(p.waist)) > 0.1
    wb = whole_body(cfg, p.pelvis, p.q, p.dt, None, p.waist)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        inv = inverse_dynamics(p, include_pads=False)
    P = p.pelvis.copy()
    P[:, 2] = 0.0
    ours, theirs = wb.moment_about(P)[:, 2], inv.moment_about(P)[:, 2]
    still = whole_body(cfg, p.pelvis, p.q, p.dt).moment_about(P)[:, 2]

    def rms(x):
        return float(np.sqrt(np.mean(x[2:-2] ** 2)))  # the differences' end samples left out

    assert rms(ours - theirs) <= 0.02 * np.max(np.abs(theirs))
    assert rms(still - theirs) >= 6.0 * rms(ours - theirs)
    err = np.linalg.norm(wb.zmp - inv.zmp, axis=1)  # spikes of ≤ 1 cm at the s̈ jumps only
    assert np.percentile(err, 99.5) <= ZMP_TOL_M and rms(err) <= 0.25 * ZMP_TOL_M


def test_romeo_s_waist_follows_the_plan_open_loop():
    """An open-loop walk plays the planned waist: TrunkYaw follows φ_ref within 5 mrad, and the
    yaw metrics are the pelvis's (the base link's IMU), which metrics.json says."""
    from antislip.sim import simulate

    cfg = _romeo_waist(**{"sim.control": "open_loop"})
    p = plan(cfg)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = simulate(p).metrics
    assert m["yaw_metrics_body"] == "pelvis"
    assert m["waist_max_abs_angle_rad"] == pytest.approx(np.max(np.abs(p.waist)), abs=0.01)
    assert m["waist_max_tracking_error_rad"] < TRACK_TOL_RAD
    assert "waist_yaw" in m["torque_saturation_frac"]
