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

from collections.abc import Callable
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.checks import check_pose_pairs, check_transforms
from handeye.geometry.se3 import invert
from handeye.setup import Setup
from handeye.solvers.andreff import solve_andreff_stacked
from handeye.solvers.daniilidis import solve_daniilidis_stacked
from handeye.solvers.diagnostics import MIN_AXIS_SPREAD, MIN_ROTATION_RAD
from handeye.solvers.horaud import solve_horaud_stacked
from handeye.solvers.motions import (
    many_pairs,
    pair_indices,
    pair_motions,
    pose_ranks,
    stacked_pair_motions,
    view_parts,
)
from handeye.solvers.park import solve_park_stacked
from handeye.solvers.registry import PoseSolver, get_solver
from handeye.solvers.stacked import PER_MOTION_TERMS, StackedMotions, gather_motions
from handeye.solvers.tsai import solve_tsai_stacked

#: The stacked form of every AX = XB solver: X (H, 4, 4) from H motion sets.
STACKED_SOLVERS: dict[str, Callable[[StackedMotions], NDArray[np.float64]]] = {
    "tsai": solve_tsai_stacked,
    "park": solve_park_stacked,
    "horaud": solve_horaud_stacked,
    "andreff": solve_andreff_stacked,
    "daniilidis": solve_daniilidis_stacked,
}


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
    them for that subset alone (``"all"`` pairs oriented by the canonical view order).

    A subset of few views has its motions formed pair by pair (:func:`pair_motions`), so each
    distinct (ordered) pair of views is formed once for the whole batch and gathered; a subset
    of many views forms its own from per-view products, as a single solve of it does.
    """
    H, k = subsets.shape
    if pairs == "spread":
        raise InvalidArgumentError(
            "pairs='spread' is for large captures; the subsets of a batch take 'all', "
            "'consecutive' or 'first'"
        )
    hand = setup.hand_poses(T_base_flange)
    parts = view_parts(
        hand[:, :3, :3], hand[:, :3, 3], T_cam_target[:, :3, :3], T_cam_target[:, :3, 3]
    )
    local = pair_indices(k, pairs)
    M = len(local)
    if many_pairs(M, k):
        p = np.broadcast_to(local, (H, M, 2))
        if pairs == "all":
            # The canonical order of a subset's views is the order of their ranks among all.
            rank = pose_ranks(T_base_flange, T_cam_target)[subsets]
            swap = np.take_along_axis(rank, p[..., 0], 1) > np.take_along_axis(rank, p[..., 1], 1)
            p = np.where(swap[..., None], p[..., ::-1], p)
        picked = tuple(v[subsets] for v in parts)
        return stacked_pair_motions(picked, np.ascontiguousarray(p))  # type: ignore[arg-type]
    i, j = subsets[:, local[:, 0]], subsets[:, local[:, 1]]
    if pairs == "all":
        rank = pose_ranks(T_base_flange, T_cam_target)
        swap = rank[i] > rank[j]
        i, j = np.where(swap, j, i), np.where(swap, i, j)
    n = len(T_base_flange)
    code = i * n + j
    if n * n <= 2 * code.size:
        # Every ordered pair of the views (a view with itself included: repeats).
        formed, where = np.arange(n * n), code
    else:
        formed, inverse = np.unique(code, return_inverse=True)
        where = inverse.reshape(code.shape)
    qa, ta, qb, tb = pair_motions(parts, formed // n, formed % n)
    pairs_formed = StackedMotions(qa[None], ta[None], qb[None], tb[None])
    return gather_motions(pairs_formed, where, terms=PER_MOTION_TERMS)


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


def solvable_sets(m: StackedMotions) -> NDArray[np.bool_]:
    """Per set (H,): a hand rotation of at least MIN_ROTATION_RAD and two non-parallel axes
    (the middle eigenvalue of the axis scatter at least MIN_AXIS_SPREAD: the test of
    :func:`handeye.calibrate`, decided by ``eigvalsh`` for every set near the threshold)."""
    ang, unit = m.hand_axes
    use = ang >= MIN_ROTATION_RAD
    axes = np.where(use[..., None], unit, 0.0)
    n_use = np.maximum(use.sum(axis=1), 1)
    scatter = np.swapaxes(axes, -1, -2) @ axes / n_use[:, None, None]
    middle = _middle_eigenvalues(scatter)
    scale = np.abs(np.trace(scatter, axis1=1, axis2=2)) + np.abs(scatter).max(axis=(1, 2))
    near = ~(np.abs(middle - MIN_AXIS_SPREAD) > SPREAD_MARGIN * scale)  # NaN counts as near
    if near.any():
        middle[near] = np.linalg.eigvalsh(scatter[near])[:, 1]  # ascending: the middle one
    ok: NDArray[np.bool_] = (ang.max(axis=1) >= MIN_ROTATION_RAD) & (middle >= MIN_AXIS_SPREAD)
    return ok


def solve_batch(
    method: str,
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    subsets: ArrayLike,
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
    subsets : array_like of int, shape (H, k)
        View indices of each subset, k >= 3 distinct views per row.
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
    s = check_subsets(subsets, len(F), distinct)
    m = stacked_motions(F, C, s, setup, pairs)
    ok = solvable_sets(m)
    X = np.full((len(s), 4, 4), np.nan)
    if not ok.any():
        return BatchSolution(X, ok)
    if info.kind == "AX=XB":
        good = m if ok.all() else StackedMotions(m.qa[ok], m.ta[ok], m.qb[ok], m.tb[ok])
        X[ok] = STACKED_SOLVERS[info.name](good)
        return BatchSolution(X, ok)
    # H_i X C_i = Y  <=>  C_i inv(Y) = inv(X) inv(H_i): P = C, Q = inv(H), U = inv(Y), V = inv(X).
    Q = invert(setup.hand_poses(F))
    solver = cast(PoseSolver, info.func)
    for h in np.flatnonzero(ok):
        _, V = solver(C[s[h]], Q[s[h]])
        X[h] = invert(V)
    return BatchSolution(X, ok)
