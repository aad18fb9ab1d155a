"""Improved grey wolf optimizer, IGWO (Nadimi-Shahraki, Taghian & Mirjalili, "An improved grey
wolf optimizer for solving engineering problems", Expert Systems with Applications 166, 2021).

Per iteration and wolf: a GWO candidate (leaders: the three fittest wolves of the current pack)
and a dimension-learning-hunting (DLH) candidate built from the wolf's neighbourhood of radius
``||X_i - X_gwo_i||``; the fitter of the two replaces the wolf only if it is fitter than the wolf
(greedy update). Out-of-box values are repaired to the midpoint between the wolf's previous value
and the violated bound (the authors' ``boundConstraint``). Cost: 2 pop evaluations per iteration.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from handeye.optimizers.base import (
    Objective,
    OptimizeResult,
    dlh_candidates,
    gwo_candidates,
    iterations_affordable,
    repair_bounds,
    start_run,
)


def minimize_igwo(
    fun: Objective,
    lb: ArrayLike,
    ub: ArrayLike,
    x0: ArrayLike | None = None,
    budget: int = 10_000,
    pop: int = 30,
    seed: int | None = 0,
    *,
    repair: str = "midpoint",
    scale: str = "box",
) -> OptimizeResult:
    """Minimise ``fun`` over the box [lb, ub] with IGWO.

    Parameters are those of :func:`handeye.optimizers.minimize_gwo`; each iteration costs
    ``2 * pop`` evaluations (both candidate packs in one call).
    """
    problem, rng, X, f = start_run(fun, lb, ub, x0, budget, pop, seed, repair, scale)
    n_iter = iterations_affordable(problem, 2 * pop)
    rows = np.arange(pop)
    for t in range(n_iter):
        a = 2.0 - 2.0 * t / n_iter
        leaders = X[np.argsort(f, kind="stable")[:3]]
        Xg = repair_bounds(gwo_candidates(X, leaders, a, rng), X, problem.lb, problem.ub, repair)
        Xd = repair_bounds(dlh_candidates(X, Xg, rng), X, problem.lb, problem.ub, repair)
        fc = problem.evaluate(np.concatenate([Xg, Xd])).reshape(2, pop)
        k = (fc[1] < fc[0]).astype(np.int64)  # ties go to the GWO candidate, as in the paper
        Xn = np.stack([Xg, Xd])[k, rows]
        fn = fc[k, rows]
        better = fn < f
        X = np.where(better[:, None], Xn, X)
        f = np.where(better, fn, f)
        problem.record()
    return problem.result("igwo", n_iter)
