"""MuJoCo verification of the plans: the multibody robot and open-loop playback.

    >>> from antislip import load_config, plan
    >>> from antislip.sim import simulate
    >>> result = simulate(plan(load_config(), case=1))      # doctest: +SKIP
    >>> result.metrics["max_abs_yaw_deg"], result.fell       # doctest: +SKIP

``build_spec`` / ``build_model`` / ``write_mjcf`` make the robot from a ``Config``
(:mod:`antislip.sim.model`); ``simulate`` plays a ``GaitPlan`` through the joint servos and
returns a :class:`SimResult` (:mod:`antislip.sim.simulate`); :mod:`antislip.sim.contact` is the
sole contact model. :mod:`antislip.sim.inverse` gives the MuJoCo inverse dynamics of a plan (floor
wrench, whole-body ZMP, the feed-forward torques of ``sim.feedforward: inverse_dynamics``).
Planning never imports this package.
"""

from .inverse import feedforward_torques, inverse_dynamics, inverse_dynamics_wrench
from .model import build_model, build_spec, write_mjcf
from .simulate import SimResult, simulate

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
