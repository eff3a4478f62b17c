"""Test-session setup: headless offscreen rendering must be chosen before MuJoCo is imported."""

import json
import os
from pathlib import Path

import pytest

pytest_plugins = ["pytester"]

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


def _under_ci() -> bool:
    """CI sets ``CI`` (``.ci/run`` exports ``CI=1``; the runner's own is ``CI=true``)."""
    return os.environ.get("CI", "").strip().lower() not in {"", "0", "false", "no"}


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    """Under CI a skip is a failure: a test that would skip for want of a GL backend, a
    browser or an optional package means ``.ci/run`` failed to install it, and must not pass
    unseen. Outside CI skips stay skips."""
    outcome = yield
    report = outcome.get_result()
    if _under_ci() and report.skipped and not hasattr(report, "wasxfail"):
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped under CI (CI is set), which fails: {reason}"


@pytest.hookimpl(hookwrapper=True)
def pytest_make_collect_report(collector):
    """The same for a module that skips whole at collection (``pytest.importorskip``)."""
    outcome = yield
    report = outcome.get_result()
    if _under_ci() and report.skipped:
        reason = report.longrepr[2] if isinstance(report.longrepr, tuple) else report.longrepr
        report.outcome = "failed"
        report.longrepr = f"skipped under CI (CI is set), which fails: {reason}"


RESULTS = Path(__file__).parents[1] / "docs" / "results"


def spread_pin(folder: str, field: str, file: str = "spread.json") -> tuple[float, float]:
    """(stored value, tolerance) of a chaotic stored number: ``docs/results/<folder>/<file>``,
    written by ``docs/results/spread.py``. The tolerance is 3x the largest deviation the same
    computation showed with the plan's pelvis shifted by 1-5 nm, in the lock's environment and
    in the newest versions' (its ``rule`` and ``values`` say so)."""
    entry = json.loads((RESULTS / folder / file).read_text())["fields"][field]
    return entry["stored"], entry["tolerance"]
