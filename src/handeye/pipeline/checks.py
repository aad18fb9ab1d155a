"""The checks stage: what the pipeline refuses, what it notes, and which views it names.

Refused: poses whose translations look like millimetres, fewer than 3 views. Noted: data that
fit the other setup far better, and the soft problems the solvers warn about. Named (and kept):
views whose residuals stand out from the others.
"""

from __future__ import annotations

import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.moments import solve_xy, streams
from handeye.calibration.plausibility import MAX_MOUNT_M, implausible, inversion_fits
from handeye.calibration.solve import closing_spread, park_fit
from handeye.calibration.view_noise import SUSPECT_ALPHA, SUSPECT_MIN_VIEWS
from handeye.errors import (
    DatasetError,
    HandEyeError,
    HandEyeWarning,
    ResultCheckWarning,
    ScaleWarning,
    listing,
)
from handeye.geometry.checks import MM_SUSPECT_M
from handeye.pipeline.records import MethodResult, ViewResidual
from handeye.setup import Setup
from handeye.solvers.diagnostics import few_views_count
from handeye.solvers.motions import motions_from_poses
from handeye.solvers.unknown_scale import scale_mismatch

__all__ = [
    "DUPLICATE_ROT_RAD",
    "DUPLICATE_TRANS_M",
    "MAX_MOUNT_M",
    "SUSPECT_ALPHA",
    "SUSPECT_MIN_VIEWS",
    "SuspectTest",
    "check_duplicates",
    "check_plausible",
    "check_poses",
    "check_setup_fits",
    "flag_inconsistent_views",
    "mark_suspects",
    "scale_error",
    "suspect_tests",
    "warnings_as_notes",
]

#: Two views are the same record when both their robot poses and their camera poses agree to
#: 1 micrometre and 1 microradian: below the resolution robot controllers report (0.001 mm,
#: 0.001 deg = 17 microradians) and far below any PnP noise, so two separate captures never agree
#: this closely, while a view copied (or an image listed) twice agrees exactly.
DUPLICATE_TRANS_M = 1e-6
DUPLICATE_ROT_RAD = 1e-6


def check_poses(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    name: str,
    skipped: Sequence[tuple[str, str]] = (),
) -> None:
    """Refuse poses whose translations look like millimetres (the result would be 1000x off)
    and fewer than 3 views (naming the commonest reasons of the views ``skipped``: (file,
    reason) pairs)."""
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
        raise HandEyeError(f"{name}: {len(F)} usable views, need at least 3{_why(skipped)}")


def _why(skipped: Sequence[tuple[str, str]]) -> str:
    """``"; N left out, e.g. ..."``: the two commonest reasons (the text before the first
    number, a file named for each), or nothing."""
    if not skipped:
        return ""
    kinds: dict[str, list[tuple[str, str]]] = {}
    for f, r in skipped:
        kinds.setdefault(re.split(r"[0-9]", r, maxsplit=1)[0], []).append((f, r))
    top = sorted(kinds.values(), key=len, reverse=True)[:2]
    said = "; ".join(
        f"{len(v)} like {v[0][0]}: {v[0][1][:120]}{'...' if len(v[0][1]) > 120 else ''}"
        for v in top
    )
    return f"; {len(skipped)} left out ({said})"


