"""Poses of a time-stamped stream at other times: the interpolation every stream reader uses
(ETH pose streams, the links of a bag's tf tree, the clock-offset estimator)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from handeye.errors import DatasetError
from handeye.geometry.se3 import interpolate

__all__ = ["interpolate_pose_stream"]


def interpolate_pose_stream(t: ArrayLike, T: ArrayLike, t_query: ArrayLike) -> np.ndarray:
    """Poses of a stream at query times: slerp for the rotation, linear for the translation.

    Parameters
    ----------
    t : array_like, shape (N,)
        Sample times, seconds, strictly increasing, N >= 2.
    T : array_like, shape (N, 4, 4)
        Sampled poses ``T_a_b`` (any frames), metres.
    t_query : array_like, shape (M,)
        Query times, seconds, each within ``[t[0], t[-1]]``.

    Returns
    -------
    ndarray, shape (M, 4, 4)
        The interpolated poses ``T_a_b``.

    Raises
    ------
    DatasetError
        Fewer than two samples, sample times not strictly increasing, or a query time outside
        the sampled span (no extrapolation).
    """
    t = np.asarray(t, dtype=float)
    T = np.asarray(T, dtype=float)
    tq = np.atleast_1d(np.asarray(t_query, dtype=float))
    if len(t) < 2:
        raise DatasetError(f"pose stream: need at least 2 samples to interpolate, got {len(t)}")
    steps = np.diff(t)
    if not np.all(steps > 0):
        i = int(np.argmax(~(steps > 0)))
        raise DatasetError(
            f"pose stream: times must be strictly increasing, got t[{i}] = {float(t[i])!r} s "
            f"and t[{i + 1}] = {float(t[i + 1])!r} s"
        )
    outside = (tq < t[0]) | (tq > t[-1])
    if np.any(outside):
        i = int(np.argmax(outside))
        raise DatasetError(
            f"t_query[{i}] = {float(tq[i])!r} s is outside the stream's span "
            f"[{float(t[0])!r}, {float(t[-1])!r}] s: refusing to extrapolate"
        )
    # Interval k = [t[k], t[k+1]] holding each query; the last sample closes the last interval.
    k = np.clip(np.searchsorted(t, tq, side="right") - 1, 0, len(t) - 2)
    s = (tq - t[k]) / (t[k + 1] - t[k])
    return interpolate(T[k], T[k + 1], s)
