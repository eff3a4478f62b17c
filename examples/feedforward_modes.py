"""What the servo feed-forward buys: the four cases, both loops, by feed-forward mode.

Prints a markdown table of total foot slip / max |yaw| (6 strides, default config) for
pure position servos (``sim.feedforward=none``), the inverse-dynamics torque alone, and the
default torque + pad-compression compensation.

    python examples/feedforward_modes.py
"""

from __future__ import annotations

import antislip

MODES = {
    "none (pure servos)": {"sim.feedforward": "none", "sim.compensate_pads": False},
    "torque only": {"sim.feedforward": "inverse_dynamics", "sim.compensate_pads": False},
    "torque + pads (default)": {},
}


def cell(m: dict) -> str:
    s = f"{m['total_foot_yaw_slip_deg']:.3f}° / {m['max_abs_yaw_deg']:.2f}°"
    if not m["completed"]:
        s += f", FELL ({m['strides_completed']}/{m['strides_planned']})"
    return s


def main() -> None:
    print("| loop | case | " + " | ".join(MODES) + " |")
    print("|---|---|" + "---|" * len(MODES))
    for loop in ("stabilized", "open_loop"):
        for case in (1, 2, 3, 4):
            row = []
            for overrides in MODES.values():
                plan = antislip.plan(antislip.load_config(overrides=overrides), case)
                row.append(cell(antislip.simulate(plan, control=loop).metrics))
            print(f"| {loop} | {case} | " + " | ".join(row) + " |", flush=True)


if __name__ == "__main__":
    main()