def scale_error(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    setup: Setup,
    X: NDArray,
    target: dict | None,
) -> str | None:
    """Why X's translation cannot be trusted when the camera translations (``T_cam_target``,
    metres) fit the robot motions (``T_base_flange``) far better after one common factor s, at
    the chosen X (4, 4): the target's size or a length unit is off. None when they fit as they
    are.

    The test is :func:`handeye.solvers.unknown_scale.scale_mismatch`: s off 1 by more than 5 %
    and by more than ``t(0.995, k - 1)`` times its jackknife standard error over the k views,
    with the translation residual cut to a quarter or less. With a target description the
    message names its size as the robot's motion measures it (the given size times s, with its
    standard error), e.g. ``square size looks 0.8x the given 25 mm: the robot's motion says
    20.0 +- 0.05 mm``, and the other lengths that scale with it."""
    # All pairs; above the size where the closed forms stream their moments, the spread pairs
    # (about N log N), whose factor and jackknife fix s as well without N^2 motions in memory.
    pairs = "spread" if streams(len(T_base_flange), "all") else "all"
    found = scale_mismatch(motions_from_poses(T_base_flange, T_cam_target, setup, pairs), X)
    if found is None:
        return None
    fit = (
        f"the camera translations fit the robot motions {found.gain:.3g}x better after scaling "
        f"them by {found.describe()}"
    )
    sizes = {k: float(v) for k, v in (target or {}).items() if k in _SIZE_FIELDS and v}
    if not sizes:
        return f"{fit}: check the length units of the robot and camera poses"
    key = next(k for k in _SIZE_FIELDS if k in sizes)
    given, s = 1e3 * sizes[key], found.s
    sigma = f" +- {given * found.sigma:.2g}" if np.isfinite(found.sigma) else ""
    fits = ", ".join(f"{k}: {v * s:.4g}" for k, v in sizes.items() if k == key or k in _ALONG)
    return (
        f"{_SIZE_FIELDS[key]} looks {s:.2f}x the given {given:.4g} mm: the robot's motion says "
        f"{given * s:.1f}{sigma} mm ({fit}); check the target's {_SIZE_FIELDS[key]} ({fits} "
        "would fit the robot) or the robot's length unit"
    )


#: The target description's lengths that set the camera translations' scale, by priority, with
#: what the message calls them; :data:`_ALONG` scale with the first one present.
_SIZE_FIELDS = {
    "square_m": "square size",
    "pitch_m": "dot pitch",
    "marker_m": "marker size",
    "tag_m": "tag size",
    "gap_m": "marker gap",
}
_ALONG = ("marker_m", "gap_m")


#: How the setup check's note begins (the verdict reads it: a run whose poses fit the other
#: setup far better is not to be used).
SETUP_CHECK = "setup check:"


def check_setup_fits(
    T_base_flange: NDArray, T_cam_target: NDArray, setup: Setup, results: dict[str, MethodResult]
) -> str | None:
    """A note when the data fit the other setup far better: the commonest mix-up (eye-in-hand
    data calibrated as eye-to-hand or the reverse) otherwise gives a plausible-looking X."""
    other = setup.other
    try:
        with warnings.catch_warnings():
            # The other setup's soft warnings describe a calibration nobody asked for (e.g. its
            # translations "fit better after scaling"): they must not become the run's notes.
            warnings.simplefilter("ignore", HandEyeWarning)
            # solve_xy: all pairs in bounded memory on large sets, as the closed-form stage
            X = solve_xy(T_base_flange, T_cam_target, other, "park")[0]
    except HandEyeError:
        return None
    alt = closing_spread(T_base_flange, T_cam_target, X, other)
    best_mm = min(r.spread_mm for r in results.values())
    best_deg = min(r.spread_deg for r in results.values())
    if alt.trans_rms_mm < 0.2 * best_mm and alt.rot_rms_deg < 0.5 * best_deg:
        return (
            f"{SETUP_CHECK} these poses fit {other} far better than {setup} (Park's closing "
            f"spread {alt.trans_rms_mm:.3g} mm / {alt.rot_rms_deg:.3g} deg against the best "
            f"{best_mm:.3g} mm / {best_deg:.3g} deg here); is the setup right?"
        )
    return None


