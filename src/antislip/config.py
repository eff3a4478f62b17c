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
    "FeetConfig",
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

#: The config schema this version reads and writes (``schema_version`` at the top of a file).
SCHEMA_VERSION = 1

#: Most strides of one walk (``gait.steps``); the walk's length in samples is capped too (see
#: :data:`WALK_SECONDS_MAX`): 2000 strides are 19 minutes at the default cycle.
STEPS_MAX = 2000

#: Longest walk, s of planned time (standing included): 20 minutes, 1.2 million samples at
#: 1 ms, about 0.9 GiB of plan (:data:`PLAN_BYTES_PER_SAMPLE`).
WALK_SECONDS_MAX = 1200.0

#: Peak memory of planning one sample, bytes (``GaitPlan`` arrays and the planner's work
#: arrays: 790 B measured with ``tracemalloc`` at 6 and 48 strides).
PLAN_BYTES_PER_SAMPLE = 800


def _rule(rule: str, **kw: Any) -> Any:
    """A dataclass field with a validation rule stored in its metadata.

    ``lo`` / ``hi`` (inclusive) bound a number, or each element's magnitude of a list, to the
    physically plausible: a 1e12 m shank is a typo, not a robot. ``unit`` names their unit."""
    default = kw.pop("default", dataclasses.MISSING)
    factory = kw.pop("default_factory", dataclasses.MISSING)
    if factory is not dataclasses.MISSING:
        return field(default_factory=factory, metadata={"rule": rule, **kw})
    return field(default=default, metadata={"rule": rule, **kw})


@dataclass(frozen=True)
class MassConfig:
    """Segment masses of Table 1, kg. The pendulum mass is ``trunk + 2*thigh``."""

    trunk: float = _rule("positive", default=30.0, lo=0.1, hi=1000, unit='kg')
    thigh: float = _rule("positive", default=10.0, lo=0.01, hi=500, unit='kg')
    shank_foot: float = _rule("positive", default=10.0, lo=0.01, hi=500, unit='kg')


@dataclass(frozen=True)
class SoleConfig:
    """Sole of each foot, centred on the ankle, m.

    ``polygon`` (optional) replaces the rectangle by a convex polygon: a list of ``[x, y]``
    vertices in the foot frame (x forward), counter-clockwise, m.
    """

    length: float = _rule("positive", default=0.25, lo=0.02, hi=1.0, unit='m')
    width: float = _rule("positive", default=0.15, lo=0.02, hi=1.0, unit='m')
    polygon: tuple[tuple[float, float], ...] | None = _rule(
        "polygon", default=None, hi=1.0, unit='m'
    )


@dataclass(frozen=True)
class GeometryConfig:
    """Leg geometry, m. The hip joints sit ``hip_width`` apart at ``hip_height`` above the floor
    in the walking posture (knees bent, ankles under the hips)."""

    thigh_length: float = _rule("positive", default=0.38, lo=0.05, hi=2.0, unit='m')
    shank_length: float = _rule("positive", default=0.38, lo=0.05, hi=2.0, unit='m')
    ankle_height: float = _rule("positive", default=0.08, lo=0.005, hi=0.5, unit='m')
    hip_width: float = _rule("positive", default=0.172, lo=0.02, hi=1.0, unit='m')
    hip_height: float = _rule("positive", default=0.72, lo=0.1, hi=4.0, unit='m')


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
    foot_mass_fraction: float | None = _rule("fraction_open", default=None, lo=0.01, hi=0.99)
    foot_com: tuple[float, float, float] | None = _rule("vec3", default=None, hi=1.0, unit='m')
    trunk_com: tuple[float, float, float] | None = _rule("vec3", default=None, hi=2.0, unit='m')
    trunk_inertia: tuple[float, float, float] | None = _rule(
        "inertia", default=None, hi=1000.0, unit='kg*m^2'
    )
    thigh_inertia: tuple[float, float, float] | None = _rule(
        "inertia", default=None, hi=1000.0, unit='kg*m^2'
    )
    shank_inertia: tuple[float, float, float] | None = _rule(
        "inertia", default=None, hi=1000.0, unit='kg*m^2'
    )
    foot_inertia: tuple[float, float, float] | None = _rule(
        "inertia", default=None, hi=1000.0, unit='kg*m^2'
    )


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

    hip_yaw: float = _rule("positive", default=60.0, lo=0.1, hi=10000.0, unit='N*m')
    hip_roll: float = _rule("positive", default=150.0, lo=0.1, hi=10000.0, unit='N*m')
    hip_pitch: float = _rule("positive", default=500.0, lo=0.1, hi=10000.0, unit='N*m')
    knee: float = _rule("positive", default=330.0, lo=0.1, hi=10000.0, unit='N*m')
    ankle_pitch: float = _rule("positive", default=390.0, lo=0.1, hi=10000.0, unit='N*m')
    ankle_roll: float = _rule("positive", default=50.0, lo=0.1, hi=10000.0, unit='N*m')


@dataclass(frozen=True)
class VelocityLimits:
    """Largest joint speed of each leg joint's actuator, rad/s. Above it the motor can only
    brake. 8 rad/s (76 rpm at the joint) is a typical harmonic-drive joint's rated speed; the
    default plans need at most 6.5 rad/s."""

    hip_yaw: float = _rule("positive", default=8.0, lo=0.1, hi=100.0, unit='rad/s')
    hip_roll: float = _rule("positive", default=8.0, lo=0.1, hi=100.0, unit='rad/s')
    hip_pitch: float = _rule("positive", default=8.0, lo=0.1, hi=100.0, unit='rad/s')
    knee: float = _rule("positive", default=8.0, lo=0.1, hi=100.0, unit='rad/s')
    ankle_pitch: float = _rule("positive", default=8.0, lo=0.1, hi=100.0, unit='rad/s')
    ankle_roll: float = _rule("positive", default=8.0, lo=0.1, hi=100.0, unit='rad/s')


