"""The robot's sensors: quaternion helpers, exact readout, latency and Gaussian noise."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from antislip.config import NoiseConfig
from antislip.sim.sensors import SensorLayout, SensorModel, quat_exp, quat_mul

QUAT_TOL = 1e-12  # quaternion components of exact products / exponentials
STD_REL_TOL = 0.05  # [-] sample std of the noise against its sigma (4000 draws: ~1.1 % s.e.)
MEAN_SE_TOL = 5.0  # [standard errors] sample mean of the noise against 0
N_DRAWS = 4000

LAYOUT = SensorLayout(
    imu_quat=0,
    imu_gyro=4,
    imu_acc=7,
    force=(10, 16),
    torque=(13, 19),
    q=tuple(range(22, 34)),
)
N_DATA = 36  # two spare values at the end that no sensor reads

SIGMAS = dict(imu_rad=0.01, gyro_rad_s=0.02, force_n=3.0, torque_nm=0.5, encoder_rad=1e-3)

_vec3 = st.lists(st.floats(-10.0, 10.0), min_size=3, max_size=3).map(np.array)


def _sensordata(k: int = 0) -> np.ndarray:
    """A synthetic ``sensordata``: distinct values everywhere, a unit quaternion up front."""
    d = 100.0 * (k + 1) + np.arange(N_DATA, dtype=float)
    d[0:4] = quat_exp(np.array([0.1, -0.2, 0.3]) * (1 + 0.1 * k))
    return d


def _exact(d: np.ndarray) -> dict[str, np.ndarray]:
    return dict(
        imu_quat_wxyz=d[0:4],
        gyro_rad_s=d[4:7],
        acc_m_s2=d[7:10],
        force_n=np.stack([d[10:13], d[16:19]]),
        torque_nm=np.stack([d[13:16], d[19:22]]),
        q_rad=d[22:34],
    )


def _as_dict(r) -> dict[str, np.ndarray]:
    return {k: getattr(r, k) for k in _exact(_sensordata())}


def _conj(q: np.ndarray) -> np.ndarray:
    return np.array([q[0], -q[1], -q[2], -q[3]])


def _angle(q: np.ndarray) -> float:
    """Rotation angle of a unit quaternion, rad (in [0, pi])."""
    return 2.0 * np.arctan2(np.linalg.norm(q[1:]), abs(q[0]))


# ---------------------------------------------------------------------------------------------
# quaternions


def test_quat_exp_of_zero_and_of_a_quarter_turn():
    np.testing.assert_array_equal(quat_exp(np.zeros(3)), [1.0, 0.0, 0.0, 0.0])
    h = np.sqrt(0.5)
    np.testing.assert_allclose(
        quat_exp(np.array([0.0, 0.0, np.pi / 2])), [h, 0, 0, h], atol=QUAT_TOL
    )
    np.testing.assert_allclose(quat_exp(np.array([np.pi, 0.0, 0.0])), [0, 1, 0, 0], atol=QUAT_TOL)


def test_quat_mul_identity_and_unit_axes():
    one = np.array([1.0, 0.0, 0.0, 0.0])
    q = np.array([0.5, -0.5, 0.5, 0.5])
    np.testing.assert_array_equal(quat_mul(one, q), q)
    np.testing.assert_array_equal(quat_mul(q, one), q)
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    np.testing.assert_array_equal(quat_mul(i, j), k)  # Hamilton: ij = k, ji = -k
    np.testing.assert_array_equal(quat_mul(j, i), -k)
    np.testing.assert_array_equal(quat_mul(i, i), -one)


@settings(max_examples=200, deadline=None)
@given(_vec3)
def test_exp_of_a_times_exp_of_minus_a_is_identity(a):
    qa = quat_exp(a)
    assert np.linalg.norm(qa) == pytest.approx(1.0, abs=QUAT_TOL)
    np.testing.assert_allclose(quat_mul(qa, quat_exp(-a)), [1, 0, 0, 0], atol=1e-12)
    np.testing.assert_allclose(quat_exp(-a), _conj(qa), atol=QUAT_TOL)


@settings(max_examples=100, deadline=None)
@given(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))
def test_coaxial_rotations_add(a, b):
    z = np.array([0.0, 0.0, 1.0])
    np.testing.assert_allclose(
        quat_mul(quat_exp(a * z), quat_exp(b * z)), quat_exp((a + b) * z), atol=1e-12
    )


# ---------------------------------------------------------------------------------------------
# exact readout and latency


def test_zero_noise_zero_latency_reads_exactly_the_layout():
    model = SensorModel(LAYOUT, NoiseConfig(), latency_steps=0)
    d = _sensordata()
    r = model.read(d)
    got, want = _as_dict(r), _exact(d)
    for key, val in want.items():
        assert got[key].shape == val.shape, key
        np.testing.assert_array_equal(got[key], val, err_msg=key)
    # the reading is a copy: MuJoCo overwrites sensordata in place on the next step
    d[:] = -1.0
    for key, val in _exact(_sensordata()).items():
        np.testing.assert_array_equal(got[key], val, err_msg=key)


@pytest.mark.parametrize("latency", [1, 3])
def test_latency_delays_by_whole_steps(latency):
    model = SensorModel(LAYOUT, NoiseConfig(), latency_steps=latency)
    buf = np.empty(N_DATA)  # one buffer, overwritten in place each step (as MuJoCo does)
    for k in range(10):
        buf[:] = _sensordata(k)
        got = _as_dict(model.read(buf))
        want = _exact(_sensordata(max(k - latency, 0)))  # the first reading repeats
        for key, val in want.items():
            np.testing.assert_array_equal(got[key], val, err_msg=f"step {k}: {key}")


# ---------------------------------------------------------------------------------------------
# noise


@pytest.fixture(scope="module")
def noisy_draws():
    model = SensorModel(LAYOUT, NoiseConfig(seed=7, **SIGMAS), latency_steps=0)
    d = _sensordata()
    return d, [model.read(d) for _ in range(N_DRAWS)]


@pytest.mark.parametrize(
    ("field", "sigma_key"),
    [
        ("gyro_rad_s", "gyro_rad_s"),
        ("force_n", "force_n"),
        ("torque_nm", "torque_nm"),
        ("q_rad", "encoder_rad"),
    ],
)
def test_additive_noise_has_the_configured_sigma_and_zero_mean(noisy_draws, field, sigma_key):
    d, reads = noisy_draws
    exact = _exact(d)[field]
    err = np.array([getattr(r, field) for r in reads]) - exact  # (N, ...) per channel
    err = err.reshape(N_DRAWS, -1)
    sigma = SIGMAS[sigma_key]
    np.testing.assert_allclose(err.std(axis=0, ddof=1), sigma, rtol=STD_REL_TOL)
    assert np.all(np.abs(err.mean(axis=0)) < MEAN_SE_TOL * sigma / np.sqrt(N_DRAWS))


def test_noise_is_independent_across_channels(noisy_draws):
    d, reads = noisy_draws
    e = np.array(
        [np.r_[r.gyro_rad_s, r.force_n.ravel(), r.torque_nm.ravel(), r.q_rad] for r in reads]
    )
    e = (
        e
        - np.r_[
            _exact(d)["gyro_rad_s"],
            _exact(d)["force_n"].ravel(),
            _exact(d)["torque_nm"].ravel(),
            _exact(d)["q_rad"],
        ]
    )
    c = np.corrcoef(e, rowvar=False)
    off = c[~np.eye(c.shape[0], dtype=bool)]
    assert np.max(np.abs(off)) < MEAN_SE_TOL / np.sqrt(N_DRAWS)


def test_accelerometer_is_not_noised(noisy_draws):
    d, reads = noisy_draws
    for r in reads[:50]:
        np.testing.assert_array_equal(r.acc_m_s2, _exact(d)["acc_m_s2"])


def test_imu_quaternion_noise_is_a_unit_rotation_of_the_configured_size(noisy_draws):
    d, reads = noisy_draws
    q_true = _exact(d)["imu_quat_wxyz"]
    qs = np.array([r.imu_quat_wxyz for r in reads])
    np.testing.assert_allclose(np.linalg.norm(qs, axis=1), 1.0, atol=1e-12)
    # the error rotation q_true^-1 * q_meas (body frame)
    rel = np.array([quat_mul(_conj(q_true), q) for q in qs])
    ang = np.array([_angle(q) for q in rel])
    rms = np.sqrt(np.mean(ang**2))
    assert rms == pytest.approx(np.sqrt(3.0) * SIGMAS["imu_rad"], rel=STD_REL_TOL)
    # each axis of the small rotation vector (~2 * vector part) has sigma imu_rad
    rvec = 2.0 * rel[:, 1:] * np.sign(rel[:, :1])
    np.testing.assert_allclose(rvec.std(axis=0, ddof=1), SIGMAS["imu_rad"], rtol=STD_REL_TOL)


def _sequence(seed: int, n: int = 20) -> np.ndarray:
    model = SensorModel(LAYOUT, NoiseConfig(seed=seed, **SIGMAS), latency_steps=0)
    d = _sensordata()
    out = []
    for _ in range(n):
        r = model.read(d)
        out.append(np.r_[r.imu_quat_wxyz, r.gyro_rad_s, r.force_n.ravel(), r.q_rad])
    return np.array(out)


def test_same_seed_same_noise_other_seed_other_noise():
    a, b, c = _sequence(11), _sequence(11), _sequence(12)
    np.testing.assert_array_equal(a, b)
    assert not np.any(np.all(a == c, axis=1))
    # and successive samples of one run differ (fresh noise per step)
    assert not np.any(np.all(a[1:] == a[:-1], axis=1))
