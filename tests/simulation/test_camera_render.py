"""Simulated camera, board and renderer against OpenCV on identical input."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from handeye.errors import HandEyeError
from handeye.geometry.se3 import invert
from handeye.simulation import CameraModel, SimBoard, look_at, render_view
from handeye.vision import detect
from handeye.vision.targets import Chessboard

PROJ_TOL_PX = 1e-9
#: Detected corners of a rendered view against the projected truth (sampling, blur, noise).
DETECT_TOL_PX = 0.15


def _cv_project(cam: CameraModel, P, T):
    rvec = cv2.Rodrigues(T[:3, :3])[0]
    uv, _ = cv2.projectPoints(P, rvec, T[:3, 3].copy(), cam.K, cam.dist_coeffs)
    return uv.reshape(-1, 2)


def test_project_matches_opencv(rng):
    """CameraModel.project equals cv2.projectPoints with the same K and distortion."""
    cam = CameraModel(dist=(-0.2, 0.1, 1e-3, -2e-3, 0.02))
    P = rng.uniform([-0.2, -0.15, 0.3], [0.2, 0.15, 0.6], (50, 3))
    uv = cam.project(P)
    np.testing.assert_allclose(uv, _cv_project(cam, P, np.eye(4)), atol=PROJ_TOL_PX)
    assert np.all(np.isnan(cam.project(np.array([[0.0, 0.0, -1.0]]))))


def test_in_image_margin():
    """in_image keeps points at least the margin inside the image."""
    cam = CameraModel(width_px=100, height_px=80)
    uv = np.array([[5.0, 5.0], [50.0, 40.0], [95.0, 40.0], [50.0, 78.0]])
    assert cam.in_image(uv, 0.0).tolist() == [True, True, True, True]
    assert cam.in_image(uv, 10.0).tolist() == [False, True, False, False]


def test_camera_rejects_bad_parameters():
    """Non-positive focal lengths and wrong distortion sizes raise with their names."""
    with pytest.raises(HandEyeError, match="focal lengths"):
        CameraModel(fx_px=0.0)
    with pytest.raises(HandEyeError, match="dist"):
        CameraModel(dist=(0.1, 0.2))


def test_board_frames():
    """Target points are the chessboard's corners moved by T_target_board: centred, z = 0,
    and the target's z axis is the opposite of the board's (towards the camera)."""
    b = SimBoard()
    P = b.target_points()
    np.testing.assert_allclose(P.mean(axis=0), 0.0, atol=1e-15)
    np.testing.assert_allclose(P[:, 2], 0.0, atol=1e-15)
    chess = Chessboard(b.rows, b.cols, b.square_m)
    Q = chess.object_points() @ b.T_target_board[:3, :3].T + b.T_target_board[:3, 3]
    np.testing.assert_allclose(P, Q, atol=1e-15)
    np.testing.assert_allclose(b.T_target_board[:3, 2], [0.0, 0.0, -1.0])
    assert (b.rows + b.cols) % 2 == 1  # unambiguous orientation


def test_rendered_view_is_detected_at_the_true_corners(rng):
    """A rendered, distorted, blurred, noisy view is found by the detector; its corners match
    the true distorted projections and their ids follow the board's labelling."""
    cam, board = CameraModel(), SimBoard()
    T_target_cam = look_at(np.array([0.05, -0.04, 0.36]))
    T_cam_target = invert(T_target_cam)
    img = render_view(board, cam, T_cam_target, rng, blur=0.8, noise_sigma=1.0)
    assert img.shape == (cam.height_px, cam.width_px) and img.dtype == np.uint8
    det = detect(img, board.chessboard())
    assert det.success, det.reason
    truth = cam.project(board.target_points() @ T_cam_target[:3, :3].T + T_cam_target[:3, 3])
    err = np.linalg.norm(det.uv - truth[det.ids], axis=1)
    assert det.ids.tolist() == list(range(board.rows * board.cols))
    assert np.max(err) < DETECT_TOL_PX * 4 and np.sqrt(np.mean(err**2)) < DETECT_TOL_PX


def test_render_without_distortion_is_the_homography_warp():
    """With zero distortion the renderer is exactly the plane homography (no remap path)."""
    from handeye.simulation.render import render_target

    chess = Chessboard(5, 8, 0.02)
    K = np.array([[900.0, 0, 400], [0, 900, 300], [0, 0, 1]])
    T = np.eye(4)
    T[:3, 3] = [-0.07, -0.04, 0.5]
    a = render_target(chess, T, K, (800, 600), 0.0)
    b = render_target(chess, T, K, (800, 600), 0.0, dist=np.zeros(5))
    assert np.array_equal(a, b)
    # The board's first inner corner sits at K t: dark/light around it.
    u, v = (K @ T[:3, 3] / T[2, 3])[:2]
    assert a[int(v) + 5, int(u) + 5] < 60 and a[int(v) - 5, int(u) + 5] > 200
