"""Metrics of a walk from the simulator's ground truth (pure numpy; synthetic recordings)."""

import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import antislip
from antislip.footsteps import DOUBLE, LEFT, RIGHT
from antislip.sim.contact import covered_polygon
from antislip.sim.metrics import (
    Recording,
    combine_cop,
    compute_metrics,
    loaded_intervals,
    mirrored,
    polygon_margin,
    rect_margin,
    yaw_slip,
)

ABS_TOL_DEG = 1e-9  # [deg] exact-arithmetic slip results
PROP_TOL_DEG = 1e-7  # [deg] slip sums of random sequences (float round-off)
MARGIN_TOL_M = 1e-12  # [m] signed distances of hand-placed points
COP_TOL_M = 1e-12  # [m] force-weighted CoPs
SLIP_TOL_DEG = 1e-6  # [deg] slip of the hand-built recordings
SAT_FRAC_TOL = 1e-3  # [-] saturation fractions (n steps is not a multiple of 10)

MASS_KG = 70.0
G = 9.81
SOLE_HALF = (0.125, 0.075)  # [m] half-length, half-width of the default 0.25 x 0.15 sole
RBAR_M = 0.07  # [m] any positive mean radius; the tests do not look at the M_z metrics
MU = 0.75


# ---------------------------------------------------------------------------------------------
# loaded_intervals


@pytest.mark.parametrize(
    ("mask", "expected"),
    [
        ([0, 1, 1, 0, 0, 1, 0], [[1, 2], [5, 5]]),
        ([1, 1, 0, 1, 0, 1, 1], [[0, 1], [3, 3], [5, 6]]),  # runs touching both ends
        ([1], [[0, 0]]),
        ([1, 1, 1, 1], [[0, 3]]),
        ([0, 0, 0], []),
        ([], []),
    ],
)
def test_loaded_intervals(mask, expected):
    iv = loaded_intervals(np.array(mask, dtype=bool))
    assert iv.shape == (len(expected), 2)
    assert iv.tolist() == expected


# ---------------------------------------------------------------------------------------------
# yaw_slip


def test_yaw_ramp_while_loaded_gives_its_total():
    n = 101
    yaw = np.zeros(n)
    yaw[20:61] = np.radians(np.linspace(0.0, 2.0, 41))  # 2 deg while loaded
    yaw[61:] = np.radians(2.0)
    loaded = np.zeros(n, dtype=bool)
    loaded[10:70] = True
    total, largest, since = yaw_slip(yaw, loaded)
    assert total == pytest.approx(2.0, abs=ABS_TOL_DEG)
    assert largest == pytest.approx(2.0, abs=ABS_TOL_DEG)
    assert np.nanmax(np.abs(since)) == pytest.approx(2.0, abs=ABS_TOL_DEG)


def test_two_stances_add_up_and_largest_is_the_bigger_one():
    yaw = np.radians(np.r_[np.linspace(0.0, 1.0, 10), np.full(5, 1.0), np.linspace(1.0, -2.0, 10)])
    loaded = np.r_[np.ones(10), np.zeros(5), np.ones(10)].astype(bool)
    total, largest, _ = yaw_slip(yaw, loaded)
    assert total == pytest.approx(4.0, abs=ABS_TOL_DEG)
    assert largest == pytest.approx(3.0, abs=ABS_TOL_DEG)


def test_bounce_does_not_hide_slip_when_yaw_holds_in_the_gap():
    # yaw ramps 1.5 deg, holds through a 3-sample bounce, then ramps 1.5 deg more
    yaw = np.radians(np.r_[np.linspace(0.0, 1.5, 100), np.full(3, 1.5), np.linspace(1.5, 3.0, 100)])
    loaded = np.ones(yaw.size, dtype=bool)
    loaded[100:103] = False
    total, largest, _ = yaw_slip(yaw, loaded)
    assert loaded_intervals(loaded).shape == (2, 2)
    assert total == pytest.approx(3.0, abs=ABS_TOL_DEG)
    assert largest < 0.6 * total  # neither part alone holds the slip