@dataclass(frozen=True)
class PositionLimits:
    """Joint range ``[lower, upper]`` of each leg joint, rad (both legs alike; ranges of roll
    and yaw are symmetric, so mirroring the legs keeps them). Positive knee flexes the knee."""

    hip_yaw: tuple[float, float] = _rule("range", default=(-0.5, 0.5), hi=6.3, unit='rad')
    hip_roll: tuple[float, float] = _rule("range", default=(-0.5, 0.5), hi=6.3, unit='rad')
    hip_pitch: tuple[float, float] = _rule("range", default=(-2.0, 0.8), hi=6.3, unit='rad')
    knee: tuple[float, float] = _rule("range", default=(0.0, 2.4), hi=6.3, unit='rad')
    ankle_pitch: tuple[float, float] = _rule("range", default=(-1.2, 0.8), hi=6.3, unit='rad')
    ankle_roll: tuple[float, float] = _rule("range", default=(-0.5, 0.5), hi=6.3, unit='rad')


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
class FeetConfig:
    """Each foot's link or sole frame in ``robot.description`` (``None``: found by name: a
    frame on that side named sole, foot or ankle, the deepest in the tree)."""

    left: str | None = _rule("name", default=None)
    right: str | None = _rule("name", default=None)


@dataclass(frozen=True)
class WaistConfig:
    """The waist yaw joint of ``robot.waist_yaw`` (beyond the paper): the trunk splits into a
    pelvis and an upper body that turns about the pelvis's vertical axis.

    The Table 1 robot: the upper body keeps ``upper_body_fraction`` of the trunk's mass and
    inertia, at the trunk's mass centre (``robot.segments.trunk_com``: 14 mm behind the axis
    by default, which the multibody model and the simulator keep and the three-mass planning
    leaves out); the pelvis the rest. A described robot (``robot.description``): the
    description's own waist joint (``joint``; None: the yaw joint on the base that carries
    the most mass, :class:`antislip.robot_model.WaistParameters`), and everything below is
    derived from it (its URDF limits, the mass it moves, its yaw inertia about the axis).

    Attributes:
        joint: the description's waist joint (described robots only; None: found).
        position_limit_rad: the joint's range, rad.
        torque_limit_nm: its servo's torque, N*m. velocity_limit_rad_s: its speed, rad/s.
        upper_body_fraction: share of the trunk in the upper body.
        upper_body_inertia: the upper body's yaw inertia about the waist axis, kg m² (None:
            ``upper_body_fraction`` of the trunk's z moment; derived for a described robot).
    """

    joint: str | None = _rule("name", default=None)
    position_limit_rad: tuple[float, float] = _rule(
        "range", default=(-0.5, 0.5), hi=6.3, unit='rad'
    )
    torque_limit_nm: float = _rule("positive", default=100.0, lo=0.1, hi=10000.0, unit='N*m')
    velocity_limit_rad_s: float = _rule("positive", default=6.0, lo=0.1, hi=100.0, unit='rad/s')
    upper_body_fraction: float = _rule("fraction_open", default=0.8, lo=0.05, hi=0.95)
    upper_body_inertia: float | None = _rule(
        "positive", default=None, lo=1e-4, hi=1000.0, unit='kg m^2'
    )


