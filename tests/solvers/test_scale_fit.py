"""The common-factor fit of the camera translations, and Andreff's and Li's use of it."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest

import handeye
from handeye.planning import plan_star
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.solvers.motions import motions_from_poses
from handeye.solvers.scale_fit import SCALE_MOMENTS, fit_scale, looks_scaled
from handeye.solvers.stacked import Moments

EXACT = NoiseModel(0.0, 0.0, 0.0, 0.0)


def _scaled(cap, factor):
    C = cap.T_cam_target.copy()
    C[:, :3, 3] /= factor
    return C


def _messages(fn):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn()
    return out, [str(w.message) for w in caught]


def test_fit_scale_recovers_the_factor_per_set():
    """Exact motions with camera translations over 2.5: s = 2.5 with zero residual, and a
    stack of sets gives each set's single-set answer."""
    rng = np.random.default_rng(3)
    cap = simulate_capture(random_camera_poses(8, rng), rng, noise=EXACT)
    m = motions_from_poses(cap.T_base_flange, _scaled(cap, 2.5), "eye_in_hand", "all")
    s, res, ok = fit_scale(m, cap.X_true[:3, :3])
    assert ok[0] and abs(s[0] - 2.5) < 1e-9 and res[0, 1] < 1e-12 * res[0, 0]
    assert looks_scaled(s, res)[0]
    one = Moments.of(m.stacked, SCALE_MOMENTS)
    two = Moments.concatenate([one, one])
    s2, res2, _ = fit_scale(two, np.stack([cap.X_true[:3, :3]] * 2))
    np.testing.assert_allclose(s2, [s[0], s[0]], rtol=1e-12)
    np.testing.assert_allclose(res2, np.vstack([res, res]), rtol=1e-9, atol=1e-15)


def test_andreff_on_scaled_input_keeps_the_joint_solution_like_opencv():
    """Scaled camera translations: Andreff's block absorbs the factor, so the joint solve is kept
    (no two-step repair) and equals OpenCV's Andreff on the same input; the scale warning
    remains."""
    rng = np.random.default_rng(4)
    cap = simulate_capture(random_camera_poses(12, rng), rng)
    C = _scaled(cap, 3.0)
    F = cap.T_base_flange
    res, msgs = _messages(lambda: handeye.calibrate(F, C, method="andreff"))
    assert not [t for t in msgs if "joint linear system" in t]
    assert [t for t in msgs if "after scaling them by" in t]
    assert np.linalg.norm(res.X[:3, 3] - cap.X_true[:3, 3]) < 0.02
    args = (F[:, :3, :3], F[:, :3, 3], C[:, :3, :3], C[:, :3, 3])
    (R, t), msgs = _messages(lambda: handeye.calibrate_hand_eye(*args, method="andreff"))
    assert not [t for t in msgs if "joint linear system" in t]
    R_cv, t_cv = cv2.calibrateHandEye(*args, method=cv2.CALIB_HAND_EYE_ANDREFF)
    np.testing.assert_allclose(t, t_cv, atol=1e-9)
    np.testing.assert_allclose(R, R_cv, atol=1e-9)


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
@pytest.mark.parametrize("factor", [3.7, 0.25])
def test_li_on_exact_scaled_input_is_exact(setup, factor):
    """Li's joint system absorbs a common factor of the camera translations in both blocks: X and
    Y exact after rescaling, without the two-step repair."""
    rng = np.random.default_rng(5)
    cap = simulate_capture(random_camera_poses(10, rng), rng, setup, noise=EXACT)
    res, msgs = _messages(
        lambda: handeye.calibrate(cap.T_base_flange, _scaled(cap, factor), setup, "li")
    )
    assert not [t for t in msgs if "joint linear system" in t]
    np.testing.assert_allclose(res.X, cap.X_true, atol=1e-9)
    np.testing.assert_allclose(res.Y, cap.Y_true, atol=1e-9)


