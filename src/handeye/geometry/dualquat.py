"""Unit dual quaternions for rigid transforms.

A dual quaternion is an 8-vector [real (w, x, y, z), dual (w, x, y, z)], with
``real = q`` the rotation's unit quaternion and ``dual = 0.5 * (0, t) * q`` for translation t in
metres, so that ``(q_r + eps q_d)`` composes like the transforms it represents. Both q and -q
give the same transform; :func:`dualquat_from_transform` returns the one with real w >= 0.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import (
    matrix_from_quat_wxyz,
    quat_wxyz_conjugate,
    quat_wxyz_from_matrix,
    quat_wxyz_multiply,
)


def _pure(t: NDArray[np.float64]) -> NDArray[np.float64]:
    return np.concatenate([np.zeros(t.shape[:-1] + (1,)), t], axis=-1)


def dualquat_from_transform(T: ArrayLike) -> NDArray[np.float64]:
    """Dual quaternion (..., 8) of transforms (..., 4, 4), real part canonical (w >= 0)."""
    T = np.asarray(T, dtype=float)
    q = quat_wxyz_from_matrix(T[..., :3, :3])
    d = 0.5 * quat_wxyz_multiply(_pure(T[..., :3, 3]), q)
    return np.concatenate([q, d], axis=-1)


def transform_from_dualquat(dq: ArrayLike) -> NDArray[np.float64]:
    """Transform (..., 4, 4) of unit dual quaternions (..., 8); the real part is renormalised
    together with the dual part, which keeps their orthogonality."""
    dq = np.asarray(dq, dtype=float)
    n = np.linalg.norm(dq[..., :4], axis=-1, keepdims=True)
    q = dq[..., :4] / n
    d = dq[..., 4:] / n
    t = 2.0 * quat_wxyz_multiply(d, quat_wxyz_conjugate(q))[..., 1:]
    return make_transform(matrix_from_quat_wxyz(q), t)


def dualquat_multiply(a: ArrayLike, b: ArrayLike) -> NDArray[np.float64]:
    """Product a * b of dual quaternions (..., 8): the transform ``T(a) @ T(b)``."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    real = quat_wxyz_multiply(a[..., :4], b[..., :4])
    dual = quat_wxyz_multiply(a[..., :4], b[..., 4:]) + quat_wxyz_multiply(a[..., 4:], b[..., :4])
    return np.concatenate([real, dual], axis=-1)


def dualquat_conjugate(dq: ArrayLike) -> NDArray[np.float64]:
    """Quaternion conjugate of both parts; the inverse of a unit dual quaternion."""
    dq = np.asarray(dq, dtype=float)
    return np.concatenate([quat_wxyz_conjugate(dq[..., :4]), quat_wxyz_conjugate(dq[..., 4:])], -1)
