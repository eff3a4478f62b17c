"""Plots of a plan (matplotlib, Agg backend): ZMP, swing, yaw moment, joints."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .footsteps import DOUBLE, LEFT  # noqa: E402
from .io import atomic_write  # noqa: E402

__all__ = ["plot_plan"]


def _save(fig, path: Path) -> Path:
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    plt.close(fig)
    return path


def _sole_bounds(plan, axis: int) -> tuple[np.ndarray, np.ndarray]:
    """Lower/upper sole boundary of the support foot along an axis (NaN in double support)."""
    half = (plan.config.robot.sole.length if axis == 0 else plan.config.robot.sole.width) / 2
    ank = np.where((plan.support == LEFT)[:, None], plan.ankle_left, plan.ankle_right)[:, axis]
    ank = np.where(plan.support == DOUBLE, np.nan, ank)
    return ank - half, ank + half


def plot_plan(plan, out_dir: str | Path) -> list[Path]:
    """Write zmp.png, swing.png, yaw_moment.png and joints.png to ``out_dir``."""
    out = Path(out_dir)
    t = plan.t
    paths = []
    title = f"case {plan.case}" if plan.case else "plan"

    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for i, (ax, name) in enumerate(zip(axs, ("x", "y"))):
        lo, hi = _sole_bounds(plan, i)
        ax.fill_between(t, lo, hi, color="0.9", label="support sole")
        ax.plot(t, plan.zmp_ref[:, i], "k", lw=1.2, label="reference ZMP")
        ax.plot(t, plan.zmp_pend_ref[:, i], "C1", lw=0.8, label="pendulum reference (compensated)")
        ax.plot(t, plan.zmp_model[:, i], "C0--", lw=1.0, label="three-mass ZMP of the plan")
        ax.plot(t, plan.com[:, i], "C2", lw=0.8, label="CoM")
        ax.set_ylabel(f"{name} [m]")
    axs[0].legend(fontsize=7, loc="upper left")
    axs[-1].set_xlabel("t [s]")
    axs[0].set_title(f"ZMP ({title})")
    paths.append(_save(fig, out / "zmp.png"))

    fig, axs = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    for leg, name in ((plan.ankle_left, "left"), (plan.ankle_right, "right")):
        axs[0].plot(t, leg[:, 0], label=f"{name} ankle x")
        axs[1].plot(t, leg[:, 2], label=f"{name} ankle z")
    axs[0].set_ylabel("x [m]")
    axs[1].set_ylabel("z [m]")
    axs[1].set_xlabel("t [s]")
    axs[0].legend(fontsize=7)
    axs[0].set_title(f"swing trajectories ({title}, swing_x = {plan.config.gait.swing_x})")
    paths.append(_save(fig, out / "swing.png"))

    fig, ax = plt.subplots(figsize=(9, 4))
    ss = plan.support != DOUBLE
    mz = np.where(ss, plan.mz_required, np.nan)
    tf = np.where(ss, plan.t_fcri, np.nan)
    ax.fill_between(t, -tf, tf, color="C2", alpha=0.2, label="±T_fcri (μ_d)")
    ax.plot(t, mz, "C3", lw=1, label="required yaw moment (Eq. 9)")
    ax.plot(t, np.where(ss, plan.mz_pend, np.nan), "C0", lw=0.7, label="pendulum part M_z^pend")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("M_z [N·m]")
    ax.set_title(f"support-foot yaw moment, single support ({title})")
    ax.legend(fontsize=7)
    paths.append(_save(fig, out / "yaw_moment.png"))

    fig, axs = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    for j, name in enumerate(plan.joint_names):
        axs[j // 6].plot(t, plan.q[:, j], lw=0.9, label=name.split("_", 1)[1])
    axs[0].set_ylabel("left [rad]")
    axs[1].set_ylabel("right [rad]")
    axs[1].set_xlabel("t [s]")
    axs[0].legend(fontsize=7, ncol=3)
    axs[0].set_title(f"joint angles ({title})")
    paths.append(_save(fig, out / "joints.png"))
    return paths
