"""Robust outlier thresholds shared by view rejection (vision) and view flagging (pipeline)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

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
