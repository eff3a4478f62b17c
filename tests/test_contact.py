"""Tests of the sprung-pad sole contact model (antislip.sim.contact).

The physical checks build a floor plus one free-floating foot (a body of mass
M = N / g carrying the pads), let it settle, and find the *breakaway* load: the
smallest constant yaw torque (or horizontal force) that makes the foot rotate
more than YAW_SLIP_ANGLE (or slide more than SLIDE_SLIP_DIST) within HOLD_S,
found by bisection from the settled state.  A constant-load hold is used rather
than a ramp because with a ramp the foot's inertia delays the detection (a
1.5 s ramp to 1.3x reads ~1.08x) - see the module report.  MuJoCo's soft
friction creeps slowly below the limit (~0.03 deg/s at 0.97x), hence the
rotation / travel thresholds.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import mujoco
import numpy as np
import pytest

try:
    from antislip.sim import contact
except ImportError:  # package not installed: use the source tree
    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "src"))
    from antislip.sim import contact
from antislip.sim.breakaway import build_foot  # noqa: E402

# ----------------------------------------------------------------- named tolerances
YAW_TOL = 0.05  # yaw breakaway within 5 % of mu N rbar (Eq. 12 of Zhao & Gao 2019)
SLIDE_TOL = 0.02  # slide breakaway within 2 % of mu N
LOAD_SHARE_TOL = 0.02  # settled pad load vs w_i N, in units of N / n_pads
COP_TOL = 0.003  # m, centre-of-pressure error for an off-centre load
RBAR_GRID_TOL = 0.01  # sum w_i |p_i| vs rbar for the 5 x 5 Simpson layout
NAIVE_BOX_YAW_MIN = 1.0 + 3 * YAW_TOL  # a rigid box must read far above the limit (~1.87)
NAIVE_BOX_YAW_EXPECTED = 1.87  # corner contacts: r_corner / rbar = 0.1458 / 0.07797

# ----------------------------------------------------------------- scene parameters
SOLE_LENGTH = 0.25  # m
SOLE_WIDTH = 0.15  # m
SOLE_Z = -0.08  # m, sole plane below the ankle (foot body origin)
RBAR_025_015 = 0.07797  # m, closed form for 0.25 x 0.15
YAW_SLIP_ANGLE = math.radians(1.0)  # rad
SLIDE_SLIP_DIST = 0.002  # m
HOLD_S = 1.0  # s, time a constant load is held in each bisection trial
BISECT_ITERS = 9
SETTLE_S = 0.5  # s
G = contact.GRAVITY

LOADS_MU = [(300.0, 0.5), (300.0, 0.75), (700.0, 0.5), (700.0, 0.75)]


# ----------------------------------------------------------------- helpers
def build_foot_scene(
    load_n: float, mu: float, *, design_load_n: float | None = None, naive_box: bool = False
) -> tuple[mujoco.MjModel, mujoco.MjData, np.ndarray]:
    """Floor + a free foot of mass load_n / g; returns the settled (model, data, pad ids).

    The pad sole is :func:`antislip.sim.breakaway.build_foot`'s; ``naive_box`` builds the same
    foot without pads, standing on its box (the rigid-box baseline)."""
    if not naive_box:
        scene = build_foot(load_n, mu, design_load_n=design_load_n, settle_s=SETTLE_S)
        return scene.model, scene.data, contact.pad_geom_ids(scene.model)
    spec = mujoco.MjSpec()
    contact.configure_contact_options(spec)
    contact.add_floor(spec, mu)
    mass = load_n / G
    foot = spec.worldbody.add_body()
    foot.name = "foot"
    foot.pos = [0.0, 0.0, -SOLE_Z + 0.0005]
    foot.add_freejoint()
    box = foot.add_geom()
    box.type = mujoco.mjtGeom.mjGEOM_BOX
    box.size = [SOLE_LENGTH / 2, SOLE_WIDTH / 2, 0.01]
    box.pos = [0.0, 0.0, SOLE_Z + 0.01]
    box.friction = [mu, 0.0, 0.0]
    box.condim = 3
    foot.explicitinertial = True
    foot.mass = mass
    foot.ipos = [0.0, 0.0, SOLE_Z + 0.01]
    h2 = 0.1**2
    foot.inertia = [
        mass * (SOLE_WIDTH**2 + h2) / 12,
        mass * (SOLE_LENGTH**2 + h2) / 12,
        mass * (SOLE_LENGTH**2 + SOLE_WIDTH**2) / 12,
    ]
    model = spec.compile()
    data = mujoco.MjData(model)
    for _ in range(int(SETTLE_S / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return model, data, np.array([1])


def _yaw(data: mujoco.MjData, bid: int) -> float:
    q = data.xquat[bid]
    return 2.0 * math.atan2(q[3], q[0])


def slips(model: mujoco.MjModel, settled: mujoco.MjData, kind: str, load: float) -> bool:
    """Hold a constant yaw torque (kind='yaw', N m) or x force ('slide', N) from `settled`."""
    bid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_BODY, "foot")
    d = mujoco.MjData(model)
    mujoco.mj_copyData(d, model, settled)
    yaw0, x0 = _yaw(d, bid), float(d.xpos[bid, 0])
    axis = 5 if kind == "yaw" else 0
    for _ in range(int(HOLD_S / model.opt.timestep)):
        d.xfrc_applied[bid] = 0.0
        d.xfrc_applied[bid, axis] = load
        mujoco.mj_step(model, d)
        if kind == "yaw" and abs(_yaw(d, bid) - yaw0) > YAW_SLIP_ANGLE:
            return True
        if kind == "slide" and abs(d.xpos[bid, 0] - x0) > SLIDE_SLIP_DIST:
            return True
    return False


def breakaway_ratio(
    model: mujoco.MjModel,
    settled: mujoco.MjData,
    kind: str,
    reference: float,
    lo: float = 0.8,
    hi: float = 1.2,
) -> float:
    """Breakaway load / reference, by bisection on constant held loads in [lo, hi]."""
    assert not slips(model, settled, kind, lo * reference), f"{kind}: slips already at {lo}"
    assert slips(model, settled, kind, hi * reference), f"{kind}: no slip even at {hi}"
    for _ in range(BISECT_ITERS):
        mid = 0.5 * (lo + hi)
        if slips(model, settled, kind, mid * reference):
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


# ----------------------------------------------------------------- geometry / layout
def test_mean_sole_radius_closed_form_matches_integral():
    rbar = contact.mean_sole_radius(SOLE_LENGTH, SOLE_WIDTH)
    assert rbar == pytest.approx(RBAR_025_015, abs=1e-5)
    n = 1000  # midpoint rule
    x = (np.arange(n) + 0.5) / n * SOLE_LENGTH - SOLE_LENGTH / 2
    y = (np.arange(n) + 0.5) / n * SOLE_WIDTH - SOLE_WIDTH / 2
    gx, gy = np.meshgrid(x, y)
    assert np.hypot(gx, gy).mean() == pytest.approx(rbar, rel=1e-5)


def test_pad_layout_reaches_edges_and_weights_approximate_rbar():
    xy, w = contact.pad_layout(SOLE_LENGTH, SOLE_WIDTH)
    assert xy.shape == (25, 2) and w.shape == (25,)
    assert w.sum() == pytest.approx(1.0)
    assert np.all(w > 0)
    assert np.abs(xy[:, 0]).max() == pytest.approx(SOLE_LENGTH / 2)
    assert np.abs(xy[:, 1]).max() == pytest.approx(SOLE_WIDTH / 2)
    assert np.allclose(w @ xy, 0.0, atol=1e-12)  # load centred
    rbar = contact.mean_sole_radius(SOLE_LENGTH, SOLE_WIDTH)
    assert w @ np.hypot(xy[:, 0], xy[:, 1]) == pytest.approx(rbar, rel=RBAR_GRID_TOL)
    hx, hy = contact.covered_half_lengths(SOLE_LENGTH, SOLE_WIDTH)
    assert (hx, hy) == pytest.approx((SOLE_LENGTH / 2, SOLE_WIDTH / 2))
    assert contact.covered_polygon(SOLE_LENGTH, SOLE_WIDTH).shape == (4, 2)


def test_pad_stiffness_gives_design_deflection():
    _, w = contact.pad_layout(SOLE_LENGTH, SOLE_WIDTH)
    k, c = contact.pad_stiffness_damping(w, 700.0, deflection=0.5e-3)
    assert k.sum() == pytest.approx(700.0 / 0.5e-3)
    assert np.allclose(k / k.sum(), w) and np.allclose(c / c.sum(), w)


def test_add_sole_pads_builds_light_pads_and_options():
    spec = mujoco.MjSpec()
    contact.configure_contact_options(spec)
    contact.add_floor(spec, 0.6)
    foot = spec.worldbody.add_body()
    foot.name = "foot"
    foot.add_freejoint()
    g = foot.add_geom()
    g.size = [0.05, 0, 0]
    g.mass = 2.0
    names = contact.add_sole_pads(
        spec,
        foot,
        sole_length=SOLE_LENGTH,
        sole_width=SOLE_WIDTH,
        sole_z=SOLE_Z,
        foot_load_n=700.0,
        mu=0.6,
        prefix="left_",
    )
    m = spec.compile()
    assert names == [f"left_pad{i}" for i in range(25)]
    ids = contact.pad_geom_ids(m, "left_")
    assert len(ids) == 25
    assert m.nv == 6 + 25
    assert m.body_mass.sum() - 2.0 == pytest.approx(25 * contact.DEFAULT_PAD_MASS)
    assert np.all(m.geom_priority[ids] > m.geom_priority[0])
    assert np.all(m.geom_condim[ids] == 3)
    assert np.allclose(m.geom_friction[ids, 0], 0.6)
    assert m.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_DISCRETE
    assert m.opt.timestep == pytest.approx(0.001)
    foot_id = mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_BODY, "foot")
    assert np.all(m.geom_contype[m.geom_bodyid == foot_id] == 0)  # only pads touch


# ----------------------------------------------------------------- settled state
@pytest.mark.parametrize("design_load", [None, 700.0])
def test_settled_pads_carry_their_simpson_share(design_load):
    load = 300.0
    model, data, ids = build_foot_scene(load, 0.5, design_load_n=design_load)
    _, w = contact.pad_layout(SOLE_LENGTH, SOLE_WIDTH)
    force, mz = contact.sole_wrench(model, data, ids, data.xpos[1])
    assert force[2] == pytest.approx(load + 25 * contact.DEFAULT_PAD_MASS * G, rel=1e-3)
    assert abs(mz) < 1e-6
    per_pad = np.zeros(len(ids))
    f6 = np.zeros(6)
    for i in range(data.ncon):
        c = data.contact[i]
        mujoco.mj_contactForce(model, data, i, f6)
        per_pad[np.flatnonzero(ids == max(c.geom1, c.geom2))] = f6[0]
    assert np.allclose(per_pad, w * force[2], atol=LOAD_SHARE_TOL * force[2] / len(ids))
    cop = contact.sole_center_of_pressure(model, data, ids)
    assert np.allclose(cop, data.xpos[1, :2], atol=1e-6)


def test_cop_follows_off_centre_load():
    load, total = 700.0, 1400.0
    model, data, ids = build_foot_scene(load, 0.5)
    target = np.array([0.06, 0.03])  # m from the sole centre
    c0 = data.xpos[1, :2].copy()
    for _ in range(800):
        com = data.xipos[1]
        arm = np.array([c0[0] + target[0] - com[0], c0[1] + target[1] - com[1], 0.0])
        data.xfrc_applied[1, :3] = [0.0, 0.0, -(total - load)]
        data.xfrc_applied[1, 3:] = np.cross(arm, [0.0, 0.0, -total])
        mujoco.mj_step(model, data)
    cop = contact.sole_center_of_pressure(model, data, ids)
    assert np.allclose(cop - c0, target, atol=COP_TOL)
    tilt = math.degrees(math.acos(min(1.0, data.xmat[1, 8])))
    assert tilt < 1.0  # 0.5 mm pads: ~0.7 deg at 2x design load here


def test_sole_wrench_balances_applied_yaw_torque_below_limit():
    load, mu = 700.0, 0.5
    model, data, ids = build_foot_scene(load, mu)
    tau = 0.5 * mu * load * contact.mean_sole_radius(SOLE_LENGTH, SOLE_WIDTH)
    for _ in range(300):
        data.xfrc_applied[1, 5] = tau
        mujoco.mj_step(model, data)
    _, mz = contact.sole_wrench(model, data, ids, data.xpos[1])
    assert mz == pytest.approx(-tau, rel=1e-2)


# ----------------------------------------------------------------- breakaway
@pytest.mark.parametrize(("load", "mu"), LOADS_MU)
def test_yaw_breakaway_matches_mu_n_rbar(load, mu):
    model, data, _ = build_foot_scene(load, mu)
    ref = mu * load * contact.mean_sole_radius(SOLE_LENGTH, SOLE_WIDTH)
    ratio = breakaway_ratio(model, data, "yaw", ref)
    assert abs(ratio - 1.0) <= YAW_TOL, ratio


@pytest.mark.parametrize(("load", "mu"), LOADS_MU)
def test_slide_breakaway_matches_mu_n(load, mu):
    model, data, _ = build_foot_scene(load, mu)
    ratio = breakaway_ratio(model, data, "slide", mu * load)
    assert abs(ratio - 1.0) <= SLIDE_TOL, ratio


def test_breakaway_at_part_load_of_stiffer_design():
    """Pads sized for 700 N carrying 300 N (e.g. double support) still read right."""
    load, mu = 300.0, 0.6
    model, data, _ = build_foot_scene(load, mu, design_load_n=700.0)
    rbar = contact.mean_sole_radius(SOLE_LENGTH, SOLE_WIDTH)
    assert abs(breakaway_ratio(model, data, "yaw", mu * load * rbar) - 1.0) <= YAW_TOL
    assert abs(breakaway_ratio(model, data, "slide", mu * load) - 1.0) <= SLIDE_TOL


def test_naive_rigid_box_fails_yaw_criterion():
    """The naive design (a box foot: 4 corner contacts) must fail, reading ~1.87x."""
    load, mu = 700.0, 0.5
    model, data, _ = build_foot_scene(load, mu, naive_box=True)
    ref = mu * load * contact.mean_sole_radius(SOLE_LENGTH, SOLE_WIDTH)
    ratio = breakaway_ratio(model, data, "yaw", ref, lo=0.8, hi=2.5)
    assert abs(ratio - 1.0) > YAW_TOL
    assert ratio > NAIVE_BOX_YAW_MIN
    assert ratio == pytest.approx(NAIVE_BOX_YAW_EXPECTED, rel=0.03)


def test_polygon_pad_layout_of_a_rectangle_is_the_simpson_grid():
    poly = contact.covered_polygon(SOLE_LENGTH, SOLE_WIDTH)
    xy, w = contact.polygon_pad_layout(poly)
    xy0, w0 = contact.pad_layout(SOLE_LENGTH, SOLE_WIDTH)
    np.testing.assert_allclose(xy, xy0, atol=1e-15)
    np.testing.assert_array_equal(w, w0)


def test_polygon_pad_layout_keeps_pads_on_the_sole_and_reaches_its_extremes():
    """G1's trapezoid sole (narrower at the heel): every pad on the polygon, the grid's outer
    pads on its edges, weights unchanged. The pads' weighted mean radius about the ankle is
    3.3 % below the polygon's own (the r̄ of the planner's T_fcri): moving the heel's corner
    pads inwards costs that much yaw friction in simulation, on the unsafe side."""
    from antislip.friction import mean_radius_polygon
    from antislip.sim.metrics import polygon_margin

    poly = np.array([[0.12, 0.03], [-0.05, 0.025], [-0.05, -0.025], [0.12, -0.03]])
    xy, w = contact.polygon_pad_layout(poly)
    margin = polygon_margin(xy, poly)
    assert np.all(margin >= -1e-9)
    assert np.isclose(margin, 0.0, atol=1e-9).sum() == 16  # the 5 x 5 grid's border
    assert w.sum() == pytest.approx(1.0)
    rbar_pads = float(np.sum(w * np.hypot(xy[:, 0], xy[:, 1])))
    assert rbar_pads / mean_radius_polygon(poly) == pytest.approx(0.967, abs=0.002)
