"""The paper's leg-mass claim from a sweep of ``examples/leg_mass_sweep.yaml``.

Sec. 5 claims that once a leg weighs more than 1/6 of the robot, slip is the key factor that
limits the walking speed (and the friction-constrained swing beats the quartic baseline),
while below 1/6 the method shows no advantage. From the sweep's rows this module plots, against
the leg's mass share, the fastest slip-free speed of both swing planners (task ``fastest``) and
the simulated max |yaw| of both at a common speed (task ``simulate``), and states whether the
claim holds: whether the friction planner's speed advantage vanishes below 1/6 and whether the
yaw friction limit is what binds above it.
"""

from __future__ import annotations

import csv
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from .errors import ConfigError  # noqa: E402
from .io import atomic_write, write_json  # noqa: E402

__all__ = ["leg_mass_study"]

SIXTH = 1.0 / 6.0


def _f(v: str) -> float | None:
    try:
        return float(v)
    except (TypeError, ValueError):
        return None


def leg_mass_study(results_dir: str | Path, out_dir: str | Path | None = None) -> dict[str, Any]:
    """Plot and summarise a leg-mass sweep (see module docstring)."""
    res = Path(results_dir) / "results.csv"
    if not res.is_file():
        raise ConfigError("results", str(results_dir), "has no results.csv (run antislip sweep)")
    out = Path(out_dir) if out_dir else Path(results_dir)
    with open(res, newline="") as fh:
        rows = list(csv.DictReader(fh))
    need = {"robot.mass.trunk", "robot.mass.thigh", "robot.mass.shank_foot", "gait.swing_x"}
    if not rows or not need <= set(rows[0]):
        raise ConfigError(
            "results", str(res), "is not a leg-mass sweep (needs " + ", ".join(sorted(need)) + ")"
        )
    table: dict[float, dict[str, Any]] = {}
    for r in rows:
        m_t, m_th, m_s = (
            float(r[k]) for k in ("robot.mass.trunk", "robot.mass.thigh", "robot.mass.shank_foot")
        )
        share = round((m_th + m_s) / (m_t + 2 * (m_th + m_s)), 4)
        e = table.setdefault(share, {"share": share})
        sw = r["gait.swing_x"]
        if r.get("task") == "fastest":
            e[f"{sw}_speed_kmh"] = _f(r["speed_kmh"]) if r["status"] != "error" else None
            e[f"{sw}_active"] = r.get("active_constraints", "")
            e[f"{sw}_fastest_completed"] = r.get("completed")
            e[f"{sw}_fastest_max_yaw_deg"] = _f(r.get("max_abs_yaw_deg"))
        else:
            e[f"{sw}_common_max_yaw_deg"] = _f(r.get("max_abs_yaw_deg"))
            e[f"{sw}_common_completed"] = r.get("completed")
            e["common_speed_kmh"] = _f(r.get("speed_kmh"))
    shares = sorted(table)
    data = [table[s] for s in shares]
    for e in data:
        f, q = e.get("friction_speed_kmh"), e.get("quartic_speed_kmh")
        e["advantage"] = (f / q - 1.0) if f and q else None
        e["yaw_binds_friction"] = "yaw friction" in (e.get("friction_active") or "")

    fig, axs = plt.subplots(1, 2, figsize=(11, 4))
    for sw, c in (("friction", "C0"), ("quartic", "C3")):
        axs[0].plot(
            shares, [e.get(f"{sw}_speed_kmh") for e in data], "o-", color=c, label=f"{sw} swing"
        )
        axs[1].plot(
            shares,
            [e.get(f"{sw}_common_max_yaw_deg") for e in data],
            "o-",
            color=c,
            label=f"{sw} swing",
        )
        for ax, key in ((axs[0], "fastest"), (axs[1], "common")):
            ys = "speed_kmh" if key == "fastest" else "common_max_yaw_deg"
            bad = [e for e in data if str(e.get(f"{sw}_{key}_completed")) == "False"]
            if bad:
                ax.plot(
                    [e["share"] for e in bad],
                    [e.get(f"{sw}_{ys}") for e in bad],
                    "x",
                    color=c,
                    ms=11,
                    mew=2,
                    label=f"{sw}: fell or ended early in simulation",
                )
    for ax in axs:
        ax.axvline(SIXTH, color="k", ls=":", lw=1, label="1/6")
        ax.set_xlabel("leg mass / total mass")
        ax.legend(fontsize=8)
    axs[0].set_ylabel("fastest slip-free speed [km/h]")
    cs = next((e["common_speed_kmh"] for e in data if e.get("common_speed_kmh")), None)
    axs[1].set_ylabel("simulated max |yaw| [deg]")
    axs[1].set_title(f"at a common speed ({cs:.2f} km/h)" if cs else "at a common speed")
    axs[0].set_title("fastest slip-free gait")
    fig.tight_layout()
    plot = out / "leg_mass.png"
    atomic_write(plot, lambda p: fig.savefig(p, dpi=110, format="png"))
    plt.close(fig)

    light = [e for e in data if e["share"] < SIXTH - 1e-6 and e["advantage"] is not None]
    heavy = [e for e in data if e["share"] > SIXTH + 1e-6 and e["advantage"] is not None]
    adv_l = max((e["advantage"] for e in light), default=None)
    adv_h = min((e["advantage"] for e in heavy), default=None)
    binds_h = all(e["yaw_binds_friction"] for e in heavy) if heavy else None
    binds_l = any(e["yaw_binds_friction"] for e in light) if light else None
    holds = bool(
        adv_h is not None and adv_l is not None and adv_h > 0.05 and adv_l < 0.05 and binds_h
    )
    first_bound = next((e["share"] for e in data if e["yaw_binds_friction"]), None)
    conclusion = (
        f"Slip (the yaw friction limit) binds the friction planner's fastest gait from a leg "
        f"share of {'—' if first_bound is None else f'{first_bound:.3f}'} on (paper: 1/6). "
        f"Friction planner's speed advantage over the quartic baseline: "
        f"{'—' if adv_l is None else f'{100 * adv_l:.0f} %'} at most below 1/6, "
        f"{'—' if adv_h is None else f'{100 * adv_h:.0f} %'} at least above 1/6; "
        f"yaw friction binds the friction planner above 1/6: {binds_h}, below 1/6: {binds_l}. "
        f"The paper's 1/6 claim (slip binds above 1/6 and the method has no advantage below) "
        f"{'holds' if holds else 'does not hold'} in this model."
    )
    table_path = write_json(
        out / "leg_mass.json", {"rows": data, "conclusion": conclusion, "claim_holds": holds}
    )
    return {
        "rows": data,
        "conclusion": conclusion,
        "claim_holds": holds,
        "plot": plot,
        "table": table_path,
    }
