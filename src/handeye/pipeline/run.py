""":func:`run_pipeline`: the stages of ``handeye calibrate`` in order."""

from __future__ import annotations

import time
import warnings
from collections.abc import Sequence
from dataclasses import replace

from handeye.calibration.evaluation import KFOLD_VIEWS
from handeye.errors import DatasetError, HandEyeWarning
from handeye.io.dataset import Dataset
from handeye.parallel import TaskPool
from handeye.pipeline.checks import (
    MAX_MOUNT_M,
    SETUP_CHECK,
    check_duplicates,
    check_plausible,
    check_poses,
    check_setup_fits,
    mark_suspects,
    scale_error,
    warnings_as_notes,
)
from handeye.pipeline.closed_forms import ClosedFormSweeps, closed_form_methods, pairing
from handeye.pipeline.evaluate import HeldOutRuns, fold_workers, view_residuals
from handeye.pipeline.inputs import Inputs, load_inputs
from handeye.pipeline.records import MethodResult, PipelineResult, Progress
from handeye.pipeline.refinement import check_refiners, refine_method, refined_fit
from handeye.pipeline.robust_stage import check_robust, drop_outlier_views
from handeye.pipeline.selection import check_select, choose, credible, score_spread
from handeye.pipeline.uncertainty import method_uncertainty
from handeye.pipeline.verdict import judge
from handeye.refine import REFINERS, NotApplicable
from handeye.refine.robust_loss import check_loss
from handeye.setup import Setup
from handeye.solvers.registry import CLOSED_FORMS

__all__ = ["DEFAULT_REFINERS", "run_pipeline"]

#: The refiners a run starts from the best closed form by default.
DEFAULT_REFINERS = ("lsq-pose", "lsq-reproj", "ml")


