"""Robots from their URDF (`antislip.robot_model`): legs, feet, three masses, sole, limits."""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

pytest.importorskip("pinocchio")

from conftest import spread_pin  # noqa: E402

from antislip import load_config  # noqa: E402
from antislip.cli import main  # noqa: E402
from antislip.robot_model import (  # noqa: E402
    load_description,
    package_dirs,
    resolve_path,
    robot_parameters,
)

EXAMPLES = Path(__file__).parents[1] / "examples"
ROBOTS = {
    # config, hip axes, left leg joints
    "romeo": ("romeo.yaml", ("yaw", "roll", "pitch")),
    "g1": ("g1.yaml", ("pitch", "roll", "yaw")),
}


def _params(name: str):
    return robot_parameters(load_config(EXAMPLES / ROBOTS[name][0]).robot)


def _urdf_masses(path: Path, hip_joints: dict[str, str], knees: dict[str, str]):
    """Hand sums over the URDF's links: total, trunk (not below a hip joint), thigh (below
    the hip, not below the knee) and shank + foot (below the knee), per side."""
    root = ET.parse(path).getroot()
    mass = {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in root.findall("link")
        if link.find("inertial/mass") is not None
    }
    children: dict[str, list[str]] = {}
    child_of_joint = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
        child_of_joint[j.get("name")] = j.find("child").get("link")

    def below(link: str) -> set[str]:
        out, todo = set(), [link]
        while todo:
            k = todo.pop()
            out.add(k)
            todo += children.get(k, [])
        return out

    total = sum(mass.values())
    legs, out = set(), {}
    for side in ("left", "right"):
        leg = below(child_of_joint[hip_joints[side]])
        shank = below(child_of_joint[knees[side]])
        legs |= leg
        out[side] = (
            sum(mass.get(k, 0.0) for k in leg - shank),
            sum(mass.get(k, 0.0) for k in shank),
        )
    trunk = sum(m for k, m in mass.items() if k not in legs)
    return total, trunk, out


@pytest.mark.parametrize("name", list(ROBOTS))
def test_three_masses_equal_hand_sums_over_the_urdf_links(name):
    p = _params(name)
    hips = {s: p.leg_joints[s][0] for s in ("left", "right")}
    knees = {s: p.leg_joints[s][3] for s in ("left", "right")}
    total, trunk, legs = _urdf_masses(Path(p.source), hips, knees)
    assert p.total_mass_kg == pytest.approx(total, rel=1e-9)
    assert p.trunk_mass_kg == pytest.approx(trunk, rel=1e-9)
    assert p.thigh_mass_kg == pytest.approx(np.mean([legs[s][0] for s in legs]), rel=1e-9)
    assert p.shank_foot_mass_kg == pytest.approx(np.mean([legs[s][1] for s in legs]), rel=1e-9)
    assert p.trunk_mass_kg + 2 * (p.thigh_mass_kg + p.shank_foot_mass_kg) == pytest.approx(
        p.total_mass_kg, rel=1e-9
    )


@pytest.mark.parametrize("name", list(ROBOTS))
def test_legs_joint_orders_sole_and_limits(name):
    p = _params(name)
    hip_axes = ROBOTS[name][1]
    for side in ("left", "right"):
        assert p.joint_axes[side] == (*hip_axes, "pitch", "pitch", "roll")
        assert len(p.leg_joints[side]) == 6
        assert all(t > 0 for t in p.torque_limit_nm[side])
        assert all(lo < hi for lo, hi in p.position_limit_rad[side])
    assert p.leg_joints["left"] != p.leg_joints["right"]
    poly = np.asarray(p.sole_polygon_m)
    # convex and counter-clockwise, and the ankle stands on it
    d = np.roll(poly, -1, axis=0) - poly
    e = np.roll(d, -1, axis=0)
    assert np.all(d[:, 0] * e[:, 1] - d[:, 1] * e[:, 0] > 0)
    assert poly[:, 0].min() < 0 < poly[:, 0].max() and poly[:, 1].min() < 0 < poly[:, 1].max()
    assert 0.0 < p.ankle_height_m < p.hip_height_m < p.com_height_m + 0.5
    assert 0.05 < p.hip_width_m < 0.4 and 0.1 < p.leg_share < 0.4


def test_the_walking_posture_is_the_stated_reach():
    """A lower stance fraction bends the knees more: the hips and the pendulum sink."""
    base = load_config(EXAMPLES / "romeo.yaml", {"robot.stance_reach_fraction": 0.84})
    hi = robot_parameters(base.robot)
    lo = robot_parameters(base.with_overrides({"robot.stance_reach_fraction": 0.75}).robot)
    reach = hi.thigh_length_m + hi.shank_length_m
    assert hi.hip_height_m - lo.hip_height_m == pytest.approx(0.09 * reach, rel=0.05)
    assert lo.com_height_m < hi.com_height_m


