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
