"""Whether a set of motions determines the hand-eye transform, and how well.

AX = XB fixes X only when the hand rotates about at least two non-parallel axes. The rotation
axes of the motions A_k are collected in a scatter matrix ``S = mean(a_k a_k^T)`` (unit axes of
motions that rotate by at least ``min_angle_rad``); its eigenvalues ``l1 >= l2 >= l3`` say how the
axes spread: parallel axes give l2 = l3 = 0, axes spread over a plane give l3 = 0, a full spread
gives l1 = l2 = l3 = 1/3. The translation system ``(I - R_A) t = ...`` is then conditioned by
``cond(sum (I - R_A)^T (I - R_A))``, reported as ``condition_number``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DegenerateMotionError
from handeye.solvers.motions import Motions
from handeye.solvers.stacked import TRANSLATION_MOMENTS, MomentFunction, StackedMotions

#: Below this rotation (radians) a motion carries no usable axis.
MIN_ROTATION_RAD = 1e-3
#: Below this middle eigenvalue of the axis scatter, the axes count as parallel.
MIN_AXIS_SPREAD = 1e-6
#: Soft limits: warn below these.
WARN_MAX_ROTATION_RAD = np.radians(5.0)
WARN_AXIS_SPREAD = 1e-2
WARN_MIN_VIEWS = 5


def few_views_note(n_views: int) -> str:
    """The note on a capture of fewer than :data:`WARN_MIN_VIEWS` views."""
    return f"only {n_views} views: capture at least {WARN_MIN_VIEWS}, better 10 to 20"


def few_views_count(note: str) -> int | None:
    """The view count of a :func:`few_views_note`, or None for another note."""
    head, _, rest = note.partition(" views: capture at least ")
    count = head.removeprefix("only ")
    return int(count) if head.startswith("only ") and count.isdigit() and rest else None


@dataclass(frozen=True)
class MotionDiagnostics:
    """What the motions say about the solvability of AX = XB.

    Attributes
    ----------
    n_views, n_motions : int
    rotation_angles_rad : ndarray, shape (M,)
        Rotation angle of each hand motion A_k, radians (empty in the diagnostics of a
        leave-one-view-out fold, which are formed from sums, see :func:`diagnostics_from_sums`).
    min_rotation_rad, max_rotation_rad : float
    axis_scatter_eigenvalues : ndarray, shape (3,)
        Eigenvalues of the axis scatter matrix, descending.
    condition_number : float
        Condition number of the translation normal matrix (inf when singular).
    warnings : tuple of str
        Soft problems (few views, small rotations, nearly parallel axes).
    """

    n_views: int
    n_motions: int
    rotation_angles_rad: NDArray[np.float64]
    min_rotation_rad: float
    max_rotation_rad: float
    axis_scatter_eigenvalues: NDArray[np.float64]
    condition_number: float
    warnings: tuple[str, ...] = field(default=())

    def describe(self) -> str:
        """One line with the figures, degrees for angles."""
        ev = ", ".join(f"{v:.3g}" for v in self.axis_scatter_eigenvalues)
        return (
            f"{self.n_views} views, {self.n_motions} motions; hand rotations "
            f"{np.degrees(self.min_rotation_rad):.3g}..{np.degrees(self.max_rotation_rad):.3g} "
            f"deg; axis scatter eigenvalues ({ev}); condition number "
            f"{self.condition_number:.3g}"
        )


def diagnose_motions(motions: Motions | NDArray[np.float64], n_views: int) -> MotionDiagnostics:
    """Diagnostics of the hand motions; does not raise (see :func:`require_solvable`).

    ``motions`` is a :class:`~handeye.solvers.motions.Motions` or a stack A (M, 4, 4) of hand
    motions.
    """
    m = motions if isinstance(motions, Motions) else Motions.from_matrices(motions, motions)
    v = m.qa[:, 1:]
    s = np.sqrt(np.einsum("ij,ij->i", v, v))
    ang = 2.0 * np.arctan2(s, m.qa[:, 0])
    use = ang >= MIN_ROTATION_RAD
    n_use = int(use.sum())
    axes = v[use] / s[use, None]
    return diagnostics_from_sums(n_views, len(m), ang, axes.T @ axes, n_use, m.sum_RA)


def _axis_sums(m: StackedMotions) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per set: sum of a a^T (H, 3, 3) over the unit axes a of the hand motions rotating by at
    least MIN_ROTATION_RAD, and their number (H,)."""
    v = m.qa[..., 1:]
    s = np.sqrt(np.einsum("hmi,hmi->hm", v, v))
    use = 2.0 * np.arctan2(s, m.qa[..., 0]) >= MIN_ROTATION_RAD
    axes = np.where(use[..., None], v / np.maximum(s, 1e-300)[..., None], 0.0)
    return np.swapaxes(axes, -1, -2) @ axes, use.sum(axis=1).astype(float)


