"""Figures of the four-case study (the paper's Figs. 4-7), the slip-against-friction curve and
the optional MP4 video. Plan arrays are read at each simulated step's ``plan_index`` (a
stabilized run can wait at a lift-off, so steps and plan samples need not coincide)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .footsteps import DOUBLE, LEFT  # noqa: E402
from .io import atomic_write  # noqa: E402

__all__ = [
    "fig4_snapshots",
    "fig5_zmp",
    "fig6_sole_moment",
    "fig7_yaw",
    "fig_slip_vs_friction",
    "write_video",
    "render_available",
]


def _save(fig, path: Path) -> Path:
    atomic_write(path, lambda p: fig.savefig(p, dpi=110, format="png"))
    plt.close(fig)
    return path


def _support_bounds(run, axis: int) -> tuple[np.ndarray, np.ndarray]:
    p, s = run.plan, run.sim
    j = s.plan_index
    half = (p.config.robot.sole.length if axis == 0 else p.config.robot.sole.width) / 2
    sup = p.support[j]
    ank = np.where((sup == LEFT)[:, None], p.ankle_left[j], p.ankle_right[j])[:, axis]
    ank = np.where(sup == DOUBLE, np.nan, ank)
    return ank - half, ank + half


def _multibody_zmp(run) -> np.ndarray:
    from .multibody import whole_body

    p = run.plan
    return whole_body(p.config, p.pelvis, p.q, p.dt).zmp[run.sim.plan_index]


def _multibody_mz(run) -> np.ndarray:
    from .multibody import whole_body
    from .planner import _support_point

    p = run.plan
    pos = np.stack([p.ankle_left, p.ankle_right])
    mz = whole_body(p.config, p.pelvis, p.q, p.dt).moment_about(_support_point(p.timeline, pos))
    return mz[run.sim.plan_index, 2]


def _title(run) -> str:
    s = run.sim
    end = " (fell)" if s.fell else "" if s.completed else " (ended early)"
    return f"Case {run.case}, {run.control.replace('_', ' ')}{end}"


def fig5_zmp(runs: list, path: Path) -> Path:
    """Fig. 5: measured ZMP (ankle F/T) vs the support sole's boundaries, Cases 1 and 2."""
    sel = [r for r in runs if r.case in (1, 2)]
    fig, axs = plt.subplots(2, len(sel), figsize=(6 * len(sel), 6), sharex=True, squeeze=False)
    for j, run in enumerate(sel):
        s = run.sim
        for i, name in enumerate(("x", "y")):
            ax = axs[i, j]
            lo, hi = _support_bounds(run, i)
            ax.plot(s.t, lo, "k:", lw=0.8, label="sole boundary")
            ax.plot(s.t, hi, "k:", lw=0.8)
            ax.plot(s.t, s.zmp_ref[:, i], "k", lw=0.8, label="reference ZMP")
            pred3 = run.plan.zmp_three_mass[s.plan_index]
            ax.plot(s.t, pred3[:, i], "C0--", lw=0.7, label="planned, three-mass model")
            ax.plot(
                s.t, _multibody_zmp(run)[:, i], "C2--", lw=0.7, label="planned, multibody model"
            )
            ax.plot(s.t, s.zmp_measured[:, i], "C3", lw=0.8, label="measured ZMP (F/T)")
            ax.set_ylabel(f"{name} [m]")
            ax.set_xlim(1.5, s.t[-1])
        axs[0, j].set_title(_title(run))
        axs[-1, j].set_xlabel("t [s]")
    axs[0, 0].legend(fontsize=7)
    return _save(fig, path)


