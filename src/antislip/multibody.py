"""Whole-body (multibody) ZMP and support-ankle moments of a planned joint motion.

The three-mass model (Sec. 2) lumps the thighs into the pendulum and the shank and foot into a
point at the ankle. Here every link is a rigid body with the config's mass, mass centre and
inertia: trunk (pelvis frame), and per leg thigh, shank and foot, placed by the planner's own
forward kinematics (:func:`antislip.kinematics.leg_fk`). Velocities and accelerations come from
central finite differences at the plan's sample period.

The moment the floor must supply about a point P (cf. Eq. 2, plus the links' rotation):

    M_P = Σ_i (c_i − P) × m_i (c̈_i + g e_z) + Σ_i ḣ_i,   ḣ_i = I_i ω̇_i + ω_i × I_i ω_i,

with I_i the world-frame inertia about the mass centre c_i. The ZMP is the floor point where
M_x = M_y = 0:

    p_x = [Σ (x_i F_iz − z_i F_ix) − Σ ḣ_iy] / Σ F_iz,
    p_y = [Σ (y_i F_iz − z_i F_iy) + Σ ḣ_ix] / Σ F_iz,

F_i = m_i (c̈_i + g e_z). The yaw moment on the support foot is M_z about its ankle (Eq. 9's
multibody counterpart: M_z of the static support foot is zero, the support shank's is kept).
The Table 1 robot's model is compiled (:mod:`antislip._multibody_kernels`, numba);
``_COMPILED = False`` runs the numpy functions below, the reference it is tested against.
"""

from __future__ import annotations

import threading
from dataclasses import dataclass

import numpy as np

from . import _multibody_kernels as _k
from .config import Config
from .kinematics import leg_fk, rot_z

__all__ = ["Link", "LinkMotion", "robot_links", "link_motion", "WholeBody", "whole_body"]

#: ``False`` computes the Table 1 robot's whole-body model with the numpy functions of this
#: module (``_table1_link_motion``, ``_spin_rate``, ...): the reference the tests compare the
#: compiled :func:`antislip._multibody_kernels.table1_dynamics` against. Not a setting.
_COMPILED = True


@dataclass(frozen=True)
class Link:
    """One rigid link: name, mass (kg), mass centre in its frame (m), principal inertia (kg m²)."""

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


def robot_links(cfg: Config) -> dict[str, Link]:
    """The seven links of the robot from the resolved config."""
    r = cfg.robot
    s, g = r.segments, r.geometry
    m_foot = r.mass.shank_foot * s.foot_mass_fraction
    m_shank = r.mass.shank_foot - m_foot
    links = {"trunk": Link("trunk", r.mass.trunk, np.array(s.trunk_com), np.array(s.trunk_inertia))}
    if r.waist_yaw:  # the pelvis and the upper body that turns on it (robot.waist)
        f = r.waist.upper_body_fraction
        com, inertia = np.array(s.trunk_com), np.array(s.trunk_inertia)
        links = {
            "trunk": Link("trunk", (1 - f) * r.mass.trunk, com, (1 - f) * inertia),
            "upper_body": Link("upper_body", f * r.mass.trunk, com, f * inertia),
        }
    for side in ("left", "right"):
        links[f"{side}_thigh"] = Link(
            f"{side}_thigh",
            r.mass.thigh,
            np.array([0.0, 0.0, -s.thigh_com_fraction * g.thigh_length]),
            np.array(s.thigh_inertia),
        )
        links[f"{side}_shank"] = Link(
            f"{side}_shank",
            m_shank,
            np.array([0.0, 0.0, -s.shank_com_fraction * g.shank_length]),
            np.array(s.shank_inertia),
        )
        links[f"{side}_foot"] = Link(
            f"{side}_foot", m_foot, np.array(s.foot_com), np.array(s.foot_inertia)
        )
    return links


@dataclass(frozen=True)
class LinkMotion:
    """A link's motion: mass centre c (N, 3) and orientation R (N, 3, 3) in the world."""

    link: Link
    c: np.ndarray
    R: np.ndarray


