"""Derivatives of the hand-eye chain's predictions: the analytic Jacobians of the refiners.

:mod:`handeye.refine.ml` and :mod:`handeye.refine.bundle` predict the target's pose in the
camera through the chain ``C_i = inv(H_i @ X) @ Y`` (``H_i = F_i = T_base_flange[i]``
eye-in-hand, ``inv(F_i)`` eye-to-hand) and compare its image points, or the pose itself, with
the measurements. Any change of an unknown moves ``C_i`` by a left twist, ``C_i -> exp(eps)
C_i`` with ``eps = [omega (rad), v (m)]`` in the camera frame, and to first order:

* X's right twist (``X -> X exp(eps_X)``) gives ``eps = -eps_X``;
* Y's (``Y -> Y exp(eps_Y)``) gives ``eps = Ad(C_i) eps_Y``;
* a flange pose's (``F_i -> F_i exp(eps_F)``) gives ``eps = -Ad(inv(X)) eps_F`` eye-in-hand
  and ``eps = Ad(inv(X) F_i) eps_F`` eye-to-hand.

A Jacobian is then the observations' derivative with respect to ``eps`` (here) times each
unknown's map to its twist (the refiner's parametrisation, e.g. SO(3)'s right Jacobian for a
rotation vector). ``Ad`` is :func:`handeye.geometry.se3.adjoint`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.projection import project_pinhole_jacobian
from handeye.geometry.se3 import adjoint, invert, log_se3, right_jacobian_se3_inv
from handeye.setup import Setup

__all__ = [
    "flange_twist_jacobian",
    "pixel_twist_jacobian",
    "points_in_camera",
    "pose_twist_jacobian",
    "xy_twist_jacobian",
]


def points_in_camera(C: NDArray, P: NDArray) -> NDArray:
    """Model points ``P`` (M, 3) in the target frame, metres, mapped into the camera by their
    own view's ``C`` = ``T_cam_target`` (M, 4, 4): (M, 3), metres; the points whose image
    :func:`pixel_twist_jacobian` differentiates."""
    out: NDArray = np.einsum("pij,pj->pi", C[:, :3, :3], P) + C[:, :3, 3]
    return out


def xy_twist_jacobian(C: NDArray, J_X: NDArray, J_Y: NDArray) -> NDArray:
    """Per view (N, 6, 12): the left twist of ``C_i`` against X's and Y's unknowns.

    ``C`` (N, 4, 4) are the predicted ``T_cam_target``, metres; ``J_X``, ``J_Y`` (6, 6) map
    X's and Y's unknowns to their right twists ``[omega, v]``."""
    D_Y = adjoint(C) @ J_Y
    return np.concatenate([np.broadcast_to(-J_X, D_Y.shape), D_Y], axis=2)


def flange_twist_jacobian(setup: Setup, X: NDArray, F: NDArray, J_F: NDArray) -> NDArray:
    """Per view (N, 6, 6): the left twist of ``C_i`` against view i's flange unknowns.

    ``X`` (4, 4) (``T_flange_cam`` eye-in-hand, ``T_base_cam`` eye-to-hand) and ``F``
    (N, 4, 4) = ``T_base_flange``, metres; ``J_F`` (N, 6, 6) maps view i's unknowns to the
    right twist of ``F_i``."""
    X_inv = invert(X)
    if setup is Setup.EYE_IN_HAND:
        out: NDArray = -(adjoint(X_inv) @ J_F)
        return out
    return adjoint(X_inv @ F) @ J_F


def pixel_twist_jacobian(p_cam: NDArray, K: NDArray, dist: NDArray | None) -> NDArray:
    """The derivative (M, 2, 6) of the image points (pixels) of camera-frame points ``p_cam``
    (M, 3), metres, with respect to the left twist of the camera-target pose."""
    J_p = project_pinhole_jacobian(p_cam, K, dist)[1]
    # d (exp(eps) p) / d eps = [-hat(p), I], and a row a of J_p times -hat(p) is p x a.
    out: NDArray = np.concatenate([np.cross(p_cam[:, None, :], J_p), J_p], axis=2)
    return out


def pose_twist_jacobian(C: NDArray, C_meas: NDArray) -> tuple[NDArray, NDArray]:
    """The twists ``log(inv(C_i) @ C_meas_i)`` (N, 6), ``[omega (rad), v (m)]`` in the
    predicted target frame, of the measured target poses ``T_cam_target`` against the predicted
    ones (N, 4, 4), metres, and their derivative (N, 6, 6) with respect to the left twist of
    the predicted pose: ``inv(exp(eps) C) C_meas = E exp(-Ad(inv(C_meas)) eps)``."""
    r = log_se3(invert(C) @ C_meas)
    return r, -(right_jacobian_se3_inv(r) @ adjoint(invert(C_meas)))
