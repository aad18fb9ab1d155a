"""The interface every bounded minimiser here shares, and the helpers they have in common.

A minimiser takes a *vectorised* objective ``fun(X) -> f`` with ``X`` of shape (P, D) and ``f`` of
shape (P,), box bounds ``lb <= x <= ub``, optional start points, a budget in objective
evaluations (rows of ``X``; the initial population counts) and a seed. It never evaluates more
rows than the budget allows: iterations that would overrun it are not started, so ``nfe`` may end
a little below ``budget``. The seed builds a fresh ``numpy.random.default_rng(seed)`` inside, so
a run is a pure function of its arguments.

Variable scaling (``scale="box"``, the default) runs the search in unit-box coordinates
``u = (x - lb) / (ub - lb)`` and maps back before every evaluation. GWO's step
``|C x_leader - x|`` depends on the absolute coordinates, and dimension-learning radii are
Euclidean distances; both would otherwise be dominated by whichever variable has the largest
values or range. ``scale="none"`` searches in the raw coordinates.

Bound repair (``repair``): ``"clip"`` sets an out-of-box value to the violated bound;
``"midpoint"`` (IGWO's rule) sets it halfway between the individual's previous value and that
bound, so it stays strictly inside when the previous value was.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError

Objective = Callable[[NDArray[np.float64]], NDArray[np.float64]]

REPAIRS = ("clip", "midpoint")
SCALINGS = ("box", "none")


@dataclass(frozen=True)
class OptimizeResult:
    """Outcome of one minimisation.

    Attributes
    ----------
    x : ndarray, shape (D,)
        Best point found (original coordinates).
    fun : float
        Its objective value.
    nfe : int
        Objective evaluations used (rows evaluated), never above the budget.
    nit : int
        Iterations completed (the initial population is not an iteration).
    history_nfe : ndarray of int, shape (K,)
        Evaluation count after the initial population and after each iteration.
    history_fun : ndarray, shape (K,)
        Best-so-far objective value at those counts (non-increasing).
    time_s : float
        Wall time of the run, seconds.
    optimizer : str
        The minimiser's name.
    """

    x: NDArray[np.float64]
    fun: float
    nfe: int
    nit: int
    history_nfe: NDArray[np.int64]
    history_fun: NDArray[np.float64]
    time_s: float
    optimizer: str

    @property
    def history(self) -> NDArray[np.float64]:
        """Best-so-far curve as an array (K, 2) of [nfe, best value]."""
        return np.column_stack([self.history_nfe.astype(float), self.history_fun])


class BudgetExceededError(RuntimeError):
    """Raised if a minimiser asks for more evaluations than its budget (a bug, never expected)."""


class Problem:
    """A bounded problem as one run sees it: scaling, evaluation counting and best-so-far.

    Parameters
    ----------
    fun : callable
        Vectorised objective, (P, D) -> (P,).
    lb, ub : array_like, shape (D,)
        Box bounds, ``lb < ub``.
    budget : int
        Maximum number of evaluated rows.
    scale : {"box", "none"}
        Search coordinates (see the module docstring).
    """

    def __init__(self, fun: Objective, lb: ArrayLike, ub: ArrayLike, budget: int, scale: str):
        lb = np.asarray(lb, dtype=float).reshape(-1)
        ub = np.asarray(ub, dtype=float).reshape(-1)
        if lb.shape != ub.shape:
            raise InvalidArgumentError(f"lb, ub: shapes differ, {lb.shape} and {ub.shape}")
        if not (np.all(np.isfinite(lb)) and np.all(np.isfinite(ub))):
            raise InvalidArgumentError(
                f"lb, ub: bounds must be finite, got lb = {lb.tolist()}, ub = {ub.tolist()}"
            )
        if np.any(ub <= lb):
            j = int(np.argmax(ub <= lb))
            raise InvalidArgumentError(
                f"lb, ub: need lb < ub, got lb[{j}] = {lb[j]} >= ub[{j}] = {ub[j]}"
            )
        if scale not in SCALINGS:
            raise InvalidArgumentError(f"scale: expected one of {SCALINGS}, got {scale!r}")
        if int(budget) != budget or budget < 1:
            raise InvalidArgumentError(f"budget: expected a positive integer, got {budget!r}")
        self.fun = fun
        self.lb_x, self.ub_x = lb, ub
        self.dim = lb.size
        self.budget = int(budget)
        self.scaled = scale == "box"
        self.width = ub - lb
        # Search-space bounds: the unit box when scaled.
        self.lb = np.zeros(self.dim) if self.scaled else lb
        self.ub = np.ones(self.dim) if self.scaled else ub
        self.nfe = 0
        self.best_x = np.full(self.dim, np.nan)
        self.best_f = np.inf
        self.hist_nfe: list[int] = []
        self.hist_f: list[float] = []
        self.t0 = time.perf_counter()

    def to_x(self, u: NDArray) -> NDArray:
        """Search coordinates -> original coordinates."""
        return self.lb_x + u * self.width if self.scaled else u

    def to_u(self, x: NDArray) -> NDArray:
        """Original coordinates -> search coordinates."""
        return (x - self.lb_x) / self.width if self.scaled else x

    def remaining(self) -> int:
        return self.budget - self.nfe

    def evaluate(self, U: NDArray) -> NDArray[np.float64]:
        """Evaluate the rows of U (search coordinates), count them, track the best."""
        n = U.shape[0]
        if self.nfe + n > self.budget:
            raise BudgetExceededError(
                f"asked for {n} evaluations with {self.budget - self.nfe} left of {self.budget}"
            )
        f = np.asarray(self.fun(self.to_x(U)), dtype=float).reshape(n)
        # NaN (e.g. a degenerate candidate) must never win a comparison.
        if np.isnan(f).any():
            f = np.where(np.isnan(f), np.inf, f)
        self.nfe += n
        k = int(np.argmin(f))
        if f[k] < self.best_f:
            self.best_f = float(f[k])
            self.best_x = U[k].copy()
        return f

    def record(self) -> None:
        """Append the current (nfe, best-so-far) point to the history."""
        self.hist_nfe.append(self.nfe)
        self.hist_f.append(self.best_f)

    def result(self, name: str, nit: int) -> OptimizeResult:
        return OptimizeResult(
            x=self.to_x(self.best_x),
            fun=self.best_f,
            nfe=self.nfe,
            nit=nit,
            history_nfe=np.asarray(self.hist_nfe, dtype=np.int64),
            history_fun=np.asarray(self.hist_f, dtype=float),
            time_s=time.perf_counter() - self.t0,
            optimizer=name,
        )


def check_common(pop: int, min_pop: int, repair: str) -> None:
    """Validate the population size and the repair rule."""
    if int(pop) != pop or pop < min_pop:
        raise InvalidArgumentError(f"pop: expected an integer >= {min_pop}, got {pop!r}")
    if repair not in REPAIRS:
        raise InvalidArgumentError(f"repair: expected one of {REPAIRS}, got {repair!r}")


def check_f_cr(F: float, CR: float) -> None:
    """Validate DE's scale factor and crossover rate, both in [0, 1]."""
    if not 0.0 <= F <= 1.0:
        raise InvalidArgumentError(f"F: expected a value in [0, 1], got {F!r}")
    if not 0.0 <= CR <= 1.0:
        raise InvalidArgumentError(f"CR: expected a value in [0, 1], got {CR!r}")


