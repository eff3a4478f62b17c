"""Typed, validated configuration: robot, gait, ground and planner settings.

A YAML file (or a dict) is merged over the defaults, which reproduce Table 1 of Zhao & Gao 2019
with the assumptions of ``shared/paper/NOTES.md`` (0.25 m x 0.15 m sole, 0.172 m step width).
Every value is checked once, on construction; a broken rule raises :class:`ConfigError` naming
the dotted key, the value and the rule. Overrides use dotted keys (``{"gait.step_height": 0}``).

Frames: world x forward, y left, z up, origin on the floor midway between the initial ankles.
Units: SI throughout (m, kg, s, rad, N, N*m).
"""

from __future__ import annotations

import dataclasses
import functools
import math
import re
import typing
from dataclasses import dataclass, field, fields, is_dataclass, replace
from pathlib import Path
from typing import Any, Literal

import yaml

from .errors import ConfigError

__all__ = [
    "Config",
    "RobotConfig",
    "MassConfig",
    "SoleConfig",
    "GeometryConfig",
    "SegmentsConfig",
    "GaitConfig",
    "GroundConfig",
    "PlannerConfig",
    "SimConfig",
    "ActuatorConfig",
    "TorqueLimits",
    "VelocityLimits",
    "PositionLimits",
    "PushConfig",
    "FloorChangeConfig",
    "ModelErrorConfig",
    "NoiseConfig",
    "StabilizerConfig",
    "EstimatorConfig",
    "FastestConfig",
    "load_config",
    "config_to_dict",
    "MASS_PRESETS",
]

GRAVITY = 9.81  # [m]/[s]^2


def _rule(rule: str, **kw: Any) -> Any:
    """A dataclass field with a validation rule stored in its metadata."""
    default = kw.pop("default", dataclasses.MISSING)
    factory = kw.pop("default_factory", dataclasses.MISSING)
    if factory is not dataclasses.MISSING:
        return field(default_factory=factory, metadata={"rule": rule, **kw})
    return field(default=default, metadata={"rule": rule, **kw})


@dataclass(frozen=True)
class MassConfig:
    """Segment masses of Table 1, kg. The pendulum mass is ``trunk + 2*thigh``."""

    trunk: float = _rule("positive", default=30.0)
    thigh: float = _rule("positive", default=10.0)
    shank_foot: float = _rule("positive", default=10.0)


@dataclass(frozen=True)
class SoleConfig:
    """Sole of each foot, centred on the ankle, m.

    ``polygon`` (optional) replaces the rectangle by a convex polygon: a list of ``[x, y]``
    vertices in the foot frame (x forward), counter-clockwise, m.
    """

    length: float = _rule("positive", default=0.25)
    width: float = _rule("positive", default=0.15)
    polygon: tuple[tuple[float, float], ...] | None = _rule("polygon", default=None)


@dataclass(frozen=True)
class GeometryConfig:
    """Leg geometry, m. The hip joints sit ``hip_width`` apart at ``hip_height`` above the floor
    in the walking posture (knees bent, ankles under the hips)."""

    thigh_length: float = _rule("positive", default=0.38)
    shank_length: float = _rule("positive", default=0.38)
    ankle_height: float = _rule("positive", default=0.08)
    hip_width: float = _rule("positive", default=0.172)
    hip_height: float = _rule("positive", default=0.72)


@dataclass(frozen=True)
class SegmentsConfig:
    """Mass centres and inertias of the multibody robot.

    ``None`` means "from the ``mass_distribution`` preset" (see :data:`MASS_PRESETS`); the
    resolved config has every value filled. Link frames: the thigh's origin is the hip joint,
    the shank's the knee, the foot's the ankle; each link points along its own -z.

    Attributes:
        thigh_com_fraction: thigh mass centre, fraction of the thigh length below the hip.
        shank_com_fraction: shank mass centre, fraction of the shank length below the knee.
        foot_mass_fraction: share of ``mass.shank_foot`` carried by the foot link.
        foot_com: foot mass centre in the ankle frame, m.
        trunk_com: trunk mass centre relative to the pelvis (midway between the hip joints), m;
            derived so the pendulum (trunk + thighs) mass centre is at ``com_height`` above the
            floor, right above the pelvis, in the walking posture.
        *_inertia: principal moments about the mass centre (x, y, z), kg*m^2.
    """

    thigh_com_fraction: float | None = _rule("fraction01", default=None)
    shank_com_fraction: float | None = _rule("fraction01", default=None)
    foot_mass_fraction: float | None = _rule("fraction_open", default=None)
    foot_com: tuple[float, float, float] | None = _rule("vec3", default=None)
    trunk_com: tuple[float, float, float] | None = _rule("vec3", default=None)
    trunk_inertia: tuple[float, float, float] | None = _rule("inertia", default=None)
    thigh_inertia: tuple[float, float, float] | None = _rule("inertia", default=None)
    shank_inertia: tuple[float, float, float] | None = _rule("inertia", default=None)
    foot_inertia: tuple[float, float, float] | None = _rule("inertia", default=None)


