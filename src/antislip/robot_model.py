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

Frames: the world frame of the walking posture, x forward, z up, origin on the floor midway
between the ankles. SI units.
"""

from __future__ import annotations

import math
import os
import re
from dataclasses import asdict, dataclass, field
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
    "load_description",
    "derive",
    "robot_parameters",
    "package_dirs",
    "SOLE_TOLERANCE_M",
]

#: Points of the foot's collision geometry this close to its lowest point form the sole, m.
SOLE_TOLERANCE_M = 0.002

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
class RobotParameters:
    """What the planner needs of a robot, derived from its description (see the module doc).

    Masses in kg; lengths in m; ``*_com_m`` are (x, y, z) in the walking posture's world frame;
    per-leg values are the mean of both legs. ``leg_joints`` and the limits are per side, hip
    first; ``joint_axes`` names each leg joint's axis in the neutral pose (``yaw``, ``roll``,
    ``pitch``).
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


def derive(
    desc: RobotDescription,
    *,
    stance_reach_fraction: float = 0.84,
    sole_polygon: tuple[tuple[float, float], ...] | None = None,
) -> RobotParameters:
    """The robot's planning parameters (module docstring), from its description."""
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
    )


@cache
def _parameters(description, left, right, posture, fraction, polygon) -> RobotParameters:
    desc = load_description(description, {"left": left, "right": right}, dict(posture))
    return derive(desc, stance_reach_fraction=fraction, sole_polygon=polygon)


# ---------------------------------------------------------------------------------------------
# inverse kinematics of the legs


class LegIK:
    """Inverse kinematics of a described robot's legs along a trajectory.

    The model is reduced to the floating base and the twelve leg joints (the others locked at
    ``robot.posture``). For each leg and sample, Newton steps on the pose error of the leg's
    last joint (the planner's ankle point; pinocchio's ``log6`` and joint Jacobian, in the
    joint's frame) solve for the six leg joints, warm started from the previous sample, so a
    smooth trajectory needs one or two steps a sample. Works for any joint order: no closed form
    is assumed. It loops over the samples in Python (about 0.07 ms a sample for both legs): the
    one planner stage that is not vectorised yet.

    Targets: the base (root joint) position with the walking posture's orientation, and each
    leg's last joint at a position with the walking posture's orientation (feet flat).
    """

    TOL = 1e-10  # pose error norm at which a sample is solved (m and rad)
    ITERATIONS = 30

    def __init__(self, robot) -> None:
        import pinocchio as pin

        self.params = robot_parameters(robot)
        desc = load_description(robot.description, {"left": robot.feet.left,
                                "right": robot.feet.right}, dict(robot.posture))  # fmt: skip
        full = desc.model
        q_walk = np.asarray(self.params.q_walking)
        leg_names = set(desc.legs["left"] + desc.legs["right"])
        lock = [
            j
            for j in range(2, full.njoints)
            if full.names[j] not in leg_names and full.joints[j].nq > 0
        ]
        self.model = pin.buildReducedModel(full, lock, q_walk)
        m = self.model
        self.data = m.createData()
        self.q_walk = np.concatenate(
            [q_walk[:7]]
            + [[q_walk[full.joints[full.getJointId(m.names[j])].idx_q]] for j in range(2, m.njoints)]  # noqa: E501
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

    def solve(self, t_s: np.ndarray, base: np.ndarray, ankles: dict[str, np.ndarray]):
        """(N, 12) leg joint angles, left leg then right, hip first.

        Args:
            t_s: (N,) time, s (for the error messages).
            base: (N, 3) the base's position, m. ankles: side -> (N, 3) ankle pitch joint
                positions, m.

        Raises:
            UnreachablePose: a sample whose Newton steps do not converge (out of reach).
        """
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


def link_motions(robot, base: np.ndarray, q: np.ndarray) -> list:
    """Every body of a described robot along a planned motion, for
    :func:`antislip.multibody.whole_body`: mass centre (N, 3) and orientation (N, 3, 3) per
    body of the model reduced to the base and the legs (the locked joints' bodies, arms and
    head included, merged into their parents at ``robot.posture``: exact, since they do not
    move). ``base``: (N, 3) base positions; ``q``: (N, 12) leg joints, left then right."""
    import pinocchio as pin

    from .multibody import Link, LinkMotion

    ik = leg_ik_of(robot)
    m, d = ik.model, ik.data
    bodies = [j for j in range(1, m.njoints) if m.inertias[j].mass > 0]
    n = len(base)
    c = np.empty((len(bodies), n, 3))
    R = np.empty((len(bodies), n, 3, 3))
    qq = ik.q_walk.copy()
    cols = ik.idx_q["left"] + ik.idx_q["right"]
    levers = [np.asarray(m.inertias[j].lever) for j in bodies]
    for k in range(n):
        qq[:3] = base[k]
        qq[cols] = q[k]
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