def test_feet_are_found_by_name_when_not_given():
    cfg = load_config(
        overrides={
            "robot.description": "package://example-robot-data/robots/romeo_description/urdf/"
            "romeo_small.urdf"
        }
    )
    assert robot_parameters(cfg.robot).feet == {"left": "l_sole", "right": "r_sole"}


def test_paths_resolve_relative_to_the_config_and_through_package_uris(tmp_path):
    urdf = resolve_path(
        "package://example-robot-data/robots/romeo_description/urdf/romeo_small.urdf"
    )
    assert urdf.is_file() and any(str(urdf).startswith(d) for d in package_dirs())
    (tmp_path / "robot.urdf").write_text(urdf.read_text())
    (tmp_path / "cfg.yaml").write_text("robot: {description: robot.urdf}\n")
    cfg = load_config(tmp_path / "cfg.yaml")
    assert cfg.robot.description == str(tmp_path / "robot.urdf")


def test_robot_command_prints_json_with_the_total(capsys):
    assert main(["robot", "--json", "--config", str(EXAMPLES / "g1.yaml")]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["total_mass_kg"] == pytest.approx(_params("g1").total_mass_kg)
    assert d["sole_source"].startswith("collision geometry")
    assert d["source"].startswith("package://")  # as configured: portable
    square = "[[0.1,0.05],[-0.1,0.05],[-0.1,-0.05],[0.1,-0.05]]"
    argv = ["robot", "--json", "--config", str(EXAMPLES / "g1.yaml")]
    assert main([*argv, "--set", f"robot.sole.polygon={square}"]) == 0
    assert json.loads(capsys.readouterr().out)["sole_source"] == "config"  # the config wins
    assert main(["robot", "--json"]) == 0  # the Table 1 robot
    assert json.loads(capsys.readouterr().out)["total_mass_kg"] == pytest.approx(70.0)


ROMEO = "package://example-robot-data/robots/romeo_description/urdf/romeo_small.urdf"


def _broken(tmp_path: Path, what: str) -> str:
    text = resolve_path(ROMEO).read_text()
    if what == "malformed":
        text = text[: len(text) // 2]
    elif what == "missing mesh":
        text = text.replace("collision/LAnkleRoll.dae", "collision/NoSuchMesh.dae")
    p = tmp_path / f"{what.replace(' ', '_')}.urdf"
    p.write_text(text)
    return str(p)


@pytest.mark.parametrize(
    "sets, needle",
    [
        (["robot.description={malformed}"], "not a valid URDF"),
        (["robot.description={missing mesh}"], "collision geometry"),
        (["robot.description=/no/such/robot.urdf"], "file not found"),
        (["robot.description=package://nowhere/robot.urdf"], "package not found"),
        ([f"robot.description={ROMEO}", "robot.feet.left=LKneePitchLink"], "a leg needs 6"),
        ([f"robot.description={ROMEO}", "robot.feet.left=no_link"], "no such link"),
        ([f"robot.description={ROMEO}", "robot.posture.NoJoint=0.1"], "no such joint"),
        ([f"robot.description={ROMEO}", "robot.posture.LHipYaw=0.1"], "leg joint"),
        (["robot.feet.left=l_sole"], "needs robot.description"),
    ],
)
def test_descriptions_that_cannot_serve_are_one_line_exit_2(sets, needle, tmp_path, capsys):
    files = {f"{{{w}}}": _broken(tmp_path, w) for w in ("malformed", "missing mesh")}
    argv = ["robot"]
    for s in sets:
        for k, v in files.items():
            s = s.replace(k, v)
        argv += ["--set", s]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and needle in err, err


# ---------------------------------------------------------------------------------------------
# the leg IK

FK_TOL = 1e-6  # FK of the IK's answer against its target, m and rad (the tolerance)
SAME_AS_NEWTON_RAD = 1e-8  # the IK against the former per-sample Newton (its 1e-10 stop)
SIDES = ("left", "right")


def _ik(cfg_or_name):
    from antislip.robot_model import leg_ik_of

    cfg = cfg_or_name
    if isinstance(cfg_or_name, str):
        cfg = load_config(EXAMPLES / ROBOTS[cfg_or_name][0])
    return leg_ik_of(cfg.robot)


def _walk(ik, n: int = 600):
    """t, base and ankle targets that move the base and swing both ankles about the walking
    posture."""
    import pinocchio as pin

    pin.forwardKinematics(ik.model, ik.data, ik.q_walk)
    ankle0 = {s: ik.data.oMi[ik.ankle[s]].translation.copy() for s in SIDES}
    t = np.arange(n) * 1e-3
    base = ik.q_walk[:3] + np.stack([0.1 * np.sin(t), 0.01 * np.sin(3 * t), -0.01 * t], 1)
    swing = np.stack([0.08 * np.sin(4 * t), 0 * t, 0.03 * np.abs(np.sin(4 * t))], 1)
    return t, base, {"left": ankle0["left"] + swing, "right": ankle0["right"] - swing * [1, 0, 0]}


def _fk_error(ik, base, ankles, q, every: int = 1) -> float:
    """The largest error of pinocchio's FK of ``q`` against the targets, m or rad."""
    import pinocchio as pin

    m, d = ik.model, ik.data
    worst = 0.0
    for k in range(0, len(base), every):
        qq = ik.q_walk.copy()
        qq[:3] = base[k]
        for c, s in enumerate(SIDES):
            qq[ik.idx_q[s]] = q[k, 6 * c : 6 * c + 6]
        pin.forwardKinematics(m, d, qq)
        for s in SIDES:
            M = d.oMi[ik.ankle[s]]
            worst = max(worst, np.abs(M.translation - ankles[s][k]).max())
            worst = max(worst, np.abs(pin.log3(M.rotation.T @ ik.R_ankle[s])).max())
    return worst


@pytest.mark.parametrize("name", list(ROBOTS))
def test_leg_ik_round_trip_for_each_joint_order(name):
    """FK of the IK's answer meets the target to 1e-6 m and 1e-6 rad along a trajectory that
    moves the base and both ankles (yaw-roll-pitch Romeo by the closed form, pitch-roll-yaw G1,
    whose hip axes are offset, by Newton)."""
    ik = _ik(name)
    assert ik.method == {s: {"romeo": "analytic", "g1": "numerical"}[name] for s in SIDES}
    t, base, ankles = _walk(ik)
    q = ik.solve(t, base, ankles)
    assert _fk_error(ik, base, ankles, q, every=7) < FK_TOL


def test_why_the_g1_leg_is_solved_numerically():
    """The G1's hip axes miss each other by 1.8 cm and its ankle roll axis sits 1.8 cm below
    the pitch axis: no closed form, and ``why`` says so."""
    ik = _ik("g1")
    assert "hip axes do not meet" in ik.why["left"] and "ankle axes" in ik.why["left"]
    assert _ik("romeo").why == {"left": "", "right": ""}


@pytest.mark.parametrize("name", list(ROBOTS))
def test_leg_ik_equals_the_former_per_sample_newton_on_the_example_plans(name):
    """The vectorised IK (closed form on Romeo, batched Newton on the G1) gives the former
    per-sample Newton's joints to 1e-8 rad on each example robot's default plan."""
    from antislip import plan

    p = plan(load_config(EXAMPLES / ROBOTS[name][0]), case=1)
    ik = _ik(name)
    ankles = {"left": p.ankle_left, "right": p.ankle_right}
    q_old = ik._solve_newton(p.t, p.pelvis, ankles)
    np.testing.assert_array_equal(p.q, ik.solve(p.t, p.pelvis, ankles))
    assert np.abs(p.q - q_old).max() < SAME_AS_NEWTON_RAD


def test_leg_chain_fk_and_jacobian_are_pinocchio_s():
    """The numpy FK of a leg (fixed placements and joint rotations) is pinocchio's at random
    angles, and its Jacobian the central differences of that FK."""
    import pinocchio as pin

    for name in ROBOTS:
        ik = _ik(name)
        rng = np.random.default_rng(3)
        for s in SIDES:
            leg = ik.legs[s]
            q = leg.q_walk[:, None] + rng.uniform(-0.6, 0.6, (6, 20))
            p, R, origins, axes = leg.fk(q, frames=True)
            for k in range(q.shape[1]):
                qq = ik.q_walk.copy()
                qq[ik.idx_q[s]] = q[:, k]
                pin.forwardKinematics(ik.model, ik.data, qq)
                M = ik.data.oMi[ik.ankle[s]]
                world = qq[:3] + leg.t_BH + leg.R_wH @ p[:, k]
                np.testing.assert_allclose(world, M.translation, atol=1e-12)
                np.testing.assert_allclose(leg.R_wH @ R[:, :, k], M.rotation, atol=1e-12)
            J = leg.jacobian(p, origins, axes)
            h = 1e-6
            for i in range(6):
                dq = np.zeros((6, 1))
                dq[i] = h
                (pp, Rp), (pm, Rm) = leg.fk(q + dq), leg.fk(q - dq)
                np.testing.assert_allclose(J[:, :3, i].T, (pp - pm) / (2 * h), atol=1e-8)
                # the rotation vector's rate: vee(dR Rᵀ)
                W = np.einsum("ijn,kjn->ikn", Rp - Rm, R) / (2 * h)
                w = np.stack([W[2, 1], W[0, 2], W[1, 0]])
                np.testing.assert_allclose(J[:, 3:, i].T, w, atol=1e-8)


AXES = {"roll": "1 0 0", "pitch": "0 1 0", "yaw": "0 0 1"}
ORDERS = [("yaw", "roll", "pitch"), ("pitch", "roll", "yaw"), ("roll", "pitch", "yaw")]


def _biped_urdf(hip_order: tuple[str, str, str], offsets: str) -> str:
    """A pelvis and two six-joint legs: the hip axes in ``hip_order``, then knee pitch, ankle
    pitch and ankle roll. ``offsets``: ``none`` (every hip axis through one point, the ankle
    axes too); ``hip`` (the second and third hip joints off the axes before them, as on the
    G1); ``along`` (the second hip joint moved along the first axis and the ankle roll joint
    along its own, so that the axes still meet, the knee forward and outward of the hip, the
    third hip axis tilted 0.1 rad about x and the knee tilted back)."""

    def link(name: str, mass: float, z: float, box: str | None = None) -> str:
        col = ""
        if box:
            col = (f'<collision><origin xyz="0.03 0 -0.05"/><geometry><box size="{box}"/>'
                   "</geometry></collision>")  # fmt: skip
        return (f'<link name="{name}"><inertial><origin xyz="0 0 {z}"/><mass value="{mass}"/>'
                '<inertia ixx="0.02" iyy="0.02" izz="0.01" ixy="0" ixz="0" iyz="0"/>'
                f"</inertial>{col}</link>")  # fmt: skip

    def joint(name: str, parent: str, child: str, xyz: str, axis: str, rpy: str) -> str:
        return (f'<joint name="{name}" type="revolute"><parent link="{parent}"/>'
                f'<child link="{child}"/><origin xyz="{xyz}" rpy="{rpy}"/><axis xyz="{axis}"/>'
                '<limit lower="-2.5" upper="2.5" effort="200" velocity="10"/></joint>')  # fmt: skip

    parts = [link("pelvis", 12.0, 0.1)]
    for s, y in (("l", 1.0), ("r", -1.0)):
        xyz = [f"0 {0.1 * y} -0.05", "0 0 0", "0 0 0", "0 0 -0.3", "0 0 -0.3", "0 0 0"]
        rpy = ["0 0 0"] * 6
        if offsets == "hip":
            xyz[1:3] = [f"0 {0.03 * y} -0.01", "0.025 0 -0.01"]
        elif offsets == "along":
            along = {"roll": "0.02 0 0", "pitch": f"0 {0.02 * y} 0", "yaw": "0 0 -0.04"}
            xyz[1] = along[hip_order[0]]
            xyz[3:] = [f"0.02 {0.01 * y} -0.3", "-0.01 0 -0.29", "0.02 0 0"]
            rpy[2:4] = ["0.1 0 0", "-0.1 0 0"]
        names = [f"{s}_hip_{a}" for a in hip_order] + [f"{s}_knee", f"{s}_ankle_pitch",
                                                       f"{s}_ankle_roll"]  # fmt: skip
        axes = [AXES[a] for a in hip_order] + [AXES["pitch"], AXES["pitch"], AXES["roll"]]
        parent = "pelvis"
        for k in range(6):
            child = f"{s}_foot" if k == 5 else f"{names[k]}_link"
            box = "0.22 0.1 0.02" if k == 5 else None
            parts.append(link(child, 2.0 if k < 5 else 1.0, -0.15 if k in (2, 3) else 0.0, box))
            parts.append(joint(names[k], parent, child, xyz[k], axes[k], rpy[k]))
            parent = child
    return '<robot name="biped">' + "".join(parts) + "</robot>"


@pytest.mark.parametrize("offsets", ["none", "along", "hip"])
@pytest.mark.parametrize("order", ORDERS, ids="-".join)
def test_leg_ik_of_synthetic_legs_for_each_hip_order(order, offsets, tmp_path):
    """Yaw-roll-pitch, pitch-roll-yaw and roll-pitch-yaw hips: the closed form where the hip
    axes meet (offsets along the axes, along the thigh and the shank, a tilted axis allowed),
    Newton where they do not; FK meets the targets to 1e-6 and the answer is the former
    per-sample Newton's to 1e-8 rad."""
    path = tmp_path / f"{'_'.join(order)}_{offsets}.urdf"
    path.write_text(_biped_urdf(order, offsets))
    cfg = load_config(
        overrides={
            "robot.description": str(path),
            "robot.feet.left": "l_foot",
            "robot.feet.right": "r_foot",
        }  # fmt: skip
    )
    assert robot_parameters(cfg.robot).joint_axes["left"] == (*order, "pitch", "pitch", "roll")
    ik = _ik(cfg)
    expected = "numerical" if offsets == "hip" else "analytic"
    assert ik.method == {"left": expected, "right": expected}, ik.why
    t, base, ankles = _walk(ik)
    q = ik.solve(t, base, ankles)
    assert _fk_error(ik, base, ankles, q, every=11) < FK_TOL
    assert np.abs(q - ik._solve_newton(t, base, ankles)).max() < SAME_AS_NEWTON_RAD


@pytest.mark.parametrize("side", SIDES)
@pytest.mark.parametrize("name", list(ROBOTS))
def test_an_ankle_out_of_reach_names_the_leg_and_the_first_time(name, side):
    """Both solvers raise UnreachablePose for the first sample out of reach (left leg first),
    with the leg, the time and the shortfall."""
    from antislip import UnreachablePose

    ik = _ik(name)
    t, base, ankles = _walk(ik, 200)
    far = ankles[side].copy()
    far[120:150, 2] -= 0.3  # 30 cm lower than the stance: past the reach
    ankles = {**ankles, side: far}
    with pytest.raises(UnreachablePose) as ei:
        ik.solve(t, base, ankles)
    assert ei.value.leg == side and ei.value.t_s == pytest.approx(t[120])
    assert ei.value.distance_short_m > 0
    with pytest.raises(UnreachablePose) as old:
        ik._solve_newton(t, base, ankles)
    assert (old.value.leg, old.value.t_s) == (ei.value.leg, ei.value.t_s)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    name=st.sampled_from(list(ROBOTS)),
    dx=st.floats(-0.15, 0.15),
    dy=st.floats(-0.05, 0.05),
    dz=st.floats(-0.05, 0.08),
    base=st.tuples(st.floats(-0.03, 0.03), st.floats(-0.03, 0.03), st.floats(-0.04, 0.01)),
)
def test_property_leg_ik_meets_any_reachable_target(name, dx, dy, dz, base):
    """Any ankle target about the stance, any base shift: FK of the answer meets the target to
    1e-6, the same answer as the former Newton's, or both call the pose unreachable."""
    from antislip import UnreachablePose

    ik = _ik(name)
    t, b, ankles = _walk(ik, 3)
    b = b[:1] + np.asarray(base)
    ankles = {"left": ankles["left"][:1] + [dx, dy, dz], "right": ankles["right"][:1]}
    try:
        q_old = ik._solve_newton(t[:1], b, ankles)
    except UnreachablePose:
        with pytest.raises(UnreachablePose):
            ik.solve(t[:1], b, ankles)
        return
    q = ik.solve(t[:1], b, ankles)
    assert _fk_error(ik, b, ankles, q) < FK_TOL
    assert np.abs(q - q_old).max() < SAME_AS_NEWTON_RAD


def test_a_joint_limit_that_blocks_the_plan_names_leg_joint_and_time():
    """Romeo at the Table 1 robot's posture (84 % of the reach) needs more ankle pitch than
    its -0.52 rad."""
    from antislip import InfeasibleGait, plan

    cfg = load_config(EXAMPLES / "romeo.yaml", {"robot.stance_reach_fraction": 0.84})
    with pytest.raises(InfeasibleGait, match=r"left leg's LAnklePitch.*at t = \d") as ei:
        plan(cfg.with_overrides({"gait.steps": 2}), case=1)
    assert "\n" not in str(ei.value)


def test_a_described_robot_plans_slip_free_with_its_own_joints():
    from antislip import plan

    cfg = load_config(EXAMPLES / "g1.yaml", {"gait.steps": 2})
    p = plan(cfg, case=1)
    assert p.joint_names[0] == "left_hip_pitch_joint" and len(p.joint_names) == 12
    assert np.all(np.abs(p.mz_required) <= p.t_fcri + 1e-9)
    assert p.config.robot.mass.trunk == pytest.approx(_params("g1").trunk_mass_kg)
    assert p.summary["zmp_model_err_rms_m"][0] < 0.005


def test_a_loaded_description_names_its_legs():
    d = load_description(ROMEO)
    assert d.legs["left"][0] == "LHipYaw" and d.legs["right"][-1] == "RAnkleRoll"


@pytest.mark.parametrize("name", ["table1", "romeo", "g1"])
def test_the_readme_robot_table_is_what_antislip_robot_prints(name, capsys):
    """docs/results/robot_*.json (the README's table) is what the command prints today."""
    stored = json.loads((EXAMPLES.parent / "docs" / "results" / f"robot_{name}.json").read_text())
    argv = ["robot", "--json"]
    if name != "table1":
        argv += ["--config", str(EXAMPLES / f"{name}.yaml")]
    assert main(argv) == 0
    now = json.loads(capsys.readouterr().out)
    for key in ("total_mass_kg", "trunk_mass_kg", "thigh_mass_kg", "shank_foot_mass_kg",
                "com_height_m", "hip_width_m", "ankle_height_m", "t_fcri_nm"):  # fmt: skip
        assert now[key] == pytest.approx(stored[key], rel=1e-9), key
    np.testing.assert_allclose(now["sole_polygon_m"], stored["sole_polygon_m"], rtol=1e-9)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_readme_limits_of_each_robot(name, capsys):
    """docs/results/limits_<robot>.json: the minimum slip-free cycle of the example config."""
    stored = json.loads((EXAMPLES.parent / "docs" / "results" / f"limits_{name}.json").read_text())
    assert main(["limits", "--json", "--config", str(EXAMPLES / f"{name}.yaml")]) == 0
    now = json.loads(capsys.readouterr().out)
    keys = ("t_fcri_nm", "step_cycle_bound_s", "step_cycle_min_s", "speed_max_kmh")
    for key in (*keys, "step_cycle_min_limit_surface_s"):  # the coupled limit's too (README)
        assert now[key] == pytest.approx(stored[key], rel=1e-9), key


@pytest.mark.slow
@pytest.mark.parametrize("name", list(ROBOTS))
def test_the_readme_fastest_gait_of_each_robot(name):
    """The optimiser finds the stored fastest slip-free gait again (README table), within the
    spread a local optimiser shows (``fastest_<robot>/spread.json``: 3x the largest change under
    nm shifts of the plan's pelvis, in the lock's and the newest versions), with every
    constraint met; G1's is bound by yaw friction, Romeo's by a joint speed."""
    from antislip.fastest import fastest_gait

    stored = json.loads(
        (EXAMPLES.parent / "docs" / "results" / f"fastest_{name}" / "fastest.json").read_text()
    )
    kmh, tol = spread_pin(f"fastest_{name}", "speed_kmh")
    assert kmh == stored["speed_kmh"]  # the spread was measured on the stored result
    f = fastest_gait(load_config(EXAMPLES / ROBOTS[name][0]))
    assert abs(f.speed_kmh - kmh) <= tol, (f.speed_kmh, kmh, tol)
    assert all(v >= -1e-9 for v in f.constraints.values()), f.constraints
    binding = {"g1": "yaw friction", "romeo": "joint_velocity"}[name]
    assert f.active[0].startswith(binding), f.active


def test_whole_body_model_of_a_described_robot_matches_pinocchio_centroidal_dynamics():
    """The multibody ZMP and yaw moment of a G1 plan (every body, the arms and torso merged
    at the posture) against pinocchio's centroidal momentum rate of the same motion: the ZMP
    to 0.05 mm (measured 0.014 mm at most; the two take the finite differences differently)
    and M_z about the origin to 1e-3 N*m."""
    import pinocchio as pin

    from antislip import plan
    from antislip.multibody import whole_body
    from antislip.robot_model import leg_ik_of

    cfg = load_config(EXAMPLES / "g1.yaml", {"gait.steps": 2})
    p = plan(cfg, case=1)
    wb = whole_body(cfg, p.pelvis, p.q, p.dt)
    ik = leg_ik_of(cfg.robot)
    m = ik.model
    d = m.createData()
    cols = ik.idx_q["left"] + ik.idx_q["right"]
    mass = sum(inertia.mass for inertia in m.inertias)
    g = np.array([0.0, 0.0, cfg.planner.gravity])

    def q_at(k: int) -> np.ndarray:
        q = ik.q_walk.copy()
        q[:3] = p.pelvis[k]
        q[cols] = p.q[k]
        return q

    for k in range(2900, 5200, 77):
        qm, q0, qp = q_at(k - 1), q_at(k), q_at(k + 1)
        v = pin.difference(m, qm, qp) / (2 * p.dt)
        a = (pin.difference(m, q0, qp) - pin.difference(m, qm, q0)) / p.dt**2
        pin.computeCentroidalMomentumTimeVariation(m, d, q0, v, a)
        force = d.dhg.linear + mass * g
        m0 = np.cross(pin.centerOfMass(m, d, q0), force) + d.dhg.angular
        np.testing.assert_allclose(wb.zmp[k], [-m0[1] / force[2], m0[0] / force[2]], atol=5e-5)
        assert abs(wb.moment_origin[k, 2] - m0[2]) < 1e-3


def test_the_multibody_planner_corrects_a_described_robot():
    """planner.model: multibody on the G1: the whole-body ZMP meets the reference within
    planner.mb_tol in single support and |M_z| <= T_fcri by the whole-body model."""
    from antislip import plan

    cfg = load_config(
        EXAMPLES / "g1.yaml", {"gait.steps": 2, "planner.model": "multibody", "gait.cycle": 0.5}
    )
    p = plan(cfg, case=1)
    assert max(p.summary["zmp_model_err_max_m"]) <= cfg.planner.mb_tol
    assert p.summary["mz_ratio_max"] <= 1.0


@pytest.mark.slow
def test_the_readme_multibody_minimum_cycle_of_the_g1():
    """docs/results/limits_g1_multibody.json: the G1's multibody slip-free minimum plans, and
    one sample less of single support does not."""
    from antislip import InfeasibleGait, plan

    stored = json.loads(
        (EXAMPLES.parent / "docs" / "results" / "limits_g1_multibody.json").read_text()
    )
    cfg = load_config(EXAMPLES / "g1.yaml", {"planner.model": "multibody"})
    r, dt = cfg.gait.double_support_ratio, cfg.planner.dt
    p = plan(cfg.with_overrides({"gait.cycle": stored["step_cycle_min_s"]}), case=1)
    assert p.summary["mz_ratio_max"] <= 1.0
    with pytest.raises(InfeasibleGait, match="yaw friction"):
        plan(cfg.with_overrides({"gait.cycle": stored["step_cycle_min_s"] - dt / (1 - r)}), case=1)


@pytest.mark.parametrize("name", list(ROBOTS))
def test_link_motions_equal_pinocchio_forward_kinematics(name):
    """The multibody model's bodies of a described robot, all samples at once from the legs'
    chains, equal pinocchio's forward kinematics sample by sample (1e-12 m, 1e-12)."""
    from antislip import plan
    from antislip.robot_model import _link_motions_pinocchio, link_motions

    cfg = load_config(EXAMPLES / ROBOTS[name][0]).with_overrides({"gait.steps": 1})
    p = plan(cfg, case=1)
    fast = link_motions(cfg.robot, p.pelvis, p.q)
    ref = _link_motions_pinocchio(cfg.robot, p.pelvis, p.q)
    assert [b.link.name for b in fast] == [b.link.name for b in ref]
    for a, b in zip(fast, ref, strict=True):
        np.testing.assert_allclose(a.c, b.c, atol=1e-12)
        np.testing.assert_allclose(a.R, b.R, atol=1e-12)


def test_turning_a_described_robot_is_refused_by_name():
    """Turning needs the Table 1 robot for now (the described IK takes no yaw): one line."""
    from antislip import ConfigError

    with pytest.raises(ConfigError, match="gait.turn_per_step") as ei:
        load_config(EXAMPLES / "g1.yaml", {"gait.turn_per_step": 0.2})
    assert "\n" not in str(ei.value)


# ---------------------------------------------------------------------------------------------
# the waist yaw joint of a described robot (robot.waist_yaw)

ROMEO_WAIST = {"robot.waist_yaw": True, "gait.steps": 2}


def test_romeo_s_waist_is_its_trunk_yaw_with_the_urdf_limits_and_upper_body():
    """The waist found in Romeo's URDF is TrunkYaw, its limits the URDF's, its upper body
    everything TrunkYaw moves (hand sum over the URDF's links), and its yaw inertia about the
    axis the joint-space inertia matrix's diagonal entry of that joint (pinocchio's CRBA)."""
    import pinocchio as pin

    cfg = load_config(EXAMPLES / "romeo.yaml", ROMEO_WAIST)
    w = robot_parameters(cfg.robot).waist
    assert w.joint == "TrunkYaw" and cfg.robot.waist.joint == "TrunkYaw"
    assert cfg.robot.waist.position_limit_rad == pytest.approx((-0.785398, 0.785398))
    assert cfg.robot.waist.torque_limit_nm == pytest.approx(80.902)
    assert cfg.robot.waist.velocity_limit_rad_s == pytest.approx(1.5)
    root = ET.parse(resolve_path(ROMEO)).getroot()
    children: dict[str, list[str]] = {}
    child = {}
    for j in root.findall("joint"):
        children.setdefault(j.find("parent").get("link"), []).append(j.find("child").get("link"))
        child[j.get("name")] = j.find("child").get("link")
    mass = {
        link.get("name"): float(link.find("inertial/mass").get("value"))
        for link in root.findall("link")
        if link.find("inertial/mass") is not None
    }
    todo, upper = [child["TrunkYaw"]], set()
    while todo:
        k = todo.pop()
        upper.add(k)
        todo += children.get(k, [])
    assert w.upper_body_mass_kg == pytest.approx(sum(mass.get(k, 0.0) for k in upper), rel=1e-9)
    p = robot_parameters(cfg.robot)
    assert cfg.robot.waist.upper_body_fraction == pytest.approx(
        w.upper_body_mass_kg / p.trunk_mass_kg
    )
    desc = load_description(ROMEO, {"left": "l_sole", "right": "r_sole"})
    m = desc.model
    M = pin.crba(m, m.createData(), np.asarray(p.q_walking))
    v = m.joints[m.getJointId("TrunkYaw")].idx_v
    assert w.upper_body_yaw_inertia_kgm2 == pytest.approx(M[v, v], rel=1e-9)
    assert cfg.robot.waist.upper_body_inertia == w.upper_body_yaw_inertia_kgm2


@pytest.mark.parametrize(
    "sets, needle",
    [
        ({"robot.waist.joint": "NoJoint"}, "no such joint"),
        ({"robot.waist.joint": "LHipYaw"}, "is a leg joint"),
        ({"robot.waist.joint": "NeckYaw"}, "does not hang from the base"),
        ({"robot.waist.joint": "LShoulderPitch"}, "does not hang from the base"),
        ({"robot.waist.torque_limit_nm": 200.0}, "derived from robot.description"),
        ({"robot.waist.position_limit_rad": [-1.0, 1.0]}, "derived from robot.description"),
        ({"robot.posture.TrunkYaw": 0.1}, "is the waist yaw joint"),
    ],
)
def test_a_waist_that_cannot_serve_is_refused_by_name(sets, needle):
    from antislip import ConfigError

    with pytest.raises(ConfigError, match=needle) as ei:
        load_config(EXAMPLES / "romeo.yaml", {**ROMEO_WAIST, **sets})
    assert "\n" not in str(ei.value)


def test_a_robot_without_a_waist_yaw_joint_is_refused_by_name(tmp_path):
    """Romeo with TrunkYaw welded has no yaw joint on its base: one line naming the key. The
    G1's is found (waist_yaw_joint)."""
    from antislip import ConfigError

    text = resolve_path(ROMEO).read_text()
    welded = tmp_path / "romeo_welded.urdf"
    welded.write_text(text.replace('<joint name="TrunkYaw" type="revolute">',
                                   '<joint name="TrunkYaw" type="fixed">'))  # fmt: skip
    with pytest.raises(ConfigError, match="robot.waist_yaw.*no waist yaw joint") as ei:
        load_config(EXAMPLES / "romeo.yaml", {**ROMEO_WAIST, "robot.description": str(welded)})
    assert "\n" not in str(ei.value)
    g1 = load_config(EXAMPLES / "g1.yaml", {"robot.waist_yaw": True})
    assert g1.robot.waist.joint == "waist_yaw_joint"


def test_a_written_out_romeo_config_with_the_waist_reads_back():
    from antislip.config import config_to_dict

    cfg = load_config(EXAMPLES / "romeo.yaml", ROMEO_WAIST)
    flat = {}

    def walk(d, prefix=""):
        for k, v in d.items():
            if isinstance(v, dict) and k != "posture":
                walk(v, f"{prefix}{k}.")
            else:
                flat[f"{prefix}{k}"] = v

    walk(config_to_dict(cfg)["robot"], "robot.")
    again = load_config(EXAMPLES / "romeo.yaml", {**ROMEO_WAIST, **{
        k: v for k, v in flat.items() if k.startswith("robot.waist.")}})  # fmt: skip
    assert again.robot.waist == cfg.robot.waist


def test_link_motions_with_the_waist_equal_pinocchio_forward_kinematics():
    """With robot.waist_yaw the upper body turns by the plan's φ about TrunkYaw: the bodies of
    the vectorised chains equal pinocchio's FK with that joint at φ (1e-12), and the upper
    body's mass centre turns about the axis."""
    from antislip import plan
    from antislip.robot_model import _link_motions_pinocchio, link_motions

    cfg = load_config(EXAMPLES / "romeo.yaml", {**ROMEO_WAIST, "planner.yaw_strategy": "both",
                                                 "gait.cycle": 0.6})  # fmt: skip
    p = plan(cfg)
    assert np.max(np.abs(p.waist)) > 0.05
    fast = link_motions(cfg.robot, p.pelvis, p.q, p.waist)
    ref = _link_motions_pinocchio(cfg.robot, p.pelvis, p.q, p.waist)
    assert [b.link.name for b in fast] == [b.link.name for b in ref]
    assert "TrunkYaw" in [b.link.name for b in fast]
    for a, b in zip(fast, ref, strict=True):
        np.testing.assert_allclose(a.c, b.c, atol=1e-12)
        np.testing.assert_allclose(a.R, b.R, atol=1e-12)
    torso = next(b for b in fast if b.link.name == "TrunkYaw")
    yaw = np.arctan2(torso.R[:, 1, 0], torso.R[:, 0, 0])
    np.testing.assert_allclose(yaw, p.waist, atol=1e-12)