#: Presets of ``robot.mass_distribution``. ``lumped``: masses where the three-mass model puts
#: them (thigh mass near the hip, shank + foot mass near the ankle). ``distributed``: mass
#: centres where a real leg has them (~40 % down the thigh and shank, the foot's share below and
#: ahead of the ankle).
MASS_PRESETS: dict[str, dict[str, Any]] = {
    "lumped": {
        "thigh_com_fraction": 0.1,
        "shank_com_fraction": 0.9,
        "foot_mass_fraction": 0.3,
        "foot_com": (0.0, 0.0, 0.0),
    },
    "distributed": {
        "thigh_com_fraction": 0.4,
        "shank_com_fraction": 0.4,
        "foot_mass_fraction": 0.2,
        "foot_com": (0.03, 0.0, -0.04),
    },
}


@dataclass(frozen=True)
class TorqueLimits:
    """Peak joint torque of each leg joint's actuator, N*m (both legs alike).

    Defaults: 1.3x the largest inverse-dynamics torque of the four default plans (Cases 1-4, the
    Table 1 robot; ``python benchmarks/bench_actuators.py`` prints those peaks), rounded up to
    10 N*m. The hip pitch, knee and ankle pitch swing a 10 kg shank at up to 15 m/s^2; their
    330-500 N*m are the class of a heavy-legged 70 kg humanoid's harmonic-drive joints (the
    paper's premise: powerful, heavy legs).
    """

    hip_yaw: float = _rule("positive", default=60.0)
    hip_roll: float = _rule("positive", default=150.0)
    hip_pitch: float = _rule("positive", default=500.0)
    knee: float = _rule("positive", default=330.0)
    ankle_pitch: float = _rule("positive", default=390.0)
    ankle_roll: float = _rule("positive", default=50.0)


@dataclass(frozen=True)
class VelocityLimits:
    """Largest joint speed of each leg joint's actuator, rad/s. Above it the motor can only
    brake. 8 rad/s (76 rpm at the joint) is a typical harmonic-drive joint's rated speed; the
    default plans need at most 6.5 rad/s."""

    hip_yaw: float = _rule("positive", default=8.0)
    hip_roll: float = _rule("positive", default=8.0)
    hip_pitch: float = _rule("positive", default=8.0)
    knee: float = _rule("positive", default=8.0)
    ankle_pitch: float = _rule("positive", default=8.0)
    ankle_roll: float = _rule("positive", default=8.0)


@dataclass(frozen=True)
class PositionLimits:
    """Joint range ``[lower, upper]`` of each leg joint, rad (both legs alike; ranges of roll
    and yaw are symmetric, so mirroring the legs keeps them). Positive knee flexes the knee."""

    hip_yaw: tuple[float, float] = _rule("range", default=(-0.5, 0.5))
    hip_roll: tuple[float, float] = _rule("range", default=(-0.5, 0.5))
    hip_pitch: tuple[float, float] = _rule("range", default=(-2.0, 0.8))
    knee: tuple[float, float] = _rule("range", default=(0.0, 2.4))
    ankle_pitch: tuple[float, float] = _rule("range", default=(-1.2, 0.8))
    ankle_roll: tuple[float, float] = _rule("range", default=(-0.5, 0.5))


@dataclass(frozen=True)
class ActuatorConfig:
    """The leg actuators' limits: one place, read by the simulator's servos (which saturate at
    them), the fastest-gait solver's joint-speed bound and the joint ranges of the MuJoCo model.
    """

    torque_limit_nm: TorqueLimits = field(default_factory=TorqueLimits)
    velocity_limit_rad_s: VelocityLimits = field(default_factory=VelocityLimits)
    position_limit_rad: PositionLimits = field(default_factory=PositionLimits)

    def per_joint(self, what: str) -> tuple:
        """Values of ``torque_limit_nm`` / ``velocity_limit_rad_s`` / ``position_limit_rad`` in
        :data:`antislip.kinematics.JOINT_NAMES` order (left leg, then right leg)."""
        from .kinematics import LEG_JOINTS

        group = getattr(self, what)
        one = tuple(getattr(group, j) for j in LEG_JOINTS)
        return one + one


@dataclass(frozen=True)
class RobotConfig:
    """The robot: Table 1 masses, pendulum height, sole and the multibody geometry."""

    mass: MassConfig = field(default_factory=MassConfig)
    com_height: float = _rule("positive", default=0.7)
    sole: SoleConfig = field(default_factory=SoleConfig)
    mass_distribution: Literal["lumped", "distributed"] = _rule(
        "choice", default="lumped", choices=("lumped", "distributed")
    )
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    segments: SegmentsConfig = field(default_factory=SegmentsConfig)
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)

    @property
    def m_pend(self) -> float:
        """Inverted-pendulum mass: trunk and both thighs, kg (Section 2)."""
        return self.mass.trunk + 2.0 * self.mass.thigh

    @property
    def m_leg(self) -> float:
        """Mass of one shank + foot, the swing / support point mass, kg."""
        return self.mass.shank_foot

    @property
    def m_total(self) -> float:
        """Total mass, kg."""
        return self.m_pend + 2.0 * self.m_leg


