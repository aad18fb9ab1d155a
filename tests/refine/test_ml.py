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
    """The finite differences (of ml_information) evaluate their steps as one stack: each row
    of the stack is the rows of that step alone, and the Jacobian blocks are those of one step
    at a time."""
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
    _, cam_raw, _ = _camera_model(Setup.parse(setup), F, None if with_points else C,
                                  cap.X_true, cap.Y_true, pts)  # fmt: skip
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


def _model(setup, with_points, distorted, rng, n=6):
    """A random ML problem's model: ``(cam_raw, cam_jac, n)`` with image points (a 4 x 3 grid
    per view, pixels scattered about the image) or measured poses, noisy start poses."""
    from handeye.refine.ml import _camera_model, _Points

    cap = simulate_capture(random_camera_poses(n, rng), rng, setup, NoiseModel(1, 10, 1, 10))
    pts = None
    if with_points:
        P = np.array([[0.02 * i, 0.03 * j, 0.0] for i in range(4) for j in range(3)])
        K = np.array([[800.0, 0.5, 320], [0, 790.0, 240], [0, 0, 1]])
        dist = np.array([-0.2, 0.1, 2e-3, -1e-3, 0.02]) if distorted else np.zeros(5)
        Q = rng.normal(320, 50, size=(n * len(P), 2))
        pts = _Points(np.repeat(np.arange(n), len(P)), np.tile(P, (n, 1)), Q, K, dist)
    C = None if with_points else cap.T_cam_target
    X0 = cap.X_true @ handeye.geometry.exp_se3(rng.normal(scale=0.05, size=6))
    _, cam_raw, cam_jac = _camera_model(Setup.parse(setup), cap.T_base_flange, C, X0,
                                        cap.Y_true, pts)  # fmt: skip
    return cam_raw, cam_jac, n


@pytest.mark.parametrize(
    "with_points, distorted", [(False, False), (True, False), (True, True)],
    ids=["poses", "pixels", "pixels-distorted"],
)  # fmt: skip
@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_camera_rows_jacobian_is_their_derivative(setup, with_points, distorted, rng):
    """The analytic arrowhead blocks equal central differences of the camera rows, at unknowns
    away from zero (where the SO(3) and SE(3) right Jacobians matter): relative 1e-6 of the
    largest entry, where a wrong sign or a missing term is of order 1e-2 or more."""
    cam_raw, cam_jac, n = _model(setup, with_points, distorted, rng)
    z = rng.normal(scale=0.2, size=12 + 6 * n)
    Jg, Jl = cam_jac(z)
    h = 1e-6
    numeric = np.stack(
        [(cam_raw(z + h * e) - cam_raw(z - h * e)) / (2 * h) for e in np.eye(len(z))], axis=1
    )
    per = len(Jg) // n  # rows of one view; view i's local block is its columns 12 + 6 i ...
    local = np.concatenate(
        [numeric[i * per : (i + 1) * per, 12 + 6 * i : 18 + 6 * i] for i in range(n)]
    )
    tol = 1e-6 * np.abs(numeric).max()
    np.testing.assert_allclose(Jg, numeric[:, :12], rtol=0, atol=tol)
    np.testing.assert_allclose(Jl, local, rtol=0, atol=tol)
    other = numeric[:, 12:].copy()  # a view's rows do not depend on another view's unknowns
    for i in range(n):
        other[i * per : (i + 1) * per, 6 * i : 6 * i + 6] = 0.0
    assert np.abs(other).max() == 0.0


@pytest.mark.parametrize("with_points", [False, True])
@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_analytic_jacobian_reaches_the_finite_difference_optimum(setup, with_points, rng):
    """ML with the analytic Jacobian ends where the forward differences it replaced end: X
    within 1e-8 rad / m, the noise scales within 1e-6 relative."""
    import handeye.refine.ml as ml
    from handeye.refine.arrowhead import jacobian_blocks

    pc = simulate_point_capture(
        random_camera_poses(12, rng), rng, setup, PnPNoise(0.3, robot=FlangeNoise(0.02, 0.2))
    )
    c = pc.capture
    start = handeye.calibrate(c.T_base_flange, c.T_cam_target, setup, "park")
    kw = (
        dict(object_points=pc.object_points, uv=pc.uv, K=pc.K, dist=pc.dist) if with_points else {}
    )
    exact = refine_ml(c.T_base_flange, c.T_cam_target, start.X, start.Y, setup, **kw)
    analytic = ml._Problem.jac_fun

    def forward(self, zz, f0):
        blocks = jacobian_blocks(self.cam_fun, zz, f0, 12, self.n, self.w_prior(), self.starts)
        return blocks

    try:
        ml._Problem.jac_fun = forward  # type: ignore[method-assign]
        fd = refine_ml(c.T_base_flange, c.T_cam_target, start.X, start.Y, setup, **kw)
    finally:
        ml._Problem.jac_fun = analytic  # type: ignore[method-assign]
    ang, dist = handeye.geometry.pose_distance(exact.X, fd.X)
    assert ang < 1e-8 and dist < 1e-8
    for g, v in exact.noise.values.items():
        assert v == pytest.approx(fd.noise.values[g], rel=1e-6)
