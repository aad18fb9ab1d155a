"""Optimal experimental design: the views whose summed Fisher information of (X, Y) makes the
predicted covariance of X smallest, by greedy selection and exchange passes.

The information of a set of views is the sum of their 12 x 12 matrices
(:func:`handeye.refine.view_information`), so every criterion here is invariant to the order of
the views. The predicted covariance of X, ``[omega_X (rad), dt_X (m)]``, is the upper-left 6 x 6
block of the sum's inverse. Its size is scored by one of:

* ``"A"``: ``L**2 trace(cov_omega) + trace(cov_dt)``, the expected squared error of X with the
  rotation error converted to metres at the lever length ``L`` (m; the planner uses the mean
  camera-board distance, where a rotation error of X displaces the predicted board by about
  ``L`` times the angle);
* ``"D"``: ``log det cov_X`` (the volume of the confidence ellipsoid; independent of units);
* ``"E"``: the largest eigenvalue of ``W cov_X W``, ``W = diag(L, L, L, 1, 1, 1)`` (the worst
  direction).

Greedy selection adds, one at a time, the candidate that most lowers the criterion (a small
ridge, 1e-6 of each parameter's mean per-view information, makes the first few sums invertible);
exchange passes then swap a chosen view for an unchosen one whenever that lowers the criterion
(without the ridge), until no swap does: the result is never worse than the greedy one.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError

__all__ = ["CRITERIA", "Selection", "criterion", "greedy_exchange", "x_covariance"]

CRITERIA = ("A", "D", "E")


def _check_criterion(kind: str) -> str:
    k = str(kind).upper()
    if k not in CRITERIA:
        raise InvalidArgumentError(f"criterion: expected one of A, D, E, got {kind!r}")
    return k


def x_covariance(info: ArrayLike) -> NDArray[np.float64]:
    """Predicted covariance (..., 6, 6) of ``[omega_X (rad), dt_X (m)]`` from summed
    information matrices (..., 12, 12); infinite where the sum is singular."""
    S = np.asarray(info, float)
    out = np.full(S.shape[:-2] + (6, 6), np.inf)
    flat_S = S.reshape(-1, 12, 12)
    flat_out = out.reshape(-1, 6, 6)
    for i, M in enumerate(flat_S):
        try:
            # Scale to unit diagonal: rad and m differ by orders of magnitude in the raw matrix.
            d = 1.0 / np.sqrt(np.clip(np.diag(M), 1e-300, None))
            inv = np.linalg.inv(M * d[:, None] * d[None, :]) * d[:, None] * d[None, :]
        except np.linalg.LinAlgError:
            continue
        flat_out[i] = 0.5 * (inv[:6, :6] + inv[:6, :6].T)
    return out


def _score(cov: NDArray, kind: str, lever_m: float) -> NDArray[np.float64]:
    """The criterion of covariances (..., 6, 6)."""
    w = np.array([lever_m] * 3 + [1.0] * 3)
    C = cov * w[:, None] * w[None, :]
    finite = np.all(np.isfinite(C), axis=(-1, -2))
    Cs = np.where(finite[..., None, None], C, np.eye(6))
    if kind == "A":
        s = np.trace(Cs, axis1=-2, axis2=-1)
    elif kind == "D":
        sign, logdet = np.linalg.slogdet(np.where(finite[..., None, None], cov, np.eye(6)))
        s = np.where(sign > 0, logdet, np.inf)
    else:
        s = np.linalg.eigvalsh(Cs)[..., -1]
    return np.where(finite, s, np.inf)


def criterion(info: ArrayLike, kind: str = "A", lever_m: float = 0.4) -> float:
    """The design criterion (module docstring) of one summed information matrix (12, 12):
    ``"A"`` in m², ``"D"`` dimensionless (log of m^6 rad^6), ``"E"`` in m²."""
    k = _check_criterion(kind)
    return float(_score(x_covariance(np.asarray(info, float)[None])[0], k, lever_m))


def _batch_scores(S: NDArray, kind: str, lever_m: float) -> NDArray[np.float64]:
    """Criterion of many summed information matrices (m, 12, 12), vectorised."""
    d = 1.0 / np.sqrt(np.clip(np.einsum("mii->mi", S), 1e-300, None))
    Sn = S * d[:, :, None] * d[:, None, :]
    scores = np.full(len(S), np.inf)
    try:
        inv = np.linalg.inv(Sn)
    except np.linalg.LinAlgError:
        # Some sum is singular: score one by one, the singular ones stay infinite.
        return np.array([_score(x_covariance(M[None])[0], kind, lever_m) for M in S])
    inv = inv * d[:, :, None] * d[:, None, :]
    cov = 0.5 * (inv[:, :6, :6] + np.swapaxes(inv[:, :6, :6], 1, 2))
    ok = np.all(np.isfinite(cov), axis=(1, 2))
    scores[ok] = _score(cov[ok], kind, lever_m)
    return scores


@dataclass(frozen=True, eq=False)
class Selection:
    """The chosen views and their criterion.

    Attributes
    ----------
    indices : ndarray of int, shape (n,)
        Chosen rows of the candidate information, in the order chosen (the criterion does not
        depend on it).
    value : float
        The criterion of the chosen views (after the exchange passes).
    greedy_value : float
        The criterion after greedy selection, before the exchange passes.
    greedy_indices : ndarray of int, shape (n,)
        The greedy choice.
    swaps : int
        Exchanges made.
    criterion : str
    """

    indices: NDArray[np.int64]
    value: float
    greedy_value: float
    greedy_indices: NDArray[np.int64]
    swaps: int
    criterion: str


def greedy_exchange(
    info: ArrayLike,
    n: int,
    kind: str = "A",
    *,
    lever_m: float = 0.4,
    base: ArrayLike | None = None,
    max_passes: int = 20,
) -> Selection:
    """Choose ``n`` of the candidate views (their information (P, 12, 12)) minimising the
    criterion of ``base + sum``, by greedy selection then exchange passes (module docstring).

    Parameters
    ----------
    info : array_like, shape (P, 12, 12)
        Per-candidate information (:func:`handeye.refine.view_information`).
    n : int
        Views to choose, 1 <= n <= P.
    kind : {"A", "D", "E"}
    lever_m : float
        Lever length of the A and E criteria, metres.
    base : array_like, shape (12, 12), optional
        Information already collected (views captured so far); default none.
    max_passes : int
        Most exchange passes (0: greedy only).

    Returns
    -------
    Selection
    """
    k = _check_criterion(kind)
    I = np.asarray(info, float)
    P = len(I)
    if int(n) != n or not (1 <= n <= P):
        raise InvalidArgumentError(f"n: expected 1 <= n <= {P} (the candidates), got {n!r}")
    S0 = np.zeros((12, 12)) if base is None else np.asarray(base, float)
    ridge = np.diag(1e-6 * np.clip(np.einsum("pii->i", I) / P, 1e-300, None))
    chosen: list[int] = []
    S = S0.copy()
    free = np.ones(P, dtype=bool)
    for _ in range(int(n)):
        idx = np.flatnonzero(free)
        scores = _batch_scores(S[None] + ridge + I[idx], k, lever_m)
        j = int(idx[int(np.argmin(scores))])
        chosen.append(j)
        free[j] = False
        S = S + I[j]
    greedy = np.array(chosen, dtype=np.int64)
    value = greedy_value = float(_batch_scores(S[None], k, lever_m)[0])
    swaps = 0
    for _ in range(max_passes):
        improved = False
        for p in range(len(chosen)):
            idx = np.flatnonzero(free)
            if len(idx) == 0:
                break
            S_minus = S - I[chosen[p]]
            scores = _batch_scores(S_minus[None] + I[idx], k, lever_m)
            b = int(np.argmin(scores))
            # A swap must lower the criterion by more than rounding.
            if scores[b] < value - 1e-9 * abs(value):
                free[chosen[p]] = True
                chosen[p] = int(idx[b])
                free[chosen[p]] = False
                S = S_minus + I[chosen[p]]
                value = float(scores[b])
                swaps += 1
                improved = True
        if not improved:
            break
    return Selection(np.array(chosen, dtype=np.int64), value, greedy_value, greedy, swaps, k)
