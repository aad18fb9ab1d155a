"""The closing-deviation noise model: adjoints against finite perturbations, the variance
components recovered from deviations drawn from the model, PnP's covariance against Monte Carlo,
and the robust stage's false alarms on PnP-simulated captures."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest
from scipy.optimize import minimize
from scipy.stats import chi2

import handeye
from handeye.calibration.view_noise import (
    T_DOF,
    _t_consistency,
    closing_deviations,
    fit_view_noise,
    flag_deviations,
    noise_bases,
    robot_adjoints,
    whitened_scores,
)
from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import exp_se3, invert, log_se3, make_transform
from handeye.setup import Setup
from handeye.simulation import (
    FlangeNoise,
    NoiseModel,
    PnPNoise,
    random_camera_poses,
    simulate_capture,
)
from handeye.simulation.points import simulate_point_capture
from handeye.vision.pnp import pose_covariance, project_points


@pytest.mark.parametrize("setup", [Setup.EYE_IN_HAND, Setup.EYE_TO_HAND])
def test_robot_adjoint_moves_the_deviation_as_a_flange_twist_does(setup):
    """A small flange-frame twist on one robot pose moves that view's deviation by the adjoint
    times the twist (to second order), in both setups; the camera twist enters unchanged."""
    rng = np.random.default_rng(0)
    cap = simulate_capture(random_camera_poses(6, rng), rng, setup, NoiseModel(0, 0, 0, 0))
    F, C, X = cap.T_base_flange, cap.T_cam_target, cap.X_true
    H = setup.hand_poses(F)
    Y = mean_transform(H @ X @ C)
    A = robot_adjoints(H, X, C, setup)
    xi = 1e-6 * rng.normal(size=6)
    F2 = F.copy()
    F2[2] = F[2] @ exp_se3(xi)
    moved = closing_deviations(setup.hand_poses(F2), X, C, Y)[2]
    sign = 1.0 if setup is Setup.EYE_IN_HAND else -1.0
    np.testing.assert_allclose(moved, sign * A[2] @ xi, atol=1e-11)
    C2 = C.copy()
    C2[2] = C[2] @ exp_se3(xi)
    np.testing.assert_allclose(closing_deviations(H, X, C2, Y)[2], xi, atol=1e-11)


def test_variance_components_recovered_from_model_draws():
    """Deviations drawn from the model with known scales (400 views): each view's fitted
    covariance within 10 % of the true one (robot translation and the camera's lateral
    translation overlap, as do a camera scale and its distance-scaled twin, so only their sums
    are identified), the robot rotation's scale within 10 %, and the whitened scores follow
    chi-square 6 (mean 6 within 5 %)."""
    rng = np.random.default_rng(1)
    cap = simulate_capture(random_camera_poses(400, rng), rng, noise=NoiseModel(0, 0, 0, 0))
    F, C, X = cap.T_base_flange, cap.T_cam_target, cap.X_true
    names, bases = noise_bases(robot_adjoints(F, X, C, Setup.EYE_IN_HAND), C, None)
    true = np.array([np.radians(0.05), 0.4e-3, np.radians(0.03), 0.2e-3, 0.8e-3, 0.0, 0.0, 0.0])
    S = np.einsum("k,knij->nij", true**2, bases)
    dev = np.einsum("nij,nj->ni", np.linalg.cholesky(S), rng.normal(size=(400, 6)))
    fit = fit_view_noise(dev, names, bases, np.ones(400, dtype=bool), absorbed=0.0)
    rel = np.linalg.norm(fit.covariances() - S, axis=(1, 2)) / np.linalg.norm(S, axis=(1, 2))
    assert np.max(rel) < 0.10, np.max(rel)
    assert fit.sigmas[0] == pytest.approx(true[0], rel=0.10)
    assert np.mean(whitened_scores(dev, fit.covariances())) == pytest.approx(6.0, rel=0.05)


def _neg2_loglik(theta, dev, bases, robust):
    """The noise fit's objective written out: ``sum_i log det Sigma_i + rho(e_i)``."""
    S = np.einsum("k,knij->nij", theta, bases)
    e = np.einsum("ni,ni->n", dev, np.linalg.solve(S, dev[..., None])[..., 0])
    rho = (T_DOF + 6.0) * np.log1p(e / T_DOF) if robust else e
    return float(np.linalg.slogdet(S)[1].sum() + rho.sum())


