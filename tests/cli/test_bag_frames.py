"""The frames a bag already names: bags written with rosbags directly (not the project's own
writer) the way a UR-like robot records them (a /tf chain of 6 moving links, /tf_static with
the flange, the camera driver's camera_link -> camera_color_optical_frame and, in some, a CAD
mount), ROS 1 and ROS 2; ``handeye calibrate`` publishes the camera where tf takes it, checked
against the truth."""

from __future__ import annotations

import json
import re

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from handeye.cli.main import main
from handeye.geometry.se3 import invert, make_transform, pose_distance
from handeye.geometry.so3 import matrix_from_rotvec, quat_wxyz_from_matrix
from handeye.io.ros import REPLACES_NOTE, ROS_FILES
from handeye.simulation import default_ground_truth, random_camera_poses
from handeye.simulation.streams import stop_and_go

pytest.importorskip("rosbags")

OPTICAL = "camera_color_optical_frame"
#: The camera driver's camera_link -> optical frame (a RealSense's: 15 mm along y, then the
#: optical rotation rpy (-90, 0, -90) deg).
T_LINK_OPT = make_transform(
    Rotation.from_euler("xyz", [-90, 0, -90], degrees=True).as_matrix(), [0.0, 0.015, 0.0]
)
#: The UR description's wrist_3_link -> tool0 (fixed).
T_W3_TOOL0 = make_transform(matrix_from_rotvec([0.0, 0.0, np.pi / 2]), [0.0, 0.0, 0.0823])
#: What a CAD model gets wrong about the mount: 3 mm and 0.5 degrees.
CAD_ERROR = make_transform(matrix_from_rotvec(np.radians([0.5, 0.0, 0.0])), [0.003, 0.0, 0.0])
LINKS = ("shoulder_link", "upper_arm_link", "forearm_link", "wrist_1_link", "wrist_2_link")
TIME_OFFSET_S = 0.025  # the camera's clock runs 25 ms behind the robot's


def _robot_links(F: np.ndarray, t: np.ndarray) -> list[tuple[float, str, str, np.ndarray]]:
    """/tf samples of a 6-link chain base_link -> ... -> wrist_3_link whose product, with the
    static wrist_3_link -> tool0, is the flange pose F (M, 4, 4) at times t."""
    rng = np.random.default_rng(3)
    twists = rng.normal(0.0, 0.2, (len(LINKS), 3))
    offsets = rng.normal(0.0, 0.1, (len(LINKS), 3))
    out, parent = [], "base_link"
    T_chain = np.broadcast_to(np.eye(4), (len(t), 4, 4))
    for name, w, o in zip(LINKS, twists, offsets, strict=True):
        link = make_transform(matrix_from_rotvec(np.outer(t, w)), np.broadcast_to(o, (len(t), 3)))
        out += [(float(a), parent, name, T) for a, T in zip(t, link, strict=True)]
        T_chain, parent = T_chain @ link, name
    last = invert(T_chain) @ F @ invert(T_W3_TOOL0)
    out += [(float(a), parent, "wrist_3_link", T) for a, T in zip(t, last, strict=True)]
    return out


class _Messages:
    """Message builders over rosbags' own type store (ROS 1 Noetic or ROS 2 Humble)."""

    def __init__(self, ros1: bool):
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self.ros1 = ros1
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        if ros1:
            tf_def = "geometry_msgs/TransformStamped[] transforms"
            self.store.register(get_types_from_msg(tf_def, "tf2_msgs/msg/TFMessage"))
        self.ty = self.store.types

    def header(self, t, frame):
        sec = int(np.floor(t))
        stamp = self.ty["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
        extra = {"seq": 0} if self.ros1 else {}
        return self.ty["std_msgs/msg/Header"](stamp=stamp, frame_id=frame, **extra)

    def quat(self, T):
        w, x, y, z = quat_wxyz_from_matrix(T[:3, :3])
        return self.ty["geometry_msgs/msg/Quaternion"](x=x, y=y, z=z, w=w)

    def tf(self, entries):
        out = []
        for t, parent, child, T in entries:
            v = self.ty["geometry_msgs/msg/Vector3"](x=T[0, 3], y=T[1, 3], z=T[2, 3])
            tr = self.ty["geometry_msgs/msg/Transform"](translation=v, rotation=self.quat(T))
            out.append(
                self.ty["geometry_msgs/msg/TransformStamped"](
                    header=self.header(t, parent), child_frame_id=child, transform=tr
                )
            )
        return self.ty["tf2_msgs/msg/TFMessage"](transforms=out)

    def pose(self, t, T):
        point = self.ty["geometry_msgs/msg/Point"](x=T[0, 3], y=T[1, 3], z=T[2, 3])
        pose = self.ty["geometry_msgs/msg/Pose"](position=point, orientation=self.quat(T))
        return self.ty["geometry_msgs/msg/PoseStamped"](header=self.header(t, OPTICAL), pose=pose)

    def serialize(self, msg, msgtype):
        if self.ros1:
            return self.store.serialize_ros1(msg, msgtype)
        return self.store.serialize_cdr(msg, msgtype)


def _write(path, ros1: bool, tf, tf_static, poses) -> None:
    """A bag written with rosbags itself: /tf and /tf_static (tf2_msgs/TFMessage) and the
    board's pose in the camera (geometry_msgs/PoseStamped, frame id the optical frame)."""
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import Writer as Writer2

    m = _Messages(ros1)
    by_time: dict[float, list] = {}
    for entry in tf:
        by_time.setdefault(entry[0], []).append(entry)
    t0 = min(by_time)
    records = [(t, "/tf", "tf2_msgs/msg/TFMessage", m.tf(e)) for t, e in by_time.items()]
    static = [(t0, p, c, T) for p, c, T in tf_static]
    records.append((t0, "/tf_static", "tf2_msgs/msg/TFMessage", m.tf(static)))
    records += [(t, "/target_pose", "geometry_msgs/msg/PoseStamped", m.pose(t, T))
                for t, T in poses]  # fmt: skip
    records.sort(key=lambda r: r[0])
    writer = Writer1(path) if ros1 else Writer2(path, version=9)
    with writer:
        conns = {}
        for t, topic, msgtype, msg in records:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=m.store)
            writer.write(conns[topic], int(t * 1e9), m.serialize(msg, msgtype))


