"""Robust hand-eye estimation: outlier views found by RANSAC (MSAC) or LMedS over view subsets.

Noise model. For a hand-eye transform X, each view i closes the chain ``Y_i = H_i @ X @ C_i``
(``H_i`` the hand pose, ``C_i = T_cam_target[i]``) on an estimate of the constant transform Y.
An inlier's deviation twist ``delta_i`` of ``Y_i`` from Y is Gaussian with its own covariance
``Sigma_i``: robot noise through the view's lever arm plus the board pose's noise (PnP's
covariance when given, else rotation, lateral and depth scales), the scales estimated by
maximum likelihood over the inliers (:mod:`handeye.calibration.view_noise`). So
``e_i = delta_i^T Sigma_i^-1 delta_i`` follows a chi-square law with 6 degrees of freedom,
whatever the view's distance, tilt or lever arm, and a view is an outlier when ``e_i`` exceeds
its ``1 - alpha`` quantile (alpha = :data:`OUTLIER_ALPHA`): under the model, a fraction alpha
of good views is rejected, whatever the data set's noise level.

Algorithm.
1. Hypotheses: :data:`N_HYPOTHESES` random subsets of three views whose hand motions rotate about
   two clearly non-parallel axes (the middle axis-scatter eigenvalue at least
   :data:`MIN_HYPOTHESIS_SPREAD`), solved in one call of :func:`handeye.solvers.solve_batch`
   (Park); Y of a hypothesis is the mean of its three views' estimates.
2. Scoring, cheap and isotropic: the rotation and translation deviations ``r_i``, ``d_i`` of
   every view under every hypothesis, scaled by one robust scale each (the smallest
   hypothesis medians set their relative weight, the least-median hypothesis (LMedS) the
   absolute scale, with Rousseeuw's small-sample factor ``1 + 5 / (n - 3)``).
3. Choice: ``"ransac"`` minimises the MSAC score ``sum_i min(e_i, tau^2)``; ``"lmeds"`` keeps the
   least-median hypothesis. Its views within ``tau^2`` are the first inliers.
4. Local optimisation: the chosen closed form on the inliers, the per-view noise model fitted
   on them, every view re-judged by its whitened deviation, until the inlier set repeats.
5. Planar-ambiguity flips: when the second IPPE solution of each view is given, every residual
   is taken with whichever of the two board poses agrees better with the fit, and the final
   fit uses the chosen poses.

Deterministic per seed: the only randomness is the subset draw from ``np.random.default_rng``.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.calibration.solve import solve_method
from handeye.calibration.view_noise import (
    ViewNoise,
    closing_deviations,
    fit_view_noise,
    noise_bases,
    robot_adjoints,
    whitened_scores,
)
from handeye.errors import HandEyeWarning, InvalidArgumentError
from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import pose_distance
from handeye.setup import Setup
from handeye.solvers.batch import solvable_sets, solve_batch, stacked_motions
from handeye.solvers.diagnostics import MotionDiagnostics, diagnose_motions, require_solvable
from handeye.solvers.motions import Motions, motions_from_poses
from handeye.stats import chi2_ppf, median_norm

ROBUST_MODES = ("none", "ransac", "lmeds")
#: Fraction of good views the outlier test rejects under the noise model.
OUTLIER_ALPHA = 1e-3
#: Degrees of freedom of a view's scaled residual (3 rotation + 3 translation).
RESIDUAL_DOF = 6
#: Median of the norm of a 3-D standard Gaussian vector: sqrt(chi2.ppf(0.5, 3)).
MEDIAN_NORM_3D = median_norm(3)
#: Number of minimal-subset hypotheses drawn.
N_HYPOTHESES = 500
#: Minimal subset size (three views give three motions with two independent axes).
SUBSET_SIZE = 3
#: A hypothesis subset's middle axis-scatter eigenvalue must reach this (0 = parallel axes,
#: 1/3 = a full spread); below it the subset's X is poorly determined.
MIN_HYPOTHESIS_SPREAD = 0.02
#: Local optimisation rounds at most.
MAX_ROUNDS = 10

#: ``fit(view_indices, T_cam_target) -> X`` (4, 4) on a subset of views with the given board
#: poses (the caller's closed form).
SubsetFit = Callable[[NDArray[np.int64], NDArray[np.float64]], NDArray[np.float64]]


@dataclass(frozen=True)
class RobustReport:
    """What robust estimation decided.

    Attributes
    ----------
    mode : str
        ``"ransac"`` or ``"lmeds"``.
    inliers : ndarray of bool, shape (N,)
        The views kept.
    score : ndarray, shape (N,)
        Each view's scaled residual ``e_i`` (chi-square, 6 dof, under the noise model) against
        the final fit.
    threshold : float
        ``tau^2``, the chi-square quantile a view's score must not exceed.
    noise : str
        The noise scales estimated from the inliers
        (:class:`handeye.calibration.view_noise.ViewNoise`), with their units.
    rot_dev_deg, trans_dev_mm : ndarray, shape (N,)
        Each view's closing deviation from the final fit (degrees, millimetres).
    flipped : ndarray of bool, shape (N,)
        Views whose board pose was replaced by its second IPPE solution.
    n_hypotheses : int
        Hypotheses scored.
    """

    mode: str
    inliers: NDArray[np.bool_]
    score: NDArray[np.float64]
    threshold: float
    noise: str
    rot_dev_deg: NDArray[np.float64]
    trans_dev_mm: NDArray[np.float64]
    flipped: NDArray[np.bool_]
    n_hypotheses: int

    @property
    def outliers(self) -> list[int]:
        """Indices of the views left out."""
        return [int(i) for i in np.flatnonzero(~self.inliers)]

    def describe(self) -> str:
        """One line: how many views were kept, and each outlier with its residual."""
        parts = [
            f"view {i}: {self.rot_dev_deg[i]:.3g} deg / {self.trans_dev_mm[i]:.3g} mm, "
            f"score {self.score[i]:.3g}"
            for i in self.outliers
        ]
        head = (
            f"{self.mode}: kept {int(self.inliers.sum())} of {len(self.inliers)} views "
            f"(threshold chi2_6 score {self.threshold:.3g}, alpha {OUTLIER_ALPHA:g}; noise "
            f"{self.noise})"
        )
        flips = f"; {int(self.flipped.sum())} board pose(s) flipped" if self.flipped.any() else ""
        return head + flips + ("; outliers: " + "; ".join(parts) if parts else "")


def outlier_threshold(alpha: float = OUTLIER_ALPHA) -> float:
    """tau^2: the (1 - alpha) quantile of chi-square with :data:`RESIDUAL_DOF` degrees."""
    return chi2_ppf(1.0 - alpha, RESIDUAL_DOF)


def _deviations(
    H: NDArray[np.float64], X: NDArray[np.float64], C: NDArray[np.float64], Y: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotation (rad) and translation (m) deviations (..., N) of ``H_i X C_i`` from Y, for
    X, Y of shape (..., 4, 4) and views H, C (N, 4, 4). Many hypotheses (X of shape (h, 4, 4))
    are taken :data:`_DEVIATION_POSES` poses at a time: all of them at once would hold h x N
    poses and their temporaries (475 MB for the draw's hypotheses at 2000 views)."""
    if X.ndim == 3 and len(X) * len(H) > _DEVIATION_POSES:
        step = max(1, _DEVIATION_POSES // len(H))
        parts = [
            _deviations(H, X[a : a + step], C, Y[a : a + step]) for a in range(0, len(X), step)
        ]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    Yv = H @ X[..., None, :, :] @ C
    r, d = pose_distance(Yv, Y[..., None, :, :])
    return r, d


#: Poses formed at once by :func:`_deviations` (each 128 bytes, a few times that with the
#: distance's temporaries).
_DEVIATION_POSES = 100_000


def _draw_subsets(
    F: NDArray[np.float64], C: NDArray[np.float64], setup: Setup, rng: np.random.Generator
) -> NDArray[np.int64]:
    """:data:`N_HYPOTHESES` distinct-view triples with well-spread rotation axes."""
    n = len(F)
    draws = np.argsort(rng.random((4 * N_HYPOTHESES, n)), axis=1)[:, :SUBSET_SIZE]
    m = stacked_motions(F, C, draws.astype(np.int64), setup)
    v = m.qa[..., 1:]
    s = np.maximum(np.linalg.norm(v, axis=-1), 1e-300)
    axes = v / s[..., None]
    scatter = np.swapaxes(axes, -1, -2) @ axes / SUBSET_SIZE
    spread = np.linalg.eigvalsh(scatter)[:, 1]
    good = draws[(spread >= MIN_HYPOTHESIS_SPREAD) & solvable_sets(m)]
    if len(good) < 10:
        good = draws[solvable_sets(m)]
    if len(good) == 0:
        raise InvalidArgumentError(
            "robust: no triple of views has hand motions about two non-parallel axes; robust "
            "estimation needs such triples (use robust='none')"
        )
    return good[:N_HYPOTHESES].astype(np.int64)


def _scores(
    r: NDArray[np.float64], d: NDArray[np.float64], s_r: float, s_t: float
) -> NDArray[np.float64]:
    return (r / s_r) ** 2 + (d / s_t) ** 2


def _with_flips(
    C: NDArray[np.float64], C_alt: NDArray[np.float64] | None, flip: NDArray[np.bool_]
) -> NDArray[np.float64]:
    """The board poses (N, 4, 4) with the flipped views' alternative poses."""
    return C if C_alt is None else np.where(flip[:, None, None], C_alt, C)


def _alternatives(
    C: NDArray[np.float64], C_alt: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.bool_]]:
    """Each view's alternative board pose (its own where it has none, NaN) and which have one."""
    ok = np.asarray(np.isfinite(C_alt).all(axis=(1, 2)), dtype=bool)
    return np.where(ok[:, None, None], C_alt, C), ok