@dataclass(frozen=True)
class RobotConfig:
    """The robot: Table 1 masses, pendulum height, sole and the multibody geometry; or a robot
    description (URDF) read by :mod:`antislip.robot_model`.

    Attributes:
        description: a URDF file (relative to the config file's folder, or ``package://...``
            through ``ROS_PACKAGE_PATH`` and the installed example-robot-data); ``None``: the
            parametric Table 1 robot below.
        feet: the description's foot links or sole frames.
        posture: fixed angles of the description's non-leg joints, rad (a mapping).
        stance_reach_fraction: the walking posture's hip-ankle distance, share of the leg's
            reach (the Table 1 robot: 0.64 / 0.76 = 0.84).
        waist_yaw: split the trunk at a waist yaw joint (``robot.waist``); the upper body's
            yaw is planned by ``planner.yaw_strategy``.
    """

    description: str | None = _rule("path", default=None)
    feet: FeetConfig = field(default_factory=FeetConfig)
    posture: tuple[tuple[str, float], ...] = _rule("joint_angles", default=(), hi=6.3, unit="rad")
    stance_reach_fraction: float = _rule("fraction_open", default=0.84, lo=0.5, hi=0.99)
    mass: MassConfig = field(default_factory=MassConfig)
    com_height: float = _rule("positive", default=0.7, lo=0.1, hi=4.0, unit='m')
    sole: SoleConfig = field(default_factory=SoleConfig)
    mass_distribution: Literal["lumped", "distributed"] = _rule(
        "choice", default="lumped", choices=("lumped", "distributed")
    )
    geometry: GeometryConfig = field(default_factory=GeometryConfig)
    segments: SegmentsConfig = field(default_factory=SegmentsConfig)
    actuators: ActuatorConfig = field(default_factory=ActuatorConfig)
    waist_yaw: bool = _rule("bool", default=False)
    waist: WaistConfig = field(default_factory=WaistConfig)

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

    Turning (:mod:`antislip.yaw`, beyond the paper): ``turn_per_step`` (rad, signed, + to the
    left) turns each foothold by that much from the last, so the walk follows an arc of radius
    ``step_length / turn_per_step``; ``step_length: 0`` turns in place. ``foot_clearance``: the
    least gap between the soles, m, at every sample of every swing (the swing sole's outline
    against the support sole's, in the floor plane).
    """

    step_length: float = _rule("nonneg", default=0.44, lo=0.0, hi=2.0, unit='m')
    step_width: float = _rule("positive", default=0.172, lo=0.02, hi=1.0, unit='m')
    steps: int = _rule("positive_int", default=6, hi=STEPS_MAX)
    cycle: float | Literal["min"] = _rule("cycle", default="min", hi=10.0, unit='s')
    double_support_ratio: float = _rule("fraction_open", default=0.1)
    step_height: float = _rule("nonneg", default=0.05, hi=0.5, unit='m')
    swing_x: Literal["friction", "quartic"] = _rule(
        "choice", default="friction", choices=("friction", "quartic")
    )
    zmp_compensation: bool = _rule("bool", default=True)
    closing_step: bool = _rule("bool", default=True)
    landing_time: float = _rule("nonneg", default=0.04, hi=1.0, unit='s')
    landing_clearance: float = _rule("nonneg", default=0.003, hi=0.1, unit='m')
    turn_per_step: float = _rule("number", default=0.0, lo=-0.6, hi=0.6, unit='rad')
    foot_clearance: float = _rule("nonneg", default=0.01, hi=0.2, unit='m')


@dataclass(frozen=True)
class GroundConfig:
    """Floor friction: static coefficient (the floor) and the design value used for T_fcri."""

    mu_static: float = _rule("positive", default=0.75, lo=0.01, hi=5.0)
    mu_design: float = _rule("positive", default=0.5, lo=0.01, hi=5.0)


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
        friction_model: the support sole's yaw friction limit. ``moment_only`` is the paper's
            T_fcri = μ N r̄ (Eqs. 11-12), as if the sole carried no tangential force;
            ``limit_surface`` the coupled limit (:mod:`antislip.limit_surface`): at each sample
            the largest yaw moment static friction holds together with the planned tangential
            force (the three masses' horizontal Σ m a) under the linear pressure centred on the
            planned (three-mass) ZMP; it joins the M_z^pend fixed point.
        yaw_strategy: how the support foot's yaw moment is kept within the limit
            (:mod:`antislip.yaw`): ``swing_shaping`` (the paper: the friction swing),
            ``counter_rotation`` (the classical answer: the upper body turns against the swing
            leg, with the quartic swing) or ``both`` (the upper body first, the friction swing
            for the rest). The last two need ``robot.waist_yaw`` and set ``gait.swing_x``.
        pelvis_offset_m: a shift of the planned pelvis in x (world frame) before the leg IK, m;
            0 in every result. It exists to measure a stored number's spread: a few nanometres
            change the joint references by rounding's order, and a chaotic simulation or a local
            optimiser turns that into the spread that its pin must allow
            (``docs/results/spread.py``).
    """

    dt: float = _rule("positive", default=0.001, lo=0.0001, hi=0.01, unit='s')
    preview_horizon: float = _rule("positive", default=1.6, lo=0.1, hi=5.0, unit='s')
    q_e: float = _rule("positive", default=1.0, lo=1e-12, hi=1000000000000.0)
    r: float = _rule("positive", default=1e-10, lo=1e-20, hi=1000000000000.0)
    t_stand: float = _rule("positive", default=1.8, hi=60.0, unit='s')
    t_start_shift: float = _rule("positive", default=0.6, lo=0.05, hi=10.0, unit='s')
    t_final_ds: float = _rule("positive", default=1.0, lo=0.05, hi=10.0, unit='s')
    t_end_stand: float = _rule("nonneg", default=1.0, hi=60.0, unit='s')
    gravity: float = _rule("positive", default=GRAVITY, lo=0.1, hi=100.0, unit='m/s^2')
    model: Literal["three_mass", "multibody"] = _rule(
        "choice", default="three_mass", choices=("three_mass", "multibody")
    )
    mb_tol: float = _rule("positive", default=0.002, lo=1e-06, hi=0.1, unit='m')
    mb_iterations: int = _rule("positive_int", default=12, hi=100)
    mpend_iterations: int = _rule("positive_int", default=30, hi=1000)
    mpend_tol: float = _rule("positive", default=1e-3, lo=1e-09, hi=10.0, unit='N*m')
    friction_model: Literal["moment_only", "limit_surface"] = _rule(
        "choice", default="moment_only", choices=("moment_only", "limit_surface")
    )
    yaw_strategy: Literal["swing_shaping", "counter_rotation", "both"] = _rule(
        "choice", default="swing_shaping", choices=("swing_shaping", "counter_rotation", "both")
    )
    pelvis_offset_m: float = _rule("number", default=0.0, lo=-1e-3, hi=1e-3, unit='m')


@dataclass(frozen=True)
class PushConfig:
    """A push on the trunk: ``force`` (N, world frame) at the trunk's mass centre from ``time``
    (s of simulated time from the start: the world's clock, not the plan's, which the
    stabilizer may hold at a lift-off) for ``duration`` (s). Off while ``duration`` is 0."""

    time: float = _rule("nonneg", default=0.0, hi=3600.0, unit='s')
    force: tuple[float, float, float] = _rule(
        "vec3", default=(0.0, 0.0, 0.0), hi=100000.0, unit='N'
    )
    duration: float = _rule("nonneg", default=0.0, hi=10.0, unit='s')


@dataclass(frozen=True)
class FloorChangeConfig:
    """The floor's friction becomes ``mu_static`` at ``time`` (s of simulated time, as
    :class:`PushConfig`). Off while ``time`` is null."""

    time: float | None = _rule("nonneg", default=None, hi=3600.0, unit='s')
    mu_static: float | None = _rule("positive", default=None, lo=0.01, hi=5.0)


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

    seed: int = _rule("nonneg_int", default=0, hi=4294967295)
    imu_rad: float = _rule("nonneg", default=0.0, hi=1.0, unit='rad')
    gyro_rad_s: float = _rule("nonneg", default=0.0, hi=10.0, unit='rad/s')
    force_n: float = _rule("nonneg", default=0.0, hi=1000.0, unit='N')
    torque_nm: float = _rule("nonneg", default=0.0, hi=100.0, unit='N*m')
    encoder_rad: float = _rule("nonneg", default=0.0, hi=1.0, unit='rad')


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
        step_change_max: with ``sim.step_adjustment``, the most a foothold moves, per axis, m.
        step_ankle_share: with ``sim.step_adjustment``, the share of the sole (from the ankle
            to its edge less ``zmp_margin``) that the replanned ZMP offset may use before a
            step takes the rest of the DCM error (-).
    """

    dcm_gain: float = _rule("nonneg", default=2.0, hi=100.0, unit='1/s')
    zmp_margin: float = _rule("nonneg", default=0.02, hi=0.2, unit='m')
    cop_admittance: tuple[float, float] = _rule(
        "pair_nonneg", default=(0.001, 0.001), hi=1.0, unit='rad/(N*m*s)'
    )
    foot_leak_time: float = _rule("positive", default=0.5, hi=100.0, unit='s')
    force_admittance: float = _rule("nonneg", default=2e-4, hi=0.1, unit='m/(N*s)')
    height_leak_time: float = _rule("positive", default=0.5, hi=100.0, unit='s')
    com_admittance: float = _rule("nonneg", default=5.0, hi=1000.0, unit='1/s^2')
    com_offset_max: float = _rule("positive", default=0.1, hi=1.0, unit='m')
    contact_force_n: float = _rule("positive", default=40.0, hi=10000.0, unit='N')
    liftoff_load_fraction: float = _rule("fraction_open", default=0.5)
    liftoff_wait_max: float = _rule("nonneg", default=0.15, hi=5.0, unit='s')
    landing_depth_max: float = _rule("nonneg", default=0.015, hi=0.2, unit='m')
    landing_speed: float = _rule("nonneg", default=0.1, hi=5.0, unit='m/s')
    step_change_max: float = _rule("nonneg", default=0.15, hi=1.0, unit='m')
    step_ankle_share: float = _rule("fraction_open", default=0.5)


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

    attitude_time: float = _rule("positive", default=0.2, hi=100.0, unit='s')
    velocity_time: float = _rule("positive", default=0.03, hi=100.0, unit='s')
    position_time: float = _rule("positive", default=0.01, hi=100.0, unit='s')


@dataclass(frozen=True)
class WbcConfig:
    """The torque-level whole-body controller (``sim.control: wbc``, :mod:`antislip.sim.wbc`).

    Every gain is an acceleration-level gain, so it is the same for any robot's mass; the CoM
    task's is in units of the robot's own pendulum rate ω = √(g/z_c).

    Attributes:
        dcm_gain: the DCM law's gain k, in units of ω: p_d = p_ref + (1 + k)(ξ − ξ_ref) + ...
        dcm_integral: the DCM error's integral gain, 1/s.
        com_height_frequency_hz: the CoM height's PD (critically damped), Hz.
        swing_frequency_hz: the swing foot's pose PD (critically damped), Hz.
        trunk_frequency_hz: the trunk orientation's PD, Hz.
        posture_frequency_hz: the joints' posture PD (the plan's q), Hz.
        angular_momentum_rate: the centroidal angular momentum about z is driven to 0 at this
            rate, 1/s.
        weight_*: task weights of the QP's cost (dimensionless, on accelerations in m/s² and
            rad/s²; forces are regularised by ``weight_force`` per N²/(m g)²).
        yaw_limit: ``true`` (default): each stance sole's |M_z| within the yaw friction limit
            of the plan's friction model (a QP constraint); ``false``: no such bound (the
            ablation).
        support_scale: the QP's contact vertices are the sole polygon's scaled by this about
            its centroid: the CoP stays that far inside the sole, where the sprung sole does
            not tip (-).
        contact_force_min_n: the least normal force at each sole vertex, N.
        qp_every: the QP is solved every this many control steps, the torque held between
            (2: 500 Hz; no worse than 1 kHz on the robots study, and it keeps up with real
            time on one core).
    """

    dcm_gain: float = _rule("nonneg", default=1.0, hi=100.0, unit='-')
    dcm_integral: float = _rule("nonneg", default=0.5, hi=100.0, unit='1/s')
    com_height_frequency_hz: float = _rule("positive", default=1.0, hi=100.0, unit="Hz")
    swing_frequency_hz: float = _rule("positive", default=5.0, hi=200.0, unit="Hz")
    trunk_frequency_hz: float = _rule("positive", default=4.0, hi=200.0, unit='Hz')
    posture_frequency_hz: float = _rule("positive", default=2.0, hi=200.0, unit='Hz')
    angular_momentum_rate: float = _rule("nonneg", default=5.0, hi=1000.0, unit='1/s')
    weight_com: float = _rule("nonneg", default=10.0, hi=1e6, unit='-')
    weight_swing: float = _rule("nonneg", default=10.0, hi=1e6, unit='-')
    weight_trunk: float = _rule("nonneg", default=5.0, hi=1e6, unit='-')
    weight_posture: float = _rule("nonneg", default=0.05, hi=1e6, unit='-')
    weight_angular_momentum: float = _rule("nonneg", default=0.1, hi=1e6, unit='-')
    weight_force: float = _rule("nonneg", default=1e-3, hi=1e6, unit='-')
    yaw_limit: bool = _rule("bool", default=True)
    support_scale: float = _rule("fraction_open", default=0.6)
    contact_force_min_n: float = _rule("nonneg", default=0.0, hi=10000.0, unit='N')
    qp_every: int = _rule("positive_int", default=2, hi=100)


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
        step_adjustment: with the stabilizer, after a push (a change of the estimated DCM
            that the measured ZMP does not explain), replan from the estimated DCM
            (:func:`antislip.replanner.replan`) when its error is more than the sole can take
            and move the next footholds (capture-point step adjustment,
            :mod:`antislip.sim.stabilizer`, item 7). ``auto`` (default): on where the
            replanner can replan the plan, off for a turning walk or a turning upper body
            (the run's metrics say which, and why). ``true``: on, and such a plan is refused.
            ``false``: the stabilizer alone, on the plan as planned. A walk nothing pushes
            makes no replan, so it is the stabilizer alone's to the bit. Ignored in open loop.
        push, floor_change, model_error, noise: faults, each off by default.
        stabilizer, estimator: their settings.
    """

    control: Literal["stabilized", "open_loop", "wbc"] = _rule(
        "choice", default="stabilized", choices=("stabilized", "open_loop", "wbc")
    )
    actuation: Literal["auto", "position", "torque"] = _rule(
        "choice", default="auto", choices=("auto", "position", "torque")
    )
    state: Literal["estimated", "ground_truth"] = _rule(
        "choice", default="estimated", choices=("estimated", "ground_truth")
    )
    timestep: float = _rule("positive", default=0.001, lo=0.0001, hi=0.01, unit='s')
    kp: float = _rule("positive", default=4.0e4, lo=1.0, hi=10000000.0, unit='N*m/rad')
    kv: float = _rule("positive", default=800.0, lo=0.01, hi=100000.0, unit='N*m*s/rad')
    armature: float = _rule("nonneg", default=0.05, hi=10.0, unit='kg*m^2')
    joint_damping: float = _rule("nonneg", default=1.0, hi=10000.0, unit='N*m*s/rad')
    pads_nx: int = _rule("positive_int", default=5, hi=20)
    pads_ny: int = _rule("positive_int", default=5, hi=20)
    fall_height: float = _rule("positive", default=0.45, hi=4.0, unit='m')
    fall_tilt_deg: float = _rule("positive", default=30.0, hi=90.0, unit='deg')
    feedforward: Literal["none", "inverse_dynamics"] = _rule(
        "choice", default="inverse_dynamics", choices=("none", "inverse_dynamics")
    )
    compensate_pads: bool = _rule("bool", default=True)
    latency_steps: int = _rule("nonneg_int", default=0, hi=1000)
    step_adjustment: bool | Literal["auto"] = _rule("bool_auto", default="auto")
    push: PushConfig = field(default_factory=PushConfig)
    floor_change: FloorChangeConfig = field(default_factory=FloorChangeConfig)
    model_error: ModelErrorConfig = field(default_factory=ModelErrorConfig)
    noise: NoiseConfig = field(default_factory=NoiseConfig)
    stabilizer: StabilizerConfig = field(default_factory=StabilizerConfig)
    estimator: EstimatorConfig = field(default_factory=EstimatorConfig)
    wbc: WbcConfig = field(default_factory=WbcConfig)

    @property
    def actuation_used(self) -> str:
        """``sim.actuation`` resolved: ``auto`` is ``torque`` under ``wbc``, else ``position``."""
        if self.actuation != "auto":
            return self.actuation
        return "torque" if self.control == "wbc" else "position"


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

    step_length_min: float = _rule("positive", default=0.25, lo=0.001, hi=2.0, unit='m')
    step_length_max: float = _rule("positive", default=0.6, lo=0.001, hi=2.0, unit='m')
    double_support_min: float = _rule("fraction_open", default=0.05)
    double_support_max: float = _rule("fraction_open", default=0.3)
    step_height_min: float = _rule("nonneg", default=0.02, hi=0.5, unit='m')
    step_height_max: float = _rule("nonneg", default=0.08, hi=0.5, unit='m')
    zmp_margin: float = _rule("nonneg", default=0.02, hi=0.2, unit='m')
    knee_margin_rad: float = _rule("nonneg", default=0.15, hi=1.5, unit='rad')
    max_evaluations: int = _rule("positive_int", default=60, hi=10000)


