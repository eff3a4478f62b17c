"""The simulated robot of a robot description (URDF), compiled by MuJoCo itself (``MjSpec``).

The planner reads the description with pinocchio (:mod:`antislip.robot_model`); the simulator
reads the same file with MuJoCo's URDF compiler, so both see the same links, joints, masses
and inertias (``tests/test_sim_described.py`` checks the totals, and the whole-body ZMP of
both against each other). What the URDF becomes:

- **Contacts:** every ``<collision>`` is dropped. Each foot touches the floor through the
  sprung pads of :mod:`antislip.sim.contact`, laid on the planner's sole polygon
  (:func:`antislip.sim.contact.polygon_pad_layout`) at the sole plane, ``ankle_height`` below
  the ankle; the feet's collision geometry already gave the planner that polygon.
- **Visuals:** STL and OBJ meshes are kept (no collision, no mass); a mesh MuJoCo cannot read
  (COLLADA ``.dae``, or a file that is missing) is left out, and :func:`build_described_spec`
  says how many in a warning.
- **Bodies:** fixed joints are kept as welded bodies (``fusestatic`` off), so every URDF link
  is a body of the same name. The base link becomes ``trunk`` with the free joint ``root``;
  each leg's last link (the child of the last leg joint) becomes ``{side}_foot``, carrying the
  ankle site ``{side}_ankle`` (the planner's ankle point, turned so that its frame is the
  world's in the walking posture), the F/T sensor and the pads. The chest IMU is a site
  ``IMU_HEIGHT`` above the base frame's origin, in the base link.
- **Servos:** every hinge has the servo of :mod:`antislip.sim.model` (gains ``sim.kp``,
  ``sim.kv``, force limit the URDF's ``effort``); the twelve leg joints come first, in the
  plan's order; with ``robot.waist_yaw`` the description's waist joint (``robot.waist.joint``)
  next, renamed ``waist_yaw`` (its axis flipped to +z where the URDF's points down) and played
  from ``plan.waist`` as the Table 1 robot's; then the others, which hold ``robot.posture``
  (0 where not given) through the keyframe ``posture``
  (:func:`antislip.sim.model.posture_qpos`). Joint ranges are the URDF's; armature and
  damping are ``sim.armature`` and ``sim.joint_damping`` on every hinge.

Frames: world x forward, y left, z up. SI units (MuJoCo reads URDF angles in radians).
"""

from __future__ import annotations

import math
import warnings
import xml.etree.ElementTree as ET
from pathlib import Path

import mujoco
import numpy as np

from ..config import Config
from ..errors import ConfigError
from . import contact
from .model import (
    SIDES,
    WAIST_JOINT,
    add_drive,
    add_foot_sensors,
    add_joint_sensors,
    add_servo,
    add_trunk_sensors,
    configure_world,
    foot_body_name,
    leg_limits,
    trunk_body_name,
)

__all__ = ["build_described_spec", "urdf_for_mujoco", "MESH_FORMATS"]

#: Visual mesh formats MuJoCo reads; others (COLLADA) are left out.
MESH_FORMATS = (".stl", ".obj", ".msh")

_KEY = "robot.description"


def urdf_for_mujoco(path: Path) -> tuple[str, int]:
    """The URDF text MuJoCo compiles: collisions dropped, readable visual meshes at absolute
    paths, the others dropped; a ``<mujoco><compiler>`` element keeps fixed links as bodies.

    Returns:
        (text, number of visual meshes left out).

    Raises:
        ConfigError: the file is not well-formed XML.
    """
    from ..robot_model import resolve_path

    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise ConfigError(_KEY, str(path), f"is not a valid URDF ({exc})") from None
    dropped = 0
    for link in root.iter("link"):
        for c in link.findall("collision"):
            link.remove(c)
        for v in link.findall("visual"):
            mesh = v.find("geometry/mesh")
            if mesh is None:
                continue
            name = mesh.get("filename", "")
            try:
                file = resolve_path(name, path.parent)
            except ConfigError:
                file = None
            if file is None or not file.is_file() or file.suffix.lower() not in MESH_FORMATS:
                link.remove(v)
                dropped += 1
                continue
            mesh.set("filename", str(file.resolve()))
    for old in root.findall("mujoco"):
        root.remove(old)
    mj = ET.SubElement(root, "mujoco")
    ET.SubElement(
        mj,
        "compiler",
        {
            "fusestatic": "false",
            "strippath": "false",
            "discardvisual": "false",
            "balanceinertia": "true",  # inertias that break A + B >= C (Romeo's arms) repaired
        },
    )
    return ET.tostring(root, encoding="unicode"), dropped


