"""The uncertainty stage: the chosen method's uncertainty of X.

The maximum-likelihood refiner brings its own covariance (recorded by the refinement stage);
any other method gets a bootstrap over views (:mod:`handeye.uncertainty`): a closed form
re-solved on all resamples in one batched call (:func:`handeye.solvers.solve_batch`), a refiner
re-run on each resample from the estimate on all views (its closed-form start is not re-chosen:
the resample's optimum is near it).
"""

from __future__ import annotations

import numpy as np

from handeye.evaluation import FitFunction, closed_form_fit
from handeye.pipeline.records import MethodResult
from handeye.pipeline.refinement import warm_refined_fit
from handeye.refine import RefineContext
from handeye.setup import Setup
from handeye.solvers import solve_batch
from handeye.uncertainty import Uncertainty, bootstrap_batch, bootstrap_uncertainty

__all__ = ["BOOTSTRAP_SAMPLES", "method_uncertainty"]

#: Resamples of the bootstrap (the sigmas' own relative error is about 1 / sqrt(2 * 100), 7 %).
BOOTSTRAP_SAMPLES = 100
#: At most this many motions over all resamples go through one batched solve (about 250 MB of
#: motion arrays): 100 resamples of up to 200 views with all pairs.
BATCH_MOTIONS = 2_000_000


def method_uncertainty(
    m: MethodResult,
    T_base_flange: np.ndarray,
    T_cam_target: np.ndarray,
    setup: Setup,
    context: RefineContext,
    seed: int,
    n_samples: int = BOOTSTRAP_SAMPLES,
    pairs: str = "all",
) -> Uncertainty | None:
    """``m``'s uncertainty of X: its own (the ML covariance), else a bootstrap over views.

    ``T_base_flange`` and ``T_cam_target`` are the kept views' (N, 4, 4) poses, metres. None
    with fewer than 4 views.
    """
    if m.uncertainty is not None:
        return m.uncertainty
    n = len(T_base_flange)
    if n < 4:
        return None
    rng = np.random.default_rng(seed)
    if m.refined_from is None:
        if pairs == "all" and n_samples * n * (n - 1) // 2 <= BATCH_MOTIONS:
            # One batched call, equal to calibrate() on each resample bit for bit.
            def solve_many(idx: np.ndarray) -> np.ndarray:
                return solve_batch(
                    m.name, T_base_flange, T_cam_target, idx, setup, distinct=False
                ).X

            return bootstrap_batch(solve_many, m.X, n, rng, n_samples)
        # A sparse pairing or a large capture: each resample solved alone (the batch would
        # hold every resample's motions at once).
        fit: FitFunction = closed_form_fit(m.name, setup, pairs)
    else:
        fit = warm_refined_fit(m.name.split("(")[0], setup, context, m.X, m.Y)

    def solve(idx: np.ndarray) -> np.ndarray:
        return fit(T_base_flange[idx], T_cam_target[idx], idx)[0]

    return bootstrap_uncertainty(solve, m.X, n, rng, n_samples)
