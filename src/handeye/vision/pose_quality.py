"""Whether a view's corners determine its pose: the PnP pose's covariance under the noise model.

Rule (used by :func:`handeye.vision.detect_views`): a view is kept when its detected points
determine a pose: at least 4 points, not all on one line, and a PnP rotation whose predicted
standard deviation is at most :data:`MAX_ROTATION_SIGMA_DEG`. A view that passes is kept however
few its points: whether it agrees with the others, and whether planar PnP chose the mirror pose
(the board's normal reflected about the line of sight, which a few close points or a distant
head-on view cannot rule out), is for the later stages to judge (the PnP-RMSE outlier test, the
robust stage with its planar-flip repair, the suspect-view flags).

Noise model: each detected corner errs by independent Gaussian noise of standard deviation
sigma per image axis; sigma is the set's own, pooled over its views,
``sigma^2 = sum_v SSE_v / sum_v (2 M_v - 6)`` (SSE the view's squared PnP residuals, M its
points, 6 the pose's degrees of freedom). The pose's covariance is the Gauss-Newton one,
``sigma^2 (J^T J)^-1`` (:func:`handeye.vision.pnp.pose_covariance`); the rotation's standard
deviation is the square root of the largest eigenvalue of its (3, 3) rotation block.

The bound, 5 deg: the Gauss-Newton covariance describes the pose's error only while the
rotation's second-order terms, relatively about sigma / 2 (sigma in radians), are small; at
5 deg they are 4 % of it. Beyond that the points do not determine a pose to which an error
model applies, and the view is left out with its predicted sigma; below it the pose and its
precision are known, and how much the view may weigh is the later stages' call.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.vision.detect import Detection
from handeye.vision.pnp import PoseEstimate, pose_covariance

__all__ = ["MAX_ROTATION_SIGMA_DEG", "pooled_sigma_px", "rotation_sigma_deg", "undetermined"]

#: Largest predicted standard deviation of a kept view's PnP rotation, degrees.
MAX_ROTATION_SIGMA_DEG = 5.0
#: Least ratio of the second to the first singular value of a view's centred target points: at
#: or below it the points lie on a line and fix no pose.
MIN_SPREAD_RATIO = 1e-3


def pooled_sigma_px(residuals_px: list[NDArray[np.float64]]) -> float:
    """The corner noise sigma per image axis pooled over views, pixels (module docstring).

    Parameters
    ----------
    residuals_px : list of ndarray, shape (M_v, 2)
        Each view's PnP residuals, pixels.
    """
    sse = sum(float(np.sum(r**2)) for r in residuals_px)
    dof = sum(max(2 * len(r) - 6, 0) for r in residuals_px)
    return float(np.sqrt(sse / dof)) if dof > 0 else 0.0


def rotation_sigma_deg(
    T_cam_target: NDArray[np.float64],
    object_points: NDArray[np.float64],
    K: NDArray[np.float64],
    dist: NDArray[np.float64] | None,
    sigma_px: float,
) -> float:
    """Predicted standard deviation of a PnP pose's rotation, degrees (module docstring).

    Parameters
    ----------
    T_cam_target : ndarray, shape (4, 4)
        The view's PnP pose of the target in the camera, metres.
    object_points : ndarray, shape (M, 3)
        The view's detected target points in the target frame, metres.
    K, dist : ndarray
        Camera matrix (3, 3), pixels, and OpenCV distortion coefficients.
    sigma_px : float
        Corner noise per image axis, pixels.

    Returns
    -------
    float
        The largest rotation standard deviation, degrees; inf when the points fix no pose.
    """
    P = np.asarray(object_points, dtype=np.float64).reshape(-1, 3)
    s = np.linalg.svd(P - P.mean(axis=0), compute_uv=False)
    if len(P) < 4 or s[0] == 0 or s[1] <= MIN_SPREAD_RATIO * s[0]:
        return float("inf")
    # The rotation block's eigenvalues are the same whichever frame the twist is taken in.
    cov = sigma_px**2 * pose_covariance(T_cam_target, P, K, dist)
    if not np.isfinite(cov).all():
        return float("inf")
    return float(np.degrees(np.sqrt(max(np.linalg.eigvalsh(cov[:3, :3]).max(), 0.0))))


def undetermined(
    detection: Detection,
    pose: PoseEstimate,
    K: NDArray[np.float64],
    dist: NDArray[np.float64],
    sigma_px: float,
    max_sigma_deg: float = MAX_ROTATION_SIGMA_DEG,
) -> str | None:
    """Why a view's points do not determine its pose under the rule, or None when they do.

    Parameters
    ----------
    detection : Detection
        The view's detection.
    pose : PoseEstimate
        Its PnP pose (:func:`handeye.vision.estimate_pose`).
    K, dist : ndarray
        Camera matrix (3, 3), pixels, and OpenCV distortion coefficients.
    sigma_px : float
        Corner noise per image axis, pixels (e.g. :func:`pooled_sigma_px`).
    max_sigma_deg : float
        The bound on the rotation's standard deviation, degrees.
    """
    n = len(detection.object_points)
    sigma = rotation_sigma_deg(pose.T_cam_target, detection.object_points, K, dist, sigma_px)
    if not np.isfinite(sigma):
        return f"pose not determined: the {n} points lie on a line or fix no pose"
    what = f"(corner noise {sigma_px:.3f} px, pooled over the views); show more of the target"
    if sigma > max_sigma_deg:
        return (
            f"pose not determined: {n} points give a PnP rotation sigma of {sigma:.2f} deg > "
            f"{max_sigma_deg} deg {what}"
        )
    return None