def link_motion(
    cfg: Config,
    pelvis: np.ndarray,
    q: np.ndarray,
    trunk_yaw: np.ndarray | None = None,
    waist: np.ndarray | None = None,
) -> list[LinkMotion]:
    """The links' mass centres and orientations along the motion: the Table 1 robot's seven
    links (eight with ``robot.waist_yaw``), or a described robot's bodies
    (:func:`antislip.robot_model.link_motions`). ``trunk_yaw`` (N,), rad: the trunk's yaw on
    a turning walk; ``waist`` (N,), rad: the upper body's angle on the pelvis (0 if None)."""
    if cfg.robot.description is not None:
        from .robot_model import link_motions

        return link_motions(cfg.robot, pelvis, q, waist)
    return _table1_link_motion(cfg, pelvis, q, trunk_yaw, waist)


def _table1_link_motion(
    cfg: Config,
    pelvis: np.ndarray,
    q: np.ndarray,
    trunk_yaw: np.ndarray | None = None,
    waist: np.ndarray | None = None,
) -> list[LinkMotion]:
    """Place every link from the pelvis trajectory (upright trunk, turned by ``trunk_yaw``)
    and the joint angles.

    Args:
        cfg: resolved config.
        pelvis: (N, 3) pelvis position, m.
        q: (N, 12) joint angles (left leg then right), rad.
    """
    g = cfg.robot.geometry
    links = robot_links(cfg)
    n = pelvis.shape[0]
    if trunk_yaw is None:
        eye = np.broadcast_to(np.eye(3), (n, 3, 3))
        out = [LinkMotion(links["trunk"], pelvis + links["trunk"].com, eye)]
        R_p = np.eye(3)
    else:
        R_p = rot_z(trunk_yaw)
        out = [LinkMotion(links["trunk"], pelvis + R_p @ links["trunk"].com, R_p)]
    if "upper_body" in links:  # turned by the waist about the pelvis's z axis
        up = links["upper_body"]
        psi = (np.zeros(n) if trunk_yaw is None else trunk_yaw) + (
            np.zeros(n) if waist is None else waist
        )
        R_u = rot_z(psi)
        out.append(LinkMotion(up, pelvis + R_u @ up.com, R_u))
    for leg, (side, sign) in enumerate((("left", 1.0), ("right", -1.0))):
        hip = pelvis + R_p @ np.array([0.0, sign * g.hip_width / 2, 0.0])
        fk = leg_fk(q[:, 6 * leg : 6 * leg + 6], hip, R_p, g.thigh_length, g.shank_length)
        for part, origin, R in (
            ("thigh", hip, fk["R_world_thigh"]),
            ("shank", fk["p_world_knee"], fk["R_world_shank"]),
            ("foot", fk["p_world_ankle"], fk["R_world_foot"]),
        ):
            lk = links[f"{side}_{part}"]
            out.append(LinkMotion(lk, origin + R @ lk.com, R))
    return out


def _second_difference(x: np.ndarray, dt: float) -> np.ndarray:
    a = np.zeros_like(x)
    a[1:-1] = (x[2:] - 2.0 * x[1:-1] + x[:-2]) / (dt * dt)
    return a


def _angular_velocity(R: np.ndarray, dt: float) -> np.ndarray:
    """ω from central differences: [ω]× = Ṙ Rᵀ (world frame), (N, 3)."""
    dR = np.zeros_like(R)
    dR[1:-1] = (R[2:] - R[:-2]) / (2.0 * dt)

    def w(i: int, j: int) -> np.ndarray:  # (Ṙ Rᵀ)_ij
        return np.einsum("nk,nk->n", dR[:, i, :], R[:, j, :])

    return 0.5 * np.stack([w(2, 1) - w(1, 2), w(0, 2) - w(2, 0), w(1, 0) - w(0, 1)], axis=1)


