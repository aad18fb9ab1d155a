"""From a data set on disk to a chosen, checked calibration: the engine of ``handeye calibrate``.

Steps of :func:`run_pipeline`:

1. **Views.** With images and a target description, :func:`handeye.vision.detect_views` detects
   the board, settles the intrinsics and estimates ``T_cam_target`` per view; views it rejects
   are listed in ``skipped`` with their reason. Pose-only data sets use their ``T_cam_target``.
2. **Closed forms.** Every solver of :func:`handeye.calibrate_all`.
3. **Refinement** (pluggable, :data:`REFINERS`): each refiner starts from the closed form with
   the best closing-spread score (below). Built in: ``"lsq"``, the joint least squares of
   :mod:`handeye.bundle` (reprojection error with images, pose consistency without), and its
   two costs by name, ``"lsq-pose"`` and ``"lsq-reproj"``. When ``handeye.refine`` (the
   metaheuristic refinement) is importable, ``"dlh-gwo-de"`` and the other optimisers of that
   module are registered too.
4. **Accuracy** per method (:mod:`handeye.report.metrics`): the closing-transform spread on all
   views and the leave-one-view-out error (each fold re-runs the method, refiners included, on
   the other views).
5. **Choice** (``select="auto"``), the same rule on every data set: the lowest closing-spread
   score ``spread_mm / best_mm + spread_deg / best_deg`` over the methods (best = the lowest
   value of that column). The held-out errors are measured and reported but take no part in
   the choice, so they are an out-of-sample check of the chosen method and not a selection
   criterion (choosing by them would bias them optimistically). The reason is stated in
   ``PipelineResult.reason``.

With images the two refiners answer different questions: ``lsq-reproj`` is the maximum-likelihood
X if the robot poses were exact and predicts image points best (lowest held-out pixel error),
``lsq-pose`` makes the PnP poses most consistent through the chain (lowest spread). On the shared
sets they do not agree (docs/results.md); the spread rule chooses ``lsq-pose``, and
``select="lsq-reproj(<closed form>)"`` picks the other.
"""

from __future__ import annotations

import importlib.util
import time
import warnings
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from functools import partial
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handeye.bundle import refine_xy
from handeye.calibration import (
    calibrate,
    calibrate_all,
    closing_spread,
    constant_transform_estimates,
)
from handeye.errors import DatasetError, HandEyeError, HandEyeWarning, InvalidArgumentError
from handeye.geometry.averaging import mean_transform
from handeye.geometry.checks import MM_SUSPECT_M
from handeye.io.dataset import Dataset
from handeye.report.metrics import (
    HeldOut,
    closed_form_fit,
    heldout_errors,
    predict_cam_target,
    reprojection_residuals,
    spread_mm_deg,
)
from handeye.robust import robust_threshold
from handeye.solvers.registry import AXXB_METHODS

__all__ = [
    "CLOSED_FORMS",
    "REFINERS",
    "MethodResult",
    "PipelineResult",
    "RefineContext",
    "available_refiners",
    "result_to_dict",
    "run_pipeline",
    "target_from_dataset",
    "write_outputs",
]

CLOSED_FORMS: tuple[str, ...] = AXXB_METHODS + ("shah", "li")

#: Progress callback: ``progress(step, i, n)``; step is ``"detect"`` or ``"held-out"``.
Progress = Callable[[str, int, int], None]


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
        from handeye.refine import refine  # built by the refinement issue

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


@dataclass
class MethodResult:
    """One method's calibration on all views and its accuracy.

    Attributes
    ----------
    name : str
        Closed-form name, or ``"<refiner>(<closed form>)"``.
    X, Y : ndarray, shape (4, 4)
        Hand-eye and constant transforms from all views, metres.
    spread_mm, spread_deg : float
        Closing-transform spread (RMS), millimetres and degrees.
    heldout : HeldOut or None
        Leave-one-view-out errors (None if not computed).
    refined_from : str or None
        The closed form a refiner started from.
    info : dict
        Refiner details (objective, history, start and final values), empty for closed forms.
    """

    name: str
    X: NDArray
    Y: NDArray
    spread_mm: float
    spread_deg: float
    heldout: HeldOut | None = None
    refined_from: str | None = None
    info: dict[str, Any] = field(default_factory=dict)

    @property
    def heldout_px(self) -> float | None:
        """Pooled held-out reprojection RMSE, pixels (None without images)."""
        return None if self.heldout is None else self.heldout.pooled_rmse_px


