"""The moments of all pairs of many views, accumulated chunk by chunk in bounded memory.

All n(n-1)/2 pairs of 10,000 views are 50 million motions: 6 GB as arrays, more in the solvers'
intermediates. The closed forms read their motions only through sums
(:class:`~handeye.solvers.stacked.Moments`), so the pairs are formed a block of rows at a time
(at most :data:`CHUNK_MOTIONS` motions, oriented by the canonical view order as
:func:`~handeye.solvers.motions.motions_from_poses` orients them), their moments added, and the
block dropped: memory is bounded by the chunk, whatever N. The sums equal those of the
materialised motions up to rounding.

Mapping: A_k = hand motion, B_k = camera motion, ``A_k @ X == X @ B_k``; see
:mod:`handeye.solvers.motions` for the frames.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

import numpy as np
from numpy.typing import NDArray

from handeye.setup import Setup
from handeye.solvers.motions import pose_ranks, stacked_pair_motions, view_parts
from handeye.solvers.stacked import MomentFunction, Moments

#: Motions formed at once (about 40 MB of motion arrays and moment intermediates for Park).
CHUNK_MOTIONS = 40_000


def _row_blocks(n: int, per_block: int) -> Iterator[tuple[NDArray[np.int64], NDArray[np.int64]]]:
    """The pairs (i, j), i < j, of n views in row blocks of about ``per_block`` pairs."""
    counts = np.arange(n - 1, -1, -1)  # row i pairs with the n - 1 - i views after it
    a = 0
    while a < n - 1:
        b = a + 1
        total = counts[a]
        while b < n - 1 and total + counts[b] <= per_block:
            total += counts[b]
            b += 1
        rows = np.arange(a, b)
        i = np.repeat(rows, counts[a:b])
        starts = np.repeat(np.cumsum(counts[a:b]) - counts[a:b], counts[a:b])
        j = i + 1 + (np.arange(len(i)) - starts)
        yield i, j
        a = b


def all_pair_moments(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    setup: Setup,
    funcs: Mapping[str, MomentFunction],
) -> tuple[Moments, tuple[float, float]]:
    """The moments ``funcs`` (one set) of the all-pairs motions of validated poses (N, 4, 4),
    metres, and the smallest and largest hand rotation angle among them (radians)."""
    F, C = T_base_flange, T_cam_target
    n = len(F)
    H = setup.hand_poses(F)
    parts = tuple(
        v[None] for v in view_parts(H[:, :3, :3], H[:, :3, 3], C[:, :3, :3], C[:, :3, 3])
    )
    rank = pose_ranks(F, C)
    total: Moments | None = None
    lo, hi = np.inf, -np.inf
    # Keep a block at most 4n motions: above that the motion builder forms all n^2 products.
    for i, j in _row_blocks(n, min(CHUNK_MOTIONS, 4 * n)):
        swap = rank[i] > rank[j]
        p = np.stack([np.where(swap, j, i), np.where(swap, i, j)], axis=1)
        m = stacked_pair_motions(parts, p[None])  # type: ignore[arg-type]  # a 7-tuple
        mo = Moments.of(m, funcs)
        total = mo if total is None else total + mo
        v = m.qa[0, :, 1:]
        ang = 2.0 * np.arctan2(np.sqrt(np.einsum("ij,ij->i", v, v)), m.qa[0, :, 0])
        lo, hi = min(lo, float(ang.min())), max(hi, float(ang.max()))
    assert total is not None  # n >= 2
    return total, (lo, hi)
