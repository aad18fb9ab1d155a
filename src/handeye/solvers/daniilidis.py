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

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.dualquat import transform_from_dualquat
from handeye.geometry.so3 import hat, quat_wxyz_multiply
from handeye.solvers.motions import Motions
from handeye.solvers.stacked import MomentFunction, Moments, StackedMotions


def _dual(q: NDArray[np.float64], t: NDArray[np.float64]) -> NDArray[np.float64]:
    pure = np.concatenate([np.zeros((len(t), 1)), t], axis=1)
    return 0.5 * quat_wxyz_multiply(pure, q)


def _dot4(x: NDArray[np.float64], y: NDArray[np.float64]) -> NDArray[np.float64]:
    """Row dot products (H,) of (H, 4) arrays, added in a fixed order."""
    p = x * y
    out: NDArray[np.float64] = ((p[:, 0] + p[:, 1]) + p[:, 2]) + p[:, 3]
    return out


def daniilidis_combination(
    v7: NDArray[np.float64], v8: NDArray[np.float64]
) -> tuple[NDArray[np.float64], bool]:
    """The unit dual quaternion lambda1 v7 + lambda2 v8 of eqs. (34)-(35).

    Returns the 8-vector and whether the discriminant had to be clamped.
    """
    dq, clamped = daniilidis_combinations(v7[None], v8[None])
    return dq[0], bool(clamped[0])


def daniilidis_combinations(
    v7: NDArray[np.float64], v8: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """:func:`daniilidis_combination` of each row of v7, v8 (H, 8): the dual quaternions
    (H, 8) and the clamped flags (H,), each row on its own (elementwise arithmetic)."""
    u1, w1 = v7[:, :4], v7[:, 4:]
    u2, w2 = v8[:, :4], v8[:, 4:]
    a = _dot4(u1, w1)
    b = _dot4(u1, w2) + _dot4(u2, w1)
    c = _dot4(u2, w2)
    disc = b * b - 4.0 * a * c
    clamped = disc < 0
    root = np.sqrt(np.maximum(disc, 0.0))
    uu, u12, vv = _dot4(u1, u1), _dot4(u1, u2), _dot4(u2, u2)

    def value(s: NDArray[np.float64]) -> NDArray[np.float64]:
        out: NDArray[np.float64] = s * s * uu + 2 * s * u12 + vv
        return out

    quadratic = np.abs(a) > 1e-12 * np.maximum(np.maximum(np.abs(b), np.abs(c)), 1e-300)
    linear = ~quadratic & (np.abs(b) > 0)
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        r1 = np.where(quadratic, (-b + root) / (2 * a), -c / b)
        r2 = (-b - root) / (2 * a)
        val1, val2 = value(r1), value(r2)
    # The root with the larger |q|^2 (the first on a tie); a = 0 leaves one root, and lambda2 = 0
    # (v7 alone) where no root is finite or v7 alone gives the larger |q|.
    second = quadratic & (val2 > val1)
    best = np.where(second, r2, r1)
    best_val = np.where(second, val2, val1)
    alone = ~(quadratic | linear) | (linear & (uu > best_val))
    with np.errstate(invalid="ignore", divide="ignore"):
        lam2 = np.sqrt(1.0 / np.where(alone, 1.0, best_val))
        dq = np.where(
            alone[:, None],
            v7 / np.sqrt(uu)[:, None],
            (best * lam2)[:, None] * v7 + lam2[:, None] * v8,
        )
    return dq, clamped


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
    dq, _ = daniilidis_combinations(vecs[:, :, 1], vecs[:, :, 0])
    return transform_from_dualquat(dq)


def solve_daniilidis(m: Motions) -> NDArray[np.float64]:
    """X (4, 4), metres, from the motions m with A[k] @ X ~= X @ B[k]."""
    X: NDArray[np.float64] = solve_daniilidis_stacked(m.stacked)[0]
    return X
