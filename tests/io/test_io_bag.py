"""ROS bags: tf trees, still views, images and camera_info, board pose topics, ROS 1 and 2."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from handeye.errors import DatasetError
from handeye.geometry.se3 import invert, make_transform, pose_distance
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.io.bag import load_bag
from handeye.io.ros_images import image_array
from handeye.io.tf_tree import TfTree
from handeye.simulation import CameraModel, SimBoard, default_ground_truth, random_camera_poses
from handeye.simulation.render import render_view
from handeye.simulation.streams import stop_and_go, wobble
from helpers import EXACT_TOL

pytest.importorskip("rosbags")

from handeye.io.bag_write import BagContent, write_bag  # noqa: E402

#: A small camera, so that renders and detection stay fast.
CAMERA = CameraModel(320, 256, 300.0, 300.0, 160.5, 127.5, (-0.05, 0.01, 0.0, 0.0, 0.0))
OFFSET = make_transform(matrix_from_rotvec([0.0, 0.0, 0.3]), [0.0, 0.0, 0.1])  # link6 -> tool0


def _truth(n: int, rng: np.random.Generator):
    """Stop-and-go flange poses through n views and the (X, Y) of an eye-in-hand setup."""
    X, Y = default_ground_truth("eye_in_hand")
    F = Y @ random_camera_poses(n, rng, distance_m=(0.45, 0.55)) @ invert(X)
    return stop_and_go(F, dwell_s=0.4, move_s=0.3), X, Y


def _tf(motion, rate_hz: float = 50.0):
    t = np.arange(0.0, motion.duration_s + 1e-9, 1.0 / rate_hz)
    link6 = motion.pose_at(t) @ invert(OFFSET)
    return [(float(a), "/base_link", "link6", T) for a, T in zip(t, link6, strict=True)]


def _poses_content(motion, X, Y, rate_hz=30.0, shift_s=0.0) -> BagContent:
    """tf and board poses; a board pose stamped t shows the robot at t + shift_s."""
    t = np.arange(0.02, motion.duration_s - 0.05, 1.0 / rate_hz)
    C = invert(motion.pose_at(t + shift_s) @ X) @ Y
    return BagContent(
        tf=_tf(motion),
        tf_static=[("link6", "tool0", OFFSET)],
        target_poses=list(zip(t, C, strict=True)),
    )


def test_tf_lookup_matches_exact_chain():
    """A two-link chain with a static link and a common ancestor is looked up exactly between
    samples (motions that slerp / linear interpolation reproduce), in both directions."""
    w, v = np.array([0.1, -0.3, 0.5]), np.array([0.2, 0.05, -0.1])  # rad/s, m/s: constant

    def link(t):
        return make_transform(matrix_from_rotvec(np.outer(t, w)), np.outer(t, v) + [0.3, 0, 0.2])

    ts = np.arange(0.0, 2.01, 0.1)
    static_cam = make_transform(matrix_from_rotvec([0.2, 0.1, 0.0]), [0.5, 0.4, 0.3])
    samples = [(t, "base", "link1", T, False) for t, T in zip(ts, link(ts), strict=True)]
    samples += [(0.0, "link1", "tool0", OFFSET, True), (0.0, "/base", "/cam", static_cam, True)]
    tree = TfTree(samples)
    tq = np.array([0.05, 0.333, 1.999])
    exact = link(tq) @ OFFSET
    ang, dist = pose_distance(tree.lookup("base", "tool0", tq), exact)
    assert ang.max() < EXACT_TOL and dist.max() < EXACT_TOL
    ang, dist = pose_distance(tree.lookup("cam", "tool0", tq), invert(static_cam) @ exact)
    assert ang.max() < EXACT_TOL and dist.max() < EXACT_TOL
    ang, dist = pose_distance(tree.lookup("tool0", "base", tq), invert(exact))
    assert ang.max() < EXACT_TOL and dist.max() < EXACT_TOL
    wq, vq = tree.speeds("base", "link1", tq[:2], 0.04)
    np.testing.assert_allclose(wq, np.linalg.norm(w), rtol=1e-9)
    np.testing.assert_allclose(vq, np.linalg.norm(v), rtol=1e-9)


def test_tf_errors_name_the_problem():
    """Unknown frames list the known ones, two parents and extrapolation are refused."""
    T = np.eye(4)
    tree = TfTree([(0.0, "base", "a", T, False), (1.0, "base", "a", T, False)])
    with pytest.raises(DatasetError, match=r"no frame 'tool0'; frames in the bag: a, base"):
        tree.lookup("base", "tool0", [0.5])
    with pytest.raises(DatasetError, match=r"base -> a: t_query\[0\] = 2.0 s is outside"):
        tree.lookup("base", "a", [2.0])
    with pytest.raises(DatasetError, match="frame a has two parents, base and other"):
        TfTree([(0.0, "base", "a", T, True), (0.0, "other", "a", T, False)])


@pytest.mark.parametrize("kind", ["ros1", "mcap"])
def test_pose_topic_bag_gives_still_views_exactly(tmp_path, rng, kind):
    """ROS 1 and ROS 2 (mcap) bags with a board pose topic: one view per stop, robot poses
    exact at the frames' stamps, and X recovered exactly."""
    from handeye.calibration import calibrate

    motion, X, Y = _truth(5, rng)
    name = "cap.bag" if kind == "ros1" else "cap"
    bag = write_bag(
        tmp_path / name, _poses_content(motion, X, Y), ros1=kind == "ros1", storage=kind
    )
    ds = load_bag(bag, target_pose_topic="/target_pose", flange_frame="tool0")
    assert ds.n_views == 5 and ds.T_cam_target is not None
    t = ds.extra["t_frame_s"]
    assert motion.is_still(t).all()
    ang, dist = pose_distance(ds.T_base_flange, motion.pose_at(t))
    assert ang.max() < 1e-7 and dist.max() < 1e-7  # float32-free; quaternions round-trip
    res = calibrate(ds.T_base_flange, ds.T_cam_target, "eye_in_hand")
    ang, dist = pose_distance(res.X, X)
    assert ang < 1e-6 and dist < 1e-6
    assert "frames considered" in ds.notes[0] and "5 stops" in ds.notes[0]


