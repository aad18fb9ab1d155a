"""How uncertain the hand-eye transform X is: a 6 x 6 covariance, per-axis sigmas, 95 % bounds.

Parametrisation (the same for every source of the covariance): the true X is
``make_transform(R_hat @ expm([omega]x), t_hat + dt)``, and the covariance is that of
``[omega (rad), dt (m)]``: ``omega`` a rotation vector in X's child frame (the camera), ``dt``
the translation error in X's parent frame (the flange eye-in-hand, the base eye-to-hand), so
``sqrt(diag)`` reads as the standard deviation of X's printed x, y, z (mm) and of its rotation
about the camera's axes (deg).

Two sources: the maximum-likelihood refiner's covariance (the inverse of its normal matrix,
with the noise scales it estimated), and a bootstrap over views for any method
(:func:`bootstrap_uncertainty`: resample the views with replacement, re-solve, take the
covariance of the solutions about the estimate).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.so3 import rotvec_from_matrix
from handeye.stats import chi2_ppf, hotelling_factor, norm_quantile

__all__ = [
    "PARAMETRISATION",
    "Uncertainty",
    "bootstrap_batch",
    "bounds_95",
    "bootstrap_uncertainty",
    "camera_covariance",
    "complete",
    "jackknife",
    "jackknife_scatter",
    "x_error_twist",
]

#: What ``cov_X`` is the covariance of, as ``result.json`` states it.
PARAMETRISATION = (
    "cov_X is the covariance of [omega_x, omega_y, omega_z (rad), dt_x, dt_y, dt_z (m)] with "
    "R_true = R_X expm([omega]x) (rotation vector in X's child frame) and t_true = t_X + dt "
    "(X's parent frame)"
)


def x_error_twist(X_hat: NDArray[np.float64], X: NDArray[np.float64]) -> NDArray[np.float64]:
    """``[omega (rad), dt (m)]`` (..., 6) of X (..., 4, 4) about X_hat, see PARAMETRISATION."""
    R_hat = X_hat[:3, :3]
    omega = rotvec_from_matrix(np.swapaxes(R_hat, -1, -2) @ X[..., :3, :3])
    return np.concatenate([omega, X[..., :3, 3] - X_hat[:3, 3]], axis=-1)


@dataclass(frozen=True, eq=False)
class Uncertainty:
    """The uncertainty of X.

    Attributes
    ----------
    cov_X : ndarray, shape (6, 6)
        Covariance of ``[omega (rad), dt (m)]`` (see :data:`PARAMETRISATION`).
    source : str
        ``"ml"`` (the maximum-likelihood refiner's covariance) or ``"bootstrap"``.
    n_samples : int
        Bootstrap resamples (0 for ``"ml"``).
    components : dict of str to float
        With :func:`complete`: each source's 95 % bounds (``model_rot_deg``, ``model_trans_mm``,
        ``jackknife_rot_deg``, ..., ``camera_rot_deg``, ...) and the views the jackknife stands on.
    """

    cov_X: NDArray[np.float64]
    source: str
    n_samples: int = 0
    components: dict[str, float] = field(default_factory=dict)

    @property
    def sigma_rot_deg(self) -> NDArray[np.float64]:
        """Standard deviation of the rotation about the child frame's x, y, z, degrees."""
        return np.degrees(np.sqrt(np.clip(np.diag(self.cov_X)[:3], 0.0, None)))

    @property
    def sigma_trans_mm(self) -> NDArray[np.float64]:
        """Standard deviation of X's translation x, y, z (parent frame), millimetres."""
        return 1e3 * np.sqrt(np.clip(np.diag(self.cov_X)[3:], 0.0, None))

    @property
    def rot_deg_95(self) -> float:
        """95 % bound of X's rotation error (the angle), degrees."""
        return bounds_95(self.cov_X)[0]

    @property
    def trans_mm_95(self) -> float:
        """95 % bound of X's translation error (the distance), millimetres."""
        return bounds_95(self.cov_X)[1]

    def contains(
        self, X_hat: NDArray[np.float64], X_true: NDArray[np.float64]
    ) -> tuple[bool, bool]:
        """Whether X_true's rotation and translation errors about X_hat lie within the bounds."""
        e = x_error_twist(X_hat, X_true)
        return (
            bool(np.degrees(np.linalg.norm(e[:3])) <= self.rot_deg_95),
            bool(1e3 * np.linalg.norm(e[3:]) <= self.trans_mm_95),
        )

    def to_dict(self) -> dict[str, object]:
        """The ``result.json`` block: covariance, its parametrisation, sigmas, bounds."""
        return {
            "source": self.source,
            "n_samples": self.n_samples,
            "parametrisation": PARAMETRISATION,
            "cov_X": self.cov_X.tolist(),
            "sigma_rot_deg": self.sigma_rot_deg.tolist(),
            "sigma_trans_mm": self.sigma_trans_mm.tolist(),
            "rot_deg_95": self.rot_deg_95,
            "trans_mm_95": self.trans_mm_95,
            "components": dict(self.components),
        }


