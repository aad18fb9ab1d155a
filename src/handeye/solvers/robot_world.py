"""Closed forms for AX = YB: robot-world and hand-eye calibration at once (Shah; Li, Wang, Wu).

M. Shah, "Solving the robot-world/hand-eye calibration problem using the Kronecker product",
J. Mechanisms and Robotics 5(3):031007, 2013.
A. Li, L. Wang and D. Wu, "Simultaneous robot-world and hand-eye calibration using
dual-quaternions and Kronecker product", Int. J. Physical Sciences 5(10):1530-1536, 2010.

Mapping, in OpenCV's ``calibrateRobotWorldHandEye`` form ``P_i @ U = V @ Q_i`` per view:
P_i = the target pose in the camera (``world2cam``), Q_i = the base pose in the hand
(``base2gripper``), U = ``base2world``, V = ``gripper2cam``. :mod:`handeye.calibration` maps the
frames: for eye-in-hand with ``T_base_flange[i] @ X @ T_cam_target[i] = Y``, P = T_cam_target,
Q = inv(T_base_flange), U = inv(Y) and V = inv(X).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.se3 import make_transform
from handeye.solvers.scaled import normalize_rotation


def solve_shah(P: NDArray, Q: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(U, V), each (4, 4), of P[i] @ U = V @ Q[i] by Shah's Kronecker method; metres.

    The rotations come from the top singular pair of ``sum kron(R_Q, R_P)`` (column-major
    vectorisation), the translations from one 6-unknown least squares.
    """
    n = len(P)
    RP, tP = P[:, :3, :3], P[:, :3, 3]
    RQ, tQ = Q[:, :3, :3], Q[:, :3, 3]
    K = (RQ.reshape(n, 9).T @ RP.reshape(n, 9)).reshape(3, 3, 3, 3)
    K = K.transpose(0, 2, 1, 3).reshape(9, 9)
    Uk, _, Vt = np.linalg.svd(K)
    RU = normalize_rotation(Vt[0].reshape(3, 3).T)
    RV = normalize_rotation(Uk[:, 0].reshape(3, 3).T)
    C = np.zeros((n, 3, 6))
    C[:, :, :3] = -RP
    C[:, :, 3:] = np.eye(3)
    d = tP - tQ @ RV.T
    x, *_ = np.linalg.lstsq(C.reshape(3 * n, 6), d.reshape(3 * n), rcond=None)
    return make_transform(RU, x[:3]), make_transform(RV, x[3:])


def solve_li(P: NDArray, Q: NDArray) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(U, V), each (4, 4), of P[i] @ U = V @ Q[i] by Li, Wang and Wu's linear system; metres.

    Unknowns [vec(R_U), vec(R_V), t_U, t_V] (row-major vec), eq. (19), solved jointly in least
    squares; the rotation blocks are then projected onto SO(3).
    """
    n = len(P)
    RP, tP = P[:, :3, :3], P[:, :3, 3]
    RQ, tQ = Q[:, :3, :3], Q[:, :3, 3]
    eye3 = np.eye(3)
    M = np.zeros((n, 12, 24))
    M[:, :9, :9] = np.einsum("kij,ab->kiajb", RP, eye3).reshape(n, 9, 9)
    M[:, :9, 9:18] = -np.einsum("ij,kba->kiajb", eye3, RQ).reshape(n, 9, 9)
    M[:, 9:, 9:18] = np.einsum("ij,kb->kijb", eye3, tQ).reshape(n, 3, 9)
    M[:, 9:, 18:21] = -RP
    M[:, 9:, 21:24] = eye3
    rhs = np.zeros((n, 12))
    rhs[:, 9:] = tP
    x, *_ = np.linalg.lstsq(M.reshape(12 * n, 24), rhs.reshape(12 * n), rcond=None)
    RU = normalize_rotation(x[:9].reshape(3, 3))
    RV = normalize_rotation(x[9:18].reshape(3, 3))
    return make_transform(RU, x[18:21]), make_transform(RV, x[21:24])
