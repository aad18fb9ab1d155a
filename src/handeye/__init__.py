"""handeye: robot hand-eye calibration."""

from handeye.errors import (
    DatasetError,
    DegenerateMotionError,
    DetectionError,
    HandEyeError,
    HandEyeWarning,
    InvalidPoseError,
)

__version__ = "0.1.0"

__all__ = [
    "DatasetError",
    "DegenerateMotionError",
    "DetectionError",
    "HandEyeError",
    "HandEyeWarning",
    "InvalidPoseError",
    "__version__",
]
