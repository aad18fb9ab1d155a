"""The refinement stage: the table of refiners and the run of one from a closed-form start.

Built in: ``"lsq"``, the joint least squares of :mod:`handeye.bundle` (reprojection error with
images, pose consistency without), and its two costs by name, ``"lsq-pose"`` and
``"lsq-reproj"``. When ``handeye.refine`` (the metaheuristic refinement) is importable,
``"dlh-gwo-de"`` and the other optimisers of that module are available too
(:func:`available_refiners`).
"""

from __future__ import annotations

import importlib.util
from collections.abc import Callable
from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import NDArray

from handeye.bundle import refine_xy
from handeye.calibration import constant_transform_estimates
from handeye.errors import HandEyeError
from handeye.evaluation import spread_mm_deg
from handeye.geometry.averaging import mean_transform
from handeye.pipeline.records import MethodResult

__all__ = [
    "REFINERS",
    "NotApplicable",
    "RefineContext",
    "Refiner",
    "available_refiners",
    "refine_method",
]


@dataclass(frozen=True)
class RefineContext:
    """What a refiner may use besides the poses: image points and intrinsics (or None)."""

    object_points: list[NDArray] | None = None
    uv: list[NDArray] | None = None
    K: NDArray | None = None
    dist: NDArray | None = None
    seed: int = 0

    def subset(self, keep: NDArray) -> RefineContext:
        """The context restricted to the views ``keep`` (bool mask or indices)."""
        if self.uv is None:
            return self
        idx = np.arange(len(self.uv))[keep]
        return RefineContext(
            [self.object_points[i] for i in idx],
            [self.uv[i] for i in idx],
            self.K,
            self.dist,
            self.seed,
        )


#: ``refiner(T_base_flange, T_cam_target, X0, Y0, setup, context) -> (X, Y, info)``; info is a
#: dict with at least ``history`` ((K, 2) array of evaluation count and best value), ``objective``.
Refiner = Callable[[NDArray, NDArray, NDArray, NDArray, str, RefineContext], tuple]


class NotApplicable(HandEyeError):
    """A refiner that does not apply to this data (e.g. a pixel cost without images)."""


def _lsq(F, C, X0, Y0, setup, ctx: RefineContext, cost: str | None = None):
    cost = cost or ("reprojection" if ctx.uv is not None else "pose")
    if cost == "reprojection" and ctx.uv is None:
        raise NotApplicable("the reprojection cost needs image points")
    r = refine_xy(
        F,
        C,
        X0,
        Y0,
        setup,
        cost,
        object_points=ctx.object_points,
        uv=ctx.uv,
        K=ctx.K,
        dist=ctx.dist,
    )
    unit = "px" if cost == "reprojection" else "rad, rotation stage"
    info = {
        "objective": f"{cost} RMS ({unit})",
        "history": r.history,
        "start": r.rms_start,
        "final": r.rms_final,
        "nfev": r.nfev,
    }
    return r.X, r.Y, info


def _metaheuristic(optimizer: str) -> Refiner:
    def run(F, C, X0, Y0, setup, ctx: RefineContext):
        from handeye.refine import refine

        r = refine(F, C, X0, setup=setup, optimizer=optimizer, seed=ctx.seed)
        Y = mean_transform(constant_transform_estimates(F, C, r.X, setup))
        info = {
            "objective": "paper objective e1 + e2",
            "history": np.asarray(r.history, float).reshape(-1, 2),
            "start": float(np.asarray(r.history, float).reshape(-1, 2)[0, 1])
            if len(r.history)
            else float("nan"),
            "final": float(r.fun),
            "nfev": int(r.nfe),
        }
        return r.X, Y, info

    return run


REFINERS: dict[str, Refiner] = {
    "lsq": _lsq,
    "lsq-pose": partial(_lsq, cost="pose"),
    "lsq-reproj": partial(_lsq, cost="reprojection"),
}


def available_refiners() -> dict[str, Refiner]:
    """:data:`REFINERS` plus the metaheuristics of ``handeye.refine`` if that module exists."""
    out = dict(REFINERS)
    if importlib.util.find_spec("handeye.refine") is not None:
        for name in ("dlh-gwo-de", "igwo", "gwo", "de", "lm"):
            out.setdefault(name, _metaheuristic(name))
    return out


def refine_method(
    name: str,
    refiner: Refiner,
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    setup: str,
    start: MethodResult,
    context: RefineContext,
) -> MethodResult:
    """Run ``refiner`` from ``start``'s X and Y: the method ``"<name>(<start>)"`` on all views.

    Raises :class:`NotApplicable` when the refiner does not apply to this data.
    """
    F, C = T_base_flange, T_cam_target
    X, Y, info = refiner(F, C, start.X, start.Y, setup, context)
    s_mm, s_deg = spread_mm_deg(F, C, X, setup)
    label = f"{name}({start.name})"
    return MethodResult(label, X, Y, s_mm, s_deg, refined_from=start.name, info=info)
