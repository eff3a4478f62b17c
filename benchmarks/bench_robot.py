"""Benchmark: a 6-stride dense plan with IK of each example URDF robot (three-mass model), beside
placo's walk pattern generator and QP IK on the same URDF and footsteps (issue 10).

Prints, per robot of ``examples/`` (Romeo, G1) and for the Table 1 robot, the median wall time
of ``antislip.plan`` at a fixed cycle (the cycle search excluded), the samples, the time per
sample, and how much of it the leg IK (``LegIK.solve``) takes. The description is loaded and
the IK model built before timing (both are cached per config).

Then, where placo is installed, the same walk with placo for each URDF robot (see Install):
its ``WalkPatternGenerator`` plans the CoM (LIPM, the ZMP kept in the support polygon and drawn
to its centre, one QP over the whole walk) and the feet for the plan's footholds and phase
durations, the trajectory is sampled at the plan's samples (1 ms), and at every sample placo's
``KinematicsSolver`` takes one QP step (``solve(True)``) on its walk tasks: both feet (frame
tasks), the CoM and the trunk orientation, with the joints outside the legs masked (held at
the walking posture, as ``LegIK`` locks them). Timed: the supports, ``plan()`` and the IK loop
over all samples, the robot model, the solver and its tasks built before timing. Printed: both
times, placo's split (WPG, IK), ours / placo against the ≤ 0.5 target, and how closely placo's
IK followed its own trajectory (the largest foot and CoM position errors after each step,
from one untimed pass).

Matching: placo's ``left_foot`` / ``right_foot`` frames are added to the URDF text as fixed
links under ``robot.feet``, on the floor straight below the plan's ankle point in the walking
posture (so placo's footholds are the plan's, x forward, at z = 0), ``trunk`` on the root link.
The supports are the plan's: a start double support (the stand and the weight shift), seven
single supports with the six double supports between them (six strides, the right foot first,
and the closing step) and the final double support, each stretched to the plan's duration with
its ``time_ratio``. CoM height: the whole body's CoM in the plan's first configuration; swing
height: ``gait.step_height``; foot size: the sole polygon's extent; the rest placo's defaults
(joint limits on, velocity limits off, ZMP margin 25 mm).

placo's LIPM timestep (``--placo-timesteps`` a single support; 10, its default, gives about
31 ms) weighs on its time: the WPG's QP is dense over the whole walk, so it grows steeply with
the timesteps (G1: about 40 ms at 31 ms, 1.2 s at 10 ms, 7 s at 5 ms; at 1 ms it had taken
20 GB and 20 minutes when stopped), and the ratio with it. The IK part does not depend on it.

    python benchmarks/bench_robot.py [--repeat 7] [--placo-repeat 3] [--placo-timesteps 10]

Install: placo is not in the ``bench`` extra. placo 0.10.2 pins ``pin==3.8.0`` (and
cmeel-urdfdom 4.0.1, cmeel-tinyxml2 10.0.0, which pin 3.8.0 needs), so installing it moves this
package's pinocchio back from 4.x to 3.8.0 (numpy, eigenpy and coal follow). The package runs
on 3.8.0, but the G1's fastest gait then differs from the stored one by 1.5e-5 (the slow test
``test_the_readme_fastest_gait_of_each_robot``). So give placo a virtual environment of its own:

    python -m venv .venv-placo && . .venv-placo/bin/activate
    pip install -e ".[test]" placo
"""

from __future__ import annotations

import argparse
import contextlib
import os
import statistics
import sys
import time
from importlib import metadata
from pathlib import Path

import numpy as np

import antislip

EXAMPLES = Path(__file__).parents[1] / "examples"


def _median(fn, repeat: int) -> float:
    out = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t0)
    return statistics.median(out)


@contextlib.contextmanager
def _quiet_stderr():
    """Silence file descriptor 2 (placo's C++ warnings about head and hip frames it looks for
    and this walk does not use)."""
    sys.stderr.flush()
    saved, null = os.dup(2), os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 2)
    try:
        yield
    finally:
        os.dup2(saved, 2)
        os.close(null)
        os.close(saved)


