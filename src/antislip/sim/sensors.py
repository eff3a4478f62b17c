"""What the robot measures: the chest IMU, the two ankle F/T sensors and the joint encoders.

A controller sees the robot only through a :class:`SensorReading`; the simulator's ground truth
(base pose, contact forces) never reaches it (:mod:`antislip.sim.metrics` uses that). The
:class:`SensorModel` turns the exact values MuJoCo's sensors give into what a real robot would
read:

- **noise**: zero-mean Gaussian, independent per sample and per axis (``sim.noise``). The IMU
  orientation is rotated by a random rotation vector r ~ N(0, σ² I₃),
  q_meas = q ⊗ exp(r/2) (wxyz, body frame); gyro, F/T forces and torques and encoders get
  additive noise;
- **latency**: the controller at step k reads the sensors of step k − ``sim.latency_steps``
  (the first reading repeats until the delay line is full).

Frames and units: the IMU orientation ``imu_quat_wxyz`` is the chest's orientation in the
world (MuJoCo order w, x, y, z); ``gyro_rad_s`` and ``acc_m_s2`` (specific force: reads +g up
at rest) are in the IMU frame; ``force_n[i]``, ``torque_nm[i]`` are what foot i receives from
the shank, in the ankle-site (foot) frame, about the ankle (MuJoCo's force/torque sensors);
``q_rad`` in :data:`antislip.kinematics.JOINT_NAMES` order. Pure numpy (no MuJoCo import).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["SensorLayout", "SensorReading", "SensorModel", "quat_mul", "quat_exp"]

_BLOCK = 1024  # [steps] noise drawn per call to the generator


@dataclass(frozen=True)
class SensorLayout:
    """Addresses of the robot's sensors in MuJoCo's ``sensordata`` (built by the plant).

    Attributes:
        imu_quat, imu_gyro, imu_acc: first index of each IMU sensor (4, 3, 3 values).
        force, torque: (2,) first index of each foot's F/T force / torque (3 values each).
        q: (12,) index of each joint encoder.
    """

    imu_quat: int
    imu_gyro: int
    imu_acc: int
    force: tuple[int, int]
    torque: tuple[int, int]
    q: tuple[int, ...]


@dataclass
class SensorReading:
    """One sample of the robot's sensors (see the module docstring for frames and units)."""

    imu_quat_wxyz: np.ndarray  # (4,)
    gyro_rad_s: np.ndarray  # (3,)
    acc_m_s2: np.ndarray  # (3,)
    force_n: np.ndarray  # (2, 3)
    torque_nm: np.ndarray  # (2, 3)
    q_rad: np.ndarray  # (12,); (13,) with the waist's encoder under torque drives


def quat_mul(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Hamilton product a ⊗ b of wxyz quaternions (4,)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def quat_exp(r: np.ndarray) -> np.ndarray:
    """Unit quaternion (wxyz) of the rotation vector r (3,), rad."""
    th = float(np.sqrt(r @ r))
    if th < 1e-12:
        return np.array([1.0, 0.5 * r[0], 0.5 * r[1], 0.5 * r[2]])
    s = np.sin(0.5 * th) / th
    return np.array([np.cos(0.5 * th), s * r[0], s * r[1], s * r[2]])


class SensorModel:
    """Noise and latency between MuJoCo's exact sensors and the controller (module docstring).

    Args:
        layout: where each sensor sits in ``sensordata``.
        noise: ``sim.noise`` (seed and standard deviations).
        latency_steps: delay in control steps (>= 0).
    """

    def __init__(self, layout: SensorLayout, noise, latency_steps: int) -> None:
        self.layout = layout
        self.rng = np.random.default_rng(noise.seed)
        self.sigma_imu = float(noise.imu_rad)
        # per-value standard deviations of the additive noise: gyro, F/T (2 x 6), encoders
        self.sigma = np.concatenate(
            [
                np.full(3, noise.gyro_rad_s),
                np.tile(np.r_[np.full(3, noise.force_n), np.full(3, noise.torque_nm)], 2),
                np.full(len(layout.q), noise.encoder_rad),
            ]
        )
        self.noisy = bool(self.sigma_imu > 0 or np.any(self.sigma > 0))
        self.latency = int(latency_steps)
        L = layout
        self._idx = np.concatenate(
            [
                np.arange(L.imu_gyro, L.imu_gyro + 3),
                np.arange(L.force[0], L.force[0] + 3),
                np.arange(L.torque[0], L.torque[0] + 3),
                np.arange(L.force[1], L.force[1] + 3),
                np.arange(L.torque[1], L.torque[1] + 3),
                np.asarray(L.q, dtype=int),
            ]
        )
        self._fi = np.r_[3:6, 9:12]
        self._ti = np.r_[6:9, 12:15]
        self._buf: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []
        self._noise = np.zeros((0, self.sigma.size + 3))
        self._j = 0

    def _draw(self) -> np.ndarray:
        if self._j >= self._noise.shape[0]:
            self._noise = self.rng.standard_normal((_BLOCK, self.sigma.size + 3))
            self._j = 0
        row = self._noise[self._j]
        self._j += 1
        return row

    def read(self, sensordata: np.ndarray) -> SensorReading:
        """The controller's reading at this step, from this step's exact ``sensordata``."""
        L = self.layout
        quat = sensordata[L.imu_quat : L.imu_quat + 4].copy()
        vals = sensordata[self._idx]  # a copy (fancy indexing)
        acc = sensordata[L.imu_acc : L.imu_acc + 3].copy()
        if self.noisy:
            e = self._draw()
            vals = vals + self.sigma * e[3:]
            if self.sigma_imu > 0:
                quat = quat_mul(quat, quat_exp(self.sigma_imu * e[:3]))
        if self.latency:
            self._buf.append((quat, vals, acc))
            if len(self._buf) > self.latency + 1:
                self._buf.pop(0)
            quat, vals, acc = self._buf[0]
        return SensorReading(
            imu_quat_wxyz=quat,
            gyro_rad_s=vals[0:3],
            acc_m_s2=acc,
            force_n=vals[self._fi].reshape(2, 3),
            torque_nm=vals[self._ti].reshape(2, 3),
            q_rad=vals[15:],
        )
