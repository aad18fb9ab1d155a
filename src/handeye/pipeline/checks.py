"""The checks stage: what the pipeline refuses, what it notes, and which views it names.

Refused: poses whose translations look like millimetres, fewer than 3 views. Noted: data that
fit the other setup far better, and the soft problems the solvers warn about. Named (and kept):
views whose residuals stand out from the others.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from handeye.calibration import calibrate
from handeye.errors import DatasetError, HandEyeError, HandEyeWarning
from handeye.geometry.checks import MM_SUSPECT_M
from handeye.pipeline.records import MethodResult, ViewResidual
from handeye.robust import norm_threshold
from handeye.setup import Setup

__all__ = [
    "SUSPECT_ALPHA",
    "SUSPECT_MIN_VIEWS",
    "check_poses",
    "check_setup_fits",
    "flag_inconsistent_views",
    "mark_suspects",
    "warnings_as_notes",
]

#: Probability that a good view is flagged (all tests together), under the noise model of
#: :func:`flag_inconsistent_views`; split evenly over the tests.
SUSPECT_ALPHA = 0.005
#: Below this many views the robust scales are too uncertain to flag anything.
SUSPECT_MIN_VIEWS = 5


def check_poses(T_base_flange: NDArray, T_cam_target: NDArray, name: str) -> None:
    """Refuse poses whose translations look like millimetres (the result would be 1000x off)
    and fewer than 3 views."""
    F, C = T_base_flange, T_cam_target
    f = float(np.median(np.linalg.norm(F[:, :3, 3], axis=1)))
    c = float(np.median(np.linalg.norm(C[:, :3, 3], axis=1)))
    if max(f, c) > MM_SUSPECT_M:
        raise DatasetError(
            f"{name}: the median translation is {f:.0f} for the robot poses and {c:.0f} for the "
            "camera poses; handeye works in metres and these look like millimetres: convert them, "
            "or state the unit in the native format's pose convention (length_unit: mm)"
        )
    if len(F) < 3:
        raise HandEyeError(f"{name}: {len(F)} usable views, need at least 3")


def check_setup_fits(
    T_base_flange: NDArray, T_cam_target: NDArray, setup: Setup, results: dict[str, MethodResult]
) -> str | None:
    """A note when the data fit the other setup far better: the commonest mix-up (eye-in-hand
    data calibrated as eye-to-hand or the reverse) otherwise gives a plausible-looking X."""
    other = setup.other
    try:
        alt = calibrate(T_base_flange, T_cam_target, other, "park")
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


def warnings_as_notes(caught: Sequence[warnings.WarningMessage]) -> list[str]:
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


def flag_inconsistent_views(views: Sequence[ViewResidual], with_px: bool) -> dict[str, str]:
    """Views whose residuals under the chosen calibration stand out from the others.

    The same noise model on every data set: each tested residual is the norm of a 3-D isotropic
    Gaussian error with its own scale, estimated robustly from the views' median
    (:func:`handeye.robust.norm_threshold`); a view is flagged when a residual exceeds the
    quantile that a good view exceeds with probability ``SUSPECT_ALPHA / n_tests``. Tested
    always: the view's rotation and translation deviation of the constant transform (deg, mm);
    with images also the reprojection RMSE of the board predicted through the robot chain (px),
    where a bad robot pose or a wrong detection shows even when PnP's depth error dominates the
    pose deviations. Returns ``{file: reason}`` (the view's name when it has no file); the views
    stay in the calibration, for the user to judge.
    """
    if len(views) < SUSPECT_MIN_VIEWS:
        return {}
    tests = [
        ("spread_trans_mm", "deviation of the constant transform", "mm"),
        ("spread_rot_deg", "rotation deviation of the constant transform", "deg"),
    ]
    if with_px:
        tests.insert(0, ("chain_rmse_px", "reprojection RMSE through the robot chain", "px"))
    alpha = SUSPECT_ALPHA / len(tests)
    found: dict[str, list[str]] = {}
    for key, what, unit in tests:
        vals = np.array([getattr(v, key) for v in views], dtype=float)
        rule = norm_threshold(vals, alpha)
        if not rule.sigma > 0:
            continue  # no spread to judge against (exact data)
        for v, x in zip(views, vals, strict=True):
            if x > rule.threshold:
                found.setdefault(v.file or v.name, []).append(
                    f"{what} {x:.3g} {unit} > {rule.describe(unit)}"
                )
    check = "robot pose and image" if with_px else "robot pose and target pose"
    return {k: "; ".join(r) + f"; kept: check this view's {check}" for k, r in found.items()}


def mark_suspects(
    views: Sequence[ViewResidual], with_px: bool
) -> tuple[list[ViewResidual], list[tuple[str, str]]]:
    """The views with their ``suspect`` reason filled in, and the ``(file, reason)`` list."""
    suspects = flag_inconsistent_views(views, with_px)
    marked = [replace(v, suspect=suspects.get(v.file or v.name)) for v in views]
    return marked, list(suspects.items())
