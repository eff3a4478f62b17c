"""Yaw-friction limits: the paper's 0.528 s / 3.0 km/h, and what the landing phase costs."""

import pytest

from antislip import InfeasibleGait, gait_limits, load_config, plan

PAPER_TOL = 0.005  # ±0.5 %, the requirement
PAPER = {"gait.step_height": 0, "gait.landing_time": 0}  # the paper's flat swing, no landing


def test_flat_swing_reproduces_the_paper():
    lim = gait_limits(load_config(overrides=PAPER))
    assert lim.t_fcri_nm == pytest.approx(26.8, abs=0.05)
    assert lim.t_swing_bound_s == pytest.approx(0.4756, abs=2e-4)
    assert lim.step_cycle_bound_s == pytest.approx(0.528, rel=PAPER_TOL)
    assert lim.speed_bound_kmh == pytest.approx(3.0, rel=PAPER_TOL)
    assert lim.swing_travel_m == pytest.approx(0.88)


def test_step_height_shortens_the_minimum_slightly():
    """The lift adds normal force early in each half-swing and removes it near mid-swing; the
    bang-bang profile profits (README): T_min drops by about 1 %."""
    flat = gait_limits(load_config(overrides=PAPER))
    lifted = gait_limits(load_config(overrides={"gait.landing_time": 0}))
    assert lifted.t_swing_bound_s < flat.t_swing_bound_s
    assert lifted.t_swing_bound_s == pytest.approx(flat.t_swing_bound_s, rel=0.03)
    assert lifted.t_swing_bound_flat_s == flat.t_swing_bound_s


def test_limits_scale_with_friction():
    a = gait_limits(load_config(overrides={"ground.mu_design": 0.25, **PAPER}))
    b = gait_limits(load_config(overrides=PAPER))
    assert a.t_swing_bound_s == pytest.approx(b.t_swing_bound_s * 2**0.5, rel=1e-9)


def test_too_short_a_cycle_is_an_error_naming_the_minimum():
    cfg = load_config(overrides={"gait.cycle": 0.5})
    with pytest.raises(InfeasibleGait) as ei:
        plan(cfg)
    lim = gait_limits(cfg)
    assert f"{lim.step_cycle_bound_s:.4f} s" in str(ei.value)
    assert ei.value.available == pytest.approx(lim.step_cycle_bound_s)


def test_cycle_min_plans_at_the_minimum():
    p = plan(load_config(overrides={"gait.cycle": "min"}), case=1)
    lim = p.limits
    assert p.summary["t_single_support_s"] >= lim.t_swing_bound_s
    assert p.summary["t_single_support_s"] < lim.t_swing_bound_s + 0.0011
    assert p.summary["mz_ratio_max"] <= 1.0


def test_landing_phase_lengthens_the_cycle_by_its_time():
    """The forward motion ends landing_time before touch-down, with the foot at the clearance:
    the single support grows by landing_time (whole samples), the x-window's own minimum by the
    clearance's slightly different lift only."""
    off = gait_limits(load_config(overrides={"gait.landing_time": 0}))
    on = gait_limits(load_config())
    assert on.landing_time_s == pytest.approx(0.04)
    assert on.t_swing_bound_s - on.landing_time_s == pytest.approx(off.t_swing_bound_s, rel=0.002)
    r = load_config().gait.double_support_ratio
    assert on.step_cycle_bound_s == pytest.approx(on.t_swing_bound_s / (1 - r))
    # the default gait: 0.566 s (the paper's 0.528 s + 7 %), 2.80 km/h
    assert on.step_cycle_bound_s == pytest.approx(0.566, abs=1e-3)


def test_the_sole_reaches_its_polygon_towards_the_other_foot():
    """The replanner's foot clearance: a rectangle's half width; a polygon's own inner edge, not
    its bounding box's (the G1's sole is 6 cm wide, its default bounding width 15 cm)."""
    from antislip.config import SoleConfig
    from antislip.limits import sole_inner_reach

    assert sole_inner_reach(SoleConfig(length=0.2, width=0.1)) == pytest.approx(0.05)
    poly = [(-0.05, -0.02), (0.12, -0.03), (0.12, 0.03), (-0.05, 0.04)]
    assert sole_inner_reach(SoleConfig(polygon=poly)) == pytest.approx(0.03)
