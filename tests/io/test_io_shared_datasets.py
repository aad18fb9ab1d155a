"""The four shared real data sets load, in metres, in the frames the readers claim.

The frame check for the pose-only sets: OpenCV's Park closed form on the loaded poses, then the
spread of T_base_target = T_base_flange @ T_flange_cam @ T_cam_target over the views must reproduce
the figures in ../shared/datasets/README.md (within 20 %). A wrong frame choice (an inversion
missed, xyzw read as wxyz, a wrong Euler order) makes the spread tens of millimetres or more, as
the negative controls show.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handeye.errors import DatasetError
from handeye.io import (
    check_pose_stack,
    detect_format,
    load_dataset,
    load_ethz,
    load_fishros,
    load_native,
    load_ros_industrial,
    save_native,
)
from handeye.io.poses import PRESETS
from helpers import DATASETS, SHARED_SETS, needs_datasets

FISHROS_I5 = SHARED_SETS["fishros_i5"]
FISHROS_I10 = SHARED_SETS["fishros_i10"]
REL = 0.20  # reproduce the README figures within 20 %

pytestmark = needs_datasets


def park_spread(T_base_flange: np.ndarray, T_cam_target: np.ndarray) -> tuple[float, float]:
    """Eye-in-hand closing spread after cv2 Park: (translation RMS about the mean in mm,
    mean rotation angle from the chordal mean in degrees) of T_base_target over the views."""
    import cv2

    R, t = cv2.calibrateHandEye(
        T_base_flange[:, :3, :3],  # gripper2base
        T_base_flange[:, :3, 3],
        T_cam_target[:, :3, :3],  # target2cam
        T_cam_target[:, :3, 3],
        method=cv2.CALIB_HAND_EYE_PARK,
    )
    T_flange_cam = np.eye(4)
    T_flange_cam[:3, :3], T_flange_cam[:3, 3] = R, t.ravel()
    T_base_target = T_base_flange @ T_flange_cam @ T_cam_target
    p = T_base_target[:, :3, 3]
    trans_mm = 1e3 * float(np.sqrt(np.mean(np.sum((p - p.mean(0)) ** 2, axis=1))))
    if np.linalg.det(R) < 0.5:  # the solver returned no rotation at all: data inconsistent
        return trans_mm, float("inf")
    rot = Rotation.from_matrix(T_base_target[:, :3, :3])
    rot_deg = float(np.degrees(np.mean((rot.mean().inv() * rot).magnitude())))
    return trans_mm, rot_deg


def assert_valid_metres(T: np.ndarray, name: str) -> None:
    """Rigid transforms with translations below 3 m (metres, not millimetres)."""
    check_pose_stack(T, name)
    assert np.all(np.linalg.det(T[:, :3, :3]) > 0.999999)
    assert np.max(np.linalg.norm(T[:, :3, 3], axis=1)) < 3.0


# ------------------------------------------------------------------ ROS-Industrial


def test_ric_10x10_loads() -> None:
    """ric_10x10: 15 eye-in-hand views with images, nominal intrinsics, the origin-dot grid."""
    d = load_dataset(DATASETS / "ric_10x10")
    assert detect_format(DATASETS / "ric_10x10") == "ros_industrial"
    assert (len(d), d.setup, d.T_cam_target) == (15, "eye_in_hand", None)
    assert_valid_metres(d.T_base_flange, "T_base_flange")
    assert all(p.is_file() for p in d.image_paths)
    assert d.view_names == [p.name for p in d.image_paths]
    assert set(d.view_names) == {f"{i}.png" for i in range(15)}
    np.testing.assert_allclose(d.camera["K"], [[550, 0, 320], [0, 550, 240], [0, 0, 1]])
    assert d.camera["image_size"] == (640, 480)
    assert np.all(d.camera["dist"] == 0)
    assert d.target == {
        "type": "circle_grid",
        "rows": 10,
        "cols": 10,
        "pitch_m": 0.0254,
        "asymmetric": False,
        "origin_marker": True,
    }
    assert set(d.extra["initial_guess"]) == {"T_flange_cam", "T_base_target"}
    # initial guess in the file: rotation about -90 deg about z
    guess = d.extra["initial_guess"]["T_flange_cam"]
    np.testing.assert_allclose(
        Rotation.from_matrix(guess[:3, :3]).as_rotvec(), [0, 0, -np.pi / 2], atol=1e-5
    )


def test_ric_pose_file_is_read_as_xyzw_quaternion() -> None:
    """poses/0.yaml of ric_10x10 gives T_base_flange[0]: built here from the quaternion formula."""
    d = load_ros_industrial(DATASETS / "ric_10x10" / "cal_data.yaml")
    i = d.view_names.index("0.png")
    x, y, z = 0.7169496300523684, 0.00330346692205527, 0.853313460465923
    qx, qy, qz, qw = (
        -0.01709391593413424,
        0.99974825023776,
        -0.01437638468984423,
        -0.002133951223335981,
    )
    n = np.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
    R = np.array(
        [
            [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
        ]
    )
    np.testing.assert_allclose(d.T_base_flange[i, :3, :3], R, atol=1e-12)
    np.testing.assert_allclose(d.T_base_flange[i, :3, 3], [x, y, z], atol=0)


def test_ric_charuco_loads_as_eye_to_hand() -> None:
    """ric_charuco: 16 eye-to-hand views, calibrated intrinsics, 5x7 ChArUco DICT_6X6_250."""
    d = load_dataset(DATASETS / "ric_charuco")
    assert (len(d), d.setup, d.T_cam_target) == (16, "eye_to_hand", None)
    assert_valid_metres(d.T_base_flange, "T_base_flange")
    assert d.camera["image_size"] == (1600, 1200)
    np.testing.assert_allclose(np.diag(d.camera["K"]), [1352.02747, 1356.14287, 1.0])
    np.testing.assert_allclose(d.camera["K"][:2, 2], [789.67065, 627.2995])
    assert d.target == {
        "type": "charuco",
        "squares_x": 5,
        "squares_y": 7,
        "square_m": 0.036195,
        "marker_m": 0.018256,
        "dictionary": "DICT_6X6_250",
    }
    assert set(d.extra["initial_guess"]) == {"T_base_cam", "T_flange_target"}
    # the camera stands about 1.3 m from the base, the board about 0.25 m from the flange
    assert 1.0 < np.linalg.norm(d.extra["initial_guess"]["T_base_cam"][:3, 3]) < 1.6
    assert np.linalg.norm(d.extra["initial_guess"]["T_flange_target"][:3, 3]) < 0.5


@pytest.mark.slow  # a whole OpenCV calibration of the 16 large images
def test_ric_charuco_eye_to_hand_frames_are_consistent() -> None:
    """ChArUco detections + cv2 Park (eye-to-hand: T_flange_base in the gripper2base slot) give a
    small spread of T_flange_target, the README's 11.3 mm / 1.11 deg within 20 %; treating the
    same data as eye-in-hand does not close."""
    import cv2

    d = load_dataset(DATASETS / "ric_charuco")
    t = d.target
    board = cv2.aruco.CharucoBoard(
        (t["squares_x"], t["squares_y"]),
        t["square_m"],
        t["marker_m"],
        cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, t["dictionary"])),
    )
    detector = cv2.aruco.CharucoDetector(board)
    keep, T_cam_target = [], []
    for i, path in enumerate(d.image_paths):
        corners, ids, _, _ = detector.detectBoard(cv2.imread(str(path), cv2.IMREAD_GRAYSCALE))
        if ids is None or len(ids) < 6:
            continue
        obj, img = board.matchImagePoints(corners, ids)
        ok, rvec, tvec = cv2.solvePnP(obj, img, d.camera["K"], d.camera["dist"])
        assert ok
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = cv2.Rodrigues(rvec)[0], tvec.ravel()
        keep.append(i)
        T_cam_target.append(T)
    assert len(keep) == 15 and d.view_names[2] == "2.png" and 2 not in keep
    T_cam_target = np.array(T_cam_target)
    T_flange_base = np.linalg.inv(d.T_base_flange[keep])
    # eye-to-hand through the eye-in-hand solver: the flange->base chain plays the robot role,
    # the constant it closes is T_flange_target, the solution is T_base_cam
    trans_mm, rot_deg = park_spread(T_flange_base, T_cam_target)
    assert trans_mm == pytest.approx(11.3, rel=REL)
    assert rot_deg == pytest.approx(1.11, rel=REL)
    wrong_mm, _ = park_spread(d.T_base_flange[keep], T_cam_target)
    assert wrong_mm > 5 * trans_mm


@pytest.mark.parametrize("name", ["ric_10x10", "ric_charuco"])
def test_ric_target_feeds_the_vision_module(name) -> None:
    """The reader's target dict is what handeye.vision.targets.target_from_dict reads."""
    from handeye.vision.targets import target_from_dict

    d = load_dataset(DATASETS / name)
    board = target_from_dict(d.target)
    assert board.n_points == {"ric_10x10": 100, "ric_charuco": 4 * 6}[name]