def start_run(
    fun: Objective,
    lb: ArrayLike,
    ub: ArrayLike,
    x0: ArrayLike | None,
    budget: int,
    pop: int,
    seed: int | None,
    repair: str,
    scale: str,
    rates: tuple[float, float] | None = None,
) -> tuple[Problem, np.random.Generator, NDArray[np.float64], NDArray[np.float64]]:
    """The preamble every minimiser shares: validate, build the run, evaluate the first pack.

    Checks ``pop`` (>= 3) and ``repair``, DE's ``rates = (F, CR)`` when given, the bounds,
    ``scale`` and ``budget`` (which must pay for the initial population); then seeds the run's
    generator, draws the initial population (with the start points ``x0``), evaluates it and
    records the first history point.

    Returns
    -------
    problem : Problem
    rng : numpy.random.Generator
        ``default_rng(seed)``, already used for the initial population.
    X : ndarray, shape (pop, D)
        Initial population, search coordinates.
    f : ndarray, shape (pop,)
        Its objective values.
    """
    check_common(pop, 3, repair)
    if rates is not None:
        check_f_cr(*rates)
    problem = Problem(fun, lb, ub, budget, scale)
    if problem.budget < pop:
        raise InvalidArgumentError(
            f"budget: {budget} cannot pay for the initial population of {pop}"
        )
    rng = np.random.default_rng(seed)
    X = initial_population(problem, pop, x0, rng)
    f = problem.evaluate(X)
    problem.record()
    return problem, rng, X, f


