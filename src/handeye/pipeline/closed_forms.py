"""The closed-form stage: every solver of :func:`handeye.calibrate_all` on the kept views."""

from __future__ import annotations

import warnings
from collections.abc import Callable, Sequence

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.evaluation import ClosedFormFit
from handeye.calibration.leave_one_out import FoldResult, calibrate_leave_one_out
from handeye.calibration.moments import solve_xy
from handeye.calibration.solve import closing_spread
from handeye.errors import HandEyeError, HandEyeWarning
from handeye.parallel import TaskPool, map_tasks
from handeye.pipeline.records import MethodResult
from handeye.pipeline.selection import score_spread
from handeye.setup import Setup
from handeye.solvers.motions import pair_indices
from handeye.solvers.registry import CLOSED_FORMS, MOMENT_FORMS, get_solver

__all__ = [
    "CLOSED_FORMS",
    "ClosedFormSweeps",
    "SPREAD_PAIRS_VIEWS",
    "best_closed_form",
    "best_closed_form_folds",
    "closed_form_methods",
    "pairing",
]

#: ``progress(i, n)``, called before fold i of n of a leave-one-out sweep.
FoldProgress = Callable[[int, int], None]

#: From this many views on, the closed forms pair the views by ``pairs="spread"`` (about
#: N log2 N pairs) instead of all N(N-1)/2: see :func:`pairing` for the measured trade-off.
SPREAD_PAIRS_VIEWS = 2000


def pairing(n_views: int) -> tuple[str, str | None]:
    """The pairing of the closed forms for ``n_views`` views, and the note that says so.

    All pairs cost O(N^2) motions per closed form; at 2000 views (2 million motions) one
    all-pairs Park solve takes several seconds and the stage runs every closed form and the
    checks, while ``"spread"``'s X is within a few percent of all pairs' error against the
    truth in simulation (both measured by ``benchmarks/bench_calibrate_memory.py``).
    """
    if n_views < SPREAD_PAIRS_VIEWS:
        return "all", None
    m = len(pair_indices(n_views, "spread"))
    return "spread", (
        f"{n_views} views: the closed forms use {m:,} spread pairs (pairs='spread') instead of "
        f"all {n_views * (n_views - 1) // 2:,}, at a small accuracy cost measured in simulation"
    )


def closed_form_methods(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    setup: Setup,
    names: Sequence[str],
    pairs: str = "all",
) -> dict[str, MethodResult]:
    """Each closed form of ``names`` on all views, by name (no held-out errors yet), as
    :func:`handeye.calibrate_all` finds them: the input's soft warnings once (the first
    method's), no checks of the results (the pipeline runs its own)."""
    F, C = T_base_flange, T_cam_target
    out = {}
    with warnings.catch_warnings():
        for k, name in enumerate(names):
            if k:
                warnings.simplefilter("ignore", HandEyeWarning)
            X, Y = solve_xy(F, C, setup, get_solver(name).name, pairs)
            s = closing_spread(F, C, X, setup)
            out[name] = MethodResult(name, X, Y, s.trans_rms_mm, s.rot_rms_deg)
    return out


def best_closed_form(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    setup: Setup,
    names: Sequence[str],
    pairs: str = "all",
) -> MethodResult:
    """The closed form of ``names`` with the best spread score on these views."""
    res = closed_form_methods(T_base_flange, T_cam_target, setup, names, pairs)
    score = score_spread(res)
    return res[min(score, key=score.__getitem__)]


