"""A synthetic capture: true poses, the measurements a user would get, and stated noise.

Noise models. :class:`NoiseModel` (the default): each measured pose is the true pose
right-multiplied by a random perturbation ``exp(xi)``, xi = [omega, v] with independent zero-mean
Gaussian components of the stated standard deviations (per axis), i.e. noise in the pose's own
frame. Camera noise perturbs ``T_cam_target`` (what PnP reports); robot noise perturbs
``T_base_flange``. :class:`handeye.simulation.PnPNoise` is the realistic alternative: board
corners projected through a distorting camera, pixel noise (or rendered images), PnP, and robot
noise on the flange pose or on the joints (:mod:`handeye.simulation.measure`). Any object with
``measure_robot`` and ``measure_camera`` methods (that module's protocol) is accepted.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.geometry.se3 import exp_se3, invert, make_transform
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.setup import Setup
from handeye.simulation.measure import CameraMeasurement


@dataclass(frozen=True)
class NoiseModel:
    """Per-axis standard deviations of the pose noise (degrees and millimetres, as stated)."""

    cam_rot_deg: float = 0.05
    cam_trans_mm: float = 0.5
    robot_rot_deg: float = 0.01
    robot_trans_mm: float = 0.1

    def perturb(self, T: NDArray, rot_deg: float, trans_mm: float, rng) -> NDArray:
        """T (N, 4, 4) right-multiplied by exp of a Gaussian twist (degrees, millimetres)."""
        n = T.shape[0]
        xi = np.concatenate(
            [rng.normal(0, np.radians(rot_deg), (n, 3)), rng.normal(0, trans_mm * 1e-3, (n, 3))],
            axis=1,
        )
        return T @ exp_se3(xi)

    def measure_robot(self, T_base_flange: NDArray, rng: np.random.Generator) -> NDArray:
        """Reported flange poses (N, 4, 4): :meth:`perturb` with the robot's deviations."""
        return self.perturb(T_base_flange, self.robot_rot_deg, self.robot_trans_mm, rng)

    def measure_camera(self, T_cam_target: NDArray, rng: np.random.Generator) -> CameraMeasurement:
        """PnP-like target poses (N, 4, 4): :meth:`perturb` with the camera's deviations; every
        view is visible and has no reprojection error (NaN)."""
        n = T_cam_target.shape[0]
        C = self.perturb(T_cam_target, self.cam_rot_deg, self.cam_trans_mm, rng)
        return CameraMeasurement(C, np.ones(n, dtype=bool), np.full(n, np.nan))

    def scaled(self, factor: float) -> NoiseModel:
        """The same model with every standard deviation times ``factor``."""
        return NoiseModel(
            self.cam_rot_deg * factor,
            self.cam_trans_mm * factor,
            self.robot_rot_deg * factor,
            self.robot_trans_mm * factor,
        )

    def describe(self) -> str:
        """One line stating the model."""
        return (
            f"Gaussian pose noise (camera {self.cam_rot_deg:g} deg / {self.cam_trans_mm:g} mm, "
            f"robot {self.robot_rot_deg:g} deg / {self.robot_trans_mm:g} mm, per axis)"
        )


@dataclass(frozen=True)
class SimulatedCapture:
    """A capture with ground truth.

    Attributes
    ----------
    setup : Setup
    T_base_flange, T_cam_target : ndarray, shape (N, 4, 4)
        The measurements (noisy), metres.
    T_base_flange_true, T_cam_target_true : ndarray, shape (N, 4, 4)
        The exact poses.
    X_true : ndarray, shape (4, 4)
        ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand).
    Y_true : ndarray, shape (4, 4)
        ``T_base_target`` (eye-in-hand) or ``T_flange_target`` (eye-to-hand).
    noise : NoiseModel or PnPNoise
    view_index : ndarray of int, shape (N,)
        Which of the requested views were kept (the others did not see the whole board or
        failed detection/PnP); all of them under :class:`NoiseModel`.
    reproj_rmse_px : ndarray, shape (N,)
        PnP reprojection RMSE of each kept view, pixels (NaN under :class:`NoiseModel`).
    n_requested : int
        Number of requested views.
    """

    setup: Setup
    T_base_flange: NDArray[np.float64]
    T_cam_target: NDArray[np.float64]
    T_base_flange_true: NDArray[np.float64]
    T_cam_target_true: NDArray[np.float64]
    X_true: NDArray[np.float64]
    Y_true: NDArray[np.float64]
    noise: object
    view_index: NDArray[np.int64]
    reproj_rmse_px: NDArray[np.float64]
    n_requested: int = -1

    def __post_init__(self) -> None:
        if self.n_requested < 0:
            object.__setattr__(self, "n_requested", self.T_base_flange.shape[0])

    @property
    def n_views(self) -> int:
        """Number of kept views."""
        return int(self.T_base_flange.shape[0])

    @property
    def n_rejected(self) -> int:
        """Requested views that were not kept."""
        return self.n_requested - self.n_views