def test_bounce_with_yaw_still_ramping_loses_only_the_gap():
    # yaw ramps at a constant rate through a short bounce: the parts add up to the whole ramp
    # less what turned between the last loaded sample before and the first one after the gap
    n, whole = 1000, 3.0
    yaw = np.radians(np.linspace(0.0, whole, n))
    loaded = np.ones(n, dtype=bool)
    loaded[500:503] = False
    total, largest, _ = yaw_slip(yaw, loaded)
    step = whole / (n - 1)
    assert total == pytest.approx(whole - 4 * step, abs=ABS_TOL_DEG)
    assert total > 0.99 * whole
    assert largest < 0.6 * total


def test_jitter_inside_one_interval_adds_nothing():
    x = np.radians(0.8)
    yaw = np.r_[np.zeros(5), np.linspace(0.0, x, 5), np.linspace(x, 0.0, 5), np.zeros(5)]
    loaded = np.ones(yaw.size, dtype=bool)
    total, largest, since = yaw_slip(yaw, loaded)
    assert total == pytest.approx(0.0, abs=ABS_TOL_DEG)
    assert largest == pytest.approx(0.0, abs=ABS_TOL_DEG)
    # the since-loading series still sees the excursion
    assert np.nanmax(since) == pytest.approx(0.8, abs=ABS_TOL_DEG)


def test_since_loading_is_nan_unloaded_and_zero_at_each_touch_down():
    rng = np.random.default_rng(3)
    yaw = np.cumsum(rng.normal(0.0, 0.01, 40)) + 0.5
    loaded = np.zeros(40, dtype=bool)
    loaded[3:12] = loaded[15:16] = loaded[20:40] = True
    _, _, since = yaw_slip(yaw, loaded)
    assert since.shape == (40,)
    assert np.all(np.isnan(since[~loaded]))
    assert np.all(np.isfinite(since[loaded]))
    for k in (3, 15, 20):
        assert since[k] == 0.0
    assert since[11] == pytest.approx(np.degrees(yaw[11] - yaw[3]), abs=ABS_TOL_DEG)
    assert since[39] == pytest.approx(np.degrees(yaw[39] - yaw[20]), abs=ABS_TOL_DEG)


def test_never_loaded_foot_has_no_slip():
    total, largest, since = yaw_slip(np.linspace(0.0, 1.0, 8), np.zeros(8, dtype=bool))
    assert (total, largest) == (0.0, 0.0)
    assert np.all(np.isnan(since))


@st.composite
def _yaw_and_mask(draw):
    n = draw(st.integers(min_value=1, max_value=60))
    yaw = draw(st.lists(st.floats(-10.0, 10.0), min_size=n, max_size=n))
    mask = draw(st.lists(st.booleans(), min_size=n, max_size=n))
    return np.array(yaw), np.array(mask, dtype=bool)


@settings(max_examples=200, deadline=None)
@given(_yaw_and_mask())
def test_yaw_slip_property(data):
    yaw, loaded = data
    total, largest, since = yaw_slip(yaw, loaded)
    # independent reference: walk the samples, open / close intervals by hand
    changes, start = [], None
    ref_since = [float("nan")] * len(yaw)
    for k, on in enumerate(loaded.tolist()):
        if on and start is None:
            start = k
        if on:
            ref_since[k] = float(yaw[k] - yaw[start]) * 180.0 / np.pi
        if start is not None and (not on or k == len(yaw) - 1):
            end = k if on else k - 1
            changes.append(abs(float(yaw[end]) - float(yaw[start])) * 180.0 / np.pi)
            start = None
    assert total >= largest >= 0.0
    assert total == pytest.approx(sum(changes), abs=PROP_TOL_DEG)
    assert largest == pytest.approx(max(changes, default=0.0), abs=PROP_TOL_DEG)
    np.testing.assert_allclose(since, ref_since, atol=PROP_TOL_DEG, equal_nan=True)


# ---------------------------------------------------------------------------------------------
# rect_margin

HX, HY = 0.125, 0.075