def initial_population(
    problem: Problem, pop: int, x0: ArrayLike | None, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Uniform population in the box (paper eq. 10), its first rows replaced by the start points.

    Start points must lie inside the box (original coordinates); at most ``pop`` are used.
    """
    U = problem.lb + rng.random((pop, problem.dim)) * (problem.ub - problem.lb)
    if x0 is not None:
        X0 = np.atleast_2d(np.asarray(x0, dtype=float))
        if X0.ndim != 2 or X0.shape[1] != problem.dim:
            raise InvalidArgumentError(
                f"x0: expected shape ({problem.dim},) or (K, {problem.dim}), got "
                f"{np.asarray(x0).shape}"
            )
        tol = 1e-12 * np.maximum(1.0, np.abs(problem.width))
        out = (X0 < problem.lb_x - tol) | (X0 > problem.ub_x + tol)
        if out.any():
            i, j = np.argwhere(out)[0]
            raise InvalidArgumentError(
                f"x0[{i}]: component {j} = {X0[i, j]} lies outside "
                f"[{problem.lb_x[j]}, {problem.ub_x[j]}]"
            )
        k = min(len(X0), pop)
        U[:k] = np.clip(problem.to_u(X0[:k]), problem.lb, problem.ub)
    return U


def repair_bounds(
    V: NDArray, previous: NDArray, lb: NDArray, ub: NDArray, rule: str
) -> NDArray[np.float64]:
    """Bring V back into [lb, ub]: clip, or halfway between the previous value and the bound."""
    if rule == "clip":
        return np.clip(V, lb, ub)
    return repair_midpoint(V, lb, ub, 0.5 * (previous + lb), 0.5 * (previous + ub))


def repair_midpoint(
    V: NDArray, lb: NDArray, ub: NDArray, mid_lb: NDArray, mid_ub: NDArray
) -> NDArray[np.float64]:
    """The midpoint rule with the midpoints ``(previous + bound) / 2`` already computed (one
    iteration repairs several packs against the same previous positions)."""
    V = np.where(V < lb, mid_lb, V)
    return np.where(V > ub, mid_ub, V)


def iterations_affordable(problem: Problem, per_iteration: int) -> int:
    """Full iterations the remaining budget pays for."""
    return problem.remaining() // per_iteration


def gwo_candidates(
    X: NDArray, leaders: NDArray, a: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """The GWO hunting move (Mirjalili 2014, eq. 3.3-3.7; paper eq. 11-12).

    ``A = 2 a r1 - a`` and ``C = 2 r2`` are drawn per wolf, per dimension and per leader;
    ``D = |C x_leader - x|``, ``x_k = x_leader - A D`` and the candidate is the mean of the
    three ``x_k``.

    Parameters
    ----------
    X : ndarray, shape (P, D)
        Current wolves.
    leaders : ndarray, shape (3, D)
        Alpha, beta and delta.
    a : float
        Exploration coefficient, falling from 2 to 0.
    """
    r = rng.random((2, 3) + X.shape)
    A = a * (2.0 * r[0] - 1.0)
    L = leaders[:, None, :]
    D = np.abs(r[1] * (2.0 * L) - X)  # C = 2 r
    return (L - A * D).sum(axis=0) / 3.0


def dlh_candidates(X: NDArray, X_gwo: NDArray, rng: np.random.Generator) -> NDArray[np.float64]:
    """Dimension-learning hunting (Nadimi-Shahraki et al. 2021, eq. 10-12; paper eq. 13-15).

    Radius ``R_i = ||X_i - X_gwo_i||``; neighbourhood ``N_i = {X_j : ||X_i - X_j|| <= R_i}``
    (contains X_i); per dimension d, ``X_dlh_i_d = X_i_d + rand (X_n_d - X_r_d)`` with a
    neighbour n drawn uniformly from N_i and a wolf r drawn uniformly from the pack (with
    replacement), both independently per dimension, and ``rand`` per dimension.

    How this differs from the IGWO authors' reference implementation: there only the
    neighbour (and ``rand``) is drawn per dimension; the random wolf r is drawn once per wolf,
    as the i-th entry of one random permutation of the pack (so r is the same in every
    dimension of X_dlh_i, and no two wolves share it). Eq. (12) of IGWO and eq. (15) of the
    hand-eye paper leave the draw of r unstated. The per-dimension draw is kept as it is: the
    refinement results and figure 7 (IGWO and DLH-GWO-DE both use this function) were
    measured with it.
    """
    P, D = X.shape
    dg = X - X_gwo
    radius2 = np.einsum("ij,ij->i", dg, dg)
    # Squared pairwise distances from a Gram matrix of the pack shifted by one member: the shift
    # keeps the cancellation relative to the pack spread, which matters once it has contracted.
    Xc = X - X[0]
    sq = np.einsum("ij,ij->i", Xc, Xc)
    dist2 = (sq[:, None] + sq[None, :]) - 2.0 * (Xc @ Xc.T)
    mask = dist2 <= radius2[:, None]
    mask.ravel()[:: P + 1] = True  # X_i is its own neighbour even when R_i = 0
    cs = np.cumsum(mask, axis=1)
    r = rng.random((3, P, D))
    k = (r[0] * cs[:, -1:]).astype(np.int64)  # the k-th neighbour (0-based) of row i
    # Index of the (k+1)-th True in row i: first column whose cumulative count exceeds k.
    n = np.argmax(cs[:, None, :] > k[:, :, None], axis=2)
    # The random wolf, drawn per dimension (the reference code: once per wolf; see above).
    rr = (r[1] * P).astype(np.int64)  # r < 1 so rr <= P - 1
    cols = np.arange(D)
    flat = X.ravel()
    return X + r[2] * (flat[n * D + cols] - flat[rr * D + cols])


def distinct_pair(
    P: int, rng: np.random.Generator, shape: tuple[int, ...] | None = None
) -> tuple[NDArray, NDArray]:
    """Indices p1, p2 of shape (..., P) with p1 != p2 and both != i in column i (P >= 3).

    ``shape`` is the full output shape, default ``(P,)``; its last entry must be P.
    """
    shape = (P,) if shape is None else tuple(shape)
    u = rng.random((2,) + shape)
    o1 = 1 + (u[0] * (P - 1)).astype(np.int64)  # uniform in [1, P-1]
    o2 = 1 + (u[1] * (P - 2)).astype(np.int64)  # uniform in [1, P-2] ...
    o2 += o2 >= o1  # ... then shifted past o1: uniform over [1, P-1] without o1
    i = np.arange(P)
    return (i + o1) % P, (i + o2) % P


def de_best_1_mutation(
    X: NDArray, x_best: NDArray, F: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """DE/best/1 mutants ``U_i = x_best + F (X_p1 - X_p2)`` with p1 != p2 != i (paper eq. 16).

    X may be one population (P, D) or a stack (K, P, D) mutated independently, each pack
    drawing its differences from itself. DLH-GWO-DE passes its candidate packs (X_gwo, X_dlh),
    so there the differences come from the pack being mutated, not from the wolves X(t) that
    eq. (16) names (:func:`handeye.optimizers.dlh_gwo_de.candidate_packs`).
    """
    P, D = X.shape[-2:]
    p1, p2 = distinct_pair(P, rng, X.shape[:-1])
    if X.ndim == 2:
        return x_best + F * (X[p1] - X[p2])
    base = (np.arange(X.shape[0]) * P)[:, None]
    flat = X.reshape(-1, D)
    return x_best + F * (flat[p1 + base] - flat[p2 + base])


def binomial_crossover(
    X: NDArray, U: NDArray, CR: float, rng: np.random.Generator
) -> NDArray[np.float64]:
    """Binomial crossover (paper eq. 17): ``V_ij = U_ij`` if rand < CR or j == j_rand, else X_ij.

    The forced dimension j_rand (one per row, standard DE) makes every V differ from X in at least
    one coordinate, even with CR = 0. X and U have shape (P, D) or (K, P, D).
    """
    D = X.shape[-1]
    take = rng.random(X.shape) < CR
    j_rand = (rng.random(X.shape[:-1]) * D).astype(np.int64)
    take |= j_rand[..., None] == np.arange(D)
    return np.where(take, U, X)
