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
from handeye.geometry.so3 import (
    _EYE3,
    _exp_coefficients,
    _norm3,
    _rodrigues,
    hat,
    right_jacobian,
    right_jacobian_inv,
    rotvec_from_matrix,
    slerp_matrix,
)

_SMALL_ANGLE = 1e-6
# Below this angle the coupling block of the SE(3) right Jacobian takes its series: its
# fourth- and fifth-order closed forms cancel to about 1e-16 / t^4 relative.
_COUPLING_SERIES_ANGLE = 1e-2


def make_transform(R: ArrayLike, t: ArrayLike) -> NDArray[np.float64]:
    """Homogeneous transforms (..., 4, 4) from rotations (..., 3, 3) and translations (..., 3)."""
    R = np.asarray(R, dtype=float)
    t = np.asarray(t, dtype=float)
    shape = R.shape[:-2]
    if shape != t.shape[:-1]:  # the common case needs no broadcasting (its check is slow)
        shape = np.broadcast_shapes(shape, t.shape[:-1])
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


def _third_coefficient(theta: NDArray[np.float64]) -> NDArray[np.float64]:
    """``(t - sin t) / t^3`` of the SO(3) left Jacobian (its other coefficient, ``(1 - cos t) /
    t^2``, is Rodrigues'), with its Taylor series near zero."""
    small = theta < _SMALL_ANGLE
    if not small.any():  # the common case: the branch's values, bit for bit (the power
        # ufunc, as an array's ** 3 calls it)
        out: NDArray[np.float64] = (theta - np.sin(theta)) / np.power(theta, 3)
        return out
    safe = np.where(small, 1.0, theta)
    return np.where(small, 1.0 / 6.0 - theta**2 / 120.0, (safe - np.sin(safe)) / safe**3)


def exp_se3(xi: ArrayLike) -> NDArray[np.float64]:
    """Transform (..., 4, 4) from a twist xi = [omega (rad), v (m)] of shape (..., 6)."""
    xi = np.asarray(xi, dtype=float)
    w, v = xi[..., :3], xi[..., 3:]
    theta = _norm3(w)
    a, b = _exp_coefficients(theta)
    K = hat(w)
    KK = K @ K
    # The rotation exp(hat(w)) = I + a K + b K^2 and the left Jacobian V = I + b K + c K^2
    # share the angle, K and K^2.
    V = _rodrigues(b, _third_coefficient(theta), K, KK)
    return make_transform(_rodrigues(a, b, K, KK), (V @ v[..., None])[..., 0])


def log_se3(T: ArrayLike) -> NDArray[np.float64]:
    """Twist [omega (rad), v (m)] (..., 6) of transforms (..., 4, 4); inverse of exp_se3."""
    T = np.asarray(T, dtype=float)
    w = rotvec_from_matrix(T[..., :3, :3])
    theta = _norm3(w)
    K = hat(w)
    # Closed form of V^-1 = I - K/2 + (1/t^2)(1 - (t/2) cot(t/2)) K^2, Taylor 1/12 near zero.
    small = theta < _SMALL_ANGLE
    if not small.any():  # the common case: the branch's values, bit for bit (np.square, as
        # an array's ** 2 computes it)
        half = theta / 2.0
        d = (1.0 - half / np.tan(half)) / np.square(theta)
    else:
        safe = np.where(small, 1.0, theta)
        half = safe / 2.0
        d = np.where(small, 1.0 / 12.0, (1.0 - half / np.tan(half)) / safe**2)
    Vinv = _EYE3 - 0.5 * K + d[..., None, None] * (K @ K)
    v = (Vinv @ T[..., :3, 3:])[..., 0]
    return np.concatenate([w, v], axis=-1)