def _rename_clashing(spec: mujoco.MjSpec, names: set[str]) -> None:
    """Bodies already called ``trunk`` / ``{side}_foot`` get the suffix ``_urdf``."""
    for b in spec.bodies:
        if b.name in names:
            b.name = f"{b.name}_urdf"


def _quat_wxyz(R: np.ndarray) -> np.ndarray:
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R, dtype=float).ravel())
    return q


def build_described_spec(cfg: Config, *, mu: float | None = None) -> mujoco.MjSpec:
    """The MuJoCo robot of ``cfg.robot.description`` and the floor (see the module docstring).

    Args:
        cfg: a resolved configuration with ``robot.description``.
        mu: floor and pad friction (-); default ``ground.mu_static``.

    Returns:
        The spec, with the keyframe ``posture`` (non-leg joints at ``robot.posture``, their
        servos holding it; the legs and the base as compiled).

    Raises:
        ConfigError: MuJoCo cannot compile the description, its base does not face +x in the
            walking posture, or ``mu`` < 0 (one line each).
    """
    from ..robot_model import leg_ik_of, load_description, resolve_path

    r, sim = cfg.robot, cfg.sim
    mu = cfg.ground.mu_static if mu is None else float(mu)
    if not mu >= 0.0:
        raise ConfigError("mu", mu, "must be >= 0")
    ik = leg_ik_of(r)
    params = ik.params
    q_walk = np.asarray(params.q_walking)
    if not np.allclose(np.abs(q_walk[6]), 1.0, atol=1e-9):  # pinocchio's quaternion is xyzw
        raise ConfigError(
            _KEY,
            r.description,
            "the simulator needs the base frame to face +x in the walking posture "
            f"(this base is turned by {2 * math.degrees(math.acos(min(abs(q_walk[6]), 1.0))):.1f}"
            " deg)",
        )
    path = resolve_path(r.description)
    text, dropped = urdf_for_mujoco(path)
    if dropped:
        warnings.warn(
            f"{path.name}: {dropped} visual meshes left out of the simulated robot (MuJoCo "
            f"reads {', '.join(MESH_FORMATS)}; the pads are the only contacts)",
            stacklevel=2,
        )
    try:
        spec = mujoco.MjSpec.from_string(text)
    except ValueError as exc:
        raise ConfigError(_KEY, str(path), f"MuJoCo cannot read it ({exc})") from None
    spec.modelname = path.stem
    configure_world(spec, cfg, mu)
    spec.compiler.autolimits = True

    tops = list(spec.worldbody.bodies)
    if len(tops) != 1:
        raise ConfigError(_KEY, str(path), f"MuJoCo finds {len(tops)} root links, not one")
    base = tops[0]
    legs = ik.names  # the twelve leg joints, left leg then right, hip first
    feet = {s: spec.joint(legs[6 * i + 5]).parent for i, s in enumerate(SIDES)}
    _rename_clashing(spec, {trunk_body_name(), *(foot_body_name(s) for s in SIDES)} - {
        base.name, feet["left"].name, feet["right"].name})  # fmt: skip
    base.name = trunk_body_name()
    fj = base.add_freejoint()
    fj.name = "root"
    add_trunk_sensors(spec, base)

    # every hinge: the project's armature and damping, the URDF's range
    desc = load_description(r.description, {"left": r.feet.left, "right": r.feet.right},
                            dict(r.posture))  # fmt: skip
    pm = desc.model
    hinges = [j for j in spec.joints if j.type == mujoco.mjtJoint.mjJNT_HINGE]
    for j in hinges:
        j.armature = sim.armature
        j.damping = [sim.joint_damping, 0.0, 0.0]

    foot_load_n = r.m_total * cfg.planner.gravity
    xy, w = contact.sole_pad_layout(r.sole, sim.pads_nx, sim.pads_ny)
    for s in SIDES:
        foot = feet[s]
        foot.name = foot_body_name(s)
        R = ik.R_ankle[s]  # the foot frame in the world, walking posture (feet flat)
        q_site = _quat_wxyz(R.T)
        add_foot_sensors(spec, foot, s, quat=q_site)
        sole = foot.add_body()  # the pads' frame: the ankle turned level
        sole.name = f"{s}_sole_frame"
        sole.quat = q_site.tolist()
        lay = (xy * [1.0, -1.0], w) if s == "right" else (xy, w)
        lo, hi = lay[0].min(axis=0), lay[0].max(axis=0)
        contact.add_sole_pads(
            spec,
            sole,
            sole_length=float(hi[0] - lo[0]),
            sole_width=float(hi[1] - lo[1]),
            sole_z=-r.geometry.ankle_height,
            foot_load_n=foot_load_n,
            mu=mu,
            nx=sim.pads_nx,
            ny=sim.pads_ny,
            prefix=f"{s}_",
            layout=lay,
            disable_foot_collisions=False,
        )
    for g in spec.geoms:  # the visuals: no contact, no mass
        if g.name.startswith(("left_pad", "right_pad")) or g.name == "floor":
            continue
        g.contype = 0
        g.conaffinity = 0
        g.group = 1
        g.density = 0.0

    # servos: the legs in the plan's order, the waist, then every other hinge holding the posture
    tau_leg, _ = leg_limits(cfg)
    add_joint_sensors(spec, legs)
    for name, t in zip(legs, tau_leg, strict=True):
        add_drive(spec, name, cfg, t)
    if r.waist_yaw:  # the planner's waist (robot.waist.joint), renamed, about +z
        j = spec.joint(r.waist.joint)
        j.name = WAIST_JOINT
        if ik.waist_sign < 0:
            j.axis = [-float(v) for v in j.axis]
        j.limited = mujoco.mjtLimited.mjLIMITED_TRUE
        j.range = [float(v) for v in r.waist.position_limit_rad]
        add_joint_sensors(spec, (WAIST_JOINT,))
        add_drive(spec, WAIST_JOINT, cfg, r.waist.torque_limit_nm)
    others = [j.name for j in hinges if j.name not in set(legs) | {WAIST_JOINT}]
    hold = {}
    for name in others:
        jid = pm.getJointId(name) if pm.existJointName(name) else None
        if jid is None:
            continue
        idx = pm.joints[jid].idx_q
        if pm.joints[jid].nq == 2:  # continuous joint: (cos, sin)
            hold[name] = math.atan2(q_walk[idx + 1], q_walk[idx])
        else:
            hold[name] = float(q_walk[idx])
        effort = float(pm.effortLimit[pm.joints[jid].idx_v])
        if not effort > 0.0:
            raise ConfigError(
                _KEY, str(path), f"joint {name} has no <limit effort> for its posture servo"
            )
        add_servo(spec, name, sim.kp, sim.kv, effort)

    try:
        model = spec.compile()
    except ValueError as exc:
        raise ConfigError(_KEY, str(path), f"MuJoCo cannot compile it ({exc})") from None
    qpos = model.qpos0.copy()
    ctrl = np.zeros(model.nu)
    for name, v in hold.items():
        qpos[model.jnt_qposadr[model.joint(name).id]] = v
        ctrl[model.actuator(f"{name}_servo").id] = v
    key = spec.add_key()
    key.name = "posture"
    key.qpos = qpos.tolist()
    key.ctrl = ctrl.tolist()
    return spec
