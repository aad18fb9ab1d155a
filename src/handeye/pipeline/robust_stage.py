"""The robust stage: views that do not fit the others are found and left out before calibrating.

RANSAC (or LMedS) over view triples with Park's closed form, as :func:`handeye.calibrate` runs
with ``robust=`` (see :mod:`handeye.robust_fit` for the noise model and the threshold). On data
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

from handeye.calibration import calibrate
from handeye.errors import HandEyeError, HandEyeWarning, InvalidArgumentError
from handeye.pipeline.inputs import Inputs
from handeye.robust_fit import ROBUST_MODES, RobustReport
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
    (``inputs.T_cam_target_alt``) is offered to the robust fit: a view whose mirror pose agrees
    with the others gets that pose instead of being left out.
    """
    if mode == "none" or len(inputs.T_base_flange) < 6:
        return inputs, None
    F, C = inputs.T_base_flange, inputs.T_cam_target
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HandEyeWarning)  # the main stages report them
            res = calibrate(
                F,
                C,
                setup,
                "park",
                robust=mode,
                seed=seed,
                T_cam_target_alt=inputs.T_cam_target_alt,
                cov_cam_target=inputs.cov_cam_target,
            )
    except HandEyeError as exc:
        return inputs, f"robust ({mode}) not applied: {exc}"
    rep = res.robust
    if rep is None or (rep.inliers.all() and not rep.flipped.any()):
        return inputs, None
    notes = []
    if rep.flipped.any():
        inputs, flip_note = _repair_flips(inputs, rep.flipped, mode)
        notes.append(flip_note)
    if not rep.inliers.all():
        inputs, drop_note = _leave_out(inputs, rep, mode)
        notes.append(drop_note)
    return inputs, "; ".join(notes)


def _name(inputs: Inputs, i: int) -> str:
    return str(inputs.files[i] or inputs.view_names[i]).split("/")[-1]


def _repair_flips(inputs: Inputs, flipped: NDArray[np.bool_], mode: str) -> tuple[Inputs, str]:
    """The inputs with the flipped views' board poses replaced by their mirror solutions."""
    assert inputs.T_cam_target_alt is not None  # flips are only found with mirror poses
    C = np.where(flipped[:, None, None], inputs.T_cam_target_alt, inputs.T_cam_target)
    alt = np.where(flipped[:, None, None], inputs.T_cam_target, inputs.T_cam_target_alt)
    names = [_name(inputs, int(i)) for i in np.flatnonzero(flipped)]
    note = (
        f"robust ({mode}): board pose of {', '.join(names)} replaced by its other planar PnP "
        "solution (the mirror pose agrees with the robot)"
    )
    return replace(inputs, T_cam_target=C, T_cam_target_alt=alt), note


def _leave_out(inputs: Inputs, rep: RobustReport, mode: str) -> tuple[Inputs, str]:
    """The inputs without the robust fit's outlier views, each in ``skipped`` with its reason."""
    keep = np.flatnonzero(rep.inliers)
    rows = [int(i) for i in keep]
    reasons = [
        (
            _name(inputs, i),
            f"robust ({mode}): left out, closing deviation {rep.rot_dev_deg[i]:.3g} deg / "
            f"{rep.trans_dev_mm[i]:.3g} mm, whitened score {rep.score[i]:.3g} > "
            f"{rep.threshold:.3g} (chi-square 6 dof; noise {rep.noise})",
        )
        for i in rep.outliers
    ]
    ctx = inputs.context
    alt = inputs.T_cam_target_alt
    cov = inputs.cov_cam_target
    kept = replace(
        inputs,
        T_base_flange=inputs.T_base_flange[keep],
        T_cam_target=inputs.T_cam_target[keep],
        T_cam_target_alt=None if alt is None else alt[keep],
        cov_cam_target=None if cov is None else cov[keep],
        view_names=[inputs.view_names[i] for i in keep],
        files=[inputs.files[i] for i in keep],
        skipped=inputs.skipped + reasons,
        context=replace(
            ctx,
            object_points=None
            if ctx.object_points is None
            else [ctx.object_points[i] for i in rows],
            uv=None if ctx.uv is None else [ctx.uv[i] for i in rows],
        ),
        viewset_rows=keep if inputs.viewset_rows is None else inputs.viewset_rows[keep],
    )
    note = (
        f"robust ({mode}): kept {len(keep)} of {len(rep.inliers)} views; left out "
        + ", ".join(n for n, _ in reasons)
        + " (see skipped)"
    )
    return kept, note
