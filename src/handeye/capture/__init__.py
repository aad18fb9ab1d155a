"""Guided capture (``handeye capture``): live frames from a robot pose source and a camera,
each checked for use; views written at once into a native data set; after each view the
predicted uncertainty of X and the next-best views; the calibration when the goal is met; a
simulated cell to run it all without hardware; a small local web page over it all
(:mod:`handeye.capture.server`).
"""

from handeye.capture.auto import AutoRun, run_auto
from handeye.capture.calibrate import calibrate_capture
from handeye.capture.guidance import Goal, Guidance, PlanOptions, guidance
from handeye.capture.quality import FrameCheck, FrameLimits, Stillness, check_frame
from handeye.capture.session import CaptureRefused, CaptureSession, LiveFrame, Truth
from handeye.capture.simulated import SimulatedCamera, SimulatedCell
from handeye.capture.sources import (
    FolderImageSource,
    Frame,
    ImageSource,
    Mover,
    OpenCVCamera,
    PoseSample,
    PoseSource,
    TablePoseSource,
)
from handeye.capture.store import CaptureStore, open_store

__all__ = [
    "AutoRun",
    "CaptureRefused",
    "CaptureSession",
    "CaptureStore",
    "FolderImageSource",
    "Frame",
    "FrameCheck",
    "FrameLimits",
    "Goal",
    "Guidance",
    "ImageSource",
    "LiveFrame",
    "Mover",
    "OpenCVCamera",
    "PlanOptions",
    "PoseSample",
    "PoseSource",
    "SimulatedCamera",
    "SimulatedCell",
    "Stillness",
    "TablePoseSource",
    "Truth",
    "calibrate_capture",
    "check_frame",
    "guidance",
    "open_store",
    "run_auto",
]