@dataclass(frozen=True)
class GaitConfig:
    """The walk: straight, ``steps`` swings of ``step_length``.

    ``cycle`` is the step cycle, s, or the word ``"min"`` for the fastest slip-free cycle.
    ``swing_x``: ``friction`` (bang-coast-bang, Eqs. 20-25) or ``quartic`` (the baseline of
    Cases 3-4). ``zmp_compensation``: Section 4.1 on (Cases 1, 3) or off (Cases 2, 4).
    ``closing_step``: after the last stride bring the trailing foot alongside (a proper stop).

    Landing (``landing_time`` > 0): the forward motion ends ``landing_time`` before touch-down,
    with the foot still ``landing_clearance`` above the floor; the foot then descends straight
    down and meets the floor at rest (zero velocity and acceleration). The friction swing has
    ``landing_time`` less for its travel, which lengthens the slip-free minimum cycle by
    ``landing_time / (1 - double_support_ratio)``. ``landing_time: 0`` gives the paper's swing,
    whose forward braking lasts until touch-down.
    ``cycle: min`` resolves to the slip-free minimum of the friction swing; a quartic swing
    (Cases 3-4) with ``min`` uses that same cycle, so the cases compare at one speed.
    """

    step_length: float = _rule("positive", default=0.44)
    step_width: float = _rule("positive", default=0.172)
    steps: int = _rule("positive_int", default=6)
    cycle: float | Literal["min"] = _rule("cycle", default="min")
    double_support_ratio: float = _rule("fraction_open", default=0.1)
    step_height: float = _rule("nonneg", default=0.05)
    swing_x: Literal["friction", "quartic"] = _rule(
        "choice", default="friction", choices=("friction", "quartic")
    )
    zmp_compensation: bool = _rule("bool", default=True)
    closing_step: bool = _rule("bool", default=True)
    landing_time: float = _rule("nonneg", default=0.04)
    landing_clearance: float = _rule("nonneg", default=0.003)


@dataclass(frozen=True)
class GroundConfig:
    """Floor friction: static coefficient (the floor) and the design value used for T_fcri."""

    mu_static: float = _rule("positive", default=0.75)
    mu_design: float = _rule("positive", default=0.5)


@dataclass(frozen=True)
class PlannerConfig:
    """Numerical settings of the planner.

    Attributes:
        dt: sampling period, s (the paper: 1 ms).
        preview_horizon: preview length of the preview controller, s.
        q_e: weight of the ZMP error in Eq. 32.
        r: weight of the input increment (CoM jerk) in Eq. 32.
        t_stand: standing time before the first weight shift, s (must exceed the horizon).
        t_start_shift: double-support time of the first weight shift onto the support foot, s.
        t_final_ds: final double-support transition to the stop, s.
        t_end_stand: standing time after the stop, s.
        gravity: m/s^2.
        model: ``three_mass`` (the paper) or ``multibody``: correct the ZMP and the support-foot
            yaw moment with the whole-body model (:mod:`antislip.multibody`).
        mb_tol: stop the multibody rounds when the single-support ZMP error is below this, m.
        mb_iterations: most multibody rounds.
        mpend_iterations: most rounds of the swing / pendulum-moment fixed point (Eq. 24).
        mpend_tol: stop when M_z^pend changes less than this between rounds, N*m; the swing is
            planned against T_fcri minus this margin, so the final plan keeps the limit exactly.
    """

    dt: float = _rule("positive", default=0.001)
    preview_horizon: float = _rule("positive", default=1.6)
    q_e: float = _rule("positive", default=1.0)
    r: float = _rule("positive", default=1e-10)
    t_stand: float = _rule("positive", default=1.8)
    t_start_shift: float = _rule("positive", default=0.6)
    t_final_ds: float = _rule("positive", default=1.0)
    t_end_stand: float = _rule("nonneg", default=1.0)
    gravity: float = _rule("positive", default=GRAVITY)
    model: Literal["three_mass", "multibody"] = _rule(
        "choice", default="three_mass", choices=("three_mass", "multibody")
    )
    mb_tol: float = _rule("positive", default=0.002)
    mb_iterations: int = _rule("positive_int", default=12)
    mpend_iterations: int = _rule("positive_int", default=30)
    mpend_tol: float = _rule("positive", default=1e-3)


@dataclass(frozen=True)
class PushConfig:
    """A push on the trunk: ``force`` (N, world frame) at the trunk's mass centre from ``time``
    (s of simulated time from the start: the world's clock, not the plan's, which the
    stabilizer may hold at a lift-off) for ``duration`` (s). Off while ``duration`` is 0."""

    time: float = _rule("nonneg", default=0.0)
    force: tuple[float, float, float] = _rule("vec3", default=(0.0, 0.0, 0.0))
    duration: float = _rule("nonneg", default=0.0)


@dataclass(frozen=True)
class FloorChangeConfig:
    """The floor's friction becomes ``mu_static`` at ``time`` (s of simulated time, as
    :class:`PushConfig`). Off while ``time`` is null."""

    time: float | None = _rule("nonneg", default=None)
    mu_static: float | None = _rule("positive", default=None)


