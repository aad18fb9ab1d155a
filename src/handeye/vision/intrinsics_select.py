"""Which camera model the hand-eye images support: a stated test, then only what they determine.

A camera the user gives is kept as given unless the images show it inconsistent; a model is
refined or estimated with only the parameters these views determine (no k3 from a few views
of a small board).

**Held-out error.** The views are split into ``k`` folds (k = min(N, 5), view i in fold
i mod k); each candidate model is fitted (``cv2.calibrateCamera``) on the other folds' views,
and each held-out view's corners are predicted by its own PnP pose under the fold's camera: a
camera model's error shows there at the corners' noise. A view's error is the sum of its
squared corner residuals; the given camera needs no fit. (Through the robot chain, as X uses
the camera, the robot's noise hides a model's error and Y absorbs part of it: measured, p1 and
p2 left at zero from 15 views moved X by 0.13 deg while the chain's held-out error preferred
leaving them out; the chain serves the test of a given camera below.)

**Candidates**, nested, each freeing more of ``fx, fy, cx, cy, k1, k2, p1, p2, k3`` (the others
held at the given values, or at zero when estimating): ``fx fy cx cy``, ``+ k1``, ``+ k2``,
``+ p1 p2``, ``+ k3``. The choice: the lowest total held-out error, then the simplest candidate
within one standard error of it (the one-standard-error rule), then back to the richest
candidate whose every added parameter group is **determined** (:func:`determined`: a Wald test
at :data:`INTRINSICS_ALPHA` of its fitted values against the simpler candidate's): a held-out
error cannot tell a k3 that trades off against k2 inside the image region the views cover
from none (measured: k2 0.80 and k3 -5.1 from 12 views of a 7 x 10 board where the truth is
k2 0.09, k3 0).

**Test of the given camera** (``mode="auto"``): with the robot poses, each held-out view is
predicted **through the robot chain** (the fold's intrinsics give the training views' PnP
poses, those and the robot poses give X and Y by Shah's closed form, and the held-out view's
board is predicted from its robot pose alone, ``inv(H_i X) Y``, and projected), by the given
camera and by the chosen candidate; with ``r_i = ln(e_i(given) / e_i(chosen))`` per view,
the one-sided sign-flip permutation test of ``mean(r) > 0`` (exact over all 2^N sign
patterns up to N = 16, else 20,000 random ones) replaces the given camera only when
``p <`` :data:`INTRINSICS_ALPHA`. A camera that is right gives ``p`` uniform, so it is replaced
in 1 % of captures; a camera whose error moves the chain's predictions beyond the other noise
gives ``p`` near 0; an inconsistency the chain does not show (one PnP's poses absorb, or below
the robot's noise) keeps the given camera.

The covariance of the parameters used (:func:`intrinsics_covariance`) is that of the corner
residuals' least squares, the per-view poses eliminated, scaled by the residuals' own
variance; the pipeline propagates it into X's uncertainty.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, cast

import cv2
import numpy as np
from numpy.typing import NDArray

from handeye.errors import DetectionError, HandEyeError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import exp_se3, invert
from handeye.parallel import map_threads
from handeye.solvers.robot_world import solve_shah
from handeye.stats import chi2_ppf
from handeye.vision.detect import Detection
from handeye.vision.pnp import PoseEstimate, check_intrinsics, estimate_pose

__all__ = [
    "INTRINSICS_ALPHA",
    "PARAMETERS",
    "CameraFits",
    "IntrinsicsTest",
    "candidate_flags",
    "chain_errors",
    "cross_validated_errors",
    "fit_camera",
    "intrinsics_covariance",
    "pose_sensitivity",
    "select_model",
]

#: The significance at which the images reject a given camera (one-sided, per capture).
INTRINSICS_ALPHA = 0.01
#: The nine parameters a candidate may free, in OpenCV's order.
PARAMETERS = ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2", "k3")
#: Most folds of the held-out error.
MAX_FOLDS = 5
#: Up to this many views, the sign-flip test enumerates every sign pattern.
EXACT_FLIPS = 16

_FIX = {
    "k1": cv2.CALIB_FIX_K1,
    "k2": cv2.CALIB_FIX_K2,
    "k3": cv2.CALIB_FIX_K3,
}
#: The candidates: the parameters each frees, simplest first.
CANDIDATES: tuple[tuple[str, ...], ...] = (
    ("fx", "fy", "cx", "cy"),
    ("fx", "fy", "cx", "cy", "k1"),
    ("fx", "fy", "cx", "cy", "k1", "k2"),
    ("fx", "fy", "cx", "cy", "k1", "k2", "p1", "p2"),
    PARAMETERS,
)


def candidate_flags(free: Sequence[str], n_dist: int, guess: bool) -> int:
    """``cv2.calibrateCamera`` flags that fit exactly the parameters ``free``: the others held
    at the initial values (``guess``) or at zero, the coefficients beyond k3 of an ``n_dist``
    long distortion vector held as given."""
    flags = cv2.CALIB_USE_INTRINSIC_GUESS if guess else 0
    for name, flag in _FIX.items():
        if name not in free:
            flags |= flag
    if "p1" not in free:
        flags |= cv2.CALIB_FIX_TANGENT_DIST if guess else cv2.CALIB_ZERO_TANGENT_DIST
    if n_dist > 5:
        flags |= cv2.CALIB_RATIONAL_MODEL | cv2.CALIB_FIX_K4 | cv2.CALIB_FIX_K5 | cv2.CALIB_FIX_K6
    return flags


def fit_camera(
    dets: Sequence[Detection],
    image_size: tuple[int, int],
    flags: int,
    K: NDArray[np.float64] | None = None,
    dist: NDArray[np.float64] | None = None,
) -> tuple:
    """``cv2.calibrateCameraExtended`` on the detections with ``flags`` (from K, dist when
    given: add ``CALIB_USE_INTRINSIC_GUESS``): ``(rms, K, dist, rvecs, tvecs, std_intrinsics,
    std_extrinsics, per_view_rms)``; a :class:`~handeye.errors.HandEyeError` if OpenCV fails."""
    obj = [np.ascontiguousarray(d.object_points, dtype=np.float32) for d in dets]
    img = [np.ascontiguousarray(d.uv, dtype=np.float32) for d in dets]
    criteria = (cv2.TERM_CRITERIA_COUNT + cv2.TERM_CRITERIA_EPS, 100, 1e-12)
    try:
        return cv2.calibrateCameraExtended(
            obj,
            img,
            image_size,
            # OpenCV takes None for "no initial guess"; its stubs do not say so.
            None if K is None else K.copy(),  # type: ignore[arg-type]
            None if dist is None else dist.copy(),  # type: ignore[arg-type]
            flags=flags,
            criteria=criteria,
        )
    except cv2.error as exc:
        raise HandEyeError(f"cv2.calibrateCamera failed on {len(obj)} views: {exc}") from exc


class CameraFits:
    """The camera fits of one model choice, each made once, the independent ones in threads.

    The choice fits every candidate on every fold's training views, then candidates on all
    views; the test of a given camera refits the chosen candidate on the same folds and the
    final camera is often the last determined step's fit. A fit is kept under its inputs (the
    views, the flags, the start), so a repeat is the same call's result, bit for bit; the
    tasks of one stage run over :func:`handeye.parallel.map_threads` (``cv2.calibrateCamera``
    and ``cv2.solvePnP`` release the GIL), their results in the serial order.

    Parameters
    ----------
    dets : sequence of Detection
        The views; fits name them by index.
    image_size : tuple of int
        ``(width, height)``, pixels.
    K, dist : ndarray or None
        The given camera, the start of every candidate's fit (None: estimated from scratch).
    workers : int
        Threads of a stage (1: this thread alone).
    """

    def __init__(
        self,
        dets: Sequence[Detection],
        image_size: tuple[int, int],
        K: NDArray[np.float64] | None = None,
        dist: NDArray[np.float64] | None = None,
        workers: int = 1,
    ) -> None:
        self.dets, self.image_size = list(dets), image_size
        self.K, self.dist, self.workers = K, dist, workers
        self._done: dict[tuple, tuple | HandEyeError] = {}  # camera fits
        self._poses: dict[tuple, PoseEstimate | HandEyeError] = {}

    def full(
        self,
        views: Iterable[int],
        flags: int,
        K: NDArray[np.float64] | None,
        dist: NDArray[np.float64] | None,
    ) -> tuple:
        """:func:`fit_camera` of the views ``views`` (indices), made once per inputs."""
        key = (tuple(int(i) for i in views), flags, _key(K), _key(dist))
        dets = [self.dets[i] for i in key[0]]
        fit = _once(self._done, key, lambda: fit_camera(dets, self.image_size, flags, K, dist))
        return cast(tuple, fit)

    def candidate(
        self, views: Iterable[int], free: Sequence[str]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """K (3, 3) and dist of the candidate ``free`` fitted to the views ``views`` from the
        given camera (when there is one)."""
        n_dist = 5 if self.dist is None else max(5, len(self.dist))
        flags = candidate_flags(free, n_dist, self.K is not None)
        start = None if self.dist is None else _padded(self.dist, n_dist)
        out = self.full(views, flags, self.K, start)
        return np.asarray(out[1], dtype=np.float64), np.asarray(out[2], dtype=np.float64).ravel()

    def pose(self, i: int, K: NDArray[np.float64], dist: NDArray[np.float64]) -> PoseEstimate:
        """:func:`~handeye.vision.pnp.estimate_pose` of view ``i`` under K, dist, made once
        per camera (the given camera's poses serve its own errors and every chain fold)."""
        key = (int(i), _key(K), _key(dist))
        pose = _once(self._poses, key, lambda: estimate_pose(self.dets[int(i)], K, dist))
        return cast(PoseEstimate, pose)

    def map(self, func: Callable[..., Any], tasks: Sequence[tuple]) -> list[Any]:
        """``[func(*t) for t in tasks]`` over :attr:`workers` threads, in task order."""
        return map_threads(func, tasks, self.workers)


def _once(store: dict[tuple, Any], key: tuple, make: Callable[[], Any]) -> Any:
    """``make()``'s result for ``key``, made the first time ``key`` is asked and kept in
    ``store``; a failure (a HandEyeError, DetectionError included) is kept too, so that a
    repeat fails as the first call did."""
    if key not in store:
        try:
            store[key] = make()
        except HandEyeError as exc:
            store[key] = exc
    out = store[key]
    if isinstance(out, HandEyeError):
        raise out
    return out


def _key(a: NDArray[np.float64] | None) -> tuple | None:
    """An array as a dictionary key: its shape, type and bytes."""
    return None if a is None else (a.shape, a.dtype.str, a.tobytes())


def _padded(dist: NDArray[np.float64], n: int) -> NDArray[np.float64]:
    """``dist`` as n coefficients (zeros appended)."""
    out = np.zeros(n)
    out[: len(dist)] = dist
    return out


def _view_errors(
    fits: CameraFits, views: Iterable[int], K: NDArray, dist: NDArray
) -> NDArray[np.float64]:
    """Per view of ``views``, the sum of squared corner residuals of its own PnP pose under
    K, dist (px^2); inf where PnP fails."""
    out = []
    for i in views:
        try:
            out.append(float(np.sum(fits.pose(i, K, dist).residuals_px ** 2)))
        except DetectionError:
            out.append(np.inf)
    return np.array(out)


def _folds(n: int) -> list[tuple[NDArray[np.intp], NDArray[np.intp]]]:
    """``(test, train)`` view indices of each fold: k = min(n, MAX_FOLDS), view i in fold
    i mod k."""
    k = min(n, MAX_FOLDS)
    fold = np.arange(n) % k
    return [(np.flatnonzero(fold == f), np.flatnonzero(fold != f)) for f in range(k)]


def cross_validated_errors(
    fits: CameraFits, candidates: Sequence[Sequence[str]]
) -> NDArray[np.float64]:
    """Held-out error (C, N) of each candidate on each view (see the module docstring), px^2."""
    folds = _folds(len(fits.dets))

    def held_out(free: Sequence[str], test: NDArray, train: NDArray) -> NDArray | None:
        try:
            K_f, d_f = fits.candidate(train, free)
        except HandEyeError:
            return None
        return _view_errors(fits, test, K_f, d_f)

    tasks = [(free, test, train) for free in candidates for test, train in folds]
    return _by_view(len(candidates), len(fits.dets), folds, fits.map(held_out, tasks))


def _by_view(
    rows: int, n: int, folds: list, results: Sequence[NDArray[np.float64] | None]
) -> NDArray[np.float64]:
    """The errors (rows, n) from the results of the (row, fold) tasks, row by row: each the
    errors of its fold's test views, or None (those stay inf)."""
    out = np.full((rows, n), np.inf)
    for k, e in enumerate(results):
        if e is not None:
            out[k // len(folds), folds[k % len(folds)][0]] = e
    return out


def _chain_xy(
    C: NDArray[np.float64], H: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """X and Y (metres) of Shah's closed form from board poses C and hand poses H (N, 4, 4):
    ``H_i X C_i = Y``, i.e. ``C_i inv(Y) = inv(X) inv(H_i)``."""
    U, V = solve_shah(C, invert(H))
    return invert(V), invert(U)


def chain_errors(
    fits: CameraFits, models: Sequence[Sequence[str] | None], H: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Held-out error through the robot chain (M, N) of each model on each view, px^2 (see
    the module docstring); ``None`` in ``models`` is the given camera (``fits.K``,
    ``fits.dist``), ``H`` the hand poses (N, 4, 4, metres)."""
    folds = _folds(len(fits.dets))
    tasks = [(fits, H, free, test, train) for free in models for test, train in folds]
    return _by_view(len(models), len(fits.dets), folds, fits.map(_chain_fold, tasks))


def _chain_fold(
    fits: CameraFits, H: NDArray, free: Sequence[str] | None, test: NDArray, train: NDArray
) -> NDArray[np.float64] | None:
    """One fold of :func:`chain_errors`: the test views' errors (px^2) of the model ``free``
    fitted on ``train`` (None: the given camera), None where the fit or a PnP fails."""
    dets = fits.dets
    try:
        if free is None:
            assert fits.K is not None and fits.dist is not None  # the given camera
            K_f, d_f = fits.K, fits.dist
        else:
            K_f, d_f = fits.candidate(train, free)
        C = np.array([fits.pose(i, K_f, d_f).T_cam_target for i in train])
        X, Y = _chain_xy(C, H[train])
    except (HandEyeError, DetectionError):
        return None
    out = np.empty(len(test))
    for j, i in enumerate(test):
        T = invert(H[i] @ X) @ Y
        P = np.asarray(dets[int(i)].object_points, float)
        r = dets[int(i)].uv - project_pinhole(P @ T[:3, :3].T + T[:3, 3], K_f, d_f)
        out[j] = float(np.sum(r**2))
    return out


def one_se_choice(errors: NDArray[np.float64]) -> int:
    """Index of the simplest candidate (rows, simplest first) whose total error lies within one
    standard error (over views, of its difference to the best) of the lowest total."""
    finite = np.asarray(np.isfinite(errors).all(axis=1), dtype=bool)
    totals = np.where(finite, errors.sum(axis=1), np.inf)
    best = int(np.argmin(totals))
    n = errors.shape[1]
    for c in range(best):
        if not finite[c]:
            continue
        diff = errors[c] - errors[best]
        se = float(np.std(diff, ddof=1) * np.sqrt(n)) if n > 1 else 0.0
        if totals[c] - totals[best] <= se:
            return c
    return best


def sign_flip_p(r: NDArray[np.float64], seed: int = 0) -> float:
    """One-sided p-value of ``mean(r) > 0`` by the sign-flip permutation test (exact up to
    :data:`EXACT_FLIPS` values)."""
    r = np.asarray(r, dtype=float)
    n = len(r)
    if n <= EXACT_FLIPS:
        # Every pattern, in itertools.product((1, -1), repeat=n)'s order (row k: -1 where bit
        # n-1-j of k is set), built 7 times faster than from product's 2^n tuples.
        bits = (np.arange(2**n)[:, None] >> np.arange(n - 1, -1, -1)) & 1
        signs = 1.0 - 2.0 * bits
    else:
        signs = np.random.default_rng(seed).choice((1.0, -1.0), size=(20000, n))
    stats = signs @ r
    return float(np.mean(stats >= float(r.sum()) - 1e-12))


@dataclass(frozen=True)
class IntrinsicsTest:
    """How the camera model was chosen (see the module docstring).

    Attributes
    ----------
    candidates : tuple of str
        Each candidate tested, by the parameters it frees (``"given"`` for the given camera).
    heldout_rmse_px : tuple of float
        Each candidate's pooled held-out reprojection RMSE over the views, pixels.
    chosen : str
        The candidate used.
    p_value : float or None
        The one-sided test of the best refinement against the given camera (None when no
        camera was given, or ``refine`` was asked for).
    alpha : float
    n_views, folds : int
    tested : str
        How the views were predicted in the test (``"through the robot chain"`` or ``"by
        their own PnP poses"``).
    tested_rmse_px : tuple of float
        The given camera's and the best refinement's held-out RMSE in the test, pixels.
    """

    candidates: tuple[str, ...]
    heldout_rmse_px: tuple[float, ...]
    chosen: str
    p_value: float | None
    alpha: float
    n_views: int
    folds: int
    tested: str = ""
    tested_rmse_px: tuple[float, ...] = ()

    def describe(self) -> str:
        """One line: the candidates' held-out errors, the choice and why."""
        rows = ", ".join(
            f"{c} {e:.4g} px" for c, e in zip(self.candidates, self.heldout_rmse_px, strict=True)
        )
        why = f"held-out reprojection RMSE over {self.n_views} views ({self.folds} folds): {rows}"
        if self.p_value is None:
            return (
                f"{self.chosen}: {why} (the simplest within one standard error of the best, "
                "each added parameter determined by a Wald test)"
            )
        g, r = self.tested_rmse_px
        test = (
            f"held-out views predicted {self.tested}: given {g:.4g} px, refined {r:.4g} px, "
            f"p = {self.p_value:.3g}"
        )
        if self.chosen == "given":
            return (
                f"given camera kept: the images do not show it inconsistent ({test} >= "
                f"{self.alpha:g}); model candidates by {why}"
            )
        return (
            f"given camera replaced by {self.chosen}: the images show it inconsistent "
            f"({test} < {self.alpha:g}); model candidates by {why}"
        )


def _rmse(errors: NDArray[np.float64], n_points: NDArray[np.int64]) -> float:
    """Pooled RMSE per point, ``sqrt(sum |r|^2 / n_points)`` (``cv2.calibrateCamera``'s)."""
    if not np.isfinite(errors).all():
        return float("inf")
    return float(np.sqrt(errors.sum() / n_points.sum()))


def determined(fits: CameraFits, c: int, alpha: float = INTRINSICS_ALPHA) -> int:
    """The richest candidate up to ``c`` whose every added parameter group the views
    determine: fitted on all views, the group's values differ from those the simpler candidate
    holds (the given camera's, or zero) by a Wald test at ``alpha``
    (``d^T cov^-1 d > chi2_k(1 - alpha)``, the covariance of :func:`intrinsics_covariance`).
    A held-out error cannot tell a k3 that trades off against k2 inside the image region the
    views cover from none; this test can.

    The steps are tested in order; up to ``fits.workers`` of them are fitted at once (a step
    after one that fails is then fitted for nothing, in a thread that would otherwise wait)."""
    for first in range(1, c + 1, fits.workers):
        steps = range(first, min(c, first + fits.workers - 1) + 1)
        for step, w in zip(steps, fits.map(_wald, [(fits, s) for s in steps]), strict=True):
            added = len(CANDIDATES[step]) - len(CANDIDATES[step - 1])
            if w is None or not w > chi2_ppf(1.0 - alpha, added):
                return step - 1
    return c


def _wald(fits: CameraFits, step: int) -> float | None:
    """The Wald statistic of the parameters candidate ``step`` adds to the one before, fitted
    on all views (see :func:`determined`); None where the fit or a view's PnP fails."""
    free, added = CANDIDATES[step], CANDIDATES[step][len(CANDIDATES[step - 1]) :]
    dets = fits.dets
    try:
        K_s, d_s = fits.candidate(range(len(dets)), free)
        T = np.array([fits.pose(i, K_s, d_s).T_cam_target for i in range(len(dets))])
    except (HandEyeError, DetectionError):
        return None
    cov = intrinsics_covariance(dets, T, K_s, d_s, free)
    idx = [free.index(a) for a in added]
    given = None if fits.K is None else check_intrinsics(fits.K, fits.dist)
    ref = np.zeros(len(PARAMETERS)) if given is None else _theta(*given)
    cols = [PARAMETERS.index(a) for a in added]
    d = _theta(K_s, d_s)[cols] - ref[cols]
    return float(d @ np.linalg.pinv(cov[np.ix_(idx, idx)]) @ d)


def select_model(
    fits: CameraFits,
    test_given: bool,
    H: NDArray[np.float64] | None = None,
    alpha: float = INTRINSICS_ALPHA,
) -> tuple[tuple[str, ...] | None, IntrinsicsTest]:
    """The parameters to fit (None: keep the given camera) and the record of the choice.

    ``fits``: the views and the given camera (``fits.K``, ``fits.dist``, the start of every
    candidate; None to estimate), whose fits the final camera may reuse;
    ``test_given``: test the given camera against the best refinement (``mode="auto"``);
    ``H``: the views' hand poses (N, 4, 4, metres): the views are then predicted through the
    robot chain, for the choice and the test; else by their own PnP poses.
    """
    dets, K, dist = fits.dets, fits.K, fits.dist
    n_points = np.array([len(d.ids) for d in dets], dtype=np.int64)
    names = [" ".join(f) for f in CANDIDATES]
    # The model: each view's held-out corners by its own PnP pose, which sees a camera model's
    # error at the corners' noise; through the robot chain the robot's noise hides it and Y
    # absorbs it (measured: p1, p2 left at zero from 15 views moved X by 0.13 deg, while the
    # chain's held-out error preferred leaving them out).
    errors = cross_validated_errors(fits, CANDIDATES)
    c = determined(fits, one_se_choice(errors), alpha)
    rmse = tuple(_rmse(e, n_points) for e in errors)
    folds = min(len(dets), MAX_FOLDS)
    own = "by their own PnP poses"
    if not test_given:
        return CANDIDATES[c], IntrinsicsTest(
            tuple(names), rmse, names[c], None, alpha, len(dets), folds, own
        )
    assert K is not None and dist is not None  # a given camera is tested
    as_given = _view_errors(fits, range(len(dets)), K, dist)  # the given camera needs no fit
    # The test of the given camera: as X uses it, through the robot chain when the robot
    # poses are known (an inconsistency no view's own pose shows is no reason to replace it).
    if H is not None:
        given, refined = chain_errors(fits, [None, CANDIDATES[c]], H)
        via = "through the robot chain"
    else:
        given, refined = as_given, errors[c]
        via = own
    ok = np.asarray(np.isfinite(given) & np.isfinite(refined) & (refined > 0), dtype=bool)
    p = sign_flip_p(np.log(given[ok] / refined[ok])) if ok.any() else 1.0
    record = IntrinsicsTest(
        ("given", *names),
        (_rmse(as_given, n_points), *rmse),
        names[c] if p < alpha else "given",
        p,
        alpha,
        len(dets),
        folds,
        via,
        (_rmse(given, n_points), _rmse(refined, n_points)),
    )
    return (CANDIDATES[c] if p < alpha else None), record


def intrinsics_covariance(
    dets: Sequence[Detection],
    T_cam_target: NDArray[np.float64],
    K: NDArray[np.float64],
    dist: NDArray[np.float64],
    free: Sequence[str],
) -> NDArray[np.float64]:
    """Covariance (p, p) of the parameters ``free`` (pixels for fx, fy, cx, cy; unitless for
    the distortion coefficients), the views' poses ``T_cam_target`` (N, 4, 4, metres)
    eliminated: ``s^2 (sum_i J_t^T J_t - J_t^T J_p (J_p^T J_p)^-1 J_p^T J_t)^-1`` with the
    corner residuals' Jacobians by central differences and ``s^2`` their variance per axis
    (residual sum over its degrees of freedom)."""
    K, dist = check_intrinsics(K, dist)
    idx = [PARAMETERS.index(f) for f in free]
    theta0 = _theta(K, dist)
    R = np.zeros((len(idx), len(idx)))
    sse, n_obs = 0.0, 0
    for det, T in zip(dets, T_cam_target, strict=True):
        P, uv = np.asarray(det.object_points, float), np.asarray(det.uv, float)
        Jt = np.stack([_d_theta(P, T, theta0, k, dist) for k in idx], axis=1)
        Jp = _d_pose(P, T, K, dist)
        R += Jt.T @ Jt - Jt.T @ Jp @ np.linalg.solve(Jp.T @ Jp, Jp.T @ Jt)
        r = uv - project_pinhole(P @ T[:3, :3].T + T[:3, 3], K, dist)
        sse += float(np.sum(r**2))
        n_obs += r.size
    dof = max(n_obs - 6 * len(dets) - len(idx), 1)
    out: NDArray[np.float64] = (sse / dof) * np.linalg.pinv(R)
    return out


def _theta(K: NDArray[np.float64], dist: NDArray[np.float64]) -> NDArray[np.float64]:
    d = _padded(dist, max(5, len(dist)))
    return np.array([K[0, 0], K[1, 1], K[0, 2], K[1, 2], d[0], d[1], d[2], d[3], d[4]])


def _camera(theta: NDArray[np.float64], dist: NDArray[np.float64]) -> tuple[NDArray, NDArray]:
    K = np.array([[theta[0], 0.0, theta[2]], [0.0, theta[1], theta[3]], [0.0, 0.0, 1.0]])
    d = _padded(dist, max(5, len(dist)))
    d[:5] = theta[4:9]
    return K, d


def _d_theta(P: NDArray, T: NDArray, theta: NDArray, k: int, dist: NDArray) -> NDArray:
    """d(projected corners, flattened) / d theta_k by central differences."""
    h = 1e-4 * max(abs(theta[k]), 1.0) if k < 4 else 1e-6
    p_cam = P @ T[:3, :3].T + T[:3, 3]
    step = np.zeros(9)
    step[k] = h
    plus = project_pinhole(p_cam, *_camera(theta + step, dist))
    minus = project_pinhole(p_cam, *_camera(theta - step, dist))
    return ((plus - minus) / (2 * h)).ravel()


def _d_pose(P: NDArray, T: NDArray, K: NDArray, dist: NDArray) -> NDArray:
    """d(projected corners, flattened) / d(twist of T on the right), (2M, 6)."""
    h = 1e-6
    steps = np.concatenate([np.eye(6), -np.eye(6)]) * h
    Tp = T @ exp_se3(steps)
    p_cam = np.einsum("kij,mj->kmi", Tp[:, :3, :3], P) + Tp[:, None, :3, 3]
    uv = project_pinhole(p_cam, K, dist)
    return ((uv[:6] - uv[6:]) / (2 * h)).reshape(6, -1).T


def pose_sensitivity(
    object_points: Sequence[NDArray[np.float64]],
    T_cam_target: NDArray[np.float64],
    K: NDArray[np.float64],
    dist: NDArray[np.float64],
    free: Sequence[str],
) -> NDArray[np.float64]:
    """How each view's PnP pose moves with the intrinsics: (N, 6, p), the right twist
    ``[omega (rad), v (m)]`` of ``T_cam_target[i]`` per unit of each parameter of ``free``
    (px for fx, fy, cx, cy; unitless for distortion), to first order at the least-squares
    pose: ``-(J_p^T J_p)^-1 J_p^T J_t`` with the corners' Jacobians of
    :func:`intrinsics_covariance`; ``object_points`` per view in the target frame, metres."""
    K, dist = check_intrinsics(K, dist)
    idx = [PARAMETERS.index(f) for f in free]
    theta0 = _theta(K, dist)
    out = np.zeros((len(T_cam_target), 6, len(idx)))
    for i, (P, T) in enumerate(zip(object_points, T_cam_target, strict=True)):
        P = np.asarray(P, dtype=float)
        Jt = np.stack([_d_theta(P, T, theta0, k, dist) for k in idx], axis=1)
        Jp = _d_pose(P, T, K, dist)
        out[i] = -np.linalg.solve(Jp.T @ Jp, Jp.T @ Jt)
    return out
