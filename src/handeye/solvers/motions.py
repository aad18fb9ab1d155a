"""Relative motions (A_k, B_k) of AX = XB from absolute poses, for both setups.

Eye-in-hand: the camera rides on the flange. With hand poses ``H_i = T_base_flange[i]`` and
``C_i = T_cam_target[i]``, the board is fixed in the base, ``H_i @ X @ C_i = T_base_target`` for
every view, and X = ``T_flange_cam``.

Eye-to-hand: the camera is fixed, the board rides on the flange. With ``H_i = T_flange_base[i] =
inv(T_base_flange[i])``, ``H_i @ X @ C_i = T_flange_target`` and X = ``T_base_cam``.

For a pair (i, j), eliminating the constant right-hand side gives ``A_k @ X == X @ B_k`` with
``A_k = inv(H_i) @ H_j`` and ``B_k = C_i @ inv(C_j)``. Li, Xiao, Lai & Hu (2023, section 2)
print B with the indices swapped (``C_j @ inv(C_i)``), which contradicts their own eq. (1); the
form here is OpenCV's and the one that holds exactly on noise-free data.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property, lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import (
    LEFT_PRODUCT_BASIS,
    matrix_from_quat_wxyz,
    quat_wxyz_canonical,
    quat_wxyz_from_matrix,
)
from handeye.setup import Setup
from handeye.solvers.stacked import StackedMotions

PAIRINGS = ("all", "consecutive", "first", "spread")


@dataclass(frozen=True, eq=False)
class Motions:
    """Relative motions of one data set, stored as quaternions and translations.

    Attributes
    ----------
    qa, qb : ndarray, shape (M, 4)
        Unit quaternions (w, x, y, z), w >= 0, of the rotations of the hand motions
        ``A_k = inv(H_i) @ H_j`` and the camera motions ``B_k = C_i @ inv(C_j)``.
    ta, tb : ndarray, shape (M, 3)
        Their translations (metres).
    pairs : ndarray of int, shape (M, 2)
        The view indices (i, j) of each motion.
    setup : Setup
        Eye-in-hand or eye-to-hand.

    The matrices ``A``, ``B`` (M, 4, 4), ``RA``, ``RB`` (M, 3, 3) and the sign-consistent
    quaternions ``quats`` are derived on first use and cached, so each solver pays only for
    what it reads.
    """

    qa: NDArray[np.float64]
    ta: NDArray[np.float64]
    qb: NDArray[np.float64]
    tb: NDArray[np.float64]
    pairs: NDArray[np.int64]
    setup: Setup

    @classmethod
    def from_matrices(
        cls,
        A: NDArray[np.float64],
        B: NDArray[np.float64],
        pairs: ArrayLike | None = None,
        setup: Setup | str = Setup.EYE_IN_HAND,
    ) -> Motions:
        """Motions from stacks of transforms A, B (M, 4, 4) with A[k] @ X == X @ B[k]."""
        setup = Setup.parse(setup)
        A = np.asarray(A, dtype=float)
        B = np.asarray(B, dtype=float)
        if pairs is None:
            pairs = np.stack([np.arange(len(A)), np.arange(len(A))], axis=1)
        return cls(
            quat_wxyz_from_matrix(A[:, :3, :3]),
            A[:, :3, 3].copy(),
            quat_wxyz_from_matrix(B[:, :3, :3]),
            B[:, :3, 3].copy(),
            np.asarray(pairs, dtype=np.int64),
            setup,
        )

    def __len__(self) -> int:
        return int(self.qa.shape[0])

    @cached_property
    def stacked(self) -> StackedMotions:
        """These motions as one set of a :class:`~handeye.solvers.stacked.StackedMotions`: the
        solvers run on it, so that a single solve and a batch solve share every operation."""
        return StackedMotions(self.qa[None], self.ta[None], self.qb[None], self.tb[None])

    @cached_property
    def quats(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(qa, qb) with the signs of qb made consistent with qa near pi (see
        :func:`handeye.solvers.stacked.consistent_stacked`); shared by the diagnostics and
        every quaternion-based solver."""
        qa, qb = self.stacked.quats
        return qa[0], qb[0]

    def subset(self, keep: NDArray[np.bool_] | NDArray[np.intp]) -> Motions:
        """The motions selected by a boolean mask or index array."""
        return Motions(
            self.qa[keep],
            self.ta[keep],
            self.qb[keep],
            self.tb[keep],
            self.pairs[keep],
            self.setup,
        )

    @property
    def outer_a(self) -> NDArray[np.float64]:
        """Outer products kron(q_A, q_A) per motion, (M, 16): sums of rotations are linear in
        them (see :data:`handeye.geometry.so3.QUAT_OUTER_TO_MATRIX`)."""
        out: NDArray[np.float64] = self.stacked.outer_a[0]
        return out

    @property
    def sum_RA(self) -> NDArray[np.float64]:
        """sum_k R_A_k, (3, 3), from the (4, 4) moment sum_k q_A q_A^T."""
        out: NDArray[np.float64] = self.stacked.sum_RA[0]
        return out

    @property
    def moments_RA_t(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(W_ta, W_tb), each (3, 3, 3): ``W_v[i, j, l] = sum_k R_A_k[i, j] v_k[l]``."""
        W_ta, W_tb = self.stacked.moments_RA_t
        return W_ta[0], W_tb[0]

    @cached_property
    def RA(self) -> NDArray[np.float64]:
        """Rotations of the hand motions, (M, 3, 3)."""
        return matrix_from_quat_wxyz(self.qa)

    @cached_property
    def RB(self) -> NDArray[np.float64]:
        """Rotations of the camera motions, (M, 3, 3)."""
        return matrix_from_quat_wxyz(self.qb)

    @cached_property
    def A(self) -> NDArray[np.float64]:
        """Hand motions ``inv(H_i) @ H_j``, (M, 4, 4), metres."""
        return make_transform(self.RA, self.ta)

    @cached_property
    def B(self) -> NDArray[np.float64]:
        """Camera motions ``C_i @ inv(C_j)``, (M, 4, 4), metres."""
        return make_transform(self.RB, self.tb)


def pair_indices(n: int, pairs: str | ArrayLike = "all") -> NDArray[np.int64]:
    """View index pairs (M, 2) for ``n`` views.

    ``"all"``: every pair once (n(n-1)/2 motions); :func:`motions_from_poses` orients them by a
    canonical order of the views, so the result does not depend on the order they are given in;
    ``"consecutive"``: (i, i+1), the paper's choice; ``"first"``: (0, j); ``"spread"``: about
    n log2(n) pairs (:func:`spread_pairs`), which :func:`motions_from_poses` takes in the
    canonical order. An explicit integer array of shape (M, 2) is checked and returned.
    """
    if isinstance(pairs, str):
        # Small captures' pairings are cached: a batch solve asks for the same few many times.
        return _cached_pairs(n, pairs).copy() if n <= 64 else _named_pairs(n, pairs)
    p = np.asarray(pairs)
    if p.ndim != 2 or p.shape[1] != 2 or not np.issubdtype(p.dtype, np.integer):
        raise InvalidArgumentError(
            f"pairs: expected an integer array of shape (M, 2), got {p.shape}"
        )
    if p.size and (p.min() < 0 or p.max() >= n):
        raise InvalidArgumentError(
            f"pairs: indices must lie in [0, {n - 1}], got {p.min()}..{p.max()}"
        )
    if np.any(p[:, 0] == p[:, 1]):
        k = int(np.argmax(p[:, 0] == p[:, 1]))
        raise InvalidArgumentError(f"pairs[{k}]: pairs a view with itself ({p[k, 0]}, {p[k, 1]})")
    return p.astype(np.int64)


def _named_pairs(n: int, pairs: str) -> NDArray[np.int64]:
    """The pairs (M, 2) of a named pairing of n views (see :func:`pair_indices`)."""
    if pairs == "all":
        i, j = np.triu_indices(n, k=1)
        return np.stack([i, j], axis=1).astype(np.int64)
    if pairs == "consecutive":
        i = np.arange(n - 1)
        return np.stack([i, i + 1], axis=1).astype(np.int64)
    if pairs == "first":
        j = np.arange(1, n)
        return np.stack([np.zeros_like(j), j], axis=1).astype(np.int64)
    if pairs == "spread":
        return spread_pairs(n)
    raise InvalidArgumentError(
        f"pairs: expected one of {PAIRINGS} or an (M, 2) index array, got {pairs!r}"
    )


_cached_pairs = lru_cache(maxsize=256)(_named_pairs)


def spread_pairs(n: int) -> NDArray[np.int64]:
    """Each view k paired with the views k + 1, k + 2, k + 4, ... (mod n): about n log2(n)
    distinct pairs (M, 2), i < j, in sorted order.

    Every view takes part in about 2 log2(n) pairs whose partners lie at every scale of the
    order, near and far: in a capture sequence, consecutive views differ by small and similar
    motions (poorly conditioned), far ones by large and varied motions, so the pairs keep
    motions of all sizes and directions at O(n log n) cost. In the canonical order of
    :func:`motions_from_poses` (sorted poses) the partners of a view are unrelated to it.
    """
    if n < 2:
        return np.zeros((0, 2), dtype=np.int64)
    steps = 1 << np.arange(max(1, int(np.ceil(np.log2(n)))))
    k = np.arange(n)
    i = np.repeat(k, len(steps))
    j = (i + np.tile(steps, n)) % n
    p = np.unique(np.sort(np.stack([i, j], axis=1), axis=1), axis=0)
    out: NDArray[np.int64] = p[p[:, 0] != p[:, 1]].astype(np.int64)
    return out


def pose_ranks(F: NDArray[np.float64], C: NDArray[np.float64]) -> NDArray[np.int64]:
    """Rank (N,) of each view in the canonical order: lexicographic on the entries of
    T_base_flange, then T_cam_target."""
    keys = np.concatenate([F.reshape(len(F), -1), C.reshape(len(C), -1)], axis=1)
    rank = np.empty(len(F), dtype=np.int64)
    rank[np.lexsort(keys.T[::-1])] = np.arange(len(F))
    return rank


def _canonical_orientation(
    p: NDArray[np.int64], F: NDArray[np.float64], C: NDArray[np.float64]
) -> NDArray[np.int64]:
    """Orient each pair from the canonically earlier view to the later one.

    The rotation equations of every solver are unchanged when a motion is reversed, but under
    noise their translation equations are not: OpenCV's i < j orientation makes the result
    depend on the order of the views. Ranking the views by their poses (:func:`pose_ranks`)
    makes "all" depend on the set of views only.
    """
    rank = pose_ranks(F, C)
    swap = rank[p[:, 0]] > rank[p[:, 1]]
    return np.where(swap[:, None], p[:, ::-1], p)


def _canonical_rows(q: NDArray[np.float64]) -> NDArray[np.float64]:
    """Quaternion rows (M, 4) flipped into the hemisphere w >= 0, each row on its own (a row's
    bits do not depend on the other rows)."""
    w = q[:, 0]
    q = q * np.where(w < 0, -1.0, 1.0)[:, None]
    if w.all():
        return q
    zero = w == 0
    q[zero] = quat_wxyz_canonical(q[zero])
    return q


# Left-product matrices of conj(p): conj(p) * q == (p @ _LCONJ)[...] @ q, and of p times D,
# with D = diag(1, -1, -1, -1): p * conj(q) == (p @ _LD) @ q.
_D = np.diag([1.0, -1.0, -1.0, -1.0])
_LCONJ = np.einsum("aij,ab->bij", LEFT_PRODUCT_BASIS, _D).reshape(4, 16)
_LD = (LEFT_PRODUCT_BASIS @ _D).reshape(4, 16)


# Hamilton products as tables: (p * q)_a = sum_b sign[a, b] p[index[a, b]] q[b], for
# conj(p) * q and p * conj(q), added over b in order.
_CONJ_TIMES_INDEX = np.array([[0, 1, 2, 3], [1, 0, 3, 2], [2, 3, 0, 1], [3, 2, 1, 0]])
_CONJ_TIMES_SIGN = np.array(
    [[1.0, 1.0, 1.0, 1.0], [-1.0, 1.0, 1.0, -1.0], [-1.0, -1.0, 1.0, 1.0], [-1.0, 1.0, -1.0, 1.0]]
)
_TIMES_CONJ_SIGN = np.array(
    [[1.0, 1.0, 1.0, 1.0], [1.0, -1.0, 1.0, -1.0], [1.0, -1.0, -1.0, 1.0], [1.0, 1.0, -1.0, -1.0]]
)


def _product(
    p: NDArray[np.float64], q: NDArray[np.float64], sign: NDArray[np.float64]
) -> NDArray[np.float64]:
    """conj(p) * q (``_CONJ_TIMES_SIGN``) or p * conj(q) (``_TIMES_CONJ_SIGN``) for quaternion
    rows (P, 4), term by term in a fixed order."""
    t = np.take(p, _CONJ_TIMES_INDEX, axis=1) * sign * q[:, None, :]  # (P, 4, 4)
    out: NDArray[np.float64] = ((t[..., 0] + t[..., 1]) + t[..., 2]) + t[..., 3]
    return out


def _rotate(
    R: NDArray[np.float64], v: NDArray[np.float64], transpose: bool
) -> NDArray[np.float64]:
    """R v (or R^T v) for rows R (P, 3, 3), v (P, 3), term by term in a fixed order."""
    if transpose:
        t = R * v[:, :, None]  # t[k, b, a] = R[b, a] v[b]
        out: NDArray[np.float64] = (t[:, 0] + t[:, 1]) + t[:, 2]
        return out
    t = R * v[:, None, :]
    out = (t[..., 0] + t[..., 1]) + t[..., 2]
    return out


def pair_motions(
    parts: ViewParts, i: NDArray[np.int64], j: NDArray[np.int64]
) -> tuple[NDArray[np.float64], ...]:
    """(qa, ta, qb, tb) of the view pairs (i[k], j[k]) (P,) from the per-view terms
    (:func:`view_parts`, each (n, ...)).

    Each motion is formed on its own by elementwise arithmetic in a fixed order, so its bits do
    not depend on which or how many pairs are formed with it: a batch solve forms each pair of
    its views once and gathers them per subset, and a single solve of a few views forms the
    same bits.
    """
    qH, RH, tH, qC, RC, tC, u = parts

    def at(v: NDArray[np.float64], k: NDArray[np.int64]) -> NDArray[np.float64]:
        return np.take(v, k, axis=0)

    qa = _canonical_rows(_product(at(qH, i), at(qH, j), _CONJ_TIMES_SIGN))
    qb = _canonical_rows(_product(at(qC, i), at(qC, j), _TIMES_CONJ_SIGN))
    # t_A = R_Hi^T (t_Hj - t_Hi); t_B = t_Ci - R_Ci R_Cj^T t_Cj = t_Ci - R_Ci u_j.
    ta = _rotate(at(RH, i), at(tH, j) - at(tH, i), transpose=True)
    tb = at(tC, i) - _rotate(at(RC, i), at(u, j), transpose=False)
    return qa, ta, qb, tb


def _gather(a: NDArray[np.float64], idx: NDArray[np.int64]) -> NDArray[np.float64]:
    """``a[h, idx[h, k]]`` (H, M, ...) from a (H, n, ...) and indices (H, M), by one flat
    fancy index (faster than ``take_along_axis``)."""
    H, n = a.shape[:2]
    flat = a.reshape((H * n,) + a.shape[2:])
    out: NDArray[np.float64] = flat[idx + n * np.arange(H)[:, None]]
    return out


def many_pairs(n_pairs: int, n: int) -> bool:
    """Whether n_pairs pairs of n views are many enough to form all n^2 per-view products
    at once: more than 4n of them (the products' fixed cost pays off) and more than n^2 / 4
    (the n^2 products then cost at most 4x the pairs' own memory; a sparse pairing of
    thousands of views would otherwise allocate gigabytes)."""
    return n_pairs > 4 * n and 4 * n_pairs > n * n


def _pair_products(
    p: NDArray[np.float64],
    q: NDArray[np.float64],
    basis: NDArray[np.float64],
    i: NDArray[np.int64],
    j: NDArray[np.int64],
) -> NDArray[np.float64]:
    """Rows ``L(p_i) @ q_j`` (H, M, 4) for many pairs (i, j) of each set (indices (H, M) into
    the set's n views), L = p @ basis (4, 16) reshaped (4, 4); p, q of shape (H, n, 4): every
    (i, j) product of a set comes from one (4n, 4) @ (4, n) product."""
    H, n = p.shape[:2]
    L = (p @ basis).reshape(H, n, 4, 4)
    # all[j, i, c] = sum_b q[j, b] L[i, c, b], laid out so that each pair is one row.
    every = (q @ np.swapaxes(L.reshape(H, 4 * n, 4), -1, -2)).reshape(H, n * n, 4)
    return _gather(every, j * n + i)


def motions_from_poses(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    setup: Setup | str = Setup.EYE_IN_HAND,
    pairs: str | ArrayLike = "all",
) -> Motions:
    """Relative motions from validated absolute poses (see the module docstring for the frames).

    Parameters
    ----------
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange pose in the robot base, one per view (metres).
    T_cam_target : ndarray, shape (N, 4, 4)
        Target (board) pose in the camera, one per view (metres).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    pairs : {"all", "consecutive", "first"} or ndarray of int, shape (M, 2)

    The motions are composed from per-view quaternions and per-view products, so that all
    n(n-1)/2 pairs of a large capture cost a few matrix products, not M 4x4 products.
    """
    setup = Setup.parse(setup)
    H = setup.hand_poses(T_base_flange)
    n = H.shape[0]
    p = pair_indices(n, pairs)
    if isinstance(pairs, str) and pairs == "spread":
        # Positions in the canonical order -> views, so that the pairs do not depend on the
        # order the views are given in.
        p = np.argsort(pose_ranks(T_base_flange, T_cam_target))[p]
    if isinstance(pairs, str) and pairs in ("all", "spread"):
        p = _canonical_orientation(p, T_base_flange, T_cam_target)
    return motions_from_parts(
        H[:, :3, :3], H[:, :3, 3], T_cam_target[:, :3, :3], T_cam_target[:, :3, 3], p, setup
    )


def motions_from_parts(
    RH: NDArray[np.float64],
    tH: NDArray[np.float64],
    RC: NDArray[np.float64],
    tC: NDArray[np.float64],
    p: NDArray[np.int64],
    setup: Setup,
) -> Motions:
    """Motions from trusted hand poses (rotations (N, 3, 3), translations (N, 3)), camera poses
    ``T_cam_target`` in the same two parts, and checked view pairs (M, 2); no validation."""
    parts = view_parts(RH, tH, RC, tC)
    stacked = tuple(v[None] for v in parts)
    m = stacked_pair_motions(stacked, p[None])  # type: ignore[arg-type]  # a 7-tuple
    return Motions(qa=m.qa[0], ta=m.ta[0], qb=m.qb[0], tb=m.tb[0], pairs=p, setup=setup)


ViewParts = tuple[
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
    NDArray[np.float64],
]


def view_parts(
    RH: NDArray[np.float64],
    tH: NDArray[np.float64],
    RC: NDArray[np.float64],
    tC: NDArray[np.float64],
) -> ViewParts:
    """Per-view terms (qH, RH, tH, qC, RC, tC, u) of the motions, u = R_C^T t_C, for views
    (N, ...): computed once, then gathered for any pairs or view subsets."""
    # Contiguous copies: numpy < 2.3 runs matmul on a strided operand (a slice of (N, 4, 4)
    # poses) with another kernel than on a contiguous one, rounding differently; a batch solve
    # gathers (copies) its views, so a single solve must see contiguous parts too to match it.
    RH, tH, RC, tC = (np.ascontiguousarray(a) for a in (RH, tH, RC, tC))
    u = np.einsum("nba,nb->na", RC, tC)
    return quat_wxyz_from_matrix(RH), RH, tH, quat_wxyz_from_matrix(RC), RC, tC, u


def stacked_pair_motions(parts: ViewParts, p: NDArray[np.int64]) -> StackedMotions:
    """Motions of H view sets from their per-view terms (:func:`view_parts`, each (H, n, ...))
    and pairs (H, M, 2) of indices into each set's views."""
    qH, RH, tH, qC, RC, tC, u = parts
    H, n = qH.shape[:2]
    i, j = p[..., 0], p[..., 1]
    M = i.shape[1]
    if not many_pairs(M, n):
        flat = tuple(v.reshape((H * n,) + v.shape[2:]) for v in parts)
        offset = n * np.arange(H)[:, None]
        qa, ta, qb, tb = pair_motions(
            flat,  # type: ignore[arg-type]  # a 7-tuple
            (i + offset).reshape(-1),
            (j + offset).reshape(-1),
        )
        return StackedMotions(
            qa.reshape(H, M, 4), ta.reshape(H, M, 3), qb.reshape(H, M, 4), tb.reshape(H, M, 3)
        )
    qa = _canonical_rows(_pair_products(qH, qH, _LCONJ, i, j).reshape(H * M, 4))
    qb = _canonical_rows(_pair_products(qC, qC, _LD, i, j).reshape(H * M, 4))
    # t_A = R_Hi^T (t_Hj - t_Hi); t_B = t_Ci - R_Ci R_Cj^T t_Cj, from all n^2 products: row
    # j * n + i of P holds R_Hi^T t_Hj; of Q, R_Ci u_j: one product each, row gathers.
    P = (tH @ RH.transpose(0, 2, 1, 3).reshape(H, 3, 3 * n)).reshape(H, n * n, 3)
    ta = _gather(P, j * n + i)
    ta = ta - _gather(P, i * n + i)
    Q = (u @ np.swapaxes(RC.reshape(H, 3 * n, 3), -1, -2)).reshape(H, n * n, 3)
    tb = _gather(tC, i) - np.take_along_axis(Q, (j * n + i)[..., None], 1)
    return StackedMotions(qa.reshape(H, M, 4), ta, qb.reshape(H, M, 4), tb)