@dataclass
class PipelineResult:
    """Everything ``handeye calibrate`` reports.

    Attributes
    ----------
    dataset : Dataset
        The data set as loaded.
    setup : str
    frames : tuple of str
        Names of (X, Y): ``("T_flange_cam", "T_base_target")`` or ``("T_base_cam",
        "T_flange_target")``.
    method : str
        The chosen method; ``reason`` says why.
    X, Y : ndarray, shape (4, 4)
        The chosen method's transforms, metres.
    methods : dict of str to MethodResult
    view_names : list of str
        Kept views.
    T_base_flange, T_cam_target : ndarray, shape (N, 4, 4)
        Kept views' poses, metres.
    views : list of dict
        Per kept view: residuals of the chosen method (see :func:`run_pipeline`).
    skipped : list of (str, str)
        ``(file, reason)`` of every view left out.
    intrinsics : dict or None
        ``mode``, ``K``, ``dist``, ``rmse_px`` when images were used.
    viewset : ViewSet or None
        The detections (with images).
    timings_s : dict of str to float
    suspects : list of (str, str)
        ``(file, reason)`` of kept views that disagree with the others (see
        :func:`flag_inconsistent_views`): named, not removed.
    notes : list of str
        What was asked for but not done, and why (e.g. a refiner that does not apply).
    """

    dataset: Dataset
    setup: str
    frames: tuple[str, str]
    method: str
    reason: str
    X: NDArray
    Y: NDArray
    methods: dict[str, MethodResult]
    view_names: list[str]
    T_base_flange: NDArray
    T_cam_target: NDArray
    views: list[dict[str, Any]]
    skipped: list[tuple[str, str]]
    intrinsics: dict[str, Any] | None
    viewset: Any = None
    timings_s: dict[str, float] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)
    suspects: list[tuple[str, str]] = field(default_factory=list)

    @property
    def chosen(self) -> MethodResult:
        """The chosen method's result."""
        return self.methods[self.method]


def target_from_dataset(target: dict[str, Any]):
    """A :mod:`handeye.vision` target from a :class:`~handeye.io.Dataset` target dictionary.

    The data set's target dictionaries follow :func:`handeye.vision.target_from_dict`'s schema;
    a type that cannot be detected (AprilGrid, single ArUco) or a malformed entry raises
    :class:`~handeye.errors.DatasetError`.
    """
    from handeye.vision import target_from_dict

    try:
        return target_from_dict(dict(target))
    except ValueError as exc:
        raise DatasetError(f"target: {exc}") from None


def _detect(dataset: Dataset, intrinsics: str, progress: Progress | None):
    from handeye.vision import detect_views

    target = target_from_dataset(dataset.target)
    cam = dataset.camera
    mode = intrinsics
    if mode == "auto":
        mode = "refine" if cam is not None else "estimate"
    K = cam["K"] if cam is not None else None
    dist = cam["dist"] if cam is not None else None
    if mode in ("given", "refine") and K is None:
        raise DatasetError(
            f"{dataset.name}: intrinsics {mode!r} needs a camera matrix (none given)"
        )
    cb = None if progress is None else (lambda i, n, f: progress("detect", i, n))
    vs = detect_views(dataset.image_paths, target, K=K, dist=dist, intrinsics=mode, progress=cb)
    if progress is not None:
        progress("detect", len(dataset.image_paths), len(dataset.image_paths))
    return vs


def _score_spread(methods: dict[str, Any]) -> dict[str, float]:
    """``spread_mm / best_mm + spread_deg / best_deg`` per method (anything with those fields)."""
    mm = min(m.spread_mm for m in methods.values())
    deg = min(m.spread_deg for m in methods.values())
    return {
        n: m.spread_mm / max(mm, 1e-12) + m.spread_deg / max(deg, 1e-12)
        for n, m in methods.items()
    }


def _best_closed_form(F: NDArray, C: NDArray, setup: str, names: Sequence[str]):
    """The closed form of ``names`` with the best spread score on these views (its result)."""
    res = calibrate_all(F, C, setup, names)
    score = _score_spread(res)
    return res[min(score, key=score.get)]


