"""Camera intrinsics: use the given ones, estimate them from the views, or refine the given ones.

Every mode returns an :class:`IntrinsicsResult` with the intrinsics used, the mode, and the
reprojection RMSE over every detected point of every view (pixels; ``sqrt(sum |r|^2 / n_points)``,
``cv2.calibrateCamera``'s definition), so a report can say which intrinsics were used and how well
they fit.

- ``"given"``: K and dist as supplied; the RMSE is that of per-view PnP (:func:`estimate_pose`).
- ``"auto"``: the given camera, unless the images show it inconsistent by a stated test; then
  refined in only the parameters the views determine (:mod:`handeye.vision.intrinsics_select`).
- ``"estimate"``: ``cv2.calibrateCamera`` from the detections alone (OpenCV's planar-target
  initialisation), in only the parameters the views determine; needs at least 3 views.
- ``"refine"``: ``cv2.calibrateCamera`` with ``CALIB_USE_INTRINSIC_GUESS``, starting from the
  given K (and dist, if given), in only the parameters the views determine.

With ``flags`` given (``cv2.CALIB_*``), ``"estimate"`` and ``"refine"`` fit the model those flags
say instead of choosing one. A fitted model carries the covariance of its free parameters
(:func:`handeye.vision.intrinsics_select.intrinsics_covariance`).
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import cv2
import numpy as np

from handeye.errors import DetectionError, HandEyeWarning, InvalidArgumentError
from handeye.parallel import check_jobs
from handeye.vision.detect import Detection
from handeye.vision.intrinsics_select import (
    PARAMETERS,
    CameraFits,
    IntrinsicsTest,
    _theta,
    candidate_flags,
    intrinsics_covariance,
    select_model,
)
from handeye.vision.pnp import _pose_from_rt, check_intrinsics, estimate_pose

__all__ = ["INTRINSICS_MODES", "IntrinsicsResult", "calibrate_intrinsics"]

INTRINSICS_MODES = ("given", "auto", "estimate", "refine")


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
        ``"given"``, ``"estimate"`` or ``"refine"``: what was used (``"auto"`` resolves to
        ``"given"`` or ``"refine"``).
    rmse_px : float
        Reprojection RMSE over all points of all views, pixels.
    per_view_rmse_px : ndarray, shape (N,)
        RMSE of each view, pixels.
    T_cam_target : ndarray, shape (N, 4, 4)
        Per-view target poses in the camera frame consistent with K and dist, metres.
    std_intrinsics : ndarray or None
        Standard deviations of (fx, fy, cx, cy, k1, k2, p1, p2, k3, ...) from
        ``cv2.calibrateCameraExtended`` (None in mode ``"given"``).
    free : tuple of str
        The parameters fitted to these views (of :data:`~handeye.vision.intrinsics_select.
        PARAMETERS`; empty when the given camera was used).
    cov : ndarray, shape (p, p), or None
        Covariance of the ``free`` parameters (px, and unitless for distortion), None when
        nothing was fitted.
    test : IntrinsicsTest or None
        How the model was chosen (held-out errors, the test of a given camera); None when the
        mode or the flags fixed it.
    given_K, given_dist : ndarray or None
        The camera the user gave (None without one), for the report of what changed.
    """

    K: np.ndarray
    dist: np.ndarray
    mode: str
    rmse_px: float
    per_view_rmse_px: np.ndarray
    T_cam_target: np.ndarray
    std_intrinsics: np.ndarray | None = None
    free: tuple[str, ...] = ()
    cov: np.ndarray | None = None
    test: IntrinsicsTest | None = None
    given_K: np.ndarray | None = None
    given_dist: np.ndarray | None = None

    def changes(self) -> list[tuple[str, float, float, float]]:
        """Per fitted parameter of a given camera: ``(name, given, used, sigma)``."""
        if self.given_K is None or self.given_dist is None or self.cov is None:
            return []
        g = _theta(self.given_K, self.given_dist)
        u = _theta(self.K, self.dist)
        sig = np.sqrt(np.clip(np.diag(self.cov), 0.0, None))
        return [
            (f, float(g[PARAMETERS.index(f)]), float(u[PARAMETERS.index(f)]), float(s))
            for f, s in zip(self.free, sig, strict=True)
        ]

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
    choose: bool = True,
    hand_poses: np.ndarray | None = None,
    jobs: int | None = None,
) -> IntrinsicsResult:
    """Intrinsics for a set of detections of one camera.

    Parameters
    ----------
    detections : sequence of Detection
        Successful detections, one per view.
    image_size : tuple of int
        ``(width, height)``, pixels.
    mode : {"given", "auto", "estimate", "refine"}
        See the module docstring.
    K : array_like, shape (3, 3), optional
        Camera matrix, pixels: required for ``"given"`` and ``"refine"``.
    dist : array_like, optional
        Distortion coefficients; default none (zeros). In ``"estimate"`` mode it is ignored.
    flags : int
        ``cv2.CALIB_*`` flags for ``cv2.calibrateCamera`` (e.g. ``cv2.CALIB_FIX_K3``): with
        them, the model they say is fitted instead of the one the views determine.
    choose : bool
        Choose the model by the views (the module docstring); False fits the model of
        ``flags`` (all five coefficients without flags) and keeps a given camera in ``"auto"``.
    hand_poses : ndarray, shape (N, 4, 4), optional
        The views' hand poses (``T_base_flange`` eye-in-hand, its inverse eye-to-hand),
        metres: ``"auto"`` then tests a given camera through the robot chain.
    jobs : int, optional
        Threads fitting the candidate models (:class:`~handeye.vision.intrinsics_select.
        CameraFits`): None or 0, every core this process may use; 1, this thread alone. The
        result does not depend on it, bit for bit.

    Raises
    ------
    InvalidArgumentError
        On an unknown mode, a missing K, or too few views.
    DetectionError
        If a detection failed (its name is in the message).
    """
    detections, size = _checked_request(detections, image_size, mode, K)
    if mode == "given":
        return _given(detections, *check_intrinsics(K, dist))
    given = None if K is None else check_intrinsics(K, dist)
    if mode == "auto" and given is None:
        mode = "estimate"
    if mode == "auto" and not choose:
        assert given is not None
        return _given(detections, *given)
    if flags or not choose:  # the caller's flags fix the model
        fit_mode = "estimate" if given is None or mode == "estimate" else "refine"
        return _fitted(CameraFits(detections, size), fit_mode, given, flags)
    guess = given if mode in ("auto", "refine") else None
    K0, d0 = guess or (None, None)
    fits = CameraFits(detections, size, K0, d0, workers=check_jobs(jobs))
    free, test = select_model(fits, mode == "auto", hand_poses)
    if free is None:  # the given camera passed the test
        assert given is not None
        return replace(_given(detections, *given), test=test)
    fit_mode = "estimate" if guess is None else "refine"
    flags = candidate_flags(free, 5 if given is None else max(5, len(given[1])), guess is not None)
    res = _fitted(fits, fit_mode, guess, flags)
    cov = intrinsics_covariance(detections, res.T_cam_target, res.K, res.dist, free)
    return replace(res, free=tuple(free), cov=cov, test=test)