def _bag(tmp_path, ros1: bool, mount: str | None):
    """A bag of 7 stops of an eye-in-hand capture; ``mount``: the frame the tf_static CAD mount
    hangs camera_link from (None: no mount, as when the driver alone publishes). Returns the
    bag and X = T_tool0_optical."""
    rng = np.random.default_rng(5)
    X, Y = default_ground_truth("eye_in_hand")
    motion = stop_and_go(Y @ random_camera_poses(7, rng) @ invert(X), 0.4, 0.3)
    t_r = np.arange(0.0, motion.duration_s, 0.02)
    t_c = np.arange(0.05, motion.duration_s - 0.1, 1 / 30)
    # A pose stamped t by the camera shows the robot at t + 25 ms.
    C = invert(motion.pose_at(t_c + TIME_OFFSET_S) @ X) @ Y
    static = [("wrist_3_link", "tool0", T_W3_TOOL0), ("camera_link", OPTICAL, T_LINK_OPT)]
    if mount is not None:
        T_mount_link = X @ invert(T_LINK_OPT) @ CAD_ERROR
        if mount == "wrist_3_link":
            T_mount_link = T_W3_TOOL0 @ T_mount_link
        static.append((mount, "camera_link", T_mount_link))
    path = tmp_path / ("capture.bag" if ros1 else "capture")
    poses = list(zip(t_c, C, strict=True))
    _write(path, ros1, _robot_links(motion.pose_at(t_r), t_r), static, poses)
    return path, X


def _calibrate(bag, tmp_path, *extra: str) -> tuple[int, dict | None]:
    out = tmp_path / "out"
    argv = ["calibrate", str(bag), "--target-pose-topic", "/target_pose", "--out", str(out)]
    argv += ["--time-offset", str(TIME_OFFSET_S), "--no-heldout", "--no-html", "--quiet"]
    argv += ["--refiner", "lsq-pose", *extra]
    code = main(argv)
    result = out / "result.json"
    return code, json.loads(result.read_text()) if result.is_file() else None


def _published(result: dict) -> tuple[str, str, np.ndarray]:
    ros = result["ros"]
    return ros["parent_frame"], ros["child_frame"], np.array(ros["T_parent_child"]["matrix"])


def _close(T: np.ndarray, ref: np.ndarray) -> None:
    """Within 0.1 mm and 0.1 mrad: noise-free poses, taken at stops of a robot sampled at 50 Hz."""
    rot, pos = pose_distance(T, ref)
    assert pos < 1e-4 and rot < 1e-4, (pos, rot)


@pytest.mark.parametrize("ros1", [False, True], ids=["ros2", "ros1"])
def test_driver_frames_publish_camera_link(tmp_path, ros1):
    """The images' frame is camera_color_optical_frame, whose parent camera_link the driver
    publishes: the files publish tool0 -> camera_link at X @ inv(T_link_opt), the truth, so
    the optical frame keeps its one parent."""
    bag, X = _bag(tmp_path, ros1, mount=None)
    code, result = _calibrate(bag, tmp_path)
    assert code == 0 and result is not None
    parent, child, T = _published(result)
    assert (parent, child) == ("tool0", "camera_link")
    _close(T, X @ invert(T_LINK_OPT))
    assert any("publishing tool0 -> camera_link" in n for n in result["notes"])
    assert not any(
        REPLACES_NOTE in (tmp_path / "out" / f).read_text() for f, _ in ROS_FILES.values()
    )