class PlacoWalk:
    """placo's side for one robot and plan: the robot, its walk parameters, the IK solver and
    the walk tasks, built once; :meth:`run` plans and tracks the walk from the same start."""

    def __init__(self, cfg, p, ss_timesteps: int) -> None:
        import pinocchio as pin
        import placo

        from antislip.robot_model import (
            leg_ik_of,
            load_description,
            package_dirs,
            resolve_path,
            robot_parameters,
        )

        self.placo = placo
        feet = {"left": cfg.robot.feet.left, "right": cfg.robot.feet.right}
        desc = load_description(cfg.robot.description, feet, dict(cfg.robot.posture))
        m = desc.model
        ik = leg_ik_of(cfg.robot)
        # the plan's first configuration: walking posture, base at the plan's pelvis
        q = np.array(robot_parameters(cfg.robot).q_walking)
        q[:3] = p.pelvis[0]
        for i, name in enumerate(ik.names):
            q[m.joints[m.getJointId(name)].idx_q] = p.q[0, i]
        d = m.createData()
        pin.framesForwardKinematics(m, d, q)
        com = np.asarray(pin.centerOfMass(m, d, q))
        root = next(f.name for f in m.frames if f.parentJoint == 1 and f.type == pin.FrameType.BODY)
        links = [("trunk", root, pin.SE3.Identity())]
        for side, ankle in (("left", p.ankle_left[0]), ("right", p.ankle_right[0])):
            below = pin.SE3(np.eye(3), np.array([ankle[0], ankle[1], 0.0]))  # on the floor
            foot = d.oMf[m.getFrameId(desc.feet[side])]
            links.append((f"{side}_foot", desc.feet[side], foot.actInv(below)))
        extra = "".join(
            f'<link name="{name}"/><joint name="{name}_placo" type="fixed">'
            f'<parent link="{parent}"/><child link="{name}"/><origin xyz="{_num(M.translation)}" '
            f'rpy="{_num(pin.rpy.matrixToRpy(M.rotation))}"/></joint>\n'
            for name, parent, M in links
        )
        path = resolve_path(cfg.robot.description)
        urdf = path.read_text().replace("</robot>", extra + "</robot>")
        env = os.environ.get("ROS_PACKAGE_PATH")
        os.environ["ROS_PACKAGE_PATH"] = os.pathsep.join(package_dirs())  # package:// meshes
        try:
            with _quiet_stderr():
                flags = placo.Flags.collision_as_visual | placo.Flags.ignore_collisions
                self.robot = robot = placo.HumanoidRobot(str(path), flags, urdf)
        finally:
            if env is None:
                os.environ.pop("ROS_PACKAGE_PATH")
            else:
                os.environ["ROS_PACKAGE_PATH"] = env
        pm = robot.model
        q0 = np.array(robot.state.q)
        q0[:7] = q[:7]
        for j in range(2, m.njoints):
            q0[pm.joints[pm.getJointId(m.names[j])].idx_q] = q[m.joints[j].idx_q]
        self.q0 = q0

        tl, dt = p.timeline, p.dt
        par = self.parameters = placo.HumanoidParameters()
        par.single_support_duration = tl.t_ss
        par.single_support_timesteps = ss_timesteps
        par.double_support_ratio = tl.t_ds / tl.t_ss
        t_start = tl.swings[0].k0 * dt  # the stand and the weight shift
        t_end = (tl.t.size - 1 - tl.swings[-1].k0 - tl.swings[-1].n) * dt  # final DS and stand
        par.startend_double_support_ratio = t_start / tl.t_ss  # LIPM timesteps in proportion
        par.walk_com_height = float(com[2])
        par.walk_foot_height = cfg.gait.step_height
        par.walk_trunk_pitch = 0.0
        sole = np.asarray(ik.params.sole_polygon_m)
        par.foot_length, par.foot_width = (float(np.ptp(sole[:, i])) for i in (0, 1))
        par.feet_spacing = cfg.gait.step_width
        self.durations = (t_start, tl.t_ss, tl.t_ds, t_end)
        self.lipm_dt = tl.t_ss / ss_timesteps
        self.wpg = placo.WalkPatternGenerator(robot, par)
        # footholds: right then left (the first single support is on the left foot), then
        # each swing's touch-down
        side = {0: placo.HumanoidRobot_Side.left, 1: placo.HumanoidRobot_Side.right}
        self.footholds = [(side[1], *p.ankle_right[0, :2]), (side[0], *p.ankle_left[0, :2])] + [
            (side[sw.leg], float(sw.p_to[0]), float(sw.p_to[1])) for sw in tl.swings
        ]

        self.solver = solver = placo.KinematicsSolver(robot)
        solver.dt = dt
        self.tasks = placo.WalkTasks()
        self.tasks.initialize_tasks(solver, robot)
        legs = set(ik.names)
        for name in robot.joint_names():
            if name not in legs:
                solver.mask_dof(name)
        self.t = np.asarray(p.t)

    def _supports(self):
        placo, par = self.placo, self.parameters
        steps = []
        for s, x, y in self.footholds:
            f = placo.Footstep(par.foot_width, par.foot_length)
            f.side = s
            T = np.eye(4)
            T[:2, 3] = x, y
            f.frame = T
            steps.append(f)
        supports = placo.FootstepsPlanner.make_supports(steps, 0.0, True, True, True)
        t_start, t_ss, t_ds, t_end = self.durations
        for i, s in enumerate(supports):
            want = t_start if i == 0 else t_end if s.end else t_ds if s.is_both() else t_ss
            s.time_ratio = want / self.wpg.support_default_duration(s)
        return supports

    def run(self, errors: bool = False):
        """(WPG s, IK s) of one walk; with ``errors`` also the largest foot and CoM position
        errors after each IK step, m."""
        robot, solver, tasks = self.robot, self.solver, self.tasks
        robot.state.q = self.q0.copy()
        robot.state.qd = np.zeros(robot.model.nv)
        robot.update_kinematics()
        t0 = time.perf_counter()
        traj = self.wpg.plan(self._supports(), robot.com_world(), 0.0)
        t1 = time.perf_counter()
        ts = np.minimum(self.t, traj.t_end)
        if not errors:
            for t in ts:
                tasks.update_tasks_from_trajectory(traj, t)
                robot.update_kinematics()
                solver.solve(True)
            return t1 - t0, time.perf_counter() - t1
        e_foot = e_com = 0.0
        for t in ts:
            tasks.update_tasks_from_trajectory(traj, t)
            robot.update_kinematics()
            solver.solve(True)
            robot.update_kinematics()
            for got, want in (
                (robot.get_T_world_left(), traj.get_T_world_left(t)),
                (robot.get_T_world_right(), traj.get_T_world_right(t)),
            ):
                e_foot = max(e_foot, float(np.linalg.norm(got[:3, 3] - want[:3, 3])))
            e_com = max(e_com, float(np.linalg.norm(robot.com_world() - traj.get_p_world_CoM(t))))
        if abs(traj.t_end - self.t[-1]) > 1e-9:
            raise RuntimeError(f"placo's walk lasts {traj.t_end} s, the plan {self.t[-1]} s")
        return t1 - t0, time.perf_counter() - t1, e_foot, e_com


