"""Yaw-friction limits: the paper's 0.528 s / 3.0 km/h."""

import pytest

from antislip import InfeasibleGait, gait_limits, load_config, plan

PAPER_TOL = 0.005  # ±0.5 %, the requirement


def test_flat_swing_reproduces_the_paper():
    lim = gait_limits(load_config(overrides={"gait.step_height": 0}))
    assert lim.t_fcri_nm == pytest.approx(26.8, abs=0.05)
    assert lim.t_swing_min_s == pytest.approx(0.4756, abs=2e-4)
    assert lim.step_cycle_min_s == pytest.approx(0.528, rel=PAPER_TOL)
    assert lim.speed_max_kmh == pytest.approx(3.0, rel=PAPER_TOL)
    assert lim.swing_travel_m == pytest.approx(0.88)


def test_step_height_shortens_the_minimum_slightly():
    """The lift adds normal force early in each half-swing and removes it near mid-swing; the
    bang-bang profile profits (README): T_min drops by about 1 %."""
    flat = gait_limits(load_config(overrides={"gait.step_height": 0}))
    lifted = gait_limits(load_config())
    assert lifted.t_swing_min_s < flat.t_swing_min_s
    assert lifted.t_swing_min_s == pytest.approx(flat.t_swing_min_s, rel=0.03)
    assert lifted.t_swing_min_flat_s == flat.t_swing_min_s


def test_limits_scale_with_friction():
    a = gait_limits(load_config(overrides={"ground.mu_design": 0.25, "gait.step_height": 0}))
    b = gait_limits(load_config(overrides={"gait.step_height": 0}))
    assert a.t_swing_min_s == pytest.approx(b.t_swing_min_s * 2**0.5, rel=1e-9)


def test_too_short_a_cycle_is_an_error_naming_the_minimum():
    cfg = load_config(overrides={"gait.cycle": 0.5})
    with pytest.raises(InfeasibleGait) as ei:
        plan(cfg)
    lim = gait_limits(cfg)
    assert f"{lim.step_cycle_min_s:.4f} s" in str(ei.value)
    assert ei.value.available == pytest.approx(lim.step_cycle_min_s)


def test_cycle_min_plans_at_the_minimum():
    p = plan(load_config(overrides={"gait.cycle": "min"}), case=1)
    lim = p.limits
    assert p.summary["t_single_support_s"] >= lim.t_swing_min_s
    assert p.summary["t_single_support_s"] < lim.t_swing_min_s + 0.0011
    assert p.summary["mz_ratio_max"] <= 1.0
