"""The pose-determination rule: the predicted PnP rotation sigma against the Monte-Carlo
spread, the pooled corner noise, and the views it leaves out with their reasons."""

from __future__ import annotations

import numpy as np

from handeye.geometry.se3 import invert
from handeye.geometry.so3 import rotvec_from_matrix
from handeye.simulation.views import look_at
from handeye.vision import Charuco, Detection, PoseEstimate, estimate_pose, project_points
from handeye.vision.pose_quality import pooled_sigma_px, rotation_sigma_deg, undetermined

BOARD = Charuco(5, 7, 0.036195, 0.018256, "DICT_6X6_250")
K = np.array([[1352.0, 0.0, 789.7], [0.0, 1356.1, 627.3], [0.0, 0.0, 1.0]])


def _pose(distance=0.8, tilt_deg=25.0):
    """A camera pose looking at the board's centre, tilted about its x axis."""
    P = BOARD.object_points()
    c = P.mean(axis=0)
    t = np.radians(tilt_deg)
    return invert(look_at(c + distance * np.array([0, np.sin(t), -np.cos(t)]), c, (0, 1, 0)))


def _detection(ids, uv):
    P = BOARD.object_points()[ids]
    return Detection(
        "v", True, ids=np.asarray(ids), uv=uv, object_points=P, image_size=(1600, 1200)
    )


def test_predicted_sigma_matches_the_monte_carlo_spread(rng):
    """Over 200 noisy PnP solves of one view, the largest standard deviation of the rotation
    error agrees with the prediction within 20 %."""
    T, P = _pose(), BOARD.object_points()
    sigma_px = 0.5
    omegas = []
    for _ in range(200):
        uv = project_points(T, P, K) + rng.normal(0, sigma_px, (len(P), 2))
        est = estimate_pose(_detection(np.arange(len(P)), uv), K)
        omegas.append(rotvec_from_matrix(est.T_cam_target[:3, :3] @ T[:3, :3].T))
    empirical = np.degrees(np.sqrt(np.linalg.eigvalsh(np.cov(np.array(omegas).T)).max()))
    predicted = rotation_sigma_deg(T, P, K, np.zeros(5), sigma_px)
    assert abs(empirical / predicted - 1) < 0.2


def test_pooled_sigma_recovers_the_corner_noise(rng):
    """The pooled estimate over 20 views of 24 corners is within 5 % of the true noise."""
    T, P = _pose(), BOARD.object_points()
    res = []
    for _ in range(20):
        uv = project_points(T, P, K) + rng.normal(0, 0.3, (len(P), 2))
        res.append(estimate_pose(_detection(np.arange(len(P)), uv), K).residuals_px)
    assert abs(pooled_sigma_px(res) / 0.3 - 1) < 0.05


def test_points_on_a_line_and_loose_poses_are_named():
    """Corners on one line fix no pose; four close corners far away exceed the bound; both say
    why with their numbers; a full view passes."""
    T = _pose(distance=1.2)
    P = BOARD.object_points()
    line = [0, 1, 2, 3]  # one row of inner corners
    uv = project_points(T, P[line], K)
    exact = PoseEstimate(T, 0.0, np.zeros((4, 2)))  # PnP itself fails on a line
    reason = undetermined(_detection(line, uv), exact, K, np.zeros(5), 0.4)
    assert reason == "pose not determined: the 4 points lie on a line or fix no pose"
    square = [0, 1, 4, 5]
    uv = project_points(T, P[square], K)
    d = _detection(square, uv)
    reason = undetermined(d, estimate_pose(d, K), K, np.zeros(5), 3.0)
    assert reason is not None and reason.startswith("pose not determined: 4 points give a PnP")
    assert "> 5.0 deg (corner noise 3.000 px" in reason
    full = np.arange(len(P))
    d = _detection(full, project_points(T, P, K))
    assert undetermined(d, estimate_pose(d, K), K, np.zeros(5), 3.0) is None
