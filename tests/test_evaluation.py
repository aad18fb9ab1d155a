"""Held-out evaluation: exact data, a hand-made fold, the four-view minimum, the spread."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.calibration import calibrate
from handeye.calibration.evaluation import (
    closed_form_fit,
    heldout_errors,
    predict_cam_target,
    reprojection_residuals,
    spread_mm_deg,
)
from handeye.errors import HandEyeError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import invert, pose_distance, transform_points
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

K = np.array([[900.0, 0.0, 400.0], [0.0, 910.0, 300.0], [0.0, 0.0, 1.0]])
GRID = np.array([[0.02 * i, 0.02 * j, 0.0] for i in range(6) for j in range(5)])
NO_NOISE = NoiseModel(0.0, 0.0, 0.0, 0.0)


def _capture(rng, setup, noise, n=10):
    return simulate_capture(random_camera_poses(n, rng), rng, setup, noise)


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_prediction_exact_on_noise_free_data(rng, setup):
    """With the true X and Y the chain predicts every board pose exactly."""
    cap = _capture(rng, setup, NO_NOISE)
    C = predict_cam_target(cap.T_base_flange, cap.X_true, cap.Y_true, setup)
    ang, dist = pose_distance(C, cap.T_cam_target)
    assert ang.max() < 1e-9 and dist.max() < 1e-9


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_heldout_zero_on_exact_data(rng, setup):
    """Noise-free data: every held-out view is predicted to 1e-6 px and 1e-6 mm."""
    cap = _capture(rng, setup, NO_NOISE)
    uv = [project_pinhole(transform_points(C, GRID), K) for C in cap.T_cam_target]
    h = heldout_errors(
        cap.T_base_flange,
        cap.T_cam_target,
        setup,
        closed_form_fit("park", setup),
        object_points=[GRID] * len(uv),
        uv=uv,
        K=K,
    )
    assert h.pooled_rmse_px < 1e-6 and h.trans_rms_mm < 1e-6 and h.rot_rms_deg < 1e-6
    assert h.failed == []


def test_heldout_matches_a_hand_made_fold(rng):
    """Noisy data: view 3's held-out figures equal calibrating on the other views by hand."""
    setup = "eye_in_hand"
    cap = _capture(rng, setup, NoiseModel(), n=12)
    uv = [
        project_pinhole(transform_points(C, GRID), K) + rng.normal(0, 0.3, (len(GRID), 2))
        for C in cap.T_cam_target
    ]
    h = heldout_errors(
        cap.T_base_flange,
        cap.T_cam_target,
        setup,
        closed_form_fit("tsai", setup),
        object_points=[GRID] * 12,
        uv=uv,
        K=K,
    )
    keep = np.arange(12) != 3
    res = calibrate(cap.T_base_flange[keep], cap.T_cam_target[keep], setup, "tsai")
    C3 = invert(cap.T_base_flange[3] @ res.X) @ res.Y
    ang, dist = pose_distance(C3, cap.T_cam_target[3])
    r = reprojection_residuals([C3], [GRID], [uv[3]], K, None)[0]
    assert h.rot_err_deg[3] == pytest.approx(np.degrees(ang), rel=1e-12)
    assert h.trans_err_mm[3] == pytest.approx(1e3 * dist, rel=1e-12)
    assert h.rmse_px[3] == pytest.approx(np.sqrt(np.mean(np.sum(r**2, 1))), rel=1e-12)
    pooled = np.sqrt(np.mean(np.concatenate([h.rmse_px**2])))  # equal point counts per view
    assert h.pooled_rmse_px == pytest.approx(pooled, rel=1e-12)
    assert h.pooled_rmse_px > 0.3


def test_heldout_needs_four_views(rng):
    """Three views cannot be held out one at a time: a clear error."""
    cap = _capture(rng, "eye_in_hand", NO_NOISE, n=3)
    with pytest.raises(HandEyeError, match="at least 4 views"):
        heldout_errors(
            cap.T_base_flange,
            cap.T_cam_target,
            "eye_in_hand",
            closed_form_fit("park", "eye_in_hand"),
        )


def test_spread_is_calibrations_spread(rng):
    """spread_mm_deg reports handeye.calibrate's own spread figures."""
    cap = _capture(rng, "eye_to_hand", NoiseModel())
    res = calibrate(cap.T_base_flange, cap.T_cam_target, "eye_to_hand", "park")
    mm, deg = spread_mm_deg(cap.T_base_flange, cap.T_cam_target, res.X, "eye_to_hand")
    assert mm == pytest.approx(res.spread_mm, rel=1e-9)
    assert deg == pytest.approx(res.spread_deg, rel=1e-9)


def test_large_sets_without_a_sweep_are_held_out_in_blocks(rng, monkeypatch):
    """From KFOLD_VIEWS views on, a fit without a leave-one-out sweep is held out in KFOLDS
    blocks (view i in block i % k): each block predicted by the fit on the other views, the
    X of each block kept for the grouped jackknife."""
    import handeye.calibration.evaluation as ev

    monkeypatch.setattr(ev, "KFOLD_VIEWS", 8)
    cap = simulate_capture(random_camera_poses(23, rng), rng, "eye_in_hand", NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    calls: list[np.ndarray] = []

    def fit(f, c, train):
        calls.append(train)
        res = calibrate(f, c, "eye_in_hand", "park")
        return res.X, res.Y

    h = ev.heldout_errors(F, C, "eye_in_hand", fit)
    assert h.k_folds == ev.KFOLDS == 10 and h.X_folds.shape == (10, 4, 4) and len(calls) == 10
    for b in (0, 3, 9):
        held = np.arange(b, 23, 10)
        np.testing.assert_array_equal(calls[b], np.setdiff1d(np.arange(23), held))
        res = calibrate(F[calls[b]], C[calls[b]], "eye_in_hand", "park")
        ang, d = pose_distance(predict_cam_target(F[held], res.X, res.Y, "eye_in_hand"), C[held])
        np.testing.assert_allclose(h.trans_err_mm[held], 1e3 * d, rtol=1e-12)
        np.testing.assert_allclose(h.rot_err_deg[held], np.degrees(ang), rtol=1e-12)
        np.testing.assert_allclose(h.X_folds[b], res.X, atol=1e-15)
    # Below the size, or with a sweep, each view alone, as before.
    small = ev.heldout_errors(F[:7], C[:7], "eye_in_hand", fit)
    assert small.k_folds is None and small.X_folds.shape == (7, 4, 4)


def test_kfold_starts_where_all_pairs_stream():
    """The k-fold evaluation starts at the first size whose all pairs the closed forms stream
    (too many motions to form at once), one rule for both."""
    from handeye.calibration.evaluation import KFOLD_VIEWS
    from handeye.calibration.moments import streams

    assert streams(KFOLD_VIEWS, "all") and not streams(KFOLD_VIEWS - 1, "all")
