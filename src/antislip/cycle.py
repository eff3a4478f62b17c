"""The minimum slip-free step cycle: one function, one meaning, used everywhere.

**Meaning.** The shortest step cycle, in whole samples of single support, at which the planned
swing keeps the support foot's yaw moment within the friction limit, |M_z| <= T_fcri (Eq. 24),
at every sample, for the config's planning model (three-mass or multibody), ZMP compensation
and robot; M_z includes the pendulum's own moment M_z^pend. For the friction swing (Eqs. 20-25)
"keeps" means that :func:`antislip.planner.plan` succeeds (it refuses a plan that would break
the limit); for the quartic swing, which is not shaped by the limit, that its peak
``mz_ratio_max`` is at most 1.

``gait.cycle: min`` is this cycle for the **friction** swing; a quartic swing asked for
``min`` is planned at that same cycle, so the four cases compare at one speed (the quartic's
own minimum is ``min_slip_free_cycle(cfg, swing_x="quartic")``, what ``antislip fastest`` uses).

**Search.** :func:`antislip.limits.gait_limits` gives the closed-form bound with M_z^pend = 0
(the paper's T_min, Eq. 25). The exact cycle is near it: M_z^pend adds or removes a sample or
two. The search plans the bound's cycle, then walks one sample at a time (down while feasible,
up while not) for :data:`SCAN` samples; beyond that it grows by 10 % and bisects (feasibility is
monotone in the cycle there). A leg out of reach or a joint out of its range is searched past
like the yaw limit (a shorter cycle sways the pendulum further), up to :data:`POSE_SEARCH`
times the bound's single support; then the first one met (at the shortest cycle tried) is
raised. Any other limit, which a longer cycle does not cure (a numerical failure), is raised
at once, not searched past.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from .config import STRATEGY_SWING, Config
from .errors import InfeasibleGait, UnreachablePose
from .limits import gait_limits

__all__ = ["MinCycle", "min_slip_free_cycle", "SCAN"]

#: Samples of single support scanned one by one around the bound before grow-and-bisect.
SCAN = 12

#: A pose out of reach or range is walked past up to this many times the bound's single support.
POSE_SEARCH = 4

#: Longest single support the search tries, s.
T_SWING_MAX = 10.0


@dataclass(frozen=True)
class MinCycle:
    """The minimum slip-free cycle of a config and the plan at it.

    Attributes:
        cycle_s: the step cycle, s (``n_single_support * dt / (1 - double_support_ratio)``).
        n_single_support: samples of single support.
        bound_s: the closed-form bound with M_z^pend = 0 (``GaitLimits.step_cycle_bound_s``), s.
        swing_x, model: the swing and the planning model it holds for.
        plans_tried: plans the search computed.
        plan: the :class:`~antislip.planner.GaitPlan` at ``cycle_s``.
    """

    cycle_s: float
    n_single_support: int
    bound_s: float
    swing_x: str
    model: str
    plans_tried: int
    plan: Any = field(repr=False, compare=False)

    @property
    def speed_kmh(self) -> float:
        """Walking speed at this cycle, km/h."""
        return self.plan.config.gait.step_length / self.cycle_s * 3.6

    def as_dict(self) -> dict[str, Any]:
        """The search's record, as in ``plan.json``'s ``summary["cycle_search"]``."""
        return {
            "requested": "min",
            "cycle_s": self.cycle_s,
            "n_single_support": self.n_single_support,
            "bound_s": self.bound_s,
            "swing_x": self.swing_x,
            "model": self.model,
            "plans_tried": self.plans_tried,
        }


def _curable(exc: InfeasibleGait) -> bool:
    """A yaw-friction infeasibility, or the waist's speed or torque, which a longer cycle
    cures."""
    return exc.limit.startswith(
        ("yaw friction", "waist yaw robot.waist.velocity", "waist yaw robot.waist.torque")
    )


def _pose(exc: InfeasibleGait) -> bool:
    """A joint out of its range: a shorter cycle's larger sway, which the search walks past."""
    return exc.limit.startswith("joint range")


