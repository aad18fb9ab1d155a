"""Leave-one-view-out folds of an all-pairs motion set, from the all-pairs moments.

With ``pairs="all"`` over N views, the fold without view v holds exactly the motions of the
pairs that do not touch v, each oriented as in the full set (removing a view keeps the canonical
order of the others, :func:`~handeye.solvers.motions.pose_ranks`). A solver that reads its motions
only through sums (a :class:`~handeye.solvers.stacked.Moments`) gets the fold's sums as the
all-pairs sums minus those of v's N - 1 pairs: O(N) work per fold instead of the O(N^2) of
rebuilding its motions, so O(N^2) for all N folds instead of O(N^3). The result equals solving
the fold alone up to rounding.

Two things are not sums. The smallest and largest hand rotation of a fold are read from the N
smallest and N largest rotations of all pairs (v touches N - 1 pairs, so each list holds one of
the fold's). The sign choice of near-pi quaternions
(:func:`~handeye.solvers.stacked.consistent_stacked`) depends on a rough q_X of the set: the
fold's rough q_X is again a difference of sums, and a fold in which a near-pi motion would take
another sign than in the full set is marked not ``exact``, for the caller to solve alone.

Mapping: A_k = hand motion, B_k = camera motion, ``A_k @ X == X @ B_k``; see
:mod:`handeye.solvers.motions` for the frames.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.solvers.stacked import (
    NEAR_PI_W,
    MomentFunction,
    Moments,
    StackedMotions,
    disagrees,
    gather_motions,
    horaud_from_product,
)
from handeye.solvers.streamed import CHUNK_MOTIONS


@dataclass(frozen=True)
class Folds:
    """The N leave-one-view-out folds of an all-pairs motion set.

    Attributes
    ----------
    moments : Moments
        N sets: set v holds the sums over the motions of the fold without view v.
    extremes : ndarray, shape (N, 2)
        Per fold: the smallest and largest hand rotation angle, radians.
    exact : ndarray of bool, shape (N,)
        Whether the fold's moments equal those of its motions solved alone (False: a near-pi
        motion's quaternion sign would differ; solve that fold alone).
    """

    moments: Moments
    extremes: NDArray[np.float64]
    exact: NDArray[np.bool_]


def view_pairs(n: int) -> NDArray[np.intp]:
    """Index (n, n - 1), in the order of ``pair_indices(n, "all")``, of each view's pairs."""
    i, j = np.triu_indices(n, k=1)
    K = np.zeros((n, n), dtype=np.intp)
    K[i, j] = K[j, i] = np.arange(len(i))
    out: NDArray[np.intp] = K[~np.eye(n, dtype=bool)].reshape(n, n - 1)
    return out


def _view_chunks(n: int, per_view: int) -> list[slice]:
    step = max(1, CHUNK_MOTIONS // max(per_view, 1))
    return [slice(a, min(a + step, n)) for a in range(0, n, step)]


def leave_one_out(
    m: StackedMotions,
    n_views: int,
    funcs: Mapping[str, MomentFunction],
    signs: bool,
) -> Folds:
    """The folds of the one set m of all-pairs motions of ``n_views`` views (n_views >= 4).

    ``funcs`` are the moments to form; ``signs``: whether they read the sign-consistent
    quaternions (``m.quats``), so that the sign choice of each fold must be checked.
    """
    n = n_views
    K = view_pairs(n)
    full = _chunked_moments(m, funcs)
    star = Moments.concatenate(
        [Moments.of(gather_motions(m, K[c], m), funcs) for c in _view_chunks(n, n - 1)]
    )
    exact = _signs_kept(m, K) if signs else np.ones(n, dtype=bool)
    return Folds(full - star, _extremes(m, K), exact)


def _chunked_moments(m: StackedMotions, funcs: Mapping[str, MomentFunction]) -> Moments:
    """The moments of the one set m, summed over chunks of :data:`CHUNK_MOTIONS` motions: the
    per-motion terms of all N(N-1)/2 motions are never formed at once (at 1000 views they held
    about 200 MB at the peak)."""
    total = m.n_motions
    if total <= CHUNK_MOTIONS:
        return Moments.of(m, funcs)
    parts = (
        Moments.of(gather_motions(m, np.arange(a, min(a + CHUNK_MOTIONS, total))[None], m), funcs)
        for a in range(0, total, CHUNK_MOTIONS)
    )
    out = next(parts)
    for p in parts:
        out = out + p
    return out


def _touches(views: NDArray[np.intp], motions: NDArray[np.intp], n: int) -> NDArray[np.bool_]:
    """(len(views), len(motions)): whether each all-pairs motion (by index) pairs each view."""
    i, j = np.triu_indices(n, k=1)
    v = views[:, None]
    out: NDArray[np.bool_] = (i[motions][None, :] == v) | (j[motions][None, :] == v)
    return out


def _first_outside(candidates: NDArray[np.intp], n: int) -> NDArray[np.intp]:
    """Per view v of n: the first of the motion indices ``candidates`` that does not pair v."""
    out: NDArray[np.intp] = candidates[np.argmax(~_touches(np.arange(n), candidates, n), axis=1)]
    return out


def _extremes(m: StackedMotions, K: NDArray[np.intp]) -> NDArray[np.float64]:
    """Smallest and largest hand rotation angle per fold (N, 2), radians."""
    v = m.qa[0, :, 1:]
    ang = 2.0 * np.arctan2(np.sqrt(np.einsum("ij,ij->i", v, v)), m.qa[0, :, 0])
    n = len(K)
    order = np.argsort(ang, kind="stable")
    lo = _first_outside(order[:n], n)
    hi = _first_outside(order[::-1][:n], n)
    return np.stack([ang[lo], ang[hi]], axis=1)


def _signs_kept(m: StackedMotions, K: NDArray[np.intp]) -> NDArray[np.bool_]:
    """Per fold: whether every near-pi motion in it keeps the full set's quaternion sign."""
    n = len(K)
    qa, qb = m.qa[0], m.qb[0]
    near = (np.abs(qa[:, 0]) < NEAR_PI_W) | (np.abs(qb[:, 0]) < NEAR_PI_W)
    if not near.any():
        return np.ones(n, dtype=bool)
    ok = (~near).astype(float)
    qa_ok = qa * ok[:, None]
    P = qa_ok[K].transpose(0, 2, 1) @ qb[K]  # (n, 4, 4): each view's pairs
    count = ok.sum() - ok[K].sum(axis=1)
    qx = horaud_from_product((qa_ok.T @ qb)[None] - P, count)
    J = np.flatnonzero(near)
    flipped = np.sum(m.quats[1][0, J] * qb[J], axis=-1) < 0
    # Fewer than 2 unambiguous motions: the fold's rough q_X would come from all its motions.
    kept: NDArray[np.bool_] = count >= 2
    for c in _view_chunks(n, len(J)):
        views = np.arange(c.start, c.stop)
        fold_flip = disagrees(
            np.broadcast_to(qa[J], (len(views), len(J), 4)),
            np.broadcast_to(qb[J], (len(views), len(J), 4)),
            qx[c],
        )
        inside = ~_touches(views, J, n)
        kept[c] &= ~np.any(inside & (fold_flip != flipped), axis=1)
    return kept