def warnings_as_notes(
    caught: Sequence[warnings.WarningMessage], n_views: int | None = None
) -> list[str]:
    """HandEyeWarnings as notes, one per kind with its count; other warnings are re-raised.
    With ``n_views`` (the run's), a held-out fold's "only N views" (N fewer) is left out: it
    counts the fold's views, not the user's."""
    kinds: dict[str, list[str]] = {}
    for w in caught:
        if issubclass(w.category, (ResultCheckWarning, ScaleWarning)):
            # the pipeline's own checks (suspects, plausibility, the scale on the chosen X)
            # use the user's settings and report once
            continue
        count = few_views_count(str(w.message))
        if n_views is not None and count is not None and count < n_views:
            continue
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


@dataclass(frozen=True)
class SuspectTest:
    """One residual :func:`flag_inconsistent_views` tests, with each view's limit.

    Attributes
    ----------
    key : str
        The :class:`ViewResidual` attribute tested.
    what, unit : str
        What it measures and its unit, as the reasons name them.
    limits : ndarray, shape (N,), or None
        Per view, the value beyond which it is flagged (the deviations' limits differ from view
        to view: each comes from the view's own noise); None when nothing can be flagged (fewer
        than :data:`SUSPECT_MIN_VIEWS` views, or no spread to judge against: exact data).
    rule : str
        How the limits were set, for the reasons and the report.
    values : ndarray, shape (N,)
        The views' values, in their order.
    """

    key: str
    what: str
    unit: str
    limits: NDArray[np.float64] | None
    rule: str
    values: NDArray[np.float64]
    flagged: NDArray[np.bool_] | None = None

    def beyond(self) -> NDArray[np.bool_]:
        """Which views the test flags (none without limits): Holm's decisions, each of them
        beyond its view's limit."""
        if self.limits is None:
            return np.zeros(len(self.values), dtype=bool)
        if self.flagged is not None:
            return self.flagged
        out: NDArray[np.bool_] = self.values > self.limits
        return out


def suspect_tests(views: Sequence[ViewResidual], with_px: bool) -> list[SuspectTest]:
    """The tests of :func:`flag_inconsistent_views` on ``views``, each with its limits: the one
    place the limits are gathered, for the flags and for the report's plots alike.

    The constant transform's rotation and translation deviations, with per-view limits from the
    views' own noise (:func:`handeye.calibration.view_noise.flag_deviations`, computed with the
    residuals; with images the board's noise there is its PnP covariance times the pixel scale, so
    the pixels are judged through it), at each view's level in Holm's test over the views: some
    good view of a capture is flagged with probability at most ``SUSPECT_ALPHA``. ``with_px``
    names the check the reasons ask for.
    """
    out = []
    n = len(views)
    for part, what, unit in (
        ("trans", "deviation of the constant transform", "mm"),
        ("rot", "rotation deviation of the constant transform", "deg"),
    ):
        key, lim_key, flag_key = f"spread_{part}_{unit}", f"limit_{part}_{unit}", f"flag_{part}"
        vals = np.array([getattr(v, key) for v in views], dtype=float)
        lims = [getattr(v, lim_key) for v in views]
        limits = None if not views or any(x is None for x in lims) else np.array(lims, float)
        decided = [getattr(v, flag_key) for v in views]
        flags = None if any(d is None for d in decided) else np.array(decided, dtype=bool)
        rule = (
            f"this view's limit from its own noise (chi-square 3 dof; family-wise false-alarm "
            f"rate {SUSPECT_ALPHA:.2g} over {n} views, Holm)"
        )
        out.append(SuspectTest(key, what, unit, limits, rule, vals, flags))
    return out


