"""Reader of ROS bags (ROS 1 ``.bag``; ROS 2 folders or ``.db3`` / ``.mcap`` files) as data sets.

Read with the pure-Python ``rosbags`` library (a dependency of the package; no ROS install). A
bag of a calibration holds ``/tf`` and ``/tf_static`` (the robot's links), the camera's images
(``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage``) and its model
(``sensor_msgs/CameraInfo``), or instead the board poses of a tracker or marker node
(``geometry_msgs/PoseStamped`` or ``TransformStamped``: the board's pose in the camera,
``T_cam_target``). Per frame (image or board pose), stamped ``t`` by its header:

- ``T_base_flange`` is the tf chain from ``base_frame`` to ``flange_frame`` looked up at
  ``t + time_offset_s`` (:class:`~handeye.io.tf_tree.TfTree`: each sampled link interpolated,
  slerp and linear, never extrapolated: frames outside the chain's span are left out, counted);
- the frame is kept only where the robot was still (:mod:`handeye.io.still_views`: the model,
  the limits); consecutive still frames are one stop of the robot unless its poses at the two
  differ (:func:`~handeye.io.still_views.stop_middles`: one pose per stop gives one view per
  stop), and each stop gives one view, its middle frame (the farthest from the motion on either
  side);
- kept images are written to ``image_dir`` (compressed ones as they are, raw ones as PNG) and
  detected later by the pipeline, with the camera from camera_info (``plumb_bob`` and
  ``rational_polynomial`` are OpenCV's order; ``K`` pixels).

Quaternions in the messages are ``(x, y, z, w)``; translations metres; stamps seconds.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError, HandEyeError, listing
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_quat_wxyz, quat_wxyz_from_xyzw
from handeye.io.dataset import Dataset
from handeye.io.ros_images import write_image_message
from handeye.io.still_views import (
    MAX_ANGULAR_DEG_S,
    MAX_LINEAR_MM_S,
    TIMING_ERROR_S,
    select_still,
    stop_middles,
)
from handeye.io.tf_tree import TfTree, frame_name
from handeye.setup import Setup

if TYPE_CHECKING:
    from handeye.io.time_offset import TimeOffset

__all__ = ["BAG_SUFFIXES", "BagStreams", "is_bag", "load_bag", "read_bag_streams"]


#: Fewest stops (views) a bag must hold: a hand-eye calibration needs 3 views.
MIN_STOPS = 3

#: Suffixes of a bag given as one file (a ROS 2 bag may also be its folder).
BAG_SUFFIXES = (".bag", ".db3", ".mcap")

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
POSE_TYPES = ("geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/TransformStamped")
CAMERA_INFO_TYPE = "sensor_msgs/msg/CameraInfo"
TF_TYPE = "tf2_msgs/msg/TFMessage"

#: camera_info distortion models whose coefficients are in OpenCV's order.
OPENCV_MODELS = ("plumb_bob", "rational_polynomial", "")


def is_bag(path: str | Path) -> bool:
    """Whether ``path`` is a bag: a file with a suffix of :data:`BAG_SUFFIXES`, or a ROS 2 bag
    folder (``metadata.yaml`` beside ``.db3`` or ``.mcap`` files)."""
    p = Path(path)
    if p.is_file():
        return p.suffix in BAG_SUFFIXES
    return (p / "metadata.yaml").is_file() and any(
        f.suffix in (".db3", ".mcap") for f in p.iterdir()
    )


#: Longest part of a bag library's own message quoted in an error (a damaged bag's can be long).
_DETAIL_CHARS = 160


@contextmanager
def _bag_errors(path: Path) -> Iterator[None]:
    """Every exception the bag library raises on a bag's structure (``rosbags``' own errors,
    and the ``UnicodeDecodeError``, ``struct.error``, ``KeyError``, ``MemoryError``, ... that
    random or truncated bytes provoke deep in it) as one DatasetError naming the file."""
    try:
        yield
    except HandEyeError:
        raise
    except Exception as exc:
        detail = " ".join(str(exc).split())[:_DETAIL_CHARS]
        raise DatasetError(
            f"{path}: not a readable ROS 1 or ROS 2 bag ({type(exc).__name__}: {detail}); a "
            "recording cut short can be repaired with rosbag reindex (ROS 1) or ros2 bag reindex"
        ) from None


def _open_reader(stack: ExitStack, path: Path) -> Any:
    """The bag opened (its headers and index read) as a ``rosbags`` AnyReader closed with
    ``stack``, or a one-line error: the extra missing, or not a readable bag."""
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise DatasetError(
            f"{path}: reading ROS bags needs the rosbags library: pip install rosbags"
        ) from None
    # Bags without embedded message definitions (older ROS 2 ones) are read with Humble's.
    store = Stores.ROS1_NOETIC if path.suffix == ".bag" else Stores.ROS2_HUMBLE
    with _bag_errors(path):
        reader = AnyReader([path], default_typestore=get_typestore(store))
        return stack.enter_context(reader)


def _stamp(msg: Any) -> float:
    """A message header's stamp, seconds."""
    s = msg.header.stamp
    return float(s.sec) + 1e-9 * float(s.nanosec)


