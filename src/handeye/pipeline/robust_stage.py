"""The robust stage: views that do not fit the others are found and left out before calibrating.

RANSAC (or LMedS) over view triples with Park's closed form, as :func:`handeye.calibrate` runs
with ``robust=`` (see :mod:`handeye.robust_fit` for the noise model and the threshold). On data
with no outlier every view is kept and the inputs are returned unchanged, so the later stages
give exactly the results of a run without this stage. Each view left out joins ``skipped`` with
its residual and the threshold, and a note says how many views were kept.
"""

from __future__ import annotations

import warnings
from dataclasses import replace

import numpy as np

from handeye.calibration import calibrate
from handeye.errors import HandEyeError, HandEyeWarning, InvalidArgumentError
from handeye.pipeline.inputs import Inputs
from handeye.robust_fit import ROBUST_MODES
from handeye.setup import Setup

__all__ = ["ROBUST_MODES", "check_robust", "drop_outlier_views"]


def check_robust(mode: str) -> None:
    """Raise :class:`InvalidArgumentError` for an unknown robust mode."""
    if mode not in ROBUST_MODES:
        raise InvalidArgumentError(f"robust: expected one of {ROBUST_MODES}, got {mode!r}")


def drop_outlier_views(
    inputs: Inputs, setup: Setup, mode: str, seed: int
) -> tuple[Inputs, str | None]:
    """The inputs without the outlier views, and a note (None when nothing was left out or
    ``mode`` is ``"none"``)."""
    if mode == "none" or len(inputs.T_base_flange) < 6:
        return inputs, None
    F, C = inputs.T_base_flange, inputs.T_cam_target
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HandEyeWarning)  # the main stages report them
            res = calibrate(F, C, setup, "park", robust=mode, seed=seed)
    except HandEyeError as exc:
        return inputs, f"robust ({mode}) not applied: {exc}"
    rep = res.robust
    if rep is None or rep.inliers.all():
        return inputs, None
    keep = np.flatnonzero(rep.inliers)
    rows = [int(i) for i in keep]
    reasons = [
        (
            inputs.files[i] or inputs.view_names[i],
            f"robust ({mode}): left out, closing deviation {rep.rot_dev_deg[i]:.3g} deg / "
            f"{rep.trans_dev_mm[i]:.3g} mm, score {rep.score[i]:.3g} > {rep.threshold:.3g} "
            f"(chi-square 6 dof; noise {rep.sigma_rot_deg:.3g} deg, {rep.sigma_trans_mm:.3g} mm)",
        )
        for i in rep.outliers
    ]
    ctx = inputs.context
    kept = replace(
        inputs,
        T_base_flange=F[keep],
        T_cam_target=C[keep],
        view_names=[inputs.view_names[i] for i in keep],
        files=[inputs.files[i] for i in keep],
        skipped=inputs.skipped + [(str(n).split("/")[-1], r) for n, r in reasons],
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
        f"robust ({mode}): kept {len(keep)} of {len(F)} views; left out "
        + ", ".join(str(n).split("/")[-1] for n, _ in reasons)
        + " (see skipped)"
    )
    return kept, note