@dataclass(frozen=True)
class Config:
    """The whole resolved configuration (robot, gait, ground, planner, sim).

    ``schema_version``: the config schema a file was written for (:data:`SCHEMA_VERSION`;
    absent means the current one). A file of another version is refused by name."""

    schema_version: int = _rule("schema", default=SCHEMA_VERSION)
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
        if self.robot.description is not None:  # the sole derived from it is derived again
            from .robot_model import robot_parameters

            derived_sole = robot_parameters(replace(self.robot, sole=SoleConfig())).sole_polygon_m
            if self.robot.sole.polygon == derived_sole:
                data["robot"]["sole"]["polygon"] = None
        for key, value in overrides.items():
            _set_dotted(data, key, value)
        return _finish(_build(Config, data, ""), user_keys=overrides)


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


def read_text_file(path: str | Path, key: str) -> str:
    """The text of a user's file (a config, a sweep grid); a missing, unreadable, binary or
    non-UTF-8 file is a one-line :class:`ConfigError` on ``key``."""
    p = Path(path)
    if not p.exists():
        raise ConfigError(key, str(path), "file not found")
    if not p.is_file():
        raise ConfigError(key, str(path), "is not a file")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise ConfigError(key, str(path), f"cannot be read: {exc.strerror}") from None
    if b"\0" in data:
        raise ConfigError(key, str(path), "is a binary file, not YAML text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ConfigError(
            key, str(path), f"is not UTF-8 text (YAML): bad byte at offset {exc.start}"
        ) from None


