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
