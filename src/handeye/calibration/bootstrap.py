"""X's uncertainty by a bootstrap over views for a closed form: the one driver of the package.

:func:`handeye.calibrate` (``bootstrap=B``) and the pipeline's uncertainty stage both call
:func:`bootstrap_closed_form`: the views resampled with replacement, the closed form re-solved on
each resample, the covariance of the solutions about the estimate
(:mod:`handeye.calibration.uncertainty`). The resamples go through one batched solve
(:func:`handeye.solvers.solve_batch`, equal to solving each alone bit for bit) when their motions
fit in :data:`BATCH_MOTIONS`, else one by one.
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.moments import solve_xy
from handeye.calibration.uncertainty import Uncertainty, bootstrap_batch, bootstrap_uncertainty
from handeye.errors import HandEyeWarning
from handeye.setup import Setup
from handeye.solvers.batch import solve_batch
from handeye.solvers.motions import pair_indices

__all__ = ["BATCH_MOTIONS", "BOOTSTRAP_SAMPLES", "bootstrap_closed_form"]

#: Resamples of the bootstrap (the sigmas' own relative error is about 1 / sqrt(2 * 100), 7 %).
BOOTSTRAP_SAMPLES = 100
#: At most this many motions over all resamples go through one batched solve (about 250 MB of
#: motion arrays): 100 resamples of up to 200 views with all pairs.
BATCH_MOTIONS = 2_000_000


def _batch_fits(n_views: int, n_samples: int, pairs: str) -> bool:
    """Whether every resample's motions together fit in :data:`BATCH_MOTIONS`."""
    per = n_views * (n_views - 1) // 2 if pairs == "all" else len(pair_indices(n_views, pairs))
    return n_samples * per <= BATCH_MOTIONS


def bootstrap_closed_form(
    method: str,
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    setup: Setup,
    X_hat: NDArray[np.float64],
    rng: np.random.Generator,
    n_samples: int = BOOTSTRAP_SAMPLES,
    pairs: str = "all",
) -> Uncertainty:
    """The bootstrap covariance of the closed form ``method``'s X about ``X_hat`` (4, 4).

    ``T_base_flange`` and ``T_cam_target`` are the (N, 4, 4) validated poses the estimate came
    from (metres), ``pairs`` the pairing by name. The input's soft warnings are not repeated for
    each resample (they are the input's own, already issued); a resample whose motions do not
    determine X is drawn again.
    """
    F, C, n = T_base_flange, T_cam_target, len(T_base_flange)
    if _batch_fits(n, n_samples, pairs):

        def solve_many(idx: NDArray[np.int64]) -> NDArray[np.float64]:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", HandEyeWarning)
                return solve_batch(method, F, C, idx, setup, pairs, distinct=False).X

        return bootstrap_batch(solve_many, X_hat, n, rng, n_samples)

    def solve(idx: NDArray[np.int64]) -> NDArray[np.float64]:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HandEyeWarning)
            return solve_xy(F[idx], C[idx], setup, method, pairs)[0]

    return bootstrap_uncertainty(solve, X_hat, n, rng, n_samples)
