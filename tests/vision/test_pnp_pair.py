"""Both planar PnP solutions: the true pose first, its planar mirror second."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.errors import DetectionError
from handeye.geometry.se3 import make_transform, pose_distance
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.simulation import planar_flip
from handeye.vision.pnp import planar_pose_pair, project_points

K = np.array([[800.0, 0, 320], [0, 800.0, 240], [0, 0, 1]])


def _board() -> np.ndarray:
    g = np.stack(np.meshgrid(np.arange(6), np.arange(5)), -1).reshape(-1, 2) * 0.02
    return np.concatenate([g - g.mean(axis=0), np.zeros((len(g), 1))], axis=1)


def test_pose_pair_first_is_truth_second_is_mirror():
    """Exact projections: the first IPPE pose is the truth, the second near its planar flip."""
    P = _board()
    T = make_transform(matrix_from_rotvec([0.5, -0.3, 0.1]), [0.02, -0.01, 1.5])
    uv = project_points(T, P, K)
    T1, T2 = planar_pose_pair(P, uv, K)
    ang, d = pose_distance(T1, T)
    assert ang < 1e-8 and d < 1e-8
    assert T2 is not None
    ang2, _ = pose_distance(T2, planar_flip(T[None])[0])
    assert np.degrees(ang2) < 2.0  # the far-field mirror, up to perspective
    assert np.degrees(pose_distance(T2, T)[0]) > 10.0


def test_pose_pair_needs_four_points():
    """Three points are refused with a DetectionError."""
    P = _board()[:3]
    with pytest.raises(DetectionError, match="at least 4 points"):
        planar_pose_pair(P, np.zeros((3, 2)), K)


def test_rendered_view_whose_pnp_picks_the_mirror_gets_the_truth_back():
    """A rendered far, nearly frontal board on which PnP picks the mirror pose (17 deg off):
    mirror_pose returns the other solution, within 1.5 deg of the truth."""
    from handeye.simulation import CameraModel, SimBoard, render_view
    from handeye.vision.detect import detect
    from handeye.vision.pnp import estimate_pose, mirror_pose

    # A long lens (f = 12000 px) 14 m from a 0.18 m board tilted 8.8 deg: weak perspective,
    # the two planar solutions reproject almost alike and the image noise decides.
    cam = CameraModel(320, 240, 12000.0, 12000.0, 160.5, 120.5, (0.0, 0.0, 0.0, 0.0, 0.0))
    board = SimBoard()
    rng = np.random.default_rng(41)
    tilt, az = rng.uniform(4, 9), rng.uniform(0, 2 * np.pi)
    rv = np.radians(tilt) * np.array([np.cos(az), np.sin(az), 0.0])
    T = make_transform(matrix_from_rotvec(rv) @ np.diag([1.0, -1.0, -1.0]), [0.0, 0.0, 14.0])
    img = render_view(board, cam, T, rng, blur=1.2, noise_sigma=6.0)
    det = detect(img, board.chessboard())
    assert det.success, det.reason
    truth = T @ board.T_target_board  # the detection's frame is the board's
    est = estimate_pose(det, cam.K, cam.dist_coeffs)
    assert np.degrees(pose_distance(est.T_cam_target, truth)[0]) > 10.0  # PnP flipped
    alt = mirror_pose(det, est.T_cam_target, cam.K, cam.dist_coeffs)
    assert alt is not None
    assert np.degrees(pose_distance(alt, truth)[0]) < 1.5
