"""Writing a calibration recording as a ROS bag (ROS 1 ``.bag`` or a ROS 2 bag folder).

What :func:`handeye.io.bag.load_bag` reads: ``/tf`` (sampled links), ``/tf_static``, images
(``sensor_msgs/Image``, ``mono8`` or ``bgr8``), ``sensor_msgs/CameraInfo`` (``plumb_bob``) and
board poses (``geometry_msgs/PoseStamped``). ``handeye demo`` writes its simulated capture
with it; the tests write their bags with it. Needs ``rosbags`` (a dependency of the package).
Seconds, metres; quaternions written ``(x, y, z, w)``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError
from handeye.geometry.so3 import quat_wxyz_from_matrix, quat_xyzw_from_wxyz

__all__ = ["BagContent", "write_bag"]

RAW = "sensor_msgs/msg/Image"
COMPRESSED = "sensor_msgs/msg/CompressedImage"

#: ROS 1's tf message, which rosbags' ROS 1 type store does not hold.
_TF_MSG = "geometry_msgs/TransformStamped[] transforms"


@dataclass
class BagContent:
    """The messages of a recording.

    Attributes
    ----------
    tf : list of (float, str, str, ndarray (4, 4))
        ``(time_s, parent, child, T_parent_child)`` on ``/tf``.
    tf_static : list of (str, str, ndarray (4, 4))
        ``(parent, child, T_parent_child)`` on ``/tf_static``, stamped at the first time.
    images : list of (float, ndarray)
        ``(time_s, image)``: uint8 (H, W) grey or (H, W, 3) BGR.
    camera : dict, optional
        ``K`` (3, 3), ``dist`` (5,), ``image_size`` (w, h): one CameraInfo per image.
    target_poses : list of (float, ndarray (4, 4))
        ``(time_s, T_cam_target)`` as PoseStamped.
    camera_frame : str
        ``frame_id`` of the images, camera_info and poses.
    compressed : bool
        Images as ``sensor_msgs/CompressedImage`` (PNG) on ``/camera/image_raw/compressed``
        instead of raw ``sensor_msgs/Image`` on ``/camera/image_raw``.
    """

    tf: list[tuple[float, str, str, NDArray[np.float64]]] = field(default_factory=list)
    tf_static: list[tuple[str, str, NDArray[np.float64]]] = field(default_factory=list)
    images: list[tuple[float, NDArray[np.uint8]]] = field(default_factory=list)
    camera: dict[str, Any] | None = None
    target_poses: list[tuple[float, NDArray[np.float64]]] = field(default_factory=list)
    camera_frame: str = "camera_optical_frame"
    compressed: bool = False


class _Messages:
    """Message builders over one rosbags type store."""

    def __init__(self, ros1: bool):
        from rosbags.typesys import Stores, get_types_from_msg, get_typestore

        self.ros1 = ros1
        self.store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
        if ros1:
            self.store.register(get_types_from_msg(_TF_MSG, "tf2_msgs/msg/TFMessage"))
        self.types = self.store.types

    def header(self, t: float, frame: str) -> Any:
        sec = int(np.floor(t))
        stamp = self.types["builtin_interfaces/msg/Time"](sec=sec, nanosec=round((t - sec) * 1e9))
        if self.ros1:
            return self.types["std_msgs/msg/Header"](seq=0, stamp=stamp, frame_id=frame)
        return self.types["std_msgs/msg/Header"](stamp=stamp, frame_id=frame)

    def transform(self, T: NDArray[np.float64]) -> tuple[Any, Any]:
        ty = self.types
        q = quat_xyzw_from_wxyz(quat_wxyz_from_matrix(T[:3, :3]))
        loc = ty["geometry_msgs/msg/Vector3"](x=T[0, 3], y=T[1, 3], z=T[2, 3])
        rot = ty["geometry_msgs/msg/Quaternion"](x=q[0], y=q[1], z=q[2], w=q[3])
        return loc, rot

    def tf(self, entries: Sequence[tuple[float, str, str, NDArray[np.float64]]]) -> Any:
        ty = self.types
        out = []
        for t, parent, child, T in entries:
            loc, rot = self.transform(T)
            out.append(
                ty["geometry_msgs/msg/TransformStamped"](
                    header=self.header(t, parent),
                    child_frame_id=child,
                    transform=ty["geometry_msgs/msg/Transform"](translation=loc, rotation=rot),
                )
            )
        return ty["tf2_msgs/msg/TFMessage"](transforms=out)

    def image(self, t: float, img: NDArray[np.uint8], frame: str) -> Any:
        h, w = img.shape[:2]
        c = 1 if img.ndim == 2 else img.shape[2]
        return self.types["sensor_msgs/msg/Image"](
            header=self.header(t, frame),
            height=h,
            width=w,
            encoding="mono8" if c == 1 else "bgr8",
            is_bigendian=0,
            step=w * c,
            data=np.ascontiguousarray(img, dtype=np.uint8).reshape(-1),
        )

    def compressed_image(self, t: float, img: NDArray[np.uint8], frame: str) -> Any:
        from handeye.vision.imageio import encode_png

        data = np.frombuffer(encode_png(img), dtype=np.uint8)
        return self.types["sensor_msgs/msg/CompressedImage"](
            header=self.header(t, frame), format="png", data=data
        )

    def camera_info(self, t: float, cam: dict[str, Any], frame: str) -> Any:
        K = np.asarray(cam["K"], dtype=float)
        P = np.hstack([K, np.zeros((3, 1))])
        w, h = cam["image_size"]
        keys = ("D", "K", "R", "P") if self.ros1 else ("d", "k", "r", "p")
        arrays = dict(
            zip(
                keys,
                (np.asarray(cam["dist"], float), K.ravel(), np.eye(3).ravel(), P.ravel()),
                strict=True,
            )
        )
        roi = self.types["sensor_msgs/msg/RegionOfInterest"](
            x_offset=0, y_offset=0, height=0, width=0, do_rectify=False
        )
        return self.types["sensor_msgs/msg/CameraInfo"](
            header=self.header(t, frame),
            height=h,
            width=w,
            distortion_model="plumb_bob",
            binning_x=0,
            binning_y=0,
            roi=roi,
            **arrays,
        )

    def pose(self, t: float, T: NDArray[np.float64], frame: str) -> Any:
        ty = self.types
        loc, rot = self.transform(T)
        point = ty["geometry_msgs/msg/Point"](x=loc.x, y=loc.y, z=loc.z)
        return ty["geometry_msgs/msg/PoseStamped"](
            header=self.header(t, frame),
            pose=ty["geometry_msgs/msg/Pose"](position=point, orientation=rot),
        )

    def serialize(self, msg: Any, msgtype: str) -> bytes:
        if self.ros1:
            return bytes(self.store.serialize_ros1(msg, msgtype))
        return bytes(self.store.serialize_cdr(msg, msgtype))


def write_bag(
    path: str | Path, content: BagContent, *, ros1: bool = False, storage: str = "sqlite3"
) -> Path:
    """Write ``content`` as a bag; returns its path.

    Parameters
    ----------
    path : str or Path
        A ``.bag`` file (``ros1=True``) or a ROS 2 bag folder; must not exist.
    content : BagContent
    ros1 : bool
        ROS 1 bag (format 2.0) instead of ROS 2.
    storage : {"sqlite3", "mcap"}
        ROS 2 storage plugin.

    Topics: ``/tf``, ``/tf_static``, ``/camera/image_raw`` (or ``.../compressed``),
    ``/camera/camera_info``, ``/target_pose``; each message's record time is its stamp.

    Raises
    ------
    DatasetError
        The rosbags library missing, or ``path`` existing.
    """
    path = Path(path)
    writer1, writer2, plugins = _import_writers(path)
    if path.exists():
        raise DatasetError(f"{path}: already exists; a bag is written only to a new path")
    m = _Messages(ros1)
    records = _records(m, content)
    records.sort(key=lambda r: r[0])
    if ros1:
        writer: Any = writer1(path)
    else:
        plugin = plugins.MCAP if storage == "mcap" else plugins.SQLITE3
        writer = writer2(path, version=9, storage_plugin=plugin)
    with writer:
        _write_records(writer, m, records)
    return path


#: One message of a bag: (record time s, topic, message type, message).
_Record = tuple[float, str, str, Any]


def _import_writers(path: Path) -> tuple[Any, Any, Any]:
    """rosbags' ROS 1 writer, ROS 2 writer and ROS 2 storage plugins, or a one-line error
    naming the extra."""
    try:
        from rosbags.rosbag1 import Writer as Writer1
        from rosbags.rosbag2 import StoragePlugin
        from rosbags.rosbag2 import Writer as Writer2
    except ImportError:
        raise DatasetError(
            f"{path}: writing ROS bags needs the rosbags library: pip install rosbags"
        ) from None
    return Writer1, Writer2, StoragePlugin


def _records(m: _Messages, content: BagContent) -> list[_Record]:
    """Every message of ``content``, unsorted: tf (one message per time), tf_static (at the
    first time), images with their camera_info, board poses."""
    fr = content.camera_frame
    records = _tf_records(m, content.tf)
    times = [r[0] for r in records] + [t for t, _ in content.images + content.target_poses]
    t0 = min(times) if times else 0.0
    if content.tf_static:
        static = [(t0, p, c, T) for p, c, T in content.tf_static]
        records.append((t0, "/tf_static", "tf2_msgs/msg/TFMessage", m.tf(static)))
    records += _image_records(m, content)
    for t, T in content.target_poses:
        records.append((t, "/target_pose", "geometry_msgs/msg/PoseStamped", m.pose(t, T, fr)))
    return records


def _tf_records(
    m: _Messages, tf: Sequence[tuple[float, str, str, NDArray[np.float64]]]
) -> list[_Record]:
    """One ``/tf`` message per distinct time (s) with that time's links, in first-seen order."""
    by_time: dict[float, list[tuple[float, str, str, NDArray[np.float64]]]] = {}
    for entry in tf:
        by_time.setdefault(entry[0], []).append(entry)
    return [(t, "/tf", "tf2_msgs/msg/TFMessage", m.tf(entries)) for t, entries in by_time.items()]


def _image_records(m: _Messages, content: BagContent) -> list[_Record]:
    """Per image, its raw or compressed image message and (with a camera) its camera_info."""
    fr = content.camera_frame
    records: list[_Record] = []
    for t, img in content.images:
        if content.compressed:
            msg = m.compressed_image(t, img, fr)
            records.append((t, "/camera/image_raw/compressed", COMPRESSED, msg))
        else:
            records.append((t, "/camera/image_raw", RAW, m.image(t, img, fr)))
        if content.camera is not None:
            info = m.camera_info(t, content.camera, fr)
            records.append((t, "/camera/camera_info", "sensor_msgs/msg/CameraInfo", info))
    return records


def _write_records(writer: Any, m: _Messages, records: Sequence[_Record]) -> None:
    """Write the records to an open writer, one connection per topic; record time = stamp, ns."""
    conns: dict[str, Any] = {}
    for t, topic, msgtype, msg in records:
        if topic not in conns:
            conns[topic] = writer.add_connection(topic, msgtype, typestore=m.store)
        writer.write(conns[topic], round(t * 1e9), m.serialize(msg, msgtype))
