"""Robust outlier thresholds shared by view rejection (vision) and view flagging (calibration,
pipeline)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import gammainc, gammaincinv

#: MAD -> standard deviation for Gaussian errors.
MAD_TO_SIGMA = 1.4826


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


#: Median of the norm of a d-dimensional standard Gaussian vector, d = 1, 2, 3:
#: sqrt(chi2.ppf(0.5, d)).
_MEDIAN_NORM = {1: 0.6744897501960817, 2: 1.1774100225154747, 3: 1.5381722544550522}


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
    q = float(2.0 * gammaincinv(dof / 2.0, 1.0 - alpha))  # chi2.ppf(1 - alpha, dof)
    sigma = float(np.median(v)) / _MEDIAN_NORM[dof]
    if sigma > 0:
        kept = v[v <= sigma * np.sqrt(q)]
        # P(chi2_k < q) is the regularised lower incomplete gamma P(k / 2, q / 2).
        ratio = gammainc(dof / 2.0 + 1.0, q / 2.0) / gammainc(dof / 2.0, q / 2.0)
        sigma = float(np.sqrt(np.mean(kept**2) / (dof * ratio)))
    return NormThreshold(sigma, sigma * float(np.sqrt(q)), alpha, dof)


#: Probability that a good view is flagged (all tests together), under the noise model of
#: :func:`flag_outlying`; split evenly over the tests.
SUSPECT_ALPHA = 0.005
#: Below this many views the robust scales are too uncertain to flag anything.
SUSPECT_MIN_VIEWS = 5
#: A residual scale below this (in the values' unit: mm, deg, px) is floating-point round-off
#: of exact data (metre-scale poses carry ~1e-13 mm of it), not noise to judge views against.
ROUNDOFF_SCALE = 1e-9


def flag_outlying(
    tests: Sequence[tuple[ArrayLike, str, str]], alpha: float = SUSPECT_ALPHA
) -> dict[int, list[str]]:
    """Views whose residuals stand out, by index, with one reason per failed test.

    ``tests`` holds, per test, the per-view values (N,) (norms of 3-D errors), what they are
    and their unit. Each test's values follow the noise model of :func:`norm_threshold` with
    their own scale; a view fails a test when its value exceeds the limit that a good view
    exceeds with probability ``alpha / len(tests)``. With fewer than
    :data:`SUSPECT_MIN_VIEWS` views nothing is flagged, nor in a test whose scale is round-off
    (:data:`ROUNDOFF_SCALE`, exact data). The views
    come in the order they are first flagged (test by test), their reasons in test order.
    """
    found: dict[int, list[str]] = {}
    if not tests:
        return found
    each = alpha / len(tests)
    for values, what, unit in tests:
        vals = np.asarray(values, dtype=float)
        if len(vals) < SUSPECT_MIN_VIEWS:
            return {}
        rule = norm_threshold(vals, each)
        if not rule.sigma > ROUNDOFF_SCALE:
            continue  # no spread to judge against (exact data)
        for i in np.flatnonzero(vals > rule.threshold):
            found.setdefault(int(i), []).append(
                f"{what} {vals[i]:.3g} {unit} > {rule.describe(unit)}"
            )
    return found
