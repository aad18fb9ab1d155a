"""Camera-to-target pose of one view from its detection (PnP), and projection of target points.

Poses follow the project's convention: ``T_cam_target`` maps target-frame points (metres) to the
camera frame (OpenCV's ``target2cam``, the ``rvec, tvec`` of ``cv2.solvePnP``). The reprojection
RMSE is ``sqrt(mean_i |uv_i - project(p_i)|^2)`` in pixels, the definition ``cv2.calibrateCamera``
uses, so the two figures compare.
"""

from __future__ import annotations

from typing import NamedTuple

import cv2
import numpy as np

from handeye.errors import DetectionError, InvalidArgumentError, InvalidPoseError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import exp_se3
from handeye.vision.detect import Detection

__all__ = [
    "PoseEstimate",
    "check_intrinsics",
    "estimate_pose",
    "mirror_pose",
    "planar_pose_pair",
    "project_points",
]


class PoseEstimate(NamedTuple):
    """Result of :func:`estimate_pose` (unpacks as ``T, rmse, residuals``).

    Attributes
    ----------
    T_cam_target : ndarray, shape (4, 4)
        Pose of the target in the camera frame, metres.
    reproj_rmse_px : float
        Reprojection RMSE over the detected points, pixels.
    residuals_px : ndarray, shape (M, 2)
        Detected minus projected image points, pixels.
    """

    T_cam_target: np.ndarray
    reproj_rmse_px: float
    residuals_px: np.ndarray


def check_intrinsics(K, dist) -> tuple[np.ndarray, np.ndarray]:
    """Validate a camera matrix and distortion vector; return them as float64 arrays.

    Parameters
    ----------
    K : array_like, shape (3, 3)
        Camera matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
    dist : array_like, shape (n,) with n in (0, 4, 5, 8, 12, 14), or None
        OpenCV distortion coefficients (k1, k2, p1, p2[, k3[, ...]]); None means none.
    """
    K = np.asarray(K, dtype=np.float64)
    if K.shape != (3, 3):
        raise InvalidArgumentError(f"K: expected shape (3, 3), got {K.shape}")
    if not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise InvalidArgumentError(
            f"K: focal lengths must be finite and positive, got {K[0, 0]}, {K[1, 1]}"
        )
    if not np.allclose(K[2], [0, 0, 1]) or K[1, 0] != 0:
        raise InvalidArgumentError(
            f"K: expected last row [0, 0, 1] and K[1, 0] == 0, got {K.tolist()}"
        )
    dist = np.zeros(5) if dist is None else np.asarray(dist, dtype=np.float64).ravel()
    if dist.size not in (0, 4, 5, 8, 12, 14):
        raise InvalidArgumentError(
            f"dist: expected 0, 4, 5, 8, 12 or 14 coefficients, got {dist.size}"
        )
    if not np.all(np.isfinite(dist)):
        raise InvalidArgumentError(f"dist: coefficients must be finite, got {dist.tolist()}")
    return K, (np.zeros(5) if dist.size == 0 else dist)


def _pose_from_rt(rvec, tvec) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = cv2.Rodrigues(np.asarray(rvec, dtype=np.float64).reshape(3))[0]
    T[:3, 3] = np.asarray(tvec, dtype=np.float64).reshape(3)
    return T


def project_points(T_cam_target, object_points, K, dist=None) -> np.ndarray:
    """Project target-frame points into the image.

    Parameters
    ----------
    T_cam_target : array_like, shape (4, 4)
        Pose of the target in the camera frame, metres.
    object_points : array_like, shape (M, 3)
        Points in the target frame, metres.
    K, dist : camera matrix (3, 3) and distortion coefficients (see :func:`check_intrinsics`).

    Returns
    -------
    uv : ndarray, shape (M, 2)
        Pixels.
    """
    K, dist = check_intrinsics(K, dist)
    T = np.asarray(T_cam_target, dtype=np.float64)
    if T.shape != (4, 4):
        raise InvalidPoseError(f"T_cam_target: expected shape (4, 4), got {T.shape}")
    return _project(T, np.asarray(object_points, dtype=np.float64).reshape(-1, 3), K, dist)