def test_still_selection_keeps_only_frames_far_from_motion(tmp_path, rng):
    """A frame is kept as still only when the robot is still over +-33 ms around it (the window
    clipped to the recording); every frame in a move is left out, and the counts add up."""
    motion, X, Y = _truth(4, rng)
    bag = write_bag(tmp_path / "b", _poses_content(motion, X, Y))
    ds = load_bag(bag, target_pose_topic="/target_pose")
    still = ds.extra["still"]
    n = ds.extra["n_frames"]
    t = np.arange(0.02, motion.duration_s - 0.05, 1.0 / 30.0)[:n]
    margin = np.ones(n, bool)
    for d in np.linspace(-0.033, 0.033, 7):
        margin &= motion.is_still(np.clip(t + d, 0.0, motion.duration_s))
    np.testing.assert_array_equal(still.keep, margin)
    assert still.n_moving + int(still.keep.sum()) == n and still.n_moving > 0


def test_bag_all_in_motion_is_one_clear_error(tmp_path, rng):
    """A recording whose robot never stops is refused with the slowest frame's speeds."""
    w = wobble(make_transform(np.eye(3), [0.5, 0.0, 0.5]), rng)
    t = np.arange(0.0, 3.0, 0.02)
    content = BagContent(
        tf=[(float(a), "base_link", "tool0", T) for a, T in zip(t, w.pose_at(t), strict=True)],
        target_poses=[(float(a), np.eye(4)) for a in t[5:-5:3]],
    )
    bag = write_bag(tmp_path / "moving", content)
    with pytest.raises(DatasetError, match=r"all \d+ images were taken while the robot moved"):
        load_bag(bag, target_pose_topic="/target_pose")


@pytest.mark.parametrize("compressed", [False, True])
def test_image_bag_round_trip_with_camera_info(tmp_path, rng, compressed):
    """A ROS 2 bag of rendered images (raw or PNG-compressed) and camera_info: the kept frames
    are written with the rendered pixels, the camera is camera_info's, names and files agree."""
    motion, X, Y = _truth(3, rng)
    board = SimBoard()
    t = np.arange(0.05, motion.duration_s - 0.05, 0.1)
    imgs = []
    for T in invert(motion.pose_at(t) @ X) @ Y:
        imgs.append(render_view(board, CAMERA, T, rng, blur=0.6, noise_sigma=1.0))
    content = BagContent(
        tf=_tf(motion),
        tf_static=[("link6", "tool0", OFFSET)],
        images=list(zip(t, imgs, strict=True)),
        camera={"K": CAMERA.K, "dist": CAMERA.dist_coeffs, "image_size": CAMERA.image_size},
        compressed=compressed,
    )
    bag = write_bag(tmp_path / "img", content)
    target = board.chessboard().to_dict()
    ds = load_bag(
        bag,
        image_topic="/camera/image_raw" + ("/compressed" if compressed else ""),
        camera_info_topic="/camera/camera_info",
        target=target,
        image_dir=tmp_path / "out",
    )
    assert ds.n_views == 3 and ds.image_paths is not None
    assert [p.name for p in ds.image_paths] == ds.view_names
    np.testing.assert_array_equal(ds.camera["K"], CAMERA.K)
    np.testing.assert_array_equal(ds.camera["dist"], CAMERA.dist_coeffs)
    assert ds.camera["image_size"] == CAMERA.image_size
    from handeye.vision import read_image

    for p, tk in zip(ds.image_paths, ds.extra["t_frame_s"], strict=True):
        k = int(np.argmin(np.abs(t - tk)))
        np.testing.assert_array_equal(read_image(p), imgs[k])