def run_pipeline(
    dataset: Dataset,
    *,
    methods: Sequence[str] | None = None,
    refiners: Sequence[str] = DEFAULT_REFINERS,
    intrinsics: str = "auto",
    heldout: bool = True,
    select: str = "auto",
    seed: int = 0,
    progress: Progress | None = None,
    max_mount_m: float = MAX_MOUNT_M,
    robust: str = "ransac",
    loss: str = "linear",
    jobs: int | None = None,
    cache: bool = False,
) -> PipelineResult:
    """Detect, calibrate with every method, refine, measure and choose.

    Parameters
    ----------
    dataset : Dataset
        From :func:`handeye.io.load_dataset`.
    methods : sequence of str, optional
        Closed forms to run (default :data:`CLOSED_FORMS`).
    refiners : sequence of str
        Names in :data:`handeye.refine.REFINERS`; each starts from the best closed form. One that
        does not apply (``"lsq-reproj"`` without images) is not run, and the result's ``notes``
        say so and why.
    intrinsics : {"auto", "given", "estimate", "refine"}
        With images: ``"auto"`` refines the given intrinsics (distortion included) when the data
        set has a camera, else estimates them.
    heldout : bool
        Compute the leave-one-view-out errors (the costly step).
    select : str
        ``"auto"`` (see :mod:`handeye.pipeline.selection`) or a method name to force.
    seed : int
        Seed passed to stochastic refiners.
    progress : callable, optional
        ``progress(step, i, n)`` for the long steps.
    max_mount_m : float
        Largest plausible distance of the flange-mounted frame from the flange, metres (see
        :func:`handeye.pipeline.checks.check_plausible`).
    robust : {"ransac", "lmeds", "none"}
        Leave out the views that do not fit the others before calibrating (see
        :mod:`handeye.pipeline.robust_stage`): each view's closing deviation is judged against
        its own noise (robot noise through its lever arm plus, with images, its PnP covariance),
        so that on clean captures a good view is left out with probability 0.1 %; the run's
        notes and ``skipped`` name every view left out with its score and the threshold.
        ``"none"`` keeps every view (suspects are named either way). When the stage leaves
        nothing out and repairs nothing, the result equals that of ``"none"``.
    loss : {"linear", "huber", "cauchy"}
        The least-squares refiners' loss (:mod:`handeye.refine.robust_loss`): least squares,
        or an M-estimator whose scale is estimated, against bad views kept; its own option,
        independent of ``robust``.
    jobs : int, optional
        Processes detecting the images and computing the held-out folds (None or 0: every
        core, for the folds from :data:`~handeye.pipeline.evaluate.PARALLEL_FOLD_VIEWS` views
        on; 1: this process alone); the result does not depend on it.
    cache : bool
        Look up and store each image's detection by its content (the target and detect options
        in the key) in :func:`handeye.vision.detection_cache.default_cache_dir` (``handeye
        calibrate`` does unless ``--no-cache``).

    Returns
    -------
    PipelineResult
        ``views`` holds one :class:`ViewResidual` per kept view under the chosen method.
    """
    names = tuple(methods) if methods is not None else CLOSED_FORMS
    check_refiners(refiners)
    check_robust(robust)
    check_loss(loss)
    check_select(select, names, refiners)
    # What the reader skipped or assumed (dropped samples, zero distortion, ...) reaches the user.
    notes = [f"data set: {n}" for n in dataset.notes]
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    inputs = _load_inputs(dataset, intrinsics, seed, progress, notes, jobs, cache)
    timings["detect"] = time.perf_counter() - t0
    F, C, setup = inputs.views.T_base_flange, inputs.views.T_cam_target, dataset.setup
    check_poses(F, C, dataset.name, inputs.skipped)
    check_duplicates(F, C, inputs.views.names)
    inputs, robust_note = drop_outlier_views(inputs, setup, robust, seed)
    if robust_note:
        notes.append(robust_note)
    inputs = replace(inputs, loss=loss)
    F, C = inputs.views.T_base_flange, inputs.views.T_cam_target
    runs = _heldout_runs(inputs, setup, len(names), refiners, progress, jobs) if heldout else None
    with warnings.catch_warnings(record=True) as caught:
        # Soft problems the solvers report (few views, narrow axes, a linear method's repair)
        # arrive once per method and held-out fold: gathered into the result's notes instead.
        warnings.simplefilter("always")
        try:
            results = _calibrate(inputs, setup, names, refiners, runs, notes, timings, max_mount_m)
        except DatasetError as exc:
            # What the reader noticed (a header at odds with the convention, ...) is often the
            # cause of a refusal: it goes with it instead of being lost.
            if not dataset.notes:
                raise
            raise DatasetError(f"{exc}; note that {'; '.join(dataset.notes)}") from exc
        finally:
            if runs is not None:
                runs.close()  # the workers, also when a stage failed
    notes.extend(warnings_as_notes(caught, len(inputs.views.T_base_flange)))
    if runs is not None:
        runs.finish()
    chosen, reason = choose(results, select, inputs.with_px, runs is not None)
    best = results[chosen]
    scale_msg = scale_error(F, C, setup, best.X, dataset.target)
    if scale_msg:
        notes.append(scale_msg)
    scales = next(
        (m.info["noise_values"] for n, m in results.items() if n.startswith("ml(")), None
    )
    views, suspects = mark_suspects(view_residuals(inputs, best, setup, scales), inputs.with_px)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the resamples' soft warnings are the input's own
        alternatives = {n: results[n] for n in credible(results, chosen, inputs.with_px)}
        u = method_uncertainty(
            best, F, C, setup, inputs.context, seed, pairs=pairing(len(F))[0],
            intrinsics=inputs.intrinsics, alternatives=alternatives, progress=progress,
        )  # fmt: skip
    timings["uncertainty"] = time.perf_counter() - t0
    return PipelineResult(
        dataset=dataset,
        setup=setup,
        frames=setup.frames,
        method=chosen,
        reason=reason,
        X=best.X,
        Y=best.Y,
        methods=results,
        view_names=inputs.views.names,
        T_base_flange=F,
        T_cam_target=C,
        views=views,
        skipped=inputs.skipped,
        intrinsics=inputs.intrinsics,
        viewset=inputs.viewset,
        timings_s=timings,
        notes=notes,
        suspects=suspects,
        viewset_rows=inputs.views.rows,
        uncertainty=u,
        verdict=judge(
            u,
            len(suspects),
            model_error=scale_msg,
            wrong_setup=next((n for n in notes if n.startswith(SETUP_CHECK)), None),
        ),
    )


