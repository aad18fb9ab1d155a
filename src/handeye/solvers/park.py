"""Park-Martin closed form for AX = XB.

F. C. Park and B. J. Martin, "Robot sensor calibration: solving AX = XB on the Euclidean group",
IEEE Trans. Robotics and Automation 10(5):717-721, 1994.

Mapping: A_k = hand motion, B_k = camera motion, X = the hand-eye transform.

Rotation: with alpha_k = log R_A, beta_k = log R_B (rotation vectors), M = sum beta_k alpha_k^T
and R_X = (M^T M)^(-1/2) M^T (eq. 13), computed as V U^T from the SVD M = U S V^T with det = +1
enforced (the textbook formula returns a reflection when det M < 0). Translation: least squares of
``(I - R_A) t_X = t_A - R_X t_B``. Same as OpenCV's ``CALIB_HAND_EYE_PARK``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import rotvec_from_quat_wxyz
from handeye.solvers.motions import Motions
from handeye.solvers.stacked import StackedMotions, translation_lstsq_stacked


def park_rotations(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """R_X (H, 3, 3) by Park and Martin's eq. (13) from the quaternions (H, M, 4) of the
    motions' rotations (their log maps, angles in [0, pi], are taken through the quaternions)."""
    alpha = rotvec_from_quat_wxyz(qa)
    beta = rotvec_from_quat_wxyz(qb)
    M = np.swapaxes(beta, -1, -2) @ alpha
    U, _, Vt = np.linalg.svd(M)
    V = np.swapaxes(Vt, -1, -2)
    Ut = np.swapaxes(U, -1, -2)
    d = np.sign(np.linalg.det(V @ Ut))
    D = np.ones(M.shape[:-2] + (3,))
    D[..., 2] = np.where(d == 0, 1.0, d)
    R: NDArray[np.float64] = (V * D[..., None, :]) @ Ut
    return R


def park_rotation(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """R_X (3, 3) of one motion set, quaternions (M, 4): see :func:`park_rotations`."""
    R: NDArray[np.float64] = park_rotations(qa[None], qb[None])[0]
    return R


def solve_park_stacked(m: StackedMotions) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, one per motion set of m."""
    R = park_rotations(m.qa, m.qb)
    return make_transform(R, translation_lstsq_stacked(m, R))


def solve_park(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    X: NDArray[np.float64] = solve_park_stacked(m.stacked)[0]
    return X
