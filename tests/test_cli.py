"""Command line: outputs, one-line errors with exit code 2, no partial files."""

import json

import numpy as np
import pytest

from antislip.cli import main


def test_limits_json_reproduces_the_paper(capsys):
    args = ["limits", "--json", "--set", "gait.step_height=0", "--set", "gait.landing_time=0"]
    assert main(args) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["step_cycle_bound_s"] == pytest.approx(0.5284, abs=1e-4)  # the paper's T_min bound
    assert d["step_cycle_min_s"] == pytest.approx(0.528, rel=0.005)  # in whole samples
    assert d["speed_max_kmh"] == pytest.approx(3.0, rel=0.005)


def test_config_show_prints_the_resolved_config(capsys):
    assert main(["config", "--show", "--set", "robot.mass_distribution=distributed"]) == 0
    out = capsys.readouterr().out
    assert "thigh_com_fraction: 0.4" in out and "trunk_com" in out


def test_plan_writes_npz_json_and_plots(tmp_path, capsys):
    out = tmp_path / "p"
    assert main(["plan", "--case", "3", "--out", str(out), "--set", "gait.steps=2"]) == 0
    with np.load(out / "plan.npz") as z:
        for k in (
            "t",
            "com",
            "zmp_ref",
            "zmp_pend_ref",
            "zmp_model",
            "ankle_left",
            "ankle_right",
            "support",
            "mz_required",
            "t_fcri",
            "q",
            "joint_names",
        ):
            assert k in z
    meta = json.loads((out / "plan.json").read_text())
    assert meta["summary"]["case"] == 3 and meta["config"]["gait"]["swing_x"] == "quartic"
    for png in ("zmp.png", "swing.png", "yaw_moment.png", "joints.png"):
        assert (out / png).stat().st_size > 1000