def _brute_force(dev, bases, robust, rng):
    """The objective's minimum by scipy's L-BFGS-B on log-theta (each variance between 1e-14
    and 1e2 of its component's own least-squares size), the best of 8 starts."""
    Bf = bases.reshape(len(bases), -1)
    size = Bf @ np.einsum("ni,nj->nij", dev, dev).reshape(-1) / np.einsum("kj,kj->k", Bf, Bf)
    lo = np.log(size) - 14 * np.log(10)
    best = None
    for _ in range(8):
        x0 = np.log(size / len(bases)) + rng.normal(0.0, 2.0, len(bases))
        r = minimize(
            lambda x: _neg2_loglik(np.exp(x), dev, bases, robust),
            x0,
            method="L-BFGS-B",
            bounds=[(a, a + 16 * np.log(10)) for a in lo],
            options={"maxiter": 5000, "ftol": 1e-15, "gtol": 1e-9},
        )
        best = r if best is None or r.fun < best.fun else best
    return best


def _model_draws(kind, n, rng):
    """Deviations (n, 6) drawn from the noise model with some scales zero (their maximum
    likelihood lies on the bound), the model's names and bases, and the true scales."""
    if kind == "pnp":
        noise = PnPNoise(0.0, robot=FlangeNoise(0.0, 0.0))
        pc = simulate_point_capture(random_camera_poses(n, rng), rng, "eye_in_hand", noise)
        cap, shapes = pc.capture, pc.pose_covariances()
        true = np.array([0.0, 0.2e-3, 0.3])  # no robot rotation noise
    else:
        cap = simulate_capture(random_camera_poses(n, rng), rng, noise=NoiseModel(0, 0, 0, 0))
        shapes = None
        true = np.array([0.0, 0.1e-3, np.radians(0.03), 0.2e-3, 0.5e-3, 0.0, 0.0, 0.0])
    F, C, X = cap.T_base_flange, cap.T_cam_target, cap.X_true
    names, bases = noise_bases(robot_adjoints(F, X, C, Setup.EYE_IN_HAND), C, shapes)
    S = np.einsum("k,knij->nij", true**2, bases)
    dev = np.einsum("nij,nj->ni", np.linalg.cholesky(S), rng.normal(size=(len(S), 6)))
    return dev, names, bases, true


@pytest.mark.parametrize("robust", [False, True])
@pytest.mark.parametrize(("kind", "n", "seed"), [("pose", 10, 0), ("pose", 19, 1), ("pnp", 12, 0)])
def test_noise_fit_reaches_the_likelihoods_maximum(kind, n, seed, robust):
    """The fitted scales against a brute-force maximisation of the same likelihood (L-BFGS-B
    on log-theta, 8 starts) on deviations drawn from the model with zero scales: the fit's
    objective is not above the brute force's (to its 1e-6 stopping rule), the per-view
    covariances agree (the scales themselves are not all identified: robot translation is
    camera lateral plus depth), and every component the fit leaves on its floor has a
    likelihood that falls as it grows (the optimum is on the bound)."""
    rng = np.random.default_rng(seed)
    dev, names, bases, _ = _model_draws(kind, n, rng)
    fit = fit_view_noise(dev, names, bases, np.ones(len(dev), dtype=bool), 12.0, robust)
    theta = fit.sigmas**2
    f_fit = _neg2_loglik(theta, dev, bases, robust)
    best = _brute_force(dev, bases, robust, rng)
    assert f_fit <= best.fun + 1e-6, (f_fit, best.fun)
    S_fit = np.einsum("k,knij->nij", theta, bases)
    S_brute = np.einsum("k,knij->nij", np.exp(best.x), bases)
    rel = np.linalg.norm(S_fit - S_brute, axis=(1, 2)) / np.linalg.norm(S_brute, axis=(1, 2))
    assert np.max(rel) < 1e-2, np.max(rel)
    # A component's largest share of a view's covariance: 1e-12 on the floor.
    share = np.max(
        theta[:, None] * np.linalg.norm(bases, axis=(2, 3)) / np.linalg.norm(S_fit, axis=(1, 2)),
        axis=1,
    )
    floored = np.flatnonzero(share < 1e-9)
    assert len(floored) > 0  # the bound is exercised
    for k in floored:
        up = theta.copy()
        up[k] *= 1e3
        assert _neg2_loglik(up, dev, bases, robust) > f_fit, names[k]


