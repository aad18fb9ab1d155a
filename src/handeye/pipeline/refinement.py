"""The refinement stage: a refiner of :data:`handeye.refine.REFINERS` run from a closed form.

Every refiner is looked up by name in the one registry of :mod:`handeye.refine` (the joint least
squares ``"lsq"``, ``"lsq-pose"``, ``"lsq-reproj"`` and the metaheuristics ``"dlh-gwo-de"``,
``"igwo"``, ``"gwo"``, ``"de"``, ``"lm"``); this stage turns its result into a method of the
pipeline, on all views or on a held-out fold.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handeye.calibration import FoldResult
from handeye.calibration.evaluation import FitFunction, spread_mm_deg
from handeye.calibration.uncertainty import Uncertainty
from handeye.errors import HandEyeError, InvalidArgumentError
from handeye.pipeline.closed_forms import best_closed_form, best_closed_form_folds
from handeye.pipeline.records import MethodResult
from handeye.refine import REFINERS, RefineContext, RefineResult, run_refiner
from handeye.setup import Setup

__all__ = ["RefinedFit", "check_refiners", "refine_method", "refined_fit", "warm_refined_fit"]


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


class RefinedFit:
    """A :data:`~handeye.calibration.evaluation.FitFunction` running the refiner ``name`` from the
    fold's best closed form of ``names`` (the whole method re-run on the fold, its start included).

    With ``pairs="all"``, :meth:`all_folds` gives every leave-one-view-out fold at once: the
    starts from :func:`best_closed_form_folds` (O(N) closed-form work per fold, shared through
    ``starts`` by every refiner of one run), then the refiner on each fold.
    """

    def __init__(
        self,
        name: str,
        setup: Setup,
        names: Sequence[str],
        context: RefineContext,
        pairs: str = "all",
        starts: dict[str, list[FoldResult]] | None = None,
    ) -> None:
        self.name, self.setup, self.names, self.context, self.pairs = (
            name, setup, tuple(names), context, pairs,
        )  # fmt: skip
        self.starts = {} if starts is None else starts

    def __call__(self, F: NDArray, C: NDArray, train: NDArray) -> tuple[NDArray, NDArray]:
        """(X, Y), metres, of the refiner on the views F, C (``train``: their indices)."""
        r0 = best_closed_form(F, C, self.setup, self.names, self.pairs)
        r = run_refiner(self.name, F, C, r0.X, r0.Y, self.setup, self.context.subset(train))
        return r.X, r.Y

    def all_folds(self, F: NDArray, C: NDArray) -> list[FoldResult] | None:
        """Per view i of F, C: (X, Y) refined without view i, or the error; None unless all
        pairs (only then is a fold's start a subset of the full set's moments)."""
        if self.pairs != "all":
            return None
        if "folds" not in self.starts:
            self.starts["folds"] = best_closed_form_folds(F, C, self.setup, self.names)
        idx = np.arange(len(F))
        out: list[FoldResult] = []
        for i, start in enumerate(self.starts["folds"]):
            if isinstance(start, HandEyeError):
                out.append(start)
                continue
            keep = idx != i
            try:
                r = run_refiner(
                    self.name, F[keep], C[keep], start[0], start[1], self.setup,
                    self.context.subset(keep),
                )  # fmt: skip
            except HandEyeError as exc:
                out.append(exc)
                continue
            out.append((r.X, r.Y))
        return out


def refined_fit(
    name: str,
    setup: Setup,
    names: Sequence[str],
    context: RefineContext,
    pairs: str = "all",
    starts: dict[str, list[FoldResult]] | None = None,
) -> RefinedFit:
    """The :class:`RefinedFit` of refiner ``name`` (``starts``: a dict shared by the refiners of
    one run, to compute the folds' closed-form starts once)."""
    return RefinedFit(name, setup, names, context, pairs, starts)


def warm_refined_fit(
    name: str, setup: Setup, context: RefineContext, X0: NDArray, Y0: NDArray
) -> FitFunction:
    """A :data:`~handeye.calibration.evaluation.FitFunction` running the refiner ``name`` from a
    fixed start ``X0``, ``Y0`` (4, 4), metres: the estimate from all views.

    For resamples of the same views (a bootstrap), whose optimum lies near the full estimate:
    it skips the closed forms that :func:`refined_fit` re-runs on every fold, and the start
    leaks nothing, since each resample's own optimum is what the refiner converges to.
    """

    def fit(F: NDArray, C: NDArray, train: NDArray) -> tuple[NDArray, NDArray]:
        r = run_refiner(name, F, C, X0, Y0, setup, context.subset(train))
        return r.X, r.Y

    return fit
