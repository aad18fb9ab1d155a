"""Many view subsets solved in one vectorised call: hypotheses for robust estimation, bootstraps.

``solve_batch(method, T_base_flange, T_cam_target, subsets)`` returns, for every row of
``subsets`` (an (H, k) array of view indices), the X that :func:`handeye.calibrate` returns on
those k views alone, bit for bit: the motions of all subsets are built in one pass with the same
per-motion arithmetic, and the AX = XB solvers run their stacked form
(:mod:`handeye.solvers.stacked`), which is also what a single solve runs (with H = 1). The AX = YB
solvers (Shah, Li) loop over the subsets (their translation step is a least squares per subset).

Frames: X is ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand), metres; see
:mod:`handeye.solvers.motions` for the motions A_k (hand), B_k (camera) with A_k X = X B_k.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.checks import check_pose_pairs, check_transforms
from handeye.geometry.se3 import invert
from handeye.setup import Setup
from handeye.solvers.diagnostics import MIN_AXIS_SPREAD, MIN_ROTATION_RAD
from handeye.solvers.motions import (
    many_pairs,
    pair_indices,
    pair_motions,
    pose_ranks,
    stacked_pair_motions,
    view_parts,
)
from handeye.solvers.registry import MOMENT_FORMS, PoseSolver, get_solver
from handeye.solvers.stacked import PER_MOTION_TERMS, Moments, StackedMotions, gather_motions


@dataclass(frozen=True)
class BatchSolution:
    """X of each view subset of a batch solve.

    Attributes
    ----------
    X : ndarray, shape (H, 4, 4)
        The hand-eye transform per subset, metres (``T_flange_cam`` eye-in-hand, ``T_base_cam``
        eye-to-hand); NaN where the subset does not determine X.
    solvable : ndarray of bool, shape (H,)
        Whether the subset's hand motions determine X (a rotation above 1e-3 rad and two
        non-parallel rotation axes, the test :func:`handeye.calibrate` applies before solving).
    """

    X: NDArray[np.float64]
    solvable: NDArray[np.bool_]


def check_subsets(subsets: ArrayLike, n_views: int, distinct: bool = True) -> NDArray[np.int64]:
    """``subsets`` as an (H, k) int64 array of view indices per row, k >= 3, distinct within a
    row unless ``distinct`` is False (bootstrap resamples)."""
    s = np.asarray(subsets)
    if s.ndim != 2 or not np.issubdtype(s.dtype, np.integer):
        raise InvalidArgumentError(
            f"subsets: expected an integer array of shape (H, k), got {s.dtype} {s.shape}"
        )
    if s.shape[1] < 3:
        raise InvalidArgumentError(
            f"subsets: each subset needs at least 3 views, got {s.shape[1]}"
        )
    if s.size and (s.min() < 0 or s.max() >= n_views):
        raise InvalidArgumentError(
            f"subsets: indices must lie in [0, {n_views - 1}], got {s.min()}..{s.max()}"
        )
    srt = np.sort(s, axis=1)
    dup = np.any(srt[:, 1:] == srt[:, :-1], axis=1)
    if distinct and dup.any():
        h = int(np.argmax(dup))
        raise InvalidArgumentError(f"subsets[{h}]: repeats a view ({s[h].tolist()})")
    return s.astype(np.int64)


def stacked_motions(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    subsets: NDArray[np.int64],
    setup: Setup,
    pairs: str = "all",
) -> StackedMotions:
    """Motions of each subset (H, P per subset), built as :func:`motions_from_poses` builds
    them for that subset alone (``"all"`` pairs oriented by the canonical view order)."""
    return group_motions(T_base_flange, T_cam_target, [subsets], setup, pairs)[0]


def group_motions(
    T_base_flange: NDArray[np.float64],
    T_cam_target: NDArray[np.float64],
    groups: Sequence[NDArray[np.int64]],
    setup: Setup,
    pairs: str = "all",
) -> list[StackedMotions]:
    """The motions of each group of subsets (a :class:`StackedMotions` per (H, k) group), as
    :func:`stacked_motions` builds them.

    A subset of few views has its motions formed pair by pair (:func:`pair_motions`), so each
    distinct (ordered) pair of views is formed once for all the groups and gathered, with its
    per-motion terms; a subset of many views forms its own from per-view products, as a single
    solve of it does.
    """
    if pairs == "spread":
        raise InvalidArgumentError(
            "pairs='spread' is for large captures; the subsets of a batch take 'all', "
            "'consecutive' or 'first'"
        )
    hand = setup.hand_poses(T_base_flange)
    parts = view_parts(
        hand[:, :3, :3], hand[:, :3, 3], T_cam_target[:, :3, :3], T_cam_target[:, :3, 3]
    )
    rank = pose_ranks(T_base_flange, T_cam_target) if pairs == "all" else None
    n = len(T_base_flange)
    out: list[StackedMotions | None] = [None] * len(groups)
    codes: dict[int, NDArray[np.int64]] = {}
    for g, subsets in enumerate(groups):
        H, k = subsets.shape
        local = pair_indices(k, pairs)
        M = len(local)
        if many_pairs(M, k):
            p = np.broadcast_to(local, (H, M, 2))
            if rank is not None:
                # The canonical order of a subset's views is the order of their ranks.
                r = rank[subsets]
                swap = np.take_along_axis(r, p[..., 0], 1) > np.take_along_axis(r, p[..., 1], 1)
                p = np.where(swap[..., None], p[..., ::-1], p)
            picked = tuple(v[subsets] for v in parts)
            out[g] = stacked_pair_motions(picked, np.ascontiguousarray(p))  # type: ignore[arg-type]
            continue
        i, j = np.take(subsets, local[:, 0], axis=1), np.take(subsets, local[:, 1], axis=1)
        if rank is not None:
            swap = np.take(rank, i) > np.take(rank, j)
            i, j = np.where(swap, j, i), np.where(swap, i, j)
        codes[g] = i * n + j
    if codes:
        every = np.concatenate([c.ravel() for c in codes.values()])
        formed, where = _distinct(every, n * n)
        qa, ta, qb, tb = pair_motions(parts, formed // n, formed % n)
        bank = StackedMotions(qa[None], ta[None], qb[None], tb[None])
        start = 0
        for g, c in codes.items():
            index = where[start : start + c.size].reshape(c.shape)
            start += c.size
            out[g] = gather_motions(bank, index, terms=PER_MOTION_TERMS)
    return [m for m in out if m is not None]


def _distinct(
    codes: NDArray[np.int64], n_codes: int
) -> tuple[NDArray[np.int64], NDArray[np.intp]]:
    """The distinct values of ``codes`` (in [0, n_codes)), ascending, and each code's position
    among them."""
    if n_codes <= 4 * codes.size + 65536:
        used = np.zeros(n_codes, dtype=bool)
        used[codes] = True
        position = np.cumsum(used) - 1
        return np.flatnonzero(used), np.take(position, codes)
    formed, inverse = np.unique(codes, return_inverse=True)
    return formed, inverse.ravel()


def _middle_eigenvalues(A: NDArray[np.float64]) -> NDArray[np.float64]:
    """The middle eigenvalue (H,) of symmetric 3x3 matrices A (H, 3, 3), in closed form (the
    trigonometric solution of the characteristic cubic); its error, up to about 1e-8 times
    the eigenvalues' scale where two of them nearly coincide, is bounded by the caller."""
    a00, a11, a22 = A[:, 0, 0], A[:, 1, 1], A[:, 2, 2]
    a01, a02, a12 = A[:, 0, 1], A[:, 0, 2], A[:, 1, 2]
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p = np.sqrt(
        (b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * (a01 * a01 + a02 * a02 + a12 * a12)) / 6.0
    )
    det = (
        b00 * (b11 * b22 - a12 * a12)
        - a01 * (a01 * b22 - a12 * a02)
        + a02 * (a01 * a12 - b11 * a02)
    )
    safe = np.where(p > 0, p, 1.0)
    phi = np.arccos(np.clip(det / (2.0 * safe * safe * safe), -1.0, 1.0)) / 3.0
    hi = q + 2.0 * p * np.cos(phi)
    lo = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    mid: NDArray[np.float64] = (3.0 * q - hi) - lo
    return mid