def _best_of_pair(
    H: NDArray[np.float64],
    X: NDArray[np.float64],
    C: NDArray[np.float64],
    C_alt: NDArray[np.float64] | None,
    Y: NDArray[np.float64],
    w: tuple[float, float],
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.bool_]]:
    """Deviations and scores with each view's better board pose (the alternative where given)."""
    r, d = _deviations(H, X, C, Y)
    e = _scores(r, d, *w)
    flip: NDArray[np.bool_] = np.zeros(e.shape, dtype=bool)
    if C_alt is not None:
        Ca, ok = _alternatives(C, C_alt)
        r2, d2 = _deviations(H, X, Ca, Y)
        e2 = _scores(r2, d2, *w)
        flip = np.logical_and(ok, e2 < e)
        r, d, e = np.where(flip, r2, r), np.where(flip, d2, d), np.where(flip, e2, e)
    return r, d, e, flip


def _whitened(
    H: NDArray[np.float64],
    X: NDArray[np.float64],
    C: NDArray[np.float64],
    C_alt: NDArray[np.float64] | None,
    Y: NDArray[np.float64],
    setup: Setup,
    cam_shape: NDArray[np.float64] | None,
    inl: NDArray[np.bool_],
    flip: NDArray[np.bool_],
) -> tuple[NDArray[np.float64], NDArray[np.bool_], ViewNoise]:
    """Each view's whitened closing deviation (chi-square 6 dof for a good view) with its
    better board pose, which views take their alternative pose, and the noise model fitted on
    the inliers ``inl`` with the poses chosen so far (``flip``)."""
    Cb = _with_flips(C, C_alt, flip)
    dev = closing_deviations(H, X, Cb, Y)
    names, bases = noise_bases(robot_adjoints(H, X, Cb, setup), Cb, cam_shape)
    noise = fit_view_noise(dev, names, bases, inl, robust=True)
    cov = noise.covariances()
    if C_alt is None:
        return whitened_scores(dev, cov), flip, noise
    Ca, ok = _alternatives(C, C_alt)
    e = whitened_scores(closing_deviations(H, X, C, Y), cov)
    e_alt = whitened_scores(closing_deviations(H, X, Ca, Y), cov)
    new_flip = np.logical_and(ok, e_alt < e)
    return np.where(new_flip, e_alt, e), new_flip, noise


