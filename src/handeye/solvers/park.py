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
from handeye.solvers.stacked import (
    TRANSLATION_MOMENTS,
    MomentFunction,
    Moments,
    StackedMotions,
    translation_lstsq_moments,
)


def park_rotations(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """R_X (H, 3, 3) by Park and Martin's eq. (13) from the quaternions (H, M, 4) of the
    motions' rotations (their log maps, angles in [0, pi], are taken through the quaternions)."""
    return park_rotations_from_moment(_beta_alpha(qa, qb))


def _beta_alpha(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """M = sum_k beta_k alpha_k^T (H, 3, 3) of the rotation vectors of B_k and A_k."""
    alpha = rotvec_from_quat_wxyz(qa)
    beta = rotvec_from_quat_wxyz(qb)
    M: NDArray[np.float64] = np.swapaxes(beta, -1, -2) @ alpha
    return M


def park_rotations_from_moment(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """R_X (H, 3, 3) = V U^T from the SVD of M = sum beta alpha^T (H, 3, 3), det +1."""
    U, _, Vt = np.linalg.svd(M)
    V = np.swapaxes(Vt, -1, -2)
    Ut = np.swapaxes(U, -1, -2)
    d = np.sign(np.linalg.det(V @ Ut))
    D = np.ones(M.shape[:-2] + (3,))
    D[..., 2] = np.where(d == 0, 1.0, d)
    R: NDArray[np.float64] = (V * D[..., None, :]) @ Ut
    return R


#: The moments Park's solve reads: the translation's and ``park_M`` = sum beta alpha^T.
PARK_MOMENTS: dict[str, MomentFunction] = {
    **TRANSLATION_MOMENTS,
    "park_M": lambda m: _beta_alpha(m.qa, m.qb),
}


def park_rotation(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """R_X (3, 3) of one motion set, quaternions (M, 4): see :func:`park_rotations`."""
    R: NDArray[np.float64] = park_rotations(qa[None], qb[None])[0]
    return R


def solve_park_stacked(m: StackedMotions) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, one per motion set of m."""
    return solve_park_moments(Moments.of(m, PARK_MOMENTS))


def solve_park_moments(mo: Moments) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, from the :data:`PARK_MOMENTS` of H motion sets."""
    R = park_rotations_from_moment(mo["park_M"])
    return make_transform(R, translation_lstsq_moments(mo, R))


def solve_park(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    X: NDArray[np.float64] = solve_park_stacked(m.stacked)[0]
    return X