def _project(T: np.ndarray, P: np.ndarray, K: np.ndarray, dist: np.ndarray) -> np.ndarray:
    """:func:`project_points` of checked input (T (4, 4), P (M, 3), K and dist as
    :func:`check_intrinsics` returns them): a view's PnP projects several times, checked once."""
    if len(P) == 0:
        return np.zeros((0, 2))
    rvec = cv2.Rodrigues(T[:3, :3])[0]
    uv, _ = cv2.projectPoints(P, rvec, T[:3, 3].copy(), K, dist)
    return uv.reshape(-1, 2)


def estimate_pose(detection: Detection, K, dist=None) -> PoseEstimate:
    """Pose of the target in the camera from one detection.

    ``cv2.solvePnPGeneric`` with ``SOLVEPNP_IPPE`` (the planar-target solver: the finite one of
    its two solutions, in front of the camera, with the lower reprojection error), else
    ``SOLVEPNP_SQPNP``, else ``SOLVEPNP_ITERATIVE``; then Levenberg-Marquardt refinement of the
    reprojection error (``cv2.solvePnPRefineLM``), kept where it lowers the error.

    Parameters
    ----------
    detection : Detection
        A successful detection (at least 4 points).
    K, dist : camera matrix (3, 3) and distortion coefficients (see :func:`check_intrinsics`).

    Returns
    -------
    PoseEstimate
        ``(T_cam_target (4, 4) metres, reproj_rmse_px, residuals_px (M, 2))``.

    Raises
    ------
    DetectionError
        ``"<name>: ..."`` if the detection failed, has fewer than 4 points, or no solver gives a
        finite pose with the target in front of the camera.
    """
    K, dist = check_intrinsics(K, dist)
    if not detection.success:
        raise DetectionError(f"{detection.name}: no pose, detection failed ({detection.reason})")
    P = np.ascontiguousarray(detection.object_points, dtype=np.float64)
    uv = np.ascontiguousarray(detection.uv, dtype=np.float64)
    if len(P) < 4:
        raise DetectionError(f"{detection.name}: PnP needs at least 4 points, got {len(P)}")
    rvec, tvec = _initial_pose(P, uv, K, dist, detection.name)
    T = _pose_from_rt(rvec, tvec)
    refined = _pose_from_rt(*cv2.solvePnPRefineLM(P, uv, K, dist, rvec, tvec, LM_CRITERIA))
    if _usable(refined, P) and _rmse(refined, P, uv, K, dist) <= _rmse(T, P, uv, K, dist):
        T = refined  # LM can diverge on exact points: keep the start where it does not improve
    residuals = uv - _project(T, P, K, dist)
    rmse = float(np.sqrt(np.mean(np.sum(residuals**2, axis=1))))
    return PoseEstimate(T, rmse, residuals)


#: Levenberg-Marquardt's stopping rule for a view's pose: OpenCV's default (20 iterations, a
#: step below FLT_EPSILON) stops 2e-7 rad from the exact pose on exact points in OpenCV 4.14.
LM_CRITERIA = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 100, 1e-12)
#: The PnP solvers tried in turn for a view's start pose: IPPE (planar targets, both of its
#: solutions), then SQPnP and OpenCV's iterative solver (any target). On exact image points
#: with lens distortion IPPE can return ``ok`` with a NaN pose (OpenCV 5.1), so every
#: solution is checked before it is used.
_PNP_FALLBACKS = (("SQPNP", cv2.SOLVEPNP_SQPNP), ("ITERATIVE", cv2.SOLVEPNP_ITERATIVE))


def _usable(T: np.ndarray, P: np.ndarray) -> bool:
    """Whether a pose is finite and puts every target point in front of the camera."""
    return bool(np.all(np.isfinite(T)) and np.all((P @ T[:3, :3].T + T[:3, 3])[:, 2] > 0))


def _rmse(T: np.ndarray, P: np.ndarray, uv: np.ndarray, K, dist) -> float:
    """Reprojection RMSE of the points P under pose T, pixels (inf where not finite)."""
    r = uv - _project(T, P, K, dist)
    e = float(np.sqrt(np.mean(np.sum(r**2, axis=1))))
    return e if np.isfinite(e) else float("inf")


