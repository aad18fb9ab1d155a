"""DLH-GWO-DE: grey wolves with dimension-learning hunting and differential evolution (Li, Xiao,
Lai & Hu, "Improved Gray Wolf Optimization Method for Hand Eye Calibration", Machinery Design &
Manufacture, 2023, section 4, eq. 10-19).

Per iteration t = 0 .. T-1 (T = the iterations the budget pays for, 4 pop evaluations each):

1. (initialisation, once) wolves uniform in the box (eq. 10), the first rows replaced by the
   start points;
2. move: a GWO pack ``X_gwo`` (eq. 11-12, leaders = the three fittest wolves of the current pack,
   ``a = 2 - 2 t / T``) and a DLH pack ``X_dlh`` (eq. 13-15);
3. mutate each of the two packs with DE/best/1 (eq. 16): ``U_i = x_best + F (X_p1 - X_p2)``, where
   x_best is the best position so far (eq. 19) and p1 != p2 != i index the pack being mutated
   (a reading: eq. (16) writes X_p1(t), X_p2(t), the wolves of iteration t; here the
   difference vectors come from the candidate pack X_gwo or X_dlh itself);
4. cross over (eq. 17) each mutant pack with its own candidate pack, rate CR, plus one forced
   dimension j_rand (standard DE, so a mutant never equals its parent; the paper forces none)
   (a reading as well: eq. (17) takes the other coordinates from X_ij(t), the wolf; here
   from the candidate X_gwo_i or X_dlh_i that was mutated);
5. select (eq. 18): each wolf takes the fittest of X_gwo_i, X_dlh_i, V_gwo_i, V_dlh_i; with
   ``greedy=True`` (default; IGWO's greedy update) it keeps its current position when that is
   fitter still; ``greedy=False`` is the paper's literal rule;
6. update x_best (eq. 19).

All four packs are evaluated in one call of the vectorised objective, (4 pop, D) rows.
Open decisions as options: ``repair`` (``"midpoint"`` default, as IGWO; ``"clip"``), ``scale``
(``"box"`` default, search in unit-box coordinates so that DLH radii are not dominated by the
widest variable; ``"none"``), ``F`` (0.5) and ``CR`` (0.9), ``greedy``. Ties in the selection go
to the earlier pack in the order above.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.optimizers.base import (
    Objective,
    OptimizeResult,
    binomial_crossover,
    de_best_1_mutation,
    dlh_candidates,
    gwo_candidates,
    iterations_affordable,
    repair_midpoint,
    start_run,
)


def candidate_packs(
    X: NDArray,
    f: NDArray,
    x_best: NDArray,
    a: float,
    F: float,
    CR: float,
    lb: NDArray,
    ub: NDArray,
    repair: str,
    rng: np.random.Generator,
) -> NDArray[np.float64]:
    """The four candidate packs of one DLH-GWO-DE iteration, shape (4, P, D).

    Order: X_gwo, X_dlh, V_gwo, V_dlh (stages 2-4). Every pack is bound-repaired relative to the
    wolves' current positions ``X``.

    Parameters
    ----------
    X : ndarray, shape (P, D)
        Current wolves (search coordinates).
    f : ndarray, shape (P,)
        Their fitness.
    x_best : ndarray, shape (D,)
        Best position so far.
    a : float
        GWO coefficient for this iteration.
    """
    leaders = X[np.argsort(f, kind="stable")[:3]]
    if repair == "midpoint":
        mids = (0.5 * (X + lb), 0.5 * (X + ub))

        def fix(V):
            return repair_midpoint(V, lb, ub, *mids)
    else:

        def fix(V):
            return np.clip(V, lb, ub)

    Xg = fix(gwo_candidates(X, leaders, a, rng))
    Xd = fix(dlh_candidates(X, Xg, rng))
    # Stages 3-4 for both packs at once: a (2, P, D) stack mutated pack by pack.
    # Readings of eqs. (16)-(17), not their letter: the difference vectors X_p1 - X_p2 are
    # drawn from the mutated pack (X_gwo or X_dlh), not from the wolves X(t), and the
    # crossover partner is that same candidate pack, not X(t).
    XX = np.stack([Xg, Xd])
    V = fix(binomial_crossover(XX, de_best_1_mutation(XX, x_best, F, rng), CR, rng))
    return np.concatenate([XX, V])


def select(
    packs: NDArray, fpacks: NDArray, X: NDArray, f: NDArray, greedy: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Stage 5 (eq. 18): per wolf the fittest of the K packs (K, P, D) with fitness (K, P);
    with ``greedy`` the current position (X, f) is kept when strictly fitter."""
    rows = np.arange(X.shape[0])
    k = np.argmin(fpacks, axis=0)
    Xn = packs[k, rows]
    fn = fpacks[k, rows]
    if greedy:
        keep = f <= fn
        Xn = np.where(keep[:, None], X, Xn)
        fn = np.where(keep, f, fn)
    return Xn, fn


def minimize_dlh_gwo_de(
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
    greedy: bool = True,
    repair: str = "midpoint",
    scale: str = "box",
) -> OptimizeResult:
    """Minimise ``fun`` over the box [lb, ub] with DLH-GWO-DE (see the module docstring).

    Parameters are those of :func:`handeye.optimizers.minimize_gwo`, plus ``F``, ``CR`` and
    ``greedy``; each iteration costs ``4 * pop`` evaluations.
    """
    problem, rng, X, f = start_run(fun, lb, ub, x0, budget, pop, seed, repair, scale, (F, CR))
    n_iter = iterations_affordable(problem, 4 * pop)
    for t in range(n_iter):
        a = 2.0 - 2.0 * t / n_iter
        packs = candidate_packs(
            X, f, problem.best_x, a, F, CR, problem.lb, problem.ub, repair, rng
        )
        fpacks = problem.evaluate(packs.reshape(4 * pop, -1)).reshape(4, pop)
        X, f = select(packs, fpacks, X, f, greedy)
        problem.record()
    return problem.result("dlh-gwo-de", n_iter)
