"""Joint refinement of X and Y: exact data stays exact, noisy data improves its own cost."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.calibration import calibrate
from handeye.calibration.evaluation import spread_mm_deg
from handeye.errors import HandEyeError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import exp_se3, pose_distance, transform_points
from handeye.refine import RefineResult, refine_xy
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

K = np.array([[900.0, 0.0, 400.0], [0.0, 900.0, 300.0], [0.0, 0.0, 1.0]])
GRID = np.array([[0.03 * i, 0.03 * j, 0.0] for i in range(7) for j in range(6)])


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_reprojection_recovers_truth_from_perturbed_start(rng, setup):
    """Exact image points: from a start 1 deg / 5 mm off, the truth is recovered (1e-6)."""
    cap = simulate_capture(random_camera_poses(8, rng), rng, setup, NoiseModel(0, 0, 0, 0))
    uv = [project_pinhole(transform_points(C, GRID), K) for C in cap.T_cam_target]
    X0 = cap.X_true @ exp_se3(np.r_[0.01, -0.01, 0.01, 0.005, -0.003, 0.002])
    Y0 = cap.Y_true @ exp_se3(np.r_[-0.01, 0.01, 0.0, 0.002, 0.004, -0.005])
    r = refine_xy(
        cap.T_base_flange, cap.T_cam_target, X0, Y0, setup, object_points=[GRID] * 8, uv=uv, K=K
    )
    assert isinstance(r, RefineResult) and r.objective == "reprojection"
    ang, dist = pose_distance(r.X, cap.X_true)
    assert ang < 1e-6 and dist < 1e-6 and r.fun < 1e-6 < r.fun0
    assert np.all(np.diff(r.history[:, 1]) < 0) and r.history[-1, 0] <= r.nfev


def test_pose_cost_spread_not_above_start(rng):
    """Noisy poses: the pose refinement's spread is at or below the closed form's, both parts."""
    cap = simulate_capture(random_camera_poses(15, rng), rng, "eye_in_hand", NoiseModel())
    res = calibrate(cap.T_base_flange, cap.T_cam_target, "eye_in_hand", "tsai")
    r = refine_xy(cap.T_base_flange, cap.T_cam_target, res.X, res.Y, "eye_in_hand", "pose")
    mm, deg = spread_mm_deg(cap.T_base_flange, cap.T_cam_target, r.X, "eye_in_hand")
    assert mm <= res.spread_mm + 1e-9
    assert deg <= res.spread_deg + 1e-6
    assert r.fun <= r.fun0 and r.history[0, 1] == r.fun0


def test_reprojection_needs_points(rng):
    """The reprojection cost without image points raises, naming what is missing."""
    cap = simulate_capture(random_camera_poses(5, rng), rng, "eye_in_hand", NoiseModel())
    with pytest.raises(HandEyeError, match="needs object_points, uv and K"):
        refine_xy(cap.T_base_flange, cap.T_cam_target, np.eye(4), np.eye(4))
    with pytest.raises(HandEyeError, match="cost: expected"):
        refine_xy(cap.T_base_flange, cap.T_cam_target, np.eye(4), np.eye(4), cost="magic")


@pytest.mark.parametrize("seed", range(4))
def test_pose_cost_jacobian_is_the_residuals_derivative(seed):
    """The rotation stage's analytic Jacobian equals central differences of its residuals, at
    the start and away from it (large residuals and steps, where J_r and J_r^-1 matter)."""
    from handeye.refine.bundle import _rotation_residuals

    def central(f, z, h=1e-6):
        cols = [(f(z + h * e) - f(z - h * e)) / (2 * h) for e in np.eye(len(z))]
        return np.stack(cols, axis=1)

    rng = np.random.default_rng(seed)
    cap = simulate_capture(
        random_camera_poses(9, rng), rng, "eye_in_hand", NoiseModel(2, 20, 2, 20)
    )
    H, C = cap.T_base_flange, cap.T_cam_target
    residuals, jacobian = _rotation_residuals(H, C, cap.X_true[:3, :3], cap.Y_true[:3, :3])
    for z in (np.zeros(6), rng.normal(scale=0.3, size=6), rng.normal(scale=1e-7, size=6)):
        numeric = central(residuals, z)
        np.testing.assert_allclose(jacobian(z), numeric, atol=1e-7)


@pytest.mark.parametrize("loss", ["linear", "huber"])
def test_pose_cost_with_the_analytic_jacobian_reaches_the_finite_difference_optimum(rng, loss):
    """The pose refinement with its Jacobian ends where finite differences end (to the solver's
    tolerance), in fewer residual evaluations."""
    import handeye.refine.bundle as bundle

    cap = simulate_capture(random_camera_poses(20, rng), rng, "eye_in_hand", NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    res = calibrate(F, C, "eye_in_hand", "tsai")
    exact = refine_xy(F, C, res.X, res.Y, "eye_in_hand", "pose", loss=loss)
    real = bundle._rotation_residuals
    try:
        bundle._rotation_residuals = lambda *a: (real(*a)[0], "2-point")  # type: ignore[assignment]
        fd = refine_xy(F, C, res.X, res.Y, "eye_in_hand", "pose", loss=loss)
    finally:
        bundle._rotation_residuals = real
    ang, dist = pose_distance(exact.X, fd.X)
    assert ang < 1e-8 and dist < 1e-8
    assert exact.nfev < fd.nfev


def _reprojection_problem(setup, rng, distorted):
    """Noisy poses and pixels of an 8-view capture, a start off the truth, and the pixels' K
    and distortion: the arguments of _reprojection_residuals and refine_xy."""
    cap = simulate_capture(random_camera_poses(8, rng), rng, setup, NoiseModel())
    dist = np.array([-0.2, 0.1, 2e-3, -1e-3, 0.02]) if distorted else None
    uv = [
        project_pinhole(transform_points(C, GRID), K, dist) + rng.normal(scale=0.3, size=(42, 2))
        for C in cap.T_cam_target
    ]
    X0 = cap.X_true @ exp_se3(np.r_[0.01, -0.01, 0.01, 0.005, -0.003, 0.002])
    Y0 = cap.Y_true @ exp_se3(np.r_[-0.01, 0.01, 0.0, 0.002, 0.004, -0.005])
    return cap, X0, Y0, uv, dist


@pytest.mark.parametrize("distorted", [False, True])
@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_reprojection_jacobian_is_the_residuals_derivative(rng, setup, distorted):
    """The pixels' analytic Jacobian equals central differences of the residuals, at the start
    and at twists of 0.3 rad (where the SE(3) right Jacobians matter): relative 1e-6 of the
    largest entry."""
    from handeye.refine.bundle import _reprojection_residuals

    cap, X0, Y0, uv, dist = _reprojection_problem(setup, rng, distorted)
    H = cap.T_base_flange if setup == "eye_in_hand" else np.linalg.inv(cap.T_base_flange)
    residuals, jacobian = _reprojection_residuals(H, X0, Y0, [GRID] * 8, uv, K, dist)
    h = 1e-6
    for z in (np.zeros(12), rng.normal(scale=0.3 / np.sqrt(3), size=12)):
        numeric = np.stack(
            [(residuals(z + h * e) - residuals(z - h * e)) / (2 * h) for e in np.eye(12)], axis=1
        )
        np.testing.assert_allclose(jacobian(z), numeric, rtol=0, atol=1e-6 * np.abs(numeric).max())


@pytest.mark.parametrize("loss", ["linear", "huber"])
@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_reprojection_with_the_analytic_jacobian_reaches_the_finite_difference_optimum(
    rng, setup, loss
):
    """The reprojection refinement with its Jacobian ends where finite differences end (to
    the solver's tolerance, 1e-8 rad / m), in fewer residual evaluations."""
    import handeye.refine.bundle as bundle

    cap, X0, Y0, uv, dist = _reprojection_problem(setup, rng, True)
    F, C = cap.T_base_flange, cap.T_cam_target
    kw = dict(object_points=[GRID] * 8, uv=uv, K=K, dist=dist, loss=loss)
    exact = refine_xy(F, C, X0, Y0, setup, **kw)
    real = bundle._reprojection_residuals
    try:
        bundle._reprojection_residuals = lambda *a: (real(*a)[0], "2-point")  # type: ignore[assignment]
        fd = refine_xy(F, C, X0, Y0, setup, **kw)
    finally:
        bundle._reprojection_residuals = real
    ang, d = pose_distance(exact.X, fd.X)
    assert ang < 1e-8 and d < 1e-8
    assert exact.nfev < fd.nfev