@pytest.mark.parametrize("mount", ["tool0", "wrist_3_link"])
def test_cad_mount_is_replaced_and_compared(tmp_path, mount, capsys):
    """A CAD mount <mount> -> camera_link in /tf_static (3 mm, 0.5 deg off): the files publish
    that same link with the calibrated transform (never a second parent), and the output says
    how far the CAD mount is from the calibration."""
    bag, X = _bag(tmp_path, False, mount=mount)
    code, result = _calibrate(bag, tmp_path)
    assert code == 0 and result is not None
    parent, child, T = _published(result)
    assert (parent, child) == (mount, "camera_link")
    truth = X @ invert(T_LINK_OPT)
    _close(T, T_W3_TOOL0 @ truth if mount == "wrist_3_link" else truth)
    note = next(n for n in result["notes"] if "CAD mount" in n)
    mm, deg = (float(v) for v in re.findall(r"([0-9.]+) (?:mm|deg)", note)[-2:])
    assert abs(mm - 3.0) < 0.05 and abs(deg - 0.5) < 0.01, note
    # Every ROS file says to remove the CAD mount it replaces (xacro'd into a robot that keeps
    # it, camera_link would get two parents).
    for kind, (name, _) in ROS_FILES.items():
        assert REPLACES_NOTE in (tmp_path / "out" / name).read_text(), kind


def test_a_frame_with_a_parent_is_never_given_a_second(tmp_path, capsys):
    """--camera-frame camera_color_optical_frame, whose parent in the bag's tf is camera_link:
    refused in one line before any work, nothing written; --camera-frame camera_link (above the
    images' frame) publishes it through the tree's camera_link -> optical."""
    bag, X = _bag(tmp_path, False, mount=None)
    code, result = _calibrate(bag, tmp_path, "--camera-frame", OPTICAL)
    err = capsys.readouterr().err
    assert code == 1 and result is None
    assert err.count("\n") == 1 and "already gives it the parent camera_link" in err
    code, result = _calibrate(bag, tmp_path, "--camera-frame", "camera_link")
    assert code == 0 and result is not None
    parent, child, T = _published(result)
    assert (parent, child) == ("tool0", "camera_link")
    _close(T, X @ invert(T_LINK_OPT))


def _origin(T: np.ndarray) -> str:
    rpy = Rotation.from_matrix(T[:3, :3]).as_euler("xyz")
    return (f'<origin xyz="{" ".join(map(repr, T[:3, 3].tolist()))}" '
            f'rpy="{" ".join(map(repr, rpy.tolist()))}"/>')  # fmt: skip


def test_a_urdf_gives_the_same_frames_for_any_data_set(tmp_path):
    """A pose table (no tf of its own) with --camera-urdf FILE --optical-frame NAME: the URDF's
    fixed joints are the tree, ruled as a bag's tf is: its CAD mount tool0 -> camera_link is
    replaced by the calibrated link (the truth) and its distance from the calibration said."""
    from handeye.io import Dataset, save_native
    from handeye.kinematics import UR5E
    from urdf_samples import model_urdf

    rng = np.random.default_rng(5)
    X, Y = default_ground_truth("eye_in_hand")
    F = Y @ random_camera_poses(8, rng) @ invert(X)
    data = Dataset(name="poses", setup="eye_in_hand", T_base_flange=F,
                   T_cam_target=invert(F @ X) @ Y, image_paths=None,
                   view_names=[f"v{i}" for i in range(8)], camera=None, target=None,
                   source=tmp_path / "ds")  # fmt: skip
    save_native(data, tmp_path / "ds")
    text = model_urdf(UR5E, "ur5e").replace("</robot>", "")
    text += '<link name="camera_link"/><link name="camera_color_optical_frame"/>'
    mount = X @ invert(T_LINK_OPT) @ CAD_ERROR
    text += (f'<joint name="cam_mount" type="fixed"><parent link="tool0"/>'
             f'<child link="camera_link"/>{_origin(mount)}</joint>'
             f'<joint name="cam_opt" type="fixed"><parent link="camera_link"/>'
             f'<child link="{OPTICAL}"/>{_origin(T_LINK_OPT)}</joint></robot>')  # fmt: skip
    urdf = tmp_path / "cell.urdf"
    urdf.write_text(text)
    out = tmp_path / "out"
    argv = ["calibrate", str(tmp_path / "ds"), "--out", str(out), "--camera-urdf", str(urdf),
            "--optical-frame", OPTICAL, "--no-heldout", "--no-html", "--quiet",
            "--refiner", "lsq-pose"]  # fmt: skip
    assert main(argv) == 0
    result = json.loads((out / "result.json").read_text())
    parent, child, T = _published(result)
    assert (parent, child) == ("tool0", "camera_link")
    _close(T, X @ invert(T_LINK_OPT))
    note = next(n for n in result["notes"] if "CAD mount" in n)
    mm, deg = (float(v) for v in re.findall(r"([0-9.]+) (?:mm|deg)", note)[-2:])
    assert abs(mm - 3.0) < 0.05 and abs(deg - 0.5) < 0.01, note