def _num(v) -> str:
    return " ".join(f"{float(x):.9g}" for x in v)


def _placo_table(plans: dict, args) -> None:
    try:
        import placo  # noqa: F401
    except ImportError:
        print("placo is not installed (see this file's docstring): no comparison with placo")
        return
    print()
    print(
        f"placo {metadata.version('placo')} (pin {metadata.version('pin')}): "
        f"WalkPatternGenerator ({args.placo_timesteps} LIPM timesteps a single support) + "
        f"KinematicsSolver at every 1 ms sample; median of {args.placo_repeat}"
    )
    print(
        f"{'robot':<8} {'ours ms':>8} {'placo ms':>9} {'WPG ms':>7} {'IK ms':>7} {'LIPM dt':>8} "
        f"{'ratio':>6} {'<= 0.5':>6} {'foot err':>9} {'CoM err':>9}"
    )
    for name, (cfg, p, t_ours) in plans.items():
        walk = PlacoWalk(cfg, p, args.placo_timesteps)
        runs = [walk.run() for _ in range(args.placo_repeat)]
        _, _, e_foot, e_com = walk.run(errors=True)
        total = statistics.median(a + b for a, b in runs)
        wpg = statistics.median(a for a, _ in runs)
        ik = statistics.median(b for _, b in runs)
        ratio = t_ours / total
        print(
            f"{name:<8} {t_ours * 1e3:>8.1f} {total * 1e3:>9.1f} {wpg * 1e3:>7.1f} "
            f"{ik * 1e3:>7.1f} {walk.lipm_dt * 1e3:>5.1f} ms {ratio:>6.2f} "
            f"{'yes' if ratio <= 0.5 else 'no':>6} {e_foot * 1e3:>6.3f} mm {e_com * 1e3:>6.3f} mm"
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--placo-repeat", type=int, default=3, help="repeats of placo's walk")
    ap.add_argument(
        "--placo-timesteps",
        type=int,
        default=10,
        help="placo's LIPM timesteps a single support (its default; its QP is dense over the "
        "whole walk: 1 ms timesteps do not fit in memory)",
    )
    args = ap.parse_args()
    robots = {"Table 1": None, "Romeo": EXAMPLES / "romeo.yaml", "G1": EXAMPLES / "g1.yaml"}
    plans = {}
    print(f"{'robot':<8} {'samples':>8} {'plan ms':>9} {'us/sample':>10} {'IK ms':>8}")
    for name, path in robots.items():
        cfg = antislip.load_config(path)
        cycle = antislip.plan(cfg, case=1).summary["cycle_s"]  # warm: gains, model, IK
        cfg = cfg.with_overrides({"gait.cycle": cycle})
        p = antislip.plan(cfg, case=1)
        t_plan = _median(lambda c=cfg: antislip.plan(c, case=1), args.repeat)
        t_ik = float("nan")
        if path is not None:
            from antislip.robot_model import leg_ik_of

            ik = leg_ik_of(cfg.robot)
            ankles = {"left": p.ankle_left, "right": p.ankle_right}
            t_ik = _median(lambda ik=ik, p=p, a=ankles: ik.solve(p.t, p.pelvis, a), args.repeat)
            plans[name] = (cfg, p, t_plan)
        n = p.t.size
        print(f"{name:<8} {n:>8} {t_plan * 1e3:>9.1f} {t_plan / n * 1e6:>10.2f} {t_ik * 1e3:>8.1f}")
    _placo_table(plans, args)


if __name__ == "__main__":
    main()