def _spin_rate(m: LinkMotion, dt: float) -> np.ndarray:
    """ḣ = I ω̇ + ω × I ω about the mass centre, world frame, (N, 3)."""
    w = _angular_velocity(m.R, dt)
    wd = np.zeros_like(w)
    wd[1:-1] = (w[2:] - w[:-2]) / (2.0 * dt)

    # I_world v = R I Rᵀ v (I principal (3,) or a full (3, 3) matrix in the link frame)
    inertia = np.asarray(m.link.inertia)

    def iw(v: np.ndarray) -> np.ndarray:
        local = np.einsum("nji,nj->ni", m.R, v)
        local = local @ inertia.T if inertia.ndim == 2 else local * inertia
        return np.einsum("nij,nj->ni", m.R, local)

    return iw(wd) + np.cross(w, iw(w))


@dataclass(frozen=True)
class WholeBody:
    """Whole-body dynamics of a planned motion.

    Attributes:
        zmp: (N, 2) multibody ZMP, m.
        force: (N, 3) Σ m_i (c̈_i + g e_z): the floor's total reaction force, N.
        moment_origin: (N, 3) M about the world origin (the formula above with P = 0), N*m.
        links: the link motions used.
        link_force, link_moment_origin: per link name, its F_i and M_0,i (N, 3).
    """

    zmp: np.ndarray
    force: np.ndarray
    moment_origin: np.ndarray
    links: list[LinkMotion]
    link_force: dict[str, np.ndarray]
    link_moment_origin: dict[str, np.ndarray]

    def moment_about(self, p_world: np.ndarray, names: list[str] | None = None) -> np.ndarray:
        """M_P = M_0 − P × F of all links (or of the named ones), (N, 3), N*m."""
        P = np.asarray(p_world, dtype=float)
        if names is None:
            return self.moment_origin - np.cross(P, self.force)
        m0 = sum(self.link_moment_origin[k] for k in names)
        f = sum(self.link_force[k] for k in names)
        return m0 - np.cross(P, f)


def whole_body(
    cfg: Config,
    pelvis: np.ndarray,
    q: np.ndarray,
    dt: float,
    trunk_yaw: np.ndarray | None = None,
    waist: np.ndarray | None = None,
) -> WholeBody:
    """Multibody ZMP and floor wrench of a joint motion (see module docstring); ``trunk_yaw``
    (N,), rad, turns the trunk (a turning walk), ``waist`` (N,), rad, the upper body on it."""
    if _COMPILED and cfg.robot.description is None:
        return _table1_whole_body(cfg, pelvis, q, dt, trunk_yaw, waist)
    gvec = np.array([0.0, 0.0, cfg.planner.gravity])
    motions = link_motion(cfg, pelvis, q, trunk_yaw, waist)
    F = np.zeros_like(pelvis)
    M0 = np.zeros_like(pelvis)
    lf, lm = {}, {}
    for m in motions:
        f = m.link.mass * (_second_difference(m.c, dt) + gvec)
        mo = np.cross(m.c, f) + _spin_rate(m, dt)
        lf[m.link.name], lm[m.link.name] = f, mo
        F += f
        M0 += mo
    zmp = np.column_stack([-M0[:, 1] / F[:, 2], M0[:, 0] / F[:, 2]])
    return WholeBody(
        zmp=zmp, force=F, moment_origin=M0, links=motions, link_force=lf, link_moment_origin=lm
    )


