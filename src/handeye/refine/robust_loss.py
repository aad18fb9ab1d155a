"""Robust losses for the least-squares refiners: Cauchy or Huber, with the scale estimated.

Noise model. The inlier residual components (pixels, or radians and metres) are Gaussian with
one unknown standard deviation ``sigma`` per group; a bad view (a wrong robot pose, a flipped or
misdetected board) gives components far outside that law. An M-estimator replaces the squared
residual ``u^2`` of each standardised component ``u = r / sigma`` by ``rho(u)``:

``"huber"``
    ``rho(u) = u^2`` for ``|u| <= k``, ``2 k |u| - k^2`` beyond (a bounded influence).
``"cauchy"``
    ``rho(u) = c^2 log(1 + (u / c)^2)`` (a redescending influence: a gross outlier's pull
    vanishes).

The tuning constants are not chosen on data: each gives an asymptotic efficiency of
:data:`GAUSSIAN_EFFICIENCY` (98 %) under Gaussian noise, i.e. on clean data the estimator's
standard deviation grows by ``1 / sqrt(0.98) - 1 = 1 %`` over least squares
(:func:`gaussian_efficiency` computes it by quadrature; Huber's 1.345 and Cauchy's 2.385 are the
classic 95 % constants).

Scale. ``sigma`` is estimated from the residuals themselves: the normalised median absolute
residual ``1.4826 median |r|`` (residuals centre on zero at a least-squares fit), times the
finite-sample factor ``sqrt(m / (m - p))`` of ``m`` residuals fitted with ``p`` unknowns. It is
taken at the start, the robust problem solved with it, and re-estimated at the solution until it
changes by less than :data:`SCALE_TOL` (a contaminated start gives a large first scale, which
shrinks as the fit moves to the inliers).

References
----------
P. J. Huber, "Robust estimation of a location parameter", Ann. Math. Statist. 35, 1964.
P. W. Holland and R. E. Welsch, "Robust regression using iteratively reweighted
least-squares", Commun. Statist. A6, 1977 (the Cauchy constant for 95 % efficiency).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.stats import MAD_TO_SIGMA

__all__ = [
    "GAUSSIAN_EFFICIENCY",
    "ROBUST_LOSSES",
    "TUNING",
    "RobustScale",
    "check_loss",
    "gaussian_efficiency",
    "irls_weights",
    "residual_scale",
]

#: The refiners' losses: plain least squares and the two M-estimators.
ROBUST_LOSSES = ("linear", "huber", "cauchy")
#: Asymptotic efficiency under Gaussian noise that the tuning constants give.
GAUSSIAN_EFFICIENCY = 0.98
#: Tuning constants (multiples of sigma) for :data:`GAUSSIAN_EFFICIENCY`.
TUNING = {"huber": 1.7459238733796212, "cauchy": 3.3961741159833108}
#: Relative change of the scale at which its re-estimation stops.
SCALE_TOL = 1e-2
#: Most rounds of scale re-estimation.
MAX_SCALE_ROUNDS = 40


def check_loss(loss: str) -> None:
    """Raise :class:`InvalidArgumentError` unless ``loss`` is one of :data:`ROBUST_LOSSES`."""
    if loss not in ROBUST_LOSSES:
        raise InvalidArgumentError(f"loss: expected one of {ROBUST_LOSSES}, got {loss!r}")


def residual_scale(r: ArrayLike, n_params: int = 0) -> float:
    """Robust standard deviation of zero-centred residual components (their unit).

    ``1.4826 * median |r| * sqrt(m / (m - p))`` for ``m`` components and ``p = n_params``
    fitted unknowns (the factor undoes the shrinkage of residuals at a least-squares fit).
    """
    a = np.abs(np.asarray(r, dtype=float).ravel())
    m = a.size
    dof = m / max(m - n_params, 1)
    return float(MAD_TO_SIGMA * np.median(a) * np.sqrt(dof))


def irls_weights(u: ArrayLike, loss: str) -> NDArray[np.float64]:
    """Iteratively-reweighted least-squares weights ``psi(u) / u`` of standardised residuals.

    ``u`` are residuals divided by their scale (dimensionless); the weights multiply the
    squared residuals (their square roots the residuals). 1 everywhere for ``"linear"``.
    """
    a = np.abs(np.asarray(u, dtype=float))
    if loss == "linear":
        return np.ones_like(a)
    c = TUNING[loss]
    if loss == "huber":
        return np.asarray(c / np.maximum(a, c), dtype=float)
    return np.asarray(1.0 / (1.0 + (a / c) ** 2), dtype=float)


def gaussian_efficiency(loss: str, c: float | None = None) -> float:
    """Asymptotic efficiency of the M-estimator ``loss`` (tuning ``c``, default
    :data:`TUNING`) relative to least squares under standard Gaussian residuals:
    ``E[psi']^2 / E[psi^2]``, by quadrature."""
    from scipy import integrate

    check_loss(loss)
    if loss == "linear":
        return 1.0
    k = TUNING[loss] if c is None else float(c)

    def phi(x: float) -> float:
        return float(np.exp(-0.5 * x * x) / np.sqrt(2.0 * np.pi))

    if loss == "huber":
        d_psi = integrate.quad(phi, -k, k)[0]
        psi2 = (
            integrate.quad(lambda x: x * x * phi(x), -k, k)[0]
            + 2 * k * k * (integrate.quad(phi, k, np.inf)[0])
        )
    else:
        d_psi = integrate.quad(
            lambda x: (1 - (x / k) ** 2) / (1 + (x / k) ** 2) ** 2 * phi(x), -np.inf, np.inf
        )[0]
        psi2 = integrate.quad(lambda x: (x / (1 + (x / k) ** 2)) ** 2 * phi(x), -np.inf, np.inf)[0]
    return d_psi**2 / psi2


@dataclass(frozen=True)
class RobustScale:
    """The estimated scale of a robust refinement and how it was reached.

    Attributes
    ----------
    loss : str
        ``"huber"`` or ``"cauchy"``.
    sigma : float
        The final scale of the residual components (their unit: pixels, radians or metres).
    rounds : int
        Scale re-estimations run.
    converged : bool
        Whether the scale settled (relative change below :data:`SCALE_TOL`).
    downweighted : int
        Residual components whose weight at the end is below one half.
    """

    loss: str
    sigma: float
    rounds: int
    converged: bool
    downweighted: int
