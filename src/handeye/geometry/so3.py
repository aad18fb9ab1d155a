"""Rotations: matrices, unit quaternions (w, x, y, z), rotation vectors, slerp, geodesic distance.

Every function broadcasts over leading axes: a rotation matrix argument has shape (..., 3, 3), a
quaternion (..., 4) in Hamilton convention, scalar first, and a rotation vector (..., 3) in radians
(axis times angle). Rotations are active: ``v_a = R_a_b @ v_b``. Quaternions are returned in the
canonical hemisphere w >= 0 unless a function says otherwise.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

# Below this angle (radians) the Taylor branches of exp/log are used: the closed forms lose
# precision as sin(theta)/theta -> 0/0.
_SMALL_ANGLE = 1e-6
# Below this angle the Jacobians' third-order coefficients take their series: their closed
# forms cancel to about 1e-16 / t^2 relative there.
_SERIES_ANGLE = 1e-4

# The identity, broadcast against stacks of matrices (read-only: shared by every call).
_EYE3 = np.eye(3)
_EYE3.flags.writeable = False


def _norm3(w: NDArray[np.float64]) -> NDArray[np.float64]:
    """``np.linalg.norm(w, axis=-1)`` of float vectors, bit for bit (numpy's own operations:
    the sum of squares along the last axis, then the square root), without its dispatch: these
    functions run on small arrays many times, where the dispatch is most of the cost."""
    out: NDArray[np.float64] = np.sqrt(np.add.reduce(w * w, axis=-1))
    return out


def hat(v: ArrayLike) -> NDArray[np.float64]:
    """Skew-symmetric matrix of a 3-vector: ``hat(v) @ u == cross(v, u)``, shape (..., 3, 3)."""
    v = np.asarray(v, dtype=float)
    out = np.zeros(v.shape[:-1] + (3, 3))
    out[..., 0, 1] = -v[..., 2]
    out[..., 0, 2] = v[..., 1]
    out[..., 1, 0] = v[..., 2]
    out[..., 1, 2] = -v[..., 0]
    out[..., 2, 0] = -v[..., 1]
    out[..., 2, 1] = v[..., 0]
    return out


def vee(M: ArrayLike) -> NDArray[np.float64]:
    """Inverse of :func:`hat`: the 3-vector of the skew part of M, shape (..., 3)."""
    M = np.asarray(M, dtype=float)
    out: NDArray[np.float64] = 0.5 * np.stack(
        [M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]],
        axis=-1,
    )
    return out


def _exp_coefficients(
    theta: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``sin(t) / t`` and ``(1 - cos t) / t^2`` of angles (radians), with their Taylor series
    below :data:`_SMALL_ANGLE`: Rodrigues' coefficients of ``exp(hat(w))``."""
    small = theta < _SMALL_ANGLE
    if not small.any():  # the common case: the branches' values, bit for bit (np.square is
        # what an array's ** 2 computes; a numpy scalar's ** 2 calls pow, which may differ)
        return np.sin(theta) / theta, (1.0 - np.cos(theta)) / np.square(theta)
    safe = np.where(small, 1.0, theta)
    a: NDArray[np.float64] = np.where(small, 1.0 - theta**2 / 6.0, np.sin(safe) / safe)
    b: NDArray[np.float64] = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    return a, b


def _rodrigues(
    a: NDArray[np.float64], b: NDArray[np.float64], K: NDArray[np.float64], KK: NDArray[np.float64]
) -> NDArray[np.float64]:
    """``I + a K + b K^2`` over stacks (``a``, ``b`` of shape (...), ``K``, ``KK = K @ K`` of
    shape (..., 3, 3)): the rotation of :func:`matrix_from_rotvec` and the left Jacobian of
    :func:`handeye.geometry.se3.exp_se3`."""
    out: NDArray[np.float64] = _EYE3 + a[..., None, None] * K + b[..., None, None] * KK
    return out


