"""Daniilidis dual-quaternion closed form for AX = XB.

K. Daniilidis, "Hand-eye calibration using dual quaternions", Int. J. Robotics Research
18(3):286-298, 1999.

Mapping: A_k = hand motion, B_k = camera motion, X = the hand-eye transform.

Each motion pair with dual quaternions (a, a') and (b, b') gives six rows of eq. (31):
``[a - b, [a + b]x, 0, 0; a' - b', [a' + b']x, a - b, [a + b]x] [q; q'] = 0`` (vector parts).
The solution lies in the span of the two right singular vectors v7, v8 of the smallest singular
values; eqs. (34)-(35) fix the combination lambda1 v7 + lambda2 v8 with |q| = 1 and q . q' = 0.
Same as OpenCV's ``CALIB_HAND_EYE_DANIILIDIS`` with three repairs: dual quaternion signs are made
consistent (OpenCV's branch-dependent sign makes motions above 120 deg wrong), a negative
discriminant of the quadratic (noise) is clamped to zero instead of returning NaN, and a
vanishing leading coefficient is solved as the linear equation it becomes.
"""

from __future__ import annotations

from typing import cast

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.dualquat import transform_from_dualquat
from handeye.geometry.so3 import hat, quat_wxyz_multiply
from handeye.solvers.motions import Motions
from handeye.solvers.stacked import MomentFunction, Moments, StackedMotions


def _dual(q: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    pure = np.concatenate([np.zeros((len(t), 1)), t], axis=1)
    return 0.5 * quat_wxyz_multiply(pure, q)


def daniilidis_combination(
    v7: NDArray[np.float64], v8: NDArray[np.float64]
) -> tuple[NDArray[np.float64], bool]:
    """The unit dual quaternion lambda1 v7 + lambda2 v8 of eqs. (34)-(35).

    Returns the 8-vector and whether the discriminant had to be clamped.
    """
    u1, w1 = v7[:4], v7[4:]
    u2, w2 = v8[:4], v8[4:]
    # A 1-D @ 1-D product is an np.float64 scalar (a float); numpy's stub calls it an array.
    a = cast(float, u1 @ w1)
    b = cast(float, u1 @ w2 + u2 @ w1)
    c = cast(float, u2 @ w2)
    disc = b * b - 4.0 * a * c
    clamped = bool(disc < 0)
    disc = max(disc, 0.0)
    if abs(a) > 1e-12 * max(abs(b), abs(c), 1e-300):
        roots = [(-b + np.sqrt(disc)) / (2 * a), (-b - np.sqrt(disc)) / (2 * a)]
    elif abs(b) > 0:
        roots = [-c / b]  # a = 0: one finite root; the other is v7 alone, handled below
    else:
        roots = []
    best, best_val = None, -np.inf
    for s in roots:
        val = cast(float, s * s * (u1 @ u1) + 2 * s * (u1 @ u2) + u2 @ u2)
        if val > best_val:
            best, best_val = s, val
    if best is None or (abs(a) <= 1e-12 * max(abs(b), abs(c), 1e-300) and u1 @ u1 > best_val):
        # lambda2 = 0: the solution is v7 scaled to |q| = 1.
        return v7 / np.sqrt(u1 @ u1), clamped
    lam2 = np.sqrt(1.0 / best_val)
    return best * lam2 * v7 + lam2 * v8, clamped


def _rows(z: NDArray[np.float64]) -> NDArray[np.float64]:
    """The six rows of eq. (31), (..., 6, 8), from z = [a, b, a', b'] (..., 12)."""
    a, b, ap, bp = z[..., 0:3], z[..., 3:6], z[..., 6:9], z[..., 9:12]
    T = np.zeros(z.shape[:-1] + (6, 8))
    T[..., :3, 0] = a - b
    T[..., :3, 1:4] = hat(a + b)
    T[..., 3:, 0] = ap - bp
    T[..., 3:, 1:4] = hat(ap + bp)
    T[..., 3:, 4] = a - b
    T[..., 3:, 5:8] = hat(a + b)
    return T


# The rows are linear in z: T = sum_m z_m G_m, so sum_k T_k^T T_k = sum_mn Z_mn G_m^T G_n with
# Z = sum_k z_k z_k^T, a (12, 12) moment.
_ROW_BASIS = _rows(np.eye(12))  # (12, 6, 8)
_GRAM_BASIS = np.einsum("mri,nrj->mnij", _ROW_BASIS, _ROW_BASIS).reshape(144, 64)


def _z_moment(m: StackedMotions) -> NDArray[np.float64]:
    """Z = sum z z^T (H, 12, 12), z = [a, b, a', b'] the vector parts of the sign-consistent
    dual quaternions of A_k and B_k."""
    qa, qb = m.quats
    H, M = qa.shape[:2]
    z = np.concatenate(
        [
            qa[..., 1:],
            qb[..., 1:],
            _dual(qa.reshape(-1, 4), m.ta.reshape(-1, 3))[:, 1:].reshape(H, M, 3),
            _dual(qb.reshape(-1, 4), m.tb.reshape(-1, 3))[:, 1:].reshape(H, M, 3),
        ],
        axis=-1,
    )
    Z: NDArray[np.float64] = np.swapaxes(z, -1, -2) @ z
    return Z


#: The moments Daniilidis's solve reads: ``count`` and ``daniilidis_Z`` (:func:`_z_moment`).
DANIILIDIS_MOMENTS: dict[str, MomentFunction] = {
    "count": lambda m: np.full(m.n_sets, float(m.n_motions)),
    "daniilidis_Z": _z_moment,
}


def solve_daniilidis_stacked(m: StackedMotions) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, one per motion set of m."""
    return solve_daniilidis_moments(Moments.of(m, DANIILIDIS_MOMENTS))


def solve_daniilidis_moments(mo: Moments) -> NDArray[np.float64]:
    """X (H, 4, 4), metres, from the :data:`DANIILIDIS_MOMENTS` of H motion sets."""
    H = mo.n_sets
    G = np.einsum("hk,kl->hl", mo["daniilidis_Z"].reshape(H, 144), _GRAM_BASIS).reshape(H, 8, 8)
    _, vecs = np.linalg.eigh(G)  # ascending: vecs[:, 0] is v8, vecs[:, 1] is v7
    dq = np.stack([daniilidis_combination(v[:, 1], v[:, 0])[0] for v in vecs])
    return transform_from_dualquat(dq)


def solve_daniilidis(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    X: NDArray[np.float64] = solve_daniilidis_stacked(m.stacked)[0]
    return X
