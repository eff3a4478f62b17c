"""Leg kinematics: IK∘FK, FK∘IK, reach errors."""

import numpy as np
import pytest

from antislip import UnreachablePose
from antislip.kinematics import JOINT_NAMES, leg_fk, leg_ik, rot_x, rot_y, rot_z

IK_TOL = 1e-9
A, B = 0.38, 0.38


def _random_joints(rng, n):
    q = np.column_stack(
        [
            rng.uniform(-0.6, 0.6, n),
            rng.uniform(-0.4, 0.4, n),
            rng.uniform(-1.0, 0.8, n),
            rng.uniform(0.05, 2.2, n),
            rng.uniform(-0.8, 0.8, n),
            rng.uniform(-0.4, 0.4, n),
        ]
    )
    return q


def test_ik_of_fk_recovers_the_joints():
    rng = np.random.default_rng(0)
    n = 2000
    q = _random_joints(rng, n)
    hip = rng.normal(size=(n, 3))
    Rp = (
        rot_z(rng.uniform(-1, 1, n))
        @ rot_y(rng.uniform(-0.2, 0.2, n))
        @ rot_x(rng.uniform(-0.2, 0.2, n))
    )
    fk = leg_fk(q, hip, Rp, A, B)
    # IK's branch: hip above the ankle in the foot frame (every walking pose is).
    r = np.einsum("nji,nj->ni", fk["R_world_foot"], hip - fk["p_world_ankle"])
    ok = r[:, 2] > 0
    assert ok.mean() > 0.9
    q2 = leg_ik(hip[ok], Rp[ok], fk["p_world_ankle"][ok], fk["R_world_foot"][ok], A, B)
    np.testing.assert_allclose(q2, q[ok], atol=IK_TOL)


def test_fk_of_ik_reaches_the_target():
    rng = np.random.default_rng(1)
    n = 500
    hip = np.zeros((n, 3))
    ankle = np.column_stack(
        [rng.uniform(-0.25, 0.25, n), rng.uniform(-0.1, 0.1, n), rng.uniform(-0.68, -0.45, n)]
    )
    Rf = rot_z(rng.uniform(-0.3, 0.3, n))
    q = leg_ik(hip, np.eye(3), ankle, Rf, A, B)
    fk = leg_fk(q, hip, np.eye(3), A, B)
    np.testing.assert_allclose(fk["p_world_ankle"], ankle, atol=IK_TOL)
    np.testing.assert_allclose(fk["R_world_foot"], Rf, atol=IK_TOL)


def test_zero_angles_hang_straight_down_and_knee_bends_backwards():
    fk = leg_fk(np.zeros((1, 6)), np.zeros((1, 3)), np.eye(3), A, B)
    np.testing.assert_allclose(fk["p_world_ankle"][0], [0, 0, -(A + B)], atol=1e-15)
    q = np.array([[0, 0, 0, 0.5, 0, 0]])
    assert leg_fk(q, np.zeros((1, 3)), np.eye(3), A, B)["p_world_ankle"][0, 0] < 0


def test_unreachable_pose_names_time_and_distance_short():
    t = np.array([0.0, 0.001, 0.002])
    hip = np.zeros((3, 3))
    ankle = np.array([[0, 0, -0.7], [0, 0, -0.77], [0, 0, -0.7]])
    with pytest.raises(UnreachablePose) as ei:
        leg_ik(hip, np.eye(3), ankle, np.eye(3), A, B, t_s=t, leg="left")
    e = ei.value
    assert e.leg == "left" and e.t_s == pytest.approx(0.001)
    assert e.distance_short_m == pytest.approx(0.01)
    assert "0.001 s" in str(e) and "0.0100 m" in str(e)


def test_joint_names():
    assert len(JOINT_NAMES) == 12 and JOINT_NAMES[3] == "left_knee"
    assert JOINT_NAMES[6] == "right_hip_yaw"


def test_upright_flat_foot_closed_form_equals_the_general_branch():
    # identity rotations take the closed form (hip yaw 0, roll −roll, pitch −β); a stack of
    # identities takes the general branch: the two agree on random reachable poses
    rng = np.random.default_rng(3)
    n = 500
    hip = np.column_stack(
        [rng.uniform(-0.25, 0.25, n), rng.uniform(-0.12, 0.12, n), rng.uniform(0.45, 0.66, n)]
    )
    ankle = np.zeros((n, 3))
    eyes = np.broadcast_to(np.eye(3), (n, 3, 3))
    fast = leg_ik(hip, np.eye(3), ankle, np.eye(3), A, B)
    general = leg_ik(hip, eyes, ankle, eyes, A, B)
    np.testing.assert_allclose(fast, general, atol=1e-12)
    assert np.all(fast[:, 0] == 0.0)
