"""Dataset readers and writers, and pose-table conventions (``docs/formats.md``).

Everything outside our conventions (xyzw quaternions, Euler angles, millimetres, rotation vectors,
inverted transforms, other tools' folder layouts) is translated here and nowhere else.
"""

from handeye.io.capture_tools import (
    load_camodocal_pairs,
    load_easy_handeye2_samples,
    load_easy_handeye_samples,
    load_moveit_samples,
)
from handeye.io.dataset import SETUPS, TARGET_TYPES, Dataset
from handeye.io.ethz import interpolate_pose_stream, load_ethz, read_pose_stream
from handeye.io.fishros import load_fishros
from handeye.io.loaders import detect_format, load_dataset
from handeye.io.native import load_native, save_native
from handeye.io.poses import (
    PRESETS,
    PoseConvention,
    array_from_poses,
    check_pose_stack,
    poses_from_array,
    read_named_pose_table,
    read_pose_table,
    write_pose_table,
)
from handeye.io.ros_industrial import load_ros_industrial

__all__ = [
    "PRESETS",
    "SETUPS",
    "TARGET_TYPES",
    "Dataset",
    "PoseConvention",
    "array_from_poses",
    "check_pose_stack",
    "detect_format",
    "interpolate_pose_stream",
    "load_camodocal_pairs",
    "load_dataset",
    "load_easy_handeye2_samples",
    "load_easy_handeye_samples",
    "load_ethz",
    "load_fishros",
    "load_moveit_samples",
    "load_native",
    "load_ros_industrial",
    "poses_from_array",
    "read_named_pose_table",
    "read_pose_stream",
    "read_pose_table",
    "save_native",
    "write_pose_table",
]
