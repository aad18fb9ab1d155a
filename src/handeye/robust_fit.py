"""Robust hand-eye estimation: outlier views found by RANSAC (MSAC) or LMedS over view subsets.

Noise model. For a hand-eye transform X, each view i closes the chain ``Y_i = H_i @ X @ C_i``
(``H_i`` the hand pose, ``C_i = T_cam_target[i]``) on an estimate of the constant transform Y.
For an inlier view, the rotation deviation ``r_i`` (radians) and the translation deviation ``d_i``
(metres) of ``Y_i`` from Y are modelled as 3-D isotropic Gaussian errors of unknown scales
``sigma_r``, ``sigma_t``, so that ``e_i = (r_i / sigma_r)^2 + (d_i / sigma_t)^2`` follows a
chi-square law with 6 degrees of freedom. A view is an outlier when ``e_i`` exceeds the
``1 - alpha`` quantile of that law (alpha = :data:`OUTLIER_ALPHA`): under the model, a fraction
alpha of good views is rejected, whatever the data set's noise level. The scales are estimated
robustly: the norm of a 3-D Gaussian error has median ``1.5382 sigma``.

Algorithm.
1. Hypotheses: :data:`N_HYPOTHESES` random subsets of three views whose hand motions rotate about
   two clearly non-parallel axes (the middle axis-scatter eigenvalue at least
   :data:`MIN_HYPOTHESIS_SPREAD`), solved in one call of :func:`handeye.solvers.solve_batch`
   (Park); Y of a hypothesis is the mean of its three views' estimates.
2. Scales: each hypothesis's median residuals over all views; the smallest medians set the
   relative weight of rotation and translation, and the least-median hypothesis (LMedS) fixes
   the absolute scale (with Rousseeuw's small-sample factor ``1 + 5 / (n - 3)``).
3. Choice: ``"ransac"`` minimises the MSAC score ``sum_i min(e_i, tau^2)``; ``"lmeds"`` keeps the
   least-median hypothesis.
4. Local optimisation: the chosen closed form on the current inliers, the scales re-estimated
   from the inliers' residuals, the inliers re-selected, until the set repeats.
5. Planar-ambiguity flips: when the second IPPE solution of each view is given, every residual
   is taken with whichever of the two board poses agrees better with the hypothesis, and the
   final fit uses the chosen poses.

Deterministic per seed: the only randomness is the subset draw from ``np.random.default_rng``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray
from scipy.stats import chi2

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import pose_distance
from handeye.geometry.so3 import project_to_so3
from handeye.setup import Setup
from handeye.solvers.batch import solvable_sets, solve_batch, stacked_motions

ROBUST_MODES = ("none", "ransac", "lmeds")
#: Fraction of good views the outlier test rejects under the noise model.
OUTLIER_ALPHA = 1e-3
#: Degrees of freedom of a view's scaled residual (3 rotation + 3 translation).
RESIDUAL_DOF = 6
#: Median of the norm of a 3-D standard Gaussian vector: sqrt(chi2.ppf(0.5, 3)).
MEDIAN_NORM_3D = float(np.sqrt(chi2.ppf(0.5, 3)))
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
    sigma_rot_deg, sigma_trans_mm : float
        The noise scales estimated from the inliers (degrees, millimetres).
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
    sigma_rot_deg: float
    sigma_trans_mm: float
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
            f"{self.sigma_rot_deg:.3g} deg, {self.sigma_trans_mm:.3g} mm)"
        )
        flips = f"; {int(self.flipped.sum())} board pose(s) flipped" if self.flipped.any() else ""
        return head + flips + ("; outliers: " + "; ".join(parts) if parts else "")


def outlier_threshold(alpha: float = OUTLIER_ALPHA) -> float:
    """tau^2: the (1 - alpha) quantile of chi-square with :data:`RESIDUAL_DOF` degrees."""
    return float(chi2.ppf(1.0 - alpha, RESIDUAL_DOF))


def _mean_pose(T: NDArray[np.float64]) -> NDArray[np.float64]:
    """Chordal mean (..., 4, 4) of poses (..., K, 4, 4) along axis -3."""
    out = np.zeros(T.shape[:-3] + (4, 4))
    out[..., :3, :3] = project_to_so3(T[..., :3, :3].sum(axis=-3))
    out[..., :3, 3] = T[..., :3, 3].mean(axis=-2)
    out[..., 3, 3] = 1.0
    return out


def _deviations(
    H: NDArray[np.float64], X: NDArray[np.float64], C: NDArray[np.float64], Y: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotation (rad) and translation (m) deviations (..., N) of ``H_i X C_i`` from Y, for
    X, Y of shape (..., 4, 4) and views H, C (N, 4, 4)."""
    Yv = H @ X[..., None, :, :] @ C
    r, d = pose_distance(Yv, Y[..., None, :, :])
    return r, d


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
        ok = np.asarray(np.isfinite(C_alt).all(axis=(1, 2)), dtype=bool)
        Ca = np.where(ok[:, None, None], C_alt, C)
        r2, d2 = _deviations(H, X, Ca, Y)
        e2 = _scores(r2, d2, *w)
        flip = np.logical_and(ok, e2 < e)
        r, d, e = np.where(flip, r2, r), np.where(flip, d2, d), np.where(flip, e2, e)
    return r, d, e, flip


def robust_views(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    setup: Setup,
    fit: SubsetFit,
    mode: str = "ransac",
    seed: int | np.random.Generator = 0,
    T_cam_target_alt: NDArray[np.float64] | None = None,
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
    Yh = _mean_pose(H[subsets] @ Xh[:, None] @ C[subsets])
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
    c2 = float(med[h_lmeds]) / chi2.ppf(0.5, RESIDUAL_DOF) * (1.0 + 5.0 / (n - SUBSET_SIZE)) ** 2
    w = (w[0] * np.sqrt(c2), w[1] * np.sqrt(c2))
    tau2 = outlier_threshold()
    if mode == "ransac":
        h = int(np.argmin(np.minimum(e / c2, tau2).sum(axis=1)))
    else:
        h = h_lmeds
    X, Y = Xh[h], Yh[h]
    inl: NDArray[np.bool_] = np.zeros(n, dtype=bool)
    for _ in range(MAX_ROUNDS):
        r, d, e, flip = _best_of_pair(H, X, C, T_cam_target_alt, Y, w)
        new = e <= tau2
        if new.sum() < SUBSET_SIZE or np.array_equal(new, inl):
            break
        inl = new
        Cb = C if T_cam_target_alt is None else np.where(flip[:, None, None], T_cam_target_alt, C)
        idx = np.flatnonzero(inl)
        X = fit(idx, Cb[idx])
        Y = _mean_pose(H[idx] @ X @ Cb[idx])
        r, d, _, _ = _best_of_pair(H, X, C, T_cam_target_alt, Y, w)
        k = inl.sum()
        dof = np.sqrt(k / max(k - 2, 1))  # X and Y take 12 of the 6k residual components
        w = (
            max(float(np.median(r[inl])) / MEDIAN_NORM_3D * dof, 1e-12),
            max(float(np.median(d[inl])) / MEDIAN_NORM_3D * dof, 1e-12),
        )
    report = RobustReport(
        mode=mode,
        inliers=inl,
        score=e,
        threshold=tau2,
        sigma_rot_deg=float(np.degrees(w[0])),
        sigma_trans_mm=1e3 * w[1],
        rot_dev_deg=np.degrees(r),
        trans_dev_mm=1e3 * d,
        flipped=flip & inl,
        n_hypotheses=len(subsets),
    )
    return X, report
