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
near-zero rotation block. The joint solution is kept when its rotation block has unit scale
(within :data:`~handeye.solvers.scaled.SCALE_TOLERANCE`); otherwise R_X comes from the
homogeneous rotation equations alone (their null vector) and t_X from the least squares of
``(R_A - I) t = R_X t_B - t_A``, with a :class:`~handeye.HandEyeWarning`. A block off unit scale
has a second cause: camera translations of another scale (structure from motion), which the
block absorbs (``vec(s R_X)`` times ``t_B / s``) while t_X stays metric. The two are told apart
by :func:`~handeye.solvers.scale_fit.fit_scale` at the two-step rotation: when the motions
determine one common factor and it fits the translations far better
(:func:`~handeye.solvers.scale_fit.looks_scaled`), the joint solution is kept.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeWarning
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import QUAT_OUTER_TO_MATRIX
from handeye.solvers.motions import Motions
from handeye.solvers.scale_fit import SCALE_MOMENTS, fit_scale, looks_scaled
from handeye.solvers.scaled import SCALE_TOLERANCE, normalize_rotation, normalize_rotations
from handeye.solvers.stacked import (
    MomentFunction,
    Moments,
    StackedMotions,
    moments_RA_t_of,
    sum_RA_of,
    translation_lstsq_moments,
)


def _oo(m: StackedMotions) -> NDArray[np.float64]:
    """sum kron(q_A, q_A) kron(q_B, q_B)^T (H, 16, 16): the moment of sum kron(R_A, R_B)."""
    H, M = m.n_sets, m.n_motions
    outer_b = (m.qb[..., :, None] * m.qb[..., None, :]).reshape(H, M, 16)
    OO: NDArray[np.float64] = np.swapaxes(m.outer_a, -1, -2) @ outer_b
    return OO


#: The moments Andreff's solve reads: the (t_X, s) system's (:data:`SCALE_MOMENTS`: the
#: translation's and sums of t_A t_B^T, t_B t_B^T, t_A t_A^T) and ``andreff_OO`` (:func:`_oo`).
ANDREFF_MOMENTS: dict[str, MomentFunction] = {
    **SCALE_MOMENTS,
    "andreff_OO": _oo,
}


def _andreff_normal(
    m: StackedMotions | Moments,
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """The joint 12x12 normal matrices (H, 12, 12), right-hand sides (H, 12) and the rotation
    rows' 9x9 Gram matrices (H, 9, 9) of eq. (10), from the motion moments."""
    mo = m if isinstance(m, Moments) else Moments.of(m, ANDREFF_MOMENTS)
    H, M = mo.n_sets, mo["count"][:, None, None]
    eye3 = np.eye(3)
    C = QUAT_OUTER_TO_MATRIX
    # Sum of kron(RA, RB) laid out as [(i, a), (j, b)] = RA[i, j] RB[a, b], from the (16, 16)
    # moment of the quaternion outer products.
    K = C.T @ mo["andreff_OO"] @ C
    K = K.reshape(H, 3, 3, 3, 3).transpose(0, 1, 3, 2, 4).reshape(H, 9, 9)
    SA = sum_RA_of(mo)
    W_ta, W_tb = moments_RA_t_of(mo)  # W_v[h, i, j, l] = sum_k RA_k[i, j] v_k[l]
    TT = mo["tb_tb"]
    rot_gram = 2.0 * M * np.eye(9) - K - np.swapaxes(K, -1, -2)
    G = np.zeros((H, 12, 12))
    # (I - K_k)^T (I - K_k) = 2 I - K_k - K_k^T, plus the translation rows' Gram I_3 (x) t t^T.
    G[:, :9, :9] = rot_gram + np.einsum("ij,hab->hiajb", eye3, TT).reshape(H, 9, 9)
    # Block [(i, b), c] = sum_k t_B[b] (I - R_A)[i, c].
    cross = np.einsum("ic,hb->hibc", eye3, mo["tb_sum"]) - W_tb.transpose(0, 1, 3, 2)
    G[:, :9, 9:] = cross.reshape(H, 9, 3)
    G[:, 9:, :9] = np.swapaxes(G[:, :9, 9:], -1, -2)
    G[:, 9:, 9:] = 2.0 * M * eye3 - SA - np.swapaxes(SA, -1, -2)
    rhs = np.concatenate(
        [mo["ta_tb"].reshape(H, 9), mo["ta_sum"] - np.einsum("hiji->hj", W_ta)], axis=1
    )
    return G, rhs, rot_gram


def solve_andreff_stacked(m: StackedMotions) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, one per motion set of m (see the module docstring for the
    two-step fallback and its warning, issued once for all the sets that need it)."""
    return solve_andreff_moments(Moments.of(m, ANDREFF_MOMENTS))


def solve_andreff_moments(mo: Moments) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, from the :data:`ANDREFF_MOMENTS` of H motion sets (the two-step
    fallback and its warning as in :func:`solve_andreff_stacked`)."""
    G, rhs, rot_gram = _andreff_normal(mo)
    x = np.asarray(np.linalg.solve(G, rhs[..., None])[..., 0], dtype=np.float64)
    n_sets = mo.n_sets
    X = np.zeros((n_sets, 4, 4))
    blocks = x[:, :9].reshape(n_sets, 3, 3)
    scale = np.cbrt(np.abs(np.linalg.det(blocks)))
    unit = np.abs(scale - 1.0) <= SCALE_TOLERANCE
    if unit.any():
        X[unit] = make_transform(normalize_rotations(blocks[unit]), x[unit, 9:])
    bad = [(int(h), float(scale[h])) for h in np.flatnonzero(~unit)]
    if not bad:
        return X
    idx = np.array([h for h, _ in bad])
    # Two steps: the null vector of the rotation rows' Gram, sum (I - K_k)^T (I - K_k).
    _, vecs = np.linalg.eigh(rot_gram[idx])
    R = np.stack([normalize_rotation(v[:, 0].reshape(3, 3)) for v in vecs])
    X[idx] = make_transform(R, translation_lstsq_moments(mo.take(idx), R))
    # A block scale the motions determine is the camera translations' own (scaled input): the
    # joint solve's t_X is then metric, as in the paper, and calibrate warns about the units.
    scaled = looks_scaled(*fit_scale(mo.take(idx), R)[:2])
    for h in idx[scaled]:
        X[h] = make_transform(normalize_rotation(x[h, :9].reshape(3, 3)), x[h, 9:])
    bad = [b for b, keep in zip(bad, scaled, strict=True) if not keep]
    if not bad:
        return X
    what = f"rotation block scale {bad[0][1]:.3g}, expected 1"
    if n_sets > 1:
        what = f"{len(bad)} of {n_sets} sets; the first: {what}"
    warnings.warn(
        f"andreff: the joint linear system does not fix the rotation's scale ({what}), as when "
        "the motions rotate about a common point or the data hold outliers; rotation taken from "
        "the rotation equations alone and translation re-solved",
        HandEyeWarning,
        stacklevel=5,
    )
    return X


def solve_andreff(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    X: NDArray[np.float64] = solve_andreff_stacked(m.stacked)[0]
    return X
