"""Horaud-Dornaika closed form for AX = XB (the linear, quaternion form).

R. Horaud and F. Dornaika, "Hand-eye calibration", Int. J. Robotics Research 14(3):195-210, 1995.

Mapping: A_k = hand motion, B_k = camera motion, X = the hand-eye transform.

Rotation: q_A q_X = q_X q_B is ``(Q(q_A) - W(q_B)) q_X = 0`` with Q and W the left and right
quaternion product matrices (appendix A); q_X is the eigenvector of the smallest eigenvalue of
``sum (Q - W)^T (Q - W)`` (eq. 47). Translation: least squares of ``(I - R_A) t_X = t_A - R_X
t_B``. Same as OpenCV's ``CALIB_HAND_EYE_HORAUD``, with consistent quaternion signs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_quat_wxyz
from handeye.solvers.common import consistent_quaternions, translation_lstsq


def quat_left_matrix(q: NDArray) -> NDArray[np.float64]:
    """Q(q) (..., 4, 4) with ``q * p == Q(q) @ p`` (quaternions w, x, y, z)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([w, -x, -y, -z], -1),
            np.stack([x, w, -z, y], -1),
            np.stack([y, z, w, -x], -1),
            np.stack([z, -y, x, w], -1),
        ],
        -2,
    )


def quat_right_matrix(q: NDArray) -> NDArray[np.float64]:
    """W(q) (..., 4, 4) with ``p * q == W(q) @ p`` (quaternions w, x, y, z)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    return np.stack(
        [
            np.stack([w, -x, -y, -z], -1),
            np.stack([x, w, z, -y], -1),
            np.stack([y, -z, w, x], -1),
            np.stack([z, y, -x, w], -1),
        ],
        -2,
    )


def solve_horaud(A: NDArray, B: NDArray) -> NDArray[np.float64]:
    """X (4, 4) from motions A, B (M, 4, 4) with A[k] @ X ~= X @ B[k]; metres."""
    qa, qb = consistent_quaternions(A[:, :3, :3], B[:, :3, :3])
    D = quat_left_matrix(qa) - quat_right_matrix(qb)
    S = np.einsum("kji,kjl->il", D, D)
    _, vecs = np.linalg.eigh(S)
    R = matrix_from_quat_wxyz(vecs[:, 0])
    return make_transform(R, translation_lstsq(A, B, R))