def _checked_request(
    detections: Sequence[Detection], image_size: tuple[int, int], mode: str, K
) -> tuple[list[Detection], tuple[int, int]]:
    """The detections as a list and the image size, after checking the request (a one-line
    error for an unknown mode, a missing K, a failed detection or too few views)."""
    if mode not in INTRINSICS_MODES:
        raise InvalidArgumentError(f"mode: expected one of {INTRINSICS_MODES}, got {mode!r}")
    dets = list(detections)
    for d in dets:
        if not d.success:
            raise DetectionError(f"{d.name}: cannot use a failed detection ({d.reason})")
    width, height = (int(v) for v in image_size)
    if width <= 0 or height <= 0:
        raise InvalidArgumentError(f"image_size: expected (width, height) > 0, got {image_size}")
    if mode in ("given", "refine") and K is None:
        raise InvalidArgumentError(f"K: mode {mode!r} needs a camera matrix")
    if K is not None:
        _check_principal_point(np.asarray(K, dtype=float), width, height, mode)
    minimum = 3 if mode == "estimate" or (mode == "auto" and K is None) else 1
    if len(dets) < minimum:
        raise InvalidArgumentError(
            f"detections: mode {mode!r} needs at least {minimum} views, got {len(dets)}"
        )
    return dets, (width, height)


def _check_principal_point(K: np.ndarray, width: int, height: int, mode: str) -> None:
    """A given camera whose principal point lies outside the images belongs to another
    resolution: refused where OpenCV would fit from it (it refuses such a start with a bare
    message), a warning with ``mode="given"``."""
    cx, cy = float(K[0, 2]), float(K[1, 2])
    if 0.0 <= cx <= width and 0.0 <= cy <= height:
        return
    msg = (
        f"K: the principal point ({cx:.1f}, {cy:.1f}) px lies outside the {width} x {height} px "
        "images: these intrinsics are for another resolution (scale fx, fy, cx, cy by the ratio "
        "of the image sizes) or leave the camera out to estimate it"
    )
    if mode != "given":
        raise InvalidArgumentError(msg)
    warnings.warn(msg, HandEyeWarning, stacklevel=4)


def _given(detections: Sequence[Detection], K: np.ndarray, dist: np.ndarray) -> IntrinsicsResult:
    """The record of given intrinsics: per-view PnP with them."""
    poses = [estimate_pose(d, K, dist) for d in detections]
    sq = np.array([np.sum(p.residuals_px**2) for p in poses])
    n = np.array([len(d.ids) for d in detections])
    return IntrinsicsResult(
        K=K,
        dist=dist,
        mode="given",
        rmse_px=float(np.sqrt(sq.sum() / n.sum())),
        per_view_rmse_px=np.array([p.reproj_rmse_px for p in poses]),
        T_cam_target=np.array([p.T_cam_target for p in poses]),
        given_K=K,
        given_dist=dist,
    )


def _fitted(
    fits: CameraFits,
    mode: str,
    given: tuple[np.ndarray, np.ndarray] | None,
    flags: int,
) -> IntrinsicsResult:
    """The model of ``flags`` fitted to all views of ``fits`` (the model choice's fit when it
    made this one), from ``given`` when ``mode`` is refine."""
    start = given if mode == "refine" else None
    if start is not None:
        flags |= cv2.CALIB_USE_INTRINSIC_GUESS
    rms, K1, dist1, rvecs, tvecs, std_int, _, per_view = fits.full(
        range(len(fits.dets)), flags, *(start or (None, None))
    )
    T = np.array([_pose_from_rt(r, t) for r, t in zip(rvecs, tvecs, strict=True)])
    return IntrinsicsResult(
        K=np.asarray(K1, dtype=np.float64),
        dist=np.asarray(dist1, dtype=np.float64).ravel(),
        mode=mode,
        rmse_px=float(rms),
        per_view_rmse_px=np.asarray(per_view, dtype=np.float64).ravel(),
        T_cam_target=T,
        std_intrinsics=np.asarray(std_int, dtype=np.float64).ravel(),
        given_K=None if given is None else given[0],
        given_dist=None if given is None else given[1],
    )