#: ``solve(idx) -> X``: X (4, 4) from the views ``idx`` (int array, repeats allowed).
SubsetSolver = Callable[[NDArray[np.int64]], NDArray[np.float64]]


def bootstrap_uncertainty(
    solve: SubsetSolver,
    X_hat: NDArray[np.float64],
    n_views: int,
    rng: np.random.Generator,
    n_samples: int = 100,
    progress: Callable[[int, int], None] | None = None,
) -> Uncertainty:
    """Covariance of X by a bootstrap over views (resampling with replacement).

    Parameters
    ----------
    solve : callable
        ``solve(idx)`` returns X (4, 4), metres, from the views ``idx`` (int array of length
        ``n_views``, with repeats); it may raise a :class:`~handeye.errors.HandEyeError` on a
        degenerate resample, which is then drawn again (at most ``4 * n_samples`` draws).
    X_hat : ndarray, shape (4, 4)
        The estimate from all views (the centre of the covariance).
    n_views : int
        Number of views (at least 3).
    rng : numpy.random.Generator
    n_samples : int
        Resamples (at least 10).
    progress : callable, optional
        ``progress(i, n_samples)`` before each resample is solved (i: those solved so far).

    Returns
    -------
    Uncertainty
        ``source="bootstrap"``, the covariance of the resampled X about ``X_hat``.
    """
    from handeye.errors import HandEyeError

    _check_sizes(n_views, n_samples)
    twists: list[NDArray[np.float64]] = []
    for _ in range(4 * n_samples):
        idx = rng.integers(0, n_views, n_views)
        if len(np.unique(idx)) < 3:
            continue
        if progress is not None:
            progress(len(twists), n_samples)
        try:
            twists.append(x_error_twist(X_hat, solve(idx)))
        except HandEyeError:
            continue
        if len(twists) == n_samples:
            break
    return _from_twists(twists, n_samples)


#: ``solve_many(idx) -> X``: X (H, 4, 4) from the resamples ``idx`` (H, N), NaN where a
#: resample does not determine X.
BatchSolver = Callable[[NDArray[np.int64]], NDArray[np.float64]]


def bootstrap_batch(
    solve_many: BatchSolver,
    X_hat: NDArray[np.float64],
    n_views: int,
    rng: np.random.Generator,
    n_samples: int = 100,
) -> Uncertainty:
    """:func:`bootstrap_uncertainty` with every resample solved in one call.

    The same resamples in the same order as :func:`bootstrap_uncertainty` draws them (all
    ``4 * n_samples`` are drawn at once, so ``rng`` advances further), the first ``n_samples``
    that have 3 distinct views and a finite X kept: with a batch solver equal to the single
    solves (:func:`handeye.solvers.solve_batch`) the covariance is the same.
    """
    _check_sizes(n_views, n_samples)
    idx = rng.integers(0, n_views, (4 * n_samples, n_views))
    srt = np.sort(idx, axis=1)
    usable = idx[1 + np.count_nonzero(srt[:, 1:] != srt[:, :-1], axis=1) >= 3]
    X = solve_many(usable)
    ok = np.all(np.isfinite(X.reshape(len(X), -1)), axis=1)
    twists = list(x_error_twist(X_hat, X[ok][:n_samples]))
    return _from_twists(twists, n_samples)


