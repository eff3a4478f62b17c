"""Config: defaults, overrides, validation with one-line errors naming key, value and rule."""

import math

import pytest

from antislip import ConfigError, load_config
from antislip.config import config_to_dict, parse_set_option


def test_defaults_reproduce_table_1():
    cfg = load_config()
    assert cfg.robot.mass.trunk == 30.0 and cfg.robot.mass.thigh == 10.0
    assert cfg.robot.mass.shank_foot == 10.0
    assert cfg.robot.m_pend == 50.0 and cfg.robot.m_total == 70.0
    assert cfg.robot.com_height == 0.7
    assert (cfg.gait.step_length, cfg.gait.steps) == (0.44, 6)
    # the cycle is the slip-free minimum with the landing phase (0.5667 s); the paper's 0.528 s
    # is that of its flat swing without one (tests/test_limits.py)
    assert cfg.gait.cycle == "min" and cfg.gait.landing_time == 0.04
    assert cfg.gait.double_support_ratio == 0.1
    assert (cfg.ground.mu_static, cfg.ground.mu_design) == (0.75, 0.5)
    assert (cfg.robot.sole.length, cfg.robot.sole.width, cfg.gait.step_width) == (0.25, 0.15, 0.172)


def test_presets_fill_segments_and_differ():
    lumped = load_config()
    dist = load_config(overrides={"robot.mass_distribution": "distributed"})
    assert lumped.robot.segments.thigh_com_fraction == 0.1
    assert dist.robot.segments.thigh_com_fraction == 0.4
    for cfg in (lumped, dist):
        s = cfg.robot.segments
        assert None not in (s.trunk_com, s.trunk_inertia, s.foot_com, s.foot_inertia)


def test_trunk_com_puts_pendulum_at_com_height():
    """Trunk + two thighs: mass centre at com_height, above the pelvis (standing posture)."""
    from antislip.kinematics import standing_thigh_com_offset

    for dist in ("lumped", "distributed"):
        cfg = load_config(overrides={"robot.mass_distribution": dist})
        r, g = cfg.robot, cfg.robot.geometry
        dx, dz = standing_thigh_com_offset(
            g.thigh_length,
            g.shank_length,
            g.hip_height - g.ankle_height,
            r.segments.thigh_com_fraction,
        )
        tc = r.segments.trunk_com
        x = (r.mass.trunk * tc[0] + 2 * r.mass.thigh * dx) / r.m_pend
        z = g.hip_height + (r.mass.trunk * tc[2] + 2 * r.mass.thigh * dz) / r.m_pend
        assert abs(x) < 1e-12 and z == pytest.approx(r.com_height, abs=1e-12)