def test_t_consistency_matches_a_gaussian_sample():
    """The Student-t fit's consistency factor: a robust fit of Gaussian 6-D deviations (isotropic
    single component, 6000 draws) gives the true variance within 3 %."""
    rng = np.random.default_rng(2)
    dev = 1e-3 * rng.normal(size=(6000, 6))
    base = np.broadcast_to(np.eye(6), (1, 6000, 6, 6)).copy()
    fit = fit_view_noise(dev, ("camera pixels",), base, np.ones(6000, dtype=bool), 0.0, True)
    assert fit.inflation * fit.sigmas[0] ** 2 == pytest.approx(1e-6, rel=0.03)
    assert 0.7 < _t_consistency() < 0.9


def test_pose_covariance_against_monte_carlo():
    """PnP's predicted covariance (one pixel) scaled by the corner noise matches the scatter of
    200 noisy solves to 20 % on every axis (target frame, right perturbation)."""
    rng = np.random.default_rng(3)
    pc = simulate_point_capture(random_camera_poses(1, rng), rng, "eye_in_hand", PnPNoise(0.0))
    T, P = pc.capture.T_cam_target[0], pc.object_points[0]
    uv = project_points(T, P, pc.K, pc.dist)
    twists = []
    for _ in range(200):
        q = uv + rng.normal(0, 0.5, uv.shape)
        _, r, t = cv2.solvePnP(P, q, pc.K, pc.dist, flags=cv2.SOLVEPNP_IPPE)
        r, t = cv2.solvePnPRefineLM(P, q, pc.K, pc.dist, r, t)
        est = make_transform(cv2.Rodrigues(r)[0], t.ravel())
        twists.append(log_se3(invert(T) @ est))
    mc = np.cov(np.array(twists).T)
    pred = 0.25 * pose_covariance(T, P, pc.K, pc.dist)
    np.testing.assert_allclose(np.sqrt(np.diag(mc)), np.sqrt(np.diag(pred)), rtol=0.2)


