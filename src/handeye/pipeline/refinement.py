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
from handeye.parallel import TaskPool, map_tasks, worker_count
from handeye.pipeline.closed_forms import ClosedFormSweeps, FoldProgress, best_closed_form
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
    starts from :func:`best_closed_form_folds` (O(N) closed-form work per fold, read from the
    run's ``sweeps``, which the closed forms' held-out errors and every refiner share), then the
    refiner on each fold. With ``warm`` (the refiner's (X, Y) on all views), a local refiner's
    folds start there instead: each converges to its own fold's optimum (the one nearest, which
    removing one view moves little) in a few iterations instead of from a closed form, and the
    start leaks nothing of the held-out view that the fold's optimum does not drop.
    """

    def __init__(
        self,
        name: str,
        setup: Setup,
        names: Sequence[str],
        context: RefineContext,
        pairs: str = "all",
        sweeps: ClosedFormSweeps | None = None,
        warm: tuple[NDArray, NDArray] | None = None,
        workers: int | TaskPool = 1,
    ) -> None:
        self.name, self.setup, self.names, self.context, self.pairs = (
            name, setup, tuple(names), context, pairs,
        )  # fmt: skip
        self.sweeps = ClosedFormSweeps(setup) if sweeps is None else sweeps
        self.warm = warm if warm is not None and REFINERS[name].local else None
        self.workers = workers

    def __call__(self, F: NDArray, C: NDArray, train: NDArray) -> tuple[NDArray, NDArray]:
        """(X, Y), metres, of the refiner on the views F, C (``train``: their indices), from
        ``warm`` where given (a local refiner), else from the best closed form on them."""
        start = self.warm
        if start is None:
            r0 = best_closed_form(F, C, self.setup, self.names, self.pairs)
            start = (r0.X, r0.Y)
        r = run_refiner(self.name, F, C, *start, self.setup, self.context.subset(train))
        return r.X, r.Y

    def all_folds(
        self, F: NDArray, C: NDArray, progress: FoldProgress | None = None
    ) -> list[FoldResult] | None:
        """Per view i of F, C: (X, Y) refined without view i, or the error; None unless all
        pairs (only then is a fold's start a subset of the full set's moments).
        ``progress(i, n)`` is called before fold i of n is refined (with ``workers`` above 1,
        the folds run in that many blocks over as many processes, and progress comes as
        blocks finish)."""
        if self.pairs != "all":
            return None
        starts = [self.warm] * len(F) if self.warm else self.sweeps.best(F, C, self.names)
        n = len(F)
        count = worker_count(self.workers)
        if count <= 1:
            return _refine_folds(
                self.name, F, C, self.setup, self.context, starts, np.arange(n), progress
            )
        blocks = np.array_split(np.arange(n), count)
        tasks = [
            (self.name, F, C, self.setup, self.context, [starts[i] for i in b], b) for b in blocks
        ]
        done = np.cumsum([0, *map(len, blocks)])
        tick = None if progress is None else (lambda k, _: progress(int(done[k]), n))
        return [f for part in map_tasks(_refine_folds, tasks, self.workers, tick) for f in part]


def _refine_folds(
    name: str,
    F: NDArray,
    C: NDArray,
    setup: Setup,
    context: RefineContext,
    starts: Sequence[FoldResult | tuple[NDArray, NDArray]],
    folds: NDArray,
    progress: FoldProgress | None = None,
) -> list[FoldResult]:
    """The refiner ``name`` on each leave-one-out fold i of ``folds`` (views F, C without view
    i), from ``starts[k]`` for the k-th fold (an error: that fold fails with it)."""
    idx = np.arange(len(F))
    out: list[FoldResult] = []
    for k, (i, start) in enumerate(zip(folds, starts, strict=True)):
        if progress is not None:
            progress(k, len(folds))
        if isinstance(start, HandEyeError):
            out.append(start)
            continue
        keep = idx != i
        try:
            r = run_refiner(
                name, F[keep], C[keep], start[0], start[1], setup, context.subset(keep)
            )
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
    sweeps: ClosedFormSweeps | None = None,
    warm: tuple[NDArray, NDArray] | None = None,
    workers: int | TaskPool = 1,
) -> RefinedFit:
    """The :class:`RefinedFit` of refiner ``name`` (``sweeps``: the run's closed-form folds,
    shared by its stages so that each is computed once; ``warm``: the refiner's (X, Y) on all
    views, where a local refiner's folds start)."""
    return RefinedFit(name, setup, names, context, pairs, sweeps, warm, workers)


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