def run_pipeline(
    dataset: Dataset,
    *,
    methods: Sequence[str] | None = None,
    refiners: Sequence[str] = ("lsq-pose", "lsq-reproj"),
    intrinsics: str = "auto",
    heldout: bool = True,
    select: str = "auto",
    seed: int = 0,
    progress: Progress | None = None,
) -> PipelineResult:
    """Detect, calibrate with every method, refine, measure and choose.

    Parameters
    ----------
    dataset : Dataset
        From :func:`handeye.io.load_dataset`.
    methods : sequence of str, optional
        Closed forms to run (default :data:`CLOSED_FORMS`).
    refiners : sequence of str
        Names in :func:`available_refiners`; each starts from the best closed form. One that
        does not apply (``"lsq-reproj"`` without images) is not run, and the result's ``notes``
        say so and why.
    intrinsics : {"auto", "given", "estimate", "refine"}
        With images: ``"auto"`` refines the given intrinsics (distortion included) when the data
        set has a camera, else estimates them.
    heldout : bool
        Compute the leave-one-view-out errors (the costly step).
    select : str
        ``"auto"`` (see the module docstring) or a method name to force.
    seed : int
        Seed passed to stochastic refiners.
    progress : callable, optional
        ``progress(step, i, n)`` for the long steps.

    Returns
    -------
    PipelineResult
        ``views[k]`` holds ``name``, ``file``, ``pnp_rmse_px`` (images only), ``spread_rot_deg``
        and ``spread_trans_mm`` (this view's Y estimate against the mean), ``chain_rmse_px``
        (board predicted through the chain with the chosen X, Y), ``heldout_px``,
        ``heldout_rot_deg``, ``heldout_trans_mm`` (chosen method, view held out).
    """
    timings: dict[str, float] = {}
    setup = dataset.setup
    names = tuple(methods) if methods is not None else CLOSED_FORMS
    all_refiners = available_refiners()
    for r in refiners:
        if r not in all_refiners:
            raise HandEyeError(
                f"refiner {r!r} is not available; available: {', '.join(sorted(all_refiners))}"
            )
    _check_select(select, names, refiners)
    F = dataset.T_base_flange
    skipped: list[tuple[str, str]] = []
    # What the reader skipped or assumed (dropped samples, zero distortion, ...) reaches the user.
    notes: list[str] = [f"data set: {n}" for n in dataset.notes]
    intr = None
    vs = None
    ctx = RefineContext(seed=seed)
    view_names = list(dataset.view_names)
    files: list[str | None] = [None] * len(view_names)
    t0 = time.perf_counter()
    if dataset.image_paths is not None and dataset.target is not None:
        vs = _detect(dataset, intrinsics, progress)
        kept = [int(i) for i in vs.kept]
        F = F[kept]
        C = vs.T_cam_target
        view_names = [view_names[i] for i in kept]
        files = [str(dataset.image_paths[i]) for i in kept]
        skipped = [(Path(f).name, r) for f, r in vs.skipped]
        intr = {
            "mode": vs.intrinsics_mode,
            "K": vs.K,
            "dist": vs.dist,
            "rmse_px": vs.intrinsics_rmse_px,
            "image_size": vs.image_size,
        }
        ctx = RefineContext(
            [d.object_points for d in vs.detections], list(vs.uv), vs.K, vs.dist, seed
        )
    elif dataset.T_cam_target is not None:
        C = dataset.T_cam_target
    else:
        raise DatasetError(
            f"{dataset.name}: neither camera poses nor images with a target description"
        )
    timings["detect"] = time.perf_counter() - t0
    _check_metres(F, C, dataset.name)
    if len(F) < 3:
        raise HandEyeError(f"{dataset.name}: {len(F)} usable views, need at least 3")

    with warnings.catch_warnings(record=True) as caught:
        # Soft problems the solvers report (few views, narrow axes, a linear method's repair)
        # arrive once per method and held-out fold: gathered into the result's notes instead.
        warnings.simplefilter("always")
        t0 = time.perf_counter()
        closed = calibrate_all(F, C, setup, names)
        results: dict[str, MethodResult] = {}
        for n, r in closed.items():
            results[n] = MethodResult(n, r.X, r.Y, r.spread_mm, r.spread_deg)
        timings["closed_forms"] = time.perf_counter() - t0
        setup_note = _check_setup_fits(F, C, setup, results)
        if setup_note:
            notes.insert(0, setup_note)

        with_px = ctx.uv is not None
        kw = {}
        if with_px:
            kw = {"object_points": ctx.object_points, "uv": ctx.uv, "K": ctx.K, "dist": ctx.dist}
        n_steps = len(names) + len(refiners) - (0 if with_px else refiners.count("lsq-reproj"))
        step = [0]

        def ho_progress(i: int, n: int) -> None:
            if progress is not None:
                progress("held-out", step[0] * n + i, n_steps * n)

        do_heldout = heldout and len(F) >= 4
        t0 = time.perf_counter()
        if do_heldout:
            for n in names:
                results[n].heldout = heldout_errors(
                    F, C, setup, closed_form_fit(n, setup), progress=ho_progress, **kw
                )
                step[0] += 1

        # The refiners start from the closed form with the best in-sample spread score: no held-out
        # figure enters the start (or the choice below).
        closed_score = _score_spread({k: results[k] for k in names})
        start = min(names, key=closed_score.get)
        for rname in refiners:
            refiner = all_refiners[rname]
            try:
                X, Y, info = refiner(F, C, results[start].X, results[start].Y, setup, ctx)
            except NotApplicable as exc:
                notes.append(f"refiner {rname} not run: {exc}")
                continue
            s_mm, s_deg = spread_mm_deg(F, C, X, setup)
            label = f"{rname}({start})"
            m = MethodResult(label, X, Y, s_mm, s_deg, refined_from=start, info=info)
            if do_heldout:

                def fit(Ft, Ct, train, _r=refiner):
                    # The whole method is re-run on the fold, the choice of its start included.
                    r0 = _best_closed_form(Ft, Ct, setup, names)
                    X_, Y_, _ = _r(Ft, Ct, r0.X, r0.Y, setup, ctx.subset(train))
                    return X_, Y_

                m.heldout = heldout_errors(F, C, setup, fit, progress=ho_progress, **kw)
                step[0] += 1
            results[label] = m
    timings["refine_and_heldout"] = time.perf_counter() - t0
    notes.extend(_gather_warnings(caught))
    if progress is not None and do_heldout:
        progress("held-out", n_steps * len(F), n_steps * len(F))

    if select != "auto":
        if select not in results:
            raise HandEyeError(f"select: unknown method {select!r}; have {', '.join(results)}")
        chosen, reason = select, f"{select}: chosen by the user"
    else:
        score = _score_spread(results)
        chosen = min(score, key=score.get)
        m = results[chosen]
        reason = (
            f"{chosen}: lowest closing spread ({m.spread_mm:.2f} mm / {m.spread_deg:.3f} deg, "
            f"score spread_mm/best_mm + spread_deg/best_deg = {score[chosen]:.3f})"
        )
        if not with_px:
            reason += "; no images, so no pixel error"
        elif do_heldout:
            px_best = min(results, key=lambda k: results[k].heldout_px)
            reason += (
                f"; held-out errors not used for the choice: {m.heldout_px:.3f} px "
                f"(lowest: {px_best} {results[px_best].heldout_px:.3f} px)"
            )
        else:
            reason += "; held-out error not computed"
    best = results[chosen]

    spread = closing_spread(F, C, best.X, setup)
    ang, dist = spread.rot_dev_rad, spread.trans_dev_m
    chain_px = None
    if with_px:
        res = reprojection_residuals(
            predict_cam_target(F, best.X, best.Y, setup),
            ctx.object_points,
            ctx.uv,
            ctx.K,
            ctx.dist,
        )
        chain_px = [float(np.sqrt(np.mean(np.sum(r**2, axis=1)))) for r in res]
    views = []
    for k, name in enumerate(view_names):
        v: dict[str, Any] = {
            "name": name,
            "file": files[k],
            "spread_rot_deg": float(np.degrees(ang[k])),
            "spread_trans_mm": float(1e3 * dist[k]),
        }
        if vs is not None:
            v["pnp_rmse_px"] = float(vs.reproj_rmse_px[k])
            v["chain_rmse_px"] = chain_px[k]
        if best.heldout is not None:
            h = best.heldout
            v["heldout_rot_deg"] = float(h.rot_err_deg[k])
            v["heldout_trans_mm"] = float(h.trans_err_mm[k])
            v["heldout_px"] = None if h.rmse_px is None else float(h.rmse_px[k])
        views.append(v)
    suspects = flag_inconsistent_views(views, with_px)
    for v in views:
        v["suspect"] = suspects.get(v["file"] or v["name"])
    frames = (
        ("T_flange_cam", "T_base_target")
        if setup == "eye_in_hand"
        else (
            "T_base_cam",
            "T_flange_target",
        )
    )
    return PipelineResult(
        dataset=dataset,
        setup=setup,
        frames=frames,
        method=chosen,
        reason=reason,
        X=best.X,
        Y=best.Y,
        methods=results,
        view_names=view_names,
        T_base_flange=F,
        T_cam_target=C,
        views=views,
        skipped=skipped,
        intrinsics=intr,
        viewset=vs,
        timings_s=timings,
        notes=notes,
        suspects=list(suspects.items()),
    )