def matrix_from_rotvec(rotvec: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix (..., 3, 3) from a rotation vector (..., 3) in radians (SO(3) exp)."""
    w = np.asarray(rotvec, dtype=float)
    a, b = _exp_coefficients(_norm3(w))
    K = hat(w)
    return _rodrigues(a, b, K, K @ K)


def right_jacobian(rotvec: ArrayLike) -> NDArray[np.float64]:
    """SO(3)'s right Jacobian (..., 3, 3) at rotation vectors (..., 3), radians:
    ``exp(w + d) = exp(w) exp(J_r(w) d)`` to first order in d. ``J_r = I - b K + c K^2``
    with ``K = hat(w)``, ``b = (1 - cos t) / t^2``, ``c = (t - sin t) / t^3``."""
    w = np.asarray(rotvec, dtype=float)
    t = _norm3(w)
    _, b = _exp_coefficients(t)
    small = t < _SERIES_ANGLE
    safe = np.where(small, 1.0, t)
    c = np.where(small, 1.0 / 6.0 - t**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    K = hat(w)
    return _rodrigues(-b, c, K, K @ K)


def right_jacobian_inv(rotvec: ArrayLike) -> NDArray[np.float64]:
    """The inverse of :func:`right_jacobian` (..., 3, 3): ``log(exp(w) exp(e)) = w +
    J_r^-1(w) e`` to first order in e. ``J_r^-1 = I + K / 2 + d K^2`` with ``d = 1 / t^2 -
    (1 + cos t) / (2 t sin t)``; unbounded as the angle nears pi, where the log is not smooth."""
    w = np.asarray(rotvec, dtype=float)
    t = _norm3(w)
    small = t < _SERIES_ANGLE
    safe = np.where(small, 1.0, t)
    sin = np.maximum(np.sin(safe), 1e-300)
    d = np.where(
        small, 1.0 / 12.0 + t**2 / 720.0, 1.0 / safe**2 - (1.0 + np.cos(safe)) / (2.0 * safe * sin)
    )
    K = hat(w)
    return _rodrigues(np.full_like(t, 0.5), d, K, K @ K)


def rotvec_from_matrix(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector (..., 3) in radians, angle in [0, pi], from a rotation matrix (SO(3) log).

    Goes through the quaternion, which stays accurate near 0 and near pi, where the textbook
    ``acos((trace - 1) / 2)`` formula loses half its digits.
    """
    return rotvec_from_quat_wxyz(quat_wxyz_from_matrix(R))


def _shepperd_tensor() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Constant (9, 16) map and (16,) offset with ``cand = R.reshape(9) @ T + c``, where
    ``cand.reshape(4, 4)[p]`` = 4 q_p q for pivot p in (w, x, y, z)."""
    T = np.zeros((3, 3, 4, 4))
    c = np.zeros((4, 4))
    c[:, :] = 0.0
    c[[0, 1, 2, 3], [0, 1, 2, 3]] = 1.0
    tr = {0: (1, 1, 1), 1: (1, -1, -1), 2: (-1, 1, -1), 3: (-1, -1, 1)}
    for p, signs in tr.items():
        for k in range(3):
            T[k, k, p, p] = signs[k]
    # Off-diagonal entries: antisymmetric parts pair with w, symmetric parts pair x, y, z.
    pairs = {
        (0, 1): ((2, 1), (1, 2), -1),
        (0, 2): ((0, 2), (2, 0), -1),
        (0, 3): ((1, 0), (0, 1), -1),
        (1, 2): ((0, 1), (1, 0), 1),
        (1, 3): ((0, 2), (2, 0), 1),
        (2, 3): ((1, 2), (2, 1), 1),
    }
    for (a, b), ((i, j), (k, m), sgn) in pairs.items():
        for p, q in ((a, b), (b, a)):
            T[i, j, p, q] += 1.0
            T[k, m, p, q] += sgn
    return T.reshape(9, 16), c.reshape(16)


_SHEPPERD_T, _SHEPPERD_C = _shepperd_tensor()


def quat_wxyz_from_matrix(R: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z), canonical w >= 0, from a rotation matrix (..., 3, 3).

    Shepperd's method: of the four candidate pivots (w, x, y, z) it divides by the largest, so
    no branch divides by a small number. The four candidate rows are one linear map of R.
    """
    R = np.asarray(R, dtype=float)
    lead = R.shape[:-2]
    cand = (R.reshape(-1, 9) @ _SHEPPERD_T + _SHEPPERD_C).reshape(-1, 4, 4)
    idx = np.arange(cand.shape[0])
    pivot = np.argmax(cand.reshape(-1, 16)[:, ::5], axis=-1)
    q: NDArray[np.float64] = cand[idx, pivot]
    # Row p is 4 q_p q: dividing by its norm with the sign of its w entry gives w >= 0.
    w = q[:, 0]
    scale = np.where(w < 0, -1.0, 1.0) / np.sqrt(np.einsum("ij,ij->i", q, q))
    q = q * scale[:, None]
    if not w.all():
        q = quat_wxyz_canonical(q)
    return q.reshape(lead + (4,))


def matrix_from_quat_wxyz(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation matrix (..., 3, 3) from a unit quaternion (w, x, y, z); q is not renormalised."""
    q = np.asarray(q, dtype=float)
    w, x, y, z = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    R = np.empty(q.shape[:-1] + (3, 3))
    R[..., 0, 0] = 1 - 2 * (y * y + z * z)
    R[..., 0, 1] = 2 * (x * y - z * w)
    R[..., 0, 2] = 2 * (x * z + y * w)
    R[..., 1, 0] = 2 * (x * y + z * w)
    R[..., 1, 1] = 1 - 2 * (x * x + z * z)
    R[..., 1, 2] = 2 * (y * z - x * w)
    R[..., 2, 0] = 2 * (x * z - y * w)
    R[..., 2, 1] = 2 * (y * z + x * w)
    R[..., 2, 2] = 1 - 2 * (x * x + y * y)
    return R


def quat_wxyz_canonical(q: ArrayLike) -> NDArray[np.float64]:
    """The same rotation's quaternion with w >= 0 (at w = 0 the first non-zero part > 0)."""
    q = np.array(q, dtype=float)
    w = q[..., :1]
    if np.all(w != 0):
        return np.where(w < 0, -q, q)
    # The first non-zero component decides the sign, so w = 0 quaternions get a unique form too.
    nz = np.abs(q) > 1e-15
    first = np.argmax(nz, axis=-1)
    lead = np.take_along_axis(q, first[..., None], axis=-1)
    return np.where(lead < 0, -q, q)


def quat_wxyz_multiply(p: ArrayLike, q: ArrayLike) -> NDArray[np.float64]:
    """Hamilton product p * q of quaternions (w, x, y, z), broadcasting; not canonicalised."""
    p = np.asarray(p, dtype=float)
    q = np.asarray(q, dtype=float)
    pw, px, py, pz = np.moveaxis(p, -1, 0)
    qw, qx, qy, qz = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            pw * qw - px * qx - py * qy - pz * qz,
            pw * qx + px * qw + py * qz - pz * qy,
            pw * qy - px * qz + py * qw + pz * qx,
            pw * qz + px * qy - py * qx + pz * qw,
        ],
        axis=-1,
    )


