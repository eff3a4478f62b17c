"""The simulated robot (antislip.sim.plant): actuator limits, faults, model error."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest
from conftest import planned_reference
from hypothesis import given
from hypothesis import strategies as st

from antislip.sim.plant import Plant, torque_speed_bounds

KNEE = 3  # left knee, in plan.joint_names order
PUSH_IMPULSE_TOL = 0.05  # relative: momentum gained against F * T


@pytest.fixture(scope="module")
def short():
    return planned_reference(1)


def _plant(short, cfg=None, n=400):
    cfg0, p, nominal, ref = short
    cfg = cfg or cfg0
    pl = Plant(cfg, nominal, p.joint_names, n, cfg.ground.mu_static)
    pl.reset(ref.q[0], p.pelvis[0], ref.lift0, ref.ctrl(0))
    return pl, ref


def test_servo_torque_saturates_at_the_limit(short):
    pl, ref = _plant(short)
    u = ref.ctrl(0).copy()
    u[KNEE] += 1.0  # rad: kp * 1 = 40 kN*m asked
    pl.step(u, 0)
    tau = pl.recording().actuator_force[0, KNEE]
    assert tau == pytest.approx(short[0].robot.actuators.torque_limit_nm.knee, rel=0.01)


def test_no_driving_torque_above_the_speed_limit(short):
    pl, ref = _plant(short)
    d, m = pl.data, pl.model
    dof = int(pl.dof[KNEE])
    d.qvel[dof] = 9.0  # rad/s, above the 8 rad/s limit
    u = ref.ctrl(0).copy()
    u[KNEE] += 0.5  # ... and the servo asks to speed up further
    pl.step(u, 0)
    limit = short[0].robot.actuators.torque_limit_nm.knee
    # no driving torque (what remains is the implicit damping's change over the step)
    assert pl.recording().actuator_force[0, KNEE] <= 0.01 * limit
    # braking stays available: a command back gives the full negative torque
    d.qvel[dof] = 9.0
    u[KNEE] -= 1.0
    pl.step(u, 1)
    assert pl.recording().actuator_force[1, KNEE] == pytest.approx(-limit, rel=0.01)
    # MuJoCo's own clamp is only a backstop beyond the limit
    assert m.actuator_forcerange[pl.act_ids[KNEE], 1] == pytest.approx(1.5 * limit)


def test_push_gives_the_impulse_asked(short):
    cfg0 = short[0]
    f, t0, dur = np.array([40.0, 0.0, 0.0]), 0.2, 0.1
    cfg = cfg0.with_overrides(
        {"sim.push.force": f.tolist(), "sim.push.time": t0, "sim.push.duration": dur}
    )
    pl, ref = _plant(short, cfg, n=600)
    m, d = pl.model, pl.data
    mom = []
    for k in range(600):
        pl.step(ref.ctrl(0), 0)  # standing still
        mujoco.mj_subtreeVel(m, d)
        mom.append(d.subtree_linvel[0, 0] * float(np.sum(m.body_mass)))
        if k == 250:
            assert np.allclose(d.xfrc_applied[pl.trunk, :3], f)
    assert np.allclose(d.xfrc_applied[pl.trunk], 0.0)  # released after the push
    # momentum balance in x over the push and after it: Δp = F T + ∫ F_floor,x dt
    rec = pl.recording()
    fx = rec.pad_force[:, :, 0].sum(axis=1)
    k0, k1 = int(t0 / 0.001) - 10, 500
    impulse = f[0] * dur + np.sum(fx[k0 + 1 : k1 + 1]) * 0.001
    assert mom[k1] - mom[k0] == pytest.approx(impulse, abs=PUSH_IMPULSE_TOL * f[0] * dur)
    assert abs(np.sum(fx[k0 + 1 : k1 + 1]) * 0.001) > 0.5 * f[0] * dur  # the feet held it


def test_floor_change_sets_the_friction_of_floor_and_pads(short):
    cfg = short[0].with_overrides({"sim.floor_change.time": 0.1, "sim.floor_change.mu_static": 0.6})
    pl, ref = _plant(short, cfg, n=200)
    for k in range(200):
        pl.step(ref.ctrl(0), 0)
        if k == 99:
            assert pl.model.geom_friction[pl.pads[0], 0] == pytest.approx(0.75)
    assert np.all(pl.model.geom_friction[pl.pads, 0] == 0.6)
    assert pl.model.geom_friction[pl.floor, 0] == 0.6
    mu = pl.recording().mu
    assert mu[99] == 0.75 and mu[100] == 0.6


def test_mass_error_scales_the_simulated_robot_only(short):
    cfg0, p, nominal, _ = short
    total = float(np.sum(nominal.body_mass))
    pl, _ = _plant(short, cfg0.with_overrides({"sim.model_error.mass_scale": 1.1}))
    assert float(np.sum(pl.model.body_mass)) == pytest.approx(1.1 * total)
    assert float(np.sum(nominal.body_mass)) == pytest.approx(total)  # the model is untouched
    assert pl.weight_n == pytest.approx(1.1 * total * 9.81)


def test_recorded_joint_speed_is_that_of_the_recorded_step(short):
    """Each recorded sample is the state at t_k (what the forward pass of step k saw): the
    joint speeds too, not those after the integration."""
    pl, ref = _plant(short)
    d = pl.data
    dof = int(pl.dof[KNEE])
    d.qvel[dof] = 1.5
    pl.step(ref.ctrl(0), 0)
    assert d.qvel[dof] != pytest.approx(1.5, abs=1e-6)  # the step changed it ...
    assert pl.recording().qd[0, KNEE] == 1.5  # ... the record holds the speed at t_0


# ------------------------------------------------------------- torque drives (sim.actuation)
@pytest.fixture(scope="module")
def torque_plant_parts(short):
    from antislip.sim.model import build_model

    cfg0, p, _, ref = short
    cfg = cfg0.with_overrides({"sim.control": "wbc"})
    return cfg, p, build_model(cfg), ref


def _torque_plant(parts, n=50):
    cfg, p, nominal, ref = parts
    pl = Plant(cfg, nominal, p.joint_names, n, cfg.ground.mu_static)
    pl.reset(ref.q[0], p.pelvis[0], ref.lift0, np.zeros(12))
    return pl


def test_torque_drive_delivers_the_command_within_its_limits(torque_plant_parts):
    pl = _torque_plant(torque_plant_parts)
    assert pl.torque
    rng = np.random.default_rng(3)
    exact = 0
    for k in range(20):
        cmd = rng.uniform(-0.05, 0.05, 12) * pl.tau_max
        v = pl.data.qvel[pl.dof].copy()
        lo, hi = torque_speed_bounds(pl.tau_max, pl.v_max, v)
        pl.step(cmd, 0)
        got = pl.recording().actuator_force[k]
        inside = (cmd >= lo) & (cmd <= hi)
        np.testing.assert_array_equal(got[inside], cmd[inside])  # what was asked, to the bit
        np.testing.assert_array_equal(got, np.clip(cmd, lo, hi))
        exact += int(np.sum(inside))
    assert exact >= 200  # most commands were within the drives' limits


def test_torque_drive_gives_its_limit_at_the_limits(torque_plant_parts):
    pl = _torque_plant(torque_plant_parts)
    d = pl.data
    d.qvel[pl.dof] = 0.5 * pl.v_max * np.tile([1.0, -1.0], 6)  # half speed, both signs
    v = d.qvel[pl.dof].copy()
    cmd = 3.0 * pl.tau_max * np.tile([1.0, -1.0], 6)  # asks beyond the effort, driving
    pl.step(cmd, 0)
    got = pl.recording().actuator_force[0]
    # driving at half the speed limit: half the effort is left (the torque-speed line)
    np.testing.assert_allclose(np.abs(got), 0.5 * pl.tau_max, rtol=1e-12)
    assert np.all(np.sign(got) == np.sign(v))


def test_torque_drive_brakes_with_its_full_effort(torque_plant_parts):
    pl = _torque_plant(torque_plant_parts)
    d = pl.data
    d.qvel[pl.dof] = 2.0 * pl.v_max  # above the speed limit
    pl.step(-3.0 * pl.tau_max, 0)
    np.testing.assert_allclose(pl.recording().actuator_force[0], -pl.tau_max, rtol=1e-12)


@given(
    tau=st.floats(1.0, 500.0),
    vmax=st.floats(0.1, 50.0),
    qd=st.floats(-100.0, 100.0),
)
def test_torque_speed_bounds_are_the_drive_line(tau, vmax, qd):
    lo, hi = torque_speed_bounds(tau, vmax, qd)
    assert -tau <= lo <= 0.0 <= hi <= tau
    if qd >= 0:  # moving forward: braking (negative) has the full effort
        assert lo == -tau and hi == pytest.approx(tau * max(0.0, 1 - qd / vmax))
    else:
        assert hi == tau and lo == pytest.approx(-tau * max(0.0, 1 + qd / vmax))