def min_slip_free_cycle(
    cfg: Config, swing_x: Literal["friction", "quartic"] | None = None
) -> MinCycle:
    """The minimum slip-free cycle of ``cfg`` (see the module docstring for its meaning).

    Args:
        cfg: the config; its ``gait.cycle`` is ignored.
        swing_x: the swing to search for; ``None`` takes ``cfg.gait.swing_x``.

    Raises:
        InfeasibleGait: no single support up to 10 s keeps the limit, a joint stays out of
            its range up to ``POSE_SEARCH`` × the bound, or a limit that a longer cycle does not
            cure (numerical) binds.
        UnreachablePose: a leg cannot reach the footholds at any cycle tried (up to
            ``POSE_SEARCH`` × the bound).
    """
    from .planner import _plan  # the planner calls this module for ``gait.cycle: min``

    # a planner.yaw_strategy other than swing_shaping plans its own swing
    swing = STRATEGY_SWING.get(cfg.planner.yaw_strategy) or swing_x or cfg.gait.swing_x
    cfg = cfg.with_overrides({"gait.swing_x": "friction"})
    lim = gait_limits(cfg)  # the bound is the friction swing's (the fastest profile)
    cfg = cfg.with_overrides({"gait.swing_x": swing})
    dt, r = cfg.planner.dt, cfg.gait.double_support_ratio
    n_min = max(10, math.ceil(cfg.gait.landing_time * 2 / dt) + 1)  # the config's own rules
    n0 = max(n_min, math.ceil(lim.t_swing_bound_s / dt - 1e-9))
    tried: dict[int, Any] = {}
    unreachable: dict[int, Exception] = {}  # a pose out of reach or range, by n

    def attempt(n: int):
        if n not in tried:
            c = cfg.with_overrides({"gait.cycle": n * dt / (1 - r)})
            try:
                p = _plan(c)
                ok = swing == "friction" or p.summary["mz_ratio_max"] <= 1.0
                tried[n] = p if ok else None
            except InfeasibleGait as exc:
                if not _curable(exc):
                    if not _pose(exc):
                        raise
                    out_of_pose(n, exc)
                tried[n] = None
            except UnreachablePose as exc:
                out_of_pose(n, exc)
                tried[n] = None
        return tried[n]

    def out_of_pose(n: int, exc: Exception) -> None:
        """A faster cycle sways further: walk up past it, up to POSE_SEARCH × the bound, then
        raise the first one met."""
        if n > POSE_SEARCH * n0:
            raise unreachable.get(min(unreachable, default=n), exc) from None
        unreachable[n] = exc

    def found(n: int) -> MinCycle:
        return MinCycle(
            cycle_s=n * dt / (1 - r),
            n_single_support=n,
            bound_s=lim.step_cycle_bound_s,
            swing_x=swing,
            model=cfg.planner.model,
            plans_tried=len(tried),
            plan=tried[n],
        )

    if attempt(n0) is not None:  # walk down while feasible
        n = n0
        while n - 1 >= n_min and n0 - n < SCAN and attempt(n - 1) is not None:
            n -= 1
        return found(n)
    for n in range(n0 + 1, n0 + SCAN + 1):  # walk up one sample at a time
        if attempt(n) is not None:
            return found(n)
    lo = hi = n0 + SCAN
    while attempt(hi) is None:
        lo, hi = hi, math.ceil(hi * 1.1)
        if hi * dt > T_SWING_MAX:
            raise InfeasibleGait(
                f"yaw friction ({swing} swing, {cfg.planner.model} model): no slip-free cycle",
                hi * dt,
                T_SWING_MAX,
                "s of single support",
                "no single support up to 10 s keeps |M_z| <= T_fcri; a lighter leg, a wider "
                "sole or a higher ground.mu_design",
            )
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if attempt(mid) is None:
            lo = mid
        else:
            hi = mid
    return found(hi)
