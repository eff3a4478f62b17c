"""The multibody robot as a MuJoCo model, built in code from a :class:`~antislip.config.Config`.

A config with ``robot.description`` gets the robot of that URDF instead
(:mod:`antislip.sim.described`), with the same names for what the rest of the simulator reads
(``trunk``, ``root``, ``{side}_foot``, ``{side}_ankle``, ``imu``, ``{joint}_servo``, the
sensors) and the joints the plan does not move held by the keyframe ``posture``
(:func:`posture_qpos`, :func:`posture_ctrl`). The rest of this docstring is the Table 1 robot.

One source of masses and lengths: every number comes from ``cfg.robot`` (Table 1 masses, the
leg geometry and the resolved ``segments``) and ``cfg.sim`` (servo, joint and pad settings).

Kinematic tree (world x forward, y left, z up; angles in radians)::

    world ─ floor plane (friction ground.mu_static, or the ``mu`` override)
      └ trunk            free joint ``root``; frame origin = pelvis (midpoint of the hip joints)
          ├ site imu     0.3 m above the pelvis: framequat / gyro / accelerometer sensors
          │              (+ sensor trunk_pos: the trunk frame origin)
          ├ upper_body   only with ``robot.waist_yaw``: at the trunk frame's origin, hinge
          │              ``waist_yaw`` (z, range robot.waist.position_limit_rad), servo
          │              ``waist_yaw_servo`` (force limit robot.waist.torque_limit_nm), sensor
          │              ``waist_yaw_q``; f = robot.waist.upper_body_fraction of the trunk's
          │              mass and inertia at the trunk's mass centre, the trunk (pelvis) body
          │              the rest. The IMU stays on the pelvis.
          └ {side}_thigh at (0, ±hip_width/2, 0): hinges {side}_hip_yaw (z), _hip_roll (x),
              │          _hip_pitch (y), in this order: R = Rz·Rx·Ry as kinematics.leg_fk
              └ {side}_shank at (0, 0, −thigh_length): hinge {side}_knee (y)
                  └ {side}_foot at (0, 0, −shank_length): {side}_ankle_pitch (y), _ankle_roll (x)
                      ├ site {side}_ankle (ankle centre): force + torque sensors (6-axis F/T);
                      │   framepos/framequat of the site and the foot subtree's mass centre
                      ├ visual sole box (no collision)
                      └ 5 x 5 sprung sole pads (antislip.sim.contact) on the sole plane,
                        z = −ankle_height in the foot frame

MuJoCo applies the joints of one body in order, each about its axis rotated by the previous
ones, so the thigh orientation is R_pelvis·Rz(q_yaw)·Rx(q_roll)·Ry(q_pitch), the convention of
:func:`antislip.kinematics.leg_fk` (checked in ``tests/test_model.py``).

Every link carries an explicit inertial (mass, mass centre, principal moments along the link
axes), so the visual geoms add no mass; only the pads (0.002 kg each) add mass to Table 1.

Sensors also give the joint angles (``{joint}_q``), so one copy of ``sensordata`` per step
records everything but the contacts.

Servos: one actuator per joint with force

    τ = clip(kp·(u − q) − kv·q̇, −τ_max, τ_max),

i.e. MuJoCo's position actuator with damping ``kv`` (gain kp, bias [0, −kp, −kv]) whose force
saturates at the joint's ``robot.actuators.torque_limit_nm`` (``forcerange``). The velocity
limit is applied by :class:`antislip.sim.plant.Plant` step by step (above it the motor can only
brake). Each hinge is limited to ``robot.actuators.position_limit_rad`` (a joint-limit
constraint). :mod:`antislip.sim.controllers` feeds ``u = q_ref + (kv/kp)·q̇_ref + τ_ff/kp``,
which gives τ = kp(q_ref − q) + kv(q̇_ref − q̇) + τ_ff below the saturation.
"""

from __future__ import annotations

from pathlib import Path

import mujoco
import numpy as np

from ..config import Config
from ..errors import ConfigError
from ..io import atomic_write
from ..kinematics import JOINT_NAMES, LEG_JOINTS
from . import contact

