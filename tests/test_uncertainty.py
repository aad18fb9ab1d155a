"""X's uncertainty: sigmas and 95 % bounds from a covariance, the bootstrap over views."""

import warnings

import numpy as np
import pytest

import handeye
from handeye.calibration.uncertainty import PARAMETRISATION, Uncertainty, x_error_twist
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture


def test_sigmas_and_bounds_of_an_isotropic_covariance():
    """sigma per axis is sqrt(diag) in deg and mm; the 95 % bound of an isotropic 3-D Gaussian's
    norm is sigma * sqrt(chi2_3(0.95)) = 2.7955 sigma."""
    s_rot, s_t = np.radians(0.1), 2e-3
    u = Uncertainty(np.diag([s_rot**2] * 3 + [s_t**2] * 3), "ml")
    np.testing.assert_allclose(u.sigma_rot_deg, 0.1)
    np.testing.assert_allclose(u.sigma_trans_mm, 2.0)
    assert u.rot_deg_95 == pytest.approx(0.1 * 2.7955, rel=0.01)
    assert u.trans_mm_95 == pytest.approx(2.0 * 2.7955, rel=0.01)
    d = u.to_dict()
    assert d["parametrisation"] == PARAMETRISATION and np.shape(d["cov_X"]) == (6, 6)
    assert set(d) >= {"sigma_trans_mm", "sigma_rot_deg", "trans_mm_95", "rot_deg_95"}


def test_error_twist_inverts_the_parametrisation():
    """x_error_twist recovers [omega, dt] of X = (R_hat expm(omega), t_hat + dt)."""
    from handeye.geometry import make_transform, matrix_from_rotvec

    X_hat = make_transform(matrix_from_rotvec([0.3, -0.2, 1.0]), [0.1, 0.2, 0.3])
    e = np.array([1e-3, -2e-3, 5e-4, 1e-3, 0.0, -3e-3])
    X = make_transform(X_hat[:3, :3] @ matrix_from_rotvec(e[:3]), X_hat[:3, 3] + e[3:])
    np.testing.assert_allclose(x_error_twist(X_hat, X), e, atol=1e-12)


def test_bootstrap_on_exact_data_is_zero_and_on_noise_matches_scatter():
    """Exact data: bootstrap covariance zero; noisy data: the bootstrap sigma of Park's
    translation is within a factor 2 of its scatter over noise draws (a resampling estimate,
    coarser than the ML covariance)."""
    rng = np.random.default_rng(3)
    T = random_camera_poses(15, rng)
    exact = simulate_capture(T, rng, noise=NoiseModel(0, 0, 0, 0))
    r = handeye.calibrate(exact.T_base_flange, exact.T_cam_target, bootstrap=20, seed=rng)
    assert r.uncertainty.trans_mm_95 < 1e-6 and r.uncertainty.n_samples == 20
    errs, sig = [], []
    for _ in range(30):
        cap = simulate_capture(T, rng)
        res = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, bootstrap=40, seed=rng)
        errs.append(x_error_twist(res.X, cap.X_true)[3:])
        sig.append(res.uncertainty.sigma_trans_mm / 1e3)
    ratio = np.sqrt(np.mean(np.array(errs) ** 2, axis=0)) / np.mean(sig, axis=0)
    assert np.all((ratio > 0.5) & (ratio < 2.0)), ratio


def test_bootstrap_is_seeded_by_seed_and_rng_is_deprecated():
    """calibrate(bootstrap=B) draws its resamples from ``seed`` (the same seed, the same
    covariance); the old ``rng`` still works for one release, with a DeprecationWarning, and
    gives the covariance its generator gives."""
    rng = np.random.default_rng(0)
    cap = simulate_capture(random_camera_poses(8, rng), rng)
    F, C = cap.T_base_flange, cap.T_cam_target
    a = handeye.calibrate(F, C, bootstrap=20, seed=7).uncertainty
    b = handeye.calibrate(F, C, bootstrap=20, seed=7).uncertainty
    c = handeye.calibrate(F, C, bootstrap=20, seed=np.random.default_rng(7)).uncertainty
    np.testing.assert_array_equal(a.cov_X, b.cov_X)
    np.testing.assert_array_equal(a.cov_X, c.cov_X)
    with pytest.warns(DeprecationWarning, match="rng=.*deprecated.*seed="):
        d = handeye.calibrate(F, C, bootstrap=20, rng=np.random.default_rng(7)).uncertainty
    np.testing.assert_array_equal(a.cov_X, d.cov_X)


@pytest.mark.parametrize("method", ["park", "li"])
def test_batched_bootstrap_equals_the_loop_over_single_solves(method):
    """bootstrap_batch with solve_batch (repeats allowed) gives the covariance of the loop
    over calibrate() on each resample, to the last bit."""
    from handeye.calibration.uncertainty import bootstrap_batch, bootstrap_uncertainty
    from handeye.solvers import solve_batch

    rng = np.random.default_rng(4)
    c = simulate_capture(random_camera_poses(9, rng), rng, "eye_in_hand", NoiseModel(*[0.1] * 4))
    F, C = c.T_base_flange, c.T_cam_target
    X = handeye.calibrate(F, C, "eye_in_hand", method).X

    def one(idx):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", handeye.HandEyeWarning)  # Li's repair note
            return handeye.calibrate(F[idx], C[idx], "eye_in_hand", method).X

    def many(idx):
        return solve_batch(method, F, C, idx, "eye_in_hand", distinct=False).X

    loop = bootstrap_uncertainty(one, X, 9, np.random.default_rng(1), 30)
    batch = bootstrap_batch(many, X, 9, np.random.default_rng(1), 30)
    assert batch.n_samples == loop.n_samples == 30
    np.testing.assert_array_equal(batch.cov_X, loop.cov_X)
