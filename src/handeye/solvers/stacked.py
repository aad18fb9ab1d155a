"""Motions of many view subsets at once, stacked along a leading axis, and their moments.

Every AX = XB closed form reduces its motions to a few small sums (normal-equation moments) and
then solves a small problem. :class:`StackedMotions` holds H sets of M motions each as arrays of
shape (H, M, ...), so that the sums of H subsets are one batched product and the small solves
one batched ``eigh`` / ``svd`` / ``solve``. The single-set solvers run the same code with H = 1,
which is what makes a batch solve equal, bit for bit, to solving each subset alone.

The sums are kept by name in a :class:`Moments` (each solver states which ones it reads and
how each is formed from the motions). Moments add over disjoint motion sets and subtract: the
sums of many motions are accumulated chunk by chunk, and the sums of a leave-one-view-out fold
are the all-pairs sums minus those of the held-out view's pairs (:mod:`handeye.solvers.folds`).

Mapping: A_k = hand motion (quaternion ``qa``, translation ``ta``), B_k = camera motion
(``qb``, ``tb``), ``A_k @ X == X @ B_k``; see :mod:`handeye.solvers.motions` for the frames.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.so3 import (
    LEFT_PRODUCT_BASIS,
    QUAT_OUTER_TO_MATRIX,
    RIGHT_PRODUCT_BASIS,
    quat_wxyz_conjugate,
    rotvec_from_quat_wxyz,
)
from handeye.geometry.sym4 import smallest_eigenvectors

# sum_k Q(q_A)^T W(q_B) = sum_ab (sum_k q_A,a q_B,b) LB[a]^T RB[b]: a constant (16, 16) map.
HORAUD_BASIS = np.einsum("aji,bjl->abil", LEFT_PRODUCT_BASIS, RIGHT_PRODUCT_BASIS).reshape(16, 16)

# A quaternion whose |w| is below this belongs to a rotation within ~11 deg of pi, where the
# canonical sign (w >= 0) of A's and B's quaternions may disagree under noise.
NEAR_PI_W = 0.1


def _t(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """Swap the last two axes (a batched transpose)."""
    return np.swapaxes(a, -1, -2)


def horaud_quaternions(
    qa: NDArray[np.float64], qb: NDArray[np.float64], weight: NDArray[np.float64] | None = None
) -> NDArray[np.float64]:
    """q_X (H, 4) of Horaud and Dornaika's eq. (47) from sign-consistent quaternions (H, M, 4).

    For unit quaternions ``(Q - W)^T (Q - W) = 2 I - Q^T W - W^T Q``, and ``sum Q(q_A)^T W(q_B)``
    is bilinear in the quaternions: one batched (4, M) @ (M, 4) product and a constant
    contraction. ``weight`` (H, M) of 0/1 restricts each set to some of its motions.
    """
    count = np.full(qa.shape[0], float(qa.shape[1])) if weight is None else weight.sum(axis=1)
    qa_w = qa if weight is None else qa * weight[..., None]
    return horaud_from_product(_t(qa_w) @ qb, count)


def horaud_from_product(P: NDArray[np.float64], count: NDArray[np.float64]) -> NDArray[np.float64]:
    """q_X (H, 4) of eq. (47) from the moments ``P = sum_k q_A q_B^T`` (H, 4, 4) of ``count``
    (H,) sign-consistent motions."""
    H = P.shape[0]
    K = np.einsum("hk,kl->hl", P.reshape(H, 16), HORAUD_BASIS).reshape(H, 4, 4)
    S = 2.0 * count[:, None, None] * np.eye(4) - K - _t(K)
    return smallest_eigenvectors(S)


def consistent_stacked(
    qa: NDArray[np.float64], qb: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quaternions (H, M, 4) with matching signs per set, so that q_A q_X = q_X q_B.

    Both come in the hemisphere w >= 0: A and B rotate by the same angle, so their scalar parts
    agree. Near pi both scalars are close to 0 and noise can flip one; there the sign of q_B is
    chosen to agree with ``q_X q_B q_X^*`` for a rough q_X of each set from its unambiguous
    motions (all of them when fewer than two are unambiguous).
    """
    near = (np.abs(qa[..., 0]) < NEAR_PI_W) | (np.abs(qb[..., 0]) < NEAR_PI_W)
    if not near.any():
        return qa, qb
    # Only the sets with a near-pi motion need their rough q_X (each set on its own).
    sets = np.flatnonzero(near.any(axis=1))
    qa_s, qb_s, near_s = qa[sets], qb[sets], near[sets]
    ok = (~near_s).astype(float)
    few = ok.sum(axis=1) < 2
    ok[few] = 1.0
    qx = horaud_quaternions(qa_s, qb_s, ok)
    flip = near_s & disagrees(qa_s, qb_s, qx)
    qb = qb.copy()
    qb[sets] = np.where(flip[..., None], -qb_s, qb_s)
    return qa, qb


