"""The uncertainty stage: the chosen method's uncertainty of X.

The maximum-likelihood refiner brings its own covariance (recorded by the refinement stage);
any other method gets a bootstrap over views (:mod:`handeye.uncertainty`): a closed form
re-solved on all resamples in one batched call (:func:`handeye.solvers.solve_batch`), a refiner
re-run on each resample from the estimate on all views (its closed-form start is not re-chosen:
the resample's optimum is near it).
"""

from __future__ import annotations

import numpy as np

from handeye.pipeline.records import MethodResult
from handeye.pipeline.refinement import warm_refined_fit
from handeye.refine import RefineContext
from handeye.setup import Setup
from handeye.solvers import solve_batch
from handeye.uncertainty import Uncertainty, bootstrap_batch, bootstrap_uncertainty

__all__ = ["BOOTSTRAP_SAMPLES", "method_uncertainty"]

#: Resamples of the bootstrap (the sigmas' own relative error is about 1 / sqrt(2 * 100), 7 %).
BOOTSTRAP_SAMPLES = 100


def method_uncertainty(
    m: MethodResult,
    T_base_flange: np.ndarray,
    T_cam_target: np.ndarray,
    setup: Setup,
    context: RefineContext,
    seed: int,
    n_samples: int = BOOTSTRAP_SAMPLES,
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
        # One batched call, equal to calibrate() on each resample bit for bit.
        def solve_many(idx: np.ndarray) -> np.ndarray:
            return solve_batch(m.name, T_base_flange, T_cam_target, idx, setup, distinct=False).X

        return bootstrap_batch(solve_many, m.X, n, rng, n_samples)
    fit = warm_refined_fit(m.name.split("(")[0], setup, context, m.X, m.Y)

    def solve(idx: np.ndarray) -> np.ndarray:
        return fit(T_base_flange[idx], T_cam_target[idx], idx)[0]

    return bootstrap_uncertainty(solve, m.X, n, rng, n_samples)