def _pose(translation: Any, rotation: Any) -> NDArray[np.float64]:
    """A 4 x 4 pose from ROS translation / position and (x, y, z, w) quaternion fields."""
    q = quat_wxyz_from_xyzw([rotation.x, rotation.y, rotation.z, rotation.w])
    n = float(np.linalg.norm(q))
    if not abs(n - 1.0) < 1e-3:
        raise DatasetError(f"quaternion norm {n:.6g} is not 1")
    return make_transform(
        matrix_from_quat_wxyz(q / n), [translation.x, translation.y, translation.z]
    )


@dataclass
class BagStreams:
    """What a bag holds for a calibration, before any frame is chosen.

    Attributes
    ----------
    path : Path
    tf : TfTree
        Every link of ``/tf`` and ``/tf_static``.
    t_frames : ndarray, shape (N,)
        Header stamps of the frames (images, or board poses), seconds, increasing.
    T_cam_target : ndarray, shape (N, 4, 4) or None
        Board pose per frame (pose topic), metres; None for images.
    image_topic : str or None
    camera : dict or None
        From camera_info (see :class:`~handeye.io.dataset.Dataset`).
    topics : dict of str to str
        Every topic of the bag and its message type.
    camera_frame : str or None
        The frame the images (or board poses) are in: their headers' ``frame_id`` (the first
        non-empty one), without ROS 1's leading ``/``.
    """

    path: Path
    tf: TfTree
    t_frames: NDArray[np.float64]
    T_cam_target: NDArray[np.float64] | None
    image_topic: str | None
    camera: dict[str, Any] | None
    topics: dict[str, str]
    camera_frame: str | None = None


def _check_topic(topics: dict[str, str], topic: str, types: tuple[str, ...], what: str) -> None:
    if topic not in topics:
        listed = listing(f"{k} ({v})" for k, v in sorted(topics.items())) or "none"
        raise DatasetError(f"--{what}: no topic {topic!r} in the bag; topics: {listed}")
    if topics[topic] not in types:
        raise DatasetError(
            f"--{what}: {topic} holds {topics[topic]}, expected {' or '.join(types)}"
        )


def _messages(reader: Any, path: Path, topics: tuple[str, ...]) -> Iterator[tuple[str, Any]]:
    """``(topic, message)`` of every message on ``topics``, read and deserialised under
    :func:`_bag_errors` (what the caller does with a message is not)."""
    with _bag_errors(path):
        conns = [c for c in reader.connections if c.topic in topics]
        for conn, _, raw in reader.messages(connections=conns):
            yield conn.topic, reader.deserialize(raw, conn.msgtype)