def _initial_pose(
    P: np.ndarray, uv: np.ndarray, K, dist, name: str
) -> tuple[np.ndarray, np.ndarray]:
    """``(rvec, tvec)`` of a view's start pose: the usable PnP solution with the lowest
    reprojection error, IPPE's first, then :data:`_PNP_FALLBACKS`; else a one-line error that
    says what each solver gave."""
    tried = []
    if np.ptp(P[:, 2]) <= 1e-9:  # a planar target in its z = 0 plane
        n, rvecs, tvecs, _ = cv2.solvePnPGeneric(P, uv, K, dist, flags=cv2.SOLVEPNP_IPPE)
        good = [
            (r, t)
            for r, t in zip(rvecs[:n], tvecs[:n], strict=True)
            if _usable(_pose_from_rt(r, t), P)
        ]
        if good:
            return min(good, key=lambda rt: _rmse(_pose_from_rt(*rt), P, uv, K, dist))
        tried.append("IPPE " + ("no solution" if n == 0 else "non-finite or behind the camera"))
    for label, flag in _PNP_FALLBACKS:
        try:
            ok, rvec, tvec = cv2.solvePnP(P, uv, K, dist, flags=flag)
        except cv2.error:
            ok = False
        if ok and _usable(_pose_from_rt(rvec, tvec), P):
            return rvec, tvec
        tried.append(f"{label} " + ("non-finite or behind the camera" if ok else "failed"))
    raise DetectionError(f"{name}: PnP found no pose in front of the camera ({'; '.join(tried)})")


def planar_pose_pair(object_points, uv, K, dist=None) -> tuple[np.ndarray, np.ndarray | None]:
    """Both solutions of planar PnP (IPPE): the better one and the mirror one, or None.

    A planar target seen from afar fixes its pose only up to a reflection of its normal about
    the line of sight; ``cv2.solvePnPGeneric`` with ``SOLVEPNP_IPPE`` returns both, ordered by
    reprojection error. Robust hand-eye (``calibrate(..., T_cam_target_alt=...)``) tries the
    second where the first disagrees with the robot.

    Parameters
    ----------
    object_points : array_like, shape (M, 3)
        The points in the target frame, z = 0, metres (M >= 4).
    uv : array_like, shape (M, 2)
        Their image points, pixels.
    K, dist : camera matrix (3, 3) and distortion coefficients (see :func:`check_intrinsics`).

    Returns
    -------
    (T_cam_target, T_cam_target_alt)
        Poses (4, 4) of the target in the camera, metres; the second is None when IPPE returns
        one solution.

    Raises
    ------
    DetectionError
        With fewer than 4 points, or when IPPE fails.
    """
    K, dist = check_intrinsics(K, dist)
    P = np.ascontiguousarray(object_points, dtype=np.float64).reshape(-1, 3)
    q = np.ascontiguousarray(uv, dtype=np.float64).reshape(-1, 2)
    if len(P) < 4:
        raise DetectionError(f"planar PnP needs at least 4 points, got {len(P)}")
    n, rvecs, tvecs, _ = cv2.solvePnPGeneric(P, q, K, dist, flags=cv2.SOLVEPNP_IPPE)
    poses = [_pose_from_rt(r, t) for r, t in zip(rvecs[:n], tvecs[:n], strict=True)]
    poses = [T for T in poses if np.all(np.isfinite(T))]
    if not poses:
        raise DetectionError("planar PnP (IPPE) found no finite solution")
    return poses[0], (poses[1] if len(poses) > 1 else None)


