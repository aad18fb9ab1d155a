"""Park-Martin closed form for AX = XB.

F. C. Park and B. J. Martin, "Robot sensor calibration: solving AX = XB on the Euclidean group",
IEEE Trans. Robotics and Automation 10(5):717-721, 1994.

Mapping: A_k = hand motion, B_k = camera motion, X = the hand-eye transform.

Rotation: with alpha_k = log R_A, beta_k = log R_B (rotation vectors), M = sum beta_k alpha_k^T
and R_X = (M^T M)^(-1/2) M^T (eq. 13), i.e. V U^T from the SVD M = U S V^T, with det = +1
enforced (the textbook formula returns a reflection when det M < 0): the rotation maximising
tr(R M), computed as Horn's quaternion (the top eigenvector of a symmetric 4x4 matrix).
Translation: least squares of ``(I - R_A) t_X = t_A - R_X t_B``. Same as OpenCV's
``CALIB_HAND_EYE_PARK``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_quat_wxyz, rotvec_from_quat_wxyz
from handeye.geometry.sym4 import smallest_eigenvectors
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
    return _moment_of_rotvecs(rotvec_from_quat_wxyz(qa), rotvec_from_quat_wxyz(qb))


def _moment_of_rotvecs(
    alpha: NDArray[np.float64], beta: NDArray[np.float64]
) -> NDArray[np.float64]:
    """M = sum_k beta_k alpha_k^T (H, 3, 3) from the rotation vectors (H, M, 3)."""
    M: NDArray[np.float64] = np.swapaxes(beta, -1, -2) @ alpha
    return M


def horn_matrix(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """Horn's symmetric 4x4 matrix N (H, 4, 4) of correlations M (H, 3, 3): for a unit
    quaternion q of rotation R, ``q^T N q = tr(R M)``."""
    xx, xy, xz = M[:, 0, 0], M[:, 0, 1], M[:, 0, 2]
    yx, yy, yz = M[:, 1, 0], M[:, 1, 1], M[:, 1, 2]
    zx, zy, zz = M[:, 2, 0], M[:, 2, 1], M[:, 2, 2]
    N = np.empty((len(M), 4, 4))
    N[:, 0, 0] = (xx + yy) + zz
    N[:, 1, 1] = (xx - yy) - zz
    N[:, 2, 2] = (yy - xx) - zz
    N[:, 3, 3] = (zz - xx) - yy
    for (i, j), v in {
        (0, 1): yz - zy,
        (0, 2): zx - xz,
        (0, 3): xy - yx,
        (1, 2): xy + yx,
        (1, 3): zx + xz,
        (2, 3): yz + zy,
    }.items():
        N[:, i, j] = v
        N[:, j, i] = v
    return N


def park_rotations_from_moment(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """R_X (H, 3, 3) from M = sum beta alpha^T (H, 3, 3): the rotation maximising
    ``tr(R M) = sum alpha^T R beta``, which is V D U^T of the SVD M = U S V^T with
    D = diag(1, 1, det(V U^T)) (eq. 13 with det +1 enforced).

    Computed as Horn's quaternion: the eigenvector of the largest eigenvalue of
    :func:`horn_matrix` (:func:`~handeye.geometry.sym4.smallest_eigenvectors` of -N), by
    elementwise arithmetic, so that a stack of a thousand sets costs a few dozen numpy
    operations and each set's bits do not depend on the stack.
    """
    R: NDArray[np.float64] = matrix_from_quat_wxyz(smallest_eigenvectors(-horn_matrix(M)))
    return R


#: The moments Park's solve reads: the translation's and ``park_M`` = sum beta alpha^T.
PARK_MOMENTS: dict[str, MomentFunction] = {
    **TRANSLATION_MOMENTS,
    "park_M": lambda m: _moment_of_rotvecs(*m.rotvecs),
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
