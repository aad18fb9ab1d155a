"""handeye.refine: every optimiser lowers the objective from the start, within its budget and
box, deterministically; LM and DLH-GWO-DE recover X on exact data."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handeye.errors import InvalidPoseError
from handeye.geometry.se3 import exp_se3, pose_distance
from handeye.refine import REFINE_OPTIMIZERS, RefineResult, refine_x
from handeye.refine.objectives import vector_from_transform
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.solvers.motions import motions_from_poses
from handeye.solvers.registry import UnknownMethodError

BUDGET = 3000


def _capture(seed, setup="eye_in_hand", noise=None):
    rng = np.random.default_rng(seed)
    return simulate_capture(random_camera_poses(12, rng), rng, setup=setup, noise=noise)


def _start(X_true):
    # A start 0.2 deg and ~2 mm off the truth, like a closed form on noisy data.
    return X_true @ exp_se3(np.array([2e-3, -2e-3, 1e-3, 1e-3, -1e-3, 1.5e-3]))


@pytest.fixture(scope="module")
def noisy():
    cap = _capture(0)
    return cap, _start(cap.X_true)


@pytest.mark.parametrize("optimizer", REFINE_OPTIMIZERS)
def test_every_optimizer_improves_within_budget(noisy, optimizer):
    """Each optimiser returns a valid X with a lower objective than the start, nfev <= budget."""
    cap, X0 = noisy
    r = refine_x(cap.T_base_flange, cap.T_cam_target, X0, optimizer=optimizer, budget=BUDGET)
    assert isinstance(r, RefineResult)
    assert r.nfev <= BUDGET
    assert r.fun < r.fun0
    np.testing.assert_allclose(r.fun, r.e1 + r.e2, rtol=1e-9)
    np.testing.assert_allclose(r.fun0, r.e1_0 + r.e2_0, rtol=1e-12)
    R = r.X[:3, :3]
    np.testing.assert_allclose(R.T @ R, np.eye(3), atol=1e-12)
    assert np.linalg.det(R) > 0
    assert r.history.shape[1] == 2 and r.time_s > 0
    assert np.all(np.diff(r.history[:, 1]) <= 0) and r.history[-1, 1] == r.fun
    assert np.all(np.diff(r.history[:, 0]) > 0) and r.history[-1, 0] <= r.nfev
    if optimizer != "lm":
        x = vector_from_transform(r.X)
        assert np.all(x >= r.lb - 1e-12) and np.all(x <= r.ub + 1e-12)


@pytest.mark.parametrize("optimizer", ["dlh-gwo-de", "igwo"])
def test_deterministic_per_seed(noisy, optimizer):
    """Same seed, same X and history; another seed, another run."""
    cap, X0 = noisy
    a = refine_x(cap.T_base_flange, cap.T_cam_target, X0, optimizer=optimizer, budget=1200, seed=5)
    b = refine_x(cap.T_base_flange, cap.T_cam_target, X0, optimizer=optimizer, budget=1200, seed=5)
    c = refine_x(cap.T_base_flange, cap.T_cam_target, X0, optimizer=optimizer, budget=1200, seed=6)
    np.testing.assert_array_equal(a.X, b.X)
    np.testing.assert_array_equal(a.history, b.history)
    assert not np.array_equal(a.X, c.X)


# LM stops at its default tolerances (errors near 1e-8) on exact data; the metaheuristics stall
# near a 1e-5 objective (measured: DLH-GWO-DE 3e-5 rad from 3e-3 at 12,000 evaluations, 1e-5 at
# 60,000), so their check is a factor of 30 at 30,000 evaluations.
@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
@pytest.mark.parametrize(
    ("optimizer", "budget", "factor", "terms"),
    [("lm", 12000, 1e-4, 1e-6), ("dlh-gwo-de", 30000, 1 / 30, 1e-3)],
)
def test_exact_data_recovers_truth(setup, optimizer, budget, factor, terms):
    """Without noise, refinement from a perturbed start moves X onto the truth."""
    cap = _capture(1, setup, NoiseModel(0.0, 0.0, 0.0, 0.0))
    X0 = _start(cap.X_true)
    a0, d0 = pose_distance(X0, cap.X_true)
    r = refine_x(
        cap.T_base_flange, cap.T_cam_target, X0, setup=setup, optimizer=optimizer, budget=budget
    )
    a, d = pose_distance(r.X, cap.X_true)
    assert a < factor * a0 and d < factor * d0
    assert r.e1 < terms and r.e2 < terms


def test_geodesic_objective_and_weight(noisy):
    """The geodesic weight is RMS(theta) / RMS(dp) at X0; e1, e2 are eq. 7 at the refined X."""
    cap, X0 = noisy
    r = refine_x(cap.T_base_flange, cap.T_cam_target, X0, objective="geodesic", budget=1200)
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, "eye_in_hand", "consecutive")
    A, B = m.A, m.B
    np.testing.assert_array_equal(r.motions.A, A)

    def predicted(X):
        # Â_k = X B_k X^-1, motion by motion.
        return [X @ Bk @ np.linalg.inv(X) for Bk in B]

    # The weight: RMS rotation angle over RMS translation residual at the start X0.
    Ah = predicted(X0)
    theta = [
        Rotation.from_matrix(Ak[:3, :3].T @ Hk[:3, :3]).magnitude()
        for Ak, Hk in zip(A, Ah, strict=True)
    ]
    dp = [np.linalg.norm(Ak[:3, 3] - Hk[:3, 3]) for Ak, Hk in zip(A, Ah, strict=True)]
    w = np.sqrt(np.mean(np.square(theta))) / np.sqrt(np.mean(np.square(dp)))
    assert r.weight == pytest.approx(w, rel=1e-9)
    assert r.fun < r.fun0
    # The reported paper terms (eq. 7, e2 as the norm ratio) at the refined X.
    Ah = predicted(r.X)
    e1 = np.sqrt(
        np.mean([np.sum((Ak[:3, :3] - Hk[:3, :3]) ** 2) for Ak, Hk in zip(A, Ah, strict=True)])
    )
    e2 = np.sqrt(
        np.mean(
            [
                (np.linalg.norm(Ak[:3, 3] - Hk[:3, 3]) / np.linalg.norm(Ak[:3, 3])) ** 2
                for Ak, Hk in zip(A, Ah, strict=True)
            ]
        )
    )
    assert r.e1 == pytest.approx(e1, rel=1e-6) and r.e2 == pytest.approx(e2, rel=1e-6)
    assert refine_x(cap.T_base_flange, cap.T_cam_target, X0, budget=300).weight is None


def test_seed_closed_forms(noisy):
    """Seeding with the closed forms' solutions (clipped into the box) runs and stays in it."""
    cap, X0 = noisy
    r = refine_x(
        cap.T_base_flange, cap.T_cam_target, X0, budget=1200, seed_closed_forms=True, pairs="all"
    )
    assert r.fun <= r.fun0 and len(r.motions) == 66


def test_options_reach_the_optimizer(noisy):
    """Optimiser options pass through (the paper's literal selection rule differs)."""
    cap, X0 = noisy
    a = refine_x(cap.T_base_flange, cap.T_cam_target, X0, budget=1200)
    b = refine_x(cap.T_base_flange, cap.T_cam_target, X0, budget=1200, options={"greedy": False})
    assert not np.array_equal(a.history, b.history)


def test_errors(noisy):
    """Unknown names and malformed poses raise with the argument named."""
    cap, X0 = noisy
    F, C = cap.T_base_flange, cap.T_cam_target
    with pytest.raises(UnknownMethodError, match="optimizer: unknown 'pso'"):
        refine_x(F, C, X0, optimizer="pso")
    with pytest.raises(UnknownMethodError, match="objective: unknown 'l1'"):
        refine_x(F, C, X0, objective="l1")
    with pytest.raises(InvalidPoseError, match=r"X0: expected shape \(4, 4\)"):
        refine_x(F, C, X0[:3])
    with pytest.raises(InvalidPoseError, match="must pair one to one"):
        refine_x(F[:-1], C, X0)
    with pytest.raises(ValueError, match="box: half-widths must be positive"):
        refine_x(F, C, X0, box=(0.0, 0.01))
