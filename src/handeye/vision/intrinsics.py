"""Camera intrinsics: use the given ones, estimate them from the views, or refine the given ones.

All three modes return an :class:`IntrinsicsResult` with the intrinsics used, the mode, and the
reprojection RMSE over every detected point of every view (pixels; ``sqrt(sum |r|^2 / n_points)``,
``cv2.calibrateCamera``'s definition), so a report can say which intrinsics were used and how well
they fit.

- ``"given"``: K and dist as supplied; the RMSE is that of per-view PnP (:func:`estimate_pose`).
- ``"estimate"``: ``cv2.calibrateCamera`` from the detections alone (OpenCV's planar-target
  initialisation); needs at least 3 views.
- ``"refine"``: ``cv2.calibrateCamera`` with ``CALIB_USE_INTRINSIC_GUESS``, starting from the
  given K (and dist, if given).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from handeye.errors import DetectionError, HandEyeError, InvalidArgumentError
from handeye.vision.detect import Detection
from handeye.vision.pnp import _pose_from_rt, check_intrinsics, estimate_pose

__all__ = ["INTRINSICS_MODES", "IntrinsicsResult", "calibrate_intrinsics"]

INTRINSICS_MODES = ("given", "estimate", "refine")


@dataclass(frozen=True, eq=False)
class IntrinsicsResult:
    """Intrinsics used for a set of views and how well they fit.

    Attributes
    ----------
    K : ndarray, shape (3, 3)
        Camera matrix, pixels.
    dist : ndarray, shape (n,)
        OpenCV distortion coefficients (k1, k2, p1, p2, k3, ...).
    mode : str
        ``"given"``, ``"estimate"`` or ``"refine"``.
    rmse_px : float
        Reprojection RMSE over all points of all views, pixels.
    per_view_rmse_px : ndarray, shape (N,)
        RMSE of each view, pixels.
    T_cam_target : ndarray, shape (N, 4, 4)
        Per-view target poses in the camera frame consistent with K and dist, metres.
    std_intrinsics : ndarray or None
        Standard deviations of (fx, fy, cx, cy, k1, k2, p1, p2, k3, ...) from
        ``cv2.calibrateCameraExtended`` (None in mode ``"given"``).
    """

    K: np.ndarray
    dist: np.ndarray
    mode: str
    rmse_px: float
    per_view_rmse_px: np.ndarray
    T_cam_target: np.ndarray
    std_intrinsics: np.ndarray | None = None

    def summary(self) -> str:
        """One line: mode, focal lengths, principal point, RMSE."""
        K = self.K
        return (
            f"intrinsics {self.mode}: fx {K[0, 0]:.2f} fy {K[1, 1]:.2f} cx {K[0, 2]:.2f} "
            f"cy {K[1, 2]:.2f} px, reprojection RMSE {self.rmse_px:.3f} px"
        )


def calibrate_intrinsics(
    detections: Sequence[Detection],
    image_size: tuple[int, int],
    *,
    mode: str = "estimate",
    K=None,
    dist=None,
    flags: int = 0,
) -> IntrinsicsResult:
    """Intrinsics for a set of detections of one camera.

    Parameters
    ----------
    detections : sequence of Detection
        Successful detections, one per view.
    image_size : tuple of int
        ``(width, height)``, pixels.
    mode : {"given", "estimate", "refine"}
        See the module docstring.
    K : array_like, shape (3, 3), optional
        Camera matrix, pixels: required for ``"given"`` and ``"refine"``.
    dist : array_like, optional
        Distortion coefficients; default none (zeros). In ``"estimate"`` mode it is ignored.
    flags : int
        Extra ``cv2.CALIB_*`` flags for ``cv2.calibrateCamera`` (e.g. ``cv2.CALIB_FIX_K3``).

    Raises
    ------
    InvalidArgumentError
        On an unknown mode, a missing K, or too few views.
    DetectionError
        If a detection failed (its name is in the message).
    """
    if mode not in INTRINSICS_MODES:
        raise InvalidArgumentError(f"mode: expected one of {INTRINSICS_MODES}, got {mode!r}")
    detections = list(detections)
    for d in detections:
        if not d.success:
            raise DetectionError(f"{d.name}: cannot use a failed detection ({d.reason})")
    width, height = (int(v) for v in image_size)
    if width <= 0 or height <= 0:
        raise InvalidArgumentError(f"image_size: expected (width, height) > 0, got {image_size}")
    if mode in ("given", "refine") and K is None:
        raise InvalidArgumentError(f"K: mode {mode!r} needs a camera matrix")
    minimum = 3 if mode == "estimate" else 1
    if len(detections) < minimum:
        raise InvalidArgumentError(
            f"detections: mode {mode!r} needs at least {minimum} views, got {len(detections)}"
        )

    if mode == "given":
        K, dist = check_intrinsics(K, dist)
        poses = [estimate_pose(d, K, dist) for d in detections]
        sq = np.array([np.sum(p.residuals_px**2) for p in poses])
        n = np.array([len(d.ids) for d in detections])
        return IntrinsicsResult(
            K=K,
            dist=dist,
            mode=mode,
            rmse_px=float(np.sqrt(sq.sum() / n.sum())),
            per_view_rmse_px=np.array([p.reproj_rmse_px for p in poses]),
            T_cam_target=np.array([p.T_cam_target for p in poses]),
        )

    obj = [np.ascontiguousarray(d.object_points, dtype=np.float32) for d in detections]
    img = [np.ascontiguousarray(d.uv, dtype=np.float32) for d in detections]
    if mode == "refine":
        K0, dist0 = check_intrinsics(K, dist)
        flags |= cv2.CALIB_USE_INTRINSIC_GUESS
    else:
        K0, dist0 = None, None
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    try:
        rms, K1, dist1, rvecs, tvecs, std_int, _std_ext, per_view = cv2.calibrateCameraExtended(
            obj,
            img,
            (width, height),
            # OpenCV takes None for "no initial guess"; its stubs do not say so.
            None if K0 is None else K0.copy(),  # type: ignore[arg-type]
            None if dist0 is None else dist0.copy(),  # type: ignore[arg-type]
            flags=flags,
            criteria=criteria,
        )
    except cv2.error as exc:
        raise HandEyeError(f"cv2.calibrateCamera failed on {len(obj)} views: {exc}") from exc
    T = np.array([_pose_from_rt(r, t) for r, t in zip(rvecs, tvecs, strict=True)])
    return IntrinsicsResult(
        K=np.asarray(K1, dtype=np.float64),
        dist=np.asarray(dist1, dtype=np.float64).ravel(),
        mode=mode,
        rmse_px=float(rms),
        per_view_rmse_px=np.asarray(per_view, dtype=np.float64).ravel(),
        T_cam_target=T,
        std_intrinsics=np.asarray(std_int, dtype=np.float64).ravel(),
    )
