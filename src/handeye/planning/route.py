"""A capture order that keeps the robot's joint-space travel short.

The travel between two views is the Euclidean norm of their joint-angle difference (radians);
the order is an open path (the robot need not return), found by nearest neighbour from every
start (or from the view nearest a given home configuration) and improved by 2-opt moves (reverse
a stretch of the path whenever that shortens it) until none does. For the plan sizes of a
calibration (up to a few dozen views) this is exact or within a few per cent of the shortest.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError

__all__ = ["Route", "joint_travel", "short_route"]


def joint_travel(q: ArrayLike) -> float:
    """Sum of the joint-space steps ``|q[i+1] - q[i]|`` of a path (N, n) of joint angles, rad."""
    qa = np.asarray(q, float)
    return float(np.linalg.norm(np.diff(qa, axis=0), axis=1).sum()) if len(qa) > 1 else 0.0


@dataclass(frozen=True, eq=False)
class Route:
    """A visiting order.

    Attributes
    ----------
    order : ndarray of int, shape (N,)
        Indices of the views in visiting order.
    travel_rad : float
        Joint-space travel along it (without the move from home), radians.
    initial_travel_rad : float
        The travel of the views in their given order, radians, for comparison.
    """

    order: NDArray[np.int64]
    travel_rad: float
    initial_travel_rad: float


def _nearest_neighbour(D: NDArray, start: int) -> list[int]:
    n = len(D)
    path, free = [start], np.ones(n, dtype=bool)
    free[start] = False
    for _ in range(n - 1):
        d = np.where(free, D[path[-1]], np.inf)
        j = int(np.argmin(d))
        path.append(j)
        free[j] = False
    return path


def _length(D: NDArray, path: list[int]) -> float:
    return float(sum(D[a, b] for a, b in zip(path[:-1], path[1:], strict=True)))


def _two_opt(D: NDArray, path: list[int], fixed_start: bool) -> list[int]:
    """2-opt on an open path: reverse path[i..j] when that shortens it."""
    n = len(path)
    improved = True
    while improved:
        improved = False
        for i in range(1 if fixed_start else 0, n - 1):
            for j in range(i + 1, n):
                a = D[path[i - 1], path[i]] if i > 0 else 0.0
                b = D[path[j], path[j + 1]] if j < n - 1 else 0.0
                a2 = D[path[i - 1], path[j]] if i > 0 else 0.0
                b2 = D[path[i], path[j + 1]] if j < n - 1 else 0.0
                if a2 + b2 < a + b - 1e-12:
                    path[i : j + 1] = path[i : j + 1][::-1]
                    improved = True
    return path


def short_route(q: ArrayLike, q_home: ArrayLike | None = None) -> Route:
    """A short visiting order of the joint configurations ``q`` (N, n), radians.

    With ``q_home``, the path starts at the view nearest it; without, at whichever start gives
    the shortest path.
    """
    qa = np.asarray(q, float)
    if qa.ndim != 2 or not np.all(np.isfinite(qa)):
        raise InvalidArgumentError(
            f"q: expected finite joint angles of shape (N, n), got shape {qa.shape}"
        )
    n = len(qa)
    initial = joint_travel(qa)
    if n <= 2:
        return Route(np.arange(n, dtype=np.int64), initial, initial)
    D = np.linalg.norm(qa[:, None, :] - qa[None, :, :], axis=2)
    if q_home is not None:
        starts = [int(np.argmin(np.linalg.norm(qa - np.asarray(q_home, float), axis=1)))]
    else:
        starts = list(range(n))
    best: list[int] | None = None
    for s in starts:
        path = _two_opt(D, _nearest_neighbour(D, s), fixed_start=q_home is not None)
        if best is None or _length(D, path) < _length(D, best):
            best = path
    assert best is not None
    order = np.array(best, dtype=np.int64)
    return Route(order, joint_travel(qa[order]), initial)
