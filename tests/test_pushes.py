"""Push recovery with and without replanning + step adjustment (antislip.pushes)."""

import json

import pytest

from antislip import ConfigError, load_config
from antislip.pushes import push_study, push_summary, pushes_markdown


def _row(axis, imp, loop, survived):
    return {
        "axis": axis,
        "impulse_ns": imp,
        "loop": loop,
        "survived": survived,
        "fell": not survived,
    }


def test_the_threshold_stops_at_the_first_fall_the_largest_does_not():
    rows = [
        _row("+y", 2.0, "stabilizer alone", True),
        _row("+y", 4.0, "stabilizer alone", False),
        _row("+y", 6.0, "stabilizer alone", True),
        _row("+y", 2.0, "replanning + step adjustment", True),
        _row("+y", 4.0, "replanning + step adjustment", True),
        _row("+y", 6.0, "replanning + step adjustment", False),
    ]
    s = {x["loop"]: x for x in push_summary(rows)}
    assert s["stabilizer alone"]["threshold_ns"] == 2.0
    assert s["stabilizer alone"]["largest_survived_ns"] == 6.0
    assert s["replanning + step adjustment"]["threshold_ns"] == 4.0
    md = pushes_markdown(rows, push_summary(rows))
    assert "| +y | 4 | stabilizer alone | fell |" in md


@pytest.mark.parametrize(
    "kw, key",
    [({"axes": ("+z",)}, "--axes"), ({"duration_s": 0.0}, "--duration"),
     ({"impulses": {"+x": (-1.0,)}, "axes": ("+x",)}, "--impulses")],
)  # fmt: skip
def test_bad_input_names_the_option(kw, key, tmp_path):
    with pytest.raises(ConfigError) as exc:
        push_study(load_config(), tmp_path, **kw)
    assert exc.value.key == key
    assert not any(tmp_path.iterdir())


def test_a_small_push_study_writes_its_tables(tmp_path):
    rows, summary = push_study(
        load_config(), tmp_path, axes=("+y",), impulses={"+y": (4.0,)}, strides=2, workers=2
    )
    assert {r["loop"] for r in rows} == {"stabilizer alone", "replanning + step adjustment"}
    assert all(r["survived"] for r in rows)
    on = next(r for r in rows if r["loop"].startswith("replanning"))
    off = next(r for r in rows if r["loop"] == "stabilizer alone")
    assert on["step_adjustment"] is True and off["step_adjustment"] is False
    # a push the sole takes replans nothing: the same walk as the stabilizer alone's
    assert on["replans"] == 0 and off["replans"] is None
    assert on["total_foot_yaw_slip_deg"] == off["total_foot_yaw_slip_deg"]
    data = json.loads((tmp_path / "pushes.json").read_text())
    assert data["summary"] == summary and (tmp_path / "pushes.md").exists()


# The push results (docs/results/pushes): a forward push and a push to the left on the default
# gait that the stabilizer alone does not survive and replanning with step adjustment does.
@pytest.mark.slow
@pytest.mark.parametrize("axis, impulse_ns", [("+x", 28.0), ("+y", 16.0)])
def test_step_adjustment_survives_a_push_the_stabilizer_alone_does_not(axis, impulse_ns):
    rows, _ = push_study(
        load_config(), None, axes=(axis,), impulses={axis: (impulse_ns,)}, workers=2
    )
    fate = {r["loop"]: r["survived"] for r in rows}
    assert fate == {"stabilizer alone": False, "replanning + step adjustment": True}


@pytest.mark.slow
def test_after_a_forward_push_the_replanned_walk_slips_less():
    cfg = load_config(overrides={"gait.cycle": 0.8})
    rows, _ = push_study(cfg, None, axes=("+x",), impulses={"+x": (16.0,)}, workers=2)
    by = {r["loop"]: r for r in rows}
    alone, replanned = by["stabilizer alone"], by["replanning + step adjustment"]
    assert alone["survived"] and replanned["survived"]
    assert replanned["total_foot_yaw_slip_deg"] < 0.1 * alone["total_foot_yaw_slip_deg"]
