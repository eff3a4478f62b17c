"""antislip.strategies: the three yaw strategies on the robots with a waist (the Table 1
robot's split trunk, Romeo's TrunkYaw)."""

from pathlib import Path

import numpy as np
import pytest
from conftest import spread_pin

from antislip import ConfigError, load_config
from antislip.strategies import compare_strategies, inertia_for_speed, strategies_markdown

CFG = load_config(None)


@pytest.fixture(scope="module")
def planned():
    return compare_strategies(CFG, simulate_walks=False)


def test_both_beats_either_alone_at_the_default_gait(planned):
    """Headline (README, docs/results/strategies): at the default gait, both is 10.6 % faster
    than the paper's swing shaping; counter-rotation with the quartic swing is slower."""
    rows, _ = planned
    v = {r["strategy"]: r for r in rows}
    assert v["both"]["speed_vs_swing_shaping"] == pytest.approx(0.106, abs=0.005)
    assert v["counter_rotation"]["speed_kmh"] < v["swing_shaping"]["speed_kmh"]
    for r in rows:
        assert r["plan_mz_ratio_max"] <= 1.0
        assert r["waist_max_abs_rad"] <= 0.5
    assert "not simulated" in strategies_markdown(rows, planned[1]["bound"])


def test_the_upper_body_cancels_a_fifth_of_a_stride(planned):
    """Its ±0.5 rad range absorbs I_u |Δφ| = 0.29 of a full stride's K₀ = 1.51 N·m s², and
    4 km/h would need 2.9 times the upper body's yaw inertia (its speed and torque, not only
    its range, bind there: :func:`antislip.yaw.waist_cap`)."""
    b = planned[1]["bound"]
    assert b["share_of_K_cancelled"] == pytest.approx(0.193, abs=0.002)
    assert b["upper_body_yaw_inertia_for_4kmh_factor"] == pytest.approx(2.87, abs=0.05)
    assert b["peak_moment_cancelled_nm"] < b["peak_swing_leg_moment_nm"] / 3


def test_inertia_for_a_speed_it_already_has():
    assert inertia_for_speed(CFG, 2.0) == pytest.approx(0.8 * CFG.robot.segments.trunk_inertia[2])


EXAMPLES = Path(__file__).parents[1] / "examples"


@pytest.fixture(scope="module")
def romeo():
    return compare_strategies(load_config(EXAMPLES / "romeo.yaml"), simulate_walks=False)


def test_romeo_s_trunk_yaw_buys_a_fifth_more_speed(romeo):
    """Romeo's own waist (TrunkYaw, its URDF limits), three-mass planning: both is 22 % faster
    than swing shaping; counter-rotation alone gains nothing there (the quartic swing's
    ankle pitch binds at Romeo's -0.52 rad, not its yaw); every planned waist track keeps
    the joint's range, speed and torque (less the margin) at every sample."""
    from antislip.yaw import WAIST_LIMIT_MARGIN

    rows, extra = romeo
    v = {r["strategy"]: r for r in rows}
    assert v["both"]["speed_vs_swing_shaping"] == pytest.approx(0.220, abs=0.005)
    assert v["counter_rotation"]["speed_kmh"] == pytest.approx(v["swing_shaping"]["speed_kmh"])
    w = extra["plans"]["both"].config.robot.waist
    for st in ("counter_rotation", "both"):
        p = extra["plans"][st]
        lo, hi = w.position_limit_rad
        assert np.all((p.waist >= lo) & (p.waist <= hi))
        keep = 1 - WAIST_LIMIT_MARGIN
        assert v[st]["waist_max_abs_rate_rad_s"] <= keep * w.velocity_limit_rad_s
        assert v[st]["waist_max_abs_torque_nm"] <= keep * w.torque_limit_nm


@pytest.fixture(scope="module")
def romeo_multibody():
    """Each strategy's plan at its minimum cycle, Romeo, multibody model, 20 strides (the
    rows of docs/results/strategies_romeo)."""
    from antislip import plan
    from antislip.strategies import STRATEGIES, _with_strategy

    c = load_config(EXAMPLES / "romeo.yaml", {"planner.model": "multibody", "gait.steps": 20})
    return {
        st: plan(_with_strategy(c, st), 1 if st != "counter_rotation" else None)
        for st in STRATEGIES
    }