def fig6_sole_moment(runs_mu2: dict[int, Any], path: Path) -> Path:
    """Fig. 6: sole yaw moment in single support (floor friction 2) vs the μ_s = 0.75 band."""
    fig, axs = plt.subplots(len(runs_mu2), 1, figsize=(9, 3.2 * len(runs_mu2)), squeeze=False)
    for ax, run in zip(axs[:, 0], runs_mu2.values()):
        s = run.sim
        mu_floor = float(s.metrics.get("mu", 2.0))
        mu_s = run.plan.config.ground.mu_static
        ss = s.support != DOUBLE
        band = np.where(ss, s.mz_permissible * mu_s / mu_floor, np.nan)
        ax.fill_between(
            s.t, -band, band, color="C2", alpha=0.25, label=f"permissible (μ_s = {mu_s:g})"
        )
        ax.plot(s.t, np.where(ss, s.sole_mz, np.nan), "C3", lw=0.8, label="sole yaw moment")
        ax.plot(
            s.t,
            np.where(ss, run.plan.mz_three_mass[s.plan_index], np.nan),
            "C0--",
            lw=0.6,
            label="planned, three-mass (Eq. 9)",
        )
        ax.plot(
            s.t,
            np.where(ss, _multibody_mz(run), np.nan),
            "k--",
            lw=0.6,
            label="planned, multibody",
        )
        over = np.mean(np.abs(s.sole_mz[ss]) > band[ss]) if ss.any() else float("nan")
        ax.set_title(
            f"{_title(run)}, floor μ = {mu_floor:g}: {100 * over:.1f} % of single support "
            "outside the band"
        )
        ax.set_ylabel("M_z [N·m]")
        ax.set_xlim(2.3, s.t[-1] - 2.0)
    axs[-1, 0].set_xlabel("t [s]")
    axs[0, 0].legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


def fig7_yaw(runs: list, path: Path) -> Path:
    """Fig. 7: yaw angle (IMU) of all four cases."""
    fig, ax = plt.subplots(figsize=(9, 4))
    for run in runs:
        s = run.sim
        end = " (fell)" if s.fell else "" if s.completed else " (ended early)"
        ax.plot(s.t, s.yaw_deg, lw=1, label=f"Case {run.case}{end}")
    ax.set_xlabel("t [s]")
    ax.set_ylabel("yaw [deg]")
    loop = runs[0].control.replace("_", " ") if runs else ""
    ax.set_title(f"Yaw angle of the robot (IMU), {loop}")
    ax.legend(fontsize=8)
    return _save(fig, path)


