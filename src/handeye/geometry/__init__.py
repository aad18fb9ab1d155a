"""SO(3) and SE(3) for stacks of poses: numpy and scipy only.

Shapes broadcast over leading axes: rotations (..., 3, 3), transforms (..., 4, 4), quaternions
(..., 4) scalar first (w, x, y, z), rotation vectors (..., 3) in radians, twists (..., 6) as
[omega, v], dual quaternions (..., 8) as [real wxyz, dual wxyz]. Metres and radians throughout.
"""

from handeye.geometry.averaging import Spread, mean_rotation, mean_transform, pose_spread
from handeye.geometry.checks import (
    check_pose_pairs,
    check_rotations,
    check_transform,
    check_transforms,
)
from handeye.geometry.dualquat import (
    dualquat_conjugate,
    dualquat_from_transform,
    dualquat_multiply,
    transform_from_dualquat,
)
from handeye.geometry.se3 import (
    compose,
    exp_se3,
    interpolate,
    invert,
    log_se3,
    make_transform,
    pose_distance,
    transform_points,
)
from handeye.geometry.so3 import (
    hat,
    matrix_from_quat_wxyz,
    matrix_from_rotvec,
    project_to_so3,
    quat_wxyz_canonical,
    quat_wxyz_conjugate,
    quat_wxyz_from_matrix,
    quat_wxyz_from_rotvec,
    quat_wxyz_from_xyzw,
    quat_wxyz_multiply,
    quat_xyzw_from_wxyz,
    rotation_angle,
    rotation_distance,
    rotvec_from_matrix,
    rotvec_from_quat_wxyz,
    slerp_matrix,
    slerp_quat_wxyz,
    vee,
)

__all__ = [
    "Spread",
    "check_pose_pairs",
    "check_rotations",
    "check_transform",
    "check_transforms",
    "compose",
    "dualquat_conjugate",
    "dualquat_from_transform",
    "dualquat_multiply",
    "exp_se3",
    "hat",
    "interpolate",
    "invert",
    "log_se3",
    "make_transform",
    "matrix_from_quat_wxyz",
    "matrix_from_rotvec",
    "mean_rotation",
    "mean_transform",
    "pose_distance",
    "pose_spread",
    "project_to_so3",
    "quat_wxyz_canonical",
    "quat_wxyz_conjugate",
    "quat_wxyz_from_matrix",
    "quat_wxyz_from_rotvec",
    "quat_wxyz_from_xyzw",
    "quat_wxyz_multiply",
    "quat_xyzw_from_wxyz",
    "rotation_angle",
    "rotation_distance",
    "rotvec_from_matrix",
    "rotvec_from_quat_wxyz",
    "slerp_matrix",
    "slerp_quat_wxyz",
    "transform_from_dualquat",
    "transform_points",
    "vee",
]
