"""Footholds and phase timing of a straight walk, sampled at dt.

The robot starts standing with the ankles at (0, ±w/2), left at +y. After ``t_stand`` it
shifts its weight onto the left foot over ``t_start_shift`` (double support), then takes
``steps`` swings, the right foot first: swing i (1-based) lands at x = i·S, so the first swing
travels S and the others a full stride D = 2S. With ``closing_step`` a last swing brings the
trailing foot alongside the leading one (travel S). Each swing lasts the single-support time
T(1 − r); the double support between swings lasts T·r. The walk ends with a long final double
support (``t_final_ds``), the ZMP moving to the midpoint of the last two footholds, then stands
for ``t_end_stand``. Phase durations are rounded to whole samples.

Turning (``turn_per_step`` θ ≠ 0, beyond the paper): the walk's centre line is an arc of radius
R = S/θ. After swing i the centre is c_i = (R sin iθ, R (1 − cos iθ)) with heading ψ_i = iθ
(the turn's centre at (0, R)), and each foothold is c_i + R_z(ψ_i) (0, ±w/2) with yaw ψ_i, so
the arc length between centres is S; with S = 0 the robot turns in place about the origin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "Swing",
    "Timeline",
    "build_timeline",
    "foothold_pose",
    "move_footholds",
    "LEFT",
    "RIGHT",
    "DOUBLE",
]

DOUBLE, LEFT, RIGHT = 0, 1, 2  # values of the ``support`` array


@dataclass(frozen=True)
class Swing:
    """One swing phase.

    Attributes:
        leg: 0 left, 1 right (the swinging leg).
        k0: sample index of lift-off; touch-down is at k0 + n.
        n: number of sample intervals of the swing.
        p_from, p_to: (3,) ankle position at lift-off and touch-down, m.
        p_support: (3,) support ankle position, m.
        yaw_from, yaw_to, yaw_support: the swing foot's yaw at lift-off and touch-down and the
            support foot's, rad (0 on a straight walk).
    """

    leg: int
    k0: int
    n: int
    p_from: np.ndarray
    p_to: np.ndarray
    p_support: np.ndarray
    yaw_from: float = 0.0
    yaw_to: float = 0.0
    yaw_support: float = 0.0

    @property
    def turns(self) -> bool:
        """Whether the swing turns or moves sideways (not the paper's straight swing)."""
        return self.yaw_to != self.yaw_from or self.p_to[1] != self.p_from[1]

    @property
    def chord(self) -> float:
        """Length of the swing ankle's straight path in the floor plane, m."""
        return float(np.hypot(self.p_to[0] - self.p_from[0], self.p_to[1] - self.p_from[1]))

    @property
    def distance(self) -> float:
        """Forward travel D of the swing ankle, m."""
        return float(self.p_to[0] - self.p_from[0])

    @property
    def dy(self) -> float:
        """Δy = y_swg − y_sup, m."""
        return float(self.p_from[1] - self.p_support[1])


@dataclass(frozen=True)
class Timeline:
    """Sampled timing of the walk.

    Attributes:
        t: (N,) sample times, s.
        dt: s.
        support: (N,) 0 double support, 1 left, 2 right.
        swings: the swing phases in order.
        p_world_ankle_static: (2, N, 3) ankle positions assuming feet only move in swings
            (each foot holds its last foothold; swings are filled in by the planner), m.
        zmp_knots: (K, 3) rows (t, x, y) of the piecewise-linear ZMP reference, s and m.
        t_ss: single-support duration actually used, s. t_ds: double support, s.
        yaw_static: (2, N) feet's yaw tracks like ``p_world_ankle_static``, rad; ``None`` on a
            straight walk.
    """

    t: np.ndarray
    dt: float
    support: np.ndarray
    swings: tuple[Swing, ...]
    p_world_ankle_static: np.ndarray
    zmp_knots: np.ndarray
    t_ss: float
    t_ds: float
    yaw_static: np.ndarray | None = None

    @property
    def turns(self) -> bool:
        """Whether any swing turns (``gait.turn_per_step`` ≠ 0)."""
        return self.yaw_static is not None


def foothold_pose(i: int, leg: int, step_length: float, step_width: float, turn: float):
    """Position (x, y) and yaw of foothold i (the centre after i steps) of ``leg`` (0 left),
    on the arc of radius S/θ (module docstring), m and rad."""
    psi = i * turn
    side = 0.5 * step_width if leg == 0 else -0.5 * step_width
    if turn == 0.0:
        return i * step_length, side, 0.0
    rad = step_length / turn
    cx, cy = rad * np.sin(psi), rad * (1.0 - np.cos(psi))
    return float(cx - side * np.sin(psi)), float(cy + side * np.cos(psi)), float(psi)


def build_timeline(
    *,
    step_length: float,
    step_width: float,
    steps: int,
    cycle: float,
    double_support_ratio: float,
    ankle_height: float,
    dt: float,
    t_stand: float,
    t_start_shift: float,
    t_final_ds: float,
    t_end_stand: float,
    closing_step: bool = True,
    turn_per_step: float = 0.0,
) -> Timeline:
    """Footholds, support phases and ZMP knots of a straight walk (see module docstring)."""
    n_ss = max(int(round(cycle * (1 - double_support_ratio) / dt)), 1)
    n_ds = max(int(round(cycle * double_support_ratio / dt)), 1)
    n_stand = int(round(t_stand / dt))
    n_shift = max(int(round(t_start_shift / dt)), 1)
    n_final = max(int(round(t_final_ds / dt)), 1)
    n_end = int(round(t_end_stand / dt))
    half_w = step_width / 2
    feet = np.array([[0.0, half_w, ankle_height], [0.0, -half_w, ankle_height]])
    yaws = [0.0, 0.0]
    knots = [(0.0, 0.0, 0.0), (n_stand * dt, 0.0, 0.0)]
    k = n_stand + n_shift
    knots.append((k * dt, feet[0, 0], feet[0, 1]))
    swings = []
    segments = []  # (k_start, k_end, support)
    segments.append((0, k, DOUBLE))
    n_swings = steps + 1 if closing_step else steps
    for i in range(1, n_swings + 1):
        leg = 1 if i % 2 == 1 else 0  # right first
        sup = 1 - leg
        p_from = feet[leg].copy()
        if turn_per_step == 0.0:
            p_to = np.array([min(i, steps) * step_length, feet[leg, 1], ankle_height])
            swings.append(Swing(leg, k, n_ss, p_from, p_to, feet[sup].copy()))
        else:
            x, y, yaw = foothold_pose(min(i, steps), leg, step_length, step_width, turn_per_step)
            p_to = np.array([x, y, ankle_height])
            swings.append(
                Swing(leg, k, n_ss, p_from, p_to, feet[sup].copy(), yaws[leg], yaw, yaws[sup])
            )
            yaws[leg] = yaw
        segments.append((k, k + n_ss, LEFT if sup == 0 else RIGHT))
        knots.append(((k + n_ss) * dt, 0.0, 0.0))  # the support foot (_knot_xy below)
        feet[leg] = p_to
        k += n_ss
        if i < n_swings:
            segments.append((k, k + n_ds, DOUBLE))
            k += n_ds
            knots.append((k * dt, 0.0, 0.0))  # the foot just landed, the next support
    segments.append((k, k + n_final + n_end + 1, DOUBLE))
    k += n_final
    knots.append((k * dt, 0.0, 0.0))  # the midpoint of the last footholds
    k += n_end
    knots.append((k * dt, 0.0, 0.0))
    n = k + 1
    knots_a = np.array(knots)
    knots_a[3:, 1:] = _knot_xy(swings)
    t = np.arange(n) * dt
    support = np.zeros(n, dtype=np.int8)
    for k0, k1, s in segments:
        support[k0 : min(k1, n)] = s
    # Touch-down samples belong to double support (both feet on the floor).
    for sw in swings:
        support[sw.k0 + sw.n] = DOUBLE if sw.k0 + sw.n < n else support[-1]
    start = np.array([[0.0, half_w, ankle_height], [0.0, -half_w, ankle_height]])
    return Timeline(
        t=t,
        dt=dt,
        support=support,
        swings=tuple(swings),
        p_world_ankle_static=_static_tracks(swings, start, n),
        zmp_knots=knots_a,
        t_ss=n_ss * dt,
        t_ds=n_ds * dt,
        yaw_static=None if turn_per_step == 0.0 else _static_yaw(swings, n),
    )


def _static_yaw(swings, n: int) -> np.ndarray:
    """(2, n) feet's yaw assuming they turn only in swings (as :func:`_static_tracks`), rad."""
    yaw = np.zeros((2, n))
    for leg in (0, 1):
        lands = [sw for sw in swings if sw.leg == leg]
        for sw, nxt in zip(lands, lands[1:] + [None]):
            yaw[leg, sw.k0 + sw.n : None if nxt is None else nxt.k0 + nxt.n] = sw.yaw_to
    return yaw


def _knot_xy(swings) -> np.ndarray:
    """(2·len(swings) + 1, 2) positions of the ZMP knots after the weight shift: per swing
    the support foot at its touch-down and (but after the last) the foot just landed at the
    end of the double support; then the midpoint of the last footholds, twice."""
    xy = []
    for i, sw in enumerate(swings):
        xy.append(sw.p_support[:2])
        if i < len(swings) - 1:
            xy.append(sw.p_to[:2])
    last = swings[-1]
    mid = 0.5 * (last.p_to[:2] + last.p_support[:2])
    return np.array([*xy, mid, mid])


def _static_tracks(swings, start: np.ndarray, n: int) -> np.ndarray:
    """(2, n, 3) ankle tracks assuming feet move only in swings: each foot holds its foothold
    from its touch-down until its next one (the swings are filled in by the planner), m."""
    ankles = np.empty((2, n, 3))
    for leg in (0, 1):
        ankles[leg] = start[leg]
        lands = [sw for sw in swings if sw.leg == leg]
        for sw, nxt in zip(lands, lands[1:] + [None]):  # each foothold until the next one
            ankles[leg, sw.k0 + sw.n : None if nxt is None else nxt.k0 + nxt.n] = sw.p_to
    return ankles


def move_footholds(tl: Timeline, first: int, p_world_xy: np.ndarray) -> Timeline:
    """``tl`` with swings ``first``, ``first + 1``, … landing at the rows of ``p_world_xy``
    ((m, 2), m) and every later foothold moved by the last row's change (the rest of the walk
    translated with it). Each swing's lift-off and support positions follow; timing, heights
    and the support phases are unchanged. The ZMP knots and static tracks are rebuilt."""
    xy = np.atleast_2d(np.asarray(p_world_xy, dtype=float))
    start = tl.p_world_ankle_static[:, 0].copy()
    feet = start.copy()
    swings = []
    delta = np.zeros(3)
    for i, sw in enumerate(tl.swings):
        if i >= first:
            if i - first < xy.shape[0]:
                delta = np.array([*(xy[i - first] - sw.p_to[:2]), 0.0])
            p_to = sw.p_to + delta
        else:
            p_to = sw.p_to
        swings.append(
            Swing(
                sw.leg,
                sw.k0,
                sw.n,
                feet[sw.leg].copy(),
                p_to,
                feet[1 - sw.leg].copy(),
                sw.yaw_from,
                sw.yaw_to,
                sw.yaw_support,
            )
        )
        feet[sw.leg] = p_to
    knots = tl.zmp_knots.copy()
    knots[3:, 1:] = _knot_xy(swings)
    return Timeline(
        t=tl.t,
        dt=tl.dt,
        support=tl.support,
        swings=tuple(swings),
        p_world_ankle_static=_static_tracks(swings, start, tl.t.size),
        zmp_knots=knots,
        t_ss=tl.t_ss,
        t_ds=tl.t_ds,
        yaw_static=tl.yaw_static,
    )