def test_rect_margin_inside_edge_outside():
    pts = np.array(
        [
            [0.0, 0.0],  # centre: nearest edge is the side, hy away
            [0.1, 0.0],  # nearer the front edge
            [-0.05, -0.06],  # nearer the right side
            [HX, 0.0],  # on the front edge
            [0.0, -HY],  # on the side
            [HX, HY],  # on a corner
            [HX + 0.03, 0.01],  # outside, in front
            [0.02, -HY - 0.02],  # outside, beside
            [HX + 0.03, HY + 0.04],  # outside, corner region: 3-4-5
            [-HX - 0.06, -HY - 0.08],  # outside, opposite corner: 6-8-10
        ]
    )
    expected = [HY, 0.025, 0.015, 0.0, 0.0, 0.0, -0.03, -0.02, -0.05, -0.10]
    np.testing.assert_allclose(rect_margin(pts, HX, HY), expected, atol=MARGIN_TOL_M)


#: a point (x, y) and a rectangle's half-lengths (hx, hy), m
POINT_AND_RECT = given(
    st.floats(-0.5, 0.5),
    st.floats(-0.5, 0.5),
    st.floats(0.01, 0.3),
    st.floats(0.01, 0.3),
)


@settings(max_examples=200, deadline=None)
@POINT_AND_RECT
def test_rect_margin_property(x, y, hx, hy):
    m = float(rect_margin(np.array([[x, y]]), hx, hy)[0])
    # independent: distance to the nearest point of the rectangle (outside), or to the
    # nearest of the four edge lines (inside)
    cx, cy = min(max(x, -hx), hx), min(max(y, -hy), hy)
    outside = np.hypot(x - cx, y - cy)
    if outside > 0:
        assert m == pytest.approx(-outside, abs=1e-12)
    else:
        assert m == pytest.approx(min(hx - x, hx + x, hy - y, hy + y), abs=1e-12)
        assert m >= 0.0


# ---------------------------------------------------------------------------------------------
# combine_cop


def test_combine_cop_weighs_by_force_and_ignores_light_or_unloaded_feet():
    nan = np.nan
    cop = np.array(
        [
            [[0.0, 0.0], [1.0, 2.0]],  # 100 N and 300 N
            [[0.2, 0.1], [1.0, 2.0]],  # right foot under the minimum
            [[0.2, 0.1], [1.0, 2.0]],  # both under the minimum
            [[nan, nan], [nan, nan]],  # neither foot in contact
            [[nan, nan], [0.3, -0.4]],  # left CoP undefined despite a force
        ]
    )
    fz = np.array([[100.0, 300.0], [100.0, 10.0], [5.0, 10.0], [0.0, 0.0], [500.0, 50.0]])
    out = combine_cop(cop, fz, min_fz=20.0)
    np.testing.assert_allclose(out[0], [0.75, 1.5], atol=COP_TOL_M)
    np.testing.assert_allclose(out[1], [0.2, 0.1], atol=COP_TOL_M)
    assert np.all(np.isnan(out[2])) and np.all(np.isnan(out[3]))
    np.testing.assert_allclose(out[4], [0.3, -0.4], atol=COP_TOL_M)


# ---------------------------------------------------------------------------------------------
# compute_metrics on a recording that mirrors a real plan


@pytest.fixture(scope="module")
def tiny_plan():
    cfg = antislip.load_config(overrides={"gait.steps": 1})
    return antislip.plan(cfg, case=1)


def _rot_z(psi: np.ndarray) -> np.ndarray:
    c, s = np.cos(psi), np.sin(psi)
    R = np.zeros(psi.shape + (3, 3))
    R[..., 0, 0], R[..., 0, 1], R[..., 1, 0], R[..., 1, 1] = c, -s, s, c
    R[..., 2, 2] = 1.0
    return R


