"""The refiner registry: every name runs through run_refiner, returns the one result type and
lowers its objective on an exact capture; the image cost says when it does not apply."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.errors import HandEyeError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import exp_se3, transform_points
from handeye.refine import (
    REFINERS,
    NotApplicable,
    RefineContext,
    RefineResult,
    get_refiner,
    refine_x,
    refine_xy,
    run_refiner,
)
from handeye.setup import Setup
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.solvers.registry import UnknownMethodError

K = np.array([[900.0, 0.0, 400.0], [0.0, 900.0, 300.0], [0.0, 0.0, 1.0]])
GRID = np.array([[0.03 * i, 0.03 * j, 0.0] for i in range(7) for j in range(6)])
LSQ = ("lsq", "lsq-pose", "lsq-reproj")
METAHEURISTICS = tuple(n for n in REFINERS if n not in LSQ and n != "ml")


def _exact(setup: Setup):
    rng = np.random.default_rng(11)
    cap = simulate_capture(random_camera_poses(6, rng), rng, setup, NoiseModel(0, 0, 0, 0))
    uv = [project_pinhole(transform_points(C, GRID), K) for C in cap.T_cam_target]
    ctx = RefineContext([GRID] * len(uv), uv, K, np.zeros(5), seed=2)
    # A start 0.2 deg and ~2 mm off the truth, like a closed form on noisy data.
    X0 = cap.X_true @ exp_se3(np.array([2e-3, -2e-3, 1e-3, 1e-3, -1e-3, 1.5e-3]))
    Y0 = cap.Y_true @ exp_se3(np.array([-1e-3, 1e-3, 0.0, 2e-3, 1e-3, -1e-3]))
    return cap, ctx, X0, Y0


@pytest.fixture(scope="module", params=list(Setup))
def exact(request):
    return _exact(request.param)


def test_registry_names():
    """The registry holds the least-squares refiners, ML and every metaheuristic, LM included."""
    assert set(REFINERS) == {
        "lsq",
        "lsq-pose",
        "lsq-reproj",
        "ml",
        "dlh-gwo-de",
        "igwo",
        "gwo",
        "de",
        "lm",
    }
    assert [n for n in REFINERS if REFINERS[n].needs_images] == ["lsq-reproj"]
    assert all(get_refiner(n).name == n for n in REFINERS)


@pytest.mark.parametrize("name", LSQ)
def test_least_squares_refiners(exact, name):
    """Each least-squares refiner returns a RefineResult with X and Y on the truth, fun < fun0."""
    cap, ctx, X0, Y0 = exact
    r = run_refiner(name, cap.T_base_flange, cap.T_cam_target, X0, Y0, cap.setup.value, ctx)
    assert isinstance(r, RefineResult) and r.setup is cap.setup
    assert r.objective == ("pose" if name == "lsq-pose" else "reprojection")
    np.testing.assert_allclose(r.X, cap.X_true, atol=1e-6)
    np.testing.assert_allclose(r.Y, cap.Y_true, atol=1e-6)
    assert r.fun < r.fun0 and r.history.shape == (len(r.history), 2)
    assert r.history[0, 1] == r.fun0 and 0 < r.history[-1, 0] <= r.nfev


@pytest.mark.parametrize("name", METAHEURISTICS)
def test_metaheuristic_refiners(name):
    """Each refiner of X returns a RefineResult, lowers the paper objective, Y its mean."""
    cap, ctx, X0, Y0 = _exact(Setup.EYE_IN_HAND)
    r = run_refiner(name, cap.T_base_flange, cap.T_cam_target, X0, Y0, cap.setup, ctx)
    assert isinstance(r, RefineResult) and r.optimizer == name and r.objective == "paper"
    assert r.fun < r.fun0 and r.nfev <= 60000 and r.history.shape[1] == 2
    assert r.label == "paper objective e1 + e2"
    # The same call as handeye.refine.refine_x with the context's seed, Y the chain's mean.
    direct = refine_x(
        cap.T_base_flange, cap.T_cam_target, X0, setup=cap.setup, optimizer=name, seed=2
    )
    np.testing.assert_array_equal(r.X, direct.X)
    np.testing.assert_array_equal(r.Y, direct.Y)


def test_lsq_follows_the_context(exact):
    """ "lsq" is the pose cost without images and the reprojection cost with them."""
    cap, ctx, X0, Y0 = exact
    F, C = cap.T_base_flange, cap.T_cam_target
    without = run_refiner("lsq", F, C, X0, Y0, cap.setup)
    assert without.objective == "pose" and without.label == "pose RMS (rad, rotation stage)"
    np.testing.assert_array_equal(without.X, refine_xy(F, C, X0, Y0, cap.setup, "pose").X)
    with_images = run_refiner("lsq", F, C, X0, Y0, cap.setup, ctx)
    assert with_images.label == "reprojection RMS (px)"


def test_not_applicable_without_images(exact):
    """The reprojection refiner without image points raises NotApplicable, a HandEyeError."""
    cap, _, X0, Y0 = exact
    with pytest.raises(NotApplicable, match="the reprojection cost needs image points"):
        run_refiner("lsq-reproj", cap.T_base_flange, cap.T_cam_target, X0, Y0, cap.setup)
    assert issubclass(NotApplicable, HandEyeError)


def test_unknown_names_raise(exact):
    """An unknown refiner or setup is named in the error, with the choices."""
    cap, ctx, X0, Y0 = exact
    with pytest.raises(UnknownMethodError, match="refiner: unknown 'pso'; choose one of lsq, "):
        run_refiner("pso", cap.T_base_flange, cap.T_cam_target, X0, Y0, cap.setup, ctx)
    with pytest.raises(ValueError, match="setup: expected one of"):
        run_refiner("lsq", cap.T_base_flange, cap.T_cam_target, X0, Y0, "eye_on_hand", ctx)


def test_context_subset():
    """subset keeps the chosen views' points and the shared intrinsics and seed."""
    ctx = RefineContext(
        [GRID + i for i in range(4)], [GRID[:, :2] * i for i in range(4)], K, None, 9
    )
    sub = ctx.subset(np.array([True, False, True, False]))
    assert len(sub.uv) == 2 and sub.K is K and sub.seed == 9
    np.testing.assert_array_equal(sub.object_points[1], GRID + 2)
    assert RefineContext().subset([0]) == RefineContext() and not RefineContext().has_images
