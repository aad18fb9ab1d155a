"""Grey wolf optimizer, GWO (Mirjalili, Mirjalili & Lewis, "Grey Wolf Optimizer", Advances in
Engineering Software 69, 2014).

Each iteration moves every wolf with the hunting step (eq. 3.3-3.7) guided by alpha, beta and
delta, the three best positions evaluated so far; there is no greedy selection, the pack moves
whatever the new fitness. ``a`` falls linearly from 2 to 0 over the iterations the budget pays
for. The original clips out-of-box positions to the bounds (``repair="clip"``).

Decision: the reference code updates alpha/beta/delta with chained ifs that can lose the old alpha
when a better one appears; here the leaders are the true three best distinct evaluations so far.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from handeye.optimizers.base import (
    Objective,
    OptimizeResult,
    gwo_candidates,
    iterations_affordable,
    repair_bounds,
    start_run,
)


def _top3(X, f, LX, Lf):
    """Merge new evaluations into the leader archive; keep the three best."""
    allX = np.concatenate([LX, X])
    allf = np.concatenate([Lf, f])
    k = np.argsort(allf, kind="stable")[:3]
    return allX[k], allf[k]


def minimize_gwo(
    fun: Objective,
    lb: ArrayLike,
    ub: ArrayLike,
    x0: ArrayLike | None = None,
    budget: int = 10_000,
    pop: int = 30,
    seed: int | None = 0,
    *,
    repair: str = "clip",
    scale: str = "box",
) -> OptimizeResult:
    """Minimise ``fun`` over the box [lb, ub] with the original GWO.

    Parameters
    ----------
    fun : callable
        Vectorised objective, (P, D) -> (P,).
    lb, ub : array_like, shape (D,)
        Box bounds.
    x0 : array_like, shape (D,) or (K, D), optional
        Start points placed in the initial population (inside the box).
    budget : int
        Maximum objective evaluations; the initial population costs ``pop``, each iteration
        ``pop``.
    pop : int
        Number of wolves (>= 3).
    seed : int or None
        Seed of the run's ``numpy.random.default_rng``.
    repair : {"clip", "midpoint"}
    scale : {"box", "none"}
        See :mod:`handeye.optimizers.base`.
    """
    problem, rng, X, f = start_run(fun, lb, ub, x0, budget, pop, seed, repair, scale)
    LX, Lf = _top3(X, f, np.empty((0, problem.dim)), np.empty(0))
    n_iter = iterations_affordable(problem, pop)
    for t in range(n_iter):
        a = 2.0 - 2.0 * t / n_iter
        X = repair_bounds(gwo_candidates(X, LX, a, rng), X, problem.lb, problem.ub, repair)
        f = problem.evaluate(X)
        LX, Lf = _top3(X, f, LX, Lf)
        problem.record()
    return problem.result("gwo", n_iter)
