"""Synthetic hand-eye captures with exact ground truth and stated noise.

One simulator serves the library: :func:`simulate_capture` turns camera poses over the board
(a plan, or :func:`random_camera_poses`) into the measurements a user would get, under a noise
model: :class:`NoiseModel` (Gaussian noise on both poses, the default) or :class:`PnPNoise`
(corners projected through a distorting :class:`CameraModel`, pixel noise or rendered images,
PnP; robot noise on the flange pose, :class:`FlangeNoise`, or on the joints through forward
kinematics, :class:`JointNoise`). :func:`render_view` draws a board image for end-to-end runs.
"""

from handeye.simulation.camera import CameraModel, SimBoard
from handeye.simulation.capture import (
    NoiseModel,
    SimulatedCapture,
    default_ground_truth,
    simulate_capture,
)
from handeye.simulation.measure import (
    CameraMeasurement,
    FlangeNoise,
    JointNoise,
    PnPNoise,
    perturb_pose,
)
from handeye.simulation.outliers import (
    OUTLIER_KINDS,
    corrupt_views,
    planar_flip,
    student_t_perturb,
)
from handeye.simulation.render import render_target, render_view, target_texture
from handeye.simulation.views import look_at, random_camera_poses

__all__ = [
    "OUTLIER_KINDS",
    "CameraMeasurement",
    "CameraModel",
    "FlangeNoise",
    "JointNoise",
    "NoiseModel",
    "PnPNoise",
    "SimBoard",
    "SimulatedCapture",
    "corrupt_views",
    "default_ground_truth",
    "look_at",
    "perturb_pose",
    "planar_flip",
    "random_camera_poses",
    "render_target",
    "render_view",
    "simulate_capture",
    "student_t_perturb",
    "target_texture",
]