class ClosedFormSweeps:
    """Every closed form's leave-one-view-out folds of one run's views (all pairs), each
    method's sweep computed once (:func:`handeye.calibration.calibrate_leave_one_out`) and shared
    by the stages that need it: the closed forms' held-out errors and the refiners' fold starts.

    It is a :data:`~handeye.calibration.evaluation.FitFunction` factory: :meth:`fit` gives the
    closed form ``method`` whose :meth:`all_folds` reads the shared sweep.
    """

    def __init__(self, setup: Setup) -> None:
        self.setup = setup
        self._folds: dict[str, list[FoldResult]] = {}

    def folds(
        self, F: NDArray, C: NDArray, method: str, progress: FoldProgress | None = None
    ) -> list[FoldResult]:
        """Per view i of F, C (N, 4, 4), metres: the closed form ``method`` on every view but i,
        or its error; computed on the first call for ``method`` (F, C are the run's views),
        calling ``progress(i, n)`` before fold i of n."""
        if method not in self._folds:
            self._folds[method] = calibrate_leave_one_out(F, C, self.setup, method, progress)
        return self._folds[method]

    def prepare(
        self,
        F: NDArray,
        C: NDArray,
        methods: Sequence[str],
        workers: int | TaskPool,
        progress: FoldProgress | None = None,
    ) -> None:
        """Compute the sweeps of ``methods`` not computed yet, one task per method over
        ``workers`` processes (:func:`handeye.parallel.map_tasks`; the same folds as
        :meth:`folds` gives one by one), ``progress(i, n)`` as methods finish."""
        # The AX = YB forms solve each fold over its views (no moments): the longest tasks,
        # started first so that no worker is left with one at the end.
        todo = [m for m in methods if m not in self._folds]
        todo.sort(key=lambda m: m in MOMENT_FORMS)
        tasks = [(F, C, self.setup, m) for m in todo]
        done = map_tasks(calibrate_leave_one_out, tasks, workers, progress)
        self._folds.update(zip(todo, done, strict=True))

    def best(self, F: NDArray, C: NDArray, names: Sequence[str]) -> list[FoldResult]:
        """:func:`best_closed_form_folds` of ``names`` on F, C from this sweep, computed once."""
        key = "best:" + ",".join(names)
        if key not in self._folds:
            self._folds[key] = best_closed_form_folds(F, C, self.setup, names, self)
        return self._folds[key]

    def fit(self, method: str, pairs: str = "all") -> ClosedFormFit:
        """The closed form ``method`` as a fit whose folds come from this sweep (all pairs)."""
        return _SweptFit(method, self, pairs)


class _SweptFit(ClosedFormFit):
    """A :class:`ClosedFormFit` whose leave-one-out folds come from a shared sweep."""

    def __init__(self, method: str, sweeps: ClosedFormSweeps, pairs: str) -> None:
        super().__init__(method, sweeps.setup, pairs)
        self.sweeps = sweeps

    def all_folds(
        self, F: NDArray, C: NDArray, progress: FoldProgress | None = None
    ) -> list[FoldResult] | None:
        """The shared sweep's folds of this method; None unless all pairs."""
        if self.pairs != "all":
            return None
        return self.sweeps.folds(F, C, self.method, progress)


def best_closed_form_folds(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    setup: Setup,
    names: Sequence[str],
    sweeps: ClosedFormSweeps | None = None,
) -> list[FoldResult]:
    """Per leave-one-view-out fold i: the (X, Y) of :func:`best_closed_form` (all pairs) on every
    view but i, or the error it raises, at O(N) closed-form work per fold.

    Each closed form's folds come from :func:`handeye.calibration.calibrate_leave_one_out`
    (equal to solving the fold alone up to rounding), read from ``sweeps`` where the run has
    computed them, and the best is chosen by the same spread score on the fold's views. As
    :func:`handeye.calibrate_all` does, a fold fails with the first method's error, and only the
    first method's soft warnings are issued.
    """
    sweeps = ClosedFormSweeps(setup) if sweeps is None else sweeps
    per_method = []
    for k, name in enumerate(names):
        with warnings.catch_warnings():
            if k:
                warnings.simplefilter("ignore", HandEyeWarning)
            per_method.append(sweeps.folds(T_base_flange, T_cam_target, name))
    idx = np.arange(len(T_base_flange))
    out: list[FoldResult] = []
    for i in idx:
        fold = [m[i] for m in per_method]
        err = next((f for f in fold if isinstance(f, HandEyeError)), None)
        if err is not None:
            out.append(err)
            continue
        keep = idx != i
        methods = {}
        for n, f in zip(names, fold, strict=True):
            assert not isinstance(f, HandEyeError)  # none failed: checked above
            sp = closing_spread(T_base_flange[keep], T_cam_target[keep], f[0], setup)
            methods[n] = MethodResult(n, f[0], f[1], sp.trans_rms_mm, sp.rot_rms_deg)
        score = score_spread(methods)
        out.append(fold[list(names).index(min(score, key=score.__getitem__))])
    return out
