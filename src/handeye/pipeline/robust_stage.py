"""The robust stage: views that do not fit the others are found and left out before calibrating.

RANSAC (or LMedS) over view triples with Park's closed form, the steps :func:`handeye.calibrate`
takes with ``robust=`` (:func:`handeye.calibration.robust_fit.solve_robust`; see that module for
the noise model and the threshold). On data
with no outlier every view is kept and the inputs are returned unchanged, so the later stages
give exactly the results of a run without this stage. Each view left out joins ``skipped`` with
its residual and the threshold, and a note says how many views were kept. With images of a
planar target, each view's other planar PnP solution is offered to the fit: a view whose mirror
pose agrees with the others gets it (a repaired flip, named in the note) instead of being left
out.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.robust_fit import (
    ROBUST_MODES,
    RobustReport,
    check_cam_shapes,
    solve_robust,
)
from handeye.errors import HandEyeError, HandEyeWarning, InvalidArgumentError
from handeye.pipeline.inputs import Inputs
from handeye.setup import Setup

__all__ = ["ROBUST_MODES", "ROBUST_REFINER_LOSS", "check_robust", "drop_outlier_views"]

#: The least-squares refiners' loss when the robust stage runs (redescending: a bad view the
#: stage kept loses its pull; 98 % efficient on clean data, see handeye.refine.robust_loss).
ROBUST_REFINER_LOSS = "cauchy"


def check_robust(mode: str) -> None:
    """Raise :class:`InvalidArgumentError` for an unknown robust mode."""
    if mode not in ROBUST_MODES:
        raise InvalidArgumentError(f"robust: expected one of {ROBUST_MODES}, got {mode!r}")


def drop_outlier_views(
    inputs: Inputs, setup: Setup, mode: str, seed: int
) -> tuple[Inputs, str | None]:
    """The inputs without the outlier views and with flipped board poses repaired, and a note
    (None when nothing changed or ``mode`` is ``"none"``).

    With images of a planar target, each view's other planar PnP solution
    (``inputs.views.T_cam_target_alt``) is offered to the robust fit: a view whose mirror pose
    agrees with the others gets that pose instead of being left out.
    """
    v = inputs.views
    if mode == "none" or len(v) < 6:
        return inputs, None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HandEyeWarning)  # the main stages report them
            shape = check_cam_shapes(v.cov_cam_target, len(v))
            F, C, alt = v.T_base_flange, v.T_cam_target, v.T_cam_target_alt
            rep = solve_robust(F, C, setup, "park", "all", mode, seed, alt, shape).report
    except HandEyeError as exc:
        return inputs, f"robust ({mode}) not applied: {exc}"
    if rep.inliers.all() and not rep.flipped.any():
        return inputs, None
    notes = []
    if rep.flipped.any():
        inputs, flip_note = _repair_flips(inputs, rep.flipped, mode)
        notes.append(flip_note)
    if not rep.inliers.all():
        inputs, drop_note = _leave_out(inputs, rep, mode)
        notes.append(drop_note)
    return inputs, "; ".join(notes)


def _repair_flips(inputs: Inputs, flipped: NDArray[np.bool_], mode: str) -> tuple[Inputs, str]:
    """The inputs with the flipped views' board poses replaced by their mirror solutions."""
    names = [inputs.views.label(int(i)) for i in np.flatnonzero(flipped)]
    note = (
        f"robust ({mode}): board pose of {', '.join(names)} replaced by its other planar PnP "
        "solution (the mirror pose agrees with the robot)"
    )
    return replace(inputs, views=inputs.views.with_flips(flipped)), note


def _leave_out(inputs: Inputs, rep: RobustReport, mode: str) -> tuple[Inputs, str]:
    """The inputs without the robust fit's outlier views, each in ``skipped`` with its reason."""
    keep = np.flatnonzero(rep.inliers)
    reasons = [
        (
            inputs.views.label(i),
            f"robust ({mode}): left out, closing deviation {rep.rot_dev_deg[i]:.3g} deg / "
            f"{rep.trans_dev_mm[i]:.3g} mm, whitened score {rep.score[i]:.3g} > "
            f"{rep.threshold:.3g} (chi-square 6 dof; noise {rep.noise})",
        )
        for i in rep.outliers
    ]
    kept = replace(inputs, views=inputs.views.take(keep), skipped=inputs.skipped + reasons)
    note = (
        f"robust ({mode}): kept {len(keep)} of {len(rep.inliers)} views; left out "
        + ", ".join(n for n, _ in reasons)
        + " (see skipped)"
    )
    return kept, note