__all__ = [
    "build_spec",
    "configure_world",
    "leg_limits",
    "posture_qpos",
    "posture_ctrl",
    "build_model",
    "add_drive",
    "add_motor",
    "is_torque_drive",
    "write_mjcf",
    "SIDES",
    "IMU_HEIGHT",
    "WAIST_JOINT",
    "UPPER_BODY",
    "add_upper_body",
    "has_waist",
    "trunk_body_name",
    "foot_body_name",
    "sensor_name",
]

SIDES = ("left", "right")
IMU_HEIGHT = 0.3  # [m] IMU site above the pelvis (in the chest)
_AXES = {"z": (0.0, 0.0, 1.0), "x": (1.0, 0.0, 0.0), "y": (0.0, 1.0, 0.0)}
_JOINT_AXIS = dict(zip(LEG_JOINTS, ("z", "x", "y", "y", "y", "x"), strict=True))
WAIST_JOINT = "waist_yaw"  # the hinge of ``robot.waist_yaw`` (its servo ``waist_yaw_servo``)
UPPER_BODY = "upper_body"
_SOLE_THICKNESS = 0.01  # [m] visual sole box
_VIS_ALPHA = 1.0


def has_waist(model: mujoco.MjModel) -> bool:
    """True when the model has the waist yaw joint of ``robot.waist_yaw``."""
    return mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, WAIST_JOINT) >= 0


def trunk_body_name() -> str:
    """Name of the floating trunk body."""
    return "trunk"


def foot_body_name(side: str) -> str:
    """Name of a foot body, ``side`` 'left' or 'right'."""
    return f"{side}_foot"


def sensor_name(kind: str, side: str | None = None) -> str:
    """Sensor names: ``imu_quat``, ``imu_gyro``, ``imu_acc``; ``{side}_ankle_force``,
    ``_torque`` (the F/T sensor, site frame), ``_pos``, ``_quat`` (the ankle site's pose).
    Also ``trunk_pos``, ``{side}_foot_com`` (foot subtree mass centre) and ``{joint}_q``."""
    return f"imu_{kind}" if side is None else f"{side}_ankle_{kind}"


def _add_sensor(
    spec: mujoco.MjSpec, name: str, stype: mujoco.mjtSensor, objtype: mujoco.mjtObj, objname: str
) -> None:
    s = spec.add_sensor()
    s.name = name
    s.type = stype
    s.objtype = objtype
    s.objname = objname


def _visual(geom: mujoco.MjsGeom, rgba: tuple[float, float, float, float]) -> None:
    geom.contype = 0
    geom.conaffinity = 0
    geom.group = 1
    geom.rgba = list(rgba)
    geom.density = 0.0


def _inertial(body: mujoco.MjsBody, mass: float, com, inertia) -> None:
    body.explicitinertial = True
    body.mass = float(mass)
    body.ipos = [float(v) for v in com]
    body.inertia = [float(v) for v in inertia]


def _add_joint(body: mujoco.MjsBody, name: str, axis: str, cfg: Config, joint: str) -> None:
    j = body.add_joint()
    j.name = name
    j.type = mujoco.mjtJoint.mjJNT_HINGE
    j.axis = list(_AXES[axis])
    j.armature = cfg.sim.armature
    j.damping = [cfg.sim.joint_damping, 0.0, 0.0]  # MjSpec: [damping, polycoef...]
    j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    j.range = list(getattr(cfg.robot.actuators.position_limit_rad, joint))


def configure_world(spec: mujoco.MjSpec, cfg: Config, mu: float) -> None:
    """What every simulated robot shares: the contact options of :mod:`.contact`, gravity
    ``planner.gravity``, offscreen rendering settings and a light, and the floor (friction
    ``mu``)."""
    contact.configure_contact_options(spec, timestep=cfg.sim.timestep)
    spec.option.gravity = [0.0, 0.0, -cfg.planner.gravity]
    # Visual settings for offscreen rendering: no shadows, no reflections.
    vis = spec.visual
    vis.global_.offwidth = 1280
    vis.global_.offheight = 720
    vis.quality.shadowsize = 0
    vis.headlight.ambient = [0.4, 0.4, 0.4]
    vis.headlight.diffuse = [0.6, 0.6, 0.6]
    light = spec.worldbody.add_light()
    light.name = "top"
    light.pos = [0.0, 0.0, 4.0]
    light.dir = [0.0, 0.0, -1.0]
    light.castshadow = False
    light.mode = mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM
    floor = contact.add_floor(spec, mu)
    floor.rgba = [0.75, 0.78, 0.8, 1.0]


