"""The joint torques and speeds the default plans need: where the actuator defaults come from.

For the four paper cases of the default config, prints per joint the peak inverse-dynamics
torque of the planned motion (MuJoCo's inverse dynamics of the kinematic replay with the floor
wrench on the support foot: :func:`antislip.sim.inverse.feedforward`) and the peak joint speed,
then 1.3x the torque peak rounded up to 10 N*m (the defaults of
``robot.actuators.torque_limit_nm``) and the configured limits.
"""

from __future__ import annotations

import math

import numpy as np

import antislip
from antislip.kinematics import LEG_JOINTS
from antislip.sim.inverse import feedforward

MARGIN = 1.3


def main() -> None:
    cfg = antislip.load_config()
    tau, vel = [], []
    for case in (1, 2, 3, 4):
        p = antislip.plan(cfg, case)
        ff = feedforward(p, pads=True)
        tau.append(np.abs(ff.tau).reshape(-1, 2, 6).max(axis=(0, 1)))
        vel.append(np.abs(np.gradient(p.q, p.dt, axis=0)).reshape(-1, 2, 6).max(axis=(0, 1)))
    t, v = np.max(tau, axis=0), np.max(vel, axis=0)
    a = cfg.robot.actuators
    head = ("joint", "peak N*m", "1.3x ->", "limit", "peak rad/s", "limit")
    print("{:12s} {:>9s} {:>8s} {:>7s} {:>11s} {:>6s}".format(*head))
    for j, name in enumerate(LEG_JOINTS):
        print(
            f"{name:12s} {t[j]:9.1f} {math.ceil(MARGIN * t[j] / 10) * 10:8.0f} "
            f"{getattr(a.torque_limit_nm, name):7.0f} {v[j]:11.2f} "
            f"{getattr(a.velocity_limit_rad_s, name):6.1f}"
        )


if __name__ == "__main__":
    main()
