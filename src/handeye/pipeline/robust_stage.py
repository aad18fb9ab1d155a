"""The robust stage: views that do not fit the others are found and left out before calibrating.

Two steps. **Screening**: RANSAC (or LMedS) over view triples with Park's closed form, the steps
:func:`handeye.calibrate` takes with ``robust=``
(:func:`handeye.calibration.robust_fit.solve_robust`), proposes the outliers. **Confirmation**:
the views are judged against the noise the final fit estimates, not the screening's: the
maximum-likelihood refiner (:func:`handeye.refine.refine_ml`) is fitted on the proposed inliers,
and every view's closing deviation under its X and Y is whitened by the noise model with the
fit's scales (:func:`handeye.calibration.view_noise.noise_from_scales`: robot noise through the
view's lever arm plus, with images, PnP's covariance times the fitted pixel scale). A view is
left out when Holm's test over the views (chi-square 6 dof, family-wise rate
:data:`CONFIRM_ALPHA`) rejects it; fit and test repeat on the new inliers until they agree
(at most :data:`CONFIRM_ROUNDS` rounds). A smooth tail of deviations that the final noise
explains is kept; a gross error is not.

On data with no outlier every view is kept and the inputs are returned unchanged, so the later
stages give exactly the results of a run without this stage. Each view left out joins
``skipped`` with its score and the fitted noise, and a note says how many views were kept and
how far leaving them out moved X. With images of a planar target, each view's other planar PnP
solution is offered to the screening: a view whose mirror pose agrees with the others gets it
(a repaired flip, named in the note) instead of being left out.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.moments import solve_xy, streams
from handeye.calibration.robust_fit import (
    ROBUST_MODES,
    RobustReport,
    check_cam_shapes,
    solve_robust,
)
from handeye.calibration.view_noise import (
    closing_deviations,
    noise_from_scales,
    whitened_scores,
)
from handeye.errors import HandEyeError, HandEyeWarning, InvalidArgumentError
from handeye.geometry.se3 import pose_distance
from handeye.pipeline.inputs import Inputs
from handeye.refine import run_refiner
from handeye.setup import Setup
from handeye.stats import chi2_sf, holm

__all__ = ["CONFIRM_ALPHA", "CONFIRM_ROUNDS", "ROBUST_MODES", "check_robust", "drop_outlier_views"]

#: Family-wise rate at which the confirmation leaves a good view out of a capture, under the
#: fitted noise model.
CONFIRM_ALPHA = 1e-3
#: Most rounds of fit and test in the confirmation.
CONFIRM_ROUNDS = 5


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
            # All pairs, or above the size where the closed forms stream their moments the
            # spread pairs (about N log N): the consensus fits would form N^2 motions each.
            pairs = "spread" if streams(len(F), "all") else "all"
            rep = solve_robust(F, C, setup, "park", pairs, mode, seed, alt, shape).report
    except HandEyeError as exc:
        return inputs, f"robust ({mode}) not applied: {exc}"
    if rep.inliers.all() and not rep.flipped.any():
        return inputs, None
    notes = []
    if rep.flipped.any():
        inputs, flip_note = _repair_flips(inputs, rep.flipped, mode)
        notes.append(flip_note)
    if not rep.inliers.all():
        confirmed = _confirm(inputs, setup, rep.inliers)
        if confirmed is None:  # the final fit cannot run on the proposed inliers
            inputs, drop_note = _leave_out(inputs, rep, mode)
        else:
            inputs, drop_note = _leave_out_confirmed(inputs, setup, confirmed, mode)
        notes.append(drop_note)
    return inputs, "; ".join(notes)


@dataclass(frozen=True, eq=False)
class _Confirmed:
    """The confirmation's outcome: which views stay, every view's score and p-value, the fit's
    noise (described) and X on the kept views."""

    inliers: NDArray[np.bool_]
    score: NDArray[np.float64]
    p_value: NDArray[np.float64]
    noise: str
    X: NDArray[np.float64]


def _ml_fit(inputs: Inputs, setup: Setup, keep: NDArray[np.bool_]):
    """The ML refiner on the views ``keep`` from Park's closed form there (its RefineResult)."""
    sub = replace(inputs, views=inputs.views.take(np.flatnonzero(keep)))
    F, C = sub.views.T_base_flange, sub.views.T_cam_target
    X0, Y0 = solve_xy(F, C, setup, "park")  # all pairs, streamed on large sets
    return run_refiner("ml", F, C, X0, Y0, setup, sub.context)


def _confirm(inputs: Inputs, setup: Setup, proposed: NDArray[np.bool_]) -> _Confirmed | None:
    """Fit and test to a fixed point from the screening's inliers ``proposed`` (see the module
    docstring); None when the fit cannot run (too few views, images without PnP shapes)."""
    v = inputs.views
    H = setup.hand_poses(v.T_base_flange)
    shape = v.cov_cam_target
    if v.with_px and shape is None:
        return None
    inl = proposed.copy()
    for _ in range(CONFIRM_ROUNDS):
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", HandEyeWarning)
                fit = _ml_fit(inputs, setup, inl)
        except HandEyeError:
            return None
        assert fit.noise is not None  # the ML refiner estimates its noise scales
        noise = noise_from_scales(H, fit.X, v.T_cam_target, setup, shape, fit.noise.values)
        dev = closing_deviations(H, fit.X, v.T_cam_target, fit.Y)
        score = whitened_scores(dev, noise.covariances())
        p = chi2_sf(score, 6)
        new = ~holm(p, CONFIRM_ALPHA)
        if np.array_equal(new, inl) or new.sum() < 6:
            break
        inl = new
    return _Confirmed(inl, score, p, noise.describe(), fit.X)


def _leave_out_confirmed(
    inputs: Inputs, setup: Setup, c: _Confirmed, mode: str
) -> tuple[Inputs, str]:
    """The inputs without the confirmed outliers, each in ``skipped`` with its score against
    the final fit's noise; the note says how far leaving them out moved X."""
    if c.inliers.all():
        return inputs, (
            f"robust ({mode}): the screening's outliers are explained by the final fit's noise "
            f"({c.noise}): every view kept"
        )
    v = inputs.views
    keep = np.flatnonzero(c.inliers)
    reasons = [
        (
            v.label(int(i)),
            f"robust ({mode}): left out, whitened closing deviation {c.score[i]:.3g} "
            f"(chi-square 6 dof, p = {c.p_value[i]:.2g}; Holm at family-wise "
            f"{CONFIRM_ALPHA:g} over {len(v)} views) against the final fit's noise ({c.noise})",
        )
        for i in np.flatnonzero(~c.inliers)
    ]
    moved = _x_moved(inputs, setup, c.X)
    kept = replace(inputs, views=v.take(keep), skipped=inputs.skipped + reasons)
    note = (
        f"robust ({mode}): kept {len(keep)} of {len(v)} views "
        f"({100 * (1 - len(keep) / len(v)):.0f} % left out: "
        + ", ".join(n for n, _ in reasons)
        + f"; see skipped); leaving them out moved X by {moved}"
    )
    return kept, note


def _x_moved(inputs: Inputs, setup: Setup, X_kept: NDArray[np.float64]) -> str:
    """How far X on the kept views lies from X on every view (the ML refiner on both)."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", HandEyeWarning)
            X_all = _ml_fit(inputs, setup, np.ones(len(inputs.views), dtype=bool)).X
    except HandEyeError:
        return "an amount not known (the fit on every view failed)"
    ang, dist = pose_distance(X_kept, X_all)
    return f"{1e3 * float(dist):.3g} mm / {np.degrees(float(ang)):.3g} deg"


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
