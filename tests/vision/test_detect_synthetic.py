"""Detection, ordering, PnP and view sets on rendered images with exact ground truth."""

from pathlib import Path

import cv2
import numpy as np
import pytest
from render import centred_pose, render

from handeye.errors import DetectionError
from handeye.vision import (
    Chessboard,
    CircleGrid,
    detect,
    detect_views,
    estimate_pose,
    project_points,
)
from handeye.vision.pnp import LM_CRITERIA
from handeye.vision.views import rotation_angle_deg

TRANS_TOL_M = 1.5e-3  # rendered images: sampling noise only
ROT_TOL_DEG = 0.2


def pose_error(T_est, T_true):
    return (
        float(np.linalg.norm(T_est[:3, 3] - T_true[:3, 3])),
        rotation_angle_deg(T_est[:3, :3], T_true[:3, :3]),
    )


@pytest.mark.parametrize(
    "target",
    [
        Chessboard(6, 9, 0.03),
        CircleGrid(7, 9, 0.03, origin_marker=True),
        CircleGrid(5, 5, 0.03, origin_marker=True),
        CircleGrid(7, 5, 0.02, asymmetric=True),
    ],
    ids=["chessboard_6x9", "origin_dot_7x9", "origin_dot_5x5", "asymmetric_7x5"],
)
@pytest.mark.parametrize("rz", [0, 75, 160, 250, 330])
def test_unambiguous_targets_recover_pose_at_any_roll(target, rz, K_synth):
    """Targets whose pattern fixes the orientation give the true pose at every in-plane angle."""
    T = centred_pose(target, 20, -15, rz, 0.6)
    d = detect(render(target, T, K_synth), target, name=f"rz{rz}.png")
    assert d.success, d.reason
    assert d.n_orientations == 1 and not d.ambiguous
    assert np.array_equal(d.ids, np.arange(target.n_points))
    T_est, rmse, residuals = estimate_pose(d, K_synth, None)
    dt, dr = pose_error(T_est, T)
    assert dt < TRANS_TOL_M and dr < ROT_TOL_DEG
    assert rmse < 0.35
    assert residuals.shape == (target.n_points, 2)
    assert T_est[2, 2] > 0  # target z points away from the camera


def test_origin_dot_is_point_zero(K_synth):
    """The image point of id 0 is the projection of the large dot."""
    t = CircleGrid(6, 8, 0.025, origin_marker=True)
    T = centred_pose(t, -25, 10, 200, 0.5)
    d = detect(render(t, T, K_synth), t)
    uv0 = project_points(T, t.object_points()[:1], K_synth)
    assert np.linalg.norm(d.uv[0] - uv0[0]) < 0.5


def test_estimate_pose_matches_direct_opencv(K_synth):
    """estimate_pose equals cv2.solvePnP(IPPE) + solvePnPRefineLM (with its stopping rule) on
    identical input."""
    t = Chessboard(6, 9, 0.03)
    T = centred_pose(t, 30, 10, 40, 0.7)
    dist = np.array([0.05, -0.1, 0.001, -0.001, 0.02])
    d = detect(render(t, T, K_synth), t)
    T_est, rmse, res = estimate_pose(d, K_synth, dist)
    ok, rvec, tvec = cv2.solvePnP(d.object_points, d.uv, K_synth, dist, flags=cv2.SOLVEPNP_IPPE)
    rvec, tvec = cv2.solvePnPRefineLM(
        d.object_points, d.uv, K_synth, dist, rvec, tvec, LM_CRITERIA
    )
    assert np.allclose(T_est[:3, :3], cv2.Rodrigues(rvec)[0], atol=1e-12)
    assert np.allclose(T_est[:3, 3], tvec.ravel(), atol=1e-12)
    ok, rvec_it, tvec_it = cv2.solvePnP(d.object_points, d.uv, K_synth, dist)
    assert np.allclose(T_est[:3, 3], tvec_it.ravel(), atol=1e-6)
    uv_cv, _ = cv2.projectPoints(d.object_points, rvec, tvec, K_synth, dist)
    assert np.allclose(res, d.uv - uv_cv.reshape(-1, 2), atol=1e-9)
    assert np.isclose(rmse, np.sqrt(np.mean(np.sum(res**2, axis=1))))


def test_project_points_exact(K_synth):
    """project_points matches the pinhole model K (R p + t) without distortion."""
    t = Chessboard(4, 5, 0.02)
    T = centred_pose(t, 10, 20, 30, 0.5)
    P = t.object_points()
    pc = P @ T[:3, :3].T + T[:3, 3]
    uv = (pc @ K_synth.T)[:, :2] / pc[:, 2:]
    assert np.allclose(project_points(T, P, K_synth), uv, atol=1e-9)