@dataclass(frozen=True)
class ModelErrorConfig:
    """Errors of the simulated robot against the model the planner and controller use.
    ``mass_scale`` multiplies every link's mass and inertia of the simulated robot."""

    mass_scale: float = _rule("positive", default=1.0)


@dataclass(frozen=True)
class NoiseConfig:
    """Gaussian sensor noise, standard deviations per sample (0: exact sensors).

    Attributes:
        seed: random seed (runs are reproducible).
        imu_rad: IMU orientation, a random rotation vector per sample, rad.
        gyro_rad_s: IMU angular velocity, rad/s. force_n: F/T forces, N.
        torque_nm: F/T torques, N*m. encoder_rad: joint encoders, rad.
    """

    seed: int = _rule("nonneg_int", default=0)
    imu_rad: float = _rule("nonneg", default=0.0)
    gyro_rad_s: float = _rule("nonneg", default=0.0)
    force_n: float = _rule("nonneg", default=0.0)
    torque_nm: float = _rule("nonneg", default=0.0)
    encoder_rad: float = _rule("nonneg", default=0.0)


@dataclass(frozen=True)
class StabilizerConfig:
    """Gains of the balance stabilizer (:mod:`antislip.sim.stabilizer`); one setting for every
    case and robot.

    Attributes:
        dcm_gain: k of the DCM feedback p_d = p_ref + (1 + k/ω)(ξ − ξ_ref), 1/s.
        zmp_margin: the desired ZMP stays this far inside the support sole, m.
        cop_admittance: foot damping control, foot rotation rate per ankle-torque error (roll,
            pitch), rad/(N*m*s).
        foot_leak_time: time constant that brings the foot rotation offsets back to 0, s.
        force_admittance: foot force difference control, height rate per force error, m/(N*s).
        height_leak_time: time constant of the foot height offsets' drift back to 0, s.
        com_admittance: CoM admittance, CoM acceleration per ZMP error (measured − desired),
            1/s^2.
        com_offset_max: largest CoM correction, m.
        contact_force_n: normal force above which the F/T sensor reports contact, N (off below
            half of it).
        liftoff_load_fraction: a foot lifts off only when the other foot carries this share of
            the measured weight; the plan's clock waits meanwhile, up to ``liftoff_wait_max``.
        liftoff_wait_max: s.
        landing_depth_max: a late foot keeps descending at ``landing_speed`` up to this far
            below its planned height, m.
        landing_speed: m/s.
    """

    dcm_gain: float = _rule("nonneg", default=2.0)
    zmp_margin: float = _rule("nonneg", default=0.02)
    cop_admittance: tuple[float, float] = _rule("pair_nonneg", default=(0.001, 0.001))
    foot_leak_time: float = _rule("positive", default=0.5)
    force_admittance: float = _rule("nonneg", default=2e-4)
    height_leak_time: float = _rule("positive", default=0.5)
    com_admittance: float = _rule("nonneg", default=5.0)
    com_offset_max: float = _rule("positive", default=0.1)
    contact_force_n: float = _rule("positive", default=40.0)
    liftoff_load_fraction: float = _rule("fraction_open", default=0.5)
    liftoff_wait_max: float = _rule("nonneg", default=0.15)
    landing_depth_max: float = _rule("nonneg", default=0.015)
    landing_speed: float = _rule("nonneg", default=0.1)


@dataclass(frozen=True)
class EstimatorConfig:
    """The floating-base state estimator (:mod:`antislip.sim.estimator`).

    Attributes:
        attitude_time: time constant of the IMU orientation's correction of the integrated
            gyro, s.
        velocity_time: time constant of the leg-odometry velocity's correction of the
            integrated accelerometer, s.
        position_time: time constant of the leg-odometry position's correction, s.
    """

    attitude_time: float = _rule("positive", default=0.2)
    velocity_time: float = _rule("positive", default=0.03)
    position_time: float = _rule("positive", default=0.01)