def quat_wxyz_conjugate(q: ArrayLike) -> NDArray[np.float64]:
    """Conjugate (w, -x, -y, -z); the inverse of a unit quaternion."""
    q = np.array(q, dtype=float)
    q[..., 1:] *= -1.0
    return q


def quat_wxyz_from_xyzw(q_xyzw: ArrayLike) -> NDArray[np.float64]:
    """Reorder a scalar-last quaternion (x, y, z, w) to scalar-first (w, x, y, z)."""
    return np.roll(np.asarray(q_xyzw, dtype=float), 1, axis=-1)


def quat_xyzw_from_wxyz(q_wxyz: ArrayLike) -> NDArray[np.float64]:
    """Reorder a scalar-first quaternion (w, x, y, z) to scalar-last (x, y, z, w)."""
    return np.roll(np.asarray(q_wxyz, dtype=float), -1, axis=-1)


def quat_wxyz_from_rotvec(rotvec: ArrayLike) -> NDArray[np.float64]:
    """Unit quaternion (w, x, y, z) from a rotation vector in radians; w >= 0 for angles <= pi."""
    w = np.asarray(rotvec, dtype=float)
    theta = np.linalg.norm(w, axis=-1)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    s = np.where(small, 0.5 - theta**2 / 48.0, np.sin(safe / 2) / safe)
    return np.concatenate([np.cos(theta / 2)[..., None], s[..., None] * w], axis=-1)


def rotvec_from_quat_wxyz(q: ArrayLike) -> NDArray[np.float64]:
    """Rotation vector (..., 3), angle in [0, pi], from a unit quaternion (w, x, y, z)."""
    q = np.asarray(q, dtype=float)
    w = q[..., 0]
    sgn = np.where(w < 0, -1.0, 1.0)  # q and -q are one rotation: use the w >= 0 form
    v = q[..., 1:]
    s = np.sqrt(np.einsum("...i,...i->...", v, v))
    aw = w * sgn
    # atan2 keeps full precision at both ends, unlike acos(w) near 0 or asin(s) near pi.
    theta = 2.0 * np.arctan2(s, aw)
    small = s < _SMALL_ANGLE
    scale: NDArray[np.float64]
    if not small.any():  # the common case; the same values as the branch below
        scale = theta / s
    else:  # near zero theta / s -> 2 / w; w ~ 1 there, so no division by a small number
        scale = np.where(small, 2.0 / np.maximum(aw, 0.5), theta / np.where(small, 1.0, s))
    rotvec: NDArray[np.float64] = (scale * sgn)[..., None] * v
    return rotvec


def rotation_angle(R: ArrayLike) -> NDArray[np.float64]:
    """Rotation angle in radians, in [0, pi], of rotation matrices (..., 3, 3)."""
    return _norm3(rotvec_from_matrix(R))


def rotation_distance(R1: ArrayLike, R2: ArrayLike) -> NDArray[np.float64]:
    """Geodesic distance in radians, in [0, pi], between rotations: the angle of R1^T R2."""
    R1 = np.asarray(R1, dtype=float)
    R2 = np.asarray(R2, dtype=float)
    return rotation_angle(np.swapaxes(R1, -1, -2) @ R2)


