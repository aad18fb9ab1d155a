"""Rigid transforms as homogeneous matrices: compose, invert, exp/log, interpolation, points.

A pose is a float64 array (..., 4, 4) whose last row is [0, 0, 0, 1]; ``T_a_b`` is the pose of
frame b in frame a and maps coordinates ``p_a = T_a_b @ p_b``. Translations are in metres.
Twists are 6-vectors [omega, v]: rotation first (radians), then translation (metres), with
``T = exp(hat(xi))`` in the group's matrix exponential.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.so3 import hat, matrix_from_rotvec, rotvec_from_matrix, slerp_matrix

_SMALL_ANGLE = 1e-6


def make_transform(R: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous transforms (..., 4, 4) from rotations (..., 3, 3) and translations (..., 3)."""
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    shape = np.broadcast_shapes(R.shape[:-2], t.shape[:-1])
    T = np.zeros(shape + (4, 4))
    T[..., :3, :3] = R
    T[..., :3, 3] = t
    T[..., 3, 3] = 1.0
    return T


def invert(T: ArrayLike) -> NDArray[np.float64]:
    """Inverse of rigid transforms (..., 4, 4): ``invert(T_a_b) == T_b_a``, exact for rigid T."""
    T = np.asarray(T, dtype=float)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out = np.zeros_like(T)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ T[..., :3, 3:])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def compose(*Ts: ArrayLike) -> NDArray[np.float64]:
    """Product ``Ts[0] @ Ts[1] @ ...`` of transforms, broadcasting over leading axes."""
    if not Ts:
        raise InvalidArgumentError("Ts: compose needs at least one transform, got none")
    out = np.asarray(Ts[0], dtype=float)
    for T in Ts[1:]:
        out = out @ np.asarray(T, dtype=float)
    return out


def transform_points(T_a_b: ArrayLike, p_b: ArrayLike) -> NDArray[np.float64]:
    """Points (..., M, 3) in frame b mapped to frame a by T_a_b (..., 4, 4)."""
    T = np.asarray(T_a_b, dtype=float)
    p = np.asarray(p_b, dtype=float)
    p_a: NDArray[np.float64] = p @ np.swapaxes(T[..., :3, :3], -1, -2) + T[..., None, :3, 3]
    return p_a


def _left_jacobian_parts(
    theta: NDArray[np.float64],
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Coefficients b = (1 - cos t)/t^2 and c = (t - sin t)/t^3 of the SO(3) left Jacobian."""
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    b = np.where(small, 0.5 - theta**2 / 24.0, (1.0 - np.cos(safe)) / safe**2)
    c = np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (safe - np.sin(safe)) / safe**3)
    return b, c


def exp_se3(xi: ArrayLike) -> NDArray[np.float64]:
    """Transform (..., 4, 4) from a twist xi = [omega (rad), v (m)] of shape (..., 6)."""
    xi = np.asarray(xi, dtype=float)
    w, v = xi[..., :3], xi[..., 3:]
    theta = np.linalg.norm(w, axis=-1)
    b, c = _left_jacobian_parts(theta)
    K = hat(w)
    eye = np.broadcast_to(np.eye(3), K.shape)
    V = eye + b[..., None, None] * K + c[..., None, None] * (K @ K)
    return make_transform(matrix_from_rotvec(w), (V @ v[..., None])[..., 0])


def log_se3(T: ArrayLike) -> NDArray[np.float64]:
    """Twist [omega (rad), v (m)] (..., 6) of transforms (..., 4, 4); inverse of exp_se3."""
    T = np.asarray(T, dtype=float)
    w = rotvec_from_matrix(T[..., :3, :3])
    theta = np.linalg.norm(w, axis=-1)
    K = hat(w)
    small = theta < _SMALL_ANGLE
    safe = np.where(small, 1.0, theta)
    half = safe / 2.0
    # Closed form of V^-1 = I - K/2 + (1/t^2)(1 - (t/2) cot(t/2)) K^2, Taylor 1/12 near zero.
    d = np.where(small, 1.0 / 12.0, (1.0 - half / np.tan(half)) / safe**2)
    eye = np.broadcast_to(np.eye(3), K.shape)
    Vinv = eye - 0.5 * K + d[..., None, None] * (K @ K)
    v = (Vinv @ T[..., :3, 3:])[..., 0]
    return np.concatenate([w, v], axis=-1)


def interpolate(T0: ArrayLike, T1: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """Pose between T0 (t = 0) and T1 (t = 1): slerp of the rotation, linear translation.

    This decoupled interpolation is what robot controllers and pose streams mean by
    interpolating a pose at a time stamp; for screw motion use
    ``T0 @ exp_se3(t * log_se3(invert(T0) @ T1))``. ``t`` broadcasts over leading axes.
    """
    T0 = np.asarray(T0, dtype=float)
    T1 = np.asarray(T1, dtype=float)
    tt = np.asarray(t, dtype=float)
    R = slerp_matrix(T0[..., :3, :3], T1[..., :3, :3], tt)
    p = (1.0 - tt[..., None]) * T0[..., :3, 3] + tt[..., None] * T1[..., :3, 3]
    return make_transform(R, p)


def pose_distance(T1: ArrayLike, T2: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotation angle (rad) and translation distance (m) between poses, each shape (...)."""
    T1 = np.asarray(T1, dtype=float)
    T2 = np.asarray(T2, dtype=float)
    R = np.swapaxes(T1[..., :3, :3], -1, -2) @ T2[..., :3, :3]
    ang = np.linalg.norm(rotvec_from_matrix(R), axis=-1)
    dist = np.linalg.norm(T1[..., :3, 3] - T2[..., :3, 3], axis=-1)
    return ang, dist
