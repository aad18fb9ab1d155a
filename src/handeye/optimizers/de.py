"""Differential evolution DE/best/1/bin (Storn & Price, "Differential Evolution - A Simple and
Efficient Heuristic for Global Optimization over Continuous Spaces", J. Global Optimization 11,
1997).

Per iteration and individual: mutant ``U_i = x_best + F (X_p1 - X_p2)`` (p1 != p2 != i, x_best the
best of the current population), binomial crossover with rate CR and one forced dimension j_rand,
then one-to-one selection (the trial replaces its parent when not worse). Cost: pop evaluations
per iteration.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from handeye.optimizers.base import (
    Objective,
    OptimizeResult,
    binomial_crossover,
    de_best_1_mutation,
    iterations_affordable,
    repair_bounds,
    start_run,
)


def minimize_de(
    fun: Objective,
    lb: ArrayLike,
    ub: ArrayLike,
    x0: ArrayLike | None = None,
    budget: int = 10_000,
    pop: int = 30,
    seed: int | None = 0,
    *,
    F: float = 0.5,
    CR: float = 0.9,
    repair: str = "midpoint",
    scale: str = "box",
) -> OptimizeResult:
    """Minimise ``fun`` over the box [lb, ub] with DE/best/1/bin.

    Parameters are those of :func:`handeye.optimizers.minimize_gwo`, plus the scale factor ``F``
    and crossover rate ``CR``; repair is relative to the parent.
    """
    problem, rng, X, f = start_run(fun, lb, ub, x0, budget, pop, seed, repair, scale, (F, CR))
    n_iter = iterations_affordable(problem, pop)
    for _ in range(n_iter):
        U = de_best_1_mutation(X, X[np.argmin(f)], F, rng)
        V = repair_bounds(binomial_crossover(X, U, CR, rng), X, problem.lb, problem.ub, repair)
        fv = problem.evaluate(V)
        better = fv <= f
        X = np.where(better[:, None], V, X)
        f = np.where(better, fv, f)
        problem.record()
    return problem.result("de", n_iter)