def _table1_whole_body(
    cfg: Config,
    pelvis: np.ndarray,
    q: np.ndarray,
    dt: float,
    trunk_yaw: np.ndarray | None,
    waist: np.ndarray | None,
    keep_links: bool = True,
) -> WholeBody:
    """:func:`whole_body` of the Table 1 robot in one compiled pass
    (:func:`antislip._multibody_kernels.table1_dynamics`): the same links, placement and
    sums as ``_table1_link_motion`` and the loop of :func:`whole_body`. Without
    ``keep_links`` the links and their wrenches go to this thread's reused scratch (warm in
    the cache; the result's ``links`` and per-link dicts are empty)."""
    g = cfg.robot.geometry
    links = list(robot_links(cfg).values())  # trunk, [upper_body], left leg, right leg
    inertia = np.array([lk.inertia for lk in links], dtype=float)  # (L, 3): principal
    pelvis = np.ascontiguousarray(pelvis, dtype=float)
    n, nl = pelvis.shape[0], len(links)
    upper = links[1].name == "upper_body"
    # one block for all the outputs: freed and allocated again round after round, it stays
    # in the heap (separate arrays were handed back to the system and faulted in again)
    size = nl * n
    blk = np.empty(n * (18 * nl + 6)) if keep_links else _SCRATCH.take(n * (18 * nl + 6))
    c, R = blk[: 3 * size].reshape(nl, n, 3), blk[3 * size : 12 * size].reshape(nl, n, 3, 3)
    f, mo = (
        blk[12 * size : 15 * size].reshape(nl, n, 3),
        blk[15 * size : 18 * size].reshape(nl, n, 3),
    )
    F, M0 = blk[18 * size : 18 * size + 3 * n].reshape(n, 3), blk[18 * size + 3 * n :].reshape(n, 3)
    F[:], M0[:] = 0.0, 0.0
    _k.table1_dynamics(
        pelvis,
        np.ascontiguousarray(q, dtype=float),
        np.zeros(n) if trunk_yaw is None else np.ascontiguousarray(trunk_yaw, dtype=float),
        np.zeros(n) if waist is None else np.ascontiguousarray(waist, dtype=float),
        trunk_yaw is not None,
        upper,
        np.array([1.0 * g.hip_width / 2, -1.0 * g.hip_width / 2]),
        float(g.thigh_length),
        float(g.shank_length),
        np.array([lk.mass for lk in links], dtype=float),
        np.array([lk.com for lk in links], dtype=float),
        inertia,
        float(dt),
        float(cfg.planner.gravity),
        c,
        R,
        f,
        mo,
        F,
        M0,
    )
    zmp = np.column_stack([-M0[:, 1] / F[:, 2], M0[:, 0] / F[:, 2]])
    if not keep_links:  # (F and M0 copied out of the scratch)
        return WholeBody(zmp, F.copy(), M0.copy(), [], {}, {})
    motions = [LinkMotion(lk, c[i], R[i]) for i, lk in enumerate(links)]
    return WholeBody(
        zmp=zmp,
        force=F,
        moment_origin=M0,
        links=motions,
        link_force={lk.name: f[i] for i, lk in enumerate(links)},
        link_moment_origin={lk.name: mo[i] for i, lk in enumerate(links)},
    )


def _floor_wrench(
    cfg: Config,
    pelvis: np.ndarray,
    q: np.ndarray,
    dt: float,
    trunk_yaw: np.ndarray | None = None,
    waist: np.ndarray | None = None,
) -> WholeBody:
    """:func:`whole_body` for the planner's multibody rounds, which read the ZMP and the
    moments (``zmp``, ``force``, ``moment_origin``, :meth:`WholeBody.moment_about` of all links)
    and not the links: the Table 1 robot's without them (the same values, its links written
    to a reused scratch), a described robot's the same as :func:`whole_body`."""
    if _COMPILED and cfg.robot.description is None:
        return _table1_whole_body(cfg, pelvis, q, dt, trunk_yaw, waist, keep_links=False)
    return whole_body(cfg, pelvis, q, dt, trunk_yaw, waist)


class _Scratch(threading.local):
    """Each thread's reused block for :func:`_floor_wrench`'s links, never part of a result.
    Past ``MAX`` floats (a long walk's) a call gets a fresh array, so none is kept."""

    MAX = 1 << 23  # floats, 64 MB (a 6-step walk's links take ~8 MB)

    def __init__(self) -> None:
        self.block = np.empty(0)

    def take(self, size: int) -> np.ndarray:
        """A float64 array of ``size`` (its values whatever the last call left)."""
        if size > self.MAX:
            return np.empty(size)
        if self.block.size < size:
            self.block = np.empty(size)
        return self.block[:size]


_SCRATCH = _Scratch()
