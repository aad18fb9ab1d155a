"""From a list of image files to per-view camera-to-target poses, with every rejection explained.

:func:`detect_views` reads each image, detects the target, settles the intrinsics (given,
estimated or refined), estimates each view's ``T_cam_target`` by PnP, makes the target's
orientation consistent across views, and drops outliers. The images are read and detected once
each, over the cores and through an optional cache of detections by image content
(:mod:`handeye.vision.image_batch`); the views' detections (kept or not) and small previews
stay in the :class:`ViewSet`, so a report needs no image again. A view that is left out is never
dropped silently: ``ViewSet.skipped`` lists ``(file, reason)`` for each, where the reason starts
with one of ``"unreadable"``, ``"detection failed"``, ``"image size"``, ``"pnp failed"``,
``"pose not determined"``, ``"ambiguous orientation"`` or ``"outlier"``.

A view with few points (a partial ChArUco or ArUco-grid view, down to PnP's 4) is kept when
its points determine a pose: not all on one line, and a PnP rotation whose predicted standard
deviation under the set's pooled corner noise is at most 5 deg (:mod:`handeye.vision.
pose_quality`); how much it agrees with the others is for the outlier test and the later
stages to judge.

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

With robot poses (``T_base_flange``, either setup) and no hints, the orientation comes from the
robot instead, whatever the image order (:mod:`handeye.vision.orientation`): first the rotation
angles of camera and robot motions must agree, then, with ``setup`` given, the closed-form
hand-eye consistency breaks the ties the angles leave; a view the robot poses cannot decide is
left out, saying so and what to do.

Outliers
--------
A view is an outlier when its PnP RMSE exceeds ``max(outlier_floor_px, median + outlier_factor *
1.4826 * MAD)`` over the views (the MAD scaled to a standard deviation for Gaussian errors). With
estimated or refined intrinsics, the intrinsics are re-estimated once without the outliers and
the poses recomputed.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from handeye.errors import DetectionError, HandEyeWarning, InvalidArgumentError, InvalidPoseError
from handeye.setup import Setup
from handeye.vision.detect import Detection
from handeye.vision.detection_cache import DetectionCache
from handeye.vision.image_batch import ImageResult, detect_images
from handeye.vision.intrinsics import INTRINSICS_MODES, IntrinsicsResult, calibrate_intrinsics
from handeye.vision.orientation import (
    ROBOT_ANGLE_TOL_DEG,
    orientations_from_robot,
    rotation_angle_deg,
)
from handeye.vision.pnp import PoseEstimate, check_intrinsics, estimate_pose
from handeye.vision.pose_quality import pooled_sigma_px, undetermined
from handeye.vision.robust import robust_threshold
from handeye.vision.targets import Target

__all__ = ["ViewSet", "detect_views", "rotation_angle_deg"]


def grouped_reasons(skipped: Sequence[tuple[str, str]], shown: int = 4) -> str:
    """``file: reason`` of skipped views, one entry per distinct reason with the files that
    share it (``a.png, b.png, ... (20 in all): reason``; ``every view: reason`` when they all
    share one), at most ``shown`` reasons and then their count: a refusal of many views of one
    cause stays one short line."""
    groups: dict[str, list[str]] = {}
    for f, r in skipped:
        groups.setdefault(r, []).append(Path(f).name)
    if len(groups) == 1 and len(skipped) > 1:
        return f"every view skipped ({len(skipped)}): {next(iter(groups))}"
    parts = []
    for r, names in list(groups.items())[:shown]:
        listed = ", ".join(names[:3]) + (f", ... ({len(names)} in all)" if len(names) > 3 else "")
        parts.append(f"{listed}: {r}")
    more = len(groups) - shown
    return "; ".join(parts) + (f"; and {more} other reason(s)" if more > 0 else "")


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
    found : list of (Detection or None)
        One per file, in the order of ``files``: what the detector found in it (before the
        orientation was resolved; a failed detection with its reason), None when the file is
        unreadable. Left-out views keep theirs, so a report shows them without detecting again.
    previews : list of (ndarray, shape (h, w), uint8, or None)
        One per file: the image at most :data:`handeye.vision.image_batch.PREVIEW_WIDTH` pixels
        wide, for thumbnails (None when unreadable). Empty lists when the ViewSet was built
        without them.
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
    found: list[Detection | None] = field(default_factory=list)
    previews: list[np.ndarray | None] = field(default_factory=list)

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
    T_base_flange: np.ndarray | None = None,
    setup: Setup | str | None = None,
    ambiguity_margin_deg: float = 30.0,
    robot_angle_tol_deg: float = ROBOT_ANGLE_TOL_DEG,
    detect_options: Mapping[str, Any] | None = None,
    calib_flags: int = 0,
    choose_model: bool = True,
    progress: Callable[[int, int, str], None] | None = None,
    jobs: int | None = None,
    cache: DetectionCache | None = None,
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
    intrinsics : {"given", "auto", "estimate", "refine"}
        See :mod:`handeye.vision.intrinsics`.
    outlier_factor : float
        k in ``median + k * 1.4826 * MAD`` (see the module docstring).
    outlier_floor_px : float
        No view with a PnP RMSE at or below this is an outlier, pixels.
    T_cam_target_hint : array_like, shape (N, 4, 4), optional
        Predicted pose per image (e.g. from the robot and a hand-eye guess), used only to choose
        among a symmetric target's orientations.
    T_base_flange : array_like, shape (N, 4, 4), optional
        Robot flange pose per image, metres (either setup). When given (and no hints), a
        symmetric target's orientation is chosen so that camera and robot motions rotate by
        the same angles (see the module docstring).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}, optional
        Where the camera is mounted, for ``T_base_flange``: with it, views the rotation angles
        cannot decide are decided by the closed-form hand-eye consistency
        (:mod:`handeye.vision.orientation`).
    ambiguity_margin_deg : float
        Least separation of the two nearest orientation candidates, degrees.
    robot_angle_tol_deg : float
        Largest score of the chosen orientation in the robot's tests, and half the least score
        of the others, degrees (:mod:`handeye.vision.orientation`).
    detect_options : mapping, optional
        Keyword arguments for :func:`handeye.vision.detect.detect` (``blob_params``,
        ``aruco_params``, ``min_points``).
    calib_flags : int
        Extra ``cv2.CALIB_*`` flags for estimating or refining intrinsics.
    choose_model : bool
        Choose the camera model by the kept views (:mod:`handeye.vision.intrinsics_select`);
        False fits the full five-coefficient model (or ``calib_flags``'), and ``"auto"`` keeps
        a given camera.
    progress : callable, optional
        Called as ``progress(k, n, file)`` as each image is detected, ``k`` = images done so
        far (1..n), in the order they finish.
    jobs : int, optional
        Processes detecting the images: None or 0, every core this process may use (once the
        images are enough to repay starting them, :mod:`handeye.vision.image_batch`); 1, this
        process alone (no pool). As many threads fit the candidate camera models
        (:func:`handeye.vision.calibrate_intrinsics`). The result does not depend on it, bit
        for bit.
    cache : DetectionCache, optional
        Look up each image's detection by its content (and the target and ``detect_options``)
        and store new ones (:mod:`handeye.vision.detection_cache`); None: detect every image.

    Returns
    -------
    ViewSet

    Raises
    ------
    DetectionError
        If no view (or, for estimated intrinsics, fewer than 3 views) survives; the message
        lists every file and its reason.
    """
    K, dist = _checked_options(intrinsics, K, dist, outlier_factor, outlier_floor_px)
    files = [str(p) for p in image_paths]
    hints = _checked_hints(T_cam_target_hint, len(files))
    robot = None if T_base_flange is None else _checked_hints(T_base_flange, len(files))
    work = _Work(files, intrinsics, K, dist, calib_flags, choose_model, jobs)
    if robot is not None and setup is not None:
        work.hand_poses = Setup.parse(setup).hand_poses(robot)
    _detect_each(work, target, detect_options, progress, jobs, cache)
    order = sorted(work.dets)
    work.require(order, f"too few views with the target for intrinsics={intrinsics!r}")
    _, K_used, dist_used = work.settle(order, final=False)
    est = work.poses(order, K_used, dist_used)
    dropped = _drop_undetermined(work, est, K_used, dist_used)
    if robot is not None and hints is None and len(target.symmetries()) > 1:
        order = _orientation_from_robot(
            work, est, list(est), target, robot, setup, robot_angle_tol_deg, K_used, dist_used
        )
    else:
        order = _settle_orientation(
            work, est, list(est), target, hints, ambiguity_margin_deg, K_used, dist_used
        )
    work.require(order, "too few views left after resolving the target's orientation")
    order, outliers, threshold = _reject_outliers(
        work, est, order, outlier_factor, outlier_floor_px
    )
    work.require(order, "too few views left after removing PnP outliers")
    K_first, dist_first = K_used, dist_used
    result, K_used, dist_used = work.settle(order, final=True)
    changed = not (np.array_equal(K_used, K_first) and np.array_equal(dist_used, dist_first))
    if result is not None and (outliers or dropped or changed):
        # The intrinsics were settled on the kept views alone: the poses follow them.
        est = work.poses(order, K_used, dist_used)
        order = list(est)
    kept = [est[i] for i in order]
    if result is None:
        result = _given_intrinsics(K_used, dist_used, kept)
    return _view_set(work, order, kept, result, threshold)