def leg_limits(cfg: Config) -> tuple[np.ndarray, np.ndarray]:
    """(12,) torque (N·m) and speed (rad/s) limits of the leg joints, left leg then right, hip
    first: ``robot.actuators``, or a described robot's ``<limit effort velocity>``."""
    if cfg.robot.description is None:
        a = cfg.robot.actuators
        return (
            np.array(a.per_joint("torque_limit_nm"), dtype=float),
            np.array(a.per_joint("velocity_limit_rad_s"), dtype=float),
        )
    from ..robot_model import robot_parameters

    p = robot_parameters(cfg.robot)
    return (
        np.array(p.torque_limit_nm["left"] + p.torque_limit_nm["right"], dtype=float),
        np.array(p.velocity_limit_rad_s["left"] + p.velocity_limit_rad_s["right"], dtype=float),
    )


def add_servo(spec: mujoco.MjSpec, joint: str, kp: float, kv: float, tau_max: float) -> None:
    """The servo ``{joint}_servo`` of the module docstring (force limit ``tau_max``)."""
    a = spec.add_actuator()
    a.name = f"{joint}_servo"
    a.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    a.forcerange = [-float(tau_max), float(tau_max)]
    a.target = joint
    a.trntype = mujoco.mjtTrn.mjTRN_JOINT
    a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    a.biastype = mujoco.mjtBias.mjBIAS_AFFINE
    gp = np.zeros(len(a.gainprm))
    gp[0] = kp
    bp = np.zeros(len(a.biasprm))
    bp[1], bp[2] = -kp, -kv
    a.gainprm = gp.tolist()
    a.biasprm = bp.tolist()


def add_motor(spec: mujoco.MjSpec, joint: str, tau_max: float) -> None:
    """The torque drive ``{joint}_servo`` of ``sim.actuation: torque``: MuJoCo's ``motor``
    (force = ctrl, no bias), control and force limited to ±``tau_max`` (the drive's effort;
    the torque–speed limit is the plant's, :class:`antislip.sim.plant.Plant`)."""
    a = spec.add_actuator()
    a.name = f"{joint}_servo"
    a.target = joint
    a.trntype = mujoco.mjtTrn.mjTRN_JOINT
    a.gaintype = mujoco.mjtGain.mjGAIN_FIXED
    a.biastype = mujoco.mjtBias.mjBIAS_NONE
    gp = np.zeros(len(a.gainprm))
    gp[0] = 1.0
    a.gainprm = gp.tolist()
    a.biasprm = np.zeros(len(a.biasprm)).tolist()
    for lim in ("ctrl", "force"):
        setattr(a, f"{lim}limited", mujoco.mjtLimited.mjLIMITED_TRUE)
        setattr(a, f"{lim}range", [-float(tau_max), float(tau_max)])


def add_drive(spec: mujoco.MjSpec, joint: str, cfg: Config, tau_max: float) -> None:
    """A leg's or the waist's drive: a torque motor (:func:`add_motor`) with ``sim.actuation``
    torque, else the position servo (:func:`add_servo`) of ``sim.kp``, ``sim.kv``."""
    if cfg.sim.actuation_used == "torque":
        add_motor(spec, joint, tau_max)
    else:
        add_servo(spec, joint, cfg.sim.kp, cfg.sim.kv, tau_max)


def is_torque_drive(model: mujoco.MjModel, actuator: int) -> bool:
    """True when actuator ``actuator`` is a torque motor (:func:`add_motor`)."""
    return int(model.actuator_biastype[actuator]) == int(mujoco.mjtBias.mjBIAS_NONE)


