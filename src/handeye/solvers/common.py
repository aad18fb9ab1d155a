"""The translation least squares shared by the closed-form solvers.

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

if TYPE_CHECKING:
    from handeye.solvers.motions import Motions


def translation_lstsq(m: Motions, R: NDArray[np.float64]) -> NDArray[np.float64]:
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
