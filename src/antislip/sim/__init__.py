"""MuJoCo verification of the plans: the robot, its sensors, controllers and metrics.

    >>> from antislip import load_config, plan
    >>> from antislip.sim import simulate
    >>> result = simulate(plan(load_config(), case=1))      # doctest: +SKIP
    >>> result.metrics["total_foot_yaw_slip_deg"], result.completed  # doctest: +SKIP

- :mod:`~antislip.sim.model`: the MJCF robot built with ``mujoco.MjSpec`` from a ``Config``;
  :mod:`~antislip.sim.contact`: the sole that slips like a real one;
- :mod:`~antislip.sim.plant`: the simulated robot (actuator limits, faults, ground truth);
- :mod:`~antislip.sim.sensors`: IMU, F/T and encoder readings with noise and latency;
- :mod:`~antislip.sim.estimator`: the floating-base estimator (leg odometry + IMU);
- :mod:`~antislip.sim.controllers`: the controller interface and open-loop playback;
  :mod:`~antislip.sim.stabilizer`: the balance stabilizer (DCM, admittances, landing);
  :mod:`~antislip.sim.wbc`: the torque-level whole-body QP controller (``sim.control: wbc``)
  on :mod:`~antislip.sim.dynamics`, pinocchio's model of the simulated robot;
- :mod:`~antislip.sim.metrics`: the metrics, pure numpy (imports no MuJoCo);
- :mod:`~antislip.sim.simulation`: ``simulate(plan) -> SimResult``, the loop that joins them;
- :mod:`~antislip.sim.inverse`: MuJoCo inverse dynamics of a plan (floor wrench, feed-forward).

Names are imported lazily, so ``antislip.sim.metrics`` loads without MuJoCo. Planning never
imports this package.
"""

from __future__ import annotations

import importlib

__all__ = [
    "build_model",
    "build_spec",
    "write_mjcf",
    "simulate",
    "SimResult",
    "inverse_dynamics",
    "inverse_dynamics_wrench",
    "feedforward_torques",
]

_WHERE = {
    "build_model": "model",
    "build_spec": "model",
    "write_mjcf": "model",
    "simulate": "simulation",
    "SimResult": "simulation",
    "inverse_dynamics": "inverse",
    "inverse_dynamics_wrench": "inverse",
    "feedforward_torques": "inverse",
}


def __getattr__(name: str):
    if name in _WHERE:
        return getattr(importlib.import_module(f".{_WHERE[name]}", __name__), name)
    raise AttributeError(f"module 'antislip.sim' has no attribute {name!r}")
