"""edlpipe.science.quaternion: Hamilton algebra, rotation, DCM, Euler angles, propagation from body rates."""

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from edlpipe.science import quaternion as Q


def _rand_q(n, seed=0):
    return Q.normalize(np.random.default_rng(seed).normal(size=(n, 4)))


def test_multiply_basis_and_associativity():
    i, j, k = np.eye(4)[1], np.eye(4)[2], np.eye(4)[3]
    assert np.allclose(Q.multiply(i, j), k) and np.allclose(Q.multiply(j, i), -k)
    assert np.allclose(Q.multiply(i, i), [-1, 0, 0, 0])
    p, q, r = _rand_q(3, 1), _rand_q(3, 2), _rand_q(3, 3)
    assert np.allclose(Q.multiply(Q.multiply(p, q), r), Q.multiply(p, Q.multiply(q, r)))


def test_rotate_and_dcm_match_scipy():
    # scipy's Rotation uses scalar-LAST quaternions and the same active (Hamilton) convention.
    q = _rand_q(50)
    v = np.random.default_rng(4).normal(size=(50, 3))
    R = Rotation.from_quat(q[:, [1, 2, 3, 0]])
    assert np.allclose(Q.rotate(q, v), R.apply(v))
    assert np.allclose(Q.to_dcm(q), R.as_matrix())
    assert np.allclose(np.einsum("nij,nj->ni", Q.to_dcm(q), v), Q.rotate(q, v))


def test_exp_rotvec_and_axis_angle():
    th = np.random.default_rng(5).normal(size=(20, 3))
    assert np.allclose(Q.exp_rotvec(th), Q.normalize(Rotation.from_rotvec(th).as_quat()[:, [3, 0, 1, 2]])
                       * np.sign(Rotation.from_rotvec(th).as_quat()[:, [3]]))
    assert np.allclose(Q.exp_rotvec(np.zeros(3)), [1, 0, 0, 0])
    assert np.allclose(Q.rotate(Q.from_axis_angle([0, 0, 1], np.pi / 2), [1, 0, 0]), [0, 1, 0])


def test_euler_zyx_round_trip():
    yaw, pitch, roll = 0.7, -0.3, 2.1
    q = Q.multiply(Q.multiply(Q.from_axis_angle([0, 0, 1], yaw), Q.from_axis_angle([0, 1, 0], pitch)),
                   Q.from_axis_angle([1, 0, 0], roll))
    assert np.allclose(Q.to_euler_zyx(q), (yaw, pitch, roll))


def test_cumulative_product_matches_sequential():
    dq = _rand_q(37, 7)
    ref = [dq[0]]
    for d in dq[1:]:
        ref.append(Q.multiply(ref[-1], d))
    assert np.allclose(Q.cumulative_product(dq), ref)


def test_constant_rate_exact_for_piecewise_constant():
    t = np.arange(0, 10.0, 0.01)
    w = np.tile([0.1, -0.2, 0.3], (t.size, 1))
    q = Q.propagate([1, 0, 0, 0], t, w, method="constant")
    truth = Q.exp_rotvec(w * t[:, None])  # constant axis: q(t) = exp(omega t / 2)
    assert np.max(Q.angle_between(q, truth)) < 1e-12


def _truth(t):
    """3-2-1 Euler attitude with smooth angles and its body rates (standard 3-2-1 kinematics)."""
    roll = 0.3 * np.sin(0.05 * t) + 0.02 * t
    pitch = 0.4 * np.sin(0.031 * t + 0.2)
    yaw = 0.5 * np.cos(0.017 * t)
    droll = 0.3 * 0.05 * np.cos(0.05 * t) + 0.02
    dpitch = 0.4 * 0.031 * np.cos(0.031 * t + 0.2)
    dyaw = -0.5 * 0.017 * np.sin(0.017 * t)
    p = droll - dyaw * np.sin(pitch)
    q = dpitch * np.cos(roll) + dyaw * np.cos(pitch) * np.sin(roll)
    r = -dpitch * np.sin(roll) + dyaw * np.cos(pitch) * np.cos(roll)
    quat = Q.multiply(Q.multiply(Q.from_axis_angle([0, 0, 1], yaw), Q.from_axis_angle([0, 1, 0], pitch)),
                      Q.from_axis_angle([1, 0, 0], roll))
    return quat, np.column_stack([p, q, r])


