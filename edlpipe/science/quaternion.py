"""Hamilton quaternions, scalar first, vectorised over leading axes (shape ``(..., 4)`` = w, x, y, z).

Convention: a unit quaternion ``q`` (body -> inertial) rotates a body-frame vector into the inertial frame,
``v_I = q (x) [0, v_B] (x) q*`` (:func:`rotate`), with DCM ``C(q)`` such that ``v_I = C v_B`` (:func:`to_dcm`).
Kinematics with body-frame angular rate omega_B: ``dq/dt = 1/2 q (x) [0, omega_B]`` (e.g. Sola 2017,
"Quaternion kinematics for the error-state Kalman filter", Eq. 111; Markley & Crassidis 2014, section 3.3).

Propagation (:func:`propagate`) composes per-step increments ``dq_k = exp(dtheta_k / 2)``:

- ``"constant"``: rates held constant over each step (zero-order hold at the step start): dtheta = omega_k dt.
  The exponential map is then EXACT for piecewise-constant rates.
- ``"interpolated"``: rates linear between samples: dtheta = (omega_k + omega_k+1)/2 dt +
  (omega_k x omega_k+1) dt^2 / 12, the rotation vector with the coning correction for linearly varying rates
  (Bortz 1971; Savage 1998, "Strapdown inertial navigation integration algorithm design part 1", Eq. 7.1.1.1-11);
  local error O(dt^5) per step for smooth rates.

The products ``q0 (x) dq_0 (x) dq_1 (x) ...`` are formed by a parallel prefix scan (log2 N vectorised passes), so
there is no per-sample Python loop.

Conversions, rotation of vectors and interpolation are :class:`scipy.spatial.transform.Rotation` and
:class:`~scipy.spatial.transform.Slerp` (scalar LAST there; these wrappers take and return scalar FIRST and
broadcast over leading axes). What scipy does not offer stays here: the Hamilton product used by the prefix scan,
and the coning-corrected increment.
"""

from __future__ import annotations

import numpy as np

from . import compiled

__all__ = [
    "to_dcm_kernel",
    "multiply",
    "conjugate",
    "normalize",
    "rotate",
    "exp_rotvec",
    "from_axis_angle",
    "to_dcm",
    "from_dcm",
    "to_euler_zyx",
    "cumulative_product",
    "propagate",
    "slerp",
    "angle_between",
]

_TO_SCIPY = [1, 2, 3, 0]  # (w, x, y, z) -> scipy's (x, y, z, w)
_FROM_SCIPY = [3, 0, 1, 2]


def _rotation(q):
    """scipy Rotation of the flattened scalar-first quaternion array ``q`` (..., 4); imported on use (scipy is
    not loaded at CLI start)."""
    from scipy.spatial.transform import Rotation

    q = np.asarray(q, dtype=float)
    return Rotation.from_quat(np.ascontiguousarray(q.reshape(-1, 4)[:, _TO_SCIPY]))


def _quat(rot, shape) -> np.ndarray:
    """Scalar-first quaternions of a scipy Rotation, reshaped to ``shape + (4,)``."""
    return rot.as_quat()[:, _FROM_SCIPY].reshape(tuple(shape) + (4,))