#: A view is suspect when its residual exceeds max(SUSPECT_RATIO x median, median +
#: SUSPECT_K * 1.4826 * MAD) over the views.
SUSPECT_K = 3.5
SUSPECT_RATIO = 2.0


def _check_metres(F: NDArray, C: NDArray, name: str) -> None:
    """Refuse poses whose translations look like millimetres: the result would be 1000x off."""
    f = float(np.median(np.linalg.norm(F[:, :3, 3], axis=1)))
    c = float(np.median(np.linalg.norm(C[:, :3, 3], axis=1)))
    if max(f, c) > MM_SUSPECT_M:
        raise DatasetError(
            f"{name}: the median translation is {f:.0f} for the robot poses and {c:.0f} for the "
            "camera poses; handeye works in metres and these look like millimetres: convert them, "
            "or state the unit in the native format's pose convention (length_unit: mm)"
        )


def _check_setup_fits(F: NDArray, C: NDArray, setup: str, results: dict) -> str | None:
    """A note when the data fit the other setup far better: the commonest mix-up (eye-in-hand
    data calibrated as eye-to-hand or the reverse) otherwise gives a plausible-looking X."""
    other = "eye_to_hand" if setup == "eye_in_hand" else "eye_in_hand"
    try:
        alt = calibrate(F, C, other, "park")
    except HandEyeError:
        return None
    best_mm = min(r.spread_mm for r in results.values())
    best_deg = min(r.spread_deg for r in results.values())
    if alt.spread_mm < 0.2 * best_mm and alt.spread_deg < 0.5 * best_deg:
        return (
            f"setup check: these poses fit {other} far better than {setup} (Park's closing "
            f"spread {alt.spread_mm:.3g} mm / {alt.spread_deg:.3g} deg against the best "
            f"{best_mm:.3g} mm / {best_deg:.3g} deg here); is the setup right?"
        )
    return None


