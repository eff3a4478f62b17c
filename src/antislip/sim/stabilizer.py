"""Balance stabilizer of a position-controlled humanoid, reading only the robot's sensors.

The plan (:class:`antislip.planner.GaitPlan`) gives the reference: the pendulum CoM c_ref, the
whole-robot ZMP p_ref, the feet and the joints. At each control step (``sim.timestep``) the
stabilizer reads the IMU, the ankle F/T sensors and the encoders, estimates the floating base
(:mod:`antislip.sim.estimator`) and corrects the reference so that the robot keeps its balance.
It corrects balance only, never heading: the trunk's and the feet's yaw are what the study
measures, so no yaw error is fed back, and the reference is re-anchored to the support foot's
*measured* pose (position and yaw) at each lift-off, so the walk follows the robot's actual
heading.

1. **DCM feedback** (Englsberger, Ott & Albu-Schäffer 2015, "Three-dimensional bipedal walking
   control based on divergent component of motion"; Kajita et al. 2010, "Biped walking
   stabilization based on linear inverted pendulum tracking"). With ω = √(g / z_c) and the
   pendulum CoM c (the plan's: the pelvis plus a fixed offset), the DCM ξ = c + ċ/ω obeys
   ξ̇ = ω(ξ − p_pend). The desired pendulum ZMP

       p_pend,d = p_pend,ref + (1 + k_ξ/ω)(ξ̂ − ξ_ref)

   gives the error dynamics δξ̇ = −k_ξ δξ. The swing leg follows its plan, so the whole robot's
   ZMP moves by m_pend / m_total of the pendulum's: p_d = p_ref + (m_pend/m_total) δp_pend,d.
2. **ZMP distribution** (Caron et al. 2019, "Stair climbing stabilization of the HRP-4 humanoid
   robot using whole-body admittance control", Sec. IV): in single support the support foot
   takes p_d; in double support the normal force is split by the position of p_d along the line
   between the ankles (share α to the left foot) and each foot's CoP target is its ankle shifted
   by p_d's offset from that line. Every CoP target is clamped inside its sole, less
   ``zmp_margin``; p_d becomes the force-weighted mean of the clamped targets.
3. **CoM admittance** (Caron 2019, Sec. IV-D). A stiff position-controlled robot on flat feet
   follows its commanded motion, so its ZMP is that of the commanded motion: the ZMP moves
   only when the commanded CoM does, p ≈ c − c̈/ω². The commanded CoM offset Δc (added to the
   pelvis) therefore follows the *measured* ZMP error, Δc̈ = A_c (p_meas − p_d): if the
   floor pushes ahead of where the DCM law wants it, the CoM accelerates forward, which moves
   the ZMP back. With the measured ZMP only what the contacts can realise moves the CoM. (The
   LIPM's own inverse, Δc̈ = ω²(δĉ − δp_pend,d), would track p_d without measuring it, but
   a desired ZMP that no contact can give, a foot not yet down, then accelerates the command
   away, and it drives the robot's sway on its sole pads (~3 Hz): it falls in every case
   tried. A_c above ~ω²·m/m_pend (~20/s²) meets the same sway; 5/s² is the default.)
4. **Foot damping control** (Kajita 2010, ankle torque control; Caron 2019, Eq. 8): each loaded
   foot's measured ankle torque τ_m (floor on foot, about the ankle, from the F/T sensor) is
   driven to the torque of its CoP target, τ_d = (r_cop,d × F)_xy, by rotating the foot against
   the shank: Δθ̇ = −A_cop (τ_d − τ_m) − Δθ / T_leak (roll, pitch). This keeps the measured CoP
   near its target and the sole flat on its pads. Its default admittance is small: moving the
   CoP off the ankle lowers the sole's yaw friction (a CoP 50 mm forward leaves ~0.6 μN r̄), and
   at twice the default the 50-stride Case 1 walk slips 10x more (0.105° against 0.010°).
5. **Foot force difference control** (Kajita 2010, Sec. 3.3): in double support the difference
   of the two feet's normal forces is driven to the distributed one by moving the feet
   vertically in opposite directions, Δż_L = −K_f e/2, Δż_R = +K_f e/2 with
   e = (f_L,d − f_R,d) − (f_L − f_R), each offset leaking back with T_leak,z.
6. **Landing and lift-off on measured contact.** Contact comes from the F/T normal force
   (:mod:`antislip.sim.estimator`, the swinging foot's own inertia taken out). A foot that
   touches down early (in the second half of its swing) supports from that instant: the ZMP
   distribution uses it, while it finishes the plan's last millimetres of vertical descent (the
   plan's landing phase: its forward motion is over, so an early contact has no speed along the
   floor). A foot that has not touched down at its planned touch-down keeps descending at
   ``landing_speed``, at most ``landing_depth_max`` below the plan. A foot lifts off only when
   the other foot carries ``liftoff_load_fraction`` of the measured weight: until then the
   plan's clock waits (at most ``liftoff_wait_max`` per lift-off).

7. **Push detection, replanning and step adjustment** (``sim.step_adjustment``; ``auto``, the
   default: on where the replanner can replan the plan).
   - *The push detector.* A push is what the measured ZMP does not explain. The LIPM with an
     external force f on the pendulum mass is ξ̇ = ω(ξ − p_pend) + f/(m_pend ω), so the push
     residual, plan frame,

         r_k = (1 − dt/T_r) r_{k−1} + (ξ̂_k − ξ̂_{k−1}) − ω dt (ξ̂_k − p̂_pend,k),

     gains J/(m_pend ω) while a push of impulse J acts (T_r = ``PUSH_LEAK_S``). The pendulum's
     ZMP is read from the measured one: p̂_pend = p_pend,plan + (p_meas − p_model,plan) / (m_pend
     / m), the legs following their plan (p_model: the ZMP of the planned motion, so an
     uncompensated plan's swing is no push). r restarts at each re-anchoring and runs only once
     the contacts have held ``PUSH_SETTLE_S``: at an impact, or a sole rocking onto its edge,
     the measured ZMP jumps while the estimate settles (Case 2 reads 6 cm there after 30 ms,
     1.5 cm after 60). A residual over the sole's share (below) on either axis is a push: it
     opens the step adjustment for two steps, and the window goes on while the DCM error is
     over that share. On the default gait's four cases and Romeo's 1 s walk the residual stays
     under 1.9 cm (x) and 1.4 cm (y), against shares of 4.8 and 2.5 cm (Romeo 2.1 and 1.1 cm,
     its residual under 0.7 cm); a walk nothing pushes makes no replan, and plays as the
     stabilizer alone to the bit. (The DCM error alone is no trigger: Romeo's sits 1 cm to
     the side at each mid double support, where its DCM lags the fast-moving reference by
     ~15 ms, and Case 4 rocks on its sole edges; stepping on those made Romeo drift and fall
     and Case 4 slip 23.7° instead of 2.7°.)
   - *The triggers, once a push opened them.* When the estimated DCM error ξ̂ − ξ_ref is more
     than the sole can take, ``step_ankle_share`` of the room between the ankle and the sole's
     edge (less ``zmp_margin``, in the pendulum's units), divided by 1 + k_ξ/ω, the rest of the
     walk is replanned (:func:`antislip.replanner.replan`) with a foothold moved:
     mid-way through a double support, both feet on the floor (an estimate taken while a foot
     bounces at its impact is not one to step on), moving the next swing's foothold; in single
     support, on the support foot alone, when the error has been over that share for
     ``PUSH_CONFIRM_S``, moving the foot in the air while it still moves forward.
   - *The step.* The foothold moves by the error the ankle does not take, grown by e^{ωT} until
     that foot lands (capture-point step adjustment, Englsberger et al. 2015; Khadiv et al.
     2016), and every later foothold with it, within ``step_change_max`` and the soles'
     clearance (``STEP_CLEARANCE_M``). When the yaw limit bounds the swing's travel the
     foothold goes where the limit allows, unless that is against the capture step, or, for a
     step sideways only, makes the step shorter or longer by more than the sole's share (then
     the plan is kept); other refusals retry with half the step, a quarter, none. A replan
     that would move no foothold by more than ``STEP_MIN_M`` is not made: the plan is kept
     and the feedback (items 1-5) takes the error.
   - *The replanned reference* starts from the plan's CoM position and a DCM that takes only
     the part of the error its moved foothold captures, per axis min(|δξ|, |Δ| e^{−ωT}) for a
     foothold moved by Δ (none along an axis it does not move on); the rest, the ankle's share
     included, stays with the feedback, which is already taking it. (Replanning from the whole
     estimated DCM puts all of it into the reference's CoM velocity, which the stiff joints
     then play: where the step cannot take that error, the reference itself falls, where the
     plan's own reference and the feedback recover.)
   The replan's ZMP offset is the DCM law of item 1 planned ahead, with the same k_ξ, clipped
   to what the soles take (``clip_zmp``). The feed-forward and the ankle Jacobians are
   recomputed from the replanned sample to the touch-down after next (the next replan, if
   any, comes first).

The rate of the corrections is not fed to the servos' damping: a step in them (at a
touch-down, a re-anchoring) would become a torque spike of kv·Δq/dt.
The corrections reach the joints by differential inverse kinematics about the planned
configuration, Δq_leg = J_leg⁻¹ (Δx_foot − Δx_pelvis), with the plan's ankle Jacobians
(:class:`antislip.sim.controllers.JointReference`). Units SI; the "plan frame" is the plan's
world frame, mapped onto the estimated world by the support-foot anchor W (x, y, yaw).
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from ..config import Config
from ..errors import AntislipError, InfeasibleGait
from ..planner import GaitPlan
from ..replanner import CoMState, replan_walk, splice, window
from ..swing import landing_samples
from .controllers import JointReference
from .estimator import StateEstimator
from .sensors import SensorReading

__all__ = ["Stabilizer", "LOG_NAMES"]

SWING_SETTLE_S = 0.03  # [s] time constant that clears a lifted foot's offsets
REPLAN_GAP_S = 0.05  # [s] after a replan, the next one a push triggers waits at least this
#: [m] a replan that moves no foothold by more than this is not made (item 7): the landing's
#: own scatter (the feet land within millimetres of the plan), and the soles' 5 mm clearance
STEP_MIN_M = 0.005
#: [m] a moved foothold keeps its sole this far from the support sole's side
STEP_CLEARANCE_M = 0.005
#: [s] the push residual runs once the feet's contacts have held this long (an impact, a sole
#: rocking onto its edge, is not a push: the measured ZMP jumps while the estimate settles)
PUSH_SETTLE_S = 0.06
#: [s] the push residual's leak: a push lasts a few tenths of a second, a model mismatch's
#: residual is small and steady
PUSH_LEAK_S = 0.2
#: [s] after the push: how long the DCM error must exceed the sole's share to replan in the air
PUSH_CONFIRM_S = 0.02
#: the stabilizer's own time series (``SimResult.controller``): name -> shape of one sample
LOG_NAMES = {
    "zmp_desired": (2,),
    "dcm_error": (2,),
    "com_error": (2,),
    "com_offset": (2,),
    "foot_dz": (2,),
    "foot_dtheta": (2, 2),
    "com_estimated": (3,),
    "contact": (2,),
    "waiting": (),
    "push_residual": (2,),
}
_LOG_SIZE = sum(int(np.prod(s)) for s in LOG_NAMES.values())


def _clamp(v: float, lo: float, hi: float) -> float:
    return lo if v < lo else hi if v > hi else v


def _in_box(dx: float, dy: float, bx: tuple, yaw: float | None) -> tuple[float, float]:
    """The offset (dx, dy), plan frame, clamped to the box (x_lo, x_hi, y_lo, y_hi) of a foot
    frame turned by ``yaw`` (None: the plan's axes, a straight walk)."""
    if yaw is None:
        return _clamp(dx, bx[0], bx[1]), _clamp(dy, bx[2], bx[3])
    c, s = math.cos(yaw), math.sin(yaw)
    u, v = _clamp(c * dx + s * dy, bx[0], bx[1]), _clamp(-s * dx + c * dy, bx[2], bx[3])
    return c * u - s * v, s * u + c * v


def _shrunk(lo: float, hi: float, margin: float) -> tuple[float, float]:
    """[lo, hi] shrunk by ``margin`` at both ends (to its midpoint at most)."""
    mid = 0.5 * (lo + hi)
    return min(lo + margin, mid), max(hi - margin, mid)


class Stabilizer:
    """The stabilizer of the module docstring.

    Args:
        plan: the plan to play.
        ref: its joint reference (targets, feed-forward, ankle Jacobians).
        estimator: the floating-base estimator (sensors only).
        cfg: the configuration (``sim.stabilizer``, the robot).
        n_max: control steps to log at most.
        sole_polygon: (k, 2) the sole's contact area in the left ankle's frame, m (the
            right foot's is its mirror image); the desired CoP stays in its bounding box
            shrunk by ``sim.stabilizer.zmp_margin``.
        reference_of: the joint reference of a stretch of a plan (feed-forward, Jacobians),
            for the replanned stretches; ``None`` (or ``sim.step_adjustment: false``): no
            replanning.
    """

    name = "stabilized"

    def __init__(
        self,
        plan: GaitPlan,
        ref: JointReference,
        estimator: StateEstimator,
        cfg: Config,
        n_max: int,
        sole_polygon: np.ndarray,
        reference_of: Callable[[GaitPlan], JointReference] | None = None,
    ) -> None:
        st = cfg.sim.stabilizer
        r = cfg.robot
        self.est = estimator
        self.dt = dt = float(plan.dt)
        self.omega = math.sqrt(cfg.planner.gravity / r.com_height)
        self.m_ratio = r.m_pend / r.m_total
        self.gain_xi = 1.0 + st.dcm_gain / self.omega
        poly = np.asarray(sole_polygon, dtype=float)
        (x0, y0), (x1, y1) = poly.min(axis=0), poly.max(axis=0)
        xm, ym = _shrunk(x0, x1, st.zmp_margin), _shrunk(y0, y1, st.zmp_margin)
        # per foot (x_lo, x_hi, y_lo, y_hi) of the desired CoP about its ankle; both feet: the
        # box both allow about the point between the ankles
        self.box = ((*xm, *ym), (*xm, -ym[1], -ym[0]))
        self.box2 = (*xm, max(ym[0], -ym[1]), min(ym[1], -ym[0]))
        self.o_com = (np.asarray(plan.com[0]) - np.asarray(plan.pelvis[0])).copy()
        self.a_cop = st.cop_admittance
        self.leak_foot = dt / st.foot_leak_time
        self.k_force = st.force_admittance
        self.leak_h = dt / st.height_leak_time
        self.a_com = st.com_admittance
        self.dc_max = st.com_offset_max
        self.settle = dt / SWING_SETTLE_S
        self.lift_frac = st.liftoff_load_fraction
        self.wait_max = int(round(st.liftoff_wait_max / dt))
        self.depth_max = st.landing_depth_max
        self.step_down = st.landing_speed * dt
        # the plan, as arrays (and lists, for scalar reads) the loop indexes
        self.n = plan.t.size
        self.com = plan.com[:, :2].tolist()
        self.com_vel = plan.com_vel[:, :2].tolist()
        self.zmp_ref = plan.zmp_ref.tolist()
        self.zmp_model = plan.zmp_model.tolist()
        self.zmp_pend = plan.zmp_pend.tolist()
        self.ankle_xy = np.stack([plan.ankle_left[:, :2], plan.ankle_right[:, :2]])
        # the feet's planned yaw (a turning walk), (N, 2) rows; None on a straight walk
        self.foot_yaw = None if plan.yaw is None else plan.yaw[:, :2].tolist()
        self.ankle_acc = np.ascontiguousarray(
            np.stack([plan.ankle_acc_left, plan.ankle_acc_right], axis=1)
        )  # (N, 2, 3)
        self.jinv = ref.jac_inv  # (N, 2, 6, 6)
        self.u_move, self.u_wait = ref.u, ref.u_hold  # servo targets, moving / waiting
        self.swings = plan.timeline.swings
        swing_of = np.full((2, self.n), -1, dtype=np.int64)
        landing = np.zeros((2, self.n), dtype=bool)
        for s, sw in enumerate(self.swings):
            swing_of[sw.leg, sw.k0 : sw.k0 + sw.n] = s
            landing[sw.leg, sw.k0 + (sw.n + 1) // 2 : sw.k0 + sw.n] = True  # second half
        self.swing_of = swing_of.T.tolist()  # [j][leg]
        self.landing = landing.T.tolist()
        self.liftoff = {sw.k0: s for s, sw in enumerate(self.swings)}
        # state
        self.j = 0
        self._played = -1
        self.dc = [0.0, 0.0]  # CoM (pelvis) offset, plan frame, m
        self.dcd = [0.0, 0.0]  # its rate, m/s
        self.dz = [0.0, 0.0]  # foot height offsets, m
        self.dth = [[0.0, 0.0], [0.0, 0.0]]  # foot roll / pitch offsets, rad
        self.late = [False, False]
        self.wait = 0
        self.W = (0.0, 0.0, 1.0, 0.0)  # plan -> estimated world: tx, ty, cos yaw, sin yaw
        self.k = 0
        self._log = np.full((n_max, _LOG_SIZE), np.nan)
        # replanning at the touch-downs (item 7)
        self.plan = plan  # the walk as played, and planned ahead
        self.reference_of = reference_of
        # mid-way through each double support: both feet carry, the estimate has settled
        n_mid = max(int(round(plan.timeline.t_ds / dt)) // 2, 1)
        self.replan_at = (
            {sw.k0 + sw.n + n_mid: s for s, sw in enumerate(self.swings)}
            if self.reference_of
            else {}
        )
        self.over = 0  # control steps the DCM error has been more than the sole can take
        if self.reference_of is not None:
            self.u_move, self.u_wait = self.u_move.copy(), self.u_wait.copy()
            self.jinv = self.jinv.copy()
            self.ankle_xy = self.ankle_xy.copy()
        self.ref_valid = self.n  # the joint reference is the plan's up to here
        self.k_dcm = st.dcm_gain if st.dcm_gain > 0 else 1e-3
        self.step_max = st.step_change_max
        # the DCM error the replanned ZMP offset takes (pendulum units), per axis
        room = np.array([min(x1 - 0.0, 0.0 - x0), min(y1 - 0.0, 0.0 - y0)]) - st.zmp_margin
        self.xi_room = np.maximum(room, 0.0) * st.step_ankle_share / self.m_ratio
        self.xi_room /= 1.0 + self.k_dcm / self.omega
        self.sole_width = float(y1 - y0)
        self.replans: list[dict] = []
        self.last_replan = -(10**9)
        self.replan_gap = int(round(REPLAN_GAP_S / dt))
        self.confirm = max(int(round(PUSH_CONFIRM_S / dt)), 1)
        self.n_land = landing_samples(cfg.gait.landing_time, dt)
        # the push detector (item 7)
        self.push_res = [0.0, 0.0]  # the push residual r, plan frame, m
        self.xi_prev: tuple[float, float] | None = None  # the last estimated DCM, plan frame
        self.p_pend_meas = tuple(plan.zmp_pend[0])  # the pendulum ZMP read from the F/T, m
        self.leak_push = dt / PUSH_LEAK_S
        self.contact_prev = (True, True)
        self.contact_held = 0  # control steps the contacts have held
        self.settle_push = int(round(PUSH_SETTLE_S / dt))
        self.push_until = -1  # step adjustment is open up to this plan sample
        n_ds = int(round(plan.timeline.t_ds / dt))
        self.push_window = 2 * (self.swings[0].n + n_ds) if self.swings else 0  # two steps

    # ------------------------------------------------------------------ helpers
    def _anchor(self, leg: int, p_world_ankle, R_world_foot: np.ndarray, j: int) -> None:
        """W from the support foot's measured pose against its planned pose."""
        yaw = math.atan2(R_world_foot[leg, 1, 0], R_world_foot[leg, 0, 0])
        if self.foot_yaw is not None:
            yaw -= self.foot_yaw[j][leg]
        c, s = math.cos(yaw), math.sin(yaw)
        ax, ay = self.ankle_xy[leg, j]
        self.W = (
            p_world_ankle[leg][0] - (c * ax - s * ay),
            p_world_ankle[leg][1] - (s * ax + c * ay),
            c,
            s,
        )

    def _replan(self, j: int, c: tuple[float, float], v: tuple[float, float], s: int) -> None:
        """Item 7 at plan sample j, from the estimated CoM (c, v), plan frame: the foothold of
        swing s may move (the next swing at a touch-down, the one in the air after a push)."""
        dt, om = self.dt, self.omega
        xi = np.array([c[0] + v[0] / om, c[1] + v[1] / om])
        cref, vref = np.array(self.com[j]), np.array(self.com_vel[j])
        dxi = xi - (cref + vref / om)
        swings = self.plan.timeline.swings
        if s >= len(swings):
            return  # no foothold left to move
        nxt = swings[s]
        excess = dxi - np.clip(dxi, -self.xi_room, self.xi_room)
        grow = math.exp(om * (nxt.k0 + nxt.n - j) * dt)
        step = np.clip(excess * grow, -self.step_max, self.step_max)
        step[1] = self._clear(nxt, step[1])
        if not np.any(np.abs(step) > STEP_MIN_M):
            return  # no foothold moves: the plan is kept, the feedback takes the error
        xi_ref = cref + vref / om
        res, why, d, tried = None, "", step.copy(), 0
        scales = [0.5, 0.25, 0.0]
        while res is None and tried < 6:
            tried += 1
            if not np.any(np.abs(d) > STEP_MIN_M):
                break  # cut down to no step: the plan is kept
            # the replanned reference takes the DCM error its moved foothold captures (the
            # step shrunk back by e^{ωT}); the rest, the ankle's share too, stays with the
            # feedback
            taken = np.sign(dxi) * np.minimum(np.abs(dxi), np.abs(d) / grow)
            state = CoMState.from_dcm(self.plan, float(self.plan.t[j]), xi_ref + taken)
            try:
                res = replan_walk(
                    self.plan,
                    float(self.plan.t[j]),
                    state,
                    [nxt.p_to[:2] + d],
                    None,
                    self.k_dcm,
                    clip_zmp=True,
                )
                step = d
            except AntislipError as exc:  # a limit refused it: adjust, or keep the plan
                why = str(exc)
                if (
                    isinstance(exc, InfeasibleGait)
                    and "travel" in exc.limit
                    and (math.isfinite(exc.available))
                ):
                    # the slip limit bounds the swing's travel: land where it allows (1 mm in)
                    d = d.copy()
                    d[0] += (
                        exc.available
                        - exc.required
                        - math.copysign(1e-3, exc.required - exc.available)
                    )
                    d[0] = float(np.clip(d[0], -self.step_max, self.step_max))
                    if d[0] * step[0] < 0.0 or (step[0] == 0.0 and abs(d[0]) > self.xi_room[0]):
                        # against the capture step, or (a step sideways only) shorter or longer
                        # by more than the ankle takes: keep the plan (feedback alone)
                        break
                elif scales:
                    d = step * scales.pop(0)
                    d[1] = self._clear(nxt, d[1])
                else:
                    break
        self.replans.append(
            {
                "t_s": float(self.plan.t[j]),
                "dcm_error_m": dxi.tolist(),
                "step_m": step.tolist() if res is not None else None,
                "failed": None if res is not None else why,
            }
        )
        if res is None:
            return
        p = self.plan = splice(self.plan, res.plan, res.timeline)
        self.com[j:] = p.com[j:, :2].tolist()
        self.com_vel[j:] = p.com_vel[j:, :2].tolist()
        self.zmp_ref[j:] = p.zmp_ref[j:].tolist()
        self.zmp_model[j:] = p.zmp_model[j:].tolist()
        self.zmp_pend[j:] = p.zmp_pend[j:].tolist()
        self.ankle_xy[:, j:] = np.stack([p.ankle_left[j:, :2], p.ankle_right[j:, :2]])
        self.ankle_acc[j:] = np.stack([p.ankle_acc_left[j:], p.ankle_acc_right[j:]], axis=1)
        self._reference_from(j)

    def _clear(self, sw, dy: float) -> float:
        """A lateral foothold change dy of swing sw, limited so its sole clears the support
        sole by ``STEP_CLEARANCE_M``."""
        side = 1.0 if sw.leg == 0 else -1.0  # the left foot lands left of its support
        gap_min = self.sole_width + STEP_CLEARANCE_M
        if side * (sw.p_to[1] + dy - sw.p_support[1]) < gap_min:
            return float(sw.p_support[1] + side * gap_min - sw.p_to[1])
        return float(dy)

    def _reference_from(self, j: int) -> None:
        """The joint reference of samples j up to the touch-down after the next one."""
        tds = [sw.k0 + sw.n for sw in self.plan.timeline.swings if sw.k0 + sw.n > j]
        end = tds[1] + 1 if len(tds) > 1 else self.n
        a = max(j - 2, 0)  # two samples before: central differences at j (the feed-forward)
        ref = self.reference_of(window(self.plan, a, end))
        self.u_move[j:end] = ref.u[j - a :]
        self.u_wait[j:end] = ref.u_hold[j - a :]
        self.jinv[j:end] = ref.jac_inv[j - a :]
        self.ref_valid = end

    # ------------------------------------------------------------------ interface
    @property
    def plan_index(self) -> int:
        return self._played

    @property
    def done(self) -> bool:
        return self._played >= self.n - 1

    def log(self) -> dict[str, np.ndarray]:
        out, c = {}, 0
        rows = self._log[: self.k]
        for name, shape in LOG_NAMES.items():
            size = int(np.prod(shape))
            out[name] = rows[:, c : c + size].reshape((-1, *shape))
            c += size
        out["contact"] = out["contact"] == 1.0
        out["waiting"] = out["waiting"] == 1.0
        return out

    def command(self, k: int, reading: SensorReading, truth=None) -> np.ndarray:
        dt, j = self.dt, self.j
        est = self.est.update(reading, truth, self.ankle_acc[j])
        contact, fz = est.contact, est.fz_n
        swing_of, landing = self.swing_of[j], self.landing[j]
        # -- lift-off on measured load: the plan's clock waits for the other foot
        waiting = False
        s_lift = self.liftoff.get(j)
        if s_lift is not None:
            sup = 1 - self.swings[s_lift].leg
            f_tot = max(fz[0] + fz[1], 1e-9)
            if not (contact[sup] and fz[sup] >= self.lift_frac * f_tot) and (
                self.wait < self.wait_max
            ):
                waiting = True
                self.wait += 1
            else:
                self.wait = 0
                self._anchor(sup, est.p_world_ankle, est.R_world_foot, j)
                self.xi_prev = None  # the plan frame moved: no difference across it
        # -- estimated pendulum CoM and its DCM error, in the plan frame
        tx, ty, cw, sw_ = self.W
        oc = (est.R_world_base @ self.o_com).tolist()
        pb, vb, om = est.p_world_base, est.v_world_base, est.omega_world
        cwx, cwy, cwz = pb[0] + oc[0], pb[1] + oc[1], pb[2] + oc[2]
        vwx = vb[0] + om[1] * oc[2] - om[2] * oc[1]
        vwy = vb[1] + om[2] * oc[0] - om[0] * oc[2]
        cx, cy = cw * (cwx - tx) + sw_ * (cwy - ty), -sw_ * (cwx - tx) + cw * (cwy - ty)
        vx, vy = cw * vwx + sw_ * vwy, -sw_ * vwx + cw * vwy
        ccx0, ccy0 = self.com[j]
        # the DCM error over the sole's share, per axis (> 0: more than the sole can take)
        ex = abs(cx - ccx0 + (vx - self.com_vel[j][0]) / self.omega) - self.xi_room[0]
        ey = abs(cy - ccy0 + (vy - self.com_vel[j][1]) / self.omega) - self.xi_room[1]
        if j < self.push_until and (ex > 0 or ey > 0):
            self.push_until = j + self.push_window  # not recovered yet: the window goes on
        pushed = j < self.push_until  # after a push (the detector below): steps may move
        if j in self.replan_at and pushed and not waiting:  # a touch-down: the next foothold
            s_td = self.replan_at.pop(j)
            # more than the sole can take; both feet on the floor (an estimate taken while a
            # foot bounces is not one to step on)
            settled = contact[0] and contact[1]
            if settled and (ex > 0 or ey > 0):
                self._replan(j, (cx, cy), (vx, vy), s_td + 1)
                self.last_replan = j
        elif pushed and self.reference_of is not None and swing_of[0] + swing_of[1] >= -1:
            # single support: a DCM error more than the sole can take for PUSH_CONFIRM_S is a
            # push: the foot in the air moves (while it still moves forward)
            s_air = max(swing_of)
            sw_air = self.swings[s_air]
            clean = contact[1 - sw_air.leg] and not contact[sw_air.leg]  # on one foot only
            self.over = self.over + 1 if (clean and (ex > 0 or ey > 0)) else 0
            if (
                self.over >= self.confirm
                and j - self.last_replan >= self.replan_gap
                and j < sw_air.k0 + sw_air.n - self.n_land - self.confirm  # still moving
            ):
                self._replan(j, (cx, cy), (vx, vy), s_air)
                self.last_replan = j
                self.over = 0
        else:
            self.over = 0
        if j >= self.ref_valid and self.reference_of is not None:
            self._reference_from(j)  # after a replan the rest is the replanned walk's
        rvx, rvy = (0.0, 0.0) if waiting else self.com_vel[j]
        ccx, ccy = self.com[j]
        dcx, dcy = cx - ccx, cy - ccy
        dxi_x = dcx + (vx - rvx) / self.omega
        dxi_y = dcy + (vy - rvy) / self.omega
        zrx, zry = self.zmp_ref[j]
        gm = self.m_ratio * self.gain_xi
        pdx, pdy = zrx + gm * dxi_x, zry + gm * dxi_y
        # -- ZMP distribution over the feet in contact that support (stance, or landed early)
        stance = [i for i in (0, 1) if contact[i] and (swing_of[i] < 0 or landing[i])]
        a, cop_m = [], []
        for i, ((r00, r10), (px_, py_)) in enumerate(
            zip(est.R_world_foot[:, :2, 0].tolist(), est.cop_foot)
        ):
            ax_, ay_ = est.p_world_ankle[i][0] - tx, est.p_world_ankle[i][1] - ty
            a.append((cw * ax_ + sw_ * ay_, -sw_ * ax_ + cw * ay_))
            # the measured CoP (foot frame) in the plan frame: turned by the foot's yaw
            # relative to W (a foot that slipped since the last anchoring, or the other foot)
            nrm = math.hypot(r00, r10)
            cd = (r00 * cw + r10 * sw_) / nrm
            sd = (r10 * cw - r00 * sw_) / nrm
            cop_m.append((cd * px_ - sd * py_, sd * px_ + cd * py_))
        cop_d = [(0.0, 0.0), (0.0, 0.0)]
        share = [0.0, 0.0]
        fy = self.foot_yaw[j] if self.foot_yaw is not None else None
        if len(stance) == 2:
            (lx, ly), (rx, ry) = a
            ex, ey = lx - rx, ly - ry
            den = max(ex * ex + ey * ey, 1e-12)
            alpha = _clamp(((pdx - rx) * ex + (pdy - ry) * ey) / den, 0.0, 1.0)
            plx, ply = rx + alpha * ex, ry + alpha * ey
            share = [alpha, 1.0 - alpha]
            yaw2 = None if fy is None else 0.5 * (fy[0] + fy[1])
            off = _in_box(pdx - plx, pdy - ply, self.box2, yaw2)
            cop_d = [off, off]
            pdx, pdy = plx + off[0], ply + off[1]
        elif len(stance) == 1:
            i = stance[0]
            yaw1 = None if fy is None else fy[i]
            cop_d[i] = _in_box(pdx - a[i][0], pdy - a[i][1], self.box[i], yaw1)
            pdx, pdy = a[i][0] + cop_d[i][0], a[i][1] + cop_d[i][1]
            share[i] = 1.0
        # -- CoM admittance on the measured ZMP: Δc̈ = A_c (p_meas − p_d)
        dc, dcd = self.dc, self.dcd
        f_s = sum(fz[i] for i in stance if fz[i] > 0.0)
        if f_s > 0.0:
            pmx = sum(fz[i] * (a[i][0] + cop_m[i][0]) for i in stance if fz[i] > 0.0)
            pmy = sum(fz[i] * (a[i][1] + cop_m[i][1]) for i in stance if fz[i] > 0.0)
            dcd[0] += self.a_com * (pmx / f_s - pdx) * dt
            dcd[1] += self.a_com * (pmy / f_s - pdy) * dt
            # the pendulum's ZMP, read from the measured one (the legs follow their plan)
            zmx, zmy = self.zmp_model[j]
            zpx, zpy = self.zmp_pend[j]
            self.p_pend_meas = (
                zpx + (pmx / f_s - zmx) / self.m_ratio,
                zpy + (pmy / f_s - zmy) / self.m_ratio,
            )
        # -- push detector: r ← (1 − dt/T_r) r + Δξ̂ − ω dt (ξ̂ − p̂_pend), once contacts held
        held = (bool(contact[0]), bool(contact[1]))
        if held != self.contact_prev:
            self.contact_prev, self.contact_held = held, 0
        else:
            self.contact_held += 1
        r = self.push_res
        xhx, xhy = cx + vx / self.omega, cy + vy / self.omega
        xp = self.xi_prev
        if self.contact_held < self.settle_push or f_s <= 0.0:
            r[0] = r[1] = 0.0
        elif xp is not None:
            lk = 1.0 - self.leak_push
            r[0] = lk * r[0] + (xhx - xp[0]) - self.omega * dt * (xhx - self.p_pend_meas[0])
            r[1] = lk * r[1] + (xhy - xp[1]) - self.omega * dt * (xhy - self.p_pend_meas[1])
            if abs(r[0]) > self.xi_room[0] or abs(r[1]) > self.xi_room[1]:
                self.push_until = j + self.push_window  # a push: step adjustment opens
        self.xi_prev = (xhx, xhy)
        for c in (0, 1):
            dc[c] += dcd[c] * dt
            if abs(dc[c]) > self.dc_max:
                dc[c] = math.copysign(self.dc_max, dc[c])
                dcd[c] = 0.0
        # -- foot damping control: Δθ̇ = −A_cop (τ_d − τ_m) − Δθ / T_leak (roll, pitch)
        dth, dz = self.dth, self.dz
        for i in (0, 1):
            if i in stance and share[i] > 0.0:
                f = fz[i] if fz[i] > 0.0 else 0.0
                cop = cop_m[i]
                e_x = f * (cop_d[i][1] - cop[1])  # τ_x,d − τ_x,m
                e_y = -f * (cop_d[i][0] - cop[0])  # τ_y,d − τ_y,m
                dth[i][0] -= self.a_cop[0] * e_x * dt + self.leak_foot * dth[i][0]
                dth[i][1] -= self.a_cop[1] * e_y * dt + self.leak_foot * dth[i][1]
            elif swing_of[i] >= 0:
                dth[i][0] *= 1.0 - self.settle
                dth[i][1] *= 1.0 - self.settle
        # -- foot force difference control, in the plan's double support
        if len(stance) == 2 and not (landing[0] or landing[1]):
            e = (share[0] - share[1]) * f_s - (fz[0] - fz[1])
            dz[0] -= 0.5 * self.k_force * e * dt
            dz[1] += 0.5 * self.k_force * e * dt
        # -- landing: a late foot keeps descending; lifting feet clear their offsets
        prev = self.swing_of[j - 1] if j > 0 else swing_of
        for i in (0, 1):
            if swing_of[i] >= 0:
                if not landing[i]:
                    dz[i] *= 1.0 - self.settle
            else:
                if prev[i] >= 0:  # the planned touch-down
                    self.late[i] = not contact[i]
                elif contact[i]:
                    self.late[i] = False
                if self.late[i]:
                    dz[i] = max(dz[i] - self.step_down, -self.depth_max)
                elif contact[i]:
                    dz[i] -= self.leak_h * dz[i]
        # -- differential IK about the planned configuration: Δq = J⁻¹ (Δx_foot − Δx_pelvis)
        dx = np.array(
            (
                (-dc[0], -dc[1], dz[0], dth[0][0], dth[0][1], 0.0),
                (-dc[0], -dc[1], dz[1], dth[1][0], dth[1][1], 0.0),
            )
        )
        dq = np.matmul(self.jinv[j], dx[:, :, None]).reshape(12)
        # the corrections' own rate is not fed forward: a step in them (a touch-down, a
        # re-anchoring) would become a torque spike through the servo damping
        u = (self.u_wait[j] if waiting else self.u_move[j]) + dq
        # -- log
        if self.k < self._log.shape[0]:
            if stance:
                zdx, zdy = tx + cw * pdx - sw_ * pdy, ty + sw_ * pdx + cw * pdy
            else:
                zdx = zdy = math.nan
            self._log[self.k] = (
                zdx, zdy, dxi_x, dxi_y, dcx, dcy, dc[0], dc[1], dz[0], dz[1],
                dth[0][0], dth[0][1], dth[1][0], dth[1][1], cwx, cwy, cwz,
                float(contact[0]), float(contact[1]), float(waiting), r[0], r[1],
            )  # fmt: skip
        self.k += 1
        self._played = j
        if not waiting:
            self.j = min(j + 1, self.n - 1)
        return u