def multiply(p, q) -> np.ndarray:
    """Hamilton product p (x) q, scalar first, broadcast over leading axes (not normalised: the prefix scan
    composes increments with it)."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack([
        pw * qw - px * qx - py * qy - pz * qz,
        pw * qx + px * qw + py * qz - pz * qy,
        pw * qy - px * qz + py * qw + pz * qx,
        pw * qz + px * qy - py * qx + pz * qw,
    ], axis=-1)


def conjugate(q) -> np.ndarray:
    """q* = (w, -x, -y, -z)."""
    return np.asarray(q, dtype=float) * np.array([1.0, -1.0, -1.0, -1.0])


def normalize(q) -> np.ndarray:
    """Unit quaternion(s)."""
    q = np.asarray(q, dtype=float)
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def rotate(q, v) -> np.ndarray:
    """Rotate vector(s) v (..., 3) by unit quaternion(s) q (..., 4): q (x) [0, v] (x) q* (broadcast)."""
    q = np.asarray(q, dtype=float)
    v = np.asarray(v, dtype=float)
    shape = np.broadcast_shapes(q.shape[:-1], v.shape[:-1])
    qb = np.array(np.broadcast_to(q, shape + (4,)))
    vb = np.array(np.broadcast_to(v, shape + (3,)))
    return _rotation(qb).apply(vb.reshape(-1, 3)).reshape(shape + (3,))


def exp_rotvec(theta) -> np.ndarray:
    """Quaternion of the rotation by rotation vector theta (..., 3), rad: (cos|t|/2, sin(|t|/2) t/|t|)."""
    from scipy.spatial.transform import Rotation

    th = np.asarray(theta, dtype=float)
    return _quat(Rotation.from_rotvec(th.reshape(-1, 3)), th.shape[:-1])


def from_axis_angle(axis, angle_rad) -> np.ndarray:
    """Quaternion of a rotation by ``angle_rad`` about ``axis`` (normalised here)."""
    axis = np.asarray(axis, dtype=float)
    axis = axis / np.linalg.norm(axis, axis=-1, keepdims=True)
    return exp_rotvec(axis * np.asarray(angle_rad, dtype=float)[..., None])


@compiled.kernel(inline="always")
def to_dcm_kernel(q, C):
    """Compiled :func:`to_dcm` of one unit quaternion ``q`` (w, x, y, z; body -> inertial) into ``C`` (3, 3), for
    other kernels (the simulator, the strapdown error-state process)."""
    w, x, y, z = q[0], q[1], q[2], q[3]
    C[0, 0] = 1.0 - 2.0 * (y * y + z * z)
    C[0, 1] = 2.0 * (x * y - w * z)
    C[0, 2] = 2.0 * (x * z + w * y)
    C[1, 0] = 2.0 * (x * y + w * z)
    C[1, 1] = 1.0 - 2.0 * (x * x + z * z)
    C[1, 2] = 2.0 * (y * z - w * x)
    C[2, 0] = 2.0 * (x * z - w * y)
    C[2, 1] = 2.0 * (y * z + w * x)
    C[2, 2] = 1.0 - 2.0 * (x * x + y * y)


def to_dcm(q) -> np.ndarray:
    """Direction-cosine matrix C (..., 3, 3) with v_I = C v_B for q body -> inertial."""
    q = np.asarray(q, dtype=float)
    return _rotation(q).as_matrix().reshape(q.shape[:-1] + (3, 3))


def from_dcm(C) -> np.ndarray:
    """Unit quaternion (w >= 0) of a rotation matrix C (..., 3, 3) with ``to_dcm(from_dcm(C)) = C``.

    The algorithm of scipy's ``Rotation.from_matrix``, in numpy (scipy costs ~0.25 s to import, and Phoenix's
    entry state calls this while a pipeline is validated, also in an all-cached run): a matrix that is not
    orthonormal to 1e-12 (a published DCM, orthonormal only to its printed digits) is replaced by the nearest
    rotation, U V^T of its singular value decomposition; then the quaternion is formed from the largest of the
    diagonal elements and the trace (Shepperd 1978; Markley 2008, "Unit quaternion from rotation matrix", JGCD 31(2),
    well conditioned for every rotation) and normalised. Equal to scipy's within 1e-15
    (tests/science/test_quaternion.py). For Karlgaard & Tynis' IMU-to-cruise DCM the result is 1.1e-7 from
    Shepperd's method on the raw matrix.
    """
    C = np.asarray(C, dtype=float)
    M = np.array(C.reshape(-1, 3, 3))
    if M.size and np.any(np.linalg.det(M) <= 0):
        raise ValueError("from_dcm: non-positive determinant (a left-handed or singular matrix is not a rotation)")
    ortho = np.all(np.isclose(M @ np.swapaxes(M, -1, -2), np.eye(3), rtol=1e-5, atol=1e-12), axis=(-2, -1))
    if not np.all(ortho):
        U, _, Vt = np.linalg.svd(M[~ortho], full_matrices=False)
        M[~ortho] = U @ Vt
    tr = M[:, 0, 0] + M[:, 1, 1] + M[:, 2, 2]
    choice = np.argmax(np.stack([M[:, 0, 0], M[:, 1, 1], M[:, 2, 2], tr], axis=-1), axis=-1)
    cases = np.stack([  # (w, x, y, z) times 4 * (the chosen component), one row per branch
        [M[:, 2, 1] - M[:, 1, 2], 1 - tr + 2 * M[:, 0, 0], M[:, 1, 0] + M[:, 0, 1], M[:, 2, 0] + M[:, 0, 2]],
        [M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] + M[:, 0, 1], 1 - tr + 2 * M[:, 1, 1], M[:, 2, 1] + M[:, 1, 2]],
        [M[:, 1, 0] - M[:, 0, 1], M[:, 2, 0] + M[:, 0, 2], M[:, 2, 1] + M[:, 1, 2], 1 - tr + 2 * M[:, 2, 2]],
        [1 + tr, M[:, 2, 1] - M[:, 1, 2], M[:, 0, 2] - M[:, 2, 0], M[:, 1, 0] - M[:, 0, 1]],
    ])  # (branch, component, n)
    q = cases[choice, :, np.arange(M.shape[0])]
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    q = q.reshape(C.shape[:-2] + (4,))
    return np.where(q[..., :1] < 0, -q, q)


def to_euler_zyx(q) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Yaw, pitch, roll (rad) of the 3-2-1 sequence q = q_z(yaw) (x) q_y(pitch) (x) q_x(roll) (output only)."""
    q = np.asarray(q, dtype=float)
    e = _rotation(q).as_euler("ZYX").reshape(q.shape[:-1] + (3,))
    return e[..., 0], e[..., 1], e[..., 2]


