"""handeye: robot hand-eye calibration.

Frame-explicit API: :func:`calibrate` takes ``T_base_flange`` and ``T_cam_target`` stacks and a
``setup``; OpenCV drop-ins: :func:`calibrate_hand_eye`, :func:`calibrate_robot_world_hand_eye`.
"""

from handeye.calibration import CalibrationResult, calibrate, calibrate_all, closing_spread
from handeye.errors import (
    DatasetError,
    DegenerateMotionError,
    DetectionError,
    HandEyeError,
    HandEyeWarning,
    InvalidArgumentError,
    InvalidPoseError,
)
from handeye.opencv_compat import calibrate_hand_eye, calibrate_robot_world_hand_eye
from handeye.planning.star import plan_star
from handeye.refine import RefineResult, refine
from handeye.solvers import AXXB_METHODS, AXYB_METHODS, SOLVERS, UnknownMethodError

__version__ = "0.1.0"

__all__ = [
    "AXXB_METHODS",
    "AXYB_METHODS",
    "SOLVERS",
    "CalibrationResult",
    "DatasetError",
    "DegenerateMotionError",
    "DetectionError",
    "HandEyeError",
    "HandEyeWarning",
    "InvalidArgumentError",
    "InvalidPoseError",
    "RefineResult",
    "UnknownMethodError",
    "__version__",
    "calibrate",
    "calibrate_all",
    "calibrate_hand_eye",
    "calibrate_robot_world_hand_eye",
    "closing_spread",
    "plan_star",
    "refine",
]
