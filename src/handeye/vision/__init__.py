"""Calibration targets, detection, PnP and camera intrinsics (the only package that imports cv2).

``import handeye`` does not import this package; ``import handeye.vision`` imports OpenCV.
"""

from handeye.vision.detect import Detection, detect, read_image
from handeye.vision.detection_cache import DetectionCache
from handeye.vision.intrinsics import IntrinsicsResult, calibrate_intrinsics
from handeye.vision.pnp import PoseEstimate, check_intrinsics, estimate_pose, project_points
from handeye.vision.targets import (
    ArucoGrid,
    Charuco,
    Chessboard,
    CircleGrid,
    Target,
    target_from_dict,
)
from handeye.vision.views import ViewSet, detect_views

__all__ = [
    "ArucoGrid",
    "Charuco",
    "Chessboard",
    "CircleGrid",
    "Detection",
    "DetectionCache",
    "IntrinsicsResult",
    "PoseEstimate",
    "Target",
    "ViewSet",
    "calibrate_intrinsics",
    "check_intrinsics",
    "detect",
    "detect_views",
    "estimate_pose",
    "project_points",
    "read_image",
    "target_from_dict",
]