def _mirror(plan, **replace) -> Recording:
    n = plan.t.size
    weight = MASS_KG * G
    sup = np.asarray(plan.support)
    ankle = np.stack([plan.ankle_left, plan.ankle_right], axis=1)
    fz = np.zeros((n, 2))
    fz[sup == DOUBLE] = 0.5 * weight
    fz[sup == LEFT, 0] = weight
    fz[sup == RIGHT, 1] = weight
    pad_force = np.zeros((n, 2, 3))
    pad_force[:, :, 2] = fz
    cop = np.where((fz > 0)[:, :, None], ankle[:, :, :2], np.nan)
    quat = np.zeros((n, 4))
    quat[:, 0] = 1.0
    fields = dict(
        dt=plan.dt,
        plan_index=np.arange(n),
        trunk_quat_wxyz=quat,
        base_pos=plan.pelvis.copy(),
        ankle_pos=ankle,
        foot_mat=np.broadcast_to(np.eye(3), (n, 2, 3, 3)).copy(),
        pad_force=pad_force,
        pad_mz=np.zeros((n, 2)),
        pad_cop=cop,
        ft_cop=cop.copy(),
        ft_fz=fz.copy(),
        q=plan.q.copy(),
        qd=np.gradient(plan.q, plan.dt, axis=0),
        actuator_force=np.zeros((n, 12)),
        weight_n=weight,
        mu=np.full(n, MU),
    )
    fields.update(replace)
    return Recording(**fields)


def _truncate(rec: Recording, m: int) -> Recording:
    kw = {k: getattr(rec, k) for k in rec.__dataclass_fields__}
    for k, v in kw.items():
        if isinstance(v, np.ndarray):
            kw[k] = v[:m]
    return Recording(**kw)


def _metrics(plan, rec, *, fell=False, unstable=False):
    act = plan.config.robot.actuators
    return compute_metrics(
        rec,
        plan,
        sole_polygon=covered_polygon(2 * SOLE_HALF[0], 2 * SOLE_HALF[1]),
        rbar_m=RBAR_M,
        joint_names=plan.joint_names,
        torque_limit_nm=np.array(act.per_joint("torque_limit_nm")),
        velocity_limit_rad_s=np.array(act.per_joint("velocity_limit_rad_s")),
        fell=fell,
        unstable=unstable,
    )


def test_a_recording_that_follows_the_plan_is_a_clean_walk(tiny_plan):
    rec = _mirror(tiny_plan)
    m, series = _metrics(tiny_plan, rec)
    assert m["completed"] is True
    assert m["fell"] is False and m["unstable"] is False
    assert m["strides_completed"] == tiny_plan.config.gait.steps == 1
    assert m["total_foot_yaw_slip_deg"] == 0.0
    assert m["max_stance_foot_yaw_slip_deg"] == 0.0
    assert m["max_foot_yaw_slip_deg"] == 0.0
    assert m["max_abs_yaw_deg"] == 0.0
    assert m["final_yaw_deg"] == 0.0
    assert m["min_cop_edge_margin_m"] == pytest.approx(SOLE_HALF[1], abs=MARGIN_TOL_M)
    assert m["torque_saturation_max_frac"] == 0.0
    assert m["plan_wait_s"] == 0.0
    # both feet in contact exactly where the plan has double support
    assert np.array_equal(series["loaded"].all(axis=1), tiny_plan.support == DOUBLE)
    # the pelvis walks one step length (one stride, then the closing step brings the feet
    # alongside)
    assert m["distance_m"] == pytest.approx(tiny_plan.config.gait.step_length, abs=1e-3)


def test_one_degree_of_stance_yaw_is_counted_once(tiny_plan):
    n = tiny_plan.t.size
    stance = np.flatnonzero(tiny_plan.support == LEFT)  # left foot carries the robot
    psi = np.zeros(n)
    psi[stance] = np.radians(np.linspace(0.0, 1.0, stance.size))
    psi[stance[-1] + 1 :] = np.radians(1.0)  # the foot keeps the yaw it slipped to
    foot_mat = np.broadcast_to(np.eye(3), (n, 2, 3, 3)).copy()
    foot_mat[:, 0] = _rot_z(psi)
    m, series = _metrics(tiny_plan, _mirror(tiny_plan, foot_mat=foot_mat))
    assert m["total_foot_yaw_slip_deg"] == pytest.approx(1.0, abs=SLIP_TOL_DEG)
    assert m["max_stance_foot_yaw_slip_deg"] == pytest.approx(1.0, abs=SLIP_TOL_DEG)
    assert m["max_foot_yaw_slip_deg"] == pytest.approx(1.0, abs=SLIP_TOL_DEG)
    assert np.nanmax(series["foot_yaw_deg"][:, 0]) == pytest.approx(1.0, abs=SLIP_TOL_DEG)
    # the CoP is still at the (rotated) ankle, the trunk did not turn
    assert m["min_cop_edge_margin_m"] == pytest.approx(SOLE_HALF[1], abs=MARGIN_TOL_M)
    assert m["max_abs_yaw_deg"] == 0.0
    assert m["completed"] is True


