"""The uncertainty stage: the chosen method's uncertainty of X.

The maximum-likelihood refiner brings its own covariance (recorded by the refinement stage);
a closed form gets the package's bootstrap over views
(:func:`handeye.calibration.bootstrap.bootstrap_closed_form`), and a refiner is re-run on each
resample from the estimate on all views (its closed-form start is not re-chosen: the
resample's optimum is near it).
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from functools import partial

import numpy as np

from handeye.calibration.agreement import Agreement, agreement, with_agreement
from handeye.calibration.bootstrap import BOOTSTRAP_SAMPLES, bootstrap_closed_form
from handeye.calibration.moments import solve_xy
from handeye.calibration.uncertainty import (
    JACKKNIFE_ALPHA,
    Uncertainty,
    bootstrap_uncertainty,
    camera_covariance,
    complete,
)
from handeye.errors import HandEyeWarning
from handeye.pipeline.records import Intrinsics, MethodResult, Progress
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
    intrinsics: Intrinsics | None = None,
    alternatives: Mapping[str, MethodResult] | None = None,
    progress: Progress | None = None,
) -> Uncertainty | None:
    """``m``'s uncertainty of X, complete (:func:`handeye.calibration.uncertainty.complete`):
    its model's (the ML covariance, else a bootstrap over views), the camera model's when the
    intrinsics were fitted to these views, the jackknife of its held-out folds, and the model
    error that the credible ``alternatives`` show by disagreeing with it
    (:func:`handeye.calibration.agreement.agreement`).

    ``T_base_flange`` and ``T_cam_target`` are the kept views' (N, 4, 4) poses, metres. None
    with fewer than 4 views. ``progress("bootstrap", i, n)`` as a refiner's bootstrap proceeds.
    """
    model = _model_uncertainty(
        m, T_base_flange, T_cam_target, setup, context, seed, n_samples, pairs, progress
    )
    if model is None:
        return None
    folds = None if m.heldout is None else m.heldout.X_folds
    cam = _camera_term(m, T_base_flange, T_cam_target, setup, context, intrinsics)
    u = complete(model, m.X, folds, cam)
    agree = _agreement(m, alternatives or {})
    return u if agree is None else with_agreement(u, agree)


def _agreement(m: MethodResult, alternatives: Mapping[str, MethodResult]) -> Agreement | None:
    """What the alternatives with held-out folds show about ``m``'s error (None without
    ``m``'s folds)."""
    if m.heldout is None:
        return None
    others = {
        n: (r.X, r.heldout.X_folds)
        for n, r in alternatives.items()
        if r.heldout is not None and len(r.heldout.X_folds) == len(m.heldout.X_folds)
    }
    return agreement(m.X, m.heldout.X_folds, others, JACKKNIFE_ALPHA)


def _camera_term(
    m: MethodResult,
    F: np.ndarray,
    C: np.ndarray,
    setup: Setup,
    context: RefineContext,
    intrinsics: Intrinsics | None,
) -> np.ndarray | None:
    """X's covariance from the fitted intrinsics' (None when none were fitted)."""
    if intrinsics is None or intrinsics.cov is None or context.object_points is None:
        return None
    from handeye.vision.intrinsics_select import pose_sensitivity

    dC = pose_sensitivity(context.object_points, C, intrinsics.K, intrinsics.dist, intrinsics.free)

    def fit_x(C_moved: np.ndarray) -> np.ndarray:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HandEyeWarning)
            return solve_xy(F, C_moved, setup, "park")[0]  # streamed on large sets

    return camera_covariance(fit_x, C, dC, intrinsics.cov, m.X)


def _model_uncertainty(
    m: MethodResult,
    T_base_flange: np.ndarray,
    T_cam_target: np.ndarray,
    setup: Setup,
    context: RefineContext,
    seed: int,
    n_samples: int,
    pairs: str,
    progress: Progress | None = None,
) -> Uncertainty | None:
    """``m``'s model-based uncertainty: its own (the ML covariance), else a bootstrap (a
    refiner's, one resample at a time, with ``progress``; the closed forms' is batched)."""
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

    tick = None if progress is None else partial(progress, "bootstrap")
    u = bootstrap_uncertainty(solve, m.X, n, rng, n_samples, tick)
    if progress is not None:
        progress("bootstrap", n_samples, n_samples)
    return u