def add_trunk_sensors(spec: mujoco.MjSpec, trunk: mujoco.MjsBody) -> None:
    """The chest IMU (site ``imu`` ``IMU_HEIGHT`` above the trunk frame's origin: orientation,
    gyro, accelerometer) and the ground-truth read-outs ``trunk_pos``, ``trunk_linvel``."""
    imu = trunk.add_site()
    imu.name = "imu"
    imu.pos = [0.0, 0.0, IMU_HEIGHT]
    imu.size = [0.01, 0.0, 0.0]
    for kind, stype in (
        ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
        ("gyro", mujoco.mjtSensor.mjSENS_GYRO),
        ("acc", mujoco.mjtSensor.mjSENS_ACCELEROMETER),
    ):
        _add_sensor(spec, sensor_name(kind), stype, mujoco.mjtObj.mjOBJ_SITE, "imu")
    # Ground-truth read-outs for the recorder and sim.state = ground_truth (one sensordata copy
    # per step); no controller reads them otherwise.
    for name, stype in (
        ("trunk_pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),
        ("trunk_linvel", mujoco.mjtSensor.mjSENS_FRAMELINVEL),
    ):
        _add_sensor(spec, name, stype, mujoco.mjtObj.mjOBJ_XBODY, trunk.name)


def add_foot_sensors(spec: mujoco.MjSpec, foot: mujoco.MjsBody, side: str, quat=None) -> None:
    """The ankle site ``{side}_ankle`` (at the foot frame's origin, turned by ``quat`` wxyz)
    with its 6-axis F/T sensor and pose read-outs, and the foot subtree's mass centre."""
    site = foot.add_site()
    site.name = f"{side}_ankle"
    site.size = [0.015, 0.0, 0.0]
    if quat is not None:
        site.quat = [float(v) for v in quat]
    for kind, stype in (
        ("force", mujoco.mjtSensor.mjSENS_FORCE),
        ("torque", mujoco.mjtSensor.mjSENS_TORQUE),
        ("pos", mujoco.mjtSensor.mjSENS_FRAMEPOS),
        ("quat", mujoco.mjtSensor.mjSENS_FRAMEQUAT),
    ):
        _add_sensor(spec, sensor_name(kind, side), stype, mujoco.mjtObj.mjOBJ_SITE, site.name)
    _add_sensor(
        spec,
        f"{side}_foot_com",
        mujoco.mjtSensor.mjSENS_SUBTREECOM,
        mujoco.mjtObj.mjOBJ_BODY,
        foot.name,
    )


def add_joint_sensors(spec: mujoco.MjSpec, joints) -> None:
    """``{joint}_q``: the encoder of each joint."""
    for name in joints:
        _add_sensor(
            spec, f"{name}_q", mujoco.mjtSensor.mjSENS_JOINTPOS, mujoco.mjtObj.mjOBJ_JOINT, name
        )


def posture_qpos(model: mujoco.MjModel) -> np.ndarray:
    """The configuration of the joints the plan does not move: the keyframe ``posture`` (a
    described robot's ``robot.posture``), else ``qpos0``."""
    k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "posture")
    return model.key_qpos[k].copy() if k >= 0 else model.qpos0.copy()


def posture_ctrl(model: mujoco.MjModel) -> np.ndarray:
    """The servo targets that hold :func:`posture_qpos` (zeros without the keyframe)."""
    k = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_KEY, "posture")
    return model.key_ctrl[k].copy() if k >= 0 else np.zeros(model.nu)