@pytest.mark.parametrize(
    "argv,needle",
    [
        (["config", "--set", "robot.mass.trunk=-3"], "robot.mass.trunk = -3: must be > 0"),
        (["config", "--set", "gait.double_support_ratio=1.5"], "(0, 1)"),
        (["config", "--set", "gait.cycle=nan"], "finite"),
        (["config", "--set", "robot.bogus=1"], "unknown key"),
        (["plan", "--out", "X", "--case", "9"], "--case"),
        (["plan", "--out", "X", "--set", "gait.cycle=0.45"], "slip-free bound"),
        (["limits", "--config", "/nonexistent.yaml"], "file not found"),
        (["simulate", "--out", "X", "--set", "sim.push.duration=-1"], "sim.push.duration"),
        (["simulate", "--out", "X", "--set", "sim.latency_steps=0.5"], "whole number"),
        (["simulate", "--out", "X", "--set", "sim.model_error.mass_scale=0"], "must be > 0"),
        (["simulate", "--out", "X", "--set", "sim.noise.gyro_rad_s=-1"], "must be >= 0"),
        (["cases", "--out", "X", "--control", "closed"], "--control"),
        (
            ["simulate", "--out", "X", "--control", "wbc", "--set", "sim.actuation=position"],
            "sim.actuation = 'position': must be torque",
        ),
        (["simulate", "--out", "X", "--set", "sim.actuation=torque"], "must be position"),
        (["faults", "--out", "X", "--strides", "0"], "--strides"),
    ],
)
def test_bad_input_is_one_line_exit_2(argv, needle, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert needle in err and err.count("\n") == 1
    assert not (tmp_path / "X").exists()  # no partial output


def test_argparse_errors_are_one_line(capsys):
    with pytest.raises(SystemExit) as ei:
        main(["plan"])
    assert ei.value.code == 2
    assert capsys.readouterr().err.count("\n") == 1


def test_model_command_writes_loadable_mjcf(tmp_path, capsys):
    import mujoco

    out = tmp_path / "robot.xml"
    assert main(["model", "--out", str(out)]) == 0
    m = mujoco.MjModel.from_xml_path(str(out))
    assert m.nu == 12 and "mujoco.viewer" in capsys.readouterr().out


def test_limits_reports_the_multibody_minimum(capsys):
    assert main(["limits", "--json", "--set", "planner.model=multibody"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["model"] == "multibody"
    assert d["step_cycle_min_s"] > d["step_cycle_bound_s"]  # the multibody moment is larger
    assert d["speed_max_kmh"] < d["speed_bound_kmh"]


def test_simulate_command_in_both_loops(tmp_path, capsys):
    for loop in ("stabilized", "open_loop"):
        out = tmp_path / loop
        argv = ["simulate", "--out", str(out), "--control", loop, "--quiet", "--set",
                "gait.steps=1", "--set", "planner.t_end_stand=0.2"]  # fmt: skip
        assert main(argv) == 0
        m = json.loads((out / "metrics.json").read_text())
        assert m["control"] == loop and m["completed"] is True
        printed = capsys.readouterr().out
        assert "completed 1 of 1 strides" in printed and "foot slip total" in printed


def test_limit_surface_writes_the_table_and_the_figure(tmp_path, capsys):
    out = tmp_path / "ls"
    rc = main(
        ["limit-surface", "--out", str(out), "--loads", "300", "--fractions", "0.6",
         "--directions", "y", "--quiet"]
    )  # fmt: skip
    assert rc == 0
    rows = json.loads((out / "limit_surface.json").read_text())["rows"]
    assert len(rows) == 1 and rows[0]["direction"] == "y"
    assert abs(rows[0]["error_exact_pct"]) < 0.5
    assert (out / "limit_surface.png").stat().st_size > 0
    assert "| 300 | 0.75 | y | 0.6 |" in capsys.readouterr().out
    assert main(["limit-surface", "--out", str(out), "--fractions", "0,1.2", "--quiet"]) == 2
    assert main(["limit-surface", "--out", str(out), "--loads", "a", "--quiet"]) == 2


def test_limits_reports_both_friction_models(capsys):
    assert main(["limits", "--json"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["friction_model"] == "moment_only"
    assert d["step_cycle_min_s"] == d["step_cycle_min_moment_only_s"]
    # the compensated default walk: the coupled limit fits the same (floor-bound) cycle
    assert d["step_cycle_min_limit_surface_s"] == pytest.approx(d["step_cycle_min_s"])
    # (the uncompensated walk's coupled minimum, 0.79 s against 0.5667 s: tests/test_planner.py)


TURN = ["--set", "gait.turn_per_step=0.3", "--set", "gait.step_width=0.25"]


def test_limits_reports_the_fastest_turning_rate(capsys):
    """|θ| over the minimum slip-free cycle of that turn, in deg/s; 0 for a straight walk."""
    assert main(["limits", "--json", *TURN, "--set", "gait.step_length=0"]) == 0
    d = json.loads(capsys.readouterr().out)
    assert d["turn_per_step_rad"] == 0.3
    assert d["turn_rate_max_deg_s"] == pytest.approx(np.degrees(0.3) / d["step_cycle_min_s"])
    assert d["speed_max_kmh"] == 0.0
    assert main(["limits", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["turn_rate_max_deg_s"] == 0.0


def test_turning_study_writes_its_table(tmp_path, capsys, monkeypatch):
    """One short walk at the fastest rate; a straight walk is refused in one line."""
    out = tmp_path / "t"
    argv = ["turning", "--out", str(out), "--quiet", "--strides", "1", "--factors", "1",
            *TURN, "--set", "gait.step_length=0", "--set", "planner.t_end_stand=0.2"]  # fmt: skip
    assert main(argv) == 0
    text = (out / "turning.md").read_text()
    assert "in place" in text and "completed" in text
    rows = json.loads((out / "turning.json").read_text())["rows"]
    assert rows[0]["rate_factor"] == 1.0 and rows[0]["plan_mz_ratio_max"] <= 1.0
    capsys.readouterr()
    assert main(["turning", "--out", str(tmp_path / "s"), "--quiet"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "gait.turn_per_step" in err
    assert not (tmp_path / "s").exists()


def test_strategies_cycle_scan_writes_its_table_and_refuses_bad_cycles(tmp_path, capsys):
    """`antislip strategies --cycles`: every strategy planned (and here not simulated) at
    each cycle, a refused plan named in its row; a cycle out of (0, 10] s or not a number is
    one line, exit 2, and no output folder."""
    out = tmp_path / "s"
    argv = ["strategies", "--out", str(out), "--quiet", "--no-sim", "--strides", "2",
            "--cycles", "0.5,0.8"]  # fmt: skip
    assert main(argv) == 0
    text = (out / "strategies.md").read_text()
    assert "Each strategy at given cycles" in text and "refused: " in text
    assert "not simulated" in text and "fastest slip-free" not in text
    scan = json.loads((out / "strategies.json").read_text())["scan"]
    assert [(r["strategy"], r["cycle_s"]) for r in scan][:2] == [
        ("swing_shaping", 0.5),
        ("swing_shaping", 0.8),
    ]
    assert "plan_error" in scan[0] and scan[1]["plan_mz_ratio_max"] <= 1.0
    for bad in ("0,0.8", "fast"):
        capsys.readouterr()
        assert main(["strategies", "--out", str(tmp_path / bad), "--cycles", bad]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and "--cycles" in err
        assert not (tmp_path / bad).exists()


def test_demo_plans_simulates_and_tabulates_the_four_cases(tmp_path, capsys):
    """The main job: the Case 1 plan and walk and the four-case table in both loops; the
    48-walk friction curve is left to ``antislip cases``, which its last line names."""
    out = tmp_path / "demo"
    argv = ["demo", "--out", str(out), "--set", "gait.steps=1", "--set", "planner.t_end_stand=0.3"]
    assert main(argv) == 0
    printed = capsys.readouterr().out.strip().splitlines()
    assert (out / "plan-case1" / "plan.json").exists() and (out / "sim-case1" / "sim.npz").exists()
    rows = json.loads((out / "cases" / "cases.json").read_text())["cases"]
    assert [(r["case"], r["control"]) for r in rows] == [
        (c, loop) for loop in ("stabilized", "open_loop") for c in (1, 2, 3, 4)
    ]
    assert not (out / "cases" / "slip_vs_friction.png").exists()
    assert "slip_vs_friction" not in json.loads((out / "cases" / "cases.json").read_text())
    assert printed[-1].startswith("slip against floor friction") and "antislip cases" in printed[-1]
