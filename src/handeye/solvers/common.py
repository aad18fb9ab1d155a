"""Pieces shared by the closed-form solvers: quaternion signs and the translation least squares.

The solvers build their least-squares problems as normal equations accumulated over motions
(3x3, 4x4, 8x8 or 12x12 sums): for all-pairs motions of 1000 views (~500,000 motions) this costs a
few einsum passes instead of an SVD of a matrix with millions of rows, and gives the same solution
as OpenCV's DECOMP_SVD solve whenever the system has full rank, which the degeneracy check
ensures before any solver runs.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.so3 import (
    LEFT_PRODUCT_BASIS,
    RIGHT_PRODUCT_BASIS,
    quat_wxyz_conjugate,
    quat_wxyz_from_matrix,
)

if TYPE_CHECKING:
    from handeye.solvers.motions import Motions

# A quaternion whose |w| is below this belongs to a rotation within ~11 deg of pi, where the
# canonical sign (w >= 0) of A's and B's quaternions may disagree under noise.
_NEAR_PI_W = 0.1


def consistent_quaternions(
    qa: NDArray, qb: NDArray, R_guess: NDArray | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quaternions (M, 4) of motion rotations with matching signs, so that q_A q_X = q_X q_B.

    Both come in the hemisphere w >= 0: A and B rotate by the same angle, so their scalar parts
    agree. Near pi both scalars are close to 0 and noise can flip one; there the
    sign of q_B is chosen to agree with ``q_X q_B q_X^*`` for a rough ``R_guess`` of X's rotation
    (computed from the unambiguous motions when none is given).
    """
    near = (np.abs(qa[:, 0]) < _NEAR_PI_W) | (np.abs(qb[:, 0]) < _NEAR_PI_W)
    if not near.any():
        return qa, qb
    if R_guess is None:
        from handeye.solvers.horaud import horaud_quaternion

        ok = ~near
        # The unambiguous motions give the guess; their signs are already right.
        qx = horaud_quaternion(qa[ok], qb[ok]) if ok.sum() >= 2 else horaud_quaternion(qa, qb)
    else:
        qx = quat_wxyz_from_matrix(R_guess)
    # q_x q_B q_x^* = L(q_x) W(q_x^*) q_B: one 4x4 map for every motion.
    Lx = (qx @ LEFT_PRODUCT_BASIS.reshape(4, 16)).reshape(4, 4)
    Wx = (quat_wxyz_conjugate(qx) @ RIGHT_PRODUCT_BASIS.reshape(4, 16)).reshape(4, 4)
    flip = np.sum(qa[near] * (qb[near] @ (Lx @ Wx).T), axis=1) < 0
    idx = np.flatnonzero(near)[flip]
    qb = qb.copy()
    qb[idx] *= -1.0
    return qa, qb


def translation_lstsq(m: Motions, R: NDArray) -> NDArray[np.float64]:
    """Least-squares t of ``(R_A - I) t = R t_B - t_A`` over all motions, for a fixed rotation R.

    Normal matrix ``sum (R_A - I)^T (R_A - I) = 2 M I - S - S^T`` with ``S = sum R_A``; the
    right-hand side ``sum (R_A - I)^T (R t_B - t_A)`` from the motion moments of
    :class:`~handeye.solvers.motions.Motions`, so no per-motion work happens here.
    """
    S = m.sum_RA
    N = 2.0 * len(m) * np.eye(3) - S - S.T
    W_ta, W_tb = m.moments_RA_t
    # sum_k R_A^T R t_B = sum_{i,l} R[i, l] W_tb[i, :, l]; sum_k R_A^T t_A = sum_i W_ta[i, :, i].
    rhs = (
        np.einsum("il,ijl->j", R, W_tb)
        - np.einsum("iji->j", W_ta)
        - R @ m.tb.sum(axis=0)
        + m.ta.sum(axis=0)
    )
    return np.linalg.solve(N, rhs)