def _check_sizes(n_views: int, n_samples: int) -> None:
    if n_views < 3 or n_samples < 10:
        raise InvalidArgumentError(
            f"bootstrap: needs at least 3 views and 10 samples, got {n_views} and {n_samples}"
        )


def _from_twists(twists: list[NDArray[np.float64]], n_samples: int) -> Uncertainty:
    """The bootstrap covariance of the resampled X's twists about the estimate."""
    if len(twists) < 10:
        raise InvalidArgumentError(
            f"bootstrap: only {len(twists)} of {4 * n_samples} resamples could be solved"
        )
    e = np.array(twists)
    return Uncertainty(e.T @ e / len(e), "bootstrap", len(e))


def jackknife(
    X_hat: NDArray[np.float64], X_folds: NDArray[np.float64]
) -> tuple[NDArray[np.float64], int]:
    """The jackknife covariance (6, 6) of X from its leave-one-view-out estimates ``X_folds``
    (N, 4, 4, NaN where a fold failed) and the number of folds it stands on:
    ``(n - 1) / n sum (e_i - mean e)(e_i - mean e)^T`` with ``e_i`` the twist of fold i's X
    about ``X_hat`` (:data:`PARAMETRISATION`)."""
    ok = np.isfinite(X_folds.reshape(len(X_folds), -1)).all(axis=1)
    e = x_error_twist(X_hat, X_folds[ok]) if ok.any() else np.zeros((0, 6))
    n = len(e)
    if n < 2:
        return np.full((6, 6), np.nan), n
    return jackknife_scatter(e), n


def jackknife_scatter(e: NDArray[np.float64]) -> NDArray[np.float64]:
    """The jackknife covariance ``(n - 1) / n sum (e_i - mean e)(e_i - mean e)^T`` of ``n``
    leave-one-out values ``e`` (n, k)."""
    n = len(e)
    d = e - e.mean(axis=0)
    cov: NDArray[np.float64] = (n - 1) / n * (d.T @ d)
    return cov


def bounds_95(cov: NDArray[np.float64]) -> tuple[float, float]:
    """The 95 % bounds of the rotation error angle (degrees) and the translation error distance
    (millimetres) for a (6, 6) covariance of ``[omega, dt]`` (radians, metres)."""
    return float(np.degrees(norm_quantile(cov[:3, :3]))), 1e3 * norm_quantile(cov[3:, 3:])


#: The one-sided level at which the jackknife shows the model's covariance too small.
JACKKNIFE_ALPHA = 0.05
#: Below this many leave-one-out fits the jackknife is not used.
JACKKNIFE_MIN_VIEWS = 5
#: The blocks of X's covariance: rotation, translation.
_BLOCKS = (("rotation", slice(0, 3)), ("translation", slice(3, 6)))