@dataclass(frozen=True)
class SimConfig:
    """MuJoCo verification settings (one setting for all cases, never per case).

    Attributes:
        control: ``stabilized`` (default: the balance stabilizer of
            :mod:`antislip.sim.stabilizer` closes the loop on the robot's sensors) or
            ``open_loop`` (the paper's verification: the plan replayed through the servos).
        state: ``estimated`` (default: the stabilizer's floating-base state comes from the
            estimator on the IMU, F/T and encoders) or ``ground_truth`` (from the simulator,
            to measure the estimator's effect). Metrics always use the ground truth.
        timestep: s (the paper: 1 ms).
        kp: position-servo stiffness, N*m/rad. kv: servo damping, N*m*s/rad.
        armature: rotor inertia added to each joint, kg*m^2.
        joint_damping: passive joint damping, N*m*s/rad.
        pads_nx, pads_ny: sole contact pads along x and y (5 x 5 reaches the sole edges).
        fall_height: the run counts as a fall when the pelvis drops below this, m.
        fall_tilt_deg: ... or the trunk tilts more than this, deg.
        feedforward: ``none`` (pure position servos) or ``inverse_dynamics`` (default): add
            the joint torques the planned motion needs (servo deflection compensation).
        compensate_pads: with ``inverse_dynamics``, also lengthen each loaded leg by its sole
            pads' planned compression (contact deflection compensation).
        latency_steps: sensor-to-command delay, control steps (whole number).
        push, floor_change, model_error, noise: faults, each off by default.
        stabilizer, estimator: their settings.
    """

    control: Literal["stabilized", "open_loop"] = _rule(
        "choice", default="stabilized", choices=("stabilized", "open_loop")
    )
    state: Literal["estimated", "ground_truth"] = _rule(
        "choice", default="estimated", choices=("estimated", "ground_truth")
    )
    timestep: float = _rule("positive", default=0.001)
    kp: float = _rule("positive", default=4.0e4)
    kv: float = _rule("positive", default=800.0)
    armature: float = _rule("nonneg", default=0.05)
    joint_damping: float = _rule("nonneg", default=1.0)
    pads_nx: int = _rule("positive_int", default=5)
    pads_ny: int = _rule("positive_int", default=5)
    fall_height: float = _rule("positive", default=0.45)
    fall_tilt_deg: float = _rule("positive", default=30.0)
    feedforward: Literal["none", "inverse_dynamics"] = _rule(
        "choice", default="inverse_dynamics", choices=("none", "inverse_dynamics")
    )
    compensate_pads: bool = _rule("bool", default=True)
    latency_steps: int = _rule("nonneg_int", default=0)
    push: PushConfig = field(default_factory=PushConfig)
    floor_change: FloorChangeConfig = field(default_factory=FloorChangeConfig)
    model_error: ModelErrorConfig = field(default_factory=ModelErrorConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    stabilizer: StabilizerConfig = field(default_factory=StabilizerConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)


@dataclass(frozen=True)
class FastestConfig:
    """Bounds and limits of ``antislip fastest`` (the fastest slip-free gait).

    Attributes:
        step_length_min/max: m. double_support_min/max: ratio. step_height_min/max: m.
        zmp_margin: the planned ZMP stays this far inside the support sole, m.
        knee_margin_rad: the knee stays at least this bent (not fully straight), rad.
        max_evaluations: plans the optimiser may evaluate.

    The joint-speed bound is ``robot.actuators.velocity_limit_rad_s`` (one home for the limits).
    """

    step_length_min: float = _rule("positive", default=0.25)
    step_length_max: float = _rule("positive", default=0.6)
    double_support_min: float = _rule("fraction_open", default=0.05)
    double_support_max: float = _rule("fraction_open", default=0.3)
    step_height_min: float = _rule("nonneg", default=0.02)
    step_height_max: float = _rule("nonneg", default=0.08)
    zmp_margin: float = _rule("nonneg", default=0.02)
    knee_margin_rad: float = _rule("nonneg", default=0.15)
    max_evaluations: int = _rule("positive_int", default=60)


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration (robot, gait, ground, planner, sim)."""

    robot: RobotConfig = field(default_factory=RobotConfig)
    gait: GaitConfig = field(default_factory=GaitConfig)
    ground: GroundConfig = field(default_factory=GroundConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    sim: SimConfig = field(default_factory=SimConfig)
    fastest: FastestConfig = field(default_factory=FastestConfig)

    def with_overrides(self, overrides: dict[str, Any]) -> Config:
        """A copy with dotted-key overrides applied and validated as :func:`load_config` does
        (every rule, the cross-key ones included).

        Segment values derived from the preset and the geometry (every one this config did not
        set explicitly, i.e. that equals its derived value) are derived again, so that changing
        ``robot.mass.*``, ``robot.geometry.*`` or ``robot.mass_distribution`` moves them."""
        data = config_to_dict(self)
        derived = _resolve_segments(replace(self.robot, segments=SegmentsConfig())).segments
        seg = data["robot"]["segments"]
        for f in fields(SegmentsConfig):
            if getattr(self.robot.segments, f.name) == getattr(derived, f.name):
                seg[f.name] = None
        for key, value in overrides.items():
            _set_dotted(data, key, value)
        cfg = _build(Config, data, "")
        _check_consistency(cfg)
        return replace(cfg, robot=_resolve_segments(cfg.robot))


class _Loader(yaml.SafeLoader):
    """PyYAML's safe loader reading numbers as YAML 1.2 does: ``2e-4`` and ``1E6`` are floats
    (YAML 1.1, PyYAML's default, needs a dot and a signed exponent and reads them as strings)."""


_Loader.add_implicit_resolver(
    "tag:yaml.org,2002:float",
    re.compile(
        r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
        |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
        |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
        |[-+]?\.(?:inf|Inf|INF)
        |\.(?:nan|NaN|NAN))$""",
        re.X,
    ),
    list("-+0123456789."),
)


def read_yaml(text: str) -> Any:
    """Parse YAML text with :class:`_Loader` (configs, sweep grids, ``--set`` values)."""
    return yaml.load(text, Loader=_Loader)  # noqa: S506 (a SafeLoader subclass)


# ---------------------------------------------------------------------------------------------
# validation


def _is_number(v: Any) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _check_number(key: str, v: Any) -> float:
    if not _is_number(v):
        raise ConfigError(key, v, "must be a number")
    if not math.isfinite(v):
        raise ConfigError(key, v, "must be finite")
    return float(v)


def _check_value(key: str, f: dataclasses.Field, v: Any) -> Any:
    rule = f.metadata.get("rule")
    if rule in ("positive", "nonneg", "fraction01", "fraction_open") and v is None:
        if f.default is None:
            return None
    if rule == "positive":
        x = _check_number(key, v)
        if x <= 0:
            raise ConfigError(key, v, "must be > 0")
        return x
    if rule == "nonneg":
        x = _check_number(key, v)
        if x < 0:
            raise ConfigError(key, v, "must be >= 0")
        return x
    if rule == "fraction01":
        x = _check_number(key, v)
        if not 0.0 <= x <= 1.0:
            raise ConfigError(key, v, "must be in [0, 1]")
        return x
    if rule == "fraction_open":
        x = _check_number(key, v)
        if not 0.0 < x < 1.0:
            raise ConfigError(key, v, "must be in the open interval (0, 1)")
        return x
    if rule == "nonneg_int":
        if not isinstance(v, int) or isinstance(v, bool):
            raise ConfigError(key, v, "must be a whole number")
        if v < 0:
            raise ConfigError(key, v, "must be >= 0")
        return v
    if rule == "range":
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise ConfigError(key, v, "must be a list [lower, upper]")
        lo, hi = (_check_number(key, x) for x in v)
        if not lo < hi:
            raise ConfigError(key, v, "lower must be < upper")
        return (lo, hi)
    if rule == "pair_nonneg":
        if not isinstance(v, (list, tuple)) or len(v) != 2:
            raise ConfigError(key, v, "must be a list of 2 numbers")
        xs = tuple(_check_number(key, x) for x in v)
        if min(xs) < 0:
            raise ConfigError(key, v, "must be >= 0")
        return xs
    if rule == "positive_int":
        if not isinstance(v, int) or isinstance(v, bool):
            raise ConfigError(key, v, "must be an integer")
        if v < 1:
            raise ConfigError(key, v, "must be >= 1")
        return v
    if rule == "choice":
        if v not in f.metadata["choices"]:
            raise ConfigError(key, v, "must be one of " + " | ".join(f.metadata["choices"]))
        return v
    if rule == "bool":
        if not isinstance(v, bool):
            raise ConfigError(key, v, "must be true or false")
        return v
    if rule == "cycle":
        if v == "min":
            return v
        if isinstance(v, str):
            raise ConfigError(key, v, "must be a number of seconds > 0 or the word min")
        x = _check_number(key, v)
        if x <= 0:
            raise ConfigError(key, v, "must be > 0 (or the word min)")
        return x
    if rule in ("vec3", "inertia"):
        if v is None and f.default is None:
            return None
        if not isinstance(v, (list, tuple)) or len(v) != 3:
            raise ConfigError(key, v, "must be a list of 3 numbers")
        xs = tuple(_check_number(key, x) for x in v)
        if rule == "inertia" and min(xs) <= 0:
            raise ConfigError(key, v, "principal moments must be > 0")
        if rule == "inertia" and (
            xs[0] + xs[1] < xs[2] or xs[1] + xs[2] < xs[0] or xs[0] + xs[2] < xs[1]
        ):
            raise ConfigError(key, v, "principal moments must satisfy the triangle inequality")
        return xs
    if rule == "polygon":
        if v is None:
            return None
        if not isinstance(v, (list, tuple)) or len(v) < 3:
            raise ConfigError(key, v, "must be a list of at least 3 [x, y] vertices")
        pts = []
        for p in v:
            if not isinstance(p, (list, tuple)) or len(p) != 2:
                raise ConfigError(key, v, "each vertex must be [x, y]")
            pts.append((_check_number(key, p[0]), _check_number(key, p[1])))
        if not _is_convex_ccw(pts):
            raise ConfigError(key, v, "must be a convex polygon, counter-clockwise")
        return tuple(pts)
    raise AssertionError(f"no rule for {key}")  # programming error, not user input


def _is_convex_ccw(pts: list[tuple[float, float]]) -> bool:
    n = len(pts)
    for i in range(n):
        (x0, y0), (x1, y1), (x2, y2) = pts[i], pts[(i + 1) % n], pts[(i + 2) % n]
        if (x1 - x0) * (y2 - y1) - (y1 - y0) * (x2 - x1) <= 0:
            return False
    return True


@functools.cache
def _hints(cls: type) -> dict[str, Any]:
    return typing.get_type_hints(cls)


#: Keys that moved, and where to.
_MOVED = {"fastest.joint_velocity_max": "robot.actuators.velocity_limit_rad_s.<joint>"}


def _build(cls: type, data: Any, prefix: str) -> Any:
    """Build dataclass ``cls`` from a nested dict, validating every leaf."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(prefix or "<root>", data, "must be a mapping")
    hints = _hints(cls)
    names = {f.name for f in fields(cls)}
    for k in data:
        if k not in names:
            key = f"{prefix}{k}"
            if key in _MOVED:
                raise ConfigError(key, data[k], f"moved to {_MOVED[key]}")
            raise ConfigError(key, data[k], "unknown key (known: " + ", ".join(sorted(names)) + ")")
    kwargs = {}
    for f in fields(cls):
        key = f"{prefix}{f.name}"
        hint = hints[f.name]
        if is_dataclass(hint):
            kwargs[f.name] = _build(hint, data.get(f.name), key + ".")
        elif f.name in data:
            kwargs[f.name] = _check_value(key, f, data[f.name])
    return cls(**kwargs)


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    node = data
    for i, p in enumerate(parts[:-1]):
        if not isinstance(node, dict) or p not in node or not isinstance(node[p], dict):
            raise ConfigError(key, value, f"unknown key {'.'.join(parts[: i + 1])!r}")
        node = node[p]
    if parts[-1] not in node:
        if key in _MOVED:
            raise ConfigError(key, value, f"moved to {_MOVED[key]}")
        raise ConfigError(key, value, "unknown key")
    node[parts[-1]] = value


def config_to_dict(cfg: Any) -> Any:
    """Plain nested dict (YAML-ready) of a config dataclass."""
    if is_dataclass(cfg):
        return {f.name: config_to_dict(getattr(cfg, f.name)) for f in fields(cfg)}
    if isinstance(cfg, tuple):
        return [config_to_dict(x) for x in cfg]
    return cfg


# ---------------------------------------------------------------------------------------------
# mass-distribution presets and derived segment data


def _cylinder_inertia(m: float, r: float, length: float) -> tuple[float, float, float]:
    """Solid cylinder along z, about its centre, kg*m^2."""
    ixx = m * (3.0 * r * r + length * length) / 12.0
    return (ixx, ixx, 0.5 * m * r * r)


def _box_inertia(m: float, dx: float, dy: float, dz: float) -> tuple[float, float, float]:
    """Solid box with edges dx, dy, dz, about its centre, kg*m^2."""
    return (
        m * (dy * dy + dz * dz) / 12.0,
        m * (dx * dx + dz * dz) / 12.0,
        m * (dx * dx + dy * dy) / 12.0,
    )


def _resolve_segments(robot: RobotConfig) -> RobotConfig:
    """Fill every ``None`` of ``robot.segments`` from the preset and the geometry."""
    from .kinematics import standing_thigh_com_offset  # local: kinematics is pure numpy

    s = robot.segments
    preset = MASS_PRESETS[robot.mass_distribution]
    vals = {f.name: getattr(s, f.name) for f in fields(s)}
    for k, v in preset.items():
        if vals[k] is None:
            vals[k] = v
    g = robot.geometry
    m_foot = robot.mass.shank_foot * vals["foot_mass_fraction"]
    m_shank = robot.mass.shank_foot - m_foot
    if vals["trunk_inertia"] is None:
        vals["trunk_inertia"] = _box_inertia(robot.mass.trunk, 0.25, 0.30, 0.40)
    if vals["thigh_inertia"] is None:
        vals["thigh_inertia"] = _cylinder_inertia(robot.mass.thigh, 0.06, g.thigh_length)
    if vals["shank_inertia"] is None:
        vals["shank_inertia"] = _cylinder_inertia(m_shank, 0.05, g.shank_length)
    if vals["foot_inertia"] is None:
        vals["foot_inertia"] = _box_inertia(m_foot, robot.sole.length, robot.sole.width, 0.05)
    if vals["trunk_com"] is None:
        # Pendulum (trunk + 2 thighs) mass centre at com_height, right above the pelvis.
        dx, dz = standing_thigh_com_offset(
            g.thigh_length,
            g.shank_length,
            g.hip_height - g.ankle_height,
            vals["thigh_com_fraction"],
        )
        m_t, m_th = robot.mass.trunk, robot.mass.thigh
        z_rel = robot.com_height - g.hip_height
        vals["trunk_com"] = (
            -2.0 * m_th * dx / m_t,
            0.0,
            ((m_t + 2.0 * m_th) * z_rel - 2.0 * m_th * dz) / m_t,
        )
    return replace(robot, segments=SegmentsConfig(**vals))


def _check_consistency(cfg: Config) -> None:
    g, r = cfg.robot.geometry, cfg.robot
    reach = g.thigh_length + g.shank_length
    if g.hip_height - g.ankle_height >= reach:
        raise ConfigError(
            "robot.geometry.hip_height",
            g.hip_height,
            f"must be below ankle_height + thigh + shank = {g.ankle_height + reach:.4g} m "
            "(knees bent in the walking posture)",
        )
    if g.hip_height <= g.ankle_height:
        raise ConfigError("robot.geometry.hip_height", g.hip_height, "must exceed ankle_height")
    if cfg.ground.mu_design > cfg.ground.mu_static:
        raise ConfigError(
            "ground.mu_design",
            cfg.ground.mu_design,
            f"must be <= ground.mu_static = {cfg.ground.mu_static:g} (a design margin)",
        )
    p = cfg.planner
    if p.t_stand <= p.preview_horizon:
        raise ConfigError(
            "planner.t_stand",
            p.t_stand,
            f"must exceed planner.preview_horizon = {p.preview_horizon:g} s, or the CoM starts "
            "from rest where the optimum would already move",
        )
    if p.dt > 0.01:
        raise ConfigError("planner.dt", p.dt, "must be <= 0.01 s")
    if cfg.gait.cycle != "min" and cfg.gait.cycle * (1 - cfg.gait.double_support_ratio) < 10 * p.dt:
        raise ConfigError("gait.cycle", cfg.gait.cycle, "single support must last >= 10 samples")
    if r.sole.polygon is None and (r.sole.length <= 0 or r.sole.width <= 0):
        raise ConfigError("robot.sole", r.sole, "needs a length and width")
    ga = cfg.gait
    if ga.landing_time > 0:
        if ga.landing_clearance <= 0:
            raise ConfigError(
                "gait.landing_clearance",
                ga.landing_clearance,
                "must be > 0 with gait.landing_time > 0 (or set gait.landing_time = 0)",
            )
        if ga.landing_clearance > ga.step_height:
            raise ConfigError(
                "gait.landing_clearance",
                ga.landing_clearance,
                f"must be <= gait.step_height = {ga.step_height:g} m (or set gait.landing_time"
                " = 0: no landing phase)",
            )
        if ga.cycle != "min" and ga.landing_time >= 0.5 * ga.cycle * (1 - ga.double_support_ratio):
            raise ConfigError(
                "gait.landing_time",
                ga.landing_time,
                "must be < half the single-support time gait.cycle * (1 - double_support_ratio)",
            )
    s = cfg.sim
    if abs(s.timestep - p.dt) > 1e-12:
        raise ConfigError(
            "sim.timestep",
            s.timestep,
            f"must equal planner.dt = {p.dt:g} s (one plan sample per step)",
        )
    fc = s.floor_change
    if (fc.time is None) != (fc.mu_static is None):
        raise ConfigError(
            "sim.floor_change",
            {"time": fc.time, "mu_static": fc.mu_static},
            "set both time and mu_static (or neither)",
        )
    if s.push.duration > 0 and not any(s.push.force):
        raise ConfigError(
            "sim.push.force", list(s.push.force), "must be non-zero when sim.push.duration > 0"
        )
    for name in ("foot_leak_time", "height_leak_time"):
        tau = getattr(s.stabilizer, name)
        if tau < s.timestep:
            raise ConfigError(
                f"sim.stabilizer.{name}", tau, f"must be >= sim.timestep = {s.timestep:g} s"
            )
    if not 0.0 < s.model_error.mass_scale <= 10.0:
        raise ConfigError(
            "sim.model_error.mass_scale", s.model_error.mass_scale, "must be in (0, 10]"
        )


def load_config(path: str | Path | None = None, overrides: dict[str, Any] | None = None) -> Config:
    """Load and validate a configuration.

    Args:
        path: YAML file; ``None`` gives the defaults (Table 1 with NOTES.md's sole and width).
        overrides: values by dotted key, e.g. ``{"gait.step_height": 0}``.

    Returns:
        The resolved, frozen :class:`Config` (segment mass centres and inertias filled).

    Raises:
        ConfigError: a value breaks its rule (message names the key, value and rule).
    """
    data: dict[str, Any] = {}
    if path is not None:
        p = Path(path)
        if not p.is_file():
            raise ConfigError("--config", str(path), "file not found")
        try:
            loaded = read_yaml(p.read_text())
        except yaml.YAMLError as exc:
            line = getattr(getattr(exc, "problem_mark", None), "line", None)
            where = f" (line {line + 1})" if line is not None else ""
            raise ConfigError("--config", str(path), f"is not valid YAML{where}") from None
        if loaded is not None:
            if not isinstance(loaded, dict):
                raise ConfigError("--config", str(path), "must hold a mapping at the top level")
            data = loaded
    cfg = _build(Config, data, "")
    if overrides:
        # Overrides of unset (None) optional values must still be accepted: apply on the
        # unresolved dict so presets are filled after the user's choices.
        d = config_to_dict(cfg)
        for key, value in overrides.items():
            _set_dotted(d, key, value)
        cfg = _build(Config, d, "")
    _check_consistency(cfg)
    return replace(cfg, robot=_resolve_segments(cfg.robot))


def parse_set_option(item: str) -> tuple[str, Any]:
    """Parse one ``--set KEY=VALUE`` (VALUE read as YAML: numbers, true/false, lists)."""
    if "=" not in item:
        raise ConfigError("--set", item, "must look like KEY=VALUE")
    key, raw = item.split("=", 1)
    try:
        value = read_yaml(raw) if raw.strip() else None
    except yaml.YAMLError:
        value = raw
    if isinstance(value, str):
        try:  # nan / inf become floats, which the rules then reject as not finite
            value = float(value)
        except ValueError:
            pass
    return key.strip(), value