def mirror_pose(detection: Detection, T_cam_target, K, dist=None) -> np.ndarray | None:
    """The other planar (IPPE) solution of a view whose pose is ``T_cam_target``, or None.

    Of the two solutions of ``cv2.solvePnPGeneric`` (``SOLVEPNP_IPPE``), the one farther in
    rotation from ``T_cam_target`` (the view's chosen pose, e.g. from :func:`estimate_pose`),
    refined by Levenberg-Marquardt like the chosen one. Robust hand-eye
    (``calibrate(..., T_cam_target_alt=...)``) uses it where the chosen pose disagrees with the
    robot: a planar target seen nearly head-on or from afar can make PnP pick the mirror.

    Parameters
    ----------
    detection : Detection
        A successful detection (at least 4 points, planar target).
    T_cam_target : array_like, shape (4, 4)
        The view's chosen pose of the target in the camera, metres.
    K, dist : camera matrix (3, 3) and distortion coefficients (see :func:`check_intrinsics`).

    Returns
    -------
    ndarray, shape (4, 4), or None
        The mirror pose, metres; None when IPPE gives one solution, or when the refined mirror
        falls back onto ``T_cam_target`` (within 0.01 deg) or behind the camera.
    """
    P = np.ascontiguousarray(detection.object_points, dtype=np.float64).reshape(-1, 3)
    uv = np.ascontiguousarray(detection.uv, dtype=np.float64).reshape(-1, 2)
    if len(P) < 4 or np.ptp(P[:, 2]) > 1e-9:  # not a planar target in its z = 0 plane
        return None
    T = np.asarray(T_cam_target, dtype=np.float64)
    K, dist = check_intrinsics(K, dist)
    n, rvecs, tvecs, _ = cv2.solvePnPGeneric(P, uv, K, dist, flags=cv2.SOLVEPNP_IPPE)
    poses = [_pose_from_rt(r, t) for r, t in zip(rvecs[:n], tvecs[:n], strict=True)]
    poses = [c for c in poses if np.all(np.isfinite(c))]
    if len(poses) < 2:
        return None
    far = max(poses, key=lambda c: _angle(c[:3, :3], T[:3, :3]))
    # Both vectors as (3, 1): solvePnPRefineLM misreads a (3,) translation.
    rvec, tvec = cv2.solvePnPRefineLM(
        P, uv, K, dist, cv2.Rodrigues(far[:3, :3])[0], far[:3, 3].reshape(3, 1).copy(), LM_CRITERIA
    )
    alt = _pose_from_rt(rvec, tvec)
    depth = (P @ alt[:3, :3].T + alt[:3, 3])[:, 2]
    if not np.all(np.isfinite(alt)) or np.any(depth <= 0):
        return None
    if np.degrees(_angle(alt[:3, :3], T[:3, :3])) < 0.01:
        return None
    return alt


def _angle(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle of ``R_a^T R_b``, radians."""
    return float(np.arccos(np.clip((np.trace(R_a.T @ R_b) - 1.0) / 2.0, -1.0, 1.0)))


def pose_covariance(T_cam_target, object_points, K, dist=None) -> np.ndarray:
    """Covariance (6, 6) of a PnP board pose for one pixel of image noise per axis.

    The pose is perturbed on the right, ``T_cam_target @ exp([omega, v])`` with ``omega``
    (rad) and ``v`` (m) in the target frame; for i.i.d. Gaussian corner noise of ``sigma`` px
    per image axis the pose's covariance is ``sigma^2 (J^T J)^-1`` to first order, ``J``
    (2M, 6) the Jacobian of the projected points (central differences). Depth along the line
    of sight and rotation about the board's in-plane axes dominate it.

    Parameters
    ----------
    T_cam_target : array_like, shape (4, 4)
        Pose of the target in the camera, metres.
    object_points : array_like, shape (M, 3)
        Observed points in the target frame, metres (M >= 3, not collinear).
    K, dist : camera matrix (3, 3) and distortion coefficients (see :func:`check_intrinsics`).

    Returns
    -------
    ndarray, shape (6, 6)
        ``(J^T J)^-1`` in rad and m; infinite where the points do not fix the pose.
    """
    K, dist = check_intrinsics(K, dist)
    T = np.asarray(T_cam_target, dtype=np.float64)
    P = np.asarray(object_points, dtype=np.float64).reshape(-1, 3)
    h = 1e-6
    steps = np.concatenate([np.eye(6), -np.eye(6)]) * h
    Tp = T @ exp_se3(steps)  # (12, 4, 4)
    p_cam = np.einsum("kij,mj->kmi", Tp[:, :3, :3], P) + Tp[:, None, :3, 3]
    uv = project_pinhole(p_cam, K, dist)  # (12, M, 2)
    J = ((uv[:6] - uv[6:]) / (2 * h)).reshape(6, -1).T  # (2M, 6)
    N = J.T @ J
    if np.linalg.cond(N) > 1e12:
        return np.full((6, 6), np.inf)
    return np.linalg.inv(N)


def pose_covariances(T_cam_target, object_points, K, dist=None) -> np.ndarray:
    """:func:`pose_covariance` of each view (N, 6, 6): poses (N, 4, 4), metres, and a sequence
    of N point arrays (M_i, 3) in the target frame, metres."""
    return np.array(
        [pose_covariance(T, P, K, dist) for T, P in zip(T_cam_target, object_points, strict=True)]
    ).reshape(-1, 6, 6)
