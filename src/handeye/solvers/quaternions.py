"""Motion quaternions with consistent signs, and Horaud's eq. (47) estimate of q_X from them.

R. Horaud and F. Dornaika, "Hand-eye calibration", Int. J. Robotics Research 14(3):195-210, 1995.

Mapping: q_A, q_B are the quaternions (w, x, y, z) of the motion rotations (A_k hand, B_k camera),
q_X that of the hand-eye rotation, so that q_A q_X = q_X q_B. The sign fix needs a rough q_X and
Horaud's estimate needs sign-consistent quaternions, so both live here, below
:mod:`~handeye.solvers.motions` (which caches the fixed quaternions) and the solvers.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.so3 import (
    LEFT_PRODUCT_BASIS,
    RIGHT_PRODUCT_BASIS,
    quat_wxyz_conjugate,
    quat_wxyz_from_matrix,
)

# sum_k Q(q_A)^T W(q_B) = sum_ab (sum_k q_A,a q_B,b) LB[a]^T RB[b]: a constant (16, 16) map.
_HORAUD_BASIS = np.einsum("aji,bjl->abil", LEFT_PRODUCT_BASIS, RIGHT_PRODUCT_BASIS).reshape(16, 16)


def horaud_quaternion(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """q_X (4,) from sign-consistent motion quaternions (M, 4) by eq. (47).

    For unit quaternions ``(Q - W)^T (Q - W) = 2 I - Q^T W - W^T Q``, and ``sum Q(q_A)^T W(q_B)``
    is bilinear in the quaternions: one (4, M) @ (M, 4) product and a constant contraction.
    """
    K = ((qa.T @ qb).reshape(16) @ _HORAUD_BASIS).reshape(4, 4)
    S = 2.0 * len(qa) * np.eye(4) - K - K.T
    _, vecs = np.linalg.eigh(S)
    return vecs[:, 0]


# A quaternion whose |w| is below this belongs to a rotation within ~11 deg of pi, where the
# canonical sign (w >= 0) of A's and B's quaternions may disagree under noise.
_NEAR_PI_W = 0.1


def consistent_quaternions(
    qa: NDArray[np.float64], qb: NDArray[np.float64], R_guess: NDArray[np.float64] | None = None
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
