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
from handeye.geometry.so3 import matrix_from_quat_wxyz
from handeye.solvers.motions import Motions
from handeye.solvers.stacked import (
    TRANSLATION_MOMENTS,
    MomentFunction,
    Moments,
    StackedMotions,
    horaud_from_product,
    horaud_quaternions,
    translation_lstsq_moments,
)


def horaud_rotation(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """R_X (3, 3) from sign-consistent motion quaternions (M, 4) by eq. (47)."""
    return matrix_from_quat_wxyz(horaud_quaternions(qa[None], qb[None])[0])


def _product(m: StackedMotions) -> NDArray[np.float64]:
    qa, qb = m.quats
    P: NDArray[np.float64] = np.swapaxes(qa, -1, -2) @ qb
    return P


#: The moments Horaud's solve reads: the translation's and ``horaud_P`` = sum q_A q_B^T of the
#: sign-consistent quaternions.
HORAUD_MOMENTS: dict[str, MomentFunction] = {**TRANSLATION_MOMENTS, "horaud_P": _product}


def solve_horaud_stacked(m: StackedMotions) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, one per motion set of m."""
    return solve_horaud_moments(Moments.of(m, HORAUD_MOMENTS))


def solve_horaud_moments(mo: Moments) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, from the :data:`HORAUD_MOMENTS` of H motion sets."""
    R = matrix_from_quat_wxyz(horaud_from_product(mo["horaud_P"], mo["count"]))
    return make_transform(R, translation_lstsq_moments(mo, R))


def solve_horaud(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    X: NDArray[np.float64] = solve_horaud_stacked(m.stacked)[0]
    return X
