"""antislip: anti-slip gait planning for humanoid robots with heavy legs.

Implements Zhao & Gao 2019, "Anti-Slip Gait Planning for a Humanoid Robot in Fast Walking"
(Appl. Sci. 9, 2657): the three-mass model, the sole's friction limit, the friction-constrained
swing, the ZMP compensation and Kajita's preview control, with analytic leg IK; and verifies the
plans in MuJoCo (``antislip.sim``).

    >>> import antislip
    >>> cfg = antislip.load_config()              # Table 1 defaults
    >>> plan = antislip.plan(cfg, case=1)         # friction swing + ZMP compensation
    >>> bool(abs(plan.mz_required).max() <= plan.t_fcri.max())
    True
"""

from .config import Config, config_to_dict, load_config
from .cycle import MinCycle, min_slip_free_cycle
from .errors import AntislipError, ConfigError, InfeasibleGait, SoleSlides, UnreachablePose
from .limit_surface import YawLimit, max_yaw_moment, rectangle_sole, yaw_limit
from .limits import GaitLimits, gait_limits
from .planner import CASES, GaitPlan, plan
from .provenance import provenance
from .replanner import CoMState, replan

__all__ = [
    "AntislipError",
    "CASES",
    "CoMState",
    "Config",
    "ConfigError",
    "GaitLimits",
    "GaitPlan",
    "MinCycle",
    "InfeasibleGait",
    "SoleSlides",
    "UnreachablePose",
    "YawLimit",
    "provenance",
    "config_to_dict",
    "gait_limits",
    "load_config",
    "max_yaw_moment",
    "min_slip_free_cycle",
    "plan",
    "rectangle_sole",
    "replan",
    "simulate",
    "SimResult",
    "yaw_limit",
]

__version__ = "0.1.0"


def __getattr__(name: str):
    """``antislip.simulate`` / ``antislip.SimResult``, imported lazily so that planning never
    loads MuJoCo."""
    if name in ("simulate", "SimResult"):
        from . import sim

        return getattr(sim, name)
    raise AttributeError(f"module 'antislip' has no attribute {name!r}")