SYM = Chessboard(6, 8, 0.03)  # rows + cols even: 180-degree symmetric
ROLLS = [0, 40, 80, 120, 160, 200, 240]


@pytest.fixture(scope="module")
def flip_sequence(tmp_path_factory, K_synth):
    """A symmetric chessboard rolled in 40-degree steps through 240 degrees, as PNG files."""
    d = tmp_path_factory.mktemp("flip")
    files, truth = [], []
    for k, rz in enumerate(ROLLS):
        T = centred_pose(SYM, 15, -10, rz, 0.65)
        f = d / f"{k:02d}.png"
        cv2.imwrite(str(f), render(SYM, T, K_synth))
        files.append(f)
        truth.append(T)
    return files, np.array(truth)


@pytest.mark.slow  # detection of a whole rendered data set
def test_symmetric_board_flips_in_single_images(flip_sequence, K_synth):
    """Single-image detection of a symmetric board is ambiguous and flips along the sequence."""
    files, truth = flip_sequence
    errs = []
    for f, T in zip(files, truth, strict=True):
        d = detect(f, SYM)
        assert d.success and d.n_orientations == 2
        errs.append(pose_error(estimate_pose(d, K_synth).T_cam_target, T)[1])
    errs = np.array(errs)
    assert np.any(errs < 1.0) and np.any(errs > 179.0)  # the flip this module must catch


@pytest.mark.slow  # detection of a whole rendered data set
def test_detect_views_fixes_the_flip(flip_sequence, K_synth):
    """Chained across views, every pose equals the truth (target frame fixed by view 0)."""
    files, truth = flip_sequence
    vs = detect_views(files, SYM, K=K_synth)
    assert vs.skipped == [] and len(vs.kept) == len(files)
    # The first view fixes which of the two symmetric frames is used.
    S = SYM.symmetries()
    k0 = int(
        np.argmin([pose_error(vs.T_cam_target[0], truth[0] @ np.linalg.inv(s))[1] for s in S])
    )
    for T_est, T in zip(vs.T_cam_target, truth, strict=True):
        dt, dr = pose_error(T_est, T @ np.linalg.inv(S[k0]))
        assert dt < TRANS_TOL_M and dr < ROT_TOL_DEG


@pytest.mark.slow  # detection of a whole rendered data set
def test_detect_views_uses_pose_hints(flip_sequence, K_synth):
    """With robot-predicted hints every view lands in the hinted frame, in any order."""
    files, truth = flip_sequence
    order = [3, 0, 6, 1, 5]
    vs = detect_views([files[i] for i in order], SYM, K=K_synth, T_cam_target_hint=truth[order])
    for T_est, i in zip(vs.T_cam_target, order, strict=True):
        dt, dr = pose_error(T_est, truth[i])
        assert dt < TRANS_TOL_M and dr < ROT_TOL_DEG


def test_ambiguous_orientation_is_rejected(flip_sequence, K_synth):
    """A view whose two orientations are about equally far from the reference is skipped."""
    files, truth = flip_sequence
    # Views at 0 and 80 deg roll: the second view's candidates are 80 and 100 deg from the first.
    vs = detect_views([files[0], files[2]], SYM, K=K_synth)
    assert [f for f, _ in vs.skipped] == [str(files[2])]
    assert vs.skipped[0][1].startswith("ambiguous orientation")


def test_no_board_is_a_failed_detection(K_synth):
    """An image without the target fails with a reason naming the image."""
    # Small: the chessboard detector's search of a blank image takes time in its pixel count.
    blank = np.full((120, 160), 200, np.uint8)
    for t in (Chessboard(6, 9, 0.03), CircleGrid(7, 9, 0.03, origin_marker=True)):
        d = detect(blank, t, name="blank.png")
        assert not d.success and "found" in d.reason
        with pytest.raises(DetectionError, match=r"^blank.png: no .* found"):
            d.raise_if_failed()
        with pytest.raises(DetectionError, match="blank.png"):
            detect(blank, t, name="blank.png", raise_on_failure=True)


def test_missing_origin_dot_is_rejected(K_synth):
    """A symmetric grid rendered without a larger dot fails as an origin-marked grid."""
    plain = CircleGrid(7, 9, 0.03)
    img = render(plain, centred_pose(plain, 10, 10, 0, 0.6), K_synth)
    d = detect(img, CircleGrid(7, 9, 0.03, origin_marker=True), name="plain.png")
    assert not d.success and d.reason.startswith("no single larger origin dot")
    assert detect(img, plain).n_orientations == 2