def test_flags_name_a_view_out_by_ten_of_its_own_sigma_and_no_other():
    """A view shifted by 10 of its own standard deviations is flagged and no clean view is, on
    a 19-view capture; fewer than 5 views are not judged."""
    rng = np.random.default_rng(4)
    cap = simulate_capture(random_camera_poses(19, rng), rng, noise=NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", handeye.HandEyeWarning)
        X = handeye.calibrate(F, C).X
    assert flag_deviations(F, X, C, Setup.EYE_IN_HAND).reasons() == {}
    F2 = F.copy()
    F2[7] = exp_se3([0, 0, 0, 0.004, 0, 0]) @ F[7]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", handeye.HandEyeWarning)
        X2 = handeye.calibrate(F2, C).X
    flags = flag_deviations(F2, X2, C, Setup.EYE_IN_HAND)
    assert list(flags.reasons()) == [7]
    assert "translation deviation" in flags.reasons()[7][0]
    assert flag_deviations(F[:4], X, C[:4], Setup.EYE_IN_HAND).why_not is not None


def test_robust_stage_keeps_every_good_view_of_pnp_captures():
    """With PnP's covariances, RANSAC keeps every view of 8 clean PnP-simulated 19-view captures
    (its false-alarm rate is 0.1 % per view under the model; the benchmark measures 0-0.35 %)."""
    left = 0
    for seed in range(8):
        rng = np.random.default_rng(1000 + seed)
        noise = PnPNoise(0.2, robot=FlangeNoise(0.01, 0.1))
        pc = simulate_point_capture(random_camera_poses(19, rng), rng, "eye_in_hand", noise)
        c = pc.capture
        cov = pc.pose_covariances()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", handeye.HandEyeWarning)
            r = handeye.calibrate(
                c.T_base_flange, c.T_cam_target, robust="ransac", seed=seed, cov_cam_target=cov
            )
        left += int((~r.inliers).sum())
        assert r.robust is not None and r.robust.threshold == pytest.approx(chi2.ppf(0.999, 6))
    assert left == 0


def test_cov_cam_target_is_checked():
    """A covariance stack of the wrong shape or not positive definite: one-line errors."""
    rng = np.random.default_rng(5)
    cap = simulate_capture(random_camera_poses(6, rng), rng)
    F, C = cap.T_base_flange, cap.T_cam_target
    with pytest.raises(
        handeye.InvalidArgumentError, match=r"cov_cam_target: expected shape \(6, 6, 6\)"
    ):
        handeye.calibrate(F, C, cov_cam_target=np.zeros((5, 6, 6)))
    with pytest.raises(handeye.InvalidArgumentError, match="positive-definite"):
        handeye.calibrate(F, C, cov_cam_target=np.zeros((6, 6, 6)))


def test_flags_hold_a_family_wise_rate_over_the_views():
    """On clean captures of many views, some view is flagged in at most about SUSPECT_ALPHA of
    the captures (Holm over the views), where a per-view rate would flag most captures of 40
    views; a gross error is still found."""
    from handeye.calibration.view_noise import SUSPECT_ALPHA
    from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

    flagged = 0
    for seed in range(40):
        rng = np.random.default_rng(seed)
        cap = simulate_capture(random_camera_poses(40, rng), rng, noise=NoiseModel())
        r = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, "eye_in_hand", "park")
        f = flag_deviations(cap.T_base_flange, r.X, cap.T_cam_target, Setup.EYE_IN_HAND)
        flagged += bool(f.reasons())
        assert f.levels.min() == pytest.approx(SUSPECT_ALPHA / 40)
    assert flagged <= 3  # 40 captures at a 1 % family-wise rate: 3 or more has p = 0.008
    F = cap.T_base_flange.copy()
    F[7] = F[7] @ exp_se3(np.array([0.0, 0.0, 0.02, 0.004, 0.0, 0.0]))
    r = handeye.calibrate(F, cap.T_cam_target, "eye_in_hand", "park")
    assert list(flag_deviations(F, r.X, cap.T_cam_target, Setup.EYE_IN_HAND).reasons()) == [7]


def test_noise_from_scales_gives_the_models_covariance():
    """Given scales (an ML fit's): robot noise through the view's adjoint plus the PnP shape
    times the pixel variance; no inflation."""
    from handeye.calibration.view_noise import noise_from_scales, robot_adjoints

    rng = np.random.default_rng(1)
    cap = simulate_capture(random_camera_poses(6, rng), rng, noise=NoiseModel(0, 0, 0, 0))
    F, C, X = cap.T_base_flange, cap.T_cam_target, cap.X_true
    shape = np.broadcast_to(np.eye(6) * 1e-6, (6, 6, 6)).copy()
    scales = {"robot_rot": 1e-4, "robot_trans": 2e-4, "pixel": 0.3}
    n = noise_from_scales(F, X, C, Setup.EYE_IN_HAND, shape, scales)
    A = robot_adjoints(F, X, C, Setup.EYE_IN_HAND)
    D = np.diag([1e-8] * 3 + [4e-8] * 3)
    expect = A @ D @ np.swapaxes(A, 1, 2) + 0.09 * shape
    np.testing.assert_allclose(n.covariances(), expect, rtol=1e-12, atol=1e-20)
    assert n.inflation == 1.0
