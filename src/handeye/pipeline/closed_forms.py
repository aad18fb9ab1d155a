"""The closed-form stage: every solver of :func:`handeye.calibrate_all` on the kept views."""

from __future__ import annotations

from collections.abc import Sequence

from numpy.typing import NDArray

from handeye.calibration import CalibrationResult, calibrate_all
from handeye.pipeline.records import MethodResult
from handeye.pipeline.selection import score_spread
from handeye.setup import Setup
from handeye.solvers.registry import CLOSED_FORMS

__all__ = ["CLOSED_FORMS", "best_closed_form", "closed_form_methods"]


def closed_form_methods(
    T_base_flange: NDArray, T_cam_target: NDArray, setup: Setup, names: Sequence[str]
) -> dict[str, MethodResult]:
    """Each closed form of ``names`` on all views, by name (no held-out errors yet)."""
    closed = calibrate_all(T_base_flange, T_cam_target, setup, names)
    return {n: MethodResult(n, r.X, r.Y, r.spread_mm, r.spread_deg) for n, r in closed.items()}


def best_closed_form(
    T_base_flange: NDArray, T_cam_target: NDArray, setup: Setup, names: Sequence[str]
) -> CalibrationResult:
    """The closed form of ``names`` with the best spread score on these views (its result)."""
    res = calibrate_all(T_base_flange, T_cam_target, setup, names)
    score = score_spread(res)
    return res[min(score, key=score.__getitem__)]
