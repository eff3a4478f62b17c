"""Exceptions of antislip: one root, specific children with structured fields.

The command-line interface turns every :class:`AntislipError` into one line on stderr and
exit code 2; library users can catch the specific class and read its fields.
"""

from __future__ import annotations

__all__ = ["AntislipError", "ConfigError", "InfeasibleGait", "SoleSlides", "UnreachablePose"]


class AntislipError(Exception):
    """Root of every error antislip raises on purpose."""


class ConfigError(AntislipError, ValueError):
    """A configuration value breaks a rule.

    Attributes:
        key: Dotted key of the offending value, e.g. ``"robot.mass.trunk"``.
        value: The value as given.
        rule: The rule it breaks, e.g. ``"must be > 0"``.
    """

    def __init__(self, key: str, value: object, rule: str) -> None:
        self.key = key
        self.value = value
        self.rule = rule
        super().__init__(f"config error: {key} = {value!r}: {rule}")

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.key, self.value, self.rule))


class InfeasibleGait(AntislipError):
    """The requested gait violates a physical limit.

    Attributes:
        limit: Name of the limit, e.g. ``"yaw friction (Eq. 24)"``.
        required: What the gait needs, in the unit of ``unit``.
        available: What the limit allows.
        unit: Unit of ``required`` and ``available``.
        hint: Extra advice (e.g. the minimum cycle).
    """

    def __init__(
        self, limit: str, required: float, available: float, unit: str = "", hint: str = ""
    ) -> None:
        self.limit = limit
        self.required = required
        self.available = available
        self.unit = unit
        self.hint = hint
        msg = f"infeasible gait: {limit}: needs {required:.6g} {unit}, limit {available:.6g} {unit}"
        if hint:
            msg += f" ({hint})"
        super().__init__(msg.replace("  ", " "))

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.limit, self.required, self.available, self.unit, self.hint))


class SoleSlides(InfeasibleGait):
    """A sole is asked to transmit a tangential force beyond Coulomb's mu N: it slides, and no
    yaw friction is left (:mod:`antislip.limit_surface`).

    Attributes (those of :class:`InfeasibleGait`, in N):
        required: |f_t|, N.
        available: mu N, N.
    """

    def __init__(self, required: float, available: float) -> None:
        super().__init__(
            "tangential friction of the sole (|f_t| <= mu N)",
            required,
            available,
            "N",
            "the sole slides: no yaw friction left",
        )

    def __reduce__(self):  # picklable across worker processes
        return (type(self), (self.required, self.available))


class UnreachablePose(AntislipError):
    """Inverse kinematics found an ankle out of the leg's reach.

    Attributes:
        leg: ``"left"`` or ``"right"``.
        t_s: Time of the first unreachable sample, s.
        distance_short_m: How far the hip-ankle distance exceeds the reach, m.
    """

    def __init__(self, leg: str, t_s: float, distance_m: float, reach_m: float) -> None:
        self.leg = leg
        self.t_s = t_s
        self.distance_short_m = distance_m - reach_m
        self._args = (leg, t_s, distance_m, reach_m)
        super().__init__(
            f"unreachable pose: {leg} leg at t = {t_s:.3f} s: hip-ankle distance "
            f"{distance_m:.4f} m exceeds the reach {reach_m:.4f} m by {self.distance_short_m:.4f} m"
        )

    def __reduce__(self):  # picklable across worker processes
        return (type(self), self._args)
