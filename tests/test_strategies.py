"""antislip.strategies: the three yaw strategies on the Table 1 robot with a waist."""

import pytest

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
    4 km/h would need 2.8 times the upper body's yaw inertia."""
    b = planned[1]["bound"]
    assert b["share_of_K_cancelled"] == pytest.approx(0.193, abs=0.002)
    assert b["upper_body_yaw_inertia_for_4kmh_factor"] == pytest.approx(2.78, abs=0.05)
    assert b["peak_moment_cancelled_nm"] < b["peak_swing_leg_moment_nm"] / 3


def test_inertia_for_a_speed_it_already_has():
    assert inertia_for_speed(CFG, 2.0) == pytest.approx(0.8 * CFG.robot.segments.trunk_inertia[2])


def test_a_described_robot_is_refused():
    from pathlib import Path

    g1 = load_config(Path(__file__).parents[1] / "examples" / "g1.yaml")
    with pytest.raises(ConfigError, match="robot.waist_yaw|robot.description"):
        compare_strategies(g1, simulate_walks=False)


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
    """Headline (README, docs/results/strategies/fastest_both): 3.552 km/h, 6.7 % over swing
    shaping's 3.330 (docs/results/strategies/fastest_swing_shaping), the legs' joint speed
    binding."""
    from antislip.fastest import fastest_gait

    res = fastest_gait(CFG.with_overrides({"robot.waist_yaw": True,
                                           "planner.yaw_strategy": "both"}))  # fmt: skip
    assert res.speed_kmh == pytest.approx(3.552, abs=0.005)