class DuplicateKeyError(yaml.YAMLError):
    """A mapping gives one key twice. YAML forbids it, but PyYAML keeps the later value without
    a word, so a second ``gait:`` block would silently replace the first.

    Attributes:
        key: Dotted path of the key, e.g. ``"gait"`` or ``"sim.push.force"``.
        first_line, second_line: 1-based lines of its two occurrences.
    """

    def __init__(self, key: str, first_line: int, second_line: int) -> None:
        self.key = key
        self.first_line = first_line
        self.second_line = second_line
        super().__init__(f"{key}: given twice (lines {first_line} and {second_line})")

    def as_config_error(self, source: str) -> ConfigError:
        """The one-line error on this key for a file (or ``--set`` value) ``source``."""
        return ConfigError(
            self.key,
            source,
            f"key given twice (lines {self.first_line} and {self.second_line}); "
            "say it once",
        )


def _check_unique_keys(node: yaml.Node, path: str) -> None:
    """Raise :class:`DuplicateKeyError` for the first key said twice in any mapping under
    ``node`` (merge keys ``<<`` excepted: overriding merged values is what they are for)."""
    if isinstance(node, yaml.MappingNode):
        seen: dict[Any, int] = {}
        for key_node, value_node in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = key_node.value if isinstance(key_node, yaml.ScalarNode) else id(key_node)
            name = f"{path}.{key}" if path else str(key)
            line = key_node.start_mark.line + 1
            if key in seen:
                raise DuplicateKeyError(name, seen[key], line)
            seen[key] = line
            _check_unique_keys(value_node, name)
    elif isinstance(node, yaml.SequenceNode):
        for i, item in enumerate(node.value):
            _check_unique_keys(item, f"{path}[{i}]")