def test_overrides_and_yaml_file(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("gait:\n  step_length: 0.3\nground:\n  mu_static: 0.9\n")
    cfg = load_config(f, {"gait.step_height": 0, "gait.landing_time": 0})
    assert cfg.gait.step_length == 0.3 and cfg.ground.mu_static == 0.9
    assert cfg.gait.step_height == 0.0
    assert load_config(overrides={"gait.cycle": "min"}).gait.cycle == "min"


def test_roundtrip_of_resolved_config(tmp_path):
    import yaml

    cfg = load_config(overrides={"gait.steps": 3})
    f = tmp_path / "r.yaml"
    f.write_text(yaml.safe_dump(config_to_dict(cfg)))
    assert load_config(f) == cfg


@pytest.mark.parametrize(
    "key,value,rule",
    [
        ("robot.mass.trunk", -1.0, "> 0"),
        ("robot.mass.thigh", 0.0, "> 0"),
        ("robot.sole.length", math.nan, "finite"),
        ("gait.double_support_ratio", 1.0, "(0, 1)"),
        ("gait.double_support_ratio", 0.0, "(0, 1)"),
        ("gait.steps", 2.5, "integer"),
        ("gait.swing_x", "cubic", "friction | quartic"),
        ("gait.zmp_compensation", "yes", "true or false"),
        ("gait.cycle", "fast", "min"),
        ("robot.mass.trunk", "heavy", "number"),
        ("robot.mass.tail", 1.0, "unknown key"),
        ("nothing.here", 1.0, "unknown key"),
        ("ground.mu_design", 0.9, "mu_static"),
        ("planner.t_stand", 1.0, "preview_horizon"),
        ("robot.geometry.hip_height", 0.9, "knees bent"),
        # the closed loop, actuators and faults (issue 8)
        ("sim.control", "closed", "stabilized | open_loop"),
        ("sim.state", "magic", "estimated | ground_truth"),
        ("sim.push.duration", -0.1, ">= 0"),
        ("sim.push.time", -1.0, ">= 0"),
        ("sim.push.force", [1.0, 2.0], "3 numbers"),
        ("sim.push.force", [0.0, 0.0, 0.0], "non-zero"),  # with a duration, below
        ("sim.model_error.mass_scale", 0.0, "> 0"),
        ("sim.model_error.mass_scale", -2.0, "> 0"),
        ("sim.model_error.mass_scale", 50.0, "(0, 10]"),
        ("sim.latency_steps", 1.5, "whole number"),
        ("sim.step_adjustment", "on", "true, false or auto"),
        ("sim.latency_steps", -1, ">= 0"),
        ("sim.noise.imu_rad", -0.1, ">= 0"),
        ("sim.noise.force_n", -5.0, ">= 0"),
        ("sim.noise.seed", 0.5, "whole number"),
        ("sim.floor_change.mu_static", 0.6, "set both"),
        ("sim.floor_change.time", -1.0, ">= 0"),
        ("sim.stabilizer.dcm_gain", -1.0, ">= 0"),
        ("sim.stabilizer.cop_admittance", [0.1], "2 numbers"),
        ("sim.timestep", 0.002, "planner.dt"),
        ("robot.actuators.torque_limit_nm.knee", 0.0, "> 0"),
        ("robot.actuators.velocity_limit_rad_s.hip_pitch", -8.0, "> 0"),
        ("robot.actuators.position_limit_rad.knee", [1.0, 0.5], "lower must be < upper"),
        ("robot.actuators.position_limit_rad.knee", 1.0, "[lower, upper]"),
        ("gait.landing_clearance", 0.06, "step_height"),
        ("gait.landing_clearance", 0.0, "> 0 with gait.landing_time"),
        ("gait.landing_time", -0.01, ">= 0"),
        ("gait.landing_time", 0.3, "half the single-support"),
    ],
)
def test_invalid_values_name_key_value_rule(key, value, rule):
    ov = {key: value}
    if key == "sim.push.force" and not any(value if isinstance(value, list) else [1]):
        ov["sim.push.duration"] = 0.2
    if key == "gait.landing_time" and value > 0:
        ov["gait.cycle"] = 0.6
    with pytest.raises(ConfigError) as ei:
        load_config(overrides=ov)
    msg = str(ei.value)
    assert "\n" not in msg
    assert key.split(".")[0] in msg and rule in msg
    assert ei.value.key.startswith(key.split(".")[0])


def test_bad_yaml_and_missing_file(tmp_path):
    f = tmp_path / "bad.yaml"
    f.write_text("gait: [1, 2\n")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load_config(f)
    with pytest.raises(ConfigError, match="file not found"):
        load_config(tmp_path / "nope.yaml")
    g = tmp_path / "list.yaml"
    g.write_text("- 1\n- 2\n")
    with pytest.raises(ConfigError, match="mapping"):
        load_config(g)


def test_polygon_sole_validation():
    ok = load_config(overrides={"robot.sole.polygon": [[-0.1, -0.05], [0.1, -0.05], [0.1, 0.05]]})
    assert len(ok.robot.sole.polygon) == 3
    with pytest.raises(ConfigError, match="convex"):
        load_config(overrides={"robot.sole.polygon": [[0, 0], [0, 1], [1, 0]]})  # clockwise


def test_parse_set_option():
    assert parse_set_option("gait.step_height=0") == ("gait.step_height", 0)
    assert parse_set_option("gait.zmp_compensation=false") == ("gait.zmp_compensation", False)
    assert parse_set_option("gait.cycle=min") == ("gait.cycle", "min")
    with pytest.raises(ConfigError):
        parse_set_option("gait.step_height")


def test_a_moved_key_says_where_it_went():
    with pytest.raises(ConfigError, match="moved to robot.actuators.velocity_limit_rad_s"):
        load_config(overrides={"fastest.joint_velocity_max": 8.0})


def test_faults_and_actuators_accept_valid_values():
    cfg = load_config(
        overrides={
            "sim.push.force": [40, 0, 0],
            "sim.push.duration": 0.2,
            "sim.push.time": 5.0,
            "sim.floor_change.time": 6.0,
            "sim.floor_change.mu_static": 0.6,
            "sim.model_error.mass_scale": 1.1,
            "sim.noise.imu_rad": 0.0035,
            "sim.latency_steps": 2,
            "robot.actuators.torque_limit_nm.knee": 400,
        }
    )
    assert cfg.sim.push.force == (40.0, 0.0, 0.0) and cfg.sim.latency_steps == 2
    assert cfg.robot.actuators.per_joint("torque_limit_nm")[3] == 400.0
    assert cfg.robot.actuators.per_joint("torque_limit_nm")[9] == 400.0  # both legs
    assert len(cfg.robot.actuators.per_joint("position_limit_rad")) == 12
    # defaults: faults off, the closed loop on
    d = load_config()
    assert d.sim.control == "stabilized" and d.sim.state == "estimated"
    assert d.sim.push.duration == 0 and d.sim.floor_change.time is None
    assert d.sim.model_error.mass_scale == 1.0 and d.sim.latency_steps == 0


def test_set_option_reads_exponent_numbers():
    assert parse_set_option("sim.stabilizer.force_admittance=1e-4") == (
        "sim.stabilizer.force_admittance",
        1e-4,
    )


def test_yaml_file_reads_exponent_numbers(tmp_path):
    f = tmp_path / "c.yaml"
    f.write_text("sim:\n  stabilizer:\n    force_admittance: 2e-4\n")
    assert load_config(f).sim.stabilizer.force_admittance == 2e-4


def test_with_overrides_checks_every_rule_as_load_config_does():
    cfg = load_config()
    for over, key in (
        ({"sim.floor_change.time": 0.05}, "sim.floor_change"),
        ({"sim.timestep": 0.002}, "sim.timestep"),
        ({"gait.landing_clearance": 0.2}, "gait.landing_clearance"),
        ({"sim.push.duration": 0.2}, "sim.push.force"),
    ):
        with pytest.raises(ConfigError) as e:
            cfg.with_overrides(over)
        assert e.value.key == key, over


def test_with_overrides_derives_the_segments_again():
    cfg = load_config()
    for over in ({"robot.mass_distribution": "distributed"}, {"robot.mass.thigh": 5.0}):
        assert cfg.with_overrides(over) == load_config(overrides=over), over
    # an explicit segment value stays explicit
    own = load_config(overrides={"robot.segments.thigh_com_fraction": 0.3})
    assert own.with_overrides({"robot.mass.thigh": 5.0}).robot.segments.thigh_com_fraction == 0.3


def test_leak_times_shorter_than_a_step_are_refused():
    with pytest.raises(ConfigError, match="sim.stabilizer.foot_leak_time.*>= sim.timestep"):
        load_config(overrides={"sim.stabilizer.foot_leak_time": 0.0004})


def test_with_overrides_and_load_config_share_one_finishing_step():
    """Derived segments and cross-key rules are the same by either path."""
    base = load_config()
    for ov in (
        {"robot.com_height": 0.75},
        {"robot.mass_distribution": "distributed"},
        {"robot.mass.thigh": 8.0, "robot.geometry.thigh_length": 0.4},
    ):
        assert base.with_overrides(ov) == load_config(overrides=ov)
    with pytest.raises(ConfigError, match="sim.timestep"):
        base.with_overrides({"planner.dt": 0.002})


def test_plausibility_bounds_and_the_walk_length_cap():
    """A 1e12 value is a typo; 2000 strides (19 minutes) are a real long walk and fit."""
    from antislip.config import STEPS_MAX, WALK_SECONDS_MAX, walk_seconds

    for key in ("robot.geometry.shank_length", "gait.cycle", "planner.gravity", "sim.timestep"):
        with pytest.raises(ConfigError, match=key.replace(".", r"\.")):
            load_config(overrides={key: 1e12})
    cfg = load_config(overrides={"gait.steps": STEPS_MAX})
    assert cfg.gait.steps >= 1000
    assert sum(walk_seconds(cfg, 0.5667).values()) <= WALK_SECONDS_MAX
    with pytest.raises(ConfigError, match="strides fit") as ei:
        load_config(overrides={"gait.steps": 500, "gait.cycle": 3.0})
    assert ei.value.key == "gait.steps"


def test_schema_version():
    from antislip.config import SCHEMA_VERSION

    assert load_config().schema_version == SCHEMA_VERSION
    assert load_config(overrides={"schema_version": SCHEMA_VERSION}) == load_config()
    with pytest.raises(ConfigError, match="schema"):
        load_config(overrides={"schema_version": SCHEMA_VERSION + 1})


DUPLICATED = {
    # file text, the key named, its two lines
    "gait:\n  cycle: 0.7\ngait:\n  steps: 3\n": ("gait", 1, 3),
    "gait:\n  steps: 3\n  steps: 4\n": ("gait.steps", 2, 3),
    "sim:\n  push:\n    time: 1.0\n    force: [1, 0, 0]\n    force: [2, 0, 0]\n": (
        "sim.push.force",
        4,
        5,
    ),
}


@pytest.mark.parametrize("text", list(DUPLICATED))
def test_a_key_said_twice_is_refused_with_both_lines(tmp_path, text, capsys):
    """YAML forbids a key twice in one mapping; PyYAML would keep the later silently. Every
    YAML the project reads (configs, stored ``fastest.yaml``, sweep grids, ``--set`` values)
    refuses it, naming the key's dotted path and both lines, in one line with exit 2."""
    from antislip.cli import main

    key, first, second = DUPLICATED[text]
    path = tmp_path / "c.yaml"
    path.write_text(text)
    with pytest.raises(ConfigError) as exc:
        load_config(path)
    assert exc.value.key == key
    assert f"lines {first} and {second}" in str(exc.value)
    assert main(["config", "--show", "--config", str(path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0] and f"lines {first} and {second}" in err[0], err


def test_a_key_said_twice_in_a_set_value_or_a_grid_is_refused(tmp_path, capsys):
    from antislip.cli import main
    from antislip.sweep import load_grid

    with pytest.raises(ConfigError, match="lines 1 and 1") as exc:
        parse_set_option("sim.push={time: 1, time: 2}")
    assert exc.value.key == "sim.push.time"
    grid = tmp_path / "g.yaml"
    grid.write_text("grid:\n  gait.cycle: [0.6, 0.7]\ngrid:\n  gait.steps: [2]\n")
    with pytest.raises(ConfigError, match="lines 1 and 3") as exc:
        load_grid(grid)
    assert exc.value.key == "grid"
    assert main(["sweep", str(grid), "--out", str(tmp_path / "o")]) == 2
    assert "grid" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


def test_merge_keys_and_equal_keys_in_other_mappings_are_not_duplicates(tmp_path):
    path = tmp_path / "c.yaml"
    path.write_text(
        "base: &b {steps: 3}\ngait:\n  <<: *b\n  steps: 4\nsim:\n  push: {time: 1.0}\n"
        "  floor_change: {time: 2.0}\n"
    )
    from antislip.config import read_yaml

    data = read_yaml(path.read_text())
    assert data["gait"] == {"steps": 4}
    assert data["sim"]["push"]["time"] == 1.0 and data["sim"]["floor_change"]["time"] == 2.0
