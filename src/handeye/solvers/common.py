"""Pieces shared by the closed-form solvers: quaternion signs and the translation least squares.

The solvers build their least-squares problems as normal equations accumulated over motions
(3x3, 4x4, 8x8 or 12x12 sums): for all-pairs motions of 1000 views (~500,000 motions) this costs a
few einsum passes instead of an SVD of a matrix with millions of rows, and gives the same solution
as OpenCV's DECOMP_SVD solve whenever the system has full rank, which the degeneracy check
ensures before any solver runs.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.so3 import (
    quat_wxyz_conjugate,
    quat_wxyz_from_matrix,
    quat_wxyz_multiply,
)

# A quaternion whose |w| is below this belongs to a rotation within ~11 deg of pi, where the
# canonical sign (w >= 0) of A's and B's quaternions may disagree under noise.
_NEAR_PI_W = 0.1


def consistent_quaternions(
    RA: NDArray, RB: NDArray, R_guess: NDArray | None = None
) -> tuple[NDArray, NDArray]:
    """Quaternions (M, 4) of motion rotations with matching signs, so that q_A q_X = q_X q_B.

    Both are first put in the hemisphere w >= 0: A and B rotate by the same angle, so their
    scalar parts agree. Near pi both scalars are close to 0 and noise can flip one; there the
    sign of q_B is chosen to agree with ``q_X q_B q_X^*`` for a rough ``R_guess`` of X's rotation
    (computed from the unambiguous motions when none is given).
    """
    qa = quat_wxyz_from_matrix(RA)
    qb = quat_wxyz_from_matrix(RB)
    near = (np.abs(qa[:, 0]) < _NEAR_PI_W) | (np.abs(qb[:, 0]) < _NEAR_PI_W)
    if not near.any():
        return qa, qb
    if R_guess is None:
        from handeye.solvers.park import park_rotation

        ok = ~near
        R_guess = park_rotation(RA[ok], RB[ok]) if ok.sum() >= 2 else park_rotation(RA, RB)
    qx = quat_wxyz_from_matrix(R_guess)
    pred = quat_wxyz_multiply(quat_wxyz_multiply(qx, qb[near]), quat_wxyz_conjugate(qx))
    flip = np.sum(pred * qa[near], axis=-1) < 0
    idx = np.flatnonzero(near)[flip]
    qb[idx] *= -1.0
    return qa, qb


def translation_lstsq(A: NDArray, B: NDArray, R: NDArray) -> NDArray[np.float64]:
    """Least-squares t of ``(R_A - I) t = R t_B - t_A`` over all motions, for a fixed rotation R.

    Solved through the 3x3 normal matrix ``sum (R_A - I)^T (R_A - I) = sum (2I - R_A - R_A^T)``.
    """
    RA = A[:, :3, :3]
    C = RA - np.eye(3)
    d = B[:, :3, 3] @ R.T - A[:, :3, 3]
    N = 2.0 * len(A) * np.eye(3) - (RA + np.swapaxes(RA, -1, -2)).sum(axis=0)
    rhs = np.einsum("kji,kj->i", C, d)
    return np.linalg.solve(N, rhs)


def lstsq_normal(N: NDArray, rhs: NDArray) -> NDArray[np.float64]:
    """Solve the normal equations N x = rhs of a full-rank least-squares problem."""
    return np.linalg.solve(N, rhs)