def fig_slip_vs_friction(rows: list[dict[str, Any]], path: Path) -> Path:
    """Total foot slip against the floor's static friction, the four cases in each loop
    (a walk that did not complete is drawn as an open marker)."""
    controls = list(dict.fromkeys(r["control"] for r in rows))
    fig, axs = plt.subplots(1, len(controls), figsize=(6 * len(controls), 4.2), squeeze=False)
    top = max([r["total_foot_yaw_slip_deg"] or 0.0 for r in rows] + [1e-3])
    for ax, ctrl in zip(axs[0], controls):
        for c in (1, 2, 3, 4):
            rs = sorted(
                (r for r in rows if r["control"] == ctrl and r["case"] == c),
                key=lambda r: r["mu"],
            )
            mu = np.array([r["mu"] for r in rs])
            sl = np.array([r.get("total_foot_yaw_slip_deg") or np.nan for r in rs], dtype=float)
            ok = np.array([bool(r.get("completed")) and not r.get("fell") for r in rs])
            (ln,) = ax.plot(mu, sl, "-o", ms=4, label=f"Case {c}")
            ax.plot(mu[~ok], sl[~ok], "o", ms=8, mfc="none", mec=ln.get_color())
        ax.set_yscale("log")
        ax.set_ylim(1e-3, top * 2)
        ax.set_xlabel("floor static friction μ_s")
        ax.set_ylabel("total foot yaw slip [deg]")
        ax.set_title(ctrl.replace("_", " ") + " (open marker: did not complete)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def render_available() -> str | None:
    """None if offscreen rendering works, else the reason."""
    import os

    if not os.environ.get("MUJOCO_GL") and not os.environ.get("DISPLAY"):
        # MuJoCo's default GLFW backend aborts the process without a display
        return "no display and MUJOCO_GL is not set"
    try:
        import mujoco

        m = mujoco.MjModel.from_xml_string("<mujoco><worldbody/></mujoco>")
        r = mujoco.Renderer(m, 16, 16)
        r.close()
        return None
    except Exception as exc:  # noqa: BLE001 - any GL failure means "no renderer"
        return f"{type(exc).__name__}: {exc}"


def _euler_zyx_to_quat(yaw: float, pitch: float, roll: float) -> np.ndarray:
    cy, sy = np.cos(yaw / 2), np.sin(yaw / 2)
    cp, sp = np.cos(pitch / 2), np.sin(pitch / 2)
    cr, sr = np.cos(roll / 2), np.sin(roll / 2)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def _frames(run, times: np.ndarray, width: int = 480, height: int = 360) -> list[np.ndarray]:
    """Render the simulated robot at the given times from the recorded state."""
    import mujoco

    from .sim import build_model

    s = run.sim
    model = build_model(run.plan.config)
    model.vis.global_.offwidth = max(model.vis.global_.offwidth, width)
    model.vis.global_.offheight = max(model.vis.global_.offheight, height)
    data = mujoco.MjData(model)
    renderer = mujoco.Renderer(model, height, width)
    opt = mujoco.MjvOption()
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.distance, cam.elevation, cam.azimuth = 2.6, -12.0, 120.0
    jids = [model.joint(n).id for n in run.plan.joint_names]
    free = next(j for j in range(model.njnt) if model.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE)
    frames = []
    for t in times:
        k = int(np.clip(np.searchsorted(s.t, t), 0, s.t.size - 1))  # a simulated step
        data.qpos[:] = model.qpos0
        adr = model.jnt_qposadr[free]
        data.qpos[adr : adr + 3] = s.base_pos[k]
        roll, pitch = np.deg2rad(s.trunk_tilt_deg[k])
        data.qpos[adr + 3 : adr + 7] = _euler_zyx_to_quat(np.deg2rad(s.yaw_deg[k]), pitch, roll)
        for j, qj in zip(jids, s.q[k]):
            data.qpos[model.jnt_qposadr[j]] = qj
        mujoco.mj_forward(model, data)
        cam.lookat[:] = [s.base_pos[k, 0], 0.0, 0.55]
        renderer.update_scene(data, camera=cam, scene_option=opt)
        frames.append(renderer.render().copy())
    renderer.close()
    return frames


def fig4_snapshots(run, path: Path, n: int = 8) -> Path | None:
    """Fig. 4: snapshots of the walk (skipped, with a message, when there is no GL backend)."""
    why = render_available()
    if why:
        print(f"snapshots skipped: no offscreen GL backend ({why}); try MUJOCO_GL=egl or osmesa")
        return None
    sw = run.plan.timeline.swings
    t0, t1 = sw[0].k0 * run.plan.dt, min((sw[-1].k0 + sw[-1].n) * run.plan.dt, run.sim.t[-1])
    frames = _frames(run, np.linspace(t0, t1, n), 320, 400)
    fig, axs = plt.subplots(1, n, figsize=(2.2 * n, 3.2))
    for ax, f, t in zip(axs, frames, np.linspace(t0, t1, n)):
        ax.imshow(f)
        ax.set_axis_off()
        ax.set_title(f"{t:.2f} s", fontsize=8)
    fig.suptitle(f"Case {run.case} in MuJoCo")
    return _save(fig, path)


def write_video(run, path: Path, fps: int = 30) -> Path | None:
    """An MP4 (H.264) of the walk, encoded by ffmpeg through ``imageio-ffmpeg`` (whose wheel
    ships the ffmpeg binary). Skipped, with a message, when there is no GL backend."""
    why = render_available()
    if why:
        print(f"video skipped: no offscreen GL backend ({why}); try MUJOCO_GL=egl or osmesa")
        return None
    import imageio_ffmpeg

    times = np.arange(1.5, run.sim.t[-1], 1.0 / fps)
    frames = _frames(run, times)
    h, w = frames[0].shape[:2]
    path = path.with_suffix(".mp4")

    def encode(p: Path) -> None:
        gen = imageio_ffmpeg.write_frames(
            str(p),
            (w, h),
            fps=fps,
            codec="libx264",
            pix_fmt_out="yuv420p",
            macro_block_size=8,
            output_params=["-f", "mp4"],
        )
        gen.send(None)
        for f in frames:
            gen.send(np.ascontiguousarray(f))
        gen.close()

    atomic_write(path, encode)
    return path
