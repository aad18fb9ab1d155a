"""Robust outlier thresholds over a set of values: view rejection (vision) and the pixel test of
the pipeline's view flags."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from handeye.stats import MAD_TO_SIGMA, chi2_cdf, chi2_ppf, median_norm


@dataclass(frozen=True)
class RobustThreshold:
    """``threshold = max(floor, ratio * median, median + k * 1.4826 * MAD)`` over some values.

    Attributes
    ----------
    median, mad, threshold : float
        In the unit of the values.
    k, floor, ratio : float
        The rule's parameters, for messages.
    """

    median: float
    mad: float
    threshold: float
    k: float
    floor: float
    ratio: float

    def describe(self, unit: str) -> str:
        """The rule with its numbers, e.g. for a rejection reason."""
        parts = [f"median {self.median:.3g} {unit} + {self.k:g} * 1.4826 * MAD {self.mad:.3g}"]
        if self.ratio:
            parts.append(f"{self.ratio:g} x median")
        if self.floor:
            parts.append(f"floor {self.floor:g} {unit}")
        return "max of " + ", ".join(parts) if len(parts) > 1 else parts[0]


def robust_threshold(
    values: ArrayLike, k: float = 3.0, floor: float = 0.0, ratio: float = 0.0
) -> RobustThreshold:
    """The outlier threshold of ``values`` (see :class:`RobustThreshold`)."""
    v = np.asarray(values, dtype=float)
    med = float(np.median(v))
    mad = float(np.median(np.abs(v - med)))
    thr = max(floor, ratio * med, med + k * MAD_TO_SIGMA * mad)
    return RobustThreshold(med, mad, thr, k, floor, ratio)


@dataclass(frozen=True)
class NormThreshold:
    """Outlier limit for values that are norms of a ``dof``-dimensional isotropic Gaussian error.

    Noise model: ``x_i = sigma |g_i|`` with ``g_i`` standard Gaussian in ``dof`` dimensions, so
    that ``(x_i / sigma)^2`` is chi-square with ``dof`` degrees of freedom. ``sigma`` is estimated
    robustly from the median (``median |g| = sqrt(chi2.ppf(0.5, dof))``), and the limit is
    ``sigma * sqrt(chi2.ppf(1 - alpha, dof))``: a good value exceeds it with probability alpha.

    Attributes
    ----------
    sigma, threshold : float
        In the unit of the values.
    alpha : float
        The false-alarm probability per value under the model.
    dof : int
    """

    sigma: float
    threshold: float
    alpha: float
    dof: int

    def describe(self, unit: str) -> str:
        """The limit with its noise scale, e.g. for a flag's reason."""
        return (
            f"limit {self.threshold:.3g} {unit} = {self.threshold / self.sigma:.3g} robust "
            f"sigma ({self.sigma:.3g} {unit}, false-alarm rate {self.alpha:.2g})"
            if self.sigma > 0
            else f"limit {self.threshold:.3g} {unit}"
        )


def norm_threshold(values: ArrayLike, alpha: float, dof: int = 3) -> NormThreshold:
    """The :class:`NormThreshold` of ``values`` (norms of ``dof``-D errors, ``dof`` in 1..3).

    sigma starts from the median and is then re-estimated from the mean square of the values
    below the first limit (corrected for the truncation: ``E[chi2_d | chi2_d < q] = d
    P(chi2_{d+2} < q) / P(chi2_d < q)``), which uses every good value instead of the middle one
    and so halves the scale's sampling error on 10 to 20 views.
    """
    v = np.asarray(values, dtype=float)
    q = chi2_ppf(1.0 - alpha, dof)
    sigma = float(np.median(v)) / median_norm(dof)
    if sigma > 0:
        kept = v[v <= sigma * np.sqrt(q)]
        ratio = float(chi2_cdf(q, dof + 2) / chi2_cdf(q, dof))
        sigma = float(np.sqrt(np.mean(kept**2) / (dof * ratio)))
    return NormThreshold(sigma, sigma * float(np.sqrt(q)), alpha, dof)
