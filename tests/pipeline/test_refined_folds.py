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


@pytest.mark.parametrize("refiner", ["lsq-pose", "ml"])
def test_warm_started_folds_reach_the_cold_folds_optimum(refiner):
    """A local refiner's folds started at its all-views optimum converge to the fold's own
    optimum, the one the fold reaches from its best closed form: the held-out errors agree to
    the refiners' tolerance."""
    from handeye.refine import run_refiner

    setup = Setup.EYE_IN_HAND
    F, C = _capture(setup, seed=5, n=12)
    start = best_closed_form(F, C, setup, NAMES)
    full = run_refiner(refiner, F, C, start.X, start.Y, setup, RefineContext())
    ctx = RefineContext(noise=full.noise.values if full.noise else None)
    cold = heldout_errors(F, C, setup, refined_fit(refiner, setup, NAMES, ctx))
    warm = heldout_errors(
        F, C, setup, refined_fit(refiner, setup, NAMES, ctx, warm=(full.X, full.Y))
    )
    np.testing.assert_allclose(warm.trans_err_mm, cold.trans_err_mm, rtol=1e-4, atol=1e-6)
    np.testing.assert_allclose(warm.rot_err_deg, cold.rot_err_deg, rtol=1e-4, atol=1e-7)


def test_a_metaheuristic_is_never_warm_started():
    """A population search depends on its start: its folds keep the fold's closed form."""
    fit = refined_fit("de", Setup.EYE_IN_HAND, NAMES, RefineContext(), warm=(np.eye(4), np.eye(4)))
    assert fit.warm is None


def test_each_closed_form_sweep_runs_once_per_pipeline_run(monkeypatch):
    """The closed forms' held-out errors and the refiners' fold starts share one leave-one-out
    sweep per closed form, and the sweep reports progress fold by fold."""
    import handeye.pipeline.closed_forms as cf
    from handeye.pipeline.closed_forms import ClosedFormSweeps

    calls: list[str] = []
    real = cf.calibrate_leave_one_out

    def counted(F, C, setup, method, progress=None):
        calls.append(method)
        return real(F, C, setup, method, progress)

    monkeypatch.setattr(cf, "calibrate_leave_one_out", counted)
    setup = Setup.EYE_IN_HAND
    F, C = _capture(setup, seed=2, n=9)
    sweeps = ClosedFormSweeps(setup)
    ticks: list[tuple[int, int]] = []
    for name in NAMES:
        heldout_errors(F, C, setup, sweeps.fit(name), progress=lambda i, n: ticks.append((i, n)))
    for r in ("lsq-pose", "lsq"):
        heldout_errors(F, C, setup, refined_fit(r, setup, NAMES, RefineContext(), sweeps=sweeps))
    assert sorted(calls) == sorted(NAMES)
    assert ticks == [(i, len(F)) for _ in NAMES for i in range(len(F))]