@pytest.mark.slow
def test_the_readme_romeo_strategies_planned_with_the_multibody_model(romeo_multibody):
    """Headline (README, docs/results/strategies_romeo): with the multibody model Romeo's
    counter-rotation is 9.8 % and both 11.3 % faster than swing shaping (0.758 km/h)."""
    v = {st: p.summary["speed_kmh"] for st, p in romeo_multibody.items()}
    assert v["swing_shaping"] == pytest.approx(0.758, abs=0.002)
    assert v["counter_rotation"] / v["swing_shaping"] - 1 == pytest.approx(0.098, abs=0.003)
    assert v["both"] / v["swing_shaping"] - 1 == pytest.approx(0.113, abs=0.003)


@pytest.mark.slow
def test_the_readme_romeo_walks_are_not_slip_free(romeo_multibody):
    """Headline (README, docs/results/strategies_romeo): at each strategy's minimum cycle
    (multibody), 20 strides stabilized, no Romeo walk stays within 0.2°; swing shaping and
    both fall."""
    import warnings

    from antislip.sim import simulate

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        m = {st: simulate(p).metrics for st, p in romeo_multibody.items()}
    assert all(r["total_foot_yaw_slip_deg"] > 1.0 for r in m.values())
    assert m["swing_shaping"]["fell"] and m["both"]["fell"]
    assert m["counter_rotation"]["completed"]


def test_the_readme_g1_strategies():
    """Headline (README, docs/results/strategies_g1, 20 strides): the G1's waist takes 80 % of
    K₀; counter-rotation reaches 3.699 km/h and both 3.733 against swing shaping's 2.613
    (+41.6 %, +42.9 %)."""
    g1 = load_config(EXAMPLES / "g1.yaml", {"gait.steps": 20})
    rows, extra = compare_strategies(g1, simulate_walks=False)
    v = {r["strategy"]: r for r in rows}
    assert v["swing_shaping"]["speed_kmh"] == pytest.approx(2.613, abs=0.002)
    assert v["counter_rotation"]["speed_vs_swing_shaping"] == pytest.approx(0.416, abs=0.003)
    assert v["both"]["speed_vs_swing_shaping"] == pytest.approx(0.429, abs=0.003)
    assert extra["bound"]["share_of_K_cancelled"] == pytest.approx(0.80, abs=0.005)


def test_a_described_robot_without_a_waist_is_refused_by_name(tmp_path):
    from antislip.robot_model import resolve_path

    urdf = tmp_path / "romeo_welded.urdf"
    text = resolve_path(load_config(EXAMPLES / "romeo.yaml").robot.description).read_text()
    urdf.write_text(text.replace('<joint name="TrunkYaw" type="revolute">',
                                 '<joint name="TrunkYaw" type="fixed">'))  # fmt: skip
    cfg = load_config(EXAMPLES / "romeo.yaml", {"robot.description": str(urdf)})
    with pytest.raises(ConfigError, match="robot.waist_yaw"):
        compare_strategies(cfg, simulate_walks=False)


@pytest.mark.slow
def test_every_strategy_walks_slip_free_in_mujoco(tmp_path):
    """Headline (docs/results/strategies): each strategy at its minimum cycle, stabilized,
    20 strides, completes within 0.2° of foot slip; the yaw metrics are the pelvis's."""
    rows, _ = compare_strategies(CFG.with_overrides({"gait.steps": 20}), out_dir=tmp_path)
    for r in rows:
        assert r["completed"] and r["yaw_metrics_body"] == "pelvis"
        assert r["total_foot_yaw_slip_deg"] <= 0.2
    assert (tmp_path / "yaw_moment_strategies.png").stat().st_size > 10_000


@pytest.mark.slow
def test_the_fastest_gait_of_both():
    """Headline (README, docs/results/strategies/fastest_both): 3.564 km/h, 7.0 % over swing
    shaping's 3.330 (docs/results/strategies/fastest_swing_shaping), the legs' joint speed
    binding."""
    from antislip.fastest import fastest_gait

    res = fastest_gait(CFG.with_overrides({"robot.waist_yaw": True,
                                           "planner.yaw_strategy": "both"}))  # fmt: skip
    stored, tol = spread_pin("strategies/fastest_both", "speed_kmh")
    assert abs(res.speed_kmh - stored) <= tol, (res.speed_kmh, stored, tol)