#: The moments behind the diagnostics: the axis scatter sum and count (:func:`_axis_sums`) and
#: ``qa_qa`` (sum R_A); the angle extremes are not sums and are found separately.
DIAGNOSTIC_MOMENTS: dict[str, MomentFunction] = {
    "axis_scatter": lambda m: _axis_sums(m)[0],
    "axis_count": lambda m: _axis_sums(m)[1],
    "qa_qa": TRANSLATION_MOMENTS["qa_qa"],
}


def diagnostics_from_sums(
    n_views: int,
    n_motions: int,
    angles: NDArray[np.float64],
    scatter_sum: NDArray[np.float64],
    n_use: int,
    sum_RA: NDArray[np.float64],
    extremes: tuple[float, float] | None = None,
) -> MotionDiagnostics:
    """Diagnostics from the motions' sums: the hand rotation angles (M,), the axis scatter sum
    (3, 3) over the ``n_use`` usable axes, and sum R_A (3, 3).

    ``extremes`` = (smallest, largest) rotation angle, radians, when ``angles`` is not given
    (empty): the diagnostics of a leave-one-view-out fold, whose sums come from the all-pairs
    moments and whose per-motion angles are not formed.
    """
    SA = sum_RA
    # One batched call for the axis scatter and the translation normal matrix.
    both = np.stack([scatter_sum / max(n_use, 1), 2.0 * n_motions * np.eye(3) - SA - SA.T])
    eig = np.asarray(np.linalg.eigvalsh(both), dtype=np.float64)
    ev: NDArray[np.float64] = eig[0, ::-1] if n_use else np.zeros(3)
    ew = eig[1]
    cond = float(ew[-1] / ew[0]) if ew[0] > 1e-12 * max(ew[-1], 1e-300) else float("inf")
    if extremes is None:
        extremes = (float(angles.min()), float(angles.max())) if angles.size else (0.0, 0.0)
    lo, hi = extremes
    notes = []
    if n_views < WARN_MIN_VIEWS:
        notes.append(few_views_note(n_views))
    if n_motions and hi < WARN_MAX_ROTATION_RAD:
        notes.append(
            f"the largest hand rotation is {np.degrees(hi):.2f} deg: rotations of 20 deg "
            "or more between views make the result far less sensitive to noise"
        )
    if MIN_AXIS_SPREAD <= ev[1] < WARN_AXIS_SPREAD:
        notes.append(
            f"rotation axes are nearly parallel (axis scatter eigenvalues "
            f"{ev[0]:.3g}, {ev[1]:.3g}, {ev[2]:.3g}): {_weak_translation(ew)}; rotate about "
            "differing axes"
        )
    return MotionDiagnostics(
        n_views=n_views,
        n_motions=n_motions,
        rotation_angles_rad=angles,
        min_rotation_rad=lo,
        max_rotation_rad=hi,
        axis_scatter_eigenvalues=ev,
        condition_number=cond,
        warnings=tuple(notes),
    )


def _weak_translation(ew: NDArray[np.float64]) -> str:
    """How badly the translation of X is determined along its weakest direction.

    The translation solves the stacked ``(R_A_k - I) t = rhs_k`` in least squares; with white
    errors of standard deviation s (metres, per component) in the right-hand sides, the error of
    t along an eigenvector of the normal matrix ``sum (R_A_k - I)^T (R_A_k - I)`` with eigenvalue
    l has standard deviation ``s / sqrt(l)``. Motions about nearly one axis leave the smallest
    eigenvalue, along that axis, near zero.
    """
    if ew[0] <= 0:
        return "the translation of X along the common axis is undetermined"
    weak, strong = 1.0 / np.sqrt(ew[0]), 1.0 / np.sqrt(ew[-1])
    return (
        f"X's translation along the common axis is determined to {weak:.3g} mm per mm of error "
        f"in the motions' translations, {weak / strong:.3g} times worse than across it "
        f"({strong:.3g} mm per mm)"
    )


def require_solvable(diag: MotionDiagnostics) -> None:
    """Raise :class:`DegenerateMotionError` when the motions cannot determine X.

    The message names the failed condition and its figures.
    """
    if diag.max_rotation_rad < MIN_ROTATION_RAD:
        raise DegenerateMotionError(
            f"all hand rotations are tiny: the largest is {np.degrees(diag.max_rotation_rad):.3g} "
            f"deg (< {np.degrees(MIN_ROTATION_RAD):.3g} deg), so the hand-eye rotation is "
            f"undetermined ({diag.describe()}); rotate the flange between views"
        )
    ev = diag.axis_scatter_eigenvalues
    if ev[1] < MIN_AXIS_SPREAD:
        raise DegenerateMotionError(
            "fewer than two non-parallel rotation axes: the hand motions all rotate about one "
            f"axis (axis scatter eigenvalues {ev[0]:.3g}, {ev[1]:.3g}, {ev[2]:.3g}; second "
            f"< {MIN_AXIS_SPREAD:.0e}; condition number {diag.condition_number:.3g}), which "
            "leaves the translation along that axis undetermined; add views rotated about a "
            "different axis"
        )