def complete(
    model: Uncertainty,
    X_hat: NDArray[np.float64],
    X_folds: NDArray[np.float64] | None = None,
    cov_camera: NDArray[np.float64] | None = None,
) -> Uncertainty:
    """X's uncertainty with every source the data show: the model's covariance (``model``:
    the ML refiner's or a bootstrap's), tested against the jackknife of the method's own
    leave-one-view-out estimates ``X_folds``, plus the camera model's (``cov_camera``, the
    fitted intrinsics' covariance propagated). The model error that credible methods show by
    disagreeing with this one is added by :func:`handeye.calibration.agreement.with_agreement`.

    The jackknife needs no noise model: it sees what the model leaves out (corner errors
    correlated within a view, robot errors that are not Gaussian in the flange frame, a view
    that fits worse than the others), but from few views it is itself uncertain. So it tests
    the model, per block (rotation, translation): with ``n`` folds, ``T = (n - 1) tr(M^-1 J)``
    is chi-square with ``3 (n - 1)`` degrees of freedom when the model's block ``M`` is right
    (``J`` the jackknife's); where ``T`` exceeds its ``1 -`` :data:`JACKKNIFE_ALPHA` quantile,
    the model's block is scaled by the ratio ``T / (3 (n - 1))`` the data show. A model block
    that is zero (an exact robot's, say) is replaced by the jackknife's, scaled by its
    small-sample factor (:func:`handeye.stats.hotelling_factor`). Every source's bounds, the
    factors (``model_factor_rotation``, ``model_factor_translation``) and the blocks replaced
    (``jackknife_replaces_rotation``, ...) are kept in ``components``.
    """
    cam = np.zeros((6, 6)) if cov_camera is None else cov_camera
    comp = dict(zip(("model_rot_deg", "model_trans_mm"), bounds_95(model.cov_X), strict=True))
    if cov_camera is not None:
        comp.update(zip(("camera_rot_deg", "camera_trans_mm"), bounds_95(cam), strict=True))
    J, n = (np.full((6, 6), np.nan), 0) if X_folds is None else jackknife(X_hat, X_folds)
    cov, source = model.cov_X, model.source
    if n >= JACKKNIFE_MIN_VIEWS and np.isfinite(J).all():
        comp.update(zip(("jackknife_rot_deg", "jackknife_trans_mm"), bounds_95(J), strict=True))
        comp["jackknife_views"] = float(n)
        cov, used = _tested(model.cov_X, J, n - 1, comp)
        if used:
            source = f"{model.source}+jackknife({'+'.join(used)})"
    return replace(model, cov_X=cov + cam, source=source, components=comp)


def _tested(
    M: NDArray[np.float64], J: NDArray[np.float64], dof: int, comp: dict[str, float]
) -> tuple[NDArray[np.float64], list[str]]:
    """The model's covariance with each block the jackknife shows too small scaled, or
    replaced where the model's is zero (see :func:`complete`); the factors go into ``comp``,
    the names of the blocks changed are returned."""
    scale = np.ones(6)
    out = M.copy()
    used = []
    for name, part in _BLOCKS:
        Mb, Jb = M[part, part], J[part, part]
        if np.trace(Mb) <= 1e-6 * np.trace(Jb):  # the model sees no noise here
            out[part, :] = 0.0
            out[:, part] = 0.0
            out[part, part] = hotelling_factor(dof) * Jb
            comp[f"jackknife_replaces_{name}"] = 1.0
            used.append(name)
            continue
        t = dof * float(np.trace(np.linalg.pinv(Mb) @ Jb))
        k = t / (3 * dof) if t > chi2_ppf(1.0 - JACKKNIFE_ALPHA, 3 * dof) else 1.0
        comp[f"model_factor_{name}"] = k
        if k > 1.0:
            scale[part] = np.sqrt(k)
            used.append(name)
    scaled: NDArray[np.float64] = scale[:, None] * out * scale[None, :]
    return scaled, used


def camera_covariance(
    fit_x: Callable[[NDArray[np.float64]], NDArray[np.float64]],
    T_cam_target: NDArray[np.float64],
    dC: NDArray[np.float64],
    cov_theta: NDArray[np.float64],
    X_hat: NDArray[np.float64],
) -> NDArray[np.float64]:
    """X's covariance (6, 6) from the camera model's: ``S cov_theta S^T`` with ``S = dX /
    dtheta`` by central differences of ``fit_x`` (board poses (N, 4, 4) -> X (4, 4), a closed
    form on fixed robot poses) at the poses moved along ``dC`` (N, 6, p: each view's pose twist
    per unit of each intrinsic parameter, :func:`handeye.vision.intrinsics_select.
    pose_sensitivity`), one standard deviation of each parameter either way; in
    :data:`PARAMETRISATION` about ``X_hat``."""
    from handeye.geometry.se3 import exp_se3

    sig = np.sqrt(np.clip(np.diag(cov_theta), 0.0, None))
    S = np.zeros((6, len(sig)))
    for k, h in enumerate(sig):
        if h == 0:
            continue
        plus = fit_x(T_cam_target @ exp_se3(h * dC[:, :, k]))
        minus = fit_x(T_cam_target @ exp_se3(-h * dC[:, :, k]))
        S[:, k] = (x_error_twist(X_hat, plus) - x_error_twist(X_hat, minus)) / (2 * h)
    out: NDArray[np.float64] = S @ cov_theta @ S.T
    return out
