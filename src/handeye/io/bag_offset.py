"""The clock offset of a bag's camera from its images: the board detected in every frame.

``--time-offset auto`` needs the board's pose as a stream in time, moving frames included (the
offset shows only while the robot moves): each image of the topic is decoded, the board found
(:func:`handeye.vision.detect`) and its pose estimated with camera_info's intrinsics
(:func:`handeye.vision.estimate_pose`); frames without a detection (blurred, board out of view)
are skipped. The stream then goes to :func:`handeye.io.time_offset.estimate_time_offset` with
the tf chain sampled at its links' stamps. A symmetric board (a chessboard with an even
``rows + cols``) may flip between frames; use a board whose orientation is unambiguous.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError, DetectionError
from handeye.io.ros_images import message_image

__all__ = ["image_pose_stream"]


def image_pose_stream(
    frames: Iterable[tuple[float, Any]],
    n: int,
    camera: dict[str, Any] | None,
    target: dict[str, Any],
    where: str,
    progress: Callable[[int, int], None] | None = None,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stamps (s) and board poses ``T_cam_target`` (metres) of every frame with a detection.

    Parameters
    ----------
    frames : iterable of (float, message)
        ``(stamp_s, sensor_msgs/Image or CompressedImage)`` in time order.
    n : int
        Number of frames (for the progress).
    camera : dict or None
        ``K`` (pixels) and ``dist`` (OpenCV order), from camera_info.
    target : dict
        The board (see :class:`~handeye.io.dataset.Dataset`).
    where : str
        Names the bag and topic in messages.
    progress : callable, optional
        ``progress(i, n)`` per frame.

    Raises
    ------
    DatasetError
        No camera model, a malformed target, or the board found in fewer than 10 frames.
    """
    from handeye.vision import detect, estimate_pose, target_from_dict

    if camera is None:
        raise DatasetError(
            f"{where}: --time-offset auto with images needs the camera model: pass "
            "--camera-info-topic"
        )
    try:
        board = target_from_dict(dict(target))
    except ValueError as exc:
        raise DatasetError(f"target: {exc}") from None
    t_out, T_out = [], []
    for k, (t, msg) in enumerate(frames):
        if progress is not None:
            progress(k, n)
        det = detect(message_image(msg, where), board, name=f"t{t:.6f}")
        if not det.success:
            continue
        try:
            T_out.append(estimate_pose(det, camera["K"], camera["dist"]).T_cam_target)
        except DetectionError:
            continue
        t_out.append(t)
    if progress is not None:
        progress(n, n)
    if len(t_out) < 10:
        raise DatasetError(
            f"{where}: the board was found in {len(t_out)} of {n} frames; the time offset "
            "needs 10 or more: give --time-offset in seconds"
        )
    return np.array(t_out), np.stack(T_out)
