"""Every leave-one-view-out fold of :func:`handeye.calibrate` at O(N) work per fold."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.calibration.moments import solve_from_moments
from handeye.calibration.solve import solve_closed_form
from handeye.errors import HandEyeError, InvalidArgumentError
from handeye.geometry.checks import check_pose_pairs, check_transforms
from handeye.setup import Setup
from handeye.solvers.diagnostics import DIAGNOSTIC_MOMENTS
from handeye.solvers.folds import Folds, leave_one_out
from handeye.solvers.motions import motions_from_poses
from handeye.solvers.registry import MOMENT_FORMS, get_solver
from handeye.solvers.unknown_scale import SCALE_MOMENTS

__all__ = ["FoldResult", "calibrate_leave_one_out"]

#: A fold's outcome in :func:`calibrate_leave_one_out`: (X, Y), or the error calibrate raised.
FoldResult = tuple[NDArray[np.float64], NDArray[np.float64]] | HandEyeError


def calibrate_leave_one_out(
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    setup: Setup | str = Setup.EYE_IN_HAND,
    method: str = "park",
    progress: Callable[[int, int], None] | None = None,
) -> list[FoldResult]:
    """:func:`calibrate` with ``pairs="all"`` on every leave-one-view-out fold, at O(N) per fold.

    Fold i calibrates on every view but i. Its all-pairs motions are those of the full set that
    do not touch view i, so the AX = XB solvers run from the all-pairs moments minus those of
    view i's N - 1 pairs (:mod:`handeye.solvers.folds`), and the AX = YB solvers on the fold's
    views with the fold's diagnostics formed the same way: O(N) work per fold, O(N^2) for all,
    where re-solving each fold costs O(N^2) each. A fold whose near-pi quaternion signs would
    change is solved alone. Each fold issues the soft warnings about its input that
    :func:`calibrate` would (:class:`~handeye.errors.HandEyeWarning`), not the checks of its
    result: a fold's X serves one prediction.

    Parameters
    ----------
    T_base_flange : array_like, shape (N, 4, 4)
        Pose of the flange in the robot base, one per view (metres), N >= 4.
    T_cam_target : array_like, shape (N, 4, 4)
        Pose of the target in the camera, one per view (metres).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    method : str
        A closed form of :data:`~handeye.solvers.CLOSED_FORMS`.
    progress : callable, optional
        Called as ``progress(i, n)`` before fold i of n is solved.

    Returns
    -------
    list of (X, Y) or HandEyeError
        Per fold i: X (``T_flange_cam`` or ``T_base_cam``) and Y (``T_base_target`` or
        ``T_flange_target``), metres, equal up to rounding to ``calibrate(T_base_flange[keep],
        T_cam_target[keep], setup, method)`` with ``keep`` every view but i; or the
        :class:`~handeye.errors.HandEyeError` that call raises.
    """
    setup = Setup.parse(setup)
    F = check_transforms(T_base_flange, "T_base_flange")
    C = check_transforms(T_cam_target, "T_cam_target")
    check_pose_pairs(F, C, "T_base_flange", "T_cam_target")
    info = get_solver(method)
    n = len(F)
    if n < 4:
        raise InvalidArgumentError(f"leave-one-out: need at least 4 views, got {n}")
    form = MOMENT_FORMS.get(info.name)
    funcs = {**SCALE_MOMENTS, **DIAGNOSTIC_MOMENTS, **(form.moments if form else {})}
    motions = motions_from_poses(F, C, setup, "all")
    folds = leave_one_out(motions.stacked, n, funcs, form is not None and form.signs)
    out: list[FoldResult] = []
    for i in range(n):
        if progress is not None:
            progress(i, n)
        keep = np.arange(n) != i
        try:
            if folds.exact[i]:
                out.append(_fold(F[keep], C[keep], setup, info.name, folds, i))
            else:
                sol = solve_closed_form(F[keep], C[keep], setup, info.name, "all", 3)
                out.append((sol.X, sol.Y))
        except HandEyeError as exc:
            out.append(exc)
    return out


def _fold(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    folds: Folds,
    i: int,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(X, Y) of fold i from its moments, with calibrate's input warnings in its order."""
    mo = folds.moments.take(np.array([i]))
    lo, hi = folds.extremes[i]
    X, Y, _, _ = solve_from_moments(F, C, setup, method, mo, (float(lo), float(hi)), False)
    return X, Y