def robust_views(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    setup: Setup,
    fit: SubsetFit,
    mode: str = "ransac",
    seed: int | np.random.Generator = 0,
    T_cam_target_alt: NDArray[np.float64] | None = None,
    cam_shape: NDArray[np.float64] | None = None,
) -> tuple[NDArray[np.float64], RobustReport]:
    """Robust X and the inlier views (see the module docstring for the noise model and steps).

    Parameters
    ----------
    T_base_flange, T_cam_target : ndarray, shape (N, 4, 4)
        Validated flange poses in the base and board poses in the camera, metres.
    setup : Setup
    fit : SubsetFit
        The final closed form on a subset of views and board poses.
    mode : {"ransac", "lmeds"}
    seed : int or numpy.random.Generator
        Seeds the subset draw; the same seed gives the same result.
    T_cam_target_alt : ndarray, shape (N, 4, 4), optional
        Each view's second planar (IPPE) board pose, NaN where there is none.
    cam_shape : ndarray, shape (N, 6, 6), optional
        Each board pose's covariance for one pixel of noise
        (:func:`handeye.vision.pnp.pose_covariance`); without it the board's noise is modelled
        by rotation, lateral and depth scales.

    Returns
    -------
    X : ndarray, shape (4, 4)
        ``T_flange_cam`` or ``T_base_cam`` fitted on the inliers, metres.
    RobustReport
    """
    if mode not in ("ransac", "lmeds"):
        raise InvalidArgumentError(f"robust: expected one of {ROBUST_MODES}, got {mode!r}")
    rng = seed if isinstance(seed, np.random.Generator) else np.random.default_rng(seed)
    F, C = T_base_flange, T_cam_target
    n = len(F)
    if n < SUBSET_SIZE + 2:
        raise InvalidArgumentError(
            f"robust: needs at least {SUBSET_SIZE + 2} views to tell outliers apart, got {n}; "
            "use robust='none'"
        )
    H = setup.hand_poses(F)
    subsets = _draw_subsets(F, C, setup, rng)
    Xh = solve_batch("park", F, C, subsets, setup).X
    Yh = mean_transform(H[subsets] @ Xh[:, None] @ C[subsets])
    r, d = _deviations(H, Xh, C, Yh)
    if T_cam_target_alt is not None:
        # The weights need the better pose of each view too: a flipped view is not noise.
        r, d, _, _ = _best_of_pair(H, Xh, C, T_cam_target_alt, Yh, (1.0, 1.0))
    w = (
        max(float(np.min(np.median(r, axis=1))) / MEDIAN_NORM_3D, 1e-12),
        max(float(np.min(np.median(d, axis=1))) / MEDIAN_NORM_3D, 1e-12),
    )
    r, d, e, _ = _best_of_pair(H, Xh, C, T_cam_target_alt, Yh, w)
    med = np.median(e, axis=1)
    h_lmeds = int(np.argmin(med))
    c2 = float(med[h_lmeds]) / chi2_ppf(0.5, RESIDUAL_DOF) * (1.0 + 5.0 / (n - SUBSET_SIZE)) ** 2
    w = (w[0] * np.sqrt(c2), w[1] * np.sqrt(c2))
    tau2 = outlier_threshold()
    if mode == "ransac":
        h = int(np.argmin(np.minimum(e / c2, tau2).sum(axis=1)))
    else:
        h = h_lmeds
    X, Y = Xh[h], Yh[h]
    # First inliers: the isotropic scores of the chosen hypothesis; from there on each view is
    # judged against its own covariance (handeye.calibration.view_noise), refitted on the inliers.
    r, d, e, flip = _best_of_pair(H, X, C, T_cam_target_alt, Y, w)
    inl = e <= tau2
    noise = None
    for _ in range(MAX_ROUNDS):
        if inl.sum() < SUBSET_SIZE:
            break
        Cb = _with_flips(C, T_cam_target_alt, flip)
        idx = np.flatnonzero(inl)
        X = fit(idx, Cb[idx])
        Y = mean_transform(H[idx] @ X @ Cb[idx])
        e, flip, noise = _whitened(H, X, C, T_cam_target_alt, Y, setup, cam_shape, inl, flip)
        new = e <= tau2
        if np.array_equal(new, inl):
            break
        inl = new
    Cb = _with_flips(C, T_cam_target_alt, flip)
    r, d = _deviations(H, X, Cb, Y)
    report = RobustReport(
        mode=mode,
        inliers=inl,
        score=e,
        threshold=tau2,
        noise=noise.describe() if noise is not None else "not estimated (too few inliers)",
        rot_dev_deg=np.degrees(r),
        trans_dev_mm=1e3 * d,
        flipped=flip & inl,
        n_hypotheses=len(subsets),
    )
    return X, report


