"""Synthetic hand-eye captures with exact ground truth and stated noise."""

from handeye.simulation.capture import (
    NoiseModel,
    SimulatedCapture,
    default_ground_truth,
    simulate_capture,
)
from handeye.simulation.views import look_at, random_camera_poses

__all__ = [
    "NoiseModel",
    "SimulatedCapture",
    "default_ground_truth",
    "look_at",
    "random_camera_poses",
    "simulate_capture",
]