#: Relative to the eigenvalues' scale, the margin around MIN_AXIS_SPREAD within which the
#: closed-form middle eigenvalue (error below ~1.2e-8 of that scale, measured on 10^6 scatter
#: matrices down to nearly parallel axes) does not decide and ``eigvalsh`` does.
SPREAD_MARGIN = 1e-6


def axis_spread(scatter: NDArray[np.float64]) -> NDArray[np.float64]:
    """The middle eigenvalue (H,) of axis scatter matrices (H, 3, 3): in closed form where that
    decides the test against MIN_AXIS_SPREAD beyond doubt, else by ``eigvalsh`` (the value
    :func:`handeye.calibrate`'s test reads), so that the decision is ``eigvalsh``'s."""
    middle = _middle_eigenvalues(scatter)
    scale = np.abs(np.trace(scatter, axis1=1, axis2=2)) + np.abs(scatter).max(axis=(1, 2))
    near = ~(np.abs(middle - MIN_AXIS_SPREAD) > SPREAD_MARGIN * scale)  # NaN counts as near
    if near.any():
        middle[near] = np.linalg.eigvalsh(scatter[near])[:, 1]  # ascending: the middle one
    return middle


def solvable_sets(m: StackedMotions) -> NDArray[np.bool_]:
    """Per set (H,): a hand rotation of at least MIN_ROTATION_RAD and two non-parallel axes
    (the middle eigenvalue of the axis scatter at least MIN_AXIS_SPREAD: the test of
    :func:`handeye.calibrate`, see :func:`axis_spread`)."""
    ang, unit = m.hand_axes
    use = ang >= MIN_ROTATION_RAD
    axes = np.where(use[..., None], unit, 0.0)
    n_use = np.maximum(use.sum(axis=1), 1)
    scatter = np.swapaxes(axes, -1, -2) @ axes / n_use[:, None, None]
    spread = axis_spread(scatter)
    ok: NDArray[np.bool_] = (ang.max(axis=1) >= MIN_ROTATION_RAD) & (spread >= MIN_AXIS_SPREAD)
    return ok


