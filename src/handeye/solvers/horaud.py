"""Horaud-Dornaika closed form for AX = XB (the linear, quaternion form).

R. Horaud and F. Dornaika, "Hand-eye calibration", Int. J. Robotics Research 14(3):195-210, 1995.

Mapping: A_k = hand motion, B_k = camera motion, X = the hand-eye transform.

Rotation: q_A q_X = q_X q_B is ``(Q(q_A) - W(q_B)) q_X = 0`` with Q and W the left and right
quaternion product matrices (appendix A; their bases are
:data:`handeye.geometry.so3.LEFT_PRODUCT_BASIS` and ``RIGHT_PRODUCT_BASIS``); q_X is the
eigenvector of the smallest eigenvalue of ``sum (Q - W)^T (Q - W)`` (eq. 47). Translation: least
squares of ``(I - R_A) t_X = t_A - R_X t_B``. Same as OpenCV's ``CALIB_HAND_EYE_HORAUD``, with
consistent quaternion signs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import LEFT_PRODUCT_BASIS, RIGHT_PRODUCT_BASIS, matrix_from_quat_wxyz
from handeye.solvers.common import translation_lstsq
from handeye.solvers.motions import Motions

# sum_k Q(q_A)^T W(q_B) = sum_ab (sum_k q_A,a q_B,b) LB[a]^T RB[b]: a constant (16, 16) map.
_HORAUD_BASIS = np.einsum("aji,bjl->abil", LEFT_PRODUCT_BASIS, RIGHT_PRODUCT_BASIS).reshape(16, 16)


def horaud_quaternion(qa: NDArray, qb: NDArray) -> NDArray[np.float64]:
    """q_X (4,) from sign-consistent motion quaternions (M, 4) by eq. (47).

    For unit quaternions ``(Q - W)^T (Q - W) = 2 I - Q^T W - W^T Q``, and ``sum Q(q_A)^T W(q_B)``
    is bilinear in the quaternions: one (4, M) @ (M, 4) product and a constant contraction.
    """
    K = ((qa.T @ qb).reshape(16) @ _HORAUD_BASIS).reshape(4, 4)
    S = 2.0 * len(qa) * np.eye(4) - K - K.T
    _, vecs = np.linalg.eigh(S)
    return vecs[:, 0]


def horaud_rotation(qa: NDArray, qb: NDArray) -> NDArray[np.float64]:
    """R_X (3, 3) from sign-consistent motion quaternions (M, 4) by eq. (47)."""
    return matrix_from_quat_wxyz(horaud_quaternion(qa, qb))


def solve_horaud(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    qa, qb = m.quats
    R = horaud_rotation(qa, qb)
    return make_transform(R, translation_lstsq(m, R))
