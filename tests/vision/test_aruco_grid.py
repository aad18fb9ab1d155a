"""ArUco / AprilTag grid boards: detection against the truth, partial views, and a rendered data
set through ``handeye calibrate`` end to end."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
from render import centred_pose

from handeye.geometry.se3 import invert
from handeye.io import Dataset, save_native
from handeye.simulation.render import render_target
from handeye.vision import ArucoGrid, detect, estimate_pose, project_points, target_from_dict

GRID = ArucoGrid(4, 5, 0.03, 0.009)  # AprilTag 36h11, as Kalibr's AprilGrid
#: OpenCV's ArUco corners sit ~0.25 px inside the marker (measured on these renders, with and
#: without blur: its sub-pixel step starts from the thresholded contour), so the board looks
#: ~0.5% farther away: stated tolerances, corner px and pose translation metres.
MARKER_TOL_PX = 1.0
POSE_TOL_M = 5e-3


def test_grid_detected_at_the_true_corners(K_synth):
    """Every marker is found, each corner within the stated tolerance of its true projection."""
    T = centred_pose(GRID, 20, -10, 15, 0.6)
    d = detect(render_target(GRID, T, K_synth, (800, 600), 0.7), GRID)
    assert d.success, d.reason
    assert len(d.ids) == GRID.n_points
    err = np.linalg.norm(d.uv - project_points(T, d.object_points, K_synth), axis=1)
    assert np.median(err) < 0.6 * MARKER_TOL_PX and err.max() < 2 * MARKER_TOL_PX
    pose = estimate_pose(d, K_synth).T_cam_target
    assert np.linalg.norm(pose[:3, 3] - T[:3, 3]) < POSE_TOL_M


def test_partial_view_keeps_the_visible_markers(K_synth):
    """With half the board covered the other markers still give a pose."""
    T = centred_pose(GRID, 10, 10, 0, 0.6)
    img = render_target(GRID, T, K_synth, (800, 600), 0.7)
    img[:, :400] = 255
    d = detect(img, GRID)
    assert d.success and 8 <= len(d.ids) < GRID.n_points
    pose = estimate_pose(d, K_synth).T_cam_target
    assert np.linalg.norm(pose[:3, 3] - T[:3, 3]) < POSE_TOL_M


def test_aprilgrid_keys_map_to_a_grid():
    """Kalibr's AprilGrid keys (tag size, spacing ratio) give the equivalent ArUco grid in
    Kalibr's layout, and the grid's dictionary round-trips."""
    g = target_from_dict(
        {"type": "aprilgrid", "rows": 4, "cols": 5, "tag_m": 0.03, "spacing": 0.3}
    )
    assert g == ArucoGrid(4, 5, 0.03, 0.009, "DICT_APRILTAG_36h11", layout="kalibr")
    assert target_from_dict(g.to_dict()) == g


def test_wrong_dictionary_is_named(K_synth):
    """Markers of another dictionary or id range: the reason says which ids were expected."""
    T = centred_pose(GRID, 10, 10, 0, 0.6)
    img = render_target(GRID, T, K_synth, (800, 600), 0.7)
    d = detect(img, ArucoGrid(4, 5, 0.03, 0.009, first_id=100))
    assert not d.success and "wrong first_id or dictionary" in d.reason


@pytest.mark.slow
def test_aruco_grid_dataset_calibrates_end_to_end(tmp_path, K_synth):
    """A rendered eye-in-hand AprilTag-grid capture goes through `handeye calibrate` and
    recovers the hand-eye transform within 3 mm and 0.5 deg (the ArUco corner bias above); a
    blank image is left out, and the report shows a thumbnail of every view, those left out
    marked. Every other view is detected; with an exact robot and near-exact corners (0.05 px)
    the head-on view's 1 mm corner-bias error is far outside its noise, and the robust default
    may leave such a view out, naming it with its score."""
    from handeye.cli.main import main

    X = np.eye(4)  # T_flange_cam
    X[:3, :3] = cv2.Rodrigues(np.array([0.1, -0.2, 0.3]))[0]
    X[:3, 3] = [0.04, -0.03, 0.06]
    T_base_target = np.eye(4)
    T_base_target[:3, 3] = [0.6, 0.0, 0.0]
    angles = [(0, 0, 0), (20, 0, 30), (-20, 15, 60), (15, -20, 100), (-15, -15, 150),
              (25, 10, 200), (-10, 25, 250), (10, -25, 300)]  # fmt: skip
    april = {"type": "aprilgrid", "rows": 4, "cols": 5, "tag_m": 0.03, "spacing": 0.3}
    printed = target_from_dict(april)  # Kalibr's print of this AprilGrid
    images, T_cam_target = [], []
    for k, (rx, ry, rz) in enumerate(angles):
        T = centred_pose(printed, rx, ry, rz, 0.55 + 0.02 * (k % 3))
        f = tmp_path / f"{k}.png"
        cv2.imwrite(str(f), render_target(printed, T, K_synth, (800, 600), 0.7))
        images.append(f)
        T_cam_target.append(T)
    blank = tmp_path / "blank.png"
    cv2.imwrite(str(blank), np.full((600, 800), 200, np.uint8))
    images.append(blank)
    T_cam_target.append(T_cam_target[0])
    T_base_flange = T_base_target @ invert(np.array(T_cam_target)) @ invert(X)
    ds = Dataset(
        name="aprilgrid-sim",
        setup="eye_in_hand",
        T_base_flange=T_base_flange,
        T_cam_target=None,
        image_paths=images,
        view_names=[f.name for f in images],
        camera={"K": K_synth, "dist": np.zeros(5), "image_size": (800, 600)},
        target={"type": "aprilgrid", "rows": 4, "cols": 5, "tag_m": 0.03, "spacing": 0.3},
        source=tmp_path,
    )
    save_native(ds, tmp_path / "ds")
    out = tmp_path / "out"
    assert main(["calibrate", str(tmp_path / "ds"), "--out", str(out), "--quiet"]) == 0
    res = json.loads((out / "result.json").read_text())
    skipped = {s["file"]: s["reason"] for s in res["skipped"]}
    assert skipped.pop("images/blank.png").startswith("detection failed")
    assert all(why.startswith("robust (ransac): left out") for why in skipped.values())
    assert len(res["views"]) + len(skipped) == len(angles) and len(skipped) <= 1
    page = (out / "report.html").read_text()
    assert page.count("<figure class=thumb") == len(angles) + 1
    assert page.count("<b>left out</b>") == 1 + len(skipped)
    assert page.count("chain ") >= len(res["views"])
    X_est = np.array(
        res["T_base_cam" if res["setup"] == "eye_to_hand" else "T_flange_cam"]["matrix"]
    )
    assert np.linalg.norm(X_est[:3, 3] - X[:3, 3]) < 3e-3
    R = X_est[:3, :3].T @ X[:3, :3]
    assert np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))) < 0.5