def build_spec(cfg: Config, *, mu: float | None = None) -> mujoco.MjSpec:
    """The robot and floor as an editable :class:`mujoco.MjSpec`.

    Args:
        cfg: resolved configuration (``load_config``); masses, geometry and segments from
            ``cfg.robot``, servo / joint / pad settings from ``cfg.sim``.
        mu: floor and pad friction coefficient (-); default ``cfg.ground.mu_static``.

    Returns:
        The spec; the trunk stands at the nominal hip height (0, 0, hip_height) with all joints
        at zero (straight legs; set the initial state on ``MjData``).

    Raises:
        ConfigError: a polygonal sole (the pads cover rectangles only) or ``mu`` < 0.
    """
    if cfg.robot.description is not None:
        from .described import build_described_spec

        return build_described_spec(cfg, mu=mu)
    r, geo, seg, sim = cfg.robot, cfg.robot.geometry, cfg.robot.segments, cfg.sim
    mu = cfg.ground.mu_static if mu is None else float(mu)
    if not mu >= 0.0:
        raise ConfigError("mu", mu, "must be >= 0")
    if r.sole.polygon is not None:
        raise ConfigError(
            "robot.sole.polygon", r.sole.polygon, "the simulator supports rectangular soles only"
        )
    spec = mujoco.MjSpec()
    spec.modelname = "antislip_humanoid"
    spec.compiler.degree = False  # <compiler angle="radian"/>
    spec.compiler.autolimits = True
    configure_world(spec, cfg, mu)

    # ---------------------------------------------------------------- trunk
    trunk = spec.worldbody.add_body()
    trunk.name = trunk_body_name()
    trunk.pos = [0.0, 0.0, geo.hip_height]
    fj = trunk.add_freejoint()
    fj.name = "root"
    if r.waist_yaw:  # the pelvis keeps (1 − f) of the trunk, the upper body f
        f_u = r.waist.upper_body_fraction
        _inertial(
            trunk,
            (1.0 - f_u) * r.mass.trunk,
            seg.trunk_com,
            [(1.0 - f_u) * v for v in seg.trunk_inertia],
        )
    else:
        _inertial(trunk, r.mass.trunk, seg.trunk_com, seg.trunk_inertia)
    g = trunk.add_geom()
    g.name = "trunk_visual"
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.size = [0.1, 0.14, 0.2]
    g.pos = [0.0, 0.0, 0.22]
    _visual(g, (0.55, 0.6, 0.7, _VIS_ALPHA))
    g = trunk.add_geom()
    g.name = "pelvis_visual"
    g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
    g.fromto = [0.0, geo.hip_width / 2, 0.0, 0.0, -geo.hip_width / 2, 0.0]
    g.size = [0.05, 0.0, 0.0]
    _visual(g, (0.55, 0.6, 0.7, _VIS_ALPHA))
    add_trunk_sensors(spec, trunk)
    if r.waist_yaw:
        add_upper_body(spec, trunk, cfg)

    # ---------------------------------------------------------------- legs
    m_foot = r.mass.shank_foot * seg.foot_mass_fraction
    m_shank = r.mass.shank_foot - m_foot
    foot_load_n = r.m_total * cfg.planner.gravity  # pads compress `deflection` under the weight
    for side, sign in zip(SIDES, (1.0, -1.0), strict=True):
        thigh = trunk.add_body()
        thigh.name = f"{side}_thigh"
        thigh.pos = [0.0, sign * geo.hip_width / 2, 0.0]
        for jn in LEG_JOINTS[:3]:
            _add_joint(thigh, f"{side}_{jn}", _JOINT_AXIS[jn], cfg, jn)
        _inertial(
            thigh,
            r.mass.thigh,
            (0.0, 0.0, -seg.thigh_com_fraction * geo.thigh_length),
            seg.thigh_inertia,
        )
        g = thigh.add_geom()
        g.name = f"{side}_thigh_visual"
        g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        g.fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -geo.thigh_length]
        g.size = [0.045, 0.0, 0.0]
        _visual(g, (0.8, 0.5, 0.3, _VIS_ALPHA))

        shank = thigh.add_body()
        shank.name = f"{side}_shank"
        shank.pos = [0.0, 0.0, -geo.thigh_length]
        _add_joint(shank, f"{side}_knee", "y", cfg, "knee")
        _inertial(
            shank,
            m_shank,
            (0.0, 0.0, -seg.shank_com_fraction * geo.shank_length),
            seg.shank_inertia,
        )
        g = shank.add_geom()
        g.name = f"{side}_shank_visual"
        g.type = mujoco.mjtGeom.mjGEOM_CAPSULE
        g.fromto = [0.0, 0.0, 0.0, 0.0, 0.0, -geo.shank_length]
        g.size = [0.04, 0.0, 0.0]
        _visual(g, (0.8, 0.6, 0.4, _VIS_ALPHA))

        foot = shank.add_body()
        foot.name = foot_body_name(side)
        foot.pos = [0.0, 0.0, -geo.shank_length]
        for jn in LEG_JOINTS[4:]:
            _add_joint(foot, f"{side}_{jn}", _JOINT_AXIS[jn], cfg, jn)
        _inertial(foot, m_foot, seg.foot_com, seg.foot_inertia)
        g = foot.add_geom()
        g.name = f"{side}_sole_visual"
        g.type = mujoco.mjtGeom.mjGEOM_BOX
        g.size = [r.sole.length / 2, r.sole.width / 2, _SOLE_THICKNESS / 2]
        g.pos = [0.0, 0.0, -geo.ankle_height + _SOLE_THICKNESS / 2 + contact.DEFAULT_PAD_RADIUS]
        _visual(g, (0.3, 0.3, 0.35, _VIS_ALPHA))
        add_foot_sensors(spec, foot, side)
        contact.add_sole_pads(
            spec,
            foot,
            sole_length=r.sole.length,
            sole_width=r.sole.width,
            sole_z=-geo.ankle_height,
            foot_load_n=foot_load_n,
            mu=mu,
            nx=sim.pads_nx,
            ny=sim.pads_ny,
            prefix=f"{side}_",
        )

    # ---------------------------------------------------------------- servos
    add_joint_sensors(spec, JOINT_NAMES)
    tau_max, _ = leg_limits(cfg)
    for name, t_max in zip(JOINT_NAMES, tau_max, strict=True):
        add_drive(spec, name, cfg, t_max)
    if r.waist_yaw:  # after the legs: the leg servos keep their actuator ids
        add_joint_sensors(spec, (WAIST_JOINT,))
        add_drive(spec, WAIST_JOINT, cfg, r.waist.torque_limit_nm)
    return spec