def read_bag_streams(
    path: str | Path,
    *,
    image_topic: str | None = None,
    camera_info_topic: str | None = None,
    target_pose_topic: str | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> BagStreams:
    """Read the tf tree, the frame stamps (and board poses) and the camera model of a bag.

    Exactly one of ``image_topic`` and ``target_pose_topic`` is given. Images themselves are
    not kept in memory (:func:`load_bag` reads the chosen ones again).

    Raises
    ------
    DatasetError
        The rosbags library missing, an unreadable bag, a missing topic or one of another
        type, no tf, a malformed message, no frame on the topic.
    """
    path = Path(path)
    if (image_topic is None) == (target_pose_topic is None):
        raise DatasetError(
            f"{path}: give --image-topic (with --camera-info-topic) or --target-pose-topic"
        )
    with ExitStack() as stack:
        reader = _open_reader(stack, path)
        with _bag_errors(path):
            topics = {k: v.msgtype or "" for k, v in reader.topics.items()}
            counts = {k: int(v.msgcount) for k, v in reader.topics.items()}
        tf_topics = tuple(
            t for t, ty in topics.items() if ty == TF_TYPE and t.strip("/") in ("tf", "tf_static")
        )
        if not tf_topics:
            raise DatasetError(
                f"{path}: no /tf or /tf_static topic; the robot's poses are read from tf"
            )
        frame_topic = image_topic if image_topic is not None else target_pose_topic
        assert frame_topic is not None
        if image_topic is not None:
            _check_topic(topics, image_topic, IMAGE_TYPES, "image-topic")
        else:
            _check_topic(topics, frame_topic, POSE_TYPES, "target-pose-topic")
        if camera_info_topic is not None:
            _check_topic(topics, camera_info_topic, (CAMERA_INFO_TYPE,), "camera-info-topic")
        wanted = tf_topics + (frame_topic,) + ((camera_info_topic,) if camera_info_topic else ())
        return _read(
            reader,
            path,
            topics,
            tf_topics,
            frame_topic,
            image_topic is not None,
            camera_info_topic,
            sum(counts[t] for t in wanted),
            progress,
        )


def _read(
    reader: Any,
    path: Path,
    topics: dict[str, str],
    tf_topics: tuple[str, ...],
    frame_topic: str,
    images: bool,
    camera_info_topic: str | None,
    total: int,
    progress: Callable[[int, int], None] | None,
) -> BagStreams:
    """The streams of an open bag: its tf, frame and camera_info messages, in one pass."""
    acc = _Collected(path, tf_topics, frame_topic, images)
    wanted = tf_topics + (frame_topic,) + ((camera_info_topic,) if camera_info_topic else ())
    for k, (topic, msg) in enumerate(_messages(reader, path, wanted)):
        if progress is not None and k % 200 == 0:
            progress(k, total)
        try:
            acc.add(topic, msg)
        except DatasetError as exc:
            raise DatasetError(f"{path}: {topic}: message {k}: {exc}") from None
    if progress is not None:
        progress(total, total)
    _check_collected(acc, camera_info_topic)
    t = np.array(acc.stamps)
    order = np.argsort(t, kind="stable")
    return BagStreams(
        path=path,
        tf=TfTree(acc.tf),
        t_frames=t[order],
        T_cam_target=None if images else np.stack(acc.poses)[order],
        image_topic=frame_topic if images else None,
        camera=acc.camera,
        topics=topics,
        camera_frame=acc.frame_id,
    )


@dataclass
class _Collected:
    """The messages of a bag read so far: tf links (stamp s, parent, child, T_parent_child,
    static), frame stamps (s), board poses ``T_cam_target`` (pose topic) and the camera."""

    path: Path
    tf_topics: tuple[str, ...]
    frame_topic: str
    images: bool
    tf: list[tuple[float, str, str, NDArray[np.float64], bool]] = field(default_factory=list)
    stamps: list[float] = field(default_factory=list)
    poses: list[NDArray[np.float64]] = field(default_factory=list)
    camera: dict[str, Any] | None = None
    frame_id: str | None = None

    def add(self, topic: str, msg: Any) -> None:
        """Take one message of a tf topic, the frame topic or camera_info (the first only)."""
        if topic in self.tf_topics:
            self._add_tf(msg, topic.strip("/") == "tf_static")
        elif topic == self.frame_topic:
            self.stamps.append(_stamp(msg))
            frame_id = frame_name(str(msg.header.frame_id or ""))
            if self.frame_id is None and frame_id:
                self.frame_id = frame_id
            if not self.images:
                self.poses.append(_target_pose(msg))
        elif self.camera is None:
            self.camera = camera_from_info(msg, f"{self.path}: {topic}")

    def _add_tf(self, msg: Any, static: bool) -> None:
        """Take the links of a ``tf2_msgs/TFMessage``."""
        for tr in msg.transforms:
            T = _pose(tr.transform.translation, tr.transform.rotation)
            self.tf.append((_stamp(tr), tr.header.frame_id, tr.child_frame_id, T, static))


def _target_pose(msg: Any) -> NDArray[np.float64]:
    """The board pose ``T_cam_target`` (metres) of a PoseStamped or TransformStamped message."""
    pose = msg.pose if hasattr(msg, "pose") else msg.transform
    loc = pose.position if hasattr(pose, "position") else pose.translation
    rot = pose.orientation if hasattr(pose, "orientation") else pose.rotation
    return _pose(loc, rot)


def _check_collected(acc: _Collected, camera_info_topic: str | None) -> None:
    """Refuse a bag whose frame topic, or given camera_info topic, holds no message."""
    if not acc.stamps:
        raise DatasetError(f"{acc.path}: {acc.frame_topic} holds no message")
    if camera_info_topic is not None and acc.camera is None:
        raise DatasetError(f"{acc.path}: {camera_info_topic} holds no message")


def camera_from_info(msg: Any, where: str) -> dict[str, Any]:
    """The camera dictionary (``K`` pixels, ``dist`` OpenCV order, ``image_size``) of a
    ``sensor_msgs/CameraInfo`` message (ROS 1's ``K``, ``D`` or ROS 2's ``k``, ``d``).

    Raises
    ------
    DatasetError
        A distortion model that is not OpenCV's (e.g. ``equidistant``), or no focal length
        (an uncalibrated camera publishes zeros).
    """
    K = np.asarray(getattr(msg, "k", getattr(msg, "K", None)), dtype=float).reshape(3, 3)
    D = np.asarray(getattr(msg, "d", getattr(msg, "D", None)), dtype=float).reshape(-1)
    model = str(msg.distortion_model)
    if model not in OPENCV_MODELS:
        raise DatasetError(
            f"{where}: distortion model {model!r} is not supported (plumb_bob or "
            "rational_polynomial)"
        )
    if not (K[0, 0] > 0 and K[1, 1] > 0):
        raise DatasetError(
            f"{where}: camera_info K has no focal length ({K[0, 0]}, {K[1, 1]}): the camera is "
            "not calibrated; omit --camera-info-topic to estimate the intrinsics"
        )
    size = (int(msg.width), int(msg.height)) if msg.width and msg.height else None
    return {"K": K, "dist": D if D.size else np.zeros(5), "image_size": size}


def _frame_names(t: NDArray[np.float64]) -> list[str]:
    """One name per frame from its stamp (nanoseconds, unique for distinct stamps)."""
    names = [f"t{round(x * 1e9):d}" for x in t]
    if len(set(names)) != len(names):
        raise DatasetError("frames with equal stamps: the frame topic repeats a header stamp")
    return names


def load_bag(
    path: str | Path,
    *,
    base_frame: str = "base_link",
    flange_frame: str = "tool0",
    image_topic: str | None = None,
    camera_info_topic: str | None = None,
    target_pose_topic: str | None = None,
    target: dict[str, Any] | None = None,
    setup: Setup | str = Setup.EYE_IN_HAND,
    time_offset_s: float | str = 0.0,
    max_angular_deg_s: float = MAX_ANGULAR_DEG_S,
    max_linear_mm_s: float = MAX_LINEAR_MM_S,
    image_dir: str | Path | None = None,
    streams: BagStreams | None = None,
    progress: Callable[[str, int, int], None] | None = None,
) -> Dataset:
    """Load a ROS bag's still views as a data set (see the module docstring).

    Parameters
    ----------
    path : str or Path
        A ROS 1 ``.bag``, a ROS 2 bag folder, or one ``.db3`` / ``.mcap`` file.
    base_frame, flange_frame : str
        tf frames of the robot base and the flange: ``T_base_flange`` is their chain.
    image_topic, camera_info_topic : str, optional
        The images and (optional: else the intrinsics are estimated) the camera model.
    target_pose_topic : str, optional
        Instead of images: the board's pose in the camera, ``T_cam_target``, per message.
    target : dict, optional
        The board (see :class:`~handeye.io.dataset.Dataset`); needed with images.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    time_offset_s : float or "auto"
        The frame stamped ``t`` is paired with the robot at ``t + time_offset_s``. ``"auto"``
        estimates it (:func:`handeye.io.time_offset.estimate_time_offset`) from the board's
        pose stream (the pose topic's, or the board detected in every image with camera_info's
        intrinsics: :mod:`handeye.io.bag_offset`) and the tf chain sampled at its links'
        stamps; the estimate is in ``notes`` and ``extra["time_offset"]``.
    max_angular_deg_s, max_linear_mm_s : float
        Still-view limits (:mod:`handeye.io.still_views`).
    image_dir : str or Path, optional
        Where the kept images are written (required with ``image_topic``).
    streams : BagStreams, optional
        The bag already read by :func:`read_bag_streams` (not read again).
    progress : callable, optional
        ``progress(stage, i, n)`` as each stage proceeds: ``"read bag"`` (its messages),
        ``"detect"`` and ``"time offset"`` (with ``time_offset_s="auto"``), one bar each.

    Returns
    -------
    Dataset
        ``extra``: ``t_frame_s`` (the kept frames' stamps), ``time_offset_s``, ``still``
        (:class:`~handeye.io.still_views.StillSelection` of every frame inside the tf span),
        ``n_frames``, ``n_outside_tf``, ``n_stops``; ``camera_frame`` (the images' frame id, or
        None), ``tf`` (the bag's :class:`~handeye.io.tf_tree.TfTree`) and ``t_tf_s`` (a time
        inside its span, s), for where the ROS files publish the camera
        (:func:`handeye.io.ros_frames.camera_mount`).

    Raises
    ------
    DatasetError
        See :func:`read_bag_streams`; also no frame inside the tf span, every frame in motion,
        fewer than :data:`MIN_STOPS` stops (the frames kept as still and the stops they make
        said), images without ``target`` or ``image_dir``, an image encoding that is not
        supported.
    """
    path = Path(path)
    setup = Setup.parse(setup)
    auto = isinstance(time_offset_s, str) and time_offset_s == "auto"
    if not auto and not (isinstance(time_offset_s, int | float) and np.isfinite(time_offset_s)):
        raise DatasetError(
            f"time_offset_s: expected a finite number or 'auto', got {time_offset_s!r}"
        )
    if image_topic is not None and target is None:
        raise DatasetError(f"{path}: images need a target description: pass --target")
    if image_topic is not None and image_dir is None:
        raise DatasetError(f"{path}: image_dir: where to write the bag's images is not given")
    s = streams or read_bag_streams(
        path,
        image_topic=image_topic,
        camera_info_topic=camera_info_topic,
        target_pose_topic=target_pose_topic,
        progress=None if progress is None else partial(progress, "read bag"),
    )
    estimate = None
    if auto:
        estimate = _estimate_offset(s, base_frame, flange_frame, setup, target, progress)
        time_offset_s = estimate.offset_s
    assert not isinstance(time_offset_s, str)
    lo, hi = s.tf.span(base_frame, flange_frame)
    t_rob = s.t_frames + time_offset_s
    inside = (t_rob >= lo) & (t_rob <= hi)
    if not inside.any():
        raise DatasetError(
            f"{path}: no frame falls inside the tf span [{lo:.3f}, {hi:.3f}] s of "
            f"{base_frame} -> {flange_frame} (frames {s.t_frames[0]:.3f} .. "
            f"{s.t_frames[-1]:.3f} s, time offset {time_offset_s} s)"
        )
    idx = np.flatnonzero(inside)
    w, v = s.tf.speeds(base_frame, flange_frame, t_rob[idx], TIMING_ERROR_S)
    still = select_still(w, v, max_angular_deg_s, max_linear_mm_s, what=str(path))
    T_still = s.tf.lookup(base_frame, flange_frame, t_rob[idx[still.keep]])
    middles = stop_middles(still, T_still)
    if len(middles) < MIN_STOPS:
        raise DatasetError(
            f"{path}: {s.image_topic or target_pose_topic}: {still.describe()}; these make "
            f"{len(middles)} stop(s) of the robot ({base_frame} -> {flange_frame} in tf), one "
            f"view each: a calibration needs the robot still at {MIN_STOPS} or more poses; "
            "record a frame at each stop, or check the frames (does the chain move?)"
        )
    chosen = idx[middles]
    T_base_flange = T_still[np.searchsorted(np.flatnonzero(still.keep), middles)]
    names = _frame_names(s.t_frames[chosen])
    image_paths = None
    if s.image_topic is not None:
        assert image_dir is not None
        image_paths = _write_images(s, chosen, names, Path(image_dir))
        names = [p.name for p in image_paths]
    n_out = int(np.count_nonzero(~inside))
    notes = [
        f"{s.image_topic or target_pose_topic}: {still.describe()}; "
        f"{len(chosen)} stops, one view each (its middle frame)",
        f"robot pose: tf {base_frame} -> {flange_frame} interpolated at each frame's stamp "
        f"+ {time_offset_s:.6g} s",
    ]
    if estimate is not None:
        notes.append(f"estimated {estimate.describe()}")
    if n_out:
        notes.append(f"{n_out} frames outside the tf span left out (no extrapolation)")
    return Dataset(
        name=path.stem if path.is_file() else path.name,
        setup=setup,
        T_base_flange=T_base_flange,
        T_cam_target=None if s.T_cam_target is None else s.T_cam_target[chosen],
        image_paths=image_paths,
        view_names=names,
        camera=s.camera,
        target=target,
        source=path,
        notes=notes,
        extra={
            "t_frame_s": s.t_frames[chosen],
            "time_offset_s": float(time_offset_s),
            "time_offset": estimate,
            "still": still,
            "n_frames": len(s.t_frames),
            "n_outside_tf": n_out,
            "n_stops": len(chosen),
            "camera_frame": s.camera_frame,
            "tf": s.tf,
            "t_tf_s": float(np.clip(t_rob[chosen[0]], lo, hi)),
        },
    )


def _estimate_offset(
    s: BagStreams,
    base: str,
    flange: str,
    setup: Setup,
    target: dict[str, Any] | None,
    progress: Callable[[str, int, int], None] | None,
) -> TimeOffset:
    """The clock offset from the board's poses (the pose topic's, or detected in every image)
    and the tf chain at its links' stamps."""
    from handeye.io.bag_offset import image_pose_stream
    from handeye.io.time_offset import estimate_time_offset

    if s.T_cam_target is not None:
        t_cam, C = s.t_frames, s.T_cam_target
    else:
        assert target is not None and s.image_topic is not None
        t_cam, C = image_pose_stream(
            _frames(s), len(s.t_frames), s.camera, target, f"{s.path}: {s.image_topic}",
            None if progress is None else partial(progress, "detect"),
        )  # fmt: skip
    t, T = s.tf.sampled(base, flange)
    tick = None if progress is None else partial(progress, "time offset")
    return estimate_time_offset(t, T, t_cam, C, setup, progress=tick)


def _frames(s: BagStreams) -> Iterator[tuple[float, Any]]:
    """``(stamp, message)`` of every message on the bag's image topic, read again."""
    assert s.image_topic is not None
    with ExitStack() as stack:
        reader = _open_reader(stack, s.path)
        for _, msg in _messages(reader, s.path, (s.image_topic,)):
            yield _stamp(msg), msg


def _write_images(
    s: BagStreams, chosen: NDArray[np.int64], names: list[str], out: Path
) -> list[Path]:
    """Read the bag's image topic again and write the chosen frames, one file each."""
    want = {float(s.t_frames[i]): n for i, n in zip(chosen, names, strict=True)}
    written: dict[str, Path] = {}
    for t, msg in _frames(s):
        name = want.get(t)
        if name is not None and name not in written:
            written[name] = write_image_message(msg, out / name, s.image_topic or "")
    return [written[n] for n in names]
