"""calibrate's steps from all-pairs moments: large captures in bounded memory, and O(N) folds.

An AX = XB closed form needs only additive sums over the motions (:mod:`handeye.solvers.stacked`),
so a capture too large to form its N (N - 1) / 2 motions is solved from moments accumulated in
chunks (:func:`calibrate_streamed`), and a leave-one-view-out fold from the full set's moments
minus the held-out view's (:mod:`handeye.calibration.leave_one_out`). Poses in metres.
"""

from __future__ import annotations

import warnings
from dataclasses import replace
from typing import cast

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.checks import result_checks
from handeye.calibration.result import CalibrationResult
from handeye.calibration.solve import constant_transform_estimates, solve_closed_form
from handeye.errors import HandEyeWarning, ScaleWarning
from handeye.geometry.averaging import pose_spread
from handeye.geometry.se3 import invert, pose_distance
from handeye.setup import Setup
from handeye.solvers.diagnostics import (
    DIAGNOSTIC_MOMENTS,
    MotionDiagnostics,
    diagnostics_from_sums,
    require_solvable,
)
from handeye.solvers.motions import Motions
from handeye.solvers.registry import MOMENT_FORMS, PoseSolver, get_solver
from handeye.solvers.stacked import Moments, sum_RA_of
from handeye.solvers.streamed import all_pair_moments
from handeye.solvers.unknown_scale import SCALE_MOMENTS, scale_inconsistency

__all__ = [
    "STREAM_MOTIONS",
    "calibrate_streamed",
    "solve_from_moments",
    "solve_streamed",
    "solve_xy",
    "streams",
]

#: Above this many all-pairs motions (about 630 views) :func:`calibrate` accumulates the
#: moments in chunks instead of forming every motion: the materialised motions, their matrices
#: and residuals take about 1.3 kB per motion at the peak (660 MB at 1000 views, measured with
#: tracemalloc), which would pass 500 MB a little above this size.
STREAM_MOTIONS = 200_000


def solve_from_moments(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    mo: Moments,
    extremes: tuple[float, float],
    checks: bool = True,
) -> tuple[NDArray[np.float64], NDArray[np.float64], MotionDiagnostics, tuple[str, ...]]:
    """calibrate's steps (pairs="all") from the all-pairs moments ``mo`` (one set) of the views
    F, C: X, Y (metres), the diagnostics and the notes, every warning issued in calibrate's
    order; ``checks``: also the checks of the result (the scale test and :func:`result_checks`),
    which a held-out fold does without (its result serves one prediction, not the user)."""
    diag = diagnostics_from_sums(
        len(F),
        int(round(mo["count"][0])),
        np.empty(0),
        mo["axis_scatter"][0],
        int(round(mo["axis_count"][0])),
        sum_RA_of(mo)[0],
        extremes,
    )
    require_solvable(diag)
    for w in diag.warnings:
        warnings.warn(w, HandEyeWarning, stacklevel=4)
    form = MOMENT_FORMS.get(method)
    if form is not None:
        X: NDArray[np.float64] = form.solve(mo)[0]
        Y = None
    else:  # AX = YB: a solve over the views, O(N); the motions serve no purpose there
        H = setup.hand_poses(F)
        U, V = cast(PoseSolver, get_solver(method).func)(C, invert(H))
        X, Y = invert(V), invert(U)
    # The scale test judges X as the checks do; a fold's or a resample's would repeat the run's.
    note = scale_inconsistency(mo, X) if checks else None
    if note:
        warnings.warn(note, ScaleWarning, stacklevel=4)
        diag = replace(diag, warnings=diag.warnings + (note,))
    Y_views = constant_transform_estimates(F, C, X, setup)
    if Y is None:
        Y = pose_spread(Y_views).mean
    notes = diag.warnings + (result_checks(F, C, setup, X, Y) if checks else ())
    return X, Y, diag, notes


def streams(n_views: int, pairs: object) -> bool:
    """Whether ``pairs`` is ``"all"`` over more than :data:`STREAM_MOTIONS` motions: the case
    solved from moments accumulated in chunks."""
    return (
        isinstance(pairs, str) and pairs == "all" and n_views * (n_views - 1) // 2 > STREAM_MOTIONS
    )


def _streamed(
    F: NDArray[np.float64], C: NDArray[np.float64], setup: Setup, method: str, checks: bool
) -> tuple[NDArray[np.float64], NDArray[np.float64], MotionDiagnostics, tuple[str, ...]]:
    """:func:`solve_from_moments` of all pairs, the moments accumulated in bounded memory."""
    form = MOMENT_FORMS.get(method)
    funcs = {**SCALE_MOMENTS, **DIAGNOSTIC_MOMENTS, **(form.moments if form else {})}
    mo, extremes = all_pair_moments(F, C, setup, funcs)
    return solve_from_moments(F, C, setup, method, mo, extremes, checks)


def solve_streamed(
    F: NDArray[np.float64], C: NDArray[np.float64], setup: Setup, method: str
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """X and Y (metres) of ``method`` with all pairs in bounded memory, without the checks of
    the result (for resamples and folds of captures too large to form every motion)."""
    X, Y, _, _ = _streamed(F, C, setup, method, checks=False)
    return X, Y


def solve_xy(
    F: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    method: str,
    pairs: str | NDArray[np.int64] = "all",
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """X and Y (metres) of the closed form ``method`` on validated poses, as :func:`calibrate`
    finds them (the moments streamed above :data:`STREAM_MOTIONS` all-pairs motions), with the
    input's soft warnings and without the checks of the result."""
    if streams(len(F), pairs):
        return solve_streamed(F, C, setup, method)
    sol = solve_closed_form(F, C, setup, method, pairs, stacklevel=3)
    return sol.X, sol.Y


def calibrate_streamed(
    F: NDArray[np.float64], C: NDArray[np.float64], setup: Setup, method: str
) -> CalibrationResult:
    """calibrate with pairs="all" over more than :data:`STREAM_MOTIONS` motions: the moments
    accumulated in bounded memory (:mod:`handeye.solvers.streamed`); no per-motion fields."""
    X, Y, diag, notes = _streamed(F, C, setup, method, checks=True)
    Y_views = constant_transform_estimates(F, C, X, setup)
    ang, dist = pose_distance(Y, Y_views)
    none = np.zeros(0)
    return CalibrationResult(
        setup=setup,
        method=method,
        X=X,
        Y=Y,
        rot_err_deg=np.degrees(ang),
        trans_err_mm=1e3 * dist,
        motion_rot_err_deg=none,
        motion_trans_err_mm=none,
        motions=Motions(
            np.zeros((0, 4)),
            np.zeros((0, 3)),
            np.zeros((0, 4)),
            np.zeros((0, 3)),
            np.zeros((0, 2), dtype=np.int64),
            setup,
        ),
        diagnostics=diag,
        spread=pose_spread(Y_views),
        warnings=notes,
    )