def read_yaml(text: str) -> Any:
    """Parse YAML text with :class:`_Loader` (configs, sweep grids, stored ``fastest.yaml``,
    ``--set`` values).

    Raises:
        DuplicateKeyError: a key is given twice at any depth (a :class:`yaml.YAMLError`).
        yaml.YAMLError: the text is not YAML.
    """
    loader = _Loader(text)  # noqa: S506 (a SafeLoader subclass)
    try:
        node = loader.get_single_node()
        if node is None:
            return None
        _check_unique_keys(node, "")
        return loader.construct_document(node)
    finally:
        loader.dispose()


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


def _bounded(key: str, f: dataclasses.Field, v: Any) -> Any:
    """``v`` (already checked against its rule) within the field's plausibility bounds."""
    lo, hi = f.metadata.get("lo"), f.metadata.get("hi")
    if v is None or isinstance(v, str) or (lo is None and hi is None):
        return v
    if f.metadata.get("rule") == "joint_angles":
        return v
    unit = f.metadata.get("unit", "")
    unit = f" {unit}" if unit else ""
    if isinstance(v, tuple):  # vectors and polygons: each element's magnitude
        flat = [abs(x) for p in v for x in (p if isinstance(p, tuple) else (p,))]
        if hi is not None and max(flat) > hi:
            raise ConfigError(key, _plain(v), f"each entry must be within +-{hi:g}{unit}")
        return v
    if lo is not None and v < lo:
        raise ConfigError(key, v, f"must be >= {lo:g}{unit} (plausible range {lo:g} to {hi:g})")
    if hi is not None and v > hi:
        span = f"plausible range {lo:g} to {hi:g}" if lo is not None else "plausibility bound"
        raise ConfigError(key, v, f"must be <= {hi:g}{unit} ({span})")
    return v


def _plain(v: Any) -> Any:
    return [_plain(x) for x in v] if isinstance(v, tuple) else v


def _check_value(key: str, f: dataclasses.Field, v: Any) -> Any:
    return _bounded(key, f, _check_rule(key, f, v))


def _check_rule(key: str, f: dataclasses.Field, v: Any) -> Any:
    rule = f.metadata.get("rule")
    if rule in ("positive", "nonneg", "fraction01", "fraction_open") and v is None:
        if f.default is None:
            return None
    if rule == "positive":
        x = _check_number(key, v)
        if x <= 0:
            raise ConfigError(key, v, "must be > 0")
        return x
    if rule == "number":
        return _check_number(key, v)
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
    if rule == "path":
        if v is None:
            return None
        if not isinstance(v, str) or not v.strip():
            raise ConfigError(key, v, "must be a file path (a string) or null")
        return v.strip()
    if rule == "name":
        if v is None:
            return None
        if not isinstance(v, str) or not v.strip() or not re.fullmatch(r"[\w.\-/]+", v.strip()):
            raise ConfigError(key, v, "must be a link or frame name (letters, digits, _ . - /)")
        return v.strip()
    if rule == "joint_angles":
        items = v.items() if isinstance(v, dict) else v
        if not isinstance(v, (dict, list, tuple)):
            raise ConfigError(key, v, "must be a mapping of joint names to angles (rad)")
        out = []
        for item in items:
            if not isinstance(item, (list, tuple)) or len(item) != 2:
                raise ConfigError(key, v, "must be a mapping of joint names to angles (rad)")
            name, angle = item
            if not isinstance(name, str) or not re.fullmatch(r"[\w.\-/]+", name):
                raise ConfigError(f"{key}.{name}", angle, "must be a joint name")
            x = _check_number(f"{key}.{name}", angle)
            if abs(x) > f.metadata["hi"]:
                hi = f.metadata["hi"]
                raise ConfigError(f"{key}.{name}", angle, f"must be within +-{hi} rad")
            out.append((name, x))
        return tuple(sorted(out))
    if rule == "schema":
        if v != SCHEMA_VERSION or isinstance(v, bool):
            raise ConfigError(
                key, v, f"this antislip reads config schema {SCHEMA_VERSION} (and files without it)"
            )
        return v
    if rule == "choice":
        if v not in f.metadata["choices"]:
            raise ConfigError(key, v, "must be one of " + " | ".join(f.metadata["choices"]))
        return v
    if rule == "bool":
        if not isinstance(v, bool):
            raise ConfigError(key, v, "must be true or false")
        return v
    if rule == "bool_auto":
        if not (isinstance(v, bool) or v == "auto"):
            raise ConfigError(key, v, "must be true, false or auto")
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
    if parts[:-1] == ["robot", "posture"]:  # a mapping of the description's joints
        node[parts[-1]] = value
        return
    if parts[-1] not in node:
        if key in _MOVED:
            raise ConfigError(key, value, f"moved to {_MOVED[key]}")
        raise ConfigError(key, value, "unknown key")
    node[parts[-1]] = value


def config_to_dict(cfg: Any) -> Any:
    """Plain nested dict (YAML-ready) of a config dataclass."""
    if is_dataclass(cfg):
        return {
            f.name: (
                dict(getattr(cfg, f.name))
                if f.metadata.get("rule") == "joint_angles"
                else config_to_dict(getattr(cfg, f.name))
            )
            for f in fields(cfg)
        }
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