def _unreadable_files_raise(tmp_path: Path) -> tuple[Path, Chessboard]:
    """A missing and an undecodable file raise in detect, naming the file and why; the
    undecodable file and the target."""
    bad = tmp_path / "bad.png"
    bad.write_bytes(b"not an image")
    t = Chessboard(6, 9, 0.03)
    with pytest.raises(DetectionError, match=r"missing\.png: unreadable image \(no such file\)"):
        detect(tmp_path / "missing.png", t)
    with pytest.raises(DetectionError, match=r"bad\.png: unreadable image"):
        detect(bad, t)
    return bad, t


def test_unreadable_and_missing_files_raise_in_detect(tmp_path):
    """The quick loop's check of unreadable files (no data set detected): a missing and an
    undecodable file raise in detect, naming the file and why."""
    bad, t = _unreadable_files_raise(tmp_path)


@pytest.mark.slow  # detection of a whole rendered data set
def test_unreadable_and_missing_files(tmp_path, K_synth):
    """Missing and undecodable files raise in detect and are skipped in detect_views."""
    bad, t = _unreadable_files_raise(tmp_path)
    good = []
    for k, rz in enumerate([0, 20, 40]):
        f = tmp_path / f"good{k}.png"
        cv2.imwrite(str(f), render(t, centred_pose(t, 10 + 5 * k, -10, rz, 0.6), K_synth))
        good.append(f)
    calls = []
    files = [good[0], bad, good[1], tmp_path / "missing.png", good[2]]
    vs = detect_views(
        files,
        t,
        K=K_synth,
        progress=lambda i, n, name: calls.append((i, n, name)),
    )
    assert list(vs.kept) == [0, 2, 4]
    reasons = dict(vs.skipped)
    assert reasons[str(bad)].startswith("unreadable")
    assert reasons[str(tmp_path / "missing.png")].startswith("unreadable")
    # one call per image as it is done, counting 1..n (in the order the images finish)
    assert [c[0] for c in calls] == [1, 2, 3, 4, 5] and all(c[1] == 5 for c in calls)
    assert sorted(c[2] for c in calls) == sorted(str(f) for f in files)


def test_no_usable_view_raises_with_all_reasons(tmp_path):
    """When no view survives, the error lists each file and its reason."""
    f = tmp_path / "blank.png"
    cv2.imwrite(str(f), np.full((100, 100), 255, np.uint8))
    with pytest.raises(DetectionError, match=r"blank\.png: detection failed: no chessboard"):
        detect_views([f], Chessboard(6, 9, 0.03), K=np.eye(3))


def _barrel(img, k1):
    """Warp an image by strong radial distortion that the pinhole model cannot explain."""
    h, w = img.shape
    yy, xx = np.mgrid[0:h, 0:w].astype(np.float32)
    x, y = (xx - w / 2) / w, (yy - h / 2) / w
    r2 = x * x + y * y
    return cv2.remap(
        img, (x * (1 + k1 * r2)) * w + w / 2, (y * (1 + k1 * r2)) * w + h / 2, cv2.INTER_LINEAR
    )


@pytest.mark.slow  # detection of a whole rendered data set
def test_pnp_outlier_is_skipped(tmp_path, K_synth):
    """A view with a large PnP RMSE among good ones is skipped as an outlier, with numbers."""
    t = CircleGrid(7, 9, 0.03, origin_marker=True)
    files = []
    for k in range(7):
        img = render(t, centred_pose(t, 12 * np.sin(k), 15 * np.cos(k), 10 * k, 0.55), K_synth)
        if k == 4:
            img = _barrel(img, 0.6)
        f = tmp_path / f"v{k}.png"
        cv2.imwrite(str(f), img)
        files.append(f)
    vs = detect_views(files, t, K=K_synth)
    assert [f for f, _ in vs.skipped] == [str(files[4])]
    assert vs.skipped[0][1].startswith("outlier: PnP reprojection RMSE")
    assert np.all(vs.reproj_rmse_px < vs.outlier_threshold_px)
    assert len(vs.kept) == 6 and vs.T_cam_target.shape == (6, 4, 4)


def test_estimate_pose_rejects_failed_and_tiny_detections(K_synth):
    """estimate_pose needs a successful detection with at least 4 points."""
    d = detect(np.full((50, 50), 128, np.uint8), Chessboard(3, 4, 0.02), name="x.png")
    with pytest.raises(DetectionError, match=r"x\.png: no pose, detection failed"):
        estimate_pose(d, K_synth)
    with pytest.raises(ValueError, match=r"K: expected shape \(3, 3\)"):
        estimate_pose(d, np.eye(4))
