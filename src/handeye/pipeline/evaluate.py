"""The evaluation stage: each method's leave-one-view-out errors, and the chosen one's per view.

The held-out errors of a method re-run the whole method on each fold: a refiner's fold starts
from the closed form that is best on that fold's views, as it does on all views.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.evaluation import (
    FitFunction,
    HeldOut,
    heldout_errors,
    predict_cam_target,
    reprojection_residuals,
)
from handeye.calibration.view_noise import SUSPECT_ALPHA, flag_deviations, noise_from_scales
from handeye.parallel import TaskPool, available_cores, check_jobs, worker_count
from handeye.pipeline.inputs import Inputs
from handeye.pipeline.records import MethodResult, Progress, ViewResidual
from handeye.refine import RefineContext
from handeye.setup import Setup

__all__ = ["PARALLEL_FOLD_VIEWS", "HeldOutRuns", "fold_workers", "view_residuals"]

#: From this many views on, the held-out folds run over every core by default (``jobs`` None
#: or 0): each closed form's sweep in its own task, a refiner's folds in one block per worker.
#: Below it a worker's start (about a second) costs what it saves. Measured on pose tables
#: (eight methods' folds, 2 shared cores): 4.2 s in one process against 4.0 s over the cores
#: at 400 views, 38.4 against 24.1 s at 1000.
PARALLEL_FOLD_VIEWS = 400


def fold_workers(n_views: int, jobs: int | None) -> int:
    """Processes for the held-out folds of ``n_views`` views: ``jobs`` when given (1: this
    process alone), else every core from :data:`PARALLEL_FOLD_VIEWS` views on, one below."""
    if jobs is None or jobs == 0:
        return available_cores() if n_views >= PARALLEL_FOLD_VIEWS else 1
    return check_jobs(jobs)


@dataclass
class HeldOutRuns:
    """The held-out runs of one pipeline call, ``n_runs`` of them sharing one progress bar,
    their folds over ``workers`` processes (:func:`fold_workers`)."""

    T_base_flange: NDArray
    T_cam_target: NDArray
    setup: Setup
    context: RefineContext
    n_runs: int
    progress: Progress | None = None
    done: int = 0
    workers: int | TaskPool = 1

    @property
    def n_workers(self) -> int:
        """How many processes the folds run over."""
        return worker_count(self.workers)

    def run(self, fit: FitFunction) -> HeldOut:
        """:func:`handeye.calibration.evaluation.heldout_errors` of ``fit``, with pixel errors if
        possible."""
        ctx = self.context
        # Without image points (uv None) heldout_errors ignores the other three.
        h = heldout_errors(
            self.T_base_flange,
            self.T_cam_target,
            self.setup,
            fit,
            object_points=ctx.object_points,
            uv=ctx.uv,
            K=ctx.K,
            dist=ctx.dist,
            progress=self._step,
            workers=self.workers,
        )
        self.done += 1
        return h

    def whole_runs(self, k: int, m: int) -> None:
        """Progress counted in whole runs: ``k`` of the ``m`` runs computed at once are done
        (a parallel stage that finishes runs, not folds)."""
        if self.progress is not None:
            n = len(self.T_base_flange)
            self.progress("held-out", (self.done + k) * n, self.n_runs * n)

    def close(self) -> None:
        """Stop the workers (a pool is started again if more folds come)."""
        if isinstance(self.workers, TaskPool):
            self.workers.close()

    def finish(self) -> None:
        """Report the progress bar complete."""
        if self.progress is not None:
            total = self.n_runs * len(self.T_base_flange)
            self.progress("held-out", total, total)

    def _step(self, i: int, n: int) -> None:
        if self.progress is not None:
            self.progress("held-out", self.done * n + i, self.n_runs * n)


def view_residuals(
    inputs: Inputs,
    best: MethodResult,
    setup: Setup,
    scales: Mapping[str, float] | None = None,
) -> list[ViewResidual]:
    """Per kept view: the residuals of the method ``best`` and the limits of its constant
    transform's deviations (no suspect reasons yet: :func:`handeye.pipeline.mark_suspects`),
    judged against the noise ``scales`` of the final fit (the ML refiner's
    :class:`~handeye.refine.ml.NoiseScales` values) when given, else a robust fit of their own."""
    v, ctx = inputs.views, inputs.context
    F, C = v.T_base_flange, v.T_cam_target
    H, shape = setup.hand_poses(F), v.cov_cam_target
    noise = None
    if scales is not None and ("pixel" not in scales or shape is not None):
        noise = noise_from_scales(H, best.X, C, setup, shape, scales)
    flags = flag_deviations(H, best.X, C, setup, shape, SUSPECT_ALPHA, noise)
    judged = flags.why_not is None
    n = len(F)
    pnp_px: list[float | None] = [None] * n
    chain_px: list[float | None] = [None] * n
    # With a viewset the context holds its image points and intrinsics.
    if (
        inputs.viewset is not None
        and ctx.object_points is not None
        and ctx.uv is not None
        and ctx.K is not None
    ):
        rows = v.rows
        all_px = inputs.viewset.reproj_rmse_px
        pnp_px = [float(all_px[i]) for i in (range(n) if rows is None else rows)]
        res = reprojection_residuals(
            predict_cam_target(F, best.X, best.Y, setup),
            ctx.object_points,
            ctx.uv,
            ctx.K,
            ctx.dist,
        )
        chain_px = [float(np.sqrt(np.mean(np.sum(r**2, axis=1)))) for r in res]
    h = best.heldout
    return [
        ViewResidual(
            name=v.names[k],
            file=v.files[k],
            spread_rot_deg=float(flags.rot_dev_deg[k]),
            spread_trans_mm=float(flags.trans_dev_mm[k]),
            pnp_rmse_px=pnp_px[k],
            chain_rmse_px=chain_px[k],
            heldout_rot_deg=None if h is None else float(h.rot_err_deg[k]),
            heldout_trans_mm=None if h is None else float(h.trans_err_mm[k]),
            heldout_px=None if h is None or h.rmse_px is None else float(h.rmse_px[k]),
            limit_rot_deg=float(flags.rot_limit_deg[k]) if judged else None,
            limit_trans_mm=float(flags.trans_limit_mm[k]) if judged else None,
            flag_rot=bool(flags.rot_flagged[k]),
            flag_trans=bool(flags.trans_flagged[k]),
        )
        for k in range(n)
    ]
