"""Robust hand-eye (RANSAC / LMedS over view triples), flip repair, unknown-scale solving."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import handeye
from handeye import DegenerateMotionError, HandEyeWarning, InvalidArgumentError
from handeye.geometry.se3 import pose_distance
from handeye.simulation import (
    NoiseModel,
    corrupt_views,
    planar_flip,
    random_camera_poses,
    simulate_capture,
)


def _capture(seed: int, n: int = 19, noise: NoiseModel | None = None):
    rng = np.random.default_rng(seed)
    cap = simulate_capture(random_camera_poses(n, rng), rng, noise=noise or NoiseModel())
    return cap, rng


@pytest.mark.parametrize("mode", ["ransac", "lmeds"])
@pytest.mark.parametrize("kind", ["random", "gross"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_planted_outliers_found_exactly(seed, kind, mode):
    """On a capture with Gaussian noise, the planted outlier views are exactly the outliers."""
    cap, rng = _capture(seed)
    bad = np.sort(rng.choice(19, 5, replace=False))
    F, C, _ = corrupt_views(cap.T_base_flange, cap.T_cam_target, bad, kind, rng)
    res = handeye.calibrate(F, C, method="park", robust=mode, seed=seed)
    assert np.flatnonzero(~res.inliers).tolist() == bad.tolist()
    assert res.robust is not None and res.robust.outliers == bad.tolist()
    ang, dist = pose_distance(res.X, cap.X_true)
    assert dist < 2e-3 and np.degrees(ang) < 0.2
    assert any("outliers: view" in w for w in res.warnings)


def test_flipped_board_poses_repaired():
    """Views whose board pose is the planar mirror are repaired from the second solution."""
    cap, rng = _capture(4)
    bad = np.array([1, 6, 12, 15])
    F, C, alt = corrupt_views(cap.T_base_flange, cap.T_cam_target, bad, "flip", rng)
    res = handeye.calibrate(F, C, method="park", robust="ransac", T_cam_target_alt=alt)
    assert res.inliers.all()
    assert np.flatnonzero(res.robust.flipped).tolist() == bad.tolist()
    clean = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, method="park")
    assert np.allclose(res.X, clean.X, atol=1e-12)
    without = handeye.calibrate(F, C, method="park", robust="ransac")
    assert np.flatnonzero(~without.inliers).tolist() == bad.tolist()


def test_planar_flip_is_an_involution_keeping_position():
    """Flipping twice returns the pose; a flip keeps the position and moves the normal."""
    cap, _ = _capture(5, n=6)
    C = cap.T_cam_target
    F1 = planar_flip(C)
    assert np.allclose(planar_flip(F1), C, atol=1e-12)
    assert np.allclose(F1[:, :3, 3], C[:, :3, 3])
    assert (np.degrees(pose_distance(F1, C)[0]) > 1.0).all()


def test_robust_deterministic_per_seed():
    """The same seed gives the same X and inliers, bit for bit."""
    cap, rng = _capture(6)
    F, C, _ = corrupt_views(cap.T_base_flange, cap.T_cam_target, np.array([3, 9]), "gross", rng)
    a = handeye.calibrate(F, C, method="horaud", robust="ransac", seed=11)
    b = handeye.calibrate(F, C, method="horaud", robust="ransac", seed=11)
    assert np.array_equal(a.X, b.X) and np.array_equal(a.inliers, b.inliers)


def test_robust_keeps_clean_exact_data():
    """On exact data every view is an inlier and X equals the non-robust X."""
    cap, _ = _capture(7, noise=NoiseModel(0.0, 0.0, 0.0, 0.0))
    res = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, robust="ransac")
    assert res.inliers.all()
    assert np.allclose(res.X, cap.X_true, atol=1e-9)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"robust": "always"}, "robust: expected one of"),
        ({"scale": "guess"}, "scale: expected one of"),
        ({"scale": "estimate", "method": "daniilidis"}, "needs a rotation step"),
    ],
)
def test_bad_robust_and_scale_arguments(kwargs, match):
    """Unknown robust / scale modes raise InvalidArgumentError naming the choices."""
    cap, _ = _capture(8, n=8)
    with pytest.raises(InvalidArgumentError, match=match):
        handeye.calibrate(cap.T_base_flange, cap.T_cam_target, **kwargs)


@pytest.mark.filterwarnings("ignore::handeye.HandEyeWarning")
def test_robust_needs_five_views():
    """Robust estimation on four views says it needs five."""
    cap, _ = _capture(9, n=4)
    with pytest.raises(InvalidArgumentError, match="at least 5 views"):
        handeye.calibrate(cap.T_base_flange, cap.T_cam_target, robust="ransac")


@pytest.mark.parametrize("method", ["tsai", "park", "horaud", "andreff"])
@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_unknown_scale_recovered_exactly(method, setup):
    """Camera translations divided by 3.7: scale='estimate' returns 3.7 and the true X."""
    rng = np.random.default_rng(10)
    cap = simulate_capture(
        random_camera_poses(10, rng), rng, setup, noise=NoiseModel(0.0, 0.0, 0.0, 0.0)
    )
    C = cap.T_cam_target.copy()
    C[:, :3, 3] /= 3.7
    res = handeye.calibrate(cap.T_base_flange, C, setup, method, scale="estimate")
    assert abs(res.scale - 3.7) < 1e-9
    assert np.allclose(res.X, cap.X_true, atol=1e-9)
    assert res.spread_mm < 1e-6


def test_scaled_input_warns_without_scale_estimate():
    """Scaled camera translations through a metric solver warn and point to scale='estimate'."""
    cap, _ = _capture(11, n=12)
    C = cap.T_cam_target.copy()
    C[:, :3, 3] *= 0.4
    with pytest.warns(HandEyeWarning, match=r"scaling them by 2\.\d+.*scale='estimate'"):
        handeye.calibrate(cap.T_base_flange, C, method="park")


def test_metric_input_does_not_warn_about_scale():
    """A noisy metric capture raises no scale warning."""
    for seed in range(5):
        cap, _ = _capture(20 + seed)
        with warnings.catch_warnings():
            warnings.simplefilter("error", HandEyeWarning)
            handeye.calibrate(cap.T_base_flange, cap.T_cam_target, method="park")


def test_scale_estimate_rejects_pure_rotation_about_a_point():
    """With no camera translation at all the scale is undetermined: a DegenerateMotionError."""
    cap, _ = _capture(12, n=8, noise=NoiseModel(0.0, 0.0, 0.0, 0.0))
    C = cap.T_cam_target.copy()
    C[:, :3, 3] = 0.0
    with pytest.raises(DegenerateMotionError, match="do not determine translation and scale"):
        handeye.calibrate(cap.T_base_flange, C, method="park", scale="estimate")


def test_hypotheses_scored_in_chunks_give_the_same_answer(monkeypatch):
    """The hypotheses' deviations taken a few poses at a time (bounded memory on large sets)
    give the same X and inliers, bit for bit, as all at once."""
    import handeye.calibration.robust_fit as rf
    from handeye.setup import Setup

    rng = np.random.default_rng(12)
    cap = simulate_capture(random_camera_poses(30, rng), rng, "eye_in_hand", NoiseModel())
    C = cap.T_cam_target.copy()
    C[[4, 17], :3, 3] += 0.04
    runs = []
    for limit in (10**12, 200):
        monkeypatch.setattr(rf, "_DEVIATION_POSES", limit)
        s = rf.solve_robust(cap.T_base_flange, C, Setup.EYE_IN_HAND, "park", "all", "ransac", 0)
        runs.append(s)
    np.testing.assert_array_equal(runs[0].X, runs[1].X)
    np.testing.assert_array_equal(runs[0].report.inliers, runs[1].report.inliers)
    assert not runs[0].report.inliers[[4, 17]].any()
