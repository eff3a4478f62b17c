"""A humanoid from its robot description (URDF): the legs, the feet and the three-mass model.

The planning side reads descriptions with pinocchio (PyPI ``pin``), the field's standard rigid-
body library (placo, pink and crocoddyl build on it): its URDF parser, its kinematic tree with
merged inertias per joint, and its collision geometry (coal reads the meshes, COLLADA included).
It never imports MuJoCo.

**What is derived** (:func:`derive`), in the *walking posture*: the robot on flat feet, the
pelvis lowered until each hip-ankle distance is ``robot.stance_reach_fraction`` of the leg's
reach, the knees bent forward, the other joints at ``robot.posture`` (0 where not given).

- The legs: for each foot frame, its chain of joints from the floating base; the leg is the
  chain's last six one-DoF joints, hip first (three hip joints, the knee, two ankle joints),
  whatever the order of the hip axes. The knee and both pitch joints must turn about the
  lateral axis (y) in the neutral pose, or the leg is refused by name.
- The three masses (Section 2): *trunk* = every body above the hip joints (torso, arms, head);
  *thigh* = the bodies the hip joints move and the knee does not; *shank + foot* = the bodies
  the knee moves. Their masses and mass centres; the pendulum (trunk + both thighs) height
  above the sole plane, ``com_height``.
- The hip width (the lateral distance of the two legs' first joints), the thigh and shank
  lengths (hip pitch to knee, knee to ankle pitch), the ankle height above the sole plane.
- The sole polygon, in the ankle frame (x forward): the convex hull of the foot's collision
  geometry's lowest points (within ``SOLE_TOLERANCE_M`` of the lowest): the bottom face of a
  box, the bottoms of a set of spheres, a mesh's lowest face. ``robot.sole.polygon`` wins.
- The joint limits of the twelve leg joints from ``<limit effort velocity lower upper>``.

**The leg IK** (:class:`LegIK`): each leg's FK written in numpy as a product of pinocchio's
fixed joint placements and rotations about the joint axes, over all samples at once. A leg whose
three hip axes meet in one point and whose two ankle axes meet in one point (within
``AXIS_TOL_M``; any hip order, any offsets along the thigh and the shank) is solved in closed
form (Romeo, Talos, iCub); any other (the G1, whose hip and ankle axes are offset) by batched
Newton steps started from a coarse pass along the trajectory. Every answer's FK meets its target
to ``FK_TOL_M`` and ``FK_TOL_RAD``, or :class:`~antislip.errors.UnreachablePose` names the leg
and the first time it fails.

Frames: the world frame of the walking posture, x forward, z up, origin on the floor midway
between the ankles. SI units.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import asdict, dataclass, field, replace
from functools import cache
from importlib import metadata
from pathlib import Path
from typing import Any

import numpy as np

from .errors import ConfigError

__all__ = [
    "LegIK",
    "link_motions",
    "leg_ik_of",
    "RobotDescription",
    "RobotParameters",
    "WaistParameters",
    "load_description",
    "derive",
    "robot_parameters",
    "package_dirs",
    "SOLE_TOLERANCE_M",
]

#: Points of the foot's collision geometry this close to its lowest point form the sole, m.
SOLE_TOLERANCE_M = 0.002
#: A waist yaw joint's axis is this close to vertical in the walking posture (1 − |a·e_z|).
WAIST_AXIS_TOL = 1e-6
#: A yaw joint found on the base is a waist when it carries this share of the trunk (not a neck).
WAIST_MIN_SHARE = 0.25

SIDES = ("left", "right")
_FOOT_NAME = re.compile(r"(sole|foot|ankle)", re.I)


@cache
def _erd_share() -> str | None:
    """The share folder of the installed ``example-robot-data`` wheel (its ``package://``
    URIs start at ``example-robot-data/``), or ``None``."""
    try:
        p = Path(str(metadata.distribution("example-robot-data").locate_file("cmeel.prefix")))
    except metadata.PackageNotFoundError:
        return None
    share = p / "share"
    return str(share) if (share / "example-robot-data").is_dir() else None


def package_dirs() -> list[str]:
    """Where ``package://NAME/...`` resolves: each entry of ``ROS_PACKAGE_PATH``, then the
    installed ``example-robot-data`` share folder."""
    dirs = [d for d in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if d]
    share = _erd_share()
    if share:
        dirs.append(share)
    return dirs


def resolve_path(value: str, base_dir: Path | None = None) -> Path:
    """A description path: ``package://NAME/rest`` through :func:`package_dirs`, a relative path
    against ``base_dir`` (the config file's folder), else as given."""
    if value.startswith("package://"):
        rest = value[len("package://") :]
        for d in package_dirs():
            cand = Path(d) / rest
            if cand.exists():
                return cand
        raise ConfigError(
            "robot.description",
            value,
            "package not found in ROS_PACKAGE_PATH or the example-robot-data share folder",
        )
    p = Path(value).expanduser()
    if not p.is_absolute() and base_dir is not None:
        p = base_dir / p
    return p


@dataclass(frozen=True)
class RobotDescription:
    """A loaded description: pinocchio's model and collision geometry, and the legs found in it.

    Attributes:
        path: the description file.
        model: ``pinocchio.Model`` with a free-flyer root. geometry: its collision
            ``pinocchio.GeometryModel``.
        feet: foot frame name per side. legs: the six leg joint names per side, hip first.
        posture: fixed angles of non-leg joints, rad.
    """

    path: Path
    model: Any = field(repr=False)
    geometry: Any = field(repr=False)
    feet: dict[str, str]
    legs: dict[str, tuple[str, ...]]
    posture: dict[str, float]


def _load_model(path: Path):
    import pinocchio as pin

    key = "robot.description"
    if not path.is_file():
        raise ConfigError(key, str(path), "file not found")
    if path.suffix.lower() != ".urdf":
        raise ConfigError(key, str(path), "must be a URDF file (.urdf)")
    try:
        model = pin.buildModelFromUrdf(str(path), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(key, str(path), f"is not a valid URDF ({first})") from None
    try:
        geom = pin.buildGeomFromUrdf(
            model, str(path), pin.GeometryType.COLLISION, package_dirs=package_dirs()
        )
    except (RuntimeError, ValueError, OSError) as exc:
        first = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise ConfigError(key, str(path), f"collision geometry cannot be read ({first})") from None
    return model, geom


def _side_of(name: str) -> str | None:
    """``left`` / ``right`` from a link name (``l_sole``, ``left_sole_link``, ``LFoot``)."""
    tokens = [t.lower() for t in re.findall(r"[A-Z]?[a-z]+|[A-Z]+(?![a-z])|\d+", name)]
    for t in tokens:
        if t in ("l", "left"):
            return "left"
        if t in ("r", "right"):
            return "right"
    return None


def _best_foot(model, names: list[str]) -> list[str]:
    """The candidates that name a sole before a foot before an ankle, and among those the ones
    deepest in the tree (an ankle roll link below the ankle pitch link)."""

    def depth(name: str) -> int:
        j, d = model.frames[model.getFrameId(name)].parentJoint, 0
        while j > 0:
            j, d = model.parents[j], d + 1
        return d

    for word in ("sole", "foot", "ankle"):
        hits = [n for n in names if word in n.lower()]
        if hits:
            deepest = max(depth(n) for n in hits)
            return [n for n in hits if depth(n) == deepest]
    return []


def _find_feet(model, given: dict[str, str | None]) -> dict[str, str]:
    """The foot frame of each side: as given, else the one frame per side whose name says
    sole / foot / ankle, on that side (y of the neutral pose)."""
    import pinocchio as pin

    names = [f.name for f in model.frames]
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    found: dict[str, str] = {}
    for side in SIDES:
        name = given.get(side)
        if name is not None:
            if not model.existFrame(name):
                raise ConfigError(
                    f"robot.feet.{side}", name, "no such link or frame in the description"
                )
            found[side] = name
    if len(found) == 2:
        return found
    cands = {s: [] for s in SIDES}
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY and _FOOT_NAME.search(f.name):
            side = _side_of(f.name)
            if side is None:  # no side in the name: the description's own y
                side = "left" if float(data.oMf[i].translation[1]) > 0 else "right"
            cands[side].append(f.name)
    for side in SIDES:
        if side in found:
            continue
        sole = _best_foot(model, cands[side])
        if len(sole) != 1:
            hint = ", ".join(n for n in names if _FOOT_NAME.search(n)) or "none"
            raise ConfigError(
                f"robot.feet.{side}",
                None,
                f"no single foot frame found on the {side} side; name it (candidates: {hint})",
            )
        found[side] = sole[0]
    return found


def _leg_chain(model, foot: str, side: str) -> tuple[str, ...]:
    """The six one-DoF joints from the hip to the foot frame's joint."""
    jid = model.frames[model.getFrameId(foot)].parentJoint
    chain = []
    while jid > 0:
        jm = model.joints[jid]
        if jm.nq == 1 and jm.nv == 1:
            chain.append(model.names[jid])
        jid = model.parents[jid]
    chain.reverse()
    if len(chain) < 6:
        raise ConfigError(
            f"robot.feet.{side}",
            foot,
            f"the {side} leg has {len(chain)} one-DoF joints from the base to this foot "
            f"({', '.join(chain) or 'none'}); a leg needs 6",
        )
    return tuple(chain[-6:])


def load_description(
    description: str,
    feet: dict[str, str | None] | None = None,
    posture: dict[str, float] | None = None,
    base_dir: Path | None = None,
) -> RobotDescription:
    """Load a URDF, find its feet and legs.

    Raises:
        ConfigError: a missing or malformed file, a mesh that cannot be read, no foot frame,
            a leg of fewer than six joints, a posture joint that does not exist (each one line,
            naming the key and what is missing).
    """
    path = resolve_path(description, base_dir)
    model, geom = _cached_model(str(path.resolve()) if path.exists() else str(path))
    feet_found = _find_feet(model, dict(feet or {}))
    legs = {s: _leg_chain(model, feet_found[s], s) for s in SIDES}
    posture = dict(posture or {})
    for name, v in posture.items():
        if not model.existJointName(name):
            raise ConfigError(f"robot.posture.{name}", v, "no such joint in the description")
        if name in legs["left"] + legs["right"]:
            raise ConfigError(
                f"robot.posture.{name}", v, "is a leg joint (the planner moves the legs)"
            )
    return RobotDescription(path, model, geom, feet_found, legs, posture)


@cache
def _cached_model(path: str):
    return _load_model(Path(path))


# ---------------------------------------------------------------------------------------------
# derived parameters


@dataclass(frozen=True)
class WaistParameters:
    """The description's waist yaw joint and the upper body it turns (``robot.waist_yaw``).

    The waist is a revolute joint hanging from the base, not in a leg, whose axis is vertical
    in the walking posture (within ``WAIST_AXIS_TOL``): ``robot.waist.joint`` names it, else
    the one that carries the most mass (at least ``WAIST_MIN_SHARE`` of the trunk's). The
    upper body is every body it moves (torso, arms, head), at ``robot.posture``: its mass,
    its mass centre (world frame of the walking posture, m) and its yaw inertia about the
    joint's axis, kg m² (the bodies' own inertias plus their masses' distances from the axis:
    I_axis = Σ e·(I_i + m_i [r_i]ₓᵀ[r_i]ₓ)e, r_i from the axis). The joint's limits are the
    URDF's, its angle φ about +z (the limits mirrored where its axis points down).
    """

    joint: str
    position_limit_rad: tuple[float, float]
    torque_limit_nm: float
    velocity_limit_rad_s: float
    upper_body_mass_kg: float
    upper_body_com_m: tuple[float, float, float]
    upper_body_yaw_inertia_kgm2: float
    axis_offset_m: float  # the upper body's mass centre from the joint's axis, horizontal


@dataclass(frozen=True)
class RobotParameters:
    """What the planner needs of a robot, derived from its description (see the module doc).

    Masses in kg; lengths in m; ``*_com_m`` are (x, y, z) in the walking posture's world frame;
    per-leg values are the mean of both legs. ``leg_joints`` and the limits are per side, hip
    first; ``joint_axes`` names each leg joint's axis in the neutral pose (``yaw``, ``roll``,
    ``pitch``). ``waist``: the waist yaw joint (:class:`WaistParameters`), or None when the
    description has none.
    """

    source: str
    total_mass_kg: float
    trunk_mass_kg: float
    thigh_mass_kg: float
    shank_foot_mass_kg: float
    leg_share: float
    com_height_m: float
    trunk_com_m: tuple[float, float, float]
    thigh_com_m: tuple[float, float, float]
    shank_foot_com_m: tuple[float, float, float]
    hip_width_m: float
    hip_height_m: float
    thigh_length_m: float
    shank_length_m: float
    ankle_height_m: float
    sole_polygon_m: tuple[tuple[float, float], ...]
    sole_source: str
    feet: dict[str, str]
    leg_joints: dict[str, tuple[str, ...]]
    joint_axes: dict[str, tuple[str, ...]]
    torque_limit_nm: dict[str, tuple[float, ...]]
    velocity_limit_rad_s: dict[str, tuple[float, ...]]
    position_limit_rad: dict[str, tuple[tuple[float, float], ...]]
    stance_reach_fraction: float
    base_from_pendulum_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    waist: WaistParameters | None = None
    q_walking: tuple[float, ...] = field(default=(), repr=False)

    def as_dict(self) -> dict[str, Any]:
        """Plain dict (JSON): ``total_mass_kg`` at the top level, as every other value."""
        return asdict(self)


def _joint_axis(jm) -> np.ndarray:
    """A one-DoF revolute joint's axis in its own frame."""
    name = jm.shortname()
    inner = jm.extract()
    if hasattr(inner, "axis"):
        return np.asarray(inner.axis, dtype=float)
    for tail, ax in (("X", (1.0, 0, 0)), ("Y", (0, 1.0, 0)), ("Z", (0, 0, 1.0))):
        if name.endswith(tail):
            return np.asarray(ax)
    raise ConfigError("robot.description", name, "a leg joint must be revolute")


def _axis_name(axis_world: np.ndarray) -> str:
    return ("roll", "pitch", "yaw")[int(np.argmax(np.abs(axis_world)))]


def _subtree_bodies(model, jid: int) -> list[int]:
    return [int(j) for j in model.subtrees[jid]]


def _group_com(model, data, joints: list[int]) -> tuple[float, np.ndarray]:
    m = sum(model.inertias[j].mass for j in joints)
    if m <= 0:
        return 0.0, np.zeros(3)
    c = sum(model.inertias[j].mass * (data.oMi[j] * model.inertias[j].lever) for j in joints)
    return float(m), np.asarray(c) / m


def _sole_points(desc: RobotDescription, side: str, data) -> np.ndarray:
    """(k, 3) points of the foot's collision geometry in the world frame (neutral pose)."""
    model, geom = desc.model, desc.geometry
    jid = model.frames[model.getFrameId(desc.feet[side])].parentJoint
    pts = []
    for go in geom.geometryObjects:
        if go.parentJoint != jid:
            continue
        M = data.oMi[jid] * go.placement
        g = go.geometry
        kind = type(g).__name__
        if kind == "Box":
            h = np.asarray(g.halfSide)
            signs = [(sx, sy, sz) for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]
            local = np.array(signs, dtype=float) * h
        elif kind == "Sphere":
            r = float(g.radius)
            local = (M.rotation.T @ np.array([0.0, 0.0, -r]))[None, :]  # its lowest point
        elif kind == "Cylinder":
            r, hl = float(g.radius), float(g.halfLength)
            a = np.linspace(0, 2 * math.pi, 24, endpoint=False)
            ring = np.stack([r * np.cos(a), r * np.sin(a), np.zeros_like(a)], axis=1)
            local = np.vstack([ring + [0, 0, -hl], ring + [0, 0, hl]])
        elif hasattr(g, "vertices"):
            local = np.asarray(g.vertices())
            if local.size == 0 and hasattr(g, "num_vertices"):
                raise ConfigError(
                    f"robot.feet.{side}", desc.feet[side], "the foot's collision mesh is empty"
                )
        else:
            continue
        pts.append((M.rotation @ np.asarray(local).T).T + M.translation)
    if not pts:
        raise ConfigError(
            f"robot.feet.{side}",
            desc.feet[side],
            "the foot has no collision geometry (box, spheres, cylinder or mesh) for its sole; "
            "give robot.sole.polygon",
        )
    return np.vstack(pts)


def _convex_hull_ccw(xy: np.ndarray) -> np.ndarray:
    from scipy.spatial import ConvexHull

    hull = ConvexHull(xy)
    return xy[hull.vertices]  # scipy gives 2-D hulls counter-clockwise


def _find_waist(
    model, data, legs: set[int], name: str | None, trunk_mass: float
) -> WaistParameters | None:
    """The waist yaw joint of :class:`WaistParameters` (``data`` at the walking posture): the
    named one, or among the candidates the one that carries the most mass, if that is at least
    :data:`WAIST_MIN_SHARE` of the trunk's; None if none.

    Raises:
        ConfigError: ``name`` is not a yaw joint hanging from the base (``robot.waist.joint``).
    """
    import pinocchio as pin

    def why_not(j: int) -> str | None:
        jm = model.joints[j]
        if j in legs:
            return "is a leg joint"
        if model.parents[j] != 1:
            return f"does not hang from the base (its parent is {model.names[model.parents[j]]})"
        if jm.nq != 1 or not jm.shortname().startswith(("JointModelR", "JointModelRevolute")):
            return "is not a revolute joint"
        a = data.oMi[j].rotation @ _joint_axis(jm)
        if 1.0 - abs(float(a[2])) / float(np.linalg.norm(a)) > WAIST_AXIS_TOL:
            return f"turns about {np.round(a, 4).tolist()} in the walking posture, not z"
        return None

    if name is not None:
        if not model.existJointName(name):
            raise ConfigError("robot.waist.joint", name, "no such joint in the description")
        reason = why_not(model.getJointId(name))
        if reason is not None:
            raise ConfigError("robot.waist.joint", name, f"{reason}; a waist yaw joint must be"
                              " a revolute joint on the base about the vertical")  # fmt: skip
        found = [model.getJointId(name)]
    else:
        found = [j for j in range(2, model.njoints) if why_not(j) is None]
    if not found:
        return None

    def mass(j: int) -> float:
        return float(sum(model.inertias[b].mass for b in _subtree_bodies(model, j)))

    j = max(found, key=mass)
    if name is None and mass(j) < WAIST_MIN_SHARE * trunk_mass:  # a neck, not a waist
        return None
    jm = model.joints[j]
    total = pin.Inertia.Zero()
    for b in _subtree_bodies(model, j):
        total += data.oMi[b].act(model.inertias[b])  # world frame, about the world origin
    m_u = float(total.mass)
    if not m_u > 0.0:
        return None
    c = np.asarray(total.lever, dtype=float)
    axis = data.oMi[j].rotation @ _joint_axis(jm)
    axis = axis / np.linalg.norm(axis)
    r = c - np.asarray(data.oMi[j].translation)
    r_perp = r - (r @ axis) * axis
    i_axis = float(axis @ np.asarray(total.inertia) @ axis + m_u * (r_perp @ r_perp))
    sign = 1.0 if axis[2] > 0 else -1.0  # the joint's angle turns the upper body about +z
    lo = float(model.lowerPositionLimit[jm.idx_q])
    hi = float(model.upperPositionLimit[jm.idx_q])
    if sign < 0:
        lo, hi = -hi, -lo
    return WaistParameters(
        joint=str(model.names[j]),
        position_limit_rad=(lo, hi),
        torque_limit_nm=float(model.effortLimit[jm.idx_v]),
        velocity_limit_rad_s=float(model.velocityLimit[jm.idx_v]),
        upper_body_mass_kg=m_u,
        upper_body_com_m=(float(c[0]), float(c[1]), float(c[2])),
        upper_body_yaw_inertia_kgm2=i_axis,
        axis_offset_m=float(np.linalg.norm(r_perp)),
    )


def derive(
    desc: RobotDescription,
    *,
    stance_reach_fraction: float = 0.84,
    sole_polygon: tuple[tuple[float, float], ...] | None = None,
    waist_joint: str | None = None,
) -> RobotParameters:
    """The robot's planning parameters (module docstring), from its description;
    ``waist_joint`` names the waist yaw joint (:class:`WaistParameters`; None: found)."""
    import pinocchio as pin

    model = desc.model
    q0 = pin.neutral(model)
    for name, v in desc.posture.items():
        q0[model.joints[model.getJointId(name)].idx_q] = v
    data = model.createData()
    jids = {s: [model.getJointId(n) for n in desc.legs[s]] for s in SIDES}
    # Turn the base about z so that the robot faces +x: the left hip on +y (descriptions differ:
    # iCub's base frame has x backward).
    pin.forwardKinematics(model, data, q0)
    lat = np.asarray(data.oMi[jids["left"][0]].translation - data.oMi[jids["right"][0]].translation)
    yaw = math.atan2(lat[1], lat[0]) - math.pi / 2
    q0[3:7] = pin.Quaternion(pin.utils.rpyToMatrix(0.0, 0.0, -yaw)).coeffs()
    pin.forwardKinematics(model, data, q0)
    pin.updateFramePlacements(model, data)

    # axes in the neutral pose
    axes = {}
    for s in SIDES:
        names = []
        for j in jids[s]:
            jm = model.joints[j]
            local = _joint_axis(jm)
            names.append(_axis_name(data.oMi[j].rotation @ np.asarray(local, dtype=float)))
        axes[s] = tuple(names)
        if names[3] != "pitch" or "pitch" not in names[:3] or names[4:].count("pitch") != 1:
            raise ConfigError(
                f"robot.feet.{s}",
                desc.feet[s],
                f"leg joint axes {'-'.join(names)} ({', '.join(desc.legs[s])}): the 4th joint "
                "must be the knee (pitch), with one pitch joint at the hip and one at the ankle",
            )

    # lengths in the neutral pose
    def p(j: int) -> np.ndarray:
        return np.asarray(data.oMi[j].translation)

    hip_pitch = {s: jids[s][axes[s][:3].index("pitch")] for s in SIDES}
    ankle_pitch = {s: jids[s][4 + axes[s][4:].index("pitch")] for s in SIDES}
    knee = {s: jids[s][3] for s in SIDES}
    ankle = {s: jids[s][5] for s in SIDES}  # the last leg joint: the planner's ankle point
    thigh_len = float(np.mean([np.linalg.norm(p(knee[s]) - p(hip_pitch[s])) for s in SIDES]))
    shank_len = float(np.mean([np.linalg.norm(p(ankle_pitch[s]) - p(knee[s])) for s in SIDES]))
    hip_width = float(abs(p(jids["left"][0])[1] - p(jids["right"][0])[1]))

    # sole: lowest collision points of each foot, in the ankle frame
    if sole_polygon is not None:
        poly = np.asarray(sole_polygon, dtype=float)
        ankle_h = []
        for s in SIDES:
            pts = _sole_points(desc, s, data)
            ankle_h.append(float(p(ankle[s])[2] - pts[:, 2].min()))
        sole_src = "config"
    else:
        polys, ankle_h = [], []
        for s in SIDES:
            pts = _sole_points(desc, s, data)
            zmin = pts[:, 2].min()
            low = pts[pts[:, 2] <= zmin + SOLE_TOLERANCE_M]
            if len(low) < 3:
                raise ConfigError(
                    f"robot.feet.{s}",
                    desc.feet[s],
                    "the foot's collision geometry has no flat bottom; give robot.sole.polygon",
                )
            xy = low[:, :2] - p(ankle[s])[:2]
            hull = _convex_hull_ccw(xy)
            if s == "right":
                hull = hull * [1.0, -1.0]  # mirrored into the left foot's frame
                hull = hull[::-1]
            polys.append(hull)
            ankle_h.append(float(p(ankle[s])[2] - zmin))
        poly = polys[0]
        sole_src = "collision geometry (lowest points)"
    ankle_height = float(np.mean(ankle_h))

    # the walking posture: knees bent so that hip-ankle = fraction x reach, feet flat
    q = _walking_posture(model, q0, knee, hip_pitch, ankle_pitch, stance_reach_fraction)
    pin.forwardKinematics(model, data, q)
    lowest = min(float(p(ankle[s])[2]) for s in SIDES) - ankle_height
    mid = 0.5 * (p(ankle_pitch["left"]) + p(ankle_pitch["right"]))
    origin = np.array([mid[0], mid[1], lowest])

    legs_all = {s: set(_subtree_bodies(model, jids[s][0])) for s in SIDES}
    below_knee = {s: set(_subtree_bodies(model, knee[s])) for s in SIDES}
    thigh = {s: sorted(legs_all[s] - below_knee[s]) for s in SIDES}
    trunk = [j for j in range(model.njoints) if j not in legs_all["left"] | legs_all["right"]]
    m_trunk, c_trunk = _group_com(model, data, trunk)
    mt = [_group_com(model, data, thigh[s]) for s in SIDES]
    ms = [_group_com(model, data, sorted(below_knee[s])) for s in SIDES]
    m_thigh = float(np.mean([m for m, _ in mt]))
    m_shank = float(np.mean([m for m, _ in ms]))
    total = float(sum(inertia.mass for inertia in model.inertias))
    m_pend = m_trunk + sum(m for m, _ in mt)
    c_pend = (m_trunk * c_trunk + sum(m * c for m, c in mt)) / m_pend

    def rel(c: np.ndarray) -> tuple[float, float, float]:
        return tuple(float(x) for x in (np.asarray(c) - origin))

    waist = _find_waist(model, data, legs_all["left"] | legs_all["right"], waist_joint, m_trunk)
    if waist is not None:
        waist = replace(waist, upper_body_com_m=rel(np.asarray(waist.upper_body_com_m)))

    def limits(attr: str, s: str) -> tuple[float, ...]:
        arr = getattr(model, attr)
        return tuple(float(arr[model.joints[j].idx_v]) for j in jids[s])

    return RobotParameters(
        source=str(desc.path),
        total_mass_kg=total,
        trunk_mass_kg=float(m_trunk),
        thigh_mass_kg=m_thigh,
        shank_foot_mass_kg=m_shank,
        leg_share=(m_thigh + m_shank) / total,
        com_height_m=float(c_pend[2] - origin[2]),
        trunk_com_m=rel(c_trunk),
        thigh_com_m=rel(np.mean([c for _, c in mt], axis=0) * [1, 0, 1]),
        shank_foot_com_m=rel(np.mean([c for _, c in ms], axis=0) * [1, 0, 1]),
        hip_width_m=hip_width,
        hip_height_m=float(np.mean([p(jids[s][0])[2] for s in SIDES]) - origin[2]),
        thigh_length_m=thigh_len,
        shank_length_m=shank_len,
        ankle_height_m=ankle_height,
        sole_polygon_m=tuple((float(x), float(y)) for x, y in poly),
        sole_source=sole_src,
        feet=dict(desc.feet),
        leg_joints={s: desc.legs[s] for s in SIDES},
        joint_axes=axes,
        torque_limit_nm={s: limits("effortLimit", s) for s in SIDES},
        velocity_limit_rad_s={s: limits("velocityLimit", s) for s in SIDES},
        position_limit_rad={
            s: tuple(
                (
                    float(model.lowerPositionLimit[model.joints[j].idx_q]),
                    float(model.upperPositionLimit[model.joints[j].idx_q]),
                )
                for j in jids[s]
            )
            for s in SIDES
        },
        stance_reach_fraction=stance_reach_fraction,
        base_from_pendulum_m=tuple(float(x) for x in np.asarray(q[:3]) - c_pend),
        waist=waist,
        q_walking=tuple(float(x) for x in q),
    )


def _walking_posture(model, q0, knee, hip_pitch, ankle_pitch, fraction):
    """q with each leg's hip pitch, knee and ankle pitch set so that the hip-ankle distance is
    ``fraction`` of the reach, the ankle straight below the hip pitch joint and the foot as in
    the neutral pose (flat); the knee bends forward. Gauss-Newton on pinocchio's Jacobians."""
    import pinocchio as pin

    q = q0.copy()
    data = model.createData()
    for s in SIDES:
        pin.forwardKinematics(model, data, q0)
        hp = np.asarray(data.oMi[hip_pitch[s]].translation)
        kn = np.asarray(data.oMi[knee[s]].translation)
        ap = np.asarray(data.oMi[ankle_pitch[s]].translation)
        reach = np.linalg.norm(kn - hp) + np.linalg.norm(ap - kn)
        target = np.array([hp[0], ap[1], hp[2] - fraction * reach])  # ankle below the hip
        R_foot = data.oMi[ankle_pitch[s]].rotation.copy()
        idx = [model.joints[j].idx_q for j in (hip_pitch[s], knee[s], ankle_pitch[s])]
        idv = [model.joints[j].idx_v for j in (hip_pitch[s], knee[s], ankle_pitch[s])]
        best = None
        for sign in (1.0, -1.0):  # the knee bends forward for one sign of its angle
            qs = q.copy()
            qs[idx[1]] = sign * 0.6
            for _ in range(50):
                pin.forwardKinematics(model, data, qs)
                pin.computeJointJacobians(model, data, qs)
                M = data.oMi[ankle_pitch[s]]
                e_p = target - np.asarray(M.translation)
                e_r = pin.log3(R_foot @ M.rotation.T)
                err = np.array([e_p[0], e_p[2], e_r[1]])
                if np.linalg.norm(err) < 1e-10:
                    break
                J = pin.getJointJacobian(model, data, ankle_pitch[s], pin.LOCAL_WORLD_ALIGNED)
                Jr = J[[0, 2, 4]][:, idv]
                qs[idx] += np.linalg.lstsq(Jr, err, rcond=None)[0]
            pin.forwardKinematics(model, data, qs)
            kx = float(data.oMi[knee[s]].translation[0] - hp[0])
            if np.linalg.norm(err) < 1e-8 and kx > 0 and (best is None or kx > best[0]):
                best = (kx, qs[idx].copy())
        if best is None:
            raise ConfigError(
                "robot.stance_reach_fraction",
                fraction,
                f"no walking posture of the {s} leg bends the knee forward to this reach",
            )
        q[idx] = best[1]
    return q


def robot_parameters(robot) -> RobotParameters:
    """:func:`derive` of a config's ``robot`` (a :class:`~antislip.config.RobotConfig` with a
    ``description``), cached per setting."""
    return _parameters(
        robot.description,
        robot.feet.left,
        robot.feet.right,
        robot.posture,
        robot.stance_reach_fraction,
        robot.sole.polygon,
        robot.waist.joint,
    )


@cache
def _parameters(description, left, right, posture, fraction, polygon, waist) -> RobotParameters:
    desc = load_description(description, {"left": left, "right": right}, dict(posture))
    return derive(desc, stance_reach_fraction=fraction, sole_polygon=polygon, waist_joint=waist)


# ---------------------------------------------------------------------------------------------
# inverse kinematics of the legs

#: A closed form is used where the hip axes meet, and the ankle axes meet, within this, m.
AXIS_TOL_M = 1e-9
#: FK of every IK answer meets its target within these, or the pose is unreachable (m, rad).
FK_TOL_M = 1e-6
FK_TOL_RAD = 1e-6


# The leg IK's arrays put the samples last, so that each component is one contiguous row:
# vectors (3, N), rotations (3, 3, N) (R[i, j] is the (N,) series of entry i, j).


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b over the first axis, broadcast: (3, ...) arrays or one (3, 1) vector."""
    a0, a1, a2, b0, b1, b2 = a[0], a[1], a[2], b[0], b[1], b[2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a · b over the first axis, broadcast."""
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def _col(v: np.ndarray) -> np.ndarray:
    """One vector (3,) as a column (3, 1) that broadcasts against (3, N)."""
    return np.asarray(v, dtype=float).reshape(3, 1)


def _rotate(axis: np.ndarray, q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rot(axis, q) v for angles ``q`` (N,), rad, about a unit ``axis`` (3,), and vectors ``v``
    (3, N), (3, k, N) or (3, 1) (Rodrigues: cos q v + sin q axis × v + (1 − cos q)(axis·v) axis)."""
    a = axis.reshape((3,) + (1,) * (v.ndim - 1))
    c, s = np.cos(q), np.sin(q)
    return c * v + s * _cross(a, v) + (1.0 - c) * _dot(a, v) * a


def _mul(R: np.ndarray, M: np.ndarray) -> np.ndarray:
    """R M for rotations R (3, 3, N) and one M (3, 3): (R M)[i] = Mᵀ R[i], three products."""
    return M.T @ R


def _apply(R: np.ndarray, t: np.ndarray) -> np.ndarray:
    """R t (3, N) for rotations R (3, 3, N) and one vector t (3,)."""
    return t @ R


def _turn(R: np.ndarray, axis: np.ndarray, q: np.ndarray) -> np.ndarray:
    """R Rot(axis, q) for rotations R (3, 3, N), angles ``q`` (N,), rad, and a unit axis: about
    ±x, ±y or ±z two columns mix (R Rot_z = [c r0 + s r1, c r1 − s r0, r2]); about any other
    axis c R + s R K + (1 − c) (R axis) axisᵀ, K the axis' cross-product matrix."""
    c, s = np.cos(q), np.sin(q)
    k = int(np.argmax(np.abs(axis)))
    if abs(abs(axis[k]) - 1.0) < 1e-15:
        i, j = ((1, 2), (2, 0), (0, 1))[k]
        s = s if axis[k] > 0 else -s
        out = np.empty(R.shape)
        out[:, k] = R[:, k]
        ri, rj = R[:, i], R[:, j]
        np.multiply(c, ri, out=out[:, i])
        out[:, i] += s * rj
        np.multiply(c, rj, out=out[:, j])
        out[:, j] -= s * ri
        return out
    K = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return c * R + s * _mul(R, K) + (1.0 - c) * _apply(R, axis)[:, None] * axis[None, :, None]


def _log3(R: np.ndarray) -> np.ndarray:
    """(3, N) rotation vectors of rotations (3, 3, N) (angles below pi), rad."""
    s = 0.5 * np.stack([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])  # sin × axis
    sin = np.sqrt(_dot(s, s))
    angle = np.arctan2(sin, 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0))
    small = sin < 1e-12
    return s * np.where(small, 1.0, angle / np.where(small, 1.0, sin))


def _subproblem1(w: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """The angle θ (rad) with Rot(w, θ) x = y about the unit axis ``w`` (Paden–Kahan 1),
    θ = atan2(w · (x⊥ × y⊥), x⊥ · y⊥), x⊥, y⊥ the parts across ``w``."""
    w = _col(w)
    xp = x - _dot(w, x) * w
    yp = y - _dot(w, y) * w
    return np.arctan2(_dot(w, _cross(xp, yp)), _dot(xp, yp))


def _subproblem2(w1, w2, p, q, sign: float):
    """Angles (θ1, θ2) with Rot(w1, θ1) Rot(w2, θ2) p = q about two unit axes through one
    point (Paden–Kahan 2): z = Rot(w2, θ2) p = α w1 + β w2 + γ w1 × w2, where
    w1·z = w1·q, w2·z = w2·p, |z| = |p|; ``sign`` picks the sign of γ (the branch).
    ``p``, ``q``: (3, N) or (3, 1). Returns θ1 and θ2 (N,), rad."""
    c = float(w1 @ w2)
    u = np.cross(w1, w2)
    a1, a2 = w1 @ q, w2 @ p
    alpha = (a1 - c * a2) / (1.0 - c * c)
    beta = (a2 - c * a1) / (1.0 - c * c)
    g2 = _dot(p, p) - alpha**2 - beta**2 - 2.0 * alpha * beta * c  # γ² |w1 × w2|²
    gamma = sign * np.sqrt(np.maximum(g2, 0.0) / float(u @ u))
    z = _col(w1) * alpha + _col(w2) * beta + _col(u) * gamma
    return _subproblem1(w1, z, q), _subproblem1(w2, p, z)


def _line_point(origins: np.ndarray, dirs: np.ndarray) -> tuple[np.ndarray, float] | None:
    """The point nearest to lines (k, 3) through ``origins`` along unit ``dirs``, and its
    largest distance to them, m; ``None`` when the lines are parallel (no single point)."""
    P = np.eye(3)[None] - dirs[:, :, None] * dirs[:, None, :]
    A = P.sum(axis=0)
    if np.linalg.cond(A) > 1e9:
        return None
    x = np.linalg.solve(A, np.einsum("kij,kj->i", P, origins))
    return x, float(max(np.linalg.norm(Pk @ (x - o)) for Pk, o in zip(P, origins)))


class _LegChain:
    """One leg as a product of fixed placements and joint rotations, vectorised over samples.

    H is the frame of the leg's first joint at zero angle (fixed to the base, whose orientation
    is the walking posture's). With pinocchio's joint placements M_i = (R_i, t_i) (parent
    joint to joint i) and unit axes a_i, the last joint's pose in H is

        T_H6(q) = Rot(a1, q1) M2 Rot(a2, q2) M3 ... M6 Rot(a6, q6).

    Arrays put the samples last: positions (3, N), rotations (3, 3, N), angles (6, N).
    """

    MAX_STEP = 0.5  # rad, the largest joint change of one Newton step

    def __init__(self, model, joints: list[int], base_R: np.ndarray, R_target: np.ndarray,
                 q_walk: np.ndarray) -> None:  # fmt: skip
        for j, parent in zip(joints[1:], joints[:-1]):
            if model.parents[j] != parent:
                raise ConfigError("robot.description", model.names[j], "leg joints not in a chain")
        if model.parents[joints[0]] != 1:
            raise ConfigError("robot.description", model.names[joints[0]],
                              "the hip's first joint must hang from the base")  # fmt: skip
        for j in joints:
            if not model.joints[j].shortname().startswith("JointModelR"):
                raise ConfigError("robot.description", model.names[j],
                                  "a leg joint must be revolute")  # fmt: skip
        first = model.jointPlacements[joints[0]]
        self.R_wH = base_R @ first.rotation  # world rotation of H
        self.t_BH = base_R @ first.translation  # base origin -> H origin, world, m
        self.axes = [a / np.linalg.norm(a) for a in (_joint_axis(model.joints[j]) for j in joints)]
        self.R_M = [np.eye(3)] + [model.jointPlacements[j].rotation.copy() for j in joints[1:]]
        self.t_M = [np.zeros(3)] + [model.jointPlacements[j].translation.copy() for j in joints[1:]]
        self.R_target = self.R_wH.T @ R_target  # the last joint's orientation in H (fixed)
        self.q_walk = np.asarray(q_walk, dtype=float)
        self.closed, self.why = _ClosedForm.of(self)

    def to_h(self, base: np.ndarray, p_world: np.ndarray) -> np.ndarray:
        """(3, N) in H of world points (N, 3), the base at (N, 3) ``base``, m."""
        return self.R_wH.T @ (p_world - base - self.t_BH).T

    def fk(self, q: np.ndarray, frames: bool = False):
        """The last joint's position (3, N), m, and rotation (3, 3, N) in H for joint angles
        ``q`` (6, N), rad; with ``frames``, also each joint's origin and axis in H (lists of
        six (3, N)) for :meth:`jacobian`."""
        n = q.shape[1]
        R = np.broadcast_to(np.eye(3)[:, :, None], (3, 3, n))
        p = np.zeros((3, n))
        origins, axes = [], []
        for i in range(6):
            if i:
                p = p + _apply(R, self.t_M[i])
                R = _mul(R, self.R_M[i])
            if frames:
                origins.append(p)
                axes.append(_apply(R, self.axes[i]))
            R = _turn(R, self.axes[i], q[i])
        return (p, R, origins, axes) if frames else (p, R)

    def joint_frames(self, q: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
        """Each joint's frame in H after its rotation, for joint angles ``q`` (6, N): six
        (origin (3, N), rotation (3, 3, N)), hip first (the bodies the joints carry)."""
        n = q.shape[1]
        R = np.broadcast_to(np.eye(3)[:, :, None], (3, 3, n))
        p = np.zeros((3, n))
        out = []
        for i in range(6):
            if i:
                p = p + _apply(R, self.t_M[i])
                R = _mul(R, self.R_M[i])
            R = _turn(R, self.axes[i], q[i])
            out.append((p, R))
        return out

    @staticmethod
    def jacobian(p, origins, axes) -> np.ndarray:
        """(N, 6, 6) Jacobian of (position, rotation vector) in H: column i is
        [w_i × (p − o_i); w_i], o_i and w_i joint i's origin and axis."""
        n = p.shape[1]
        J = np.empty((6, 6, n))
        for i, (o, w) in enumerate(zip(origins, axes)):
            J[:3, i] = _cross(w, p - o)
            J[3:, i] = w
        return J.transpose(2, 0, 1)

    def rotation_error(self, R: np.ndarray) -> np.ndarray:
        """(3, N) rotation vectors log(R_target Rᵀ) in H of rotations (3, 3, N), rad."""
        return -_log3(_mul(R, self.R_target.T))  # R R_targetᵀ = (R_target Rᵀ)ᵀ

    def errors(self, q: np.ndarray, p_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Position error (N,), m, and rotation error (N,), rad, of FK against the targets."""
        p, R = self.fk(q)
        d, e_r = p_target - p, self.rotation_error(R)
        return np.sqrt(_dot(d, d)), np.sqrt(_dot(e_r, e_r))

    def newton(self, q0: np.ndarray, p_target: np.ndarray, tol: float, iterations: int):
        """Newton steps on (position, rotation vector) of every sample at once: batched 6x6
        solves, each step at most ``MAX_STEP`` rad a joint, solved samples set aside.
        Returns q (6, N) and whether each sample's error met ``tol`` (m and rad)."""
        q = q0.copy()
        todo = np.arange(q.shape[1])
        done = np.zeros(q.shape[1], dtype=bool)
        for it in range(iterations + 1):
            p, R, origins, axes = self.fk(q[:, todo], frames=True)
            e = np.concatenate([p_target[:, todo] - p, self.rotation_error(R)])
            ok = np.abs(e).max(axis=0) < tol
            done[todo[ok]] = True
            if ok.all() or it == iterations:
                break
            keep = ~ok
            todo, e, p = todo[keep], e[:, keep], p[:, keep]
            J = self.jacobian(p, [o[:, keep] for o in origins], [w[:, keep] for w in axes])
            try:
                dq = np.linalg.solve(J, e.T[:, :, None])[:, :, 0].T
            except np.linalg.LinAlgError:  # a singular leg (straight knee): least squares
                dq = np.einsum("nij,jn->in", np.linalg.pinv(J), e)
            dq *= np.minimum(1.0, self.MAX_STEP / np.maximum(np.abs(dq).max(axis=0), 1e-300))
            q[:, todo] += dq
        return q, done


class _ClosedForm:
    """The closed-form IK of a leg whose three hip axes meet in one point C and whose two ankle
    axes meet in one point A (each within ``AXIS_TOL_M``), any axis order, any fixed offsets
    along the thigh and the shank, the knee about any axis:

    1. knee: |C − A| = d depends on q4 alone, |Rot(k, q4) u − v| = d with u, v the ankle and
       hip centres in the knee's frame: α cos q4 + β sin q4 = (|u|² + |v|² − d²)/2 − (v·k)(u·k),
       α = u·v − (u·k)(v·k), β = v·(k × u) (the law of cosines where the leg is planar);
    2. ankle: the two ankle angles turn the vector A → C, known in the foot's frame, into its
       direction in the shank's frame (Paden–Kahan subproblem 2);
    3. hip: R_hip = R_target (R_knee R_ankle)⁻¹ split into the three hip angles about their own
       axes in the leg's order (subproblem 2 for the first two, subproblem 1 for the third).

    Each step has two branches; the three that give the walking posture back are kept (the
    knee's side; the ankle and the hip away from their gimbal locks).
    """

    def __init__(self, leg: _LegChain, C: np.ndarray, A5: np.ndarray) -> None:
        self.leg = leg
        a, R_M, t_M = leg.axes, leg.R_M, leg.t_M
        R23 = R_M[1] @ R_M[2]  # the third hip joint's frame in H at zero angles
        t23 = t_M[1] + R_M[1] @ t_M[2]
        self.C = _col(C)  # hip centre in H, m
        self.v = _col(R_M[3].T @ (R23.T @ (C - t23) - t_M[3]))  # hip centre, knee frame, m
        self.u = _col(t_M[4] + R_M[4] @ A5)  # ankle centre in the shank (after the knee), m
        self.a6 = _col(R_M[5].T @ (A5 - t_M[5]))  # ankle centre in the last joint's frame, m
        k, u, v = a[3], self.u[:, 0], self.v[:, 0]
        self.kk = float((v @ k) * (u @ k))
        self.uv2 = float(u @ u + v @ v)
        alpha = float(u @ v) - self.kk
        beta = float(v @ np.cross(k, u))
        self.phi, self.rho = math.atan2(beta, alpha), math.hypot(alpha, beta)
        self.b6 = R_M[5] @ a[5]  # the last axis in the ankle's first joint's frame
        self.w = (a[0], R_M[1] @ a[1], R23 @ a[2])  # hip axes in H
        x = np.cross(self.w[2], [1.0, 0.0, 0.0])
        if np.linalg.norm(x) < 0.5:
            x = np.cross(self.w[2], [0.0, 1.0, 0.0])
        self.x3 = _col(x / np.linalg.norm(x))  # a direction across the third hip axis
        # R23ᵀ w3 and R23ᵀ x3, which R_H3 turns into w3 and x3
        self.hip_vectors = np.stack([a[2], R23.T @ self.x3[:, 0]], axis=1)[:, :, None]
        self.signs = (1.0, 1.0, 1.0)

    @classmethod
    def of(cls, leg: _LegChain) -> tuple[_ClosedForm | None, str]:
        """The leg's closed form, or ``None`` and the condition it fails."""
        a, R_M, t_M = leg.axes, leg.R_M, leg.t_M
        w = (a[0], R_M[1] @ a[1], R_M[1] @ R_M[2] @ a[2])  # hip axes at zero angles, in H
        o3 = t_M[1] + R_M[1] @ t_M[2]
        hip = _line_point(np.stack([np.zeros(3), t_M[1], o3]), np.stack(w))
        # the ankle axes, in the frame of the ankle's first joint
        ankle = _line_point(np.stack([np.zeros(3), t_M[5]]), np.stack([a[4], R_M[5] @ a[5]]))
        why = [
            f"the {part} axes do not meet in one point "
            + ("(parallel)" if meet is None else f"(the nearest point is {meet[1]:.3g} m off one)")
            for part, meet in (("hip", hip), ("ankle", ankle))
            if meet is None or meet[1] > AXIS_TOL_M
        ]
        if min(np.linalg.norm(np.cross(w[0], w[1])), np.linalg.norm(np.cross(w[1], w[2]))) < 1e-6:
            why.append("two neighbouring hip axes are parallel")
        if why:
            return None, "; ".join(why)
        cf = cls(leg, hip[0], ankle[0])
        if cf.rho < 1e-9:
            return None, "the knee axis passes through the hip or the ankle centre"
        # the branches that give the walking posture back, and only those
        p_walk, _ = leg.fk(leg.q_walk[:, None])
        fits = []
        for signs in np.ndindex(2, 2, 2):
            cf.signs = tuple(1.0 - 2.0 * s for s in signs)
            q, ok = cf.solve(p_walk)
            if ok[0] and np.abs(q[:, 0] - leg.q_walk).max() < 1e-9:
                fits.append(cf.signs)
        if len(fits) != 1:
            return None, "the walking posture is on no single branch of the closed form"
        cf.signs = fits[0]
        return cf, ""

    def solve(self, p_target: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(6, N) joint angles (rad) that put the last joint at ``p_target`` (3, N) in H with
        the target orientation, and which samples the knee reaches (N,) bool."""
        leg = self.leg
        a, R_M, R_t = leg.axes, leg.R_M, leg.R_target
        A_h = p_target + R_t @ self.a6  # ankle centre in H
        CA = self.C - A_h
        # 1. knee
        ratio = (0.5 * (self.uv2 - _dot(CA, CA)) - self.kk) / self.rho
        ok = np.abs(ratio) <= 1.0
        q4 = self.phi + self.signs[0] * np.arccos(np.clip(ratio, -1.0, 1.0))
        # 2. ankle: R_M5 Rot(a5, q5) R_M6 Rot(a6, q6) w6 = w4, w the vector A -> C
        w6 = R_t.T @ CA  # in the last joint's frame
        w4 = _rotate(a[3], -q4, self.v) - self.u  # in the shank's frame
        q5, q6 = _subproblem2(a[4], self.b6, R_M[5] @ w6, R_M[4].T @ w4, self.signs[1])
        # 3. hip: Rot(w1, q1) Rot(w2, q2) Rot(w3, q3) = Rh = R_H3 R23ᵀ, where R_H3 = R_t R_36ᵀ,
        # R_36 = R_M4 Rot(a4, q4) R_M5 Rot(a5, q5) R_M6 Rot(a6, q6); Rh w3 and Rh x3 only
        x = np.tensordot(R_M[3].T, self.hip_vectors, 1)
        x = np.tensordot(R_M[4].T, _rotate(a[3], -q4, x), 1)
        x = np.tensordot(R_M[5].T, _rotate(a[4], -q5, x), 1)
        Rh_w3, Rh_x3 = np.moveaxis(np.tensordot(R_t, _rotate(a[5], -q6, x), 1), 1, 0)
        w1, w2, w3 = self.w
        q1, q2 = _subproblem2(w1, w2, _col(w3), Rh_w3, self.signs[2])
        q3 = _subproblem1(w3, self.x3, _rotate(w2, -q2, _rotate(w1, -q1, Rh_x3)))
        q = np.stack([q1, q2, q3, q4, q5, q6])
        # each angle on the walking posture's turn (atan2 gives (-pi, pi])
        qw = leg.q_walk[:, None]
        return qw + (q - qw + math.pi) % (2 * math.pi) - math.pi, ok


class LegIK:
    """Inverse kinematics of a described robot's legs along a trajectory, all samples at once.

    The model is reduced to the floating base and the twelve leg joints (the others locked at
    ``robot.posture``; with ``robot.waist_yaw`` the waist joint stays, for
    :func:`link_motions`); pinocchio gives each leg's fixed joint placements and axes, from which
    numpy writes the leg's FK as a product of placements and joint rotations over all samples
    (:class:`_LegChain`). Per leg, ``method[side]`` is

    - ``"analytic"``: the three hip axes meet in one point and the two ankle axes meet in one
      point (within ``AXIS_TOL_M``), whatever the order of the hip axes and the offsets along
      the thigh and the shank: the closed form of :class:`_ClosedForm` (knee by the law of
      cosines, ankle and hip by Paden–Kahan subproblems), on the walking posture's branches.
      Romeo (yaw-roll-pitch) is one, and so are example-robot-data's Talos and iCub.
    - ``"numerical"``: otherwise (``why[side]`` says which condition fails; the G1's hip and
      ankle axes are offset): Newton steps on the last joint's pose error (position and
      rotation vector in H) for every sample at once, batched 6x6 solves, each step at most
      0.5 rad a joint. They start from every ``STRIDE``-th sample solved from the walking
      posture and the samples between interpolated (warm started along the trajectory: one
      or two steps a sample); a sample that does not converge starts again from its nearest
      solved neighbour's answer.

    Newton stops at a pose error below ``TOL`` (1e-10 m and rad) and the closed form is exact
    to about 1e-15 (Newton refines any sample where it is not), so either path gives the former
    per-sample Newton's joints to 1e-8 rad (``_solve_newton``, kept for the tests). A sample
    whose FK misses its target by more than ``FK_TOL_M`` or ``FK_TOL_RAD`` is unreachable.
    Where the per-sample loop took about 0.07 ms a sample for both legs, the closed form
    takes about 1.3 µs and the batched Newton 5 to 8 µs (``benchmarks/bench_robot.py``).

    Targets: the base (root joint) position with the walking posture's orientation, and each
    leg's last joint at a position with the walking posture's orientation (feet flat).
    """

    TOL = 1e-10  # Newton: largest pose error component at which a sample is solved (m, rad)
    ITERATIONS = 30
    ROUNDS = 50  # warm restarts of samples Newton did not solve
    STRIDE = 16  # samples between the ones a numerical leg solves first, for its start

    def __init__(self, robot) -> None:
        import pinocchio as pin

        self.params = robot_parameters(robot)
        desc = load_description(robot.description, {"left": robot.feet.left,
                                "right": robot.feet.right}, dict(robot.posture))  # fmt: skip
        full = desc.model
        q_walk = np.asarray(self.params.q_walking)
        leg_names = set(desc.legs["left"] + desc.legs["right"])
        waist = self.params.waist.joint if robot.waist_yaw and self.params.waist else None
        lock = [
            j
            for j in range(2, full.njoints)
            if full.names[j] not in leg_names and full.names[j] != waist and full.joints[j].nq > 0
        ]
        self.model = pin.buildReducedModel(full, lock, q_walk)
        m = self.model
        #: the waist yaw joint kept free (``robot.waist_yaw``) in the reduced model, or None
        self.waist = m.getJointId(waist) if waist is not None else None
        #: +1 where the waist joint's axis is +z in the walking posture, −1 where it is −z
        self.waist_sign = 1.0
        self.data = m.createData()
        self.q_walk = np.concatenate(
            [q_walk[:7]]
            + [
                [q_walk[full.joints[full.getJointId(m.names[j])].idx_q]]
                for j in range(2, m.njoints)
            ]  # noqa: E501
        )
        # the reduced model's leg joints, by side, hip first
        self.joints = {s: [m.getJointId(n) for n in desc.legs[s]] for s in SIDES}
        self.idx_q = {s: [m.joints[j].idx_q for j in self.joints[s]] for s in SIDES}
        self.idx_v = {s: [m.joints[j].idx_v for j in self.joints[s]] for s in SIDES}
        ankle = {s: m.getJointId(desc.legs[s][5]) for s in SIDES}  # the last leg joint
        self.ankle = ankle
        pin.forwardKinematics(m, self.data, self.q_walk.copy())
        self.R_ankle = {s: self.data.oMi[ankle[s]].rotation.copy() for s in SIDES}
        self.names = tuple(desc.legs["left"] + desc.legs["right"])
        self.lower = np.array([m.lowerPositionLimit[i] for s in SIDES for i in self.idx_q[s]])
        self.upper = np.array([m.upperPositionLimit[i] for s in SIDES for i in self.idx_q[s]])
        R_base = self.data.oMi[1].rotation.copy()
        self.legs = {
            s: _LegChain(m, self.joints[s], R_base, self.R_ankle[s], self.q_walk[self.idx_q[s]])
            for s in SIDES
        }
        self.method = {
            s: "analytic" if self.legs[s].closed is not None else "numerical" for s in SIDES
        }
        self.why = {s: self.legs[s].why for s in SIDES}
        if self.waist is not None:
            a = self.data.oMi[self.waist].rotation @ _joint_axis(m.joints[self.waist])
            self.waist_sign = 1.0 if a[2] > 0 else -1.0

    def solve(self, t_s: np.ndarray, base: np.ndarray, ankles: dict[str, np.ndarray]):
        """(N, 12) leg joint angles, left leg then right, hip first, rad.

        Args:
            t_s: (N,) time, s (for the error messages).
            base: (N, 3) the base's position, m. ankles: side -> (N, 3) positions of each
                leg's last joint (the planner's ankle point), m.

        Raises:
            UnreachablePose: the first sample (left leg first) with no answer whose FK meets
                the target to ``FK_TOL_M`` and ``FK_TOL_RAD`` (out of reach).
        """
        base = np.asarray(base, dtype=float)
        out = np.empty((len(t_s), 12))
        for col, s in enumerate(SIDES):
            leg = self.legs[s]
            target = leg.to_h(base, np.asarray(ankles[s], dtype=float))
            if leg.closed is not None:
                q, ok = leg.closed.solve(target)
                e_p, e_r = leg.errors(q, target)
                solved = ok & (e_p < self.TOL) & (e_r < self.TOL)
                q[:, ~ok] = leg.q_walk[:, None]
                if not solved.all():  # rare: Newton refines the closed form
                    q, solved = self._newton(leg, q, target, ~solved)
            else:
                q, solved = self._newton(leg, self._guess(leg, target), target)
            if not solved.all():  # Newton's last step may still be within the tolerances
                e_p, e_r = leg.errors(q[:, ~solved], target[:, ~solved])
                solved[~solved] = (e_p <= FK_TOL_M) & (e_r <= FK_TOL_RAD)  # NaN is not
            if not solved.all():
                self._unreachable(s, t_s, base, ankles[s], int(np.argmin(solved)))
            out[:, 6 * col : 6 * col + 6] = q.T
        return out

    def _guess(self, leg: _LegChain, target: np.ndarray) -> np.ndarray:
        """Starting angles (6, N) for Newton along the trajectory ``target`` (3, N): every
        ``STRIDE``-th sample solved from the walking posture, the others interpolated."""
        n = target.shape[1]
        q = np.repeat(leg.q_walk[:, None], n, axis=1)
        if n < 4 * self.STRIDE:
            return q
        coarse = np.unique(np.r_[np.arange(0, n, self.STRIDE), n - 1])
        qc, ok = self._newton(leg, q[:, coarse], target[:, coarse])
        if ok.any():
            k = np.arange(n)
            q = np.stack([np.interp(k, coarse[ok], qc[j, ok]) for j in range(6)])
        return q

    def _newton(self, leg: _LegChain, q: np.ndarray, target: np.ndarray, todo=None):
        """Newton on the samples ``todo`` ((N,) bool, all if ``None``) from ``q`` (6, N); those
        left unsolved start again from their nearest solved neighbour's answer, until a round
        solves none. Returns q (6, N) and which samples are solved (those not in ``todo``
        count as solved)."""
        q = q.copy()
        solved = np.zeros(q.shape[1], dtype=bool) if todo is None else ~todo
        idx = np.flatnonzero(~solved)
        for rnd in range(self.ROUNDS):
            q[:, idx], ok = leg.newton(q[:, idx], target[:, idx], self.TOL, self.ITERATIONS)
            solved[idx[ok]] = True
            idx = idx[~ok]
            good = np.flatnonzero(solved)
            if idx.size == 0 or good.size == 0 or (rnd > 0 and not ok.any()):
                break
            # the nearest solved sample, the earlier one on a tie
            pos = np.clip(np.searchsorted(good, idx), 1, good.size) - 1
            nxt = np.minimum(pos + 1, good.size - 1)
            near = np.where(np.abs(good[nxt] - idx) < np.abs(good[pos] - idx), good[nxt], good[pos])
            q[:, idx] = q[:, near]
        return q, solved

    def _unreachable(self, side: str, t_s, base, ankles, k: int):
        from .errors import UnreachablePose

        reach = self.params.thigh_length_m + self.params.shank_length_m
        leg = self.legs[side]
        hip = base[k] + leg.t_BH  # the leg's first joint
        dist = float(np.linalg.norm(np.asarray(ankles[k]) - hip))
        raise UnreachablePose(side, float(t_s[k]), dist, reach)

    def _solve_newton(self, t_s: np.ndarray, base: np.ndarray, ankles: dict[str, np.ndarray]):
        """The former solver, kept as the tests' reference: per sample and leg, Newton steps on
        pinocchio's ``log6`` pose error of the last joint and its joint Jacobian (in the
        joint's frame) until the error norm is below 1e-10, warm started from the previous
        sample. Same arguments, result and errors as :meth:`solve`, about 0.07 ms a sample."""
        import pinocchio as pin

        from .errors import UnreachablePose

        m, d = self.model, self.data
        n = len(t_s)
        out = np.empty((n, 12))
        for col, s in enumerate(SIDES):
            iq, iv, aj = self.idx_q[s], self.idx_v[s], self.ankle[s]
            q = self.q_walk.copy()
            for k in range(n):
                q[:3] = base[k]
                target = pin.SE3(self.R_ankle[s], ankles[s][k])
                for _ in range(self.ITERATIONS):
                    pin.forwardKinematics(m, d, q)
                    err = pin.log6(d.oMi[aj].actInv(target)).vector
                    if err @ err < self.TOL**2:
                        break
                    J = pin.computeJointJacobian(m, d, q, aj)[:, iv]
                    q[iq] += np.linalg.solve(J, err)
                else:
                    reach = self.params.thigh_length_m + self.params.shank_length_m
                    hip = np.asarray(d.oMi[self.joints[s][0]].translation)
                    dist = float(np.linalg.norm(ankles[s][k] - hip))
                    raise UnreachablePose(s, float(t_s[k]), dist, reach)
                out[k, 6 * col : 6 * col + 6] = q[iq]
        return out

    def check_ranges(self, t_s: np.ndarray, q: np.ndarray) -> None:
        """Every joint within the description's ``<limit lower upper>``, or
        :class:`InfeasibleGait` naming the leg, the joint, the angle and the time."""
        from .errors import InfeasibleGait
        from .kinematics import range_violation

        hit = range_violation(q, self.lower, self.upper)
        if hit is not None:
            k, j, bound = hit
            side = SIDES[j // 6]
            raise InfeasibleGait(
                f"joint range of the {side} leg's {self.names[j]} (robot description)",
                float(q[k, j]),
                float(bound),
                "rad",
                f"at t = {t_s[k]:.3f} s",
            )


@cache
def leg_ik_of(robot) -> LegIK:
    """The :class:`LegIK` of a config's described ``robot`` (cached per setting)."""
    return LegIK(robot)


def link_motions(robot, base: np.ndarray, q: np.ndarray, waist: np.ndarray | None = None) -> list:
    """Every body of a described robot along a planned motion, for
    :func:`antislip.multibody.whole_body`: mass centre (N, 3) and orientation (N, 3, 3) per
    body of the model reduced to the base and the legs (the locked joints' bodies, arms and
    head included, merged into their parents at ``robot.posture``: exact, since they do not
    move). ``base``: (N, 3) base positions; ``q``: (N, 12) leg joints, left then right;
    ``waist``: (N,) the waist yaw joint's angle (``robot.waist_yaw``; 0 if None), rad, which
    turns the upper body (the waist's body, with everything above it merged in).

    The base keeps the walking posture's orientation; each leg's bodies come from its
    :class:`_LegChain` (pinocchio's fixed placements and the joint rotations, all samples at
    once), equal to pinocchio's own forward kinematics (``_link_motions_pinocchio``, tested).
    """
    from .multibody import Link, LinkMotion

    ik = leg_ik_of(robot)
    m = ik.model
    base = np.asarray(base, dtype=float)
    q = np.asarray(q, dtype=float)
    n = len(base)
    R_base = ik.legs["left"].R_wH @ m.jointPlacements[ik.joints["left"][0]].rotation.T
    frames = {1: (base.T, np.broadcast_to(R_base[:, :, None], (3, 3, n)))}
    if ik.waist is not None:  # on the base: its placement, turned about its axis by φ
        jw = ik.waist
        pl = m.jointPlacements[jw]
        phi = np.zeros(n) if waist is None else np.asarray(waist, dtype=float)
        axis = _joint_axis(m.joints[jw])
        sign = 1.0 if (R_base @ pl.rotation @ axis)[2] > 0 else -1.0  # φ is about +z
        R0 = np.broadcast_to((R_base @ pl.rotation)[:, :, None], (3, 3, n))
        frames[jw] = (base.T + (R_base @ pl.translation)[:, None], _turn(R0, axis, sign * phi))
    for col, s in enumerate(SIDES):
        leg = ik.legs[s]
        t0 = base.T + leg.t_BH[:, None]
        for j, (p, R) in zip(ik.joints[s], leg.joint_frames(q[:, 6 * col : 6 * col + 6].T)):
            frames[j] = (t0 + leg.R_wH @ p, np.tensordot(leg.R_wH, R, axes=(1, 0)))
    bodies = [j for j in range(1, m.njoints) if m.inertias[j].mass > 0]
    if not set(bodies) <= set(frames):
        return _link_motions_pinocchio(robot, base, q, waist)
    out = []
    for j in bodies:
        inertia = m.inertias[j]
        lever = np.asarray(inertia.lever, dtype=float)
        p, R = frames[j]
        c = (p + _apply(R, lever)).T
        link = Link(m.names[j], float(inertia.mass), lever, np.asarray(inertia.inertia))
        R_n = np.ascontiguousarray(R.transpose(2, 0, 1))
        out.append(LinkMotion(link, np.ascontiguousarray(c), R_n))
    return out


def _link_motions_pinocchio(
    robot, base: np.ndarray, q: np.ndarray, waist: np.ndarray | None = None
) -> list:
    """:func:`link_motions` by pinocchio's forward kinematics, sample by sample (the reference
    the vectorised one is tested against, and its fallback for a tree it does not cover)."""
    import pinocchio as pin

    from .multibody import Link, LinkMotion

    ik = leg_ik_of(robot)
    m, d = ik.model, ik.model.createData()
    bodies = [j for j in range(1, m.njoints) if m.inertias[j].mass > 0]
    n = len(base)
    c = np.empty((len(bodies), n, 3))
    R = np.empty((len(bodies), n, 3, 3))
    qq = ik.q_walk.copy()
    cols = ik.idx_q["left"] + ik.idx_q["right"]
    levers = [np.asarray(m.inertias[j].lever) for j in bodies]
    jw = None if ik.waist is None else m.joints[ik.waist].idx_q
    for k in range(n):
        qq[:3] = base[k]
        qq[cols] = q[k]
        if jw is not None:
            qq[jw] = 0.0 if waist is None else ik.waist_sign * waist[k]
        pin.forwardKinematics(m, d, qq)
        for i, j in enumerate(bodies):
            M = d.oMi[j]
            R[i, k] = M.rotation
            c[i, k] = M.translation + M.rotation @ levers[i]
    out = []
    for i, j in enumerate(bodies):
        inertia = m.inertias[j]
        link = Link(m.names[j], float(inertia.mass), levers[i], np.asarray(inertia.inertia))
        out.append(LinkMotion(link, c[i], R[i]))
    return out
