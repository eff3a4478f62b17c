"""The stored spreads of chaotic numbers (``docs/results/*/spread.json``, written by
``docs/results/spread.py``): each agrees with the result it sits beside, and its tolerance is
what its rule says, from the values it records."""

import importlib.util
import json
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).parents[1]
_spec = importlib.util.spec_from_file_location(
    "antislip_results_spread", ROOT / "docs" / "results" / "spread.py"
)
spread = sys.modules.setdefault("antislip_results_spread", importlib.util.module_from_spec(_spec))
_spec.loader.exec_module(spread)


@pytest.mark.parametrize("name", list(spread.CLAIMS))
def test_each_spread_is_stored_beside_its_result_and_follows_its_rule(name):
    claim = spread.CLAIMS[name]
    doc = json.loads((spread.RESULTS / claim.file).read_text())
    assert doc["claim"] == name
    assert set(doc["environments"]) == {"lock", "newest"}, doc["environments"]
    lock = doc["environments"]["lock"]
    assert lock["python_version"].startswith("3.11")
    for field, entry in doc["fields"].items():
        assert entry["stored"] == claim.stored(field), field  # the result it sits beside
        values = entry["values"]
        assert set(values) == {"lock", "newest"} and values["lock"][0] == entry["stored"]
        assert all(len(v) == len(spread.KS) for v in values.values())
        if isinstance(entry["stored"], bool):
            assert entry["always"] == all(x == entry["stored"] for v in values.values() for x in v)
            continue
        dev = max(abs(x - entry["stored"]) for v in values.values() for x in v)
        assert entry["max_deviation"] == dev
        assert entry["tolerance"] == spread.FACTOR * dev


def test_the_pelvis_offset_moves_the_joints_by_rounding_and_nothing_else():
    """``planner.pelvis_offset_m``, the perturbation the spreads use: 1 nm moves the joint
    references by ~1e-9 rad and leaves the CoM and the ZMP reference as they were."""
    import numpy as np

    from antislip import load_config, plan

    base = plan(load_config(overrides={"gait.steps": 1}), case=1)
    moved = plan(load_config(overrides={"gait.steps": 1, "planner.pelvis_offset_m": 1e-9}), case=1)
    np.testing.assert_array_equal(moved.com, base.com)
    np.testing.assert_array_equal(moved.zmp_ref, base.zmp_ref)
    dq = np.max(np.abs(moved.q - base.q))
    assert 0.0 < dq < 1e-8, dq
    assert np.max(np.abs(moved.pelvis[:, 0] - base.pelvis[:, 0] - 1e-9)) < 1e-15