def solve_batch(
    method: str,
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    subsets: ArrayLike | Sequence[ArrayLike],
    setup: Setup | str = Setup.EYE_IN_HAND,
    pairs: str = "all",
    *,
    distinct: bool = True,
) -> BatchSolution:
    """X of every view subset in one vectorised call.

    Parameters
    ----------
    method : str
        A closed form of :data:`handeye.solvers.CLOSED_FORMS` (AX = XB or AX = YB).
    T_base_flange : array_like, shape (N, 4, 4)
        Flange pose in the robot base per view, metres.
    T_cam_target : array_like, shape (N, 4, 4)
        Target pose in the camera per view, metres.
    subsets : array_like of int, shape (H, k), or a list of such arrays
        View indices of each subset, k >= 3 distinct views per row. Subsets of several sizes
        come as a list of (H_g, k_g) arrays: one call forms each view pair's motion once for all
        of them and solves them together; the rows of the result follow the list's order.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    pairs : {"all", "consecutive", "first"}
        The motions of each subset, as in :func:`handeye.calibrate` on that subset.
    distinct : bool
        Refuse a row that repeats a view (the default). False admits repeats, as bootstrap
        resamples have: a view paired with itself gives an identity motion, exactly as
        :func:`handeye.calibrate` on the repeated views does.

    Returns
    -------
    BatchSolution
        X (H, 4, 4) per subset, equal bit for bit to ``calibrate(T_base_flange[s],
        T_cam_target[s], setup, method, pairs).X`` for each solvable row s, and NaN where the
        subset does not determine X.
    """
    setup = Setup.parse(setup)
    info = get_solver(method)
    F = check_transforms(T_base_flange, "T_base_flange")
    C = check_transforms(T_cam_target, "T_cam_target")
    check_pose_pairs(F, C, "T_base_flange", "T_cam_target")
    listed = cast(Sequence[ArrayLike], subsets) if isinstance(subsets, (list, tuple)) else None
    ragged = listed is not None and all(np.ndim(g) == 2 for g in listed)
    given = listed if ragged and listed is not None else [cast(ArrayLike, subsets)]
    groups = [check_subsets(g, len(F), distinct) for g in given]
    motions = group_motions(F, C, groups, setup, pairs)
    oks = [solvable_sets(m) for m in motions]
    ok = np.concatenate(oks)
    X = np.full((len(ok), 4, 4), np.nan)
    if not ok.any():
        return BatchSolution(X, ok)
    if info.kind == "AX=XB":
        form = MOMENT_FORMS[info.name]
        parts = [Moments.of(m, form.moments) for m in motions]
        mo = Moments.concatenate(
            [p if o.all() else p.take(np.flatnonzero(o)) for p, o in zip(parts, oks, strict=True)]
        )
        X[ok] = form.solve(mo)
        return BatchSolution(X, ok)
    # H_i X C_i = Y  <=>  C_i inv(Y) = inv(X) inv(H_i): P = C, Q = inv(H), U = inv(Y), V = inv(X).
    Q = invert(setup.hand_poses(F))
    solver = cast(PoseSolver, info.func)
    rows = np.concatenate([np.arange(len(g)) for g in groups])
    which = np.concatenate([np.full(len(g), k) for k, g in enumerate(groups)])
    for h in np.flatnonzero(ok):
        s = groups[which[h]][rows[h]]
        _, V = solver(C[s], Q[s])
        X[h] = invert(V)
    return BatchSolution(X, ok)