def check_cam_shapes(cov: ArrayLike | None, n: int) -> NDArray[np.float64] | None:
    """``cov_cam_target`` (the board poses' covariance shapes) as an (N, 6, 6) array of
    symmetric positive-definite matrices, or None; an error that names the view otherwise."""
    if cov is None:
        return None
    S = np.asarray(cov, dtype=float)
    if S.shape != (n, 6, 6):
        raise InvalidArgumentError(f"cov_cam_target: expected shape ({n}, 6, 6), got {S.shape}")
    sym = np.allclose(S, np.swapaxes(S, 1, 2), rtol=1e-8, atol=0.0)
    if not (np.isfinite(S).all() and sym and (np.linalg.eigvalsh(S)[:, 0] > 0).all()):
        bad = (
            int(np.flatnonzero(~np.isfinite(S).all(axis=(1, 2)))[0])
            if not np.isfinite(S).all()
            else None
        )
        where = f" (view {bad} is not finite)" if bad is not None else ""
        raise InvalidArgumentError(
            "cov_cam_target: expected finite, symmetric, positive-definite 6x6 matrices" + where
        )
    return S


@dataclass(frozen=True, eq=False)
class RobustSolution:
    """:func:`solve_robust`'s outcome: the closed form on the inliers, and the report.

    Attributes
    ----------
    X, Y : ndarray, shape (4, 4)
        On the inliers, metres (Y None for an AX = XB method: the caller takes the chordal
        mean of the inliers' estimates).
    T_cam_target : ndarray, shape (N, 4, 4)
        Every view's board pose, the flipped views' replaced by their mirror solution.
    motions : Motions
        The inliers' motions.
    diagnostics : MotionDiagnostics
        The inliers' motion diagnostics.
    report : RobustReport
    """

    X: NDArray[np.float64]
    Y: NDArray[np.float64] | None
    T_cam_target: NDArray[np.float64]
    motions: Motions
    diagnostics: MotionDiagnostics
    report: RobustReport


