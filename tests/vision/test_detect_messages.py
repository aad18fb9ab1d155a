"""Detection that names the cause: swapped rows/cols, legacy ChArUco, swapped ChArUco squares, a
bad corner, symmetric boards settled from the robot motion, a camera for another image size."""

from __future__ import annotations

import warnings

import cv2
import numpy as np
import pytest
from render import centred_pose, render

from handeye.errors import DatasetError, HandEyeWarning
from handeye.geometry.se3 import invert
from handeye.io.dataset import Dataset
from handeye.pipeline.detection import check_image_size
from handeye.vision import Charuco, Chessboard, detect, detect_views, project_points
from handeye.vision.chessboard import _check_corners, find_corners

SYM = Chessboard(6, 8, 0.03)  # rows + cols even: 180-degree symmetric


def test_swapped_rows_and_cols_are_named(K_synth):
    """A 7 x 9 board described as 9 x 7 fails saying rows and cols are swapped, and how to fix
    (with rows + cols odd a swapped description is merely a rotated, valid target frame)."""
    board = Chessboard(7, 9, 0.03)
    img = render(board, centred_pose(board, 10, -5, 0, 0.7), K_synth)
    assert detect(img, board).success
    d = detect(img, Chessboard(9, 7, 0.03), name="v.png")
    assert not d.success
    assert "rows and cols are swapped, use rows: 7, cols: 9" in d.reason


def _charuco_image(target: Charuco, K, T):
    """A ChArUco board drawn by OpenCV, warped to pose T (target frame: board's top-left)."""
    px = 2000.0
    w, h = target.squares_x * target.square_m, target.squares_y * target.square_m
    tex = target.cv_board().generateImage((int(w * px), int(h * px)), marginSize=0)
    A = np.array([[1 / px, 0, 0.5 / px], [0, 1 / px, 0.5 / px], [0, 0, 1]])
    H = K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
    img = cv2.warpPerspective(tex, H, (800, 600), flags=cv2.INTER_AREA, borderValue=255)
    return cv2.GaussianBlur(img, (0, 0), 0.7)


def test_legacy_charuco_is_detected_and_named(K_synth):
    """A board in OpenCV's legacy layout is found with legacy=False, at the true corners, with a
    note naming the layout; detect_views warns with it."""
    legacy = Charuco(5, 6, 0.04, 0.03, "DICT_5X5_100", legacy=True)
    current = Charuco(5, 6, 0.04, 0.03, "DICT_5X5_100", legacy=False)
    T = centred_pose(legacy, 10, 5, 3, 0.6)
    img = _charuco_image(legacy, K_synth, T)
    d = detect(img, current)
    assert d.success, d.reason
    assert "legacy layout" in d.note and "set legacy: true" in d.note
    truth = project_points(T, current.object_points()[d.ids], K_synth)
    assert np.max(np.linalg.norm(d.uv - truth, axis=1)) < 0.5
    assert detect(img, legacy).note == ""


def test_legacy_charuco_warns_in_detect_views(tmp_path, K_synth):
    """detect_views keeps the views of a legacy board and warns once naming the layout."""
    legacy = Charuco(5, 6, 0.04, 0.03, "DICT_5X5_100", legacy=True)
    files = []
    for k, (rx, ry) in enumerate([(10, 5), (-15, 10), (5, -20)]):
        f = tmp_path / f"{k}.png"
        cv2.imwrite(str(f), _charuco_image(legacy, K_synth, centred_pose(legacy, rx, ry, 0, 0.6)))
        files.append(f)
    current = Charuco(5, 6, 0.04, 0.03, "DICT_5X5_100")
    with pytest.warns(HandEyeWarning, match="3 of 3 views: ChArUco board found in the legacy"):
        vs = detect_views(files, current, K=K_synth)
    assert len(vs.kept) == 3


@pytest.mark.parametrize(
    ("printed", "given", "fix"),
    [
        ((5, 7, False), (7, 5, False), "use squares_x: 5, squares_y: 7 ("),
        ((7, 5, False), (5, 7, False), "use squares_x: 7, squares_y: 5 ("),
        ((6, 8, True), (8, 6, True), "use squares_x: 6, squares_y: 8 ("),
        ((6, 8, False), (8, 6, True), "use squares_x: 6, squares_y: 8, legacy: false ("),
    ],
)
def test_swapped_charuco_squares_are_named(K_synth, printed, given, fix):
    """A ChArUco board described with squares_x and squares_y swapped (markers found, no
    corner) fails in one line naming the values to use, and the layout where it also differs;
    the right description finds the board."""
    sx, sy, legacy = printed
    board = Charuco(sx, sy, 0.03, 0.022, "DICT_5X5_100", legacy=legacy)
    img = _charuco_image(board, K_synth, centred_pose(board, 10, 5, 3, 0.7))
    gx, gy, glegacy = given
    d = detect(img, Charuco(gx, gy, 0.03, 0.022, "DICT_5X5_100", legacy=glegacy), name="v.png")
    assert not d.success
    assert d.reason.startswith(f"squares_x and squares_y swapped: {fix}"), d.reason
    assert "\n" not in d.reason and len(d.reason) < 250
    assert detect(img, board).success


def test_a_bad_corner_is_redetected(K_synth):
    """A corner moved 10 px off is re-detected from its neighbours' prediction, back within
    0.3 px of the truth, and the others are unchanged."""
    board = Chessboard(6, 9, 0.03)
    T = centred_pose(board, 10, -5, 0, 0.7)
    img = render(board, T, K_synth)
    found = find_corners(img, board.rows, board.cols)
    assert found.uv is not None and found.valid.all()
    bad = found.uv.copy()
    bad[20] += [7.0, -7.0]
    fixed = _check_corners(img, bad.reshape(6, 9, 2), "classic")
    assert fixed.redetected >= 1 and fixed.valid.all()
    assert np.linalg.norm(fixed.uv[20] - found.uv[20]) < 0.3


