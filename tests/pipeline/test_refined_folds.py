"""Held-out folds of the refiners from the fold moments equal re-solving each fold."""

import numpy as np
import pytest

from handeye.calibration.evaluation import heldout_errors
from handeye.pipeline.closed_forms import best_closed_form, best_closed_form_folds
from handeye.pipeline.refinement import refined_fit
from handeye.refine import RefineContext
from handeye.setup import Setup
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

NAMES = ("tsai", "park", "horaud", "andreff", "daniilidis", "shah", "li")


def _capture(setup, seed=3, n=10):
    rng = np.random.default_rng(seed)
    c = simulate_capture(random_camera_poses(n, rng), rng, setup, NoiseModel(0.05, 0.5, 0.02, 0.2))
    return c.T_base_flange, c.T_cam_target


@pytest.mark.parametrize("setup", [Setup.EYE_IN_HAND, Setup.EYE_TO_HAND])
def test_best_closed_form_of_each_fold_matches_the_fold_alone(setup):
    """best_closed_form_folds gives, per fold, best_closed_form's X and Y on that fold."""
    F, C = _capture(setup)
    folds = best_closed_form_folds(F, C, setup, NAMES)
    for i, f in enumerate(folds):
        keep = np.arange(len(F)) != i
        ref = best_closed_form(F[keep], C[keep], setup, NAMES)
        np.testing.assert_allclose(f[0], ref.X, atol=1e-9)
        np.testing.assert_allclose(f[1], ref.Y, atol=1e-9)


def test_refiner_folds_match_re_solving_each_fold():
    """heldout_errors of a refiner through all_folds equals the fold-by-fold re-solve."""
    setup = Setup.EYE_IN_HAND
    F, C = _capture(setup, seed=8)
    fit = refined_fit("lsq-pose", setup, NAMES, RefineContext())
    fast = heldout_errors(F, C, setup, fit)
    slow = heldout_errors(F, C, setup, lambda f, c, t: fit(f, c, t))
    np.testing.assert_allclose(fast.trans_err_mm, slow.trans_err_mm, atol=1e-6)
    np.testing.assert_allclose(fast.rot_err_deg, slow.rot_err_deg, atol=1e-7)
