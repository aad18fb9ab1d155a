"""Generic bounded minimisers with no hand-eye knowledge.

All share one interface (:mod:`handeye.optimizers.base`): ``minimize_*(fun, lb, ub, x0=None,
budget=..., pop=30, seed=0, **options) -> OptimizeResult``, with ``fun`` vectorised over a
population (P, D) -> (P,), a budget in evaluations that is never exceeded, and a seed that makes
the run deterministic.
"""

from handeye.optimizers.base import BudgetExceededError, OptimizeResult
from handeye.optimizers.de import minimize_de
from handeye.optimizers.dlh_gwo_de import minimize_dlh_gwo_de
from handeye.optimizers.gwo import minimize_gwo
from handeye.optimizers.igwo import minimize_igwo

#: The minimisers by name.
OPTIMIZERS = {
    "gwo": minimize_gwo,
    "igwo": minimize_igwo,
    "de": minimize_de,
    "dlh-gwo-de": minimize_dlh_gwo_de,
}

__all__ = [
    "OPTIMIZERS",
    "BudgetExceededError",
    "OptimizeResult",
    "minimize_de",
    "minimize_dlh_gwo_de",
    "minimize_gwo",
    "minimize_igwo",
]