def add_upper_body(spec: mujoco.MjSpec, trunk: mujoco.MjsBody, cfg: Config) -> mujoco.MjsBody:
    """The upper body of ``robot.waist_yaw`` (module docstring): body ``upper_body`` at the
    trunk frame's origin with the hinge ``waist_yaw`` about the pelvis's z axis (range
    ``robot.waist.position_limit_rad``, the leg joints' armature and damping), mass
    f·m_trunk at the trunk's mass centre, inertia f·I_trunk (f = ``upper_body_fraction``).
    With the pelvis's (1 − f) share at the same centre, the whole robot's mass, mass centre
    and (at φ = 0) inertia are the trunk's of the robot without the waist."""
    r, seg = cfg.robot, cfg.robot.segments
    f_u = r.waist.upper_body_fraction
    body = trunk.add_body()
    body.name = UPPER_BODY
    body.pos = [0.0, 0.0, 0.0]
    j = body.add_joint()
    j.name = WAIST_JOINT
    j.type = mujoco.mjtJoint.mjJNT_HINGE
    j.axis = list(_AXES["z"])
    j.armature = cfg.sim.armature
    j.damping = [cfg.sim.joint_damping, 0.0, 0.0]
    j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
    j.range = [float(v) for v in r.waist.position_limit_rad]
    _inertial(body, f_u * r.mass.trunk, seg.trunk_com, [f_u * v for v in seg.trunk_inertia])
    g = body.add_geom()
    g.name = "upper_body_visual"
    g.type = mujoco.mjtGeom.mjGEOM_BOX
    g.size = [0.09, 0.16, 0.1]
    g.pos = [0.0, 0.0, 0.32]
    _visual(g, (0.5, 0.55, 0.75, _VIS_ALPHA))
    return body


def build_model(cfg: Config, *, mu: float | None = None) -> mujoco.MjModel:
    """The compiled :class:`mujoco.MjModel` of :func:`build_spec` (same arguments)."""
    return build_spec(cfg, mu=mu).compile()


def write_mjcf(cfg: Config, path: str | Path, *, mu: float | None = None) -> Path:
    """Write the robot as MJCF XML (loadable by ``python -m mujoco.viewer --mjcf PATH``).

    The file is written to a temporary file in the same folder and renamed, so a failure never
    leaves a partial file. Returns the path.
    """
    spec = build_spec(cfg, mu=mu)
    spec.compile()  # to_xml needs a compiled spec
    xml = spec.to_xml()
    return atomic_write(path, lambda p: p.write_text(xml))