@pytest.mark.parametrize("seed", range(3))
def test_noisy_star_is_repaired_and_not_taken_for_scaled_input(seed):
    """On a noisy star plan (every camera motion about the board centre) no factor is
    determined: Andreff and Li repair in two steps, and no solver warns about the scale."""
    rng = np.random.default_rng(seed)
    cap = simulate_capture(plan_star(10, 0.06, 0.38), rng, "eye_in_hand", NoiseModel())
    for method in ("park", "andreff", "li"):
        res, msgs = _messages(
            lambda m=method: handeye.calibrate(cap.T_base_flange, cap.T_cam_target, method=m)
        )
        assert not [t for t in msgs if "after scaling them by" in t]
        assert bool([t for t in msgs if "joint linear system" in t]) == (method != "park")
        assert np.linalg.norm(res.X[:3, 3] - cap.X_true[:3, 3]) < 0.02


@pytest.mark.parametrize("pairs", ["all", "consecutive"])
def test_the_jackknife_equals_refitting_without_each_view(pairs):
    """scale_jackknife's folds (the set's moments minus each view's motions) give the standard
    error of refitting s on the motions that leave each view out, to rounding."""
    from handeye.solvers.unknown_scale import scale_jackknife

    rng = np.random.default_rng(6)
    cap = simulate_capture(random_camera_poses(9, rng), rng, noise=NoiseModel())
    m = motions_from_poses(cap.T_base_flange, _scaled(cap, 1.3), "eye_in_hand", pairs)
    R = cap.X_true[:3, :3]
    s = np.array([fit_scale(m.subset((m.pairs != v).all(axis=1)), R)[0][0] for v in range(9)])
    ok = np.isfinite(s)
    expected = np.sqrt((ok.sum() - 1) / ok.sum() * np.sum((s[ok] - s[ok].mean()) ** 2))
    sigma, k = scale_jackknife(m, R)
    assert k == ok.sum() >= 7
    assert sigma == pytest.approx(expected, rel=1e-9)


def test_an_exact_size_is_never_flagged_and_the_jackknife_is_calibrated():
    """Metric camera translations (an exact target size), 200 captures of 4 to 20 views with
    pose noise: scale_mismatch never fires; the factor's z-score against its jackknife standard
    error has a standard deviation near 1 (0.7 to 1.4), so the statistical limit means what
    its rate says."""
    from handeye.solvers.unknown_scale import scale_jackknife, scale_mismatch

    rng = np.random.default_rng(8)
    z = []
    for i in range(200):
        n = 4 + i % 17
        cap = simulate_capture(random_camera_poses(n, rng), rng, noise=NoiseModel())
        m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, "eye_in_hand", "all")
        assert scale_mismatch(m, cap.X_true) is None
        s = fit_scale(m, cap.X_true[:3, :3])[0][0]
        sigma, _ = scale_jackknife(m, cap.X_true[:3, :3])
        z.append((s - 1.0) / sigma)
    assert 0.7 < np.std(z) < 1.4


def test_a_factor_the_motions_fix_poorly_is_not_flagged():
    """Camera translations 7 % long on 4 views: the fit's own uncertainty (s = 1.068 +- 0.018,
    k = 4 folds) puts the limit at t(1 - alpha / 2, 3) sigma = 11 %, so the factor is not
    flagged although it is over the 5 % floor; 12 views of the same error are."""
    from handeye.solvers.unknown_scale import SCALE_ALPHA, scale_jackknife, scale_mismatch
    from handeye.stats import t_ppf

    found = []
    for n, seed in ((4, 0), (12, 0)):
        rng = np.random.default_rng(seed)
        cap = simulate_capture(random_camera_poses(n, rng), rng, noise=NoiseModel())
        m = motions_from_poses(cap.T_base_flange, _scaled(cap, 1.07), "eye_in_hand", "all")
        s, res, _ = fit_scale(m, cap.X_true[:3, :3])
        assert looks_scaled(s, res)[0]  # the practical conditions hold in both
        sigma, k = scale_jackknife(m, cap.X_true[:3, :3])
        limit = t_ppf(1 - SCALE_ALPHA / 2, k - 1) * sigma
        found.append((scale_mismatch(m, cap.X_true), abs(s[0] - 1), limit))
    (weak, dev4, limit4), (strong, dev12, limit12) = found
    assert weak is None and dev4 < limit4
    assert strong is not None and strong.limit == pytest.approx(max(0.05, limit12))
    assert "+-" in strong.describe()
