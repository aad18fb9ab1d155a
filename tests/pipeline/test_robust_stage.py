"""The pipeline's robust stage: outlier views left out, flipped board poses repaired."""

from __future__ import annotations

import numpy as np

from handeye.pipeline.inputs import Inputs
from handeye.pipeline.robust_stage import drop_outlier_views
from handeye.pipeline.views import Views
from handeye.setup import Setup
from handeye.simulation import NoiseModel, planar_flip, random_camera_poses, simulate_capture


def _inputs(n: int, flipped: int, with_alt: bool) -> tuple[Inputs, np.ndarray]:
    rng = np.random.default_rng(5)
    cap = simulate_capture(random_camera_poses(n, rng), rng, "eye_in_hand", NoiseModel())
    C = cap.T_cam_target.copy()
    alt = planar_flip(C)  # what IPPE gives as the other solution of each view
    C[flipped], alt[flipped] = alt[flipped], cap.T_cam_target[flipped]
    names = [f"v{i}" for i in range(n)]
    views = Views(
        cap.T_base_flange, C, names, [None] * n, T_cam_target_alt=alt if with_alt else None
    )
    inputs = Inputs(views, skipped=[], intrinsics=None, viewset=None)
    return inputs, cap.T_cam_target


def test_flipped_view_gets_its_mirror_pose_instead_of_being_left_out():
    """With each view's other planar solution, a flipped view is repaired and kept."""
    inputs, C_true = _inputs(12, 4, with_alt=True)
    out, note = drop_outlier_views(inputs, Setup.EYE_IN_HAND, "ransac", 0)
    assert len(out.views) == 12 and out.skipped == []
    assert np.allclose(out.views.T_cam_target, C_true)
    assert note is not None and "v4" in note and "other planar PnP solution" in note


def test_flipped_view_without_mirror_pose_is_left_out():
    """Without the other planar solutions, the flipped view is left out and named."""
    inputs, _ = _inputs(12, 4, with_alt=False)
    out, note = drop_outlier_views(inputs, Setup.EYE_IN_HAND, "ransac", 0)
    assert out.views.names == [f"v{i}" for i in range(12) if i != 4]
    assert [n for n, _ in out.skipped] == ["v4"] and note is not None and "kept 11 of 12" in note


def test_large_sets_judge_views_on_spread_pairs(monkeypatch):
    """Above the size where the closed forms stream their moments, the robust stage's fits use
    the spread pairs (N log N motions, not N^2 in memory), and still find the bad view."""
    import handeye.calibration.moments as moments
    import handeye.calibration.robust_fit as robust_fit

    seen: list[object] = []
    real = robust_fit.motions_from_poses

    def spy(F, C, setup, pairs):
        seen.append(pairs)
        return real(F, C, setup, pairs)

    monkeypatch.setattr(moments, "STREAM_MOTIONS", 50)  # 12 views: 66 pairs, "large"
    monkeypatch.setattr(robust_fit, "motions_from_poses", spy)
    inputs, _ = _inputs(12, 4, with_alt=False)
    out, note = drop_outlier_views(inputs, Setup.EYE_IN_HAND, "ransac", 0)
    assert seen and set(seen) == {"spread"}
    assert [n for n, _ in out.skipped] == ["v4"] and note is not None