def _check_select(select: str, names: Sequence[str], refiners: Sequence[str]) -> None:
    """Validate the requested method before any work: a closed form or ``refiner(closed)``."""
    if select == "auto" or select in names:
        return
    for r in refiners:
        if (
            select.startswith(f"{r}(")
            and select.endswith(")")
            and select[len(r) + 1 : -1] in names
        ):
            return
    raise InvalidArgumentError(
        f"method: unknown {select!r}; choose 'auto', a closed form ({', '.join(names)}) or "
        f"'<refiner>(<closed form>)' with a refiner of this run ({', '.join(refiners)})"
    )


def _gather_warnings(caught) -> list[str]:
    """HandEyeWarnings as notes, one per kind with its count; other warnings are re-raised."""
    kinds: dict[str, list[str]] = {}
    for w in caught:
        if issubclass(w.category, HandEyeWarning):
            kinds.setdefault(str(w.message).split("(")[0].strip(), []).append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return [
        f"{msgs[0]} [reported {len(msgs)} times over the methods and held-out folds]"
        if len(msgs) > 1
        else msgs[0]
        for msgs in kinds.values()
    ]


def flag_inconsistent_views(views: list[dict[str, Any]], with_px: bool) -> dict[str, str]:
    """Views whose residuals under the chosen calibration stand out from the others.

    With images the test is the reprojection RMSE of the board's points predicted through the
    robot chain (``chain_rmse_px``): a bad robot pose or a wrong detection shows there, while
    PnP's depth error, which inflates the pose-based spread of oblique or distant views, does
    not. Without images it is the view's deviation of the constant transform (mm and deg).
    Returns ``{file: reason}``; the views stay in the calibration, for the user to judge.
    """
    if len(views) < 5:
        return {}
    if with_px:
        tests = [("chain_rmse_px", "reprojection RMSE through the robot chain", "px")]
    else:
        tests = [
            ("spread_trans_mm", "deviation of the constant transform", "mm"),
            ("spread_rot_deg", "rotation deviation of the constant transform", "deg"),
        ]
    found: dict[str, list[str]] = {}
    for key, what, unit in tests:
        vals = np.array([v[key] for v in views], dtype=float)
        rule = robust_threshold(vals, k=SUSPECT_K, ratio=SUSPECT_RATIO)
        for v, x in zip(views, vals, strict=True):
            if x > rule.threshold:
                found.setdefault(v["file"] or v["name"], []).append(
                    f"{what} {x:.3g} {unit} > limit {rule.threshold:.3g} {unit} (median "
                    f"{rule.median:.3g}, MAD {rule.mad:.3g})"
                )
    check = "robot pose and image" if with_px else "robot pose and target pose"
    return {k: "; ".join(r) + f"; kept: check this view's {check}" for k, r in found.items()}