def _check_description(r: RobotConfig) -> None:
    """A robot description loads, with its feet, legs and posture (one line if not); without
    one, ``robot.feet`` and ``robot.posture`` have nothing to name."""
    if r.description is None:
        for side in ("left", "right"):
            if getattr(r.feet, side) is not None:
                raise ConfigError(
                    f"robot.feet.{side}", getattr(r.feet, side), "needs robot.description"
                )
        if r.posture:
            name, v = r.posture[0]
            raise ConfigError(f"robot.posture.{name}", v, "needs robot.description")
        return
    from .robot_model import robot_parameters  # pinocchio only with a description

    robot_parameters(r)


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
    sim = cfg.sim
    if sim.control == "wbc" and sim.actuation_used != "torque":
        raise ConfigError(
            "sim.actuation",
            sim.actuation,
            "must be torque (or auto) with sim.control wbc: the whole-body controller commands "
            "joint torques",
        )
    if sim.control != "wbc" and sim.actuation_used == "torque":
        raise ConfigError(
            "sim.actuation",
            sim.actuation,
            f"must be position (or auto) with sim.control {sim.control}: it commands servo "
            "targets (torque actuation is for sim.control wbc)",
        )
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
    ratio = p.q_e / p.r
    if not 1.0 <= ratio <= 1e16:
        raise ConfigError(
            "planner.r",
            p.r,
            f"planner.q_e / planner.r = {ratio:.3g} must be within 1 to 1e16 (the preview "
            "controller tracks the ZMP from about 1e4; its Riccati equation fails past 1e30)",
        )
    if cfg.gait.cycle != "min":
        check_walk_size(cfg, cfg.gait.cycle)
    else:
        check_walk_size(cfg, 0.5 * cfg.robot.com_height)  # a lower estimate of the minimum
    if cfg.gait.cycle != "min" and cfg.gait.cycle * (1 - cfg.gait.double_support_ratio) < 10 * p.dt:
        raise ConfigError("gait.cycle", cfg.gait.cycle, "single support must last >= 10 samples")
    if r.sole.polygon is None and (r.sole.length <= 0 or r.sole.width <= 0):
        raise ConfigError("robot.sole", r.sole, "needs a length and width")
    ga = cfg.gait
    if ga.step_length == 0 and ga.turn_per_step == 0:
        raise ConfigError(
            "gait.step_length", 0.0, "must be > 0 unless gait.turn_per_step turns in place"
        )
    if ga.turn_per_step != 0 and r.description is not None:
        raise ConfigError(
            "gait.turn_per_step",
            ga.turn_per_step,
            "turning needs the Table 1 robot for now (a described robot's leg IK and link "
            "motions take no trunk or foot yaw yet); set it to 0 with robot.description",
        )
    if p.yaw_strategy != "swing_shaping" and not r.waist_yaw:
        raise ConfigError(
            "planner.yaw_strategy",
            p.yaw_strategy,
            "needs an upper body that can turn: set robot.waist_yaw: true",
        )
    if r.waist.upper_body_inertia is not None and r.description is None:
        raise ConfigError(
            "robot.waist.upper_body_inertia",
            r.waist.upper_body_inertia,
            "is derived for a described robot; the Table 1 robot's is upper_body_fraction of "
            "robot.segments.trunk_inertia",
        )
    if r.waist.joint is not None and r.description is None:
        raise ConfigError(
            "robot.waist.joint", r.waist.joint, "names a joint of robot.description (set one)"
        )
    if r.waist_yaw and ga.turn_per_step != 0:
        raise ConfigError(
            "robot.waist_yaw", True, "is for straight walks for now (set gait.turn_per_step: 0)"
        )
    lo_w, hi_w = r.waist.position_limit_rad
    if not lo_w < 0.0 < hi_w:
        raise ConfigError(
            "robot.waist.position_limit_rad", list(r.waist.position_limit_rad), "must contain 0"
        )
    if ga.turn_per_step != 0 and cfg.sim.step_adjustment is True:
        raise ConfigError(
            "sim.step_adjustment",
            True,
            "replanning supports straight walks only; set it false with gait.turn_per_step",
        )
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
            f"must equal planner.dt = {p.dt:g} s (one plan sample per step: set both)",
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
        text = read_text_file(path, "--config")
        try:
            loaded = read_yaml(text)
        except DuplicateKeyError as exc:
            raise exc.as_config_error(str(path)) from None
        except yaml.YAMLError as exc:
            line = getattr(getattr(exc, "problem_mark", None), "line", None)
            where = f" (line {line + 1})" if line is not None else ""
            raise ConfigError("--config", str(path), f"is not valid YAML{where}") from None
        if loaded is not None:
            if not isinstance(loaded, dict):
                raise ConfigError("--config", str(path), "must hold a mapping at the top level")
            data = loaded
    user_keys = {**_dotted(data), **(overrides or {})}
    cfg = _build(Config, data, "")
    desc_value = cfg.robot.description
    if path is not None and desc_value is not None and not desc_value.startswith("package://"):
        # a file path is relative to the config file; package:// stays portable
        from .robot_model import resolve_path

        desc = str(resolve_path(cfg.robot.description, Path(path).resolve().parent))
        cfg = replace(cfg, robot=replace(cfg.robot, description=desc))
    if overrides:
        # Overrides of unset (None) optional values must still be accepted: apply on the
        # unresolved dict so presets are filled after the user's choices.
        d = config_to_dict(cfg)
        for key, value in overrides.items():
            _set_dotted(d, key, value)
        cfg = _build(Config, d, "")
    return _finish(cfg, user_keys=user_keys)


def _dotted(data: Any, prefix: str = "") -> dict[str, Any]:
    """A nested mapping's leaves by dotted key."""
    if not isinstance(data, dict):
        return {prefix[:-1]: data} if prefix else {}
    return {k: v for name, d in data.items() for k, v in _dotted(d, f"{prefix}{name}.").items()}


#: What a robot description determines (the three-mass model and the leg geometry).
DERIVED_FROM_DESCRIPTION = ("robot.mass.", "robot.com_height", "robot.geometry.")
#: ... and with ``robot.waist_yaw`` the waist's limits and upper body (not ``robot.waist.joint``).
DERIVED_WAIST = tuple(
    f"robot.waist.{k}"
    for k in ("position_limit_rad", "torque_limit_nm", "velocity_limit_rad_s",
              "upper_body_fraction", "upper_body_inertia")
)  # fmt: skip