def default_ground_truth(setup: Setup | str) -> tuple[NDArray, NDArray]:
    """A plausible (X, Y) pair in metres for each setup.

    Eye-in-hand: a camera 60 mm off the flange axis, 80 mm out, tilted 10 deg; the board 0.55 m
    in front of the base. Eye-to-hand: a camera 1.1 m from the base looking back at the robot;
    the board 50 mm out from the flange.
    """
    setup = Setup.parse(setup)
    tilt = matrix_from_rotvec([0.0, np.radians(10.0), np.radians(90.0)])
    if setup == "eye_in_hand":
        X = make_transform(tilt, [0.06, -0.02, 0.08])
        Y = make_transform(matrix_from_rotvec([np.pi, 0.0, 0.0]), [0.55, 0.05, 0.0])
    else:
        X = make_transform(matrix_from_rotvec([0.0, -np.pi / 2, 0.0]), [1.1, 0.1, 0.4])
        Y = make_transform(tilt, [0.0, 0.01, 0.05])
    return X, Y


def simulate_capture(
    T_target_cam: NDArray,
    rng: np.random.Generator,
    setup: Setup | str = Setup.EYE_IN_HAND,
    noise: NoiseModel | None = None,
    X: NDArray | None = None,
    Y: NDArray | None = None,
) -> SimulatedCapture:
    """Simulate a capture from camera poses over the target.

    Parameters
    ----------
    T_target_cam : ndarray, shape (N, 4, 4)
        Camera poses in the target frame (metres), e.g. from
        :func:`~handeye.simulation.random_camera_poses` or a pose plan.
    rng : numpy.random.Generator
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    noise : NoiseModel or PnPNoise, optional
        Default: ``NoiseModel()`` (Gaussian pose noise). Any object with ``measure_robot`` and
        ``measure_camera`` (:mod:`handeye.simulation.measure`); the robot is measured first.
    X, Y : ndarray, shape (4, 4), optional
        Ground truth; default :func:`default_ground_truth`.

    Returns
    -------
    SimulatedCapture
        Only the views the camera model kept (``view_index``); with :class:`NoiseModel`, all.

    Eye-in-hand: ``T_base_flange = Y @ T_target_cam @ inv(X)``. Eye-to-hand: the camera is fixed
    at X = T_base_cam and the board moves, so ``T_base_flange = X @ inv(T_target_cam) @ inv(Y)``
    (the board, at Y = T_flange_target, is seen from the same relative viewpoints).
    """
    setup = Setup.parse(setup)
    noise = noise or NoiseModel()
    X0, Y0 = default_ground_truth(setup)
    X = X0 if X is None else np.asarray(X, dtype=float)
    Y = Y0 if Y is None else np.asarray(Y, dtype=float)
    T_cam_target = invert(T_target_cam)
    if setup == "eye_in_hand":
        F = Y @ T_target_cam @ invert(X)
    else:
        F = X @ T_cam_target @ invert(Y)
    F_meas = noise.measure_robot(F, rng)
    cam = noise.measure_camera(T_cam_target, rng)
    keep = np.flatnonzero(cam.visible)
    return SimulatedCapture(
        setup=setup,
        T_base_flange=F_meas[keep],
        T_cam_target=cam.T_cam_target[keep],
        T_base_flange_true=F[keep],
        T_cam_target_true=T_cam_target[keep],
        X_true=X,
        Y_true=Y,
        noise=noise,
        view_index=keep,
        reproj_rmse_px=cam.reproj_rmse_px[keep],
        n_requested=int(T_cam_target.shape[0]),
    )