def _robot_capture(rolls, K, tmp_path):
    """Images of the symmetric board and eye-in-hand flange poses that agree with them."""
    X = np.eye(4)  # T_flange_cam
    X[:3, :3] = cv2.Rodrigues(np.array([0.2, -0.1, 0.3]))[0]
    X[:3, 3] = [0.03, -0.02, 0.05]
    T_base_target = np.eye(4)
    T_base_target[:3, 3] = [0.5, 0.1, 0.0]
    files, truth = [], []
    for k, (rx, ry, rz) in enumerate(rolls):
        T = centred_pose(SYM, rx, ry, rz, 0.65)
        f = tmp_path / f"{k:02d}.png"
        cv2.imwrite(str(f), render(SYM, T, K))
        files.append(f)
        truth.append(T)
    truth = np.array(truth)
    T_base_flange = T_base_target @ invert(truth) @ invert(X)
    return files, truth, T_base_flange


@pytest.mark.slow
def test_symmetric_orientation_from_the_robot(tmp_path, K_synth):
    """Views in an order the image-to-image rule loses (jumps of ~90-180 deg of roll) are all
    kept with the robot poses, each in the frame the first view fixes."""
    rolls = [(10, 5, 0), (-10, 15, 95), (15, -5, 185), (-5, -15, 80), (5, 10, 270), (0, 20, 170)]
    files, truth, T_base_flange = _robot_capture(rolls, K_synth, tmp_path)
    old = detect_views(files, SYM, K=K_synth)
    assert len(old.skipped) >= 2 and all("ambiguous" in r for _, r in old.skipped)
    vs = detect_views(files, SYM, K=K_synth, T_base_flange=T_base_flange)
    assert vs.skipped == [] and len(vs.kept) == len(files)
    S = SYM.symmetries()
    k0 = int(
        np.argmin([np.linalg.norm(vs.T_cam_target[0] - truth[0] @ np.linalg.inv(s)) for s in S])
    )
    for T_est, T in zip(vs.T_cam_target, truth, strict=True):
        R_err = T_est[:3, :3].T @ (T @ np.linalg.inv(S[k0]))[:3, :3]
        assert np.degrees(np.arccos(np.clip((np.trace(R_err) - 1) / 2, -1, 1))) < 0.5


@pytest.mark.slow
def test_robot_poses_that_do_not_fit_leave_the_view_out(tmp_path, K_synth):
    """A view whose robot pose belongs to another image is left out, saying so."""
    rolls = [(10, 5, 0), (-10, 15, 130), (15, -5, 185), (-5, -15, 60)]
    files, _, T_base_flange = _robot_capture(rolls, K_synth, tmp_path)
    T_base_flange[3] = T_base_flange[3] @ np.array(
        [[1, 0, 0, 0], [0, 0, -1, 0], [0, 1, 0, 0], [0, 0, 0, 1]], dtype=float
    )
    vs = detect_views(files, SYM, K=K_synth, T_base_flange=T_base_flange)
    assert [f for f, _ in vs.skipped] == [str(files[3])]
    assert "belong together" in vs.skipped[0][1]


def _dataset(tmp_path, image_size):
    f = tmp_path / "a.png"
    cv2.imwrite(str(f), np.zeros((480, 640), np.uint8))
    K = np.array([[600.0, 0, 320], [0, 600, 240], [0, 0, 1]])
    return Dataset(
        name="lab",
        setup="eye_in_hand",
        T_base_flange=np.eye(4)[None],
        T_cam_target=None,
        image_paths=[f],
        view_names=["a"],
        camera={"K": K, "dist": np.zeros(5), "image_size": image_size},
        target={"type": "chessboard", "rows": 6, "cols": 9, "square_m": 0.02},
        source=tmp_path,
    )


def test_image_size_mismatch_is_an_error_with_given_intrinsics(tmp_path):
    """A camera for 1280 x 720 with 640 x 480 images is an error naming both sizes."""
    ds = _dataset(tmp_path, (1280, 720))
    with pytest.raises(
        DatasetError, match=r"image_size 1280 x 720 differs from the images' 640 x 480"
    ):
        check_image_size(ds, "given")


def test_image_size_mismatch_warns_when_refining(tmp_path):
    """With refined intrinsics the mismatch is a warning saying which size is used."""
    ds = _dataset(tmp_path, (1280, 720))
    with pytest.warns(HandEyeWarning, match=r"uses the images' size 640 x 480"):
        check_image_size(ds, "refine")
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_image_size(_dataset(tmp_path, (640, 480)), "given")


def test_many_views_refused_for_one_cause_say_it_once():
    """Twenty views refused for the same cause (a board of another size): the refusal says the
    cause once, not twenty times; different causes are grouped with their files."""
    from handeye.vision.views import grouped_reasons

    cause = "no chessboard with 6x9 inner corners found, but one of 8x11: set rows: 8, cols: 11"
    same = grouped_reasons([(f"/data/images{i}.jpg", cause) for i in range(20)])
    assert same == f"every view skipped (20): {cause}"
    mixed = grouped_reasons(
        [(f"{i}.png", "blurred") for i in range(5)] + [("9.png", cause)]
        + [(f"x{i}.png", f"reason {i}") for i in range(6)]
    )  # fmt: skip
    assert mixed.startswith("0.png, 1.png, 2.png, ... (5 in all): blurred; 9.png: " + cause)
    assert mixed.endswith("; and 4 other reason(s)") and len(mixed) < 400