# ------------------------------------------------------------------ ETH streams


def test_ethz_loads_and_closes_like_the_readme() -> None:
    """ethz: every 25th camera pose, robot interpolated, offset 0: 68 views inside the robot span
    (camera row 0 precedes the robot stream and is dropped, with a note); Park spread
    4.5 mm / 0.50 deg within 20 %."""
    d = load_dataset(DATASETS / "ethz_robot_arm")
    assert detect_format(DATASETS / "ethz_robot_arm") == "ethz"
    assert (len(d), d.setup, d.image_paths, d.camera) == (68, "eye_in_hand", None, None)
    assert_valid_metres(d.T_base_flange, "T_base_flange")
    assert_valid_metres(d.T_cam_target, "T_cam_target")
    assert d.extra["dropped_t_cam_s"].size == 1
    assert any("dropped" in n for n in d.notes)
    trans_mm, rot_deg = park_spread(d.T_base_flange, d.T_cam_target)
    assert trans_mm == pytest.approx(4.5, rel=REL)
    assert rot_deg == pytest.approx(0.50, rel=REL)


def test_ethz_uninverted_camera_stream_does_not_close() -> None:
    """Negative control: using the camera rows un-inverted (T_target_cam as target2cam) leaves a
    spread of decimetres, so the reader's inversion is what makes the data consistent."""
    d = load_ethz(DATASETS / "ethz_robot_arm")
    wrong_mm, _ = park_spread(d.T_base_flange, np.linalg.inv(d.T_cam_target))
    assert wrong_mm > 100.0