def _drop_undetermined(
    work: _Work, est: dict[int, PoseEstimate], K: np.ndarray, dist: np.ndarray
) -> list[int]:
    """Skip the views whose points do not determine their pose (:mod:`handeye.vision.
    pose_quality`, corner noise pooled over ``est``); returns them, ``est`` updated."""
    sigma = pooled_sigma_px([e.residuals_px for e in est.values()])
    dropped = []
    for i in list(est):
        reason = undetermined(work.dets[i], est[i], K, dist, sigma)
        if reason is not None:
            work.skipped[i] = reason
            del est[i]
            dropped.append(i)
    return dropped


def _checked_options(
    intrinsics: str, K, dist, outlier_factor: float, outlier_floor_px: float
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """``(K, dist)`` checked (when K is given); invalid options raise InvalidArgumentError."""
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
    return K, dist


def _checked_hints(T_cam_target_hint, n: int) -> np.ndarray | None:
    """The hints as an array of shape (n, 4, 4), or None without hints."""
    if T_cam_target_hint is None:
        return None
    hints = np.asarray(T_cam_target_hint, dtype=np.float64)
    if hints.shape != (n, 4, 4):
        raise InvalidPoseError(f"T_cam_target_hint: expected shape ({n}, 4, 4), got {hints.shape}")
    return hints


@dataclass(eq=False)
class _Work:
    """The state of one :func:`detect_views` call: detections and skip reasons by image index,
    and the intrinsics asked for."""

    files: list[str]
    mode: str
    K: np.ndarray | None
    dist: np.ndarray | None
    calib_flags: int
    choose_model: bool = True
    jobs: int | None = None
    dets: dict[int, Detection] = field(default_factory=dict)
    skipped: dict[int, str] = field(default_factory=dict)
    found: list[Detection | None] = field(default_factory=list)
    previews: list[np.ndarray | None] = field(default_factory=list)
    image_size: tuple[int, int] | None = None
    hand_poses: np.ndarray | None = None

    def require(self, order: list[int], what: str) -> None:
        """Raise the DetectionError listing every skipped file when too few views remain: 3 to
        estimate intrinsics, else 1."""
        estimating = self.mode == "estimate" or (self.mode == "auto" and self.K is None)
        if len(order) < (3 if estimating else 1):
            lines = grouped_reasons([(self.files[i], r) for i, r in sorted(self.skipped.items())])
            raise DetectionError(
                f"{what} ({len(self.dets)} of {len(self.files)} views usable). {lines}"
            )

    def settle(
        self, indices: list[int], final: bool
    ) -> tuple[IntrinsicsResult | None, np.ndarray, np.ndarray]:
        """``(result, K, dist)`` from the views ``indices``; no result for given intrinsics.

        ``final``: the kept views' model, chosen by them
        (:mod:`handeye.vision.intrinsics_select`); else the first poses' (the full model, from
        the given camera in ``"auto"``: a given camera that is off would otherwise make good
        views PnP outliers before the test can replace it)."""
        if self.mode == "given":
            # _checked_options made K (required here) and dist arrays.
            assert self.K is not None and self.dist is not None
            return None, self.K, self.dist
        assert self.image_size is not None  # set by the first detection; require() saw one
        mode = "refine" if not final and self.mode == "auto" and self.K is not None else self.mode
        res = calibrate_intrinsics(
            [self.dets[i] for i in indices],
            self.image_size,
            mode=mode,
            K=self.K,
            dist=self.dist,
            flags=self.calib_flags,
            choose=final and self.choose_model,
            hand_poses=None if self.hand_poses is None else self.hand_poses[indices],
            jobs=self.jobs,
        )
        return res, res.K, res.dist

    def poses(
        self, indices: list[int], K: np.ndarray, dist: np.ndarray
    ) -> dict[int, PoseEstimate]:
        """PnP of the views ``indices``, in their order; a view where it fails is skipped."""
        out = {}
        for i in indices:
            try:
                out[i] = estimate_pose(self.dets[i], K, dist)
            except DetectionError as exc:
                self.skipped[i] = f"pnp failed: {exc}"
        return out


def _detect_each(
    work: _Work,
    target: Target,
    detect_options: Mapping[str, Any] | None,
    progress: Callable[[int, int, str], None] | None,
    jobs: int | None,
    cache: DetectionCache | None,
) -> None:
    """Read and detect every image into ``work``; the first detection fixes the image size."""
    images = detect_images(
        work.files, target, detect_options, jobs=jobs, cache=cache, progress=progress
    )
    for i, r in enumerate(images):
        work.found.append(r.detection)
        work.previews.append(r.preview)
        reason = _accept(work, i, r)
        if reason is not None:
            work.skipped[i] = reason
    notes = sorted({d.note for d in work.dets.values() if d.note})
    for note in notes:
        n = sum(d.note == note for d in work.dets.values())
        warnings.warn(f"{n} of {len(work.files)} views: {note}", HandEyeWarning, stacklevel=3)


def _accept(work: _Work, i: int, r: ImageResult) -> str | None:
    """Image ``i``'s detection into ``work``; the reason it is skipped, or None."""
    d = r.detection
    if d is None:
        return f"unreadable: {r.unreadable}"
    if not d.success:
        return f"detection failed: {d.reason}"
    if work.image_size is None:
        work.image_size = d.image_size
    elif d.image_size != work.image_size:
        return f"image size {d.image_size} differs from the first view's {work.image_size}"
    work.dets[i] = d
    return None


def _settle_orientation(
    work: _Work,
    est: dict[int, PoseEstimate],
    order: list[int],
    target: Target,
    hints: np.ndarray | None,
    margin_deg: float,
    K: np.ndarray,
    dist: np.ndarray,
) -> list[int]:
    """Make a symmetric target's orientation consistent across the views ``order``.

    Relabels detections (and re-estimates their poses) in place; returns the views kept, the
    ambiguous ones skipped (see the module docstring).
    """
    S = target.symmetries()
    if len(S) <= 1:
        return order
    perms = target.symmetry_permutations()
    S_inv = np.linalg.inv(S)
    previous = None
    kept = []
    for i in order:
        reference = hints[i] if hints is not None else previous
        if reference is not None:
            best, reason = _nearest_orientation(reference, est[i].T_cam_target @ S_inv, margin_deg)
            if reason is not None:
                work.skipped[i] = reason
                continue
            if best != 0:
                work.dets[i] = work.dets[i].relabel(perms[best], target)
                est[i] = estimate_pose(work.dets[i], K, dist)
        previous = est[i].T_cam_target
        kept.append(i)
    return kept


def _orientation_from_robot(
    work: _Work,
    est: dict[int, PoseEstimate],
    order: list[int],
    target: Target,
    T_base_flange: np.ndarray,
    setup: Setup | str | None,
    tol_deg: float,
    K: np.ndarray,
    dist: np.ndarray,
) -> list[int]:
    """A symmetric target's orientation per view from the robot poses
    (:func:`handeye.vision.orientation.orientations_from_robot`; the first of ``order`` fixes
    the target frame). Relabels detections (and re-estimates their poses) in place; returns the
    views kept, the undecided ones skipped with their reasons."""
    C = np.array([est[i].T_cam_target for i in order])
    res = orientations_from_robot(C, target.symmetries(), T_base_flange[order], setup, tol_deg)
    perms = target.symmetry_permutations()
    for pos, k in res.choice.items():
        if k != 0:
            i = order[pos]
            work.dets[i] = work.dets[i].relabel(perms[k], target)
            est[i] = estimate_pose(work.dets[i], K, dist)
    for pos, reason in res.reasons.items():
        work.skipped[order[pos]] = reason
    return [i for pos, i in enumerate(order) if pos in res.choice]


def _nearest_orientation(
    reference: np.ndarray, candidates: np.ndarray, margin_deg: float
) -> tuple[int, str | None]:
    """Index of the candidate pose nearest in rotation to ``reference``, and the reason to
    reject the view when the second-nearest is within ``margin_deg`` of it (else None)."""
    angles = np.array([rotation_angle_deg(reference[:3, :3], c[:3, :3]) for c in candidates])
    rank = np.argsort(angles)
    best, second = rank[0], rank[1]
    if angles[second] - angles[best] < margin_deg:
        return best, (
            f"ambiguous orientation: the target's symmetric orientations are "
            f"{angles[best]:.1f} and {angles[second]:.1f} deg from the reference pose "
            f"(need a margin of {margin_deg} deg)"
        )
    return best, None


def _reject_outliers(
    work: _Work,
    est: dict[int, PoseEstimate],
    order: list[int],
    factor: float,
    floor_px: float,
) -> tuple[list[int], list[int], float]:
    """Robust rejection on the PnP RMSE: ``(views kept, outliers, threshold in px)``."""
    rmse = np.array([est[i].reproj_rmse_px for i in order])
    rule = robust_threshold(rmse, k=factor, floor=floor_px)
    med, mad, threshold = rule.median, rule.mad, rule.threshold
    outliers = [i for i, r in zip(order, rmse, strict=True) if r > threshold]
    for i in outliers:
        work.skipped[i] = (
            f"outlier: PnP reprojection RMSE {est[i].reproj_rmse_px:.3f} px > {threshold:.3f} px "
            f"(median {med:.3f} px + {factor} * 1.4826 * MAD {mad:.3f} px, "
            f"floor {floor_px} px)"
        )
    return [i for i in order if i not in outliers], outliers, threshold


def _given_intrinsics(
    K: np.ndarray, dist: np.ndarray, kept: list[PoseEstimate]
) -> IntrinsicsResult:
    """The record of given intrinsics: their RMSE over the kept views' PnP residuals."""
    sq = sum(float(np.sum(e.residuals_px**2)) for e in kept)
    npts = sum(len(e.residuals_px) for e in kept)
    return IntrinsicsResult(
        K=K,
        dist=dist,
        mode="given",
        rmse_px=float(np.sqrt(sq / npts)),
        per_view_rmse_px=np.array([e.reproj_rmse_px for e in kept]),
        T_cam_target=np.array([e.T_cam_target for e in kept]),
    )


def _view_set(
    work: _Work,
    order: list[int],
    kept: list[PoseEstimate],
    intrinsics: IntrinsicsResult,
    threshold: float,
) -> ViewSet:
    """The :class:`ViewSet` of the views ``order`` with their poses ``kept``."""
    assert work.image_size is not None  # set by the first detection; require() saw one
    return ViewSet(
        files=work.files,
        kept=np.array(order, dtype=np.int64),
        detections=[work.dets[i] for i in order],
        T_cam_target=np.array([e.T_cam_target for e in kept]).reshape(-1, 4, 4),
        reproj_rmse_px=np.array([e.reproj_rmse_px for e in kept]),
        residuals_px=[e.residuals_px for e in kept],
        skipped=[(work.files[i], r) for i, r in sorted(work.skipped.items())],
        intrinsics=intrinsics,
        image_size=work.image_size,
        outlier_threshold_px=float(threshold),
        found=work.found,
        previews=work.previews,
    )
