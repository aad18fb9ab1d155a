"""The statistics every test and bound of the package shares: each constant and quantile once.

Robust scales (the MAD of Gaussian errors as a standard deviation), chi-square laws (quantiles,
distribution and density, for the whitened residuals of views and the outlier and flag limits),
the median norm of a Gaussian vector, and the quantile of the norm of a correlated 3-D Gaussian
error (X's 95 % bounds). Written with :mod:`scipy.special` alone, which ``scipy.stats`` wraps
the same way (``chi2.ppf(p, k) = 2 gammaincinv(k / 2, p)``, equal bit for bit): importing
``scipy.stats`` costs about 0.7 s, more than a pose-only calibration.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import (
    fdtrc,
    fdtri,
    gammainc,
    gammaincc,
    gammaincinv,
    gammaln,
    stdtr,
    stdtrit,
    xlogy,
)

__all__ = [
    "MAD_TO_SIGMA",
    "chi2_cdf",
    "chi2_pdf",
    "chi2_ppf",
    "chi2_sf",
    "holm",
    "holm_levels",
    "hotelling_factor",
    "hotelling_sf",
    "median_norm",
    "norm_quantile",
    "paired_t_p",
    "t_ppf",
]

#: The median absolute deviation of a zero-mean Gaussian -> its standard deviation,
#: ``1 / Phi^-1(3/4)``.
MAD_TO_SIGMA = 1.482602218505602


def chi2_ppf(p: float, dof: float) -> float:
    """The ``p`` quantile of the chi-square law with ``dof`` degrees of freedom."""
    return float(2.0 * gammaincinv(dof / 2.0, p))


def t_ppf(p: float, dof: float) -> float:
    """The ``p`` quantile of Student's t law with ``dof`` degrees of freedom."""
    return float(stdtrit(dof, p))


def chi2_cdf(x: ArrayLike, dof: float) -> NDArray[np.float64]:
    """``P(chi2_dof <= x)``, elementwise (the regularised lower incomplete gamma)."""
    out: NDArray[np.float64] = gammainc(dof / 2.0, np.asarray(x, dtype=float) / 2.0)
    return out


def chi2_sf(x: ArrayLike, dof: float) -> NDArray[np.float64]:
    """``P(chi2_dof > x)``, elementwise (the regularised upper incomplete gamma)."""
    out: NDArray[np.float64] = gammaincc(dof / 2.0, np.asarray(x, dtype=float) / 2.0)
    return out


def chi2_pdf(x: ArrayLike, dof: float) -> NDArray[np.float64]:
    """The chi-square density with ``dof`` degrees of freedom at ``x``, elementwise."""
    x = np.asarray(x, dtype=float)
    log = xlogy(dof / 2.0 - 1, x) - x / 2.0 - gammaln(dof / 2.0) - (np.log(2) * dof) / 2.0
    out: NDArray[np.float64] = np.exp(log)
    return out


def hotelling_factor(dof: float, p: int = 3, q: float = 0.95) -> float:
    """How much a covariance estimated with ``dof`` degrees of freedom must be scaled for its
    ``q`` region of a ``p``-dimensional error to hold with probability ``q``: Hotelling's
    ``dof p / (dof - p + 1) F_{p, dof - p + 1}(q)`` over the known covariance's ``chi2_p(q)``
    (inf when ``dof < p``)."""
    if dof < p:
        return float("inf")
    f = float(fdtri(p, dof - p + 1, q))
    return dof * p / (dof - p + 1) * f / chi2_ppf(q, p)


def hotelling_sf(t2: float, dof: float, p: int = 3) -> float:
    """P-value of Hotelling's ``T^2 = d^T S^-1 d`` for a ``p``-dimensional zero-mean Gaussian
    ``d`` whose covariance ``S`` was estimated with ``dof`` degrees of freedom:
    ``T^2 (dof - p + 1) / (p dof)`` is ``F_{p, dof - p + 1}`` (1 when ``dof < p``)."""
    if dof < p:
        return 1.0
    return float(fdtrc(p, dof - p + 1, t2 * (dof - p + 1) / (p * dof)))


def median_norm(dof: int) -> float:
    """The median of the norm of a ``dof``-dimensional standard Gaussian vector,
    ``sqrt(chi2_ppf(0.5, dof))``."""
    return float(np.sqrt(chi2_ppf(0.5, dof)))


@lru_cache(maxsize=1)
def _unit_normals() -> NDArray[np.float64]:
    """A fixed set of standard normal 3-vectors (a deterministic quadrature for norm quantiles)."""
    return np.random.default_rng(20061014).standard_normal((40000, 3))


def norm_quantile(cov3: NDArray[np.float64], q: float = 0.95) -> float:
    """The ``q`` quantile of ``|e|`` for ``e ~ N(0, cov3)`` (3 x 3), in cov3's unit.

    The law of ``|e|`` is a weighted sum of chi-square terms (the eigenvalues of cov3 as
    weights), whose quantile has no closed form: it is taken over a fixed sample of 40,000
    Gaussian vectors (at 95 %: 2.806 against the exact 2.795 for an isotropic cov3, 1.963
    against 1.960 for one axis, 2.443 against 2.448 for two: within 0.4 %).
    """
    w = np.clip(np.linalg.eigvalsh(0.5 * (cov3 + cov3.T)), 0.0, None)
    r = np.sqrt((_unit_normals() ** 2) @ w)
    return float(np.quantile(r, q))


def holm(p: ArrayLike, alpha: float) -> NDArray[np.bool_]:
    """Holm's step-down test of several hypotheses at the family-wise rate ``alpha``: which of
    the p-values ``p`` are rejected (sorted ascending, the k-th smallest against
    ``alpha / (m - k)``, k from 0, stopping at the first that is not below its level)."""
    p = np.asarray(p, dtype=float)
    m = len(p)
    order = np.argsort(p, kind="stable")
    levels = alpha / (m - np.arange(m))
    passed = p[order] <= levels
    k = m if passed.all() else int(np.argmin(passed))
    out = np.zeros(m, dtype=bool)
    out[order[:k]] = True
    return out


def holm_levels(p: ArrayLike, alpha: float) -> NDArray[np.float64]:
    """Each hypothesis's level in Holm's test: ``alpha / (m - rank)`` for its rank among the
    p-values (0 for the smallest)."""
    p = np.asarray(p, dtype=float)
    m = len(p)
    rank = np.empty(m, dtype=int)
    rank[np.argsort(p, kind="stable")] = np.arange(m)
    out: NDArray[np.float64] = alpha / (m - rank)
    return out


def paired_t_p(d: ArrayLike) -> float:
    """One-sided p-value of ``mean(d) > 0`` by the paired t-test on the differences ``d``
    (Student's t with ``n - 1`` degrees of freedom); 1 with fewer than 2 differences or none
    that vary."""
    d = np.asarray(d, dtype=float)
    n = len(d)
    if n < 2:
        return 1.0
    sd = float(np.std(d, ddof=1))
    if sd == 0.0:
        return 0.0 if float(np.mean(d)) > 0 else 1.0
    t = float(np.mean(d)) / (sd / np.sqrt(n))
    return float(1.0 - stdtr(n - 1, t))