def solve_robust(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    pairs: str | ArrayLike,
    mode: str,
    seed: int | np.random.Generator,
    C_alt: NDArray[np.float64] | None = None,
    cam_shape: NDArray[np.float64] | None = None,
    stacklevel: int = 2,
) -> RobustSolution:
    """Outlier views left out (:func:`robust_views`), flipped board poses repaired, and the
    closed form ``method`` solved on the inliers: :func:`handeye.calibrate`'s robust steps on
    validated poses F, C (metres).

    The motions of all views must determine X (:class:`~handeye.errors.DegenerateMotionError`
    otherwise); their soft problems are issued as :class:`~handeye.errors.HandEyeWarning`.
    """
    motions = motions_from_poses(F, C, setup, pairs)
    diag = diagnose_motions(motions, F.shape[0])
    require_solvable(diag)
    for w in diag.warnings:
        warnings.warn(w, HandEyeWarning, stacklevel=stacklevel + 1)

    def fit(idx: NDArray[np.int64], C_sub: NDArray[np.float64]) -> NDArray[np.float64]:
        m = motions_from_poses(F[idx], C_sub, setup, pairs)
        return solve_method(method, F[idx], C_sub, setup, m)[0]

    _, report = robust_views(F, C, setup, fit, mode, seed, C_alt, cam_shape)
    if report.flipped.any() and C_alt is not None:
        C = np.where(report.flipped[:, None, None], C_alt, C)
    idx = np.flatnonzero(report.inliers)
    motions = motions_from_poses(F[idx], C[idx], setup, pairs)
    diag = diagnose_motions(motions, len(idx))
    X, Y = solve_method(method, F[idx], C[idx], setup, motions)
    return RobustSolution(X, Y, C, motions, diag, report)