def disagrees(
    qa: NDArray[np.float64], qb: NDArray[np.float64], qx: NDArray[np.float64]
) -> NDArray[np.bool_]:
    """Per motion (H, M): whether q_B must change sign to agree with ``q_X q_B q_X^*`` for the
    rough q_X (H, 4) of its set (quaternions (H, M, 4))."""
    # q_x q_B q_x^* = L(q_x) W(q_x^*) q_B: one 4x4 map per set.
    H = qa.shape[0]
    Lx = np.einsum("hk,kl->hl", qx, LEFT_PRODUCT_BASIS.reshape(4, 16)).reshape(H, 4, 4)
    Wx = np.einsum(
        "hk,kl->hl", quat_wxyz_conjugate(qx), RIGHT_PRODUCT_BASIS.reshape(4, 16)
    ).reshape(H, 4, 4)
    rotated = qb @ _t(Lx @ Wx)
    out: NDArray[np.bool_] = np.sum(qa * rotated, axis=-1) < 0
    return out


@dataclass(frozen=True, eq=False)
class StackedMotions:
    """H sets of M relative motions each, as quaternions and translations.

    Attributes
    ----------
    qa, qb : ndarray, shape (H, M, 4)
        Unit quaternions (w, x, y, z), w >= 0, of the hand and camera motion rotations.
    ta, tb : ndarray, shape (H, M, 3)
        Their translations (metres).

    The moments the solvers share are derived on first use and cached.
    """

    qa: NDArray[np.float64]
    ta: NDArray[np.float64]
    qb: NDArray[np.float64]
    tb: NDArray[np.float64]

    @property
    def n_sets(self) -> int:
        """H, the number of motion sets."""
        return int(self.qa.shape[0])

    @property
    def n_motions(self) -> int:
        """M, the number of motions in each set."""
        return int(self.qa.shape[1])

    @cached_property
    def quats(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(qa, qb) with sign-consistent q_B per set (:func:`consistent_stacked`)."""
        return consistent_stacked(self.qa, self.qb)

    @cached_property
    def rotvecs(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(alpha, beta), each (H, M, 3): the rotation vectors (radians, angles in [0, pi]) of
        the hand and camera motions."""
        return rotvec_from_quat_wxyz(self.qa), rotvec_from_quat_wxyz(self.qb)

    @cached_property
    def hand_axes(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(angle (H, M), radians in [0, pi], and unit axis (H, M, 3)) of each hand motion's
        rotation; the axis of a zero rotation is 0."""
        v = self.qa[..., 1:]
        s = np.sqrt(np.einsum("...i,...i->...", v, v))
        return 2.0 * np.arctan2(s, self.qa[..., 0]), v / np.maximum(s, 1e-300)[..., None]

    @cached_property
    def outer_a(self) -> NDArray[np.float64]:
        """kron(q_A, q_A) per motion, (H, M, 16): sums of rotations are linear in them."""
        out: NDArray[np.float64] = np.take(self.qa, _OUTER_I, axis=-1) * np.take(
            self.qa, _OUTER_J, axis=-1
        )
        return out

    @cached_property
    def sum_RA(self) -> NDArray[np.float64]:
        """sum_k R_A_k per set, (H, 3, 3), from the (4, 4) moment sum_k q_A q_A^T."""
        return sum_RA_of(Moments({"qa_qa": _t(self.qa) @ self.qa}))

    @cached_property
    def moments_RA_t(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(W_ta, W_tb), each (H, 3, 3, 3): ``W_v[h, i, j, l] = sum_k R_A_k[i, j] v_k[l]``."""
        E = _t(self.outer_a) @ _cat_t(self)
        return moments_RA_t_of(Moments({"outer_a_t": E}))


# kron(q, q)[4 a + b] = q[a] q[b].
_OUTER_I, _OUTER_J = np.repeat(np.arange(4), 4), np.tile(np.arange(4), 4)

#: A moment: one sum over the motions of each set of a :class:`StackedMotions`, (H, ...).
MomentFunction = Callable[["StackedMotions"], NDArray[np.float64]]


@dataclass(frozen=True, eq=False)
class Moments:
    """Named sums over the motions of H sets (each array (H, ...)): what the solvers read.

    ``a + b`` sums the moments of two disjoint motion sets, ``a - b`` removes the motions of b
    from a (b's sets broadcast against a's); both need the same names.
    """

    sums: Mapping[str, NDArray[np.float64]]

    @classmethod
    def of(cls, m: StackedMotions, funcs: Mapping[str, MomentFunction]) -> Moments:
        """The moments ``funcs`` (name -> function of the motions) of the sets of m."""
        return cls({k: f(m) for k, f in funcs.items()})

    def __getitem__(self, name: str) -> NDArray[np.float64]:
        return self.sums[name]

    def __add__(self, other: Moments) -> Moments:
        return Moments({k: v + other.sums[k] for k, v in self.sums.items()})

    def __sub__(self, other: Moments) -> Moments:
        return Moments({k: v - other.sums[k] for k, v in self.sums.items()})

    @property
    def n_sets(self) -> int:
        """H, the number of motion sets."""
        return int(next(iter(self.sums.values())).shape[0])

    def take(self, h: NDArray[np.intp] | slice) -> Moments:
        """The moments of the sets ``h``."""
        return Moments({k: v[h] for k, v in self.sums.items()})

    @classmethod
    def concatenate(cls, parts: list[Moments]) -> Moments:
        """The sets of several :class:`Moments` (same names) one after the other."""
        return cls({k: np.concatenate([p.sums[k] for p in parts]) for k in parts[0].sums})


#: Up to this many motions per set, :func:`motion_sum` adds them one by one.
SMALL_SETS = 16


def motion_sum(v: NDArray[np.float64]) -> NDArray[np.float64]:
    """sum_k v[:, k] (H, ...) of per-motion terms v (H, M, ...): for small sets (at most
    :data:`SMALL_SETS` motions, as batches of subsets have) added in motion order, faster than
    numpy's reduction on such small arrays; the rounding depends on M only, never on H."""
    M = v.shape[1]
    if M == 0 or M > SMALL_SETS:
        out: NDArray[np.float64] = v.sum(axis=1)
        return out
    acc = v[:, 0]
    for k in range(1, M):
        acc = acc + v[:, k]
    return acc.copy() if M == 1 else acc


def _cat_t(m: StackedMotions) -> NDArray[np.float64]:
    return np.concatenate([m.ta, m.tb], axis=-1)


#: The moments of the translation least squares (and of sum R_A): count, sum q_A q_A^T,
#: sum kron(q_A, q_A) [t_A, t_B]^T, sum t_A, sum t_B.
TRANSLATION_MOMENTS: dict[str, MomentFunction] = {
    "count": lambda m: np.full(m.n_sets, float(m.n_motions)),
    "qa_qa": lambda m: _t(m.qa) @ m.qa,
    "outer_a_t": lambda m: _t(m.outer_a) @ _cat_t(m),
    "ta_sum": lambda m: motion_sum(m.ta),
    "tb_sum": lambda m: motion_sum(m.tb),
}


def sum_RA_of(mo: Moments) -> NDArray[np.float64]:
    """sum_k R_A_k per set, (H, 3, 3), from the moment ``qa_qa``."""
    H = mo.n_sets
    S: NDArray[np.float64] = np.einsum(
        "hk,kl->hl", mo["qa_qa"].reshape(H, 16), QUAT_OUTER_TO_MATRIX
    )
    return S.reshape(H, 3, 3)


def moments_RA_t_of(mo: Moments) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(W_ta, W_tb), each (H, 3, 3, 3), ``W_v[h, i, j, l] = sum_k R_A_k[i, j] v_k[l]``, from
    the moment ``outer_a_t``."""
    W = (QUAT_OUTER_TO_MATRIX.T @ mo["outer_a_t"]).reshape(mo.n_sets, 3, 3, 6)
    return W[..., :3], W[..., 3:]


def translation_lstsq_stacked(m: StackedMotions, R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-squares t (H, 3) of ``(R_A - I) t = R t_B - t_A`` per set, for rotations R (H, 3, 3)
    (:func:`translation_lstsq_moments` of the motions' :data:`TRANSLATION_MOMENTS`)."""
    return translation_lstsq_moments(Moments.of(m, TRANSLATION_MOMENTS), R)


def translation_lstsq_moments(mo: Moments, R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-squares t (H, 3) of ``(R_A - I) t = R t_B - t_A`` per set, from its moments.

    Normal matrix ``sum (R_A - I)^T (R_A - I) = 2 M I - S - S^T`` with ``S = sum R_A``; the
    right-hand side ``sum (R_A - I)^T (R t_B - t_A)`` from the motion moments, so no per-motion
    work happens here.
    """
    S = sum_RA_of(mo)
    N = 2.0 * mo["count"][:, None, None] * np.eye(3) - S - _t(S)
    W_ta, W_tb = moments_RA_t_of(mo)
    # sum_k R_A^T R t_B = sum_{i,l} R[i, l] W_tb[i, :, l]; sum_k R_A^T t_A = sum_i W_ta[i, :, i];
    # each sum written out in a fixed order (elementwise, so that a set's bits do not depend
    # on the stack it is in).
    H = len(R)
    P = (W_tb * R[:, :, None, :]).transpose(0, 2, 1, 3).reshape(H, 3, 9)  # [h, j, (i, l)]
    RtB = P[..., 0]
    for k in range(1, 9):
        RtB = RtB + P[..., k]
    AtA = (W_ta[:, 0, :, 0] + W_ta[:, 1, :, 1]) + W_ta[:, 2, :, 2]
    tb_sum = mo["tb_sum"]
    RB = (R[:, :, 0] * tb_sum[:, 0, None] + R[:, :, 1] * tb_sum[:, 1, None]) + R[:, :, 2] * tb_sum[
        :, 2, None
    ]
    rhs = ((RtB - AtA) - RB) + mo["ta_sum"]
    t: NDArray[np.float64] = np.linalg.solve(N, rhs[..., None])[..., 0]
    return t


#: The terms of a :class:`StackedMotions` that each motion gives on its own (elementwise, so
#: the same bits in any set): :func:`gather_motions` can carry them over instead of re-forming
#: them per set.
PER_MOTION_TERMS = ("rotvecs", "hand_axes", "outer_a")


def gather_motions(
    m: StackedMotions,
    index: NDArray[np.intp],
    quats_from: StackedMotions | None = None,
    terms: tuple[str, ...] = (),
) -> StackedMotions:
    """The motions ``index`` (H', k) of the one set of m, as H' sets of k motions each.

    ``quats_from`` (a one-set stack over the same motions as m, often m itself): the new sets
    keep its sign-consistent quaternions instead of choosing their own, so that their moments
    are exactly the share of those motions in the moments of ``quats_from``. ``terms`` (names
    from :data:`PER_MOTION_TERMS`) are formed once on m and gathered with the motions.
    """

    def at(v: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.take(v[0], index, axis=0)

    sub = StackedMotions(at(m.qa), at(m.ta), at(m.qb), at(m.tb))
    for name in terms:
        value = getattr(m, name)
        # cached_property stores in the instance dict; a frozen dataclass allows that write.
        sub.__dict__[name] = at(value) if isinstance(value, np.ndarray) else tuple(map(at, value))
    if quats_from is not None:
        qa, qb = quats_from.quats
        # cached_property stores in the instance dict; a frozen dataclass allows that write.
        sub.__dict__["quats"] = (qa[0][index], qb[0][index])
    return sub
