"""PnP-simulated captures that keep their image points: for refiners that observe the pixels.

:func:`simulate_capture` with :class:`~handeye.simulation.PnPNoise` returns only the PnP poses;
the reprojection and maximum-likelihood refiners need the noisy corners themselves.
:func:`simulate_point_capture` draws the same measurement (ideal corners through the camera
model, Gaussian pixel noise, PnP with the true intrinsics; the robot measured by the noise
model's robot) and returns the corners with the capture.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DetectionError
from handeye.geometry.se3 import invert
from handeye.setup import Setup
from handeye.simulation.capture import SimulatedCapture, default_ground_truth
from handeye.simulation.measure import PnPNoise

__all__ = ["PointCapture", "simulate_point_capture"]


@dataclass(frozen=True)
class PointCapture:
    """A capture with its image points.

    Attributes
    ----------
    capture : SimulatedCapture
        Poses (measured and true) of the kept views.
    object_points : list of ndarray, shape (M, 3)
        Per kept view: the board's corners in the target frame, metres.
    uv : list of ndarray, shape (M, 2)
        Per kept view: the noisy corners, pixels.
    K, dist : ndarray
        The camera matrix (3, 3) and distortion the corners were projected with.
    """

    capture: SimulatedCapture
    object_points: list[NDArray[np.float64]]
    uv: list[NDArray[np.float64]]
    K: NDArray[np.float64]
    dist: NDArray[np.float64]

    def pose_covariances(self) -> NDArray[np.float64]:
        """Each kept view's PnP covariance (N, 6, 6) for one pixel of noise, target frame, rad
        and m (:func:`handeye.vision.pnp.pose_covariances`)."""
        from handeye.vision.pnp import pose_covariances  # cv2, loaded on use like measure's

        return pose_covariances(self.capture.T_cam_target, self.object_points, self.K, self.dist)


def simulate_point_capture(
    T_target_cam: NDArray,
    rng: np.random.Generator,
    setup: Setup | str,
    noise: PnPNoise,
    X: NDArray | None = None,
    Y: NDArray | None = None,
) -> PointCapture:
    """A PnP-simulated capture (pixel noise, no rendering) with its image points.

    Parameters
    ----------
    T_target_cam : ndarray, shape (N, 4, 4)
        Camera poses in the target frame, metres.
    rng : numpy.random.Generator
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    noise : PnPNoise
        Pixel noise ``pixel_sigma_px``, camera, board and robot model (``images`` must be off).
    X, Y : ndarray, shape (4, 4), optional
        Ground truth; default :func:`default_ground_truth`.

    Returns
    -------
    PointCapture
        Only the views that see the whole board and give a PnP pose.
    """
    from handeye.vision.detect import Detection
    from handeye.vision.pnp import estimate_pose

    setup = Setup.parse(setup)
    X0, Y0 = default_ground_truth(setup)
    X = X0 if X is None else np.asarray(X, float)
    Y = Y0 if Y is None else np.asarray(Y, float)
    C_true = invert(np.asarray(T_target_cam, float))
    F = Y @ invert(C_true) @ invert(X) if setup == "eye_in_hand" else X @ C_true @ invert(Y)
    F_meas = noise.measure_robot(F, rng)
    uv_true, ok = noise.project(C_true)
    P = noise.board.target_points()
    K, dist = noise.camera.K, noise.camera.dist_coeffs
    keep, C_meas, uvs, rmse = [], [], [], []
    for i in np.flatnonzero(ok):
        uv = uv_true[i] + rng.normal(0.0, noise.pixel_sigma_px, uv_true[i].shape)
        det = Detection(
            name=f"view {i}",
            success=True,
            ids=np.arange(len(P)),
            uv=uv,
            object_points=P,
            image_size=noise.camera.image_size,
        )
        try:
            est = estimate_pose(det, K, dist)
        except DetectionError:
            continue
        keep.append(i)
        C_meas.append(est.T_cam_target)
        uvs.append(uv)
        rmse.append(est.reproj_rmse_px)
    idx = np.array(keep, dtype=np.int64)
    cap = SimulatedCapture(
        setup=setup,
        T_base_flange=F_meas[idx],
        T_cam_target=np.array(C_meas).reshape(-1, 4, 4),
        T_base_flange_true=F[idx],
        T_cam_target_true=C_true[idx],
        X_true=X,
        Y_true=Y,
        noise=noise,
        view_index=idx,
        reproj_rmse_px=np.array(rmse),
        n_requested=len(C_true),
    )
    return PointCapture(cap, [P] * len(idx), uvs, K, dist)
