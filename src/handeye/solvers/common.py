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

from handeye.solvers.stacked import translation_lstsq_stacked

if TYPE_CHECKING:
    from handeye.solvers.motions import Motions


def translation_lstsq(m: Motions, R: NDArray[np.float64]) -> NDArray[np.float64]:
    """Least-squares t (3,) of ``(R_A - I) t = R t_B - t_A`` over all motions, for a fixed
    rotation R: one set of :func:`handeye.solvers.stacked.translation_lstsq_stacked`."""
    t: NDArray[np.float64] = translation_lstsq_stacked(m.stacked, R[None])[0]
    return t