def adjoint(T: ArrayLike) -> NDArray[np.float64]:
    """Adjoints (..., 6, 6) of transforms ``T_a_b`` (..., 4, 4), translation in metres, for
    twists ``[omega (rad), v (m)]``: ``T exp(xi) inv(T) = exp(adjoint(T) xi)``, so a twist
    expressed in frame b maps to the same motion expressed in frame a; ``[[R, 0], [hat(t) R,
    R]]``."""
    T = np.asarray(T, dtype=float)
    R, t = T[..., :3, :3], T[..., :3, 3]
    return _block_lower(R, hat(t) @ R)


def _coupling(xi: NDArray[np.float64]) -> NDArray[np.float64]:
    """The lower-left block ``Q`` (..., 3, 3) of the SE(3) right Jacobian at twists (..., 6):
    Barfoot's ``Q(rho, phi)`` (State Estimation for Robotics, 2017, eq. 7.86) of the left
    Jacobian at ``-xi``, in the rotation-first order."""
    W, V = hat(xi[..., :3]), hat(xi[..., 3:])
    t = _norm3(xi[..., :3])
    small = (t < _COUPLING_SERIES_ANGLE)[..., None, None]
    safe = np.where(t < _COUPLING_SERIES_ANGLE, 1.0, t)
    t2, s, c = t * t, np.sin(safe), np.cos(safe)
    c1 = np.where(small[..., 0, 0], 1 / 6 - t2 / 120 + t2 * t2 / 5040, (safe - s) / safe**3)
    c2 = np.where(
        small[..., 0, 0],
        1 / 24 - t2 / 720 + t2 * t2 / 40320,
        (safe**2 + 2 * c - 2) / (2 * safe**4),
    )
    c3 = np.where(
        small[..., 0, 0],
        1 / 120 - t2 / 2520 + t2 * t2 / 120960,
        (2 * safe - 3 * s + safe * c) / (2 * safe**5),
    )
    WV, VW, WW = W @ V, V @ W, W @ W
    WVW = WV @ W
    out: NDArray[np.float64] = (
        -0.5 * V
        + c1[..., None, None] * (WV + VW - WVW)
        - c2[..., None, None] * (WW @ V + VW @ W - 3 * WVW)
        + c3[..., None, None] * (WVW @ W + WW @ VW)
    )
    return out


def right_jacobian_se3(xi: ArrayLike) -> NDArray[np.float64]:
    """SE(3)'s right Jacobian (..., 6, 6) at twists ``[omega (rad), v (m)]`` (..., 6):
    ``exp_se3(xi + d) = exp_se3(xi) exp_se3(J_r(xi) d)`` to first order in d.
    ``[[J_r(omega), 0], [Q, J_r(omega)]]`` with SO(3)'s
    :func:`~handeye.geometry.so3.right_jacobian`."""
    xi = np.asarray(xi, dtype=float)
    return _block_lower(right_jacobian(xi[..., :3]), _coupling(xi))


def right_jacobian_se3_inv(xi: ArrayLike) -> NDArray[np.float64]:
    """The inverse of :func:`right_jacobian_se3` (..., 6, 6): ``log_se3(exp_se3(xi)
    exp_se3(e)) = xi + J_r^-1(xi) e`` to first order in e. Block triangular: ``[[J^-1, 0],
    [-J^-1 Q J^-1, J^-1]]`` with ``J^-1`` SO(3)'s
    :func:`~handeye.geometry.so3.right_jacobian_inv`."""
    xi = np.asarray(xi, dtype=float)
    Ji = right_jacobian_inv(xi[..., :3])
    return _block_lower(Ji, -(Ji @ _coupling(xi) @ Ji))


def _block_lower(diag: NDArray[np.float64], lower: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[[diag, 0], [lower, diag]]`` (..., 6, 6) from (..., 3, 3) blocks: the shape of the
    adjoint and of the SE(3) right Jacobian and its inverse, in the rotation-first order."""
    out = np.zeros(diag.shape[:-2] + (6, 6))
    out[..., :3, :3] = diag
    out[..., 3:, 3:] = diag
    out[..., 3:, :3] = lower
    return out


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
    ang = _norm3(rotvec_from_matrix(R))
    dist = _norm3(T1[..., :3, 3] - T2[..., :3, 3])
    return ang, dist
