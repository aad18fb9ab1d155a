"""The closed-form stage: every solver of :func:`handeye.calibrate_all` on the kept views."""

from __future__ import annotations

from collections.abc import Sequence

from numpy.typing import NDArray

from handeye.calibration import CalibrationResult, calibrate_all
from handeye.pipeline.records import MethodResult
from handeye.pipeline.selection import score_spread
from handeye.setup import Setup
from handeye.solvers.motions import pair_indices
from handeye.solvers.registry import CLOSED_FORMS

__all__ = [
    "CLOSED_FORMS",
    "SPREAD_PAIRS_VIEWS",
    "best_closed_form",
    "closed_form_methods",
    "pairing",
]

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
    """Each closed form of ``names`` on all views, by name (no held-out errors yet)."""
    closed = calibrate_all(T_base_flange, T_cam_target, setup, names, pairs)
    return {n: MethodResult(n, r.X, r.Y, r.spread_mm, r.spread_deg) for n, r in closed.items()}


def best_closed_form(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    setup: Setup,
    names: Sequence[str],
    pairs: str = "all",
) -> CalibrationResult:
    """The closed form of ``names`` with the best spread score on these views (its result)."""
    res = calibrate_all(T_base_flange, T_cam_target, setup, names, pairs)
    score = score_spread(res)
    return res[min(score, key=score.__getitem__)]
