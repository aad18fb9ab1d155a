"""Accuracy a user can trust: closing-transform spread and leave-one-view-out prediction error.

The pipeline's per-method and per-view figures; benchmarks and tests run them on any poses.

Spread
    The transform that should stay constant across views (eye-in-hand ``T_base_target``,
    eye-to-hand ``T_flange_target``) is estimated once per view as ``Y_i = H_i @ X @ C_i``
    (``H_i`` = ``T_base_flange[i]`` eye-in-hand, its inverse eye-to-hand; ``C_i`` =
    ``T_cam_target[i]``). Its spread about the mean is :func:`handeye.calibration.closing_spread`
    (RMS translation mm, RMS rotation deg); it is reused here, not re-implemented.

Held-out error
    For each view i: calibrate X and the constant transform Y on the *other* views, predict the
    held-out view's board pose from its robot pose alone, ``C_i_pred = inv(H_i @ X) @ Y``, and
    compare it with what the camera saw: the target's model points projected with the intrinsics
    against the detected image points (RMSE in pixels, when images exist), and the pose itself
    (rotation deg and translation mm between ``C_i_pred`` and the measured ``C_i``, always). The
    pixel RMSE pools the squared residuals of every held-out point of every view.

Caveat: intrinsics and the orientation of symmetric boards are settled once on all views before
the loop; only the hand-eye calibration is held out.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.leave_one_out import FoldResult, calibrate_leave_one_out
from handeye.calibration.moments import solve_xy, streams
from handeye.calibration.solve import closing_spread
from handeye.errors import HandEyeError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import invert, pose_distance, transform_points
from handeye.parallel import TaskPool, map_tasks
from handeye.setup import Setup

__all__ = [
    "KFOLDS",
    "KFOLD_VIEWS",
    "ClosedFormFit",
    "FitFunction",
    "HeldOut",
    "closed_form_fit",
    "heldout_errors",
    "predict_cam_target",
    "reprojection_residuals",
    "spread_mm_deg",
]

#: ``fit(T_base_flange, T_cam_target, train) -> (X, Y)`` on a subset of views (metres); ``train``
#: holds the subset's indices into the full view list (for per-view side data).
FitFunction = Callable[
    [NDArray[np.float64], NDArray[np.float64], NDArray[np.int64]],
    tuple[NDArray[np.float64], NDArray[np.float64]],
]


def spread_mm_deg(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    X: NDArray[np.float64],
    setup: Setup | str,
) -> tuple[float, float]:
    """Closing-transform spread of X: (RMS translation mm, RMS rotation deg)."""
    s = closing_spread(T_base_flange, T_cam_target, X, setup)
    return s.trans_rms_mm, s.rot_rms_deg


def predict_cam_target(
    T_base_flange: NDArray[np.float64],
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    setup: Setup | str,
) -> NDArray[np.float64]:
    """Board pose in the camera predicted through the robot chain, ``inv(H_i @ X) @ Y``.

    Parameters
    ----------
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange pose in the robot base per view, metres.
    X : ndarray, shape (4, 4)
        ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand).
    Y : ndarray, shape (4, 4)
        ``T_base_target`` (eye-in-hand) or ``T_flange_target`` (eye-to-hand).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}

    Returns
    -------
    ndarray, shape (N, 4, 4)
        Predicted ``T_cam_target`` per view, metres.
    """
    return invert(Setup.parse(setup).hand_poses(np.asarray(T_base_flange, float)) @ X) @ Y


def reprojection_residuals(
    T_cam_target: NDArray[np.float64] | Sequence[NDArray[np.float64]],
    object_points: Sequence[NDArray[np.float64]],
    uv: Sequence[NDArray[np.float64]],
    K: NDArray[np.float64],
    dist: NDArray[np.float64] | None,
) -> list[NDArray[np.float64]]:
    """Detected minus projected image points per view (each (M_i, 2), pixels)."""
    return [
        np.asarray(q, float) - project_pinhole(transform_points(C, np.asarray(P, float)), K, dist)
        for C, P, q in zip(T_cam_target, object_points, uv, strict=True)
    ]


@dataclass(frozen=True)
class HeldOut:
    """Leave-one-view-out prediction errors of one calibration method.

    Attributes
    ----------
    rot_err_deg, trans_err_mm : ndarray, shape (N,)
        Per held-out view: predicted against measured ``T_cam_target`` (degrees, millimetres).
    rmse_px : ndarray, shape (N,) or None
        Per held-out view: reprojection RMSE of the predicted board pose, pixels (None without
        image points).
    n_points : ndarray of int, shape (N,) or None
        Per held-out view: number of image points behind ``rmse_px`` (its weight in
        :attr:`pooled_rmse_px`; None without image points).
    failed : list of (int, str)
        Views whose training subset could not be calibrated, and why (left out of the figures).
    X_folds : ndarray, shape (N, 4, 4) or (k, 4, 4)
        Per fold: X calibrated without its views, metres (NaN where that fold failed): the
        jackknife of the method's X (:func:`handeye.calibration.uncertainty.jackknife`); per
        held-out view, or with ``k_folds`` per block (their grouped jackknife).
    k_folds : int or None
        None: leave one view out; k: the views held out in k blocks (view i in block
        ``i % k``), from :data:`KFOLD_VIEWS` views on.
    """

    rot_err_deg: NDArray[np.float64]
    trans_err_mm: NDArray[np.float64]
    rmse_px: NDArray[np.float64] | None
    n_points: NDArray[np.int64] | None
    failed: list[tuple[int, str]]
    X_folds: NDArray[np.float64] = field(default_factory=lambda: np.zeros((0, 4, 4)))
    k_folds: int | None = None

    @property
    def n_views(self) -> int:
        """How many held-out views the figures stand on (folds that failed left out)."""
        return int(np.isfinite(self.trans_err_mm).sum())

    @property
    def pooled_rmse_px(self) -> float | None:
        """RMSE over every held-out point of every view, pixels (None without images)."""
        if self.rmse_px is None or self.n_points is None:  # both or neither
            return None
        ok = np.isfinite(self.rmse_px)
        n = self.n_points[ok]
        return float(np.sqrt(np.sum(self.rmse_px[ok] ** 2 * n) / np.sum(n)))

    @property
    def rot_rms_deg(self) -> float:
        """RMS held-out rotation error, degrees."""
        r = self.rot_err_deg[np.isfinite(self.rot_err_deg)]
        return float(np.sqrt(np.mean(r**2)))

    @property
    def trans_rms_mm(self) -> float:
        """RMS held-out translation error, millimetres."""
        t = self.trans_err_mm[np.isfinite(self.trans_err_mm)]
        return float(np.sqrt(np.mean(t**2)))


class ClosedFormFit:
    """A :data:`FitFunction` running one closed form of :func:`handeye.calibrate` on validated
    poses, without calibrate's checks of the result.

    With ``pairs="all"`` it also gives every leave-one-view-out fold at once
    (:meth:`all_folds`, :func:`handeye.calibration.leave_one_out.calibrate_leave_one_out`: the
    all-pairs moments minus the held-out view's pairs, O(N) per fold), which :func:`heldout_errors`
    uses.
    """

    def __init__(self, method: str, setup: Setup | str, pairs: str = "all") -> None:
        self.method, self.setup, self.pairs = method, Setup.parse(setup), pairs

    def __call__(
        self, F: NDArray[np.float64], C: NDArray[np.float64], train: NDArray[np.int64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(X, Y), metres, of the closed form on the views F, C (``train`` unused)."""
        # solve_xy: all pairs streamed where they are too many to form (a large set's folds)
        return solve_xy(F, C, self.setup, self.method, self.pairs)

    def all_folds(
        self,
        F: NDArray[np.float64],
        C: NDArray[np.float64],
        progress: Callable[[int, int], None] | None = None,
    ) -> list[FoldResult] | None:
        """Per view i of F, C: (X, Y) calibrated without view i, or the error; None when the
        pairing does not allow it (only ``"all"`` keeps a fold's pairs a subset of all).
        ``progress(i, n)`` is called before fold i of n."""
        if self.pairs != "all":
            return None
        return calibrate_leave_one_out(F, C, self.setup, self.method, progress)


def closed_form_fit(method: str, setup: Setup | str, pairs: str = "all") -> ClosedFormFit:
    """A :data:`FitFunction` running one closed form of :func:`handeye.calibrate`."""
    return ClosedFormFit(method, setup, pairs)


#: From this many views on (where all pairs are too many motions to form at once: the closed
#: forms stream their moments, :func:`handeye.calibration.moments.streams`), the views are held
#: out in :data:`KFOLDS` blocks: a leave-one-out sweep from the all-pairs moments would form
#: them all (at 1000 views 64 MB held, 350 MB at the run's peak) and N fits of N - 1 views
#: without one would cost O(N^2) fits (at 2000 views about an hour on one core).
KFOLD_VIEWS = next(n for n in range(4, 10**6) if streams(n, "all"))
#: The blocks of that k-fold evaluation.
KFOLDS = 10


def heldout_errors(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    setup: Setup | str,
    fit: FitFunction,
    *,
    object_points: Sequence[NDArray[np.float64]] | None = None,
    uv: Sequence[NDArray[np.float64]] | None = None,
    K: NDArray[np.float64] | None = None,
    dist: NDArray[np.float64] | None = None,
    progress: Callable[[int, int], None] | None = None,
    workers: int | TaskPool = 1,
) -> HeldOut:
    """Leave-one-view-out prediction of each view's board pose (and image points).

    A fit with an ``all_folds`` sweep (the closed forms and refiners of all pairs) gives every
    fold at once; without one, each fold is fitted here. From :data:`KFOLD_VIEWS` views on the
    views are held out in :data:`KFOLDS` blocks instead (view i in block ``i % KFOLDS``, each
    block predicted by the fit on the others: ``KFOLDS`` fits instead of N, each on nine tenths
    of the views), as ``HeldOut.k_folds`` says.

    Parameters
    ----------
    T_base_flange, T_cam_target : ndarray, shape (N, 4, 4)
        Flange pose in the base and board pose in the camera per view, metres.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    fit : FitFunction
        Calibrates ``(X, Y)`` from a subset of views, e.g. :func:`closed_form_fit`.
    object_points, uv : sequence of ndarray, optional
        Per view: the detected points' model coordinates (M_i, 3) in the target frame (metres)
        and their image points (M_i, 2) in pixels. With ``K`` (and ``dist``) they give the
        pixel error.
    K, dist : ndarray, optional
        Camera matrix (3, 3) and distortion coefficients.
    progress : callable, optional
        Called as ``progress(i, n)`` before fold i of n is held out.
    workers : int
        Processes for the k-fold blocks (:func:`handeye.parallel.map_tasks`; ``fit`` must then
        be picklable); the figures do not depend on it.

    Returns
    -------
    HeldOut
    """
    F = np.asarray(T_base_flange, float)
    C = np.asarray(T_cam_target, float)
    n = len(F)
    if n < 4:
        raise HandEyeError(f"held-out error: need at least 4 views (3 to calibrate), got {n}")
    images = None if object_points is None or uv is None or K is None else (object_points, uv, K)
    npts = None if images is None else np.array([len(q) for q in images[1]], dtype=np.int64)
    # A fit that gives every fold at once (closed forms from the all-pairs moments, refiners
    # from shared starts) reports its own progress; others fit each fold here.
    k = KFOLDS if n >= KFOLD_VIEWS else None
    all_folds = None if k else getattr(fit, "all_folds", None)
    folds = all_folds(F, C, progress) if all_folds is not None else None
    blocks = (
        [np.array([i]) for i in range(n)] if k is None else [np.arange(b, n, k) for b in range(k)]
    )
    errs = np.full((3, n), np.nan)  # rotation, translation, pixels (returned only with images)
    failed: list[tuple[int, str]] = []
    X_folds = np.full((len(blocks), 4, 4), np.nan)
    if folds is None:
        folds = _fit_blocks(fit, F, C, blocks, workers if k else 1, progress)
    for b, held in enumerate(blocks):
        fold = folds[b]
        if isinstance(fold, HandEyeError):
            failed.extend((int(i), str(fold)) for i in held)
            continue
        X, Y = fold
        X_folds[b] = X
        errs[:, held] = _predicted_errors(F[held], C[held], X, Y, setup, images, held, dist)
    if len(failed) == n:
        raise HandEyeError(f"held-out error: no training subset could be calibrated: {failed[0]}")
    px = None if images is None else errs[2]
    return HeldOut(errs[0], errs[1], px, npts, failed, X_folds, k)


def _fit_one(
    fit: FitFunction, F: NDArray[np.float64], C: NDArray[np.float64], train: NDArray[np.intp]
) -> FoldResult:
    """``fit`` on the views ``train``, or the error it raises (a task of :func:`_fit_blocks`)."""
    try:
        return fit(F[train], C[train], train)
    except HandEyeError as exc:
        return exc


def _fit_blocks(
    fit: FitFunction,
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    blocks: list[NDArray[np.intp]],
    workers: int | TaskPool,
    progress: Callable[[int, int], None] | None,
) -> list[FoldResult]:
    """Per block of held-out views, ``fit`` on all the others (or its error), over ``workers``
    processes; ``progress(b, len(blocks))`` by block (before it in one process, as blocks
    finish in parallel)."""
    trains = [np.setdiff1d(np.arange(len(F)), held) for held in blocks]
    return map_tasks(_fit_one, [(fit, F, C, t) for t in trains], workers, progress)


def _predicted_errors(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    X: NDArray[np.float64],
    Y: NDArray[np.float64],
    setup: Setup | str,
    images: tuple[
        Sequence[NDArray[np.float64]], Sequence[NDArray[np.float64]], NDArray[np.float64]
    ]
    | None,
    views: NDArray[np.intp],
    dist: NDArray[np.float64] | None,
) -> NDArray[np.float64]:
    """(3, len(views)): each held-out view's rotation (deg) and translation (mm) error of the
    board pose predicted through X, Y, and its reprojection RMSE (px; NaN without images)."""
    C_pred = predict_cam_target(F, X, Y, setup)
    ang, d = pose_distance(C_pred, C)
    px = np.full(len(views), np.nan)
    if images is not None:
        P, q, K_px = images
        res = reprojection_residuals(
            C_pred, [P[i] for i in views], [q[i] for i in views], K_px, dist
        )
        px = np.array([np.sqrt(np.mean(np.sum(r**2, axis=1))) for r in res])
    return np.stack([np.degrees(ang), 1e3 * d, px])