def _from_description(cfg: Config, user_keys) -> Config:
    """With ``robot.description``: the masses, the pendulum height, the leg geometry and (unless
    given) the sole polygon from :func:`antislip.robot_model.robot_parameters`; setting one of
    those by hand as well is refused by name."""
    if cfg.robot.description is None:
        return cfg
    from .robot_model import robot_parameters

    p = robot_parameters(cfg.robot)
    r = cfg.robot
    mass = MassConfig(
        trunk=p.trunk_mass_kg, thigh=p.thigh_mass_kg, shank_foot=p.shank_foot_mass_kg
    )
    geometry = GeometryConfig(
        thigh_length=p.thigh_length_m,
        shank_length=p.shank_length_m,
        ankle_height=p.ankle_height_m,
        hip_width=p.hip_width_m,
        hip_height=p.hip_height_m,
    )
    sole = r.sole if r.sole.polygon is not None else replace(r.sole, polygon=p.sole_polygon_m)
    waist, prefixes = r.waist, DERIVED_FROM_DESCRIPTION
    if r.waist_yaw:
        w = p.waist
        if w is None:
            raise ConfigError(
                "robot.waist_yaw",
                True,
                "robot.description has no waist yaw joint (a revolute joint on the base about "
                "the vertical); set robot.waist.joint or robot.waist_yaw: false",
            )
        if w.joint in dict(r.posture):
            raise ConfigError(
                f"robot.posture.{w.joint}",
                dict(r.posture)[w.joint],
                "is the waist yaw joint, which robot.waist_yaw plans (leave it out)",
            )
        waist = WaistConfig(
            joint=w.joint,
            position_limit_rad=w.position_limit_rad,
            torque_limit_nm=w.torque_limit_nm,
            velocity_limit_rad_s=w.velocity_limit_rad_s,
            upper_body_fraction=w.upper_body_mass_kg / p.trunk_mass_kg,
            upper_body_inertia=w.upper_body_yaw_inertia_kgm2,
        )
        prefixes = prefixes + DERIVED_WAIST
    out = replace(
        cfg,
        robot=replace(
            r, mass=mass, geometry=geometry, com_height=p.com_height_m, sole=sole, waist=waist
        ),
    )
    derived = _dotted(config_to_dict(out))
    for key, value in dict(user_keys).items():  # a written-out config reads back unchanged
        if key.startswith(prefixes) and not _same_value(value, derived.get(key, math.nan)):
            raise ConfigError(
                key, value, "is derived from robot.description (`antislip robot` prints it)"
            )
    return out


def _same_value(a: Any, b: Any) -> bool:
    """A number, or a list of numbers, equal to the derived one to 1e-12."""
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_same_value(x, y) for x, y in zip(a, b))
    return _is_number(a) and _is_number(b) and math.isclose(a, b, rel_tol=1e-12)


def _finish(cfg: Config, user_keys: dict[str, Any] | None = None) -> Config:
    """The one finishing step of :func:`load_config` and :meth:`Config.with_overrides`: a robot
    description's derived values, the cross-key rules, then the segments derived from the
    preset and the geometry."""
    _check_description(cfg.robot)
    cfg = _from_description(cfg, user_keys or {})
    _check_consistency(cfg)
    forced = STRATEGY_SWING.get(cfg.planner.yaw_strategy)  # the strategy's own swing
    if forced is not None and cfg.gait.swing_x != forced:
        cfg = replace(cfg, gait=replace(cfg.gait, swing_x=forced))
    return replace(cfg, robot=_resolve_segments(cfg.robot))


#: The swing each ``planner.yaw_strategy`` plans with (``swing_shaping``: ``gait.swing_x``):
#: counter-rotation is the classical method with the quartic swing, ``both`` shapes the swing.
STRATEGY_SWING = {"counter_rotation": "quartic", "both": "friction"}


def walk_seconds(cfg: Config, cycle: float) -> dict[str, float]:
    """The planned walk's duration, s, by part (standing, the first shift, the strides, the
    final double support and standing) at step cycle ``cycle``: what sizes a plan's arrays."""
    p, g = cfg.planner, cfg.gait
    swings = g.steps + 1 if g.closing_step else g.steps
    return {
        "planner.t_stand": p.t_stand + p.preview_horizon,
        "planner.t_start_shift": p.t_start_shift,
        "gait.steps": swings * cycle,
        "planner.t_final_ds": p.t_final_ds,
        "planner.t_end_stand": p.t_end_stand,
    }


def check_walk_size(cfg: Config, cycle: float) -> None:
    """Refuse a walk longer than :data:`WALK_SECONDS_MAX` before anything is allocated; the
    error names the part that dominates (usually ``gait.steps``) and what fits."""
    parts = walk_seconds(cfg, cycle)
    total = sum(parts.values())
    if total <= WALK_SECONDS_MAX:
        return
    key = max(parts, key=parts.get)
    samples = total / cfg.planner.dt
    gib = samples * PLAN_BYTES_PER_SAMPLE / 2**30
    room = WALK_SECONDS_MAX - (total - parts["gait.steps"])
    fits = max(int(room / cycle) - (1 if cfg.gait.closing_step else 0), 0)
    value = cfg.gait.steps if key == "gait.steps" else getattr(cfg.planner, key.split(".")[1])
    raise ConfigError(
        key,
        value,
        f"the walk would last {total:.4g} s ({samples:.3g} samples, {gib:.3g} GiB to plan), over "
        f"the {WALK_SECONDS_MAX:g} s limit; at a {cycle:.4g} s cycle {fits} strides fit",
    )


def parse_set_option(item: str) -> tuple[str, Any]:
    """Parse one ``--set KEY=VALUE`` (VALUE read as YAML: numbers, true/false, lists)."""
    if "=" not in item:
        raise ConfigError("--set", item, "must look like KEY=VALUE")
    key, raw = item.split("=", 1)
    try:
        value = read_yaml(raw) if raw.strip() else None
    except DuplicateKeyError as exc:
        exc.key = f"{key.strip()}.{exc.key}"
        raise exc.as_config_error(raw) from None
    except yaml.YAMLError:
        value = raw
    if isinstance(value, str):
        try:  # nan / inf become floats, which the rules then reject as not finite
            value = float(value)
        except ValueError:
            pass
    return key.strip(), value