def test_cop_near_the_sole_edge_reduces_the_margin(tiny_plan):
    rec = _mirror(tiny_plan)
    cop = rec.pad_cop.copy()
    k = np.flatnonzero(tiny_plan.support == RIGHT)[10]
    cop[k, 1, 0] += SOLE_HALF[0] - 0.01  # 1 cm behind the right toe edge
    m, _ = _metrics(tiny_plan, _mirror(tiny_plan, pad_cop=cop))
    assert m["min_cop_edge_margin_m"] == pytest.approx(0.01, abs=1e-9)


def test_runs_that_end_early_or_fall_are_not_completed(tiny_plan):
    rec = _mirror(tiny_plan)
    m_half, _ = _metrics(tiny_plan, _truncate(rec, tiny_plan.t.size // 2))
    assert m_half["completed"] is False
    assert _metrics(tiny_plan, rec, fell=True)[0]["completed"] is False
    assert _metrics(tiny_plan, rec, unstable=True)[0]["completed"] is False


def test_torque_saturation_fraction_per_joint(tiny_plan):
    n = tiny_plan.t.size
    limits = np.array(tiny_plan.config.robot.actuators.per_joint("torque_limit_nm"))
    joint = 3  # left knee
    tau = np.zeros((n, 12))
    k = n // 10
    tau[: k // 2, joint] = limits[joint]  # at the limit, both signs count
    tau[k // 2 : k, joint] = -limits[joint]
    tau[k : 2 * k, joint] = 0.9 * limits[joint]  # below the limit: not saturated
    tau[:, 2] = 0.98 * limits[2]  # another joint close to, but below SATURATED of its limit
    m, _ = _metrics(tiny_plan, _mirror(tiny_plan, actuator_force=tau))
    frac = m["torque_saturation_frac"]
    name = tiny_plan.joint_names[joint]
    assert frac[name] == pytest.approx(0.1, abs=SAT_FRAC_TOL)
    assert frac[name] == pytest.approx(k / n, abs=1e-12)
    assert all(v == 0.0 for nm, v in frac.items() if nm != name)
    assert m["torque_saturation_max_frac"] == frac[name]


# ---------------------------------------------------------------------------------------------
# no MuJoCo


def test_metrics_module_does_not_import_mujoco():
    code = "import sys, antislip.sim.metrics; sys.exit('mujoco' in sys.modules)"
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr


@settings(max_examples=200, deadline=None)
@POINT_AND_RECT
def test_polygon_margin_of_a_rectangle_is_rect_margin(x, y, hx, hy):
    """The polygon margin the simulator uses for any sole equals the rectangle's closed form."""
    poly = covered_polygon(2 * hx, 2 * hy)
    pts = np.array([[x, y]])
    assert polygon_margin(pts, poly)[0] == pytest.approx(rect_margin(pts, hx, hy)[0], abs=1e-12)


def test_polygon_margin_of_a_triangle():
    tri = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])  # counter-clockwise
    pts = np.array([[0.2, 0.2], [0.5, -0.5], [1.0, 1.0], [0.0, 0.0]])
    expected = [0.2, -0.5, -np.sqrt(2) / 2, 0.0]
    np.testing.assert_allclose(polygon_margin(pts, tri), expected, atol=1e-12)
    np.testing.assert_allclose(mirrored(tri), [[0.0, -1.0], [1.0, 0.0], [0.0, 0.0]])
