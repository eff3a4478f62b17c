"""The fault study (antislip.faults): settings, table, and a short run of every fault."""

from __future__ import annotations

import json

from antislip import load_config
from antislip.faults import FAULTS, fault_settings, fault_study, faults_markdown, mid_walk_time


def test_fault_settings_resolve_mid_walk_and_push_duration():
    cfg = load_config(overrides={"gait.steps": 10})
    t = mid_walk_time(cfg)
    from antislip import plan

    p = plan(cfg, 1)
    sw = p.timeline.swings[len(p.timeline.swings) // 2]
    assert sw.k0 * p.dt < t < (sw.k0 + sw.n) * p.dt  # inside the middle swing
    st = {s["variant"]: s for s in fault_settings(cfg)}
    assert set(st) == set(FAULTS)
    push = st["push +y 40 N, 0.2 s"]["overrides"]
    assert push == {
        "sim.push.force": [0.0, 40.0, 0.0],
        "sim.push.time": t,
        "sim.push.duration": 0.2,
    }
    assert st["floor μ_s 2.0"]["mu"] == 2.0 and st["floor μ_s 2.0"]["overrides"] == {}
    assert st["floor drops to μ_s 0.6"]["overrides"]["sim.floor_change.time"] == t
    assert st["nominal"]["mu"] == cfg.ground.mu_static


def test_short_fault_study_writes_a_table_that_says_how_each_walk_ended(tmp_path):
    rows = fault_study(load_config(), tmp_path, controls=("stabilized",), strides=2, workers=2)
    assert [r["fault"] for r in rows] == list(FAULTS)
    for r in rows:
        assert r["control"] == "stabilized" and r["case"] == 1
        assert r["completed"], r["fault"]
    md = (tmp_path / "faults.md").read_text()
    assert md.count("\n") == len(FAULTS) + 2 and "| nominal | stabilized | yes (2) |" in md
    data = json.loads((tmp_path / "faults.json").read_text())
    assert data["strides"] == 2 and len(data["faults"]) == len(FAULTS)


def test_a_fall_is_never_shown_as_a_walk():
    row = {"fault": "x", "control": "open_loop", "fell": True, "completed": False,
           "strides_completed": 3, "strides_planned": 50}  # fmt: skip
    assert "FELL (3/50)" in faults_markdown([row])
    ended = {"fault": "y", "control": "stabilized", "fell": False, "completed": False,
             "unstable": True}  # fmt: skip
    assert "UNSTABLE" in faults_markdown([ended])


def test_every_fault_resolves_to_a_valid_config_with_only_its_own_change():
    """Each fault, applied the way the study applies it (with every cross-key rule checked),
    changes its own keys and nothing else of the simulation."""
    cfg = load_config(overrides={"gait.steps": 4})
    nominal = cfg.sim
    for st in fault_settings(cfg):
        c = load_config(
            overrides={"gait.steps": 4, "ground.mu_static": st["mu"], **st["overrides"]}
        )
        name, s = st["variant"], c.sim
        assert c == cfg.with_overrides({"ground.mu_static": st["mu"], **st["overrides"]}), name
        pushed = name.startswith("push")
        assert (s.push.duration == 0.2 and abs(s.push.force[0]) + abs(s.push.force[1]) == 40.0) \
            if pushed else s.push == nominal.push, name  # fmt: skip
        assert (s.floor_change.mu_static == 0.6) == name.startswith("floor drops"), name
        assert (s.model_error.mass_scale != 1.0) == name.startswith("mass"), name
        assert (s.noise.imu_rad > 0 and s.noise.force_n > 0) == (name == "sensor noise"), name
        assert (s.latency_steps == 1) == (name == "latency 1 step"), name
        assert (c.ground.mu_static != cfg.ground.mu_static) == name.startswith("floor μ"), name