def _num(v: Any) -> Any:
    """JSON-safe: NaN and infinity become None."""
    if v is None:
        return None
    f = float(v)
    return f if np.isfinite(f) else None


def result_to_dict(result: PipelineResult) -> dict[str, Any]:
    """The ``result.json`` content (metres for X and Y; mm, deg, px where the key says so)."""
    methods = {}
    for n, m in result.methods.items():
        h = m.heldout
        methods[n] = {
            "X": m.X.tolist(),
            "Y": m.Y.tolist(),
            "spread_mm": _num(m.spread_mm),
            "spread_deg": _num(m.spread_deg),
            "heldout_px": _num(m.heldout_px),
            "heldout_mm": None if h is None else _num(h.trans_rms_mm),
            "heldout_deg": None if h is None else _num(h.rot_rms_deg),
            "refined_from": m.refined_from,
        }
        if m.info:
            methods[n]["refinement"] = {
                "objective": m.info.get("objective"),
                "start": _num(m.info.get("start")),
                "final": _num(m.info.get("final")),
                "nfev": m.info.get("nfev"),
            }
    intr = None
    if result.intrinsics is not None:
        i = result.intrinsics
        intr = {
            "mode": i["mode"],
            "K": np.asarray(i["K"]).tolist(),
            "dist": np.asarray(i["dist"]).tolist(),
            "rmse_px": _num(i["rmse_px"]),
            "image_size": list(i["image_size"]) if i.get("image_size") else None,
        }
    views = [
        {k: (_num(v) if isinstance(v, float) else v) for k, v in x.items()} for x in result.views
    ]
    return {
        "dataset": {"name": result.dataset.name, "source": str(result.dataset.source)},
        "setup": result.setup,
        "frames": {"X": result.frames[0], "Y": result.frames[1]},
        "method": result.method,
        "reason": result.reason,
        "X": result.X.tolist(),
        "Y": result.Y.tolist(),
        "methods": methods,
        "views": views,
        "skipped": [{"file": f, "reason": r} for f, r in result.skipped],
        "intrinsics": intr,
        "timings_s": result.timings_s,
        "notes": list(result.notes),
        "suspects": [{"file": f, "reason": r} for f, r in result.suspects],
    }


def write_outputs(
    result: PipelineResult, out_dir: str | Path, frames=None, html: bool = True
) -> dict[str, Path]:
    """Write ``result.json``, the ROS files (:func:`handeye.io.ros.write_ros_files`) and
    ``report.html`` into ``out_dir``; returns the written paths by kind."""
    import json

    from handeye.io.ros import write_ros_files

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"json": out / "result.json"}
    paths["json"].write_text(json.dumps(result_to_dict(result), indent=2), encoding="utf-8")
    paths.update(write_ros_files(result.X, result.setup, out, frames, result.dataset.name))
    if html:
        from handeye.report.html import write_html

        paths["html"] = write_html(result, out / "report.html")
    return paths
