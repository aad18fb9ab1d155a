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
from handeye.solvers.common import translation_lstsq
from handeye.solvers.motions import Motions


def park_rotation(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """R_X (3, 3) by Park and Martin's eq. (13) from the quaternions (M, 4) of the motions'
    rotations (their log maps, angles in [0, pi], are taken through the quaternions)."""
    ab = rotvec_from_quat_wxyz(np.concatenate([qa, qb]))
    alpha, beta = ab[: len(qa)], ab[len(qa) :]
    M = beta.T @ alpha
    U, _, Vt = np.linalg.svd(M)
    V = Vt.T
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(V @ U.T)) or 1.0])
    R: NDArray[np.float64] = V @ D @ U.T
    return R


def solve_park(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    R = park_rotation(m.qa, m.qb)
    return make_transform(R, translation_lstsq(m, R))
