"""Andreff-Horaud-Espiau linear closed form for AX = XB.

N. Andreff, R. Horaud and B. Espiau, "On-line hand-eye calibration", 3DIM 1999, pp. 430-436.

Mapping: A_k = hand motion, B_k = camera motion, X = the hand-eye transform.

One linear system in the 12 unknowns [vec(R_X) (row-major), t_X] (eq. 10):
``(I_9 - R_A (x) R_B) vec(R_X) = 0`` and ``(I_3 (x) t_B^T) vec(R_X) + (I_3 - R_A) t_X = t_A``.
R_X is then scaled to unit determinant and projected onto SO(3) (eq. 15); t_X is taken from the
same linear solve. Same as OpenCV's ``CALIB_HAND_EYE_ANDREFF``. The 12x12 normal matrix is
accumulated in closed form: (R_A (x) R_B) is orthogonal, so its Gram block is the identity.

A failure mode of the joint solve, repaired here: when every camera motion rotates about one
common point (the paper's star scheme, whose optical axes all meet at the board centre), the
scale of vec(R_X) trades off exactly against t_X along (R_A - I) and the joint system is
rank-deficient; OpenCV then returns a translation hundreds of millimetres off (exact data), or a
near-zero rotation block. The joint solution is kept only when its rotation block has unit scale
(within :data:`~handeye.solvers.scaled.SCALE_TOLERANCE`); otherwise R_X comes from the
homogeneous rotation equations alone (their null vector) and t_X from the least squares of
``(R_A - I) t = R_X t_B - t_A``, with a :class:`~handeye.HandEyeWarning`.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeWarning
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import QUAT_OUTER_TO_MATRIX
from handeye.solvers.common import translation_lstsq
from handeye.solvers.motions import Motions
from handeye.solvers.scaled import SCALE_TOLERANCE, block_scale, normalize_rotation


def solve_andreff(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    M = len(m)
    ta, tb = m.ta, m.tb
    eye3 = np.eye(3)
    C = QUAT_OUTER_TO_MATRIX
    # Sum of kron(RA, RB) laid out as [(i, a), (j, b)] = RA[i, j] RB[a, b], from the (16, 16)
    # moment of the quaternion outer products.
    outer_b = (m.qb[:, :, None] * m.qb[:, None, :]).reshape(-1, 16)
    K = (C.T @ (m.outer_a.T @ outer_b) @ C).reshape(3, 3, 3, 3).transpose(0, 2, 1, 3).reshape(9, 9)
    SA = m.sum_RA
    W_ta, W_tb = m.moments_RA_t  # W_v[i, j, l] = sum_k RA_k[i, j] v_k[l]
    G = np.zeros((12, 12))
    # (I - K_k)^T (I - K_k) = 2 I - K_k - K_k^T, plus the translation rows' Gram I_3 (x) t t^T.
    G[:9, :9] = 2.0 * M * np.eye(9) - K - K.T + np.kron(eye3, tb.T @ tb)
    # Block [(i, b), c] = sum_k t_B[b] (I - R_A)[i, c].
    G[:9, 9:] = (np.einsum("ic,b->ibc", eye3, tb.sum(axis=0)) - W_tb.transpose(0, 2, 1)).reshape(
        9, 3
    )
    G[9:, :9] = G[:9, 9:].T
    G[9:, 9:] = 2.0 * M * eye3 - SA - SA.T
    rhs = np.concatenate([(ta.T @ tb).reshape(9), ta.sum(axis=0) - np.einsum("iji->j", W_ta)])
    x = np.linalg.solve(G, rhs)
    block = x[:9].reshape(3, 3)
    scale = block_scale(block)
    if abs(scale - 1.0) <= SCALE_TOLERANCE:
        return make_transform(normalize_rotation(block), x[9:])
    # Two steps: the null vector of the rotation rows' Gram, sum (I - K_k)^T (I - K_k).
    _, vecs = np.linalg.eigh(2.0 * M * np.eye(9) - K - K.T)
    R = normalize_rotation(vecs[:, 0].reshape(3, 3))
    warnings.warn(
        f"andreff: the joint linear system does not fix the rotation's scale (rotation block "
        f"scale {scale:.3g}, expected 1), as when the motions rotate about a common point or the "
        "data hold outliers; rotation taken from the rotation equations alone and translation "
        "re-solved",
        HandEyeWarning,
        stacklevel=3,
    )
    return make_transform(R, translation_lstsq(m, R))