def _heldout_runs(
    inputs: Inputs,
    setup: Setup,
    n_closed: int,
    refiners: Sequence[str],
    progress: Progress | None,
    jobs: int | None,
) -> HeldOutRuns | None:
    """The held-out stage of ``n_closed`` closed forms and the ``refiners`` that apply, one
    pool of :func:`~handeye.pipeline.evaluate.fold_workers` processes for all their folds;
    None with fewer than 4 views."""
    v = inputs.views
    if len(v) < 4:
        return None
    n_runs = n_closed + len(refiners)
    n_runs -= 0 if inputs.with_px else sum(REFINERS[r].needs_images for r in refiners)
    workers = fold_workers(len(v), jobs)
    pool = TaskPool(workers) if workers > 1 else 1
    F, C = v.T_base_flange, v.T_cam_target
    return HeldOutRuns(F, C, setup, inputs.context, n_runs, progress, workers=pool)


def _load_inputs(
    dataset: Dataset,
    intrinsics: str,
    seed: int,
    progress: Progress | None,
    notes: list[str],
    jobs: int | None = None,
    cache: bool = False,
) -> Inputs:
    """:func:`load_inputs`, its soft problems (a camera stated for another image size, a
    legacy board layout, ...) added to ``notes`` like the solvers' instead of warning."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HandEyeWarning)
        inputs = load_inputs(dataset, intrinsics, seed, progress, jobs=jobs, cache=cache)
    notes.extend(warnings_as_notes(caught))
    return inputs


def _calibrate(
    inputs: Inputs,
    setup: Setup,
    names: Sequence[str],
    refiners: Sequence[str],
    runs: HeldOutRuns | None,
    notes: list[str],
    timings: dict[str, float],
    max_mount_m: float = MAX_MOUNT_M,
) -> dict[str, MethodResult]:
    """Closed forms, then each refiner from the best of them, each with its held-out errors
    (their folds over the processes ``runs`` holds).

    Adds the setup check's note at the front of ``notes`` and a note per refiner that does not
    apply at the end.
    """
    F, C, ctx = inputs.views.T_base_flange, inputs.views.T_cam_target, inputs.context
    pairs, pairs_note = pairing(len(F))
    if pairs_note:
        notes.append(pairs_note)
    t0 = time.perf_counter()
    results = closed_form_methods(F, C, setup, names, pairs)
    timings["closed_forms"] = time.perf_counter() - t0
    setup_note = check_setup_fits(F, C, setup, results)
    if setup_note:
        notes.insert(0, setup_note)
    # The refiners start from the closed form with the best in-sample spread score: no held-out
    # figure enters the start (or the choice). A start that cannot be this setup's X stops here.
    closed_score = score_spread({k: results[k] for k in names})
    start = results[min(names, key=closed_score.__getitem__)]
    check_plausible(F, C, setup, start, max_mount_m)
    t0 = time.perf_counter()
    sweeps = ClosedFormSweeps(setup)  # each closed form's folds, computed once for every stage
    workers = 1 if runs is None else runs.workers
    if runs is not None:
        if runs.n_workers > 1 and pairs == "all" and len(F) < KFOLD_VIEWS:  # else in blocks
            sweeps.prepare(F, C, names, workers, runs.whole_runs)
        for n in names:
            results[n].heldout = runs.run(sweeps.fit(n, pairs))
    for rname in refiners:
        try:
            m = refine_method(rname, F, C, setup, start, ctx)
        except NotApplicable as exc:
            notes.append(f"refiner {rname} not run: {exc}")
            continue
        if runs is not None:
            # ml's folds hold the noise scales estimated on all views fixed: nuisance
            # parameters, and re-estimating them would multiply each fold's cost by the
            # variance-component iterations.
            fold_ctx = replace(ctx, noise=m.info["noise_values"]) if rname == "ml" else ctx
            fit = refined_fit(rname, setup, names, fold_ctx, pairs, sweeps, (m.X, m.Y), workers)
            m.heldout = runs.run(fit)
        results[m.name] = m
    timings["refine_and_heldout"] = time.perf_counter() - t0
    return results