def test_propagation_recovers_prescribed_attitude_300s_200hz():
    t = np.arange(0, 300.0 + 1e-9, 1 / 200.0)
    q_true, w = _truth(t)
    q = Q.propagate(q_true[0], t, w, method="interpolated")
    err_deg = np.degrees(Q.angle_between(q, q_true))
    assert err_deg.max() < 0.01
    assert err_deg.max() < 1e-6  # in fact far better: the coning-corrected step is high order


def test_slerp_midpoint():
    q0 = np.array([1.0, 0, 0, 0])
    q1 = Q.from_axis_angle([0, 0, 1], 1.0)
    q = Q.slerp([0.0, 1.0], np.vstack([q0, q1]), [0.25, 0.5])
    assert np.allclose(q, Q.from_axis_angle([[0, 0, 1], [0, 0, 1]], np.array([0.25, 0.5])))


def test_from_dcm_inverts_to_dcm_for_every_branch():
    rng = np.random.default_rng(21)
    q = Q.normalize(rng.normal(size=(2000, 4)))
    q = np.where(q[:, :1] < 0, -q, q)
    # include rotations near 180 deg about each axis (trace ~ -1: the diagonal branches)
    q[:3] = [[1e-9, 1.0, 0, 0], [1e-9, 0, 1.0, 0], [1e-9, 0, 0, 1.0]]
    q = Q.normalize(q)
    np.testing.assert_allclose(Q.from_dcm(Q.to_dcm(q)), q, atol=1e-12)


def test_from_dcm_equals_scipy_rotation_from_matrix():
    """from_dcm is scipy's Rotation.from_matrix in numpy (no scipy import when a pipeline is validated): the same
    quaternion within 1e-15 for rotations, matrices orthonormal only to 1e-7 (orthogonalised by SVD first, as scipy
    does), rotations by ~180 deg about each axis (the diagonal branches), the identity, stacked shapes; and the same
    refusal of a non-positive determinant."""
    rng = np.random.default_rng(5)
    R = Rotation.random(3000, random_state=6).as_matrix()
    near_pi = Rotation.from_rotvec(np.pi * (1 - 1e-12) * np.eye(3)).as_matrix()
    rough = R[:800] + rng.normal(scale=1e-7, size=(800, 3, 3))
    M = np.concatenate([R, near_pi, rough, np.eye(3)[None]])
    ref = Rotation.from_matrix(M).as_quat()[:, [3, 0, 1, 2]]
    ref = np.where(ref[:, :1] < 0, -ref, ref)
    np.testing.assert_allclose(Q.from_dcm(M), ref, rtol=0, atol=1e-15)
    np.testing.assert_allclose(Q.from_dcm(M[:12].reshape(2, 2, 3, 3, 3)), ref[:12].reshape(2, 2, 3, 4), atol=1e-15)
    assert Q.from_dcm(np.eye(3)).shape == (4,)
    with pytest.raises(ValueError, match="non-positive determinant"):
        Q.from_dcm(np.diag([1.0, 1.0, -1.0]))


def test_compiled_dcm_kernel_equals_to_dcm():
    """The one compiled quaternion -> DCM kernel (used by the simulator and the strapdown process) equals to_dcm."""
    rng = np.random.default_rng(3)
    for q in rng.standard_normal((20, 4)):
        q = q / np.linalg.norm(q)
        C = np.empty((3, 3))
        Q.to_dcm_kernel(q, C)
        np.testing.assert_allclose(C, Q.to_dcm(q), rtol=0, atol=1e-14)