def cumulative_product(dq) -> np.ndarray:
    """Running products P_k = dq_0 (x) dq_1 (x) ... (x) dq_k of an (N, 4) array (parallel prefix scan)."""
    P = np.array(dq, dtype=float, copy=True)
    n = P.shape[0]
    s = 1
    while s < n:  # log2(N) vectorised passes (Hillis-Steele scan; the product is associative)
        P[s:] = multiply(P[:-s], P[s:])
        s *= 2
    return normalize(P)


def propagate(q0, t_s, omega_rad_s, method: str = "interpolated") -> np.ndarray:
    """Attitude quaternions at the rate-sample times from body rates.

    Parameters
    ----------
    q0 : array_like, shape (4,)
        Body -> inertial attitude at ``t_s[0]``.
    t_s : array_like, shape (N,)
        Increasing sample times, s.
    omega_rad_s : array_like, shape (N, 3)
        Body-frame angular rates, rad/s.
    method : {"interpolated", "constant"}
        Rate model between samples (module docstring).

    Returns
    -------
    ndarray, shape (N, 4)
        q(t_k), unit norm.
    """
    t = np.asarray(t_s, dtype=float)
    w = np.asarray(omega_rad_s, dtype=float)
    dt = np.diff(t)[:, None]
    if method == "constant":
        dtheta = w[:-1] * dt
    elif method == "interpolated":
        dtheta = 0.5 * (w[:-1] + w[1:]) * dt + np.cross(w[:-1], w[1:]) * dt**2 / 12.0
    else:
        raise ValueError(f"method must be 'interpolated' or 'constant'; got {method!r}")
    q0 = normalize(q0)
    if t.size == 1:
        return q0[None, :]
    P = cumulative_product(exp_rotvec(dtheta))
    return np.vstack([q0, normalize(multiply(q0, P))])


def slerp(t_q, q, t) -> np.ndarray:
    """Spherical linear interpolation of the quaternion series q (N, 4) at times t_q to times t (clamped);
    :class:`scipy.spatial.transform.Slerp`, shortest path."""
    from scipy.spatial.transform import Slerp

    t_q = np.asarray(t_q, dtype=float)
    t = np.clip(np.asarray(t, dtype=float), t_q[0], t_q[-1])
    out = _quat(Slerp(t_q, _rotation(q))(t.ravel()), t.shape)
    return normalize(out)


def angle_between(p, q) -> np.ndarray:
    """Rotation angle (rad) of p* (x) q: the attitude difference between p and q."""
    rel = multiply(conjugate(p), q)
    return 2 * np.arctan2(np.linalg.norm(rel[..., 1:], axis=-1), np.abs(rel[..., 0]))
