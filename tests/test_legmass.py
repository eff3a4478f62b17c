"""The leg-mass claim study from sweep rows."""

import csv

import pytest

from antislip import ConfigError
from antislip.legmass import leg_mass_study

COLS = [
    "run_id",
    "task",
    "case",
    "robot.mass.trunk",
    "robot.mass.thigh",
    "robot.mass.shank_foot",
    "gait.swing_x",
    "status",
    "speed_kmh",
    "active_constraints",
    "max_abs_yaw_deg",
    "fell",
    "completed",
]


def _write(path, speeds):
    """speeds: share -> (friction km/h, quartic km/h, friction yaw-bound?)."""
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=COLS)
        w.writeheader()
        for i, (share, (vf, vq, binds)) in enumerate(speeds.items()):
            leg = share * 70
            base = {
                "robot.mass.trunk": 70 - 2 * leg,
                "robot.mass.thigh": leg / 2,
                "robot.mass.shank_foot": leg / 2,
                "status": "ok",
                "fell": "False",
                "completed": "True",
                "case": "",
            }
            for sw, v in (("friction", vf), ("quartic", vq)):
                act = "yaw friction (the cycle is the slip-free minimum)" if binds else "joint"
                w.writerow(
                    {
                        **base,
                        "run_id": f"f{i}{sw}",
                        "task": "fastest",
                        "gait.swing_x": sw,
                        "speed_kmh": v,
                        "active_constraints": act,
                        "max_abs_yaw_deg": 0.1,
                    }
                )
                w.writerow(
                    {
                        **base,
                        "run_id": f"s{i}{sw}",
                        "task": "simulate",
                        "gait.swing_x": sw,
                        "speed_kmh": 2.7,
                        "max_abs_yaw_deg": 0.2 if sw == "friction" else 1.5,
                    }
                )


def test_claim_holds_when_the_advantage_appears_above_one_sixth(tmp_path):
    _write(
        tmp_path / "results.csv",
        {
            0.1: (5.0, 5.0, False),
            0.14: (4.8, 4.78, False),
            0.2: (4.4, 3.6, True),
            0.29: (3.7, 3.0, True),
        },
    )
    res = leg_mass_study(tmp_path)
    assert res["claim_holds"] is True and "holds" in res["conclusion"]
    assert res["plot"].stat().st_size > 5000


def test_claim_fails_when_the_advantage_stays_below_one_sixth(tmp_path):
    _write(tmp_path / "results.csv", {0.1: (5.0, 4.2, False), 0.2: (4.4, 3.6, True)})
    res = leg_mass_study(tmp_path)
    assert res["claim_holds"] is False and "does not hold" in res["conclusion"]


def test_not_a_leg_mass_sweep(tmp_path):
    (tmp_path / "results.csv").write_text("run_id,status\nx,ok\n")
    with pytest.raises(ConfigError, match="leg-mass"):
        leg_mass_study(tmp_path)
    with pytest.raises(ConfigError, match="results.csv"):
        leg_mass_study(tmp_path / "none")