def test_ethz_options() -> None:
    """every= and time_offset_s= change the views; outside='error' refuses to extrapolate."""
    ethz = SHARED_SETS["ethz"]
    robot = ethz / "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
    cam = ethz / "robot_arm_complete_bag_color_and_ir_target_ir.csv"
    d = load_ethz(robot, cam, every=100)
    assert len(d) == 17  # rows 0, 100, ..., 1700 minus row 0
    lo, hi = d.extra["robot_span_s"]
    assert np.all((d.extra["t_cam_s"] >= lo) & (d.extra["t_cam_s"] <= hi))
    with pytest.raises(
        DatasetError, match=r"line 1: camera time .* outside the robot stream's span"
    ):
        load_ethz(robot, cam, outside="error")
    shifted = load_ethz(robot, cam, every=100, time_offset_s=0.1)
    assert not np.allclose(shifted.T_base_flange[1], d.T_base_flange[0])


# ------------------------------------------------------------------ fishros


@pytest.mark.parametrize(
    "path, n, trans_mm, rot_deg", [(FISHROS_I5, 32, 4.4, 1.22), (FISHROS_I10, 27, 2.5, 0.43)]
)
def test_fishros_loads_and_closes_like_the_readme(path, n, trans_mm, rot_deg) -> None:
    """fishros i5 (32 pairs) and i10 (27): Park spread as in the README within 20 %."""
    d = load_dataset(path)
    assert detect_format(path) == "fishros"
    assert (len(d), d.setup) == (n, "eye_in_hand")
    assert_valid_metres(d.T_base_flange, "T_base_flange")
    assert_valid_metres(d.T_cam_target, "T_cam_target")
    got_mm, got_deg = park_spread(d.T_base_flange, d.T_cam_target)
    assert got_mm == pytest.approx(trans_mm, rel=REL)
    assert got_deg == pytest.approx(rot_deg, rel=REL)


