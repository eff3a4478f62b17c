"""Test-session setup: headless offscreen rendering must be chosen before MuJoCo is imported."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")
os.environ.setdefault("MPLBACKEND", "Agg")


def planned_reference(steps: int):
    """(cfg, Case 1 plan, nominal MuJoCo model, joint reference) of a short default walk, for
    the sim tests that drive the plant or the estimator by hand."""
    from antislip import load_config, plan
    from antislip.sim.controllers import joint_reference
    from antislip.sim.model import build_model

    cfg = load_config(overrides={"gait.steps": steps})
    p = plan(cfg, case=1)
    nominal = build_model(cfg)
    ref = joint_reference(
        p,
        nominal,
        feedforward_mode=cfg.sim.feedforward,
        compensate_pads=cfg.sim.compensate_pads,
        kp=cfg.sim.kp,
        kv=cfg.sim.kv,
    )
    return cfg, p, nominal, ref
