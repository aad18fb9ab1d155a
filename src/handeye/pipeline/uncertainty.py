"""The uncertainty stage: the chosen method's uncertainty of X.

The maximum-likelihood refiner brings its own covariance (recorded by the refinement stage);
a closed form gets the package's bootstrap over views
(:func:`handeye.calibration.bootstrap.bootstrap_closed_form`), and a refiner is re-run on each
resample from the estimate on all views (its closed-form start is not re-chosen: the
resample's optimum is near it).
"""

from __future__ import annotations

import numpy as np

from handeye.calibration.bootstrap import BOOTSTRAP_SAMPLES, bootstrap_closed_form
from handeye.calibration.uncertainty import Uncertainty, bootstrap_uncertainty
from handeye.pipeline.records import MethodResult
from handeye.pipeline.refinement import warm_refined_fit
from handeye.refine import RefineContext
from handeye.setup import Setup

__all__ = ["BOOTSTRAP_SAMPLES", "method_uncertainty"]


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
        return bootstrap_closed_form(
            m.name, T_base_flange, T_cam_target, setup, m.X, rng, n_samples, pairs
        )
    fit = warm_refined_fit(m.name.split("(")[0], setup, context, m.X, m.Y)

    def solve(idx: np.ndarray) -> np.ndarray:
        return fit(T_base_flange[idx], T_cam_target[idx], idx)[0]

    return bootstrap_uncertainty(solve, m.X, n, rng, n_samples)
