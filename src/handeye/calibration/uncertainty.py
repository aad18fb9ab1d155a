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
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.so3 import rotvec_from_matrix
from handeye.stats import norm_quantile

__all__ = [
    "PARAMETRISATION",
    "Uncertainty",
    "bootstrap_batch",
    "bootstrap_uncertainty",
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
    """

    cov_X: NDArray[np.float64]
    source: str
    n_samples: int = 0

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
        return float(np.degrees(norm_quantile(self.cov_X[:3, :3])))

    @property
    def trans_mm_95(self) -> float:
        """95 % bound of X's translation error (the distance), millimetres."""
        return 1e3 * norm_quantile(self.cov_X[3:, 3:])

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
        }


#: ``solve(idx) -> X``: X (4, 4) from the views ``idx`` (int array, repeats allowed).
SubsetSolver = Callable[[NDArray[np.int64]], NDArray[np.float64]]


def bootstrap_uncertainty(
    solve: SubsetSolver,
    X_hat: NDArray[np.float64],
    n_views: int,
    rng: np.random.Generator,
    n_samples: int = 100,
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

    Returns
    -------
    Uncertainty
        ``source="bootstrap"``, the covariance of the resampled X about ``X_hat``.
    """
    from handeye.errors import HandEyeError

    _check_sizes(n_views, n_samples)
    twists = []
    for _ in range(4 * n_samples):
        idx = rng.integers(0, n_views, n_views)
        if len(np.unique(idx)) < 3:
            continue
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