def flag_inconsistent_views(views: Sequence[ViewResidual], with_px: bool) -> dict[str, str]:
    """Views whose residuals under the chosen calibration stand out from their noise.

    The same noise model on every data set: each view's rotation and translation deviation of
    the constant transform, whitened by that view's own covariance (robot noise through its
    lever arm plus the board pose's noise: with images PnP's covariance times the pixel scale,
    so that a far or oblique view's depth error is expected and a bad detection or robot pose is
    not; scales by a robust maximum-likelihood fit:
    :func:`handeye.calibration.view_noise.flag_deviations`). Views are flagged by Holm's test over
    the views at the family-wise rate ``SUSPECT_ALPHA`` (:func:`suspect_tests`). Returns ``{file:
    reason}`` (the view's name when it has no file); the views stay in the calibration, for the
    user to judge.
    """
    found: dict[str, list[str]] = {}
    for test in suspect_tests(views, with_px):
        if test.limits is None:
            continue
        for v, x, lim, out in zip(views, test.values, test.limits, test.beyond(), strict=True):
            if out:
                found.setdefault(v.file or v.name, []).append(
                    f"{test.what} {x:.3g} {test.unit} > {lim:.3g} {test.unit} ({test.rule})"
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


def check_duplicates(T_base_flange: NDArray, T_cam_target: NDArray, names: Sequence[str]) -> None:
    """Refuse views recorded twice (robot and camera poses equal to within
    :data:`DUPLICATE_TRANS_M` and :data:`DUPLICATE_ROT_RAD`), naming them: a duplicate adds no
    motion but counts as a view, which overstates what the data determine. O(N log N): the
    candidates come from a sort (:func:`_duplicate_pairs`)."""
    pairs = _duplicate_pairs(T_base_flange, T_cam_target)
    later: dict[int, list[int]] = {}
    for i, j in pairs:
        later.setdefault(int(min(i, j)), []).append(int(max(i, j)))
    groups: list[list[int]] = []
    seen: set[int] = set()
    for i in sorted(later):  # each view grouped with the later ones equal to it, in order
        if i in seen:
            continue
        dup = [i] + sorted(j for j in set(later[i]) if j not in seen)
        seen.update(dup[1:])
        if len(dup) > 1:
            groups.append(dup)
    if groups:
        shown = listing(
            (listing((repr(names[k]) for k in g), sep=" = ") for g in groups), sep="; "
        )
        n_dup = sum(len(g) - 1 for g in groups)
        raise DatasetError(
            f"{n_dup} duplicated view(s): {shown} have the same robot and camera poses "
            f"(to {1e6 * DUPLICATE_TRANS_M:g} um and {1e6 * DUPLICATE_ROT_RAD:g} urad); keep one "
            "of each"
        )


def _duplicate_pairs(F: NDArray, C: NDArray) -> NDArray[np.intp]:
    """Pairs (i, j) of views whose robot and camera poses agree to the duplicate tolerances
    (the rotations via their chord, ``||R - Q||_F / sqrt(2)``), shape (P, 2): enough pairs to
    link every duplicate to the first view it equals.

    Views whose poses are equal bit for bit are one row of a ``np.unique`` first, each copy
    paired with the first only (a file of N equal rows gives N - 1 pairs, not N^2 / 2); the
    distinct rows are then searched by :func:`_close_rows`."""
    n = len(F)
    parts = [
        P[:, :3, 3] / DUPLICATE_TRANS_M if t else P[:, :3, :3].reshape(n, 9) / _CHORD_TOL
        for P in (F, C)
        for t in (True, False)
    ]
    feat = np.concatenate(parts, axis=1)
    rows, first, inverse = np.unique(feat, axis=0, return_index=True, return_inverse=True)
    inverse = inverse.reshape(-1)
    copies = np.flatnonzero(np.arange(n) != first[inverse])
    out = [np.stack([first[inverse[copies]], copies], axis=1)]
    for u, v in _close_rows(rows):
        members = np.flatnonzero(inverse == v)
        out.append(np.stack([np.full(len(members), first[u]), members], axis=1))
    return np.concatenate(out).astype(np.intp)


def _close_rows(feat: NDArray) -> NDArray[np.intp]:
    """Every pair (i, j) of rows of ``feat`` (poses scaled by the tolerances) within the
    duplicate tolerances, shape (P, 2).

    A duplicate lies within distance 2 (four parts, each within 1), so within 2 along any unit
    direction: the rows sorted along one are compared only with the neighbours that close,
    O(N log N) for poses that are spread out, instead of every pair."""
    n = len(feat)
    key = feat @ _SORT_DIRECTION
    order = np.argsort(key, kind="stable")
    ks, out = key[order], []
    for k in range(1, n):
        close = np.flatnonzero(ks[k:] - ks[:-k] <= 2.0)
        if not len(close):
            break  # sorted: no pair farther apart in the order can be closer along the key
        i, j = order[close], order[close + k]
        d = feat[i] - feat[j]
        same = np.ones(len(i), dtype=bool)
        for a, b in ((0, 3), (3, 12), (12, 15), (15, 24)):
            same &= np.einsum("ij,ij->i", d[:, a:b], d[:, a:b]) <= 1.0
        out.append(np.stack([i[same], j[same]], axis=1))
    return np.concatenate(out) if out else np.empty((0, 2), dtype=np.intp)


#: The rotation tolerance as a chord of the rotation matrices (``||R - Q||_F = sqrt(2) angle``).
_CHORD_TOL = np.sqrt(2.0) * DUPLICATE_ROT_RAD
#: A fixed unit direction of the 24 scaled pose numbers, none of them weighted zero.
_SORT_DIRECTION = np.linspace(1.0, 2.0, 24) / np.linalg.norm(np.linspace(1.0, 2.0, 24))


#: The pipeline's hint per alternative of :data:`handeye.calibration.plausibility.ALTERNATIVES`.
_HINTS = {
    "both pose tables look inverted": "flip 'inverse' in both tables' pose conventions",
    "the robot pose table looks inverted": "flip 'inverse' in the robot pose table's convention",
    "the camera pose table looks inverted": "flip 'inverse' in the camera pose table's convention",
    "the setup looks wrong": "state the other setup",
}


def check_plausible(
    F: NDArray,
    C: NDArray,
    setup: Setup,
    best: MethodResult,
    max_mount_m: float = MAX_MOUNT_M,
) -> None:
    """Refuse a calibration whose X cannot be right for the setup (see :func:`_implausible`),
    saying which inversion of the pose tables, if any, gives a plausible X instead.

    Raises
    ------
    DatasetError
        X or Y is implausible; the message names the inversion that fits (with its distance and
        Park's closing spread) or says that none does.
    """
    why = implausible(F, C, setup, best.X, best.Y, max_mount_m)
    if why is None:
        return
    fits = inversion_fits(F, C, setup, max_mount_m, park_fit)
    head = f"{setup}: {why} (--max-mount-distance)"
    if not fits:
        raise DatasetError(
            f"{head}; no inversion of the pose tables fits either: check the setup, the units "
            "and the pose conventions"
        )
    # Every alternative that fits is named, best first: some are the same model read another
    # way (eye-in-hand poses equal eye-to-hand ones with the camera table inverted, target and
    # camera swapping roles), which the data cannot tell apart.
    # Among readings that fit about as well (within 10 %: the same model read two ways, apart
    # by noise only), the other setup first: a --setup mix-up is the commoner mistake, and the
    # one a file without pose tables can fix.
    least = min(f.spread_mm for f in fits)
    fits = sorted(fits, key=lambda f: (f.spread_mm > 1.1 * least, f.setup is setup))
    clauses = []
    for f in fits:
        swapped = f.setup is not setup
        hint = f"state setup: {f.setup}" if swapped else _HINTS[f.text]
        how = f"as {f.setup}" if swapped else "inverted"
        native = (
            ""
            if swapped
            else " ('inverse: true' for the native format; a capture tool's file or a bag: its "
            "transforms looked up the other way round)"
        )
        clauses.append(
            f"{f.text}: {how}, the mounted frame is {f.mount_m:.3g} m from "
            f"the flange and Park's closing spread is {f.spread_mm:.3g} mm (against "
            f"{best.spread_mm:.3g} mm as given); {hint}{native}"
        )
    raise DatasetError(f"{head}; " + "; or ".join(clauses))
