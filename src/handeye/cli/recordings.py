"""``handeye calibrate``'s options for recordings in time: ROS bags and ETH pose streams.

    handeye calibrate BAG --out DIR --image-topic /camera/image_raw \\
        --camera-info-topic /camera/camera_info --target '{type: chessboard, ...}' \\
        [--base-frame base_link --flange-frame tool0] [--time-offset SECONDS]
    handeye calibrate BAG --out DIR --target-pose-topic /aruco/pose --time-offset auto

The bag's images (or board poses) are paired with the tf chain from --base-frame to
--flange-frame at their stamps plus --time-offset; views are kept where the robot was still.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from handeye.cli.args import add_setup_argument

#: Where the kept frames of a bag's image topic are written inside ``--out``.
BAG_IMAGE_DIR = "bag_images"


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The recording options of ``calibrate`` (``--base-frame``, ``--flange-frame`` are its
    ROS frame options, also the tf frames read from a bag)."""
    g = p.add_argument_group("ROS bags and ETH pose streams")
    g.add_argument(
        "--time-offset",
        default=None,
        metavar="auto|SECONDS",
        help="camera clock offset: a frame stamped t shows the robot at t + offset; 'auto' "
        "estimates it from the motion (ETH streams; bags: from --target-pose-topic, or from "
        "the board detected in every image, which needs --camera-info-topic); default 0",
    )
    g.add_argument("--image-topic", default=None, help="bag: sensor_msgs/(Compressed)Image")
    g.add_argument(
        "--camera-info-topic",
        default=None,
        help="bag: sensor_msgs/CameraInfo (the intrinsics; omitted: estimated from the views)",
    )
    g.add_argument(
        "--target-pose-topic",
        default=None,
        help="bag: the board's pose in the camera (geometry_msgs/PoseStamped or "
        "TransformStamped) of a tracker or marker node, instead of images",
    )
    g.add_argument(
        "--target",
        default=None,
        help="bag images: the board, inline YAML ('{type: chessboard, rows: 9, cols: 11, "
        "square_m: 0.02}') or a YAML file",
    )
    add_setup_argument(
        g,
        None,
        "bag, and the capture tools' sample files that do not store it (easy_handeye, MoveIt "
        "Calibration, easy_handeye2 without calibration_type, camodocal): where the camera is "
        "(bag default eye_in_hand)",
    )
    g.add_argument(
        "--max-angular-speed",
        type=float,
        default=None,
        metavar="DEG_S",
        help="bag: a view is still below this robot speed (default 1.5 deg/s: 0.05 deg of "
        "pose error over a 33 ms timing error)",
    )
    g.add_argument(
        "--max-linear-speed",
        type=float,
        default=None,
        metavar="MM_S",
        help="bag: and below this one (default 15 mm/s: 0.5 mm over 33 ms)",
    )


def time_offset(text: str | None) -> float | str:
    """``--time-offset``: ``"auto"`` or finite seconds (0 when not given)."""
    import math

    from handeye.errors import InvalidArgumentError

    if text is None:
        return 0.0
    if text == "auto":
        return "auto"
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not math.isfinite(value):
        raise InvalidArgumentError(f"--time-offset: expected 'auto' or seconds, got {text!r}")
    return value


_BAG_ONLY = (
    "image_topic",
    "camera_info_topic",
    "target_pose_topic",
    "target",
    "max_angular_speed",
    "max_linear_speed",
)


def reader_options(args: argparse.Namespace, fmt: str, folder: Path) -> dict[str, Any]:
    """The reader keywords of the recording options for a data set of format ``fmt``;
    bag images are written into ``folder`` (the staging ``--out``). Options that do not apply
    to ``fmt`` are refused, naming the format."""
    from handeye.cli.dataset import _target
    from handeye.cli.progress import make_progress
    from handeye.errors import InvalidArgumentError
    from handeye.io.still_views import MAX_ANGULAR_DEG_S, MAX_LINEAR_MM_S

    given = [n for n in _BAG_ONLY if getattr(args, n) is not None]
    if fmt != "rosbag" and given:
        flag = "--" + given[0].replace("_", "-")
        raise InvalidArgumentError(f"{flag} applies to ROS bags only; {args.dataset} is {fmt}")
    if fmt not in ("rosbag", "ethz"):
        if args.time_offset is not None:
            raise InvalidArgumentError(
                f"--time-offset applies to ETH streams and ROS bags; {args.dataset} is {fmt}"
            )
        return {}
    options: dict[str, Any] = {"time_offset_s": time_offset(args.time_offset)}
    if fmt == "ethz":
        return options
    limits = {}
    for flag, default in (
        ("max_angular_speed", MAX_ANGULAR_DEG_S),
        ("max_linear_speed", MAX_LINEAR_MM_S),
    ):
        v = default if getattr(args, flag) is None else getattr(args, flag)
        if not (v > 0 and v < float("inf")):
            name = "--" + flag.replace("_", "-")
            raise InvalidArgumentError(f"{name}: expected a speed > 0, got {v}")
        limits[flag] = v
    options.update(
        base_frame=args.base_frame,
        flange_frame=args.flange_frame,
        image_topic=args.image_topic,
        camera_info_topic=args.camera_info_topic,
        target_pose_topic=args.target_pose_topic,
        target=None if args.target is None else _target(args.target),
        setup=args.setup or "eye_in_hand",
        max_angular_deg_s=limits["max_angular_speed"],
        max_linear_mm_s=limits["max_linear_speed"],
        image_dir=folder / BAG_IMAGE_DIR,
        progress=make_progress(args.quiet),
    )
    return options


@contextmanager
def bag_frames_named(folder: Path, bag: str | Path) -> Iterator[None]:
    """Errors raised inside as the same error naming a bag's frame by the bag, not by the file
    it was written to in ``folder`` (the staging ``--out``, removed with the error): a frame
    ``FOLDER/bag_images/t12.png`` is named ``BAG: frame t12.png`` (its stamp in nanoseconds)."""
    from handeye.errors import HandEyeError

    try:
        yield
    except HandEyeError as exc:
        message = str(exc)
        for staged in {str(folder / BAG_IMAGE_DIR), os.path.abspath(folder / BAG_IMAGE_DIR)}:
            message = message.replace(staged + os.sep, f"{bag}: frame ")
        if message == str(exc):
            raise
        raise type(exc)(message) from None