def slerp_quat_wxyz(q0: ArrayLike, q1: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """Spherical linear interpolation between unit quaternions, along the shorter arc.

    ``t`` in [0, 1] broadcasts against the leading axes of ``q0`` and ``q1``; t = 0 gives q0 and
    t = 1 gives q1 (up to sign). Returns canonical quaternions (w >= 0).
    """
    q0 = np.asarray(q0, dtype=float)
    q1 = np.asarray(q1, dtype=float)
    t = np.asarray(t, dtype=float)[..., None]
    d = np.sum(q0 * q1, axis=-1, keepdims=True)
    q1 = np.where(d < 0, -q1, q1)  # shorter arc
    d = np.abs(d)
    omega = np.arccos(np.clip(d, -1.0, 1.0))
    so = np.sin(omega)
    near = so < 1e-9
    safe = np.where(near, 1.0, so)
    w0 = np.where(near, 1.0 - t, np.sin((1.0 - t) * omega) / safe)
    w1 = np.where(near, t, np.sin(t * omega) / safe)
    q = w0 * q0 + w1 * q1
    return quat_wxyz_canonical(q / np.linalg.norm(q, axis=-1, keepdims=True))


def slerp_matrix(R0: ArrayLike, R1: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """Geodesic interpolation between rotation matrices: ``R0 @ exp(t log(R0^T R1))``."""
    R0 = np.asarray(R0, dtype=float)
    R1 = np.asarray(R1, dtype=float)
    w = rotvec_from_matrix(np.swapaxes(R0, -1, -2) @ R1)
    t = np.asarray(t, dtype=float)[..., None]
    out: NDArray[np.float64] = R0 @ matrix_from_rotvec(t * w)
    return out


def project_to_so3(M: ArrayLike) -> NDArray[np.float64]:
    """Nearest rotation matrix (Frobenius) to each 3x3 matrix, det = +1 enforced (SVD)."""
    M = np.asarray(M, dtype=float)
    U, _, Vt = np.linalg.svd(M)
    d = np.sign(np.linalg.det(U @ Vt))
    d = np.where(d == 0, 1.0, d)
    D = np.ones(M.shape[:-2] + (3,))
    D[..., 2] = d
    R: NDArray[np.float64] = (U * D[..., None, :]) @ Vt
    return R


def _quat_outer_to_matrix() -> NDArray[np.float64]:
    """C (16, 9) with ``R.reshape(9) == kron(q, q) @ C`` for unit q = (w, x, y, z).

    The homogeneous quadratic form of the rotation matrix (``1 - 2(y^2 + z^2)`` written as
    ``w^2 + x^2 - y^2 - z^2``), so that sums of rotations over many quaternions are one matrix
    product with the sum of their outer products.
    """
    w, x, y, z = range(4)
    terms = {
        (0, 0): [(w, w, 1), (x, x, 1), (y, y, -1), (z, z, -1)],
        (0, 1): [(x, y, 2), (w, z, -2)],
        (0, 2): [(x, z, 2), (w, y, 2)],
        (1, 0): [(x, y, 2), (w, z, 2)],
        (1, 1): [(w, w, 1), (x, x, -1), (y, y, 1), (z, z, -1)],
        (1, 2): [(y, z, 2), (w, x, -2)],
        (2, 0): [(x, z, 2), (w, y, -2)],
        (2, 1): [(y, z, 2), (w, x, 2)],
        (2, 2): [(w, w, 1), (x, x, -1), (y, y, -1), (z, z, 1)],
    }
    C = np.zeros((4, 4, 3, 3))
    for (i, j), coeffs in terms.items():
        for a, b, c in coeffs:
            C[a, b, i, j] += 0.5 * c
            C[b, a, i, j] += 0.5 * c
    return C.reshape(16, 9)


#: R.reshape(..., 9) == (q[..., :, None] * q[..., None, :]).reshape(..., 16) @ QUAT_OUTER_TO_MATRIX
QUAT_OUTER_TO_MATRIX = _quat_outer_to_matrix()


def _product_bases() -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Bases (4, 4, 4) of the left and right product matrices: ``L(p) = sum_a p_a LB[a]`` with
    ``p * q == L(p) @ q`` and ``W(q) = sum_b q_b RB[b]`` with ``p * q == W(q) @ p``."""
    e = np.eye(4)
    LB = np.stack(
        [np.stack([quat_wxyz_multiply(e[a], e[b]) for b in range(4)], 1) for a in range(4)]
    )
    RB = np.stack(
        [np.stack([quat_wxyz_multiply(e[a], e[b]) for a in range(4)], 1) for b in range(4)]
    )
    return LB, RB


LEFT_PRODUCT_BASIS, RIGHT_PRODUCT_BASIS = _product_bases()