def test_bag_errors(tmp_path, rng, monkeypatch):
    """A missing topic lists the bag's topics; images need a target; no rosbags names the
    extra to install."""
    motion, X, Y = _truth(3, rng)
    bag = write_bag(tmp_path / "b", _poses_content(motion, X, Y))
    with pytest.raises(DatasetError, match=r"no topic '/pose'.*/target_pose \(geometry_msgs"):
        load_bag(bag, target_pose_topic="/pose")
    with pytest.raises(DatasetError, match="images need a target description"):
        load_bag(bag, image_topic="/target_pose", image_dir=tmp_path)
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    with pytest.raises(DatasetError, match=r"needs the rosbags library: pip install rosbags"):
        load_bag(bag, target_pose_topic="/target_pose")


def test_image_array_decodes_encodings():
    """rgb8 is turned to BGR, mono16 scaled to 8 bits, Bayer refused."""

    class Msg:
        def __init__(self, enc, data, c, h=2, w=3, big=0):
            self.encoding, self.height, self.width = enc, h, w
            self.step, self.is_bigendian, self.data = w * c, big, data

    rgb = np.arange(18, dtype=np.uint8).reshape(2, 3, 3)
    np.testing.assert_array_equal(image_array(Msg("rgb8", rgb.tobytes(), 3)), rgb[..., ::-1])
    m16 = np.array([[0, 1000, 2000], [4000, 0, 0]], dtype="<u2")
    out = image_array(Msg("mono16", m16.tobytes(), 2))
    np.testing.assert_array_equal(out, np.round(m16 * 255.0 / 4000).astype(np.uint8))
    with pytest.raises(DatasetError, match="encoding 'bayer_rggb8' is not supported"):
        image_array(Msg("bayer_rggb8", b"\0" * 6, 1))


def test_bag_time_offset_auto_recovers_shift(tmp_path, rng):
    """--time-offset auto on a stop-and-go bag with a board pose topic recovers a 40 ms camera
    clock offset within 2 ms."""
    motion, X, Y = _truth(6, rng)
    bag = write_bag(tmp_path / "b", _poses_content(motion, X, Y, shift_s=0.04))
    ds = load_bag(bag, target_pose_topic="/target_pose", time_offset_s="auto")
    est = ds.extra["time_offset"]
    assert abs(est.offset_s - 0.04) < 2e-3
    assert abs(ds.extra["time_offset_s"] - 0.04) < 2e-3
    # Each stage its own bar: reading the bag, then the offset search, each ending complete.
    ticks: list[tuple[str, int, int]] = []
    load_bag(
        bag, target_pose_topic="/target_pose", time_offset_s="auto",
        progress=lambda s, i, n: ticks.append((s, i, n)),
    )  # fmt: skip
    stages = [s for k, (s, _, _) in enumerate(ticks) if k == 0 or ticks[k - 1][0] != s]
    assert stages == ["read bag", "time offset"]
    for stage in stages:
        last = [t for t in ticks if t[0] == stage][-1]
        assert last[1] == last[2] > 0


def test_is_bag_and_detect_format(tmp_path, rng):
    """A ROS 2 bag folder and a ROS 1 file are detected as bags by load_dataset's detection."""
    from handeye.io.loaders import detect_format

    motion, X, Y = _truth(3, rng)
    folder = write_bag(tmp_path / "r2", _poses_content(motion, X, Y))
    assert detect_format(folder) == "rosbag"
    assert detect_format(Path(write_bag(tmp_path / "r1.bag", BagContent(), ros1=True))) == "rosbag"


@pytest.mark.slow
def test_image_bag_time_offset_auto(tmp_path, rng):
    """--time-offset auto on a 30 Hz bag of rendered images (the board detected in every
    frame, camera_info's intrinsics) recovers a -50 ms offset within 2 ms."""
    X, Y = default_ground_truth("eye_in_hand")
    F = Y @ random_camera_poses(3, rng, distance_m=(0.35, 0.45)) @ invert(X)
    motion = stop_and_go(F, dwell_s=0.2, move_s=0.4)
    board = SimBoard()
    t = np.arange(0.06, motion.duration_s, 1 / 30)
    shown = t - 0.05  # the robot time each image shows
    C = invert(motion.pose_at(shown) @ X) @ Y
    # One render per stop serves its still frames (same pose); each moving frame is rendered.
    stops = [render_view(board, CAMERA, T, rng, blur=0.6) for T in invert(F @ X) @ Y]
    still = motion.is_still(shown)
    stop_of = np.minimum((shown // 0.6).astype(int), 2)
    imgs = [
        stops[k] if s else render_view(board, CAMERA, T, rng, blur=0.6)
        for T, s, k in zip(C, still, stop_of, strict=True)
    ]
    content = BagContent(
        tf=_tf(motion, 100.0),
        tf_static=[("link6", "tool0", OFFSET)],
        images=list(zip(t, imgs, strict=True)),
        camera={"K": CAMERA.K, "dist": CAMERA.dist_coeffs, "image_size": CAMERA.image_size},
        compressed=True,
    )
    bag = write_bag(tmp_path / "img", content)
    ds = load_bag(
        bag,
        image_topic="/camera/image_raw/compressed",
        camera_info_topic="/camera/camera_info",
        target=board.chessboard().to_dict(),
        image_dir=tmp_path / "out",
        time_offset_s="auto",
    )
    assert abs(ds.extra["time_offset"].offset_s + 0.05) < 2e-3
    assert ds.n_views == 3
