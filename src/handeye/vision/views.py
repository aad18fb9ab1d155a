"""From a list of image files to per-view camera-to-target poses, with every rejection explained.

:func:`detect_views` reads each image, detects the target, settles the intrinsics (given,
estimated or refined), estimates each view's ``T_cam_target`` by PnP, makes the target's
orientation consistent across views, and drops outliers. A view that is left out is never
dropped silently: ``ViewSet.skipped`` lists ``(file, reason)`` for each, where the reason starts
with one of ``"unreadable"``, ``"detection failed"``, ``"image size"``, ``"pnp failed"``,
``"ambiguous orientation"`` or ``"outlier"``.

Orientation of symmetric targets
--------------------------------
For a target whose pattern looks the same after a rotation about its normal (see
:meth:`handeye.vision.targets.Target.symmetries`), each view's pose is known only up to
``T_cam_target @ inv(S_k)``. The candidate nearest in rotation to a reference is kept: the
robot-predicted pose ``T_cam_target_hint[i]`` when given, else the previously resolved view (the
first view fixes the target frame). If the nearest and the second-nearest candidates are less
than ``ambiguity_margin_deg`` apart in their distance to the reference, the view is rejected as
ambiguous rather than guessed. This assumes consecutive views turn the board by well under half
the symmetry angle about its normal (90 deg for a 180-degree-symmetric board); order the images
accordingly or pass hints.

Outliers
--------
A view is an outlier when its PnP RMSE exceeds ``max(outlier_floor_px, median + outlier_factor *
1.4826 * MAD)`` over the views (the MAD scaled to a standard deviation for Gaussian errors). With
estimated or refined intrinsics, the intrinsics are re-estimated once without the outliers and
the poses recomputed.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from handeye.errors import DetectionError, InvalidArgumentError, InvalidPoseError
from handeye.robust import robust_threshold
from handeye.vision.detect import Detection, detect, read_image
from handeye.vision.intrinsics import INTRINSICS_MODES, IntrinsicsResult, calibrate_intrinsics
from handeye.vision.pnp import PoseEstimate, check_intrinsics, estimate_pose
from handeye.vision.targets import Target

__all__ = ["ViewSet", "detect_views", "rotation_angle_deg"]


def rotation_angle_deg(R_a: np.ndarray, R_b: np.ndarray) -> float:
    """Angle of the rotation ``R_a^T @ R_b``, degrees."""
    c = (np.trace(R_a.T @ R_b) - 1.0) / 2.0
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


@dataclass(frozen=True, eq=False)
class ViewSet:
    """The views kept for calibration, and why the others were left out.

    Attributes
    ----------
    files : list of str
        Every image given, in order.
    kept : ndarray, shape (K,), int
        Indices into ``files`` of the views kept.
    detections : list of Detection
        One per kept view, orientation resolved.
    T_cam_target : ndarray, shape (K, 4, 4)
        Pose of the target in the camera frame per kept view, metres.
    reproj_rmse_px : ndarray, shape (K,)
        PnP reprojection RMSE per kept view, pixels.
    residuals_px : list of ndarray, shape (M_k, 2)
        Detected minus projected image points per kept view, pixels.
    skipped : list of (str, str)
        ``(file, reason)`` for every view left out.
    intrinsics : IntrinsicsResult
        The intrinsics used (``mode``, ``K``, ``dist``, ``rmse_px`` over the kept views).
    image_size : tuple of int
        ``(width, height)``, pixels.
    outlier_threshold_px : float
        The RMSE above which a view was an outlier.
    """

    files: list[str]
    kept: np.ndarray
    detections: list[Detection]
    T_cam_target: np.ndarray
    reproj_rmse_px: np.ndarray
    residuals_px: list[np.ndarray]
    skipped: list[tuple[str, str]]
    intrinsics: IntrinsicsResult
    image_size: tuple[int, int]
    outlier_threshold_px: float

    @property
    def uv(self) -> list[np.ndarray]:
        """Image points per kept view, each (M_k, 2), pixels."""
        return [d.uv for d in self.detections]

    @property
    def K(self) -> np.ndarray:
        """Camera matrix used, (3, 3), pixels."""
        return self.intrinsics.K

    @property
    def dist(self) -> np.ndarray:
        """Distortion coefficients used."""
        return self.intrinsics.dist

    @property
    def intrinsics_mode(self) -> str:
        """``"given"``, ``"estimate"`` or ``"refine"``."""
        return self.intrinsics.mode

    @property
    def intrinsics_rmse_px(self) -> float:
        """Reprojection RMSE of the intrinsics over all kept points, pixels."""
        return self.intrinsics.rmse_px

    @property
    def kept_files(self) -> list[str]:
        """File of each kept view."""
        return [self.files[i] for i in self.kept]


def detect_views(
    image_paths: Sequence[str | Path],
    target: Target,
    K=None,
    dist=None,
    intrinsics: str = "given",
    *,
    outlier_factor: float = 3.0,
    outlier_floor_px: float = 0.5,
    T_cam_target_hint: np.ndarray | None = None,
    ambiguity_margin_deg: float = 30.0,
    detect_options: Mapping[str, Any] | None = None,
    calib_flags: int = 0,
    progress: Callable[[int, int, str], None] | None = None,
) -> ViewSet:
    """Detect the target in every image and estimate each kept view's camera-to-target pose.

    Parameters
    ----------
    image_paths : sequence of path
        Image files, one per view.
    target : Target
        The calibration target.
    K : array_like, shape (3, 3), optional
        Camera matrix, pixels (required for ``intrinsics="given"`` and ``"refine"``).
    dist : array_like, optional
        Distortion coefficients (OpenCV order); default none.
    intrinsics : {"given", "estimate", "refine"}
        See :mod:`handeye.vision.intrinsics`.
    outlier_factor : float
        k in ``median + k * 1.4826 * MAD`` (see the module docstring).
    outlier_floor_px : float
        No view with a PnP RMSE at or below this is an outlier, pixels.
    T_cam_target_hint : array_like, shape (N, 4, 4), optional
        Predicted pose per image (e.g. from the robot and a hand-eye guess), used only to choose
        among a symmetric target's orientations.
    ambiguity_margin_deg : float
        Least separation of the two nearest orientation candidates, degrees.
    detect_options : mapping, optional
        Keyword arguments for :func:`handeye.vision.detect.detect` (``blob_params``,
        ``aruco_params``, ``min_points``).
    calib_flags : int
        Extra ``cv2.CALIB_*`` flags for estimating or refining intrinsics.
    progress : callable, optional
        Called as ``progress(i, n, file)`` before image i of n is processed.

    Returns
    -------
    ViewSet

    Raises
    ------
    DetectionError
        If no view (or, for estimated intrinsics, fewer than 3 views) survives; the message
        lists every file and its reason.
    """
    if intrinsics not in INTRINSICS_MODES:
        raise InvalidArgumentError(
            f"intrinsics: expected one of {INTRINSICS_MODES}, got {intrinsics!r}"
        )
    if intrinsics in ("given", "refine") and K is None:
        raise InvalidArgumentError(f"K: intrinsics={intrinsics!r} needs a camera matrix")
    if K is not None:
        K, dist = check_intrinsics(K, dist)
    if outlier_factor <= 0 or outlier_floor_px < 0:
        raise InvalidArgumentError(
            f"outlier_factor, outlier_floor_px: expected > 0 and >= 0, got {outlier_factor}, "
            f"{outlier_floor_px}"
        )
    files = [str(p) for p in image_paths]
    n = len(files)
    hints = None
    if T_cam_target_hint is not None:
        hints = np.asarray(T_cam_target_hint, dtype=np.float64)
        if hints.shape != (n, 4, 4):
            raise InvalidPoseError(
                f"T_cam_target_hint: expected shape ({n}, 4, 4), got {hints.shape}"
            )
    options = dict(detect_options or {})
    skipped: dict[int, str] = {}
    dets: dict[int, Detection] = {}
    image_size: tuple[int, int] | None = None
    for i, f in enumerate(files):
        if progress is not None:
            progress(i, n, f)
        try:
            img = read_image(f)
        except DetectionError as exc:
            skipped[i] = f"unreadable: {exc}"
            continue
        d = detect(img, target, name=f, **options)
        if not d.success:
            skipped[i] = f"detection failed: {d.reason}"
            continue
        if image_size is None:
            image_size = d.image_size
        elif d.image_size != image_size:
            skipped[i] = f"image size {d.image_size} differs from the first view's {image_size}"
            continue
        dets[i] = d

    def fail(what: str) -> DetectionError:
        lines = "; ".join(f"{files[i]}: {r}" for i, r in sorted(skipped.items()))
        return DetectionError(f"{what} ({len(dets)} of {n} views usable). {lines}")

    need = 3 if intrinsics == "estimate" else 1
    if len(dets) < need:
        raise fail(f"too few views with the target for intrinsics={intrinsics!r}")

    def settle(indices: list[int]) -> tuple[IntrinsicsResult | None, np.ndarray, np.ndarray]:
        if intrinsics == "given":
            return None, K, dist
        res = calibrate_intrinsics(
            [dets[i] for i in indices],
            image_size,
            mode=intrinsics,
            K=K,
            dist=dist,
            flags=calib_flags,
        )
        return res, res.K, res.dist

    def poses(indices: list[int], K_, dist_) -> dict[int, PoseEstimate]:
        out = {}
        for i in indices:
            try:
                out[i] = estimate_pose(dets[i], K_, dist_)
            except DetectionError as exc:
                skipped[i] = f"pnp failed: {exc}"
        return out

    order = sorted(dets)
    _, K_used, dist_used = settle(order)
    est = poses(order, K_used, dist_used)
    order = [i for i in order if i in est]

    # Make a symmetric target's orientation consistent across views.
    S = target.symmetries()
    if len(S) > 1:
        perms = target.symmetry_permutations()
        S_inv = np.linalg.inv(S)
        previous = None
        for i in list(order):
            reference = hints[i] if hints is not None else previous
            if reference is None:
                previous = est[i].T_cam_target
                continue
            cands = est[i].T_cam_target @ S_inv
            angles = np.array([rotation_angle_deg(reference[:3, :3], c[:3, :3]) for c in cands])
            rank = np.argsort(angles)
            best, second = rank[0], rank[1]
            if angles[second] - angles[best] < ambiguity_margin_deg:
                skipped[i] = (
                    f"ambiguous orientation: the target's symmetric orientations are "
                    f"{angles[best]:.1f} and {angles[second]:.1f} deg from the reference pose "
                    f"(need a margin of {ambiguity_margin_deg} deg)"
                )
                order.remove(i)
                continue
            if best != 0:
                dets[i] = dets[i].relabel(perms[best], target)
                est[i] = estimate_pose(dets[i], K_used, dist_used)
            previous = est[i].T_cam_target
    if len(order) < need:
        raise fail("too few views left after resolving the target's orientation")

    # Robust outlier rejection on the PnP RMSE.
    rmse = np.array([est[i].reproj_rmse_px for i in order])
    rule = robust_threshold(rmse, k=outlier_factor, floor=outlier_floor_px)
    med, mad, threshold = rule.median, rule.mad, rule.threshold
    outliers = [i for i, r in zip(order, rmse, strict=True) if r > threshold]
    for i in outliers:
        skipped[i] = (
            f"outlier: PnP reprojection RMSE {est[i].reproj_rmse_px:.3f} px > {threshold:.3f} px "
            f"(median {med:.3f} px + {outlier_factor} * 1.4826 * MAD {mad:.3f} px, "
            f"floor {outlier_floor_px} px)"
        )
    order = [i for i in order if i not in outliers]
    if len(order) < need:
        raise fail("too few views left after removing PnP outliers")

    result, K_used, dist_used = settle(order)
    if outliers and intrinsics != "given":
        est = poses(order, K_used, dist_used)
        order = [i for i in order if i in est]
    kept = [est[i] for i in order]
    if intrinsics == "given":
        sq = sum(float(np.sum(e.residuals_px**2)) for e in kept)
        npts = sum(len(e.residuals_px) for e in kept)
        result = IntrinsicsResult(
            K=K_used,
            dist=dist_used,
            mode="given",
            rmse_px=float(np.sqrt(sq / npts)),
            per_view_rmse_px=np.array([e.reproj_rmse_px for e in kept]),
            T_cam_target=np.array([e.T_cam_target for e in kept]),
        )
    return ViewSet(
        files=files,
        kept=np.array(order, dtype=np.int64),
        detections=[dets[i] for i in order],
        T_cam_target=np.array([e.T_cam_target for e in kept]).reshape(-1, 4, 4),
        reproj_rmse_px=np.array([e.reproj_rmse_px for e in kept]),
        residuals_px=[e.residuals_px for e in kept],
        skipped=[(files[i], r) for i, r in sorted(skipped.items())],
        intrinsics=result,
        image_size=image_size,
        outlier_threshold_px=float(threshold),
    )