def test_fishros_i10_skips_result_matrix_with_a_note() -> None:
    """The printed 4x4 result at the end of the i10 file is skipped and reported, not parsed."""
    d = load_fishros(FISHROS_I10)
    assert d.extra["skipped_lines"] == [56, 57, 58, 59]
    assert any("4 non-data line(s) skipped" in n for n in d.notes)
    assert load_fishros(FISHROS_I5).extra["skipped_lines"] == []


def test_fishros_i10_matches_the_repository_result() -> None:
    """Park on the loaded i10 pairs gives the X printed at the end of the file (t about
    -0.0244, 0.0126, 0.0737 m): the rows are T_base_flange and T_cam_target as claimed."""
    import cv2

    d = load_fishros(FISHROS_I10)
    R, t = cv2.calibrateHandEye(
        d.T_base_flange[:, :3, :3],
        d.T_base_flange[:, :3, 3],
        d.T_cam_target[:, :3, :3],
        d.T_cam_target[:, :3, 3],
        method=cv2.CALIB_HAND_EYE_PARK,
    )
    printed = np.array(
        [
            [-0.00705124, -0.99995872, -0.00573087, -0.02437743],
            [0.99996017, -0.00701966, -0.00551137, 0.01258223],
            [0.00547092, -0.0057695, 0.99996839, 0.07370314],
        ]
    )
    np.testing.assert_allclose(t.ravel(), printed[:, 3], atol=2e-4)
    np.testing.assert_allclose(R, printed[:, :3], atol=2e-3)


def test_fishros_wrong_euler_order_does_not_close() -> None:
    """Negative control: reading the angles as intrinsic XYZ instead of extrinsic xyz breaks the
    closure (the spread grows several-fold)."""
    from handeye.io.poses import PoseConvention, array_from_poses, poses_from_array

    d = load_fishros(FISHROS_I10)
    right = PoseConvention(rotation="euler", euler_seq="xyz", angle_unit="deg")
    wrong = PoseConvention(rotation="euler", euler_seq="XYZ", angle_unit="deg")
    Tb = poses_from_array(array_from_poses(d.T_base_flange, right), wrong)
    Tc = poses_from_array(array_from_poses(d.T_cam_target, right), wrong)
    good_mm, _ = park_spread(d.T_base_flange, d.T_cam_target)
    bad_mm, _ = park_spread(Tb, Tc)
    assert bad_mm > 5 * good_mm


# ------------------------------------------------------------------ native round trips


@pytest.mark.parametrize("which", ["ric_10x10", "fishros_i10", "ethz"])
@pytest.mark.parametrize("convention", ["native", "kuka", "ros"])
def test_native_round_trip_of_shared_sets(tmp_path, which, convention) -> None:
    """save_native then load_native (and load_dataset) reproduces the data set."""
    src = {
        "ric_10x10": lambda: load_dataset(DATASETS / "ric_10x10"),
        "fishros_i10": lambda: load_fishros(FISHROS_I10),
        "ethz": lambda: load_ethz(DATASETS / "ethz_robot_arm", every=200),
    }[which]()
    save_native(src, tmp_path / "out", convention=PRESETS[convention])
    assert detect_format(tmp_path / "out") == "native"
    got = load_native(tmp_path / "out")
    again = load_dataset(tmp_path / "out" / "dataset.yaml")
    for d in (got, again):
        assert (d.name, d.setup, d.view_names, d.notes) == (
            src.name,
            src.setup,
            src.view_names,
            src.notes,
        )
        np.testing.assert_allclose(d.T_base_flange, src.T_base_flange, atol=1e-9)
        if src.T_cam_target is None:
            assert d.T_cam_target is None
        else:
            np.testing.assert_allclose(d.T_cam_target, src.T_cam_target, atol=1e-9)
        assert d.target == src.target
        if src.camera is None:
            assert d.camera is None
        else:
            np.testing.assert_allclose(d.camera["K"], src.camera["K"])
            np.testing.assert_allclose(d.camera["dist"], src.camera["dist"])
            assert d.camera["image_size"] == src.camera["image_size"]
        if src.image_paths is None:
            assert d.image_paths is None
        else:
            assert [p.read_bytes() for p in d.image_paths] == [
                p.read_bytes() for p in src.image_paths
            ]
            assert all(tmp_path in p.parents for p in d.image_paths)
