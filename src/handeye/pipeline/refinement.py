"""The refinement stage: a refiner of :data:`handeye.refine.REFINERS` run from a closed form.

Every refiner is looked up by name in the one registry of :mod:`handeye.refine` (the joint least
squares ``"lsq"``, ``"lsq-pose"``, ``"lsq-reproj"`` and the metaheuristics ``"dlh-gwo-de"``,
``"igwo"``, ``"gwo"``, ``"de"``, ``"lm"``); this stage turns its result into a method of the
pipeline, on all views or on a held-out fold.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.evaluation import FitFunction, spread_mm_deg
from handeye.pipeline.closed_forms import best_closed_form
from handeye.pipeline.records import MethodResult
from handeye.refine import REFINERS, RefineContext, RefineResult, run_refiner
from handeye.setup import Setup
from handeye.uncertainty import Uncertainty

__all__ = ["check_refiners", "refine_method", "refined_fit", "warm_refined_fit"]


def check_refiners(refiners: Sequence[str]) -> None:
    """Refuse a refiner name that is not registered, before any work."""
    for r in refiners:
        if r not in REFINERS:
            raise InvalidArgumentError(
                f"refiner {r!r} is not available; available: {', '.join(sorted(REFINERS))}"
            )


def _info(r: RefineResult) -> dict[str, Any]:
    """What the pipeline records of a refinement: objective, best-so-far curve, start, end."""
    return {
        "objective": r.label,
        "history": r.history,
        # The first recorded best value: a population method's best initial wolf, a local
        # method's value at the start.
        "start": float(r.history[0, 1]) if len(r.history) else float("nan"),
        "final": r.fun,
        "nfev": r.nfev,
        **(
            {
                "noise": r.noise.describe(),
                "noise_values": dict(r.noise.values),
                "noise_converged": r.noise.converged,
            }
            if r.noise
            else {}
        ),
    }


def refine_method(
    name: str,
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    setup: Setup,
    start: MethodResult,
    context: RefineContext,
) -> MethodResult:
    """Run the refiner ``name`` from ``start``'s X and Y: the method ``"<name>(<start>)"``.

    ``T_base_flange`` and ``T_cam_target`` are (N, 4, 4) stacks in metres; the result's spread
    is in mm and degrees. Raises :class:`handeye.refine.NotApplicable` when the refiner does not
    apply to this data (a pixel cost without images).
    """
    F, C = T_base_flange, T_cam_target
    r = run_refiner(name, F, C, start.X, start.Y, setup, context)
    s_mm, s_deg = spread_mm_deg(F, C, r.X, setup)
    label = f"{name}({start.name})"
    u = None if r.cov_xy is None else Uncertainty(r.cov_xy[:6, :6], "ml")
    return MethodResult(
        label, r.X, r.Y, s_mm, s_deg, refined_from=start.name, info=_info(r), uncertainty=u
    )


def refined_fit(
    name: str, setup: Setup, names: Sequence[str], context: RefineContext, pairs: str = "all"
) -> FitFunction:
    """A :data:`~handeye.evaluation.FitFunction` running the refiner ``name`` from the fold's
    best closed form of ``names`` (the whole method re-run on the fold, its start included)."""

    def fit(F: NDArray, C: NDArray, train: NDArray) -> tuple[NDArray, NDArray]:
        r0 = best_closed_form(F, C, setup, names, pairs)
        r = run_refiner(name, F, C, r0.X, r0.Y, setup, context.subset(train))
        return r.X, r.Y

    return fit


def warm_refined_fit(
    name: str, setup: Setup, context: RefineContext, X0: NDArray, Y0: NDArray
) -> FitFunction:
    """A :data:`~handeye.evaluation.FitFunction` running the refiner ``name`` from a fixed
    start ``X0``, ``Y0`` (4, 4), metres: the estimate from all views.

    For resamples of the same views (a bootstrap), whose optimum lies near the full estimate:
    it skips the closed forms that :func:`refined_fit` re-runs on every fold, and the start
    leaks nothing, since each resample's own optimum is what the refiner converges to.
    """

    def fit(F: NDArray, C: NDArray, train: NDArray) -> tuple[NDArray, NDArray]:
        r = run_refiner(name, F, C, X0, Y0, setup, context.subset(train))
        return r.X, r.Y

    return fit
