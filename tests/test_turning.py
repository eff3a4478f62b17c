"""antislip.turning: the overdriven walk (the same swing timing at f times the rate) and the
turning study in MuJoCo."""

import numpy as np
import pytest

from antislip import ConfigError, load_config, plan
from antislip.turning import overdriven, swing_profiles, turn_study, turning_markdown

CFG = load_config(None)
ARC = {"gait.turn_per_step": 0.3, "gait.step_length": 0.3, "gait.step_width": 0.25}


@pytest.fixture(scope="module")
def base():
    return plan(CFG.with_overrides({**ARC, "gait.steps": 4}), 1)


def test_overdriven_keeps_the_swing_timing(base):
    """The same cycle and path parameter s(t) per swing, on the same arc, f times the turn."""
    for f in (0.5, 1.3):
        q = overdriven(base, f)
        g = q.config.gait
        assert g.turn_per_step == pytest.approx(f * 0.3)
        assert g.step_length == pytest.approx(f * 0.3)
        assert q.summary["cycle_s"] == base.summary["cycle_s"]
        for (s0, a0), (s1, a1) in zip(swing_profiles(base), swing_profiles(q)):
            assert np.allclose(s0, s1, atol=1e-12)
            assert np.allclose(a0, a1, atol=1e-9)
        assert q.yaw[-1, 2] == pytest.approx(f * base.yaw[-1, 2])


def test_overdriven_moment_scales_with_the_rate(base):
    """Below the fastest rate the walk keeps the limit with room; above it, it exceeds it."""
    lo, hi = overdriven(base, 0.5), overdriven(base, 1.3)
    assert lo.summary["mz_ratio_max"] < 0.7
    assert hi.summary["mz_ratio_max"] > 1.25
    assert overdriven(base, 1.0).summary["mz_ratio_max"] == pytest.approx(
        base.summary["mz_ratio_max"], abs=1e-6
    )


def test_study_refuses_what_it_cannot_do():
    with pytest.raises(ConfigError, match="gait.turn_per_step"):
        turn_study(CFG)
    with pytest.raises(ConfigError, match="gait.cycle"):
        turn_study(CFG.with_overrides({**ARC, "gait.cycle": 0.8}))
    with pytest.raises(ConfigError, match="--factors"):
        turn_study(CFG.with_overrides(ARC), factors=(0.0,))


@pytest.mark.slow
def test_arc_of_1m_slips_only_beyond_the_fastest_rate(tmp_path):
    """Headline (README, docs/results/turning/arc_1m): on a 1 m radius, multibody planning,
    stabilized, 20 strides: at the fastest slip-free rate the feet slip <= 0.2°; at 1.3x
    that rate with the same swing timing, more than ten times as much."""
    cfg = CFG.with_overrides({**ARC, "planner.model": "multibody", "gait.steps": 20})
    rows = turn_study(cfg, factors=(1.0, 1.3), out_dir=tmp_path)
    at, over = rows
    assert at["completed"] and over["completed"]
    assert at["turn_rate_deg_s"] == pytest.approx(26.6, abs=0.1)
    assert at["total_foot_yaw_slip_deg"] <= 0.2
    assert over["total_foot_yaw_slip_deg"] > 10 * at["total_foot_yaw_slip_deg"]
    assert (tmp_path / "turning.md").read_text() == turning_markdown(rows)


@pytest.mark.slow
def test_in_place_slips_only_past_the_floors_margin(tmp_path):
    """Headline (docs/results/turning/in_place*): in place, 20 strides. With hip-yaw actuators
    of 300 N·m the fastest slip-free rate slips <= 0.2° and so does 1.3x (the floor's μ_s
    = 0.75 is 1.5x the planner's μ_d = 0.5); 1.6x slips. With the default 60 N·m the hip yaw
    saturates at the fastest rate and the feet slip degrees (the actuator, not friction)."""
    cfg = CFG.with_overrides({"gait.turn_per_step": 0.3, "gait.step_length": 0.0,
                              "gait.step_width": 0.25, "planner.model": "multibody",
                              "gait.steps": 20})  # fmt: skip
    strong = cfg.with_overrides({"robot.actuators.torque_limit_nm.hip_yaw": 300.0})
    at, over, past = turn_study(strong, factors=(1.0, 1.3, 1.6))
    assert at["turn_rate_deg_s"] == pytest.approx(46.2, abs=0.1)
    assert at["total_foot_yaw_slip_deg"] <= 0.2 and over["total_foot_yaw_slip_deg"] <= 0.2
    assert past["total_foot_yaw_slip_deg"] > 1.0
    (weak,) = turn_study(cfg, factors=(1.0,))
    assert weak["torque_saturation_max_frac"] > 0.2 and weak["total_foot_yaw_slip_deg"] > 1.0
