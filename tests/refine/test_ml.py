"""The maximum-likelihood refiner: exact recovery, noise scales, covariance against Monte Carlo."""

import numpy as np
import pytest

import handeye
from handeye.calibration.uncertainty import Uncertainty, x_error_twist
from handeye.errors import InvalidArgumentError
from handeye.refine import RefineContext, refine_ml, run_refiner
from handeye.setup import Setup
from handeye.simulation import FlangeNoise, NoiseModel, PnPNoise, random_camera_poses
from handeye.simulation.capture import default_ground_truth, simulate_capture
from handeye.simulation.points import simulate_point_capture

EXACT = 1e-9


def _exact(setup, rng, n=8):
    X, Y = default_ground_truth(setup)
    cap = simulate_capture(random_camera_poses(n, rng), rng, setup, NoiseModel(0, 0, 0, 0))
    return cap, X, Y


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_exact_poses_give_exact_x_and_zero_uncertainty(setup, rng):
    """Exact poses: ML returns the true X and Y and a covariance of (numerically) zero."""
    cap, X, Y = _exact(setup, rng)
    start = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, setup, "park")
    r = refine_ml(cap.T_base_flange, cap.T_cam_target, start.X, start.Y, setup)
    assert np.allclose(r.X, X, atol=1e-8) and np.allclose(r.Y, Y, atol=1e-8)
    u = Uncertainty(r.cov_xy[:6, :6], "ml")
    assert u.trans_mm_95 < 1e-4 and u.rot_deg_95 < 1e-6


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_exact_image_points_give_exact_x(setup, rng):
    """Exact corners and robot: ML on the pixels returns the true X with zero uncertainty."""
    pc = simulate_point_capture(
        random_camera_poses(8, rng), rng, setup, PnPNoise(0.0, robot=FlangeNoise(0.0, 0.0))
    )
    c = pc.capture
    start = handeye.calibrate(c.T_base_flange, c.T_cam_target, setup, "park")
    ctx = RefineContext(pc.object_points, pc.uv, pc.K, pc.dist)
    r = run_refiner("ml", c.T_base_flange, c.T_cam_target, start.X, start.Y, setup, ctx)
    assert np.allclose(r.X, c.X_true, atol=1e-7)
    assert Uncertainty(r.cov_xy[:6, :6], "ml").trans_mm_95 < 1e-3


def test_noise_scales_recovered_within_20_percent():
    """Estimated pixel and robot noise scales lie within 20 % of the simulated ones."""
    rng = np.random.default_rng(12)
    noise = PnPNoise(0.4, robot=FlangeNoise(0.03, 0.3))
    pc = simulate_point_capture(random_camera_poses(30, rng), rng, "eye_in_hand", noise)
    c = pc.capture
    start = handeye.calibrate(c.T_base_flange, c.T_cam_target, "eye_in_hand", "park")
    r = refine_ml(
        c.T_base_flange,
        c.T_cam_target,
        start.X,
        start.Y,
        "eye_in_hand",
        object_points=pc.object_points,
        uv=pc.uv,
        K=pc.K,
        dist=pc.dist,
    )
    v = r.noise.values
    assert r.noise.converged
    assert v["pixel"] == pytest.approx(0.4, rel=0.2)
    assert np.degrees(v["robot_rot"]) == pytest.approx(0.03, rel=0.2)
    assert 1e3 * v["robot_trans"] == pytest.approx(0.3, rel=0.2)


@pytest.mark.slow
@pytest.mark.usefixtures("no_result_checks")  # the start X, Y are calibrate()'s; checks only warn
def test_covariance_matches_monte_carlo_scatter():
    """On one fixed geometry, the predicted sigmas of X match the scatter over noise draws
    within 20 % (fixed noise scales: the covariance's own claim, without the estimation)."""
    rng = np.random.default_rng(7)
    T = random_camera_poses(12, rng)
    noise = NoiseModel(0.05, 0.5, 0.02, 0.2)
    fixed = {
        "cam_rot": np.radians(0.05),
        "cam_trans": 5e-4,
        "robot_rot": np.radians(0.02),
        "robot_trans": 2e-4,
    }
    errs, sig = [], []
    for _ in range(120):
        cap = simulate_capture(T, rng, "eye_in_hand", noise)
        s = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, "eye_in_hand", "park")
        r = refine_ml(cap.T_base_flange, cap.T_cam_target, s.X, s.Y, "eye_in_hand", fixed=fixed)
        errs.append(x_error_twist(r.X, cap.X_true))
        sig.append(np.sqrt(np.diag(r.cov_xy)[:6]))
    scatter = np.sqrt(np.mean(np.array(errs) ** 2, axis=0))
    predicted = np.mean(sig, axis=0)
    assert np.all(np.abs(scatter / predicted - 1) < 0.2), (scatter, predicted)


def test_fixed_scale_is_validated():
    """A fixed noise scale with an unknown name or not positive is refused by name."""
    cap, _, _ = _exact("eye_in_hand", np.random.default_rng(0))
    X, Y = default_ground_truth("eye_in_hand")
    with pytest.raises(InvalidArgumentError, match="fixed noise scale pixel"):
        refine_ml(cap.T_base_flange, cap.T_cam_target, X, Y, fixed={"pixel": 0.2})
    with pytest.raises(InvalidArgumentError, match="robot_rot=0"):
        refine_ml(cap.T_base_flange, cap.T_cam_target, X, Y, fixed={"robot_rot": 0})


@pytest.mark.parametrize("with_points", [False, True])
@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_the_camera_rows_of_a_stack_of_unknowns_are_each_ones_rows(setup, with_points, rng):
    """The finite differences evaluate their steps as one stack: each row of the stack is the
    rows of that step alone, and the Jacobian blocks are those of one step at a time."""
    from handeye.refine.arrowhead import jacobian_blocks
    from handeye.refine.ml import _camera_model, _Points

    cap = simulate_capture(random_camera_poses(6, rng), rng, setup, NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    pts = None
    if with_points:
        P = np.array([[0.02 * i, 0.03 * j, 0.0] for i in range(4) for j in range(3)])
        K = np.array([[800.0, 0, 320], [0, 800.0, 240], [0, 0, 1]])
        Q = rng.normal(320, 50, size=(6 * len(P), 2))
        pts = _Points(np.repeat(np.arange(6), len(P)), np.tile(P, (6, 1)), Q, K, np.zeros(5))
    _, cam_raw = _camera_model(Setup.parse(setup), F, None if with_points else C, cap.X_true,
                               cap.Y_true, pts)  # fmt: skip
    Z = rng.normal(scale=1e-3, size=(5, 12 + 6 * 6))
    stacked = cam_raw(Z)
    for b in range(5):
        np.testing.assert_array_equal(stacked[b], cam_raw(Z[b]))
    z, starts = Z[0], np.arange(6, dtype=np.int64) * (len(stacked[0]) // 6)
    f0 = cam_raw(z)
    one = jacobian_blocks(cam_raw, z, f0, 12, 6, np.ones((6, 6)), starts)
    many = jacobian_blocks(cam_raw, z, f0, 12, 6, np.ones((6, 6)), starts, batched=True)
    np.testing.assert_array_equal(one.Jg, many.Jg)
    np.testing.assert_array_equal(one.Jl, many.Jl)
