"""Hand-eye calibration when the camera translations are known only up to a common scale.

Monocular structure from motion and visual odometry give camera poses whose translations are
``t_B / s`` for an unknown factor s. Mapping: A_k = hand motion, B_k = camera motion with
translation ``t_B`` as given, X = the hand-eye transform. The rotation equations do not involve
translations, so R_X comes from a rotation-only step (Tsai, Park, Horaud; Andreff's rotation
equations alone); then ``R_A t_X + t_A = R_X (s t_B) + t_X`` is linear in (t_X, s):
``(R_A - I) t_X - s R_X t_B = -t_A`` (Andreff, Horaud and Espiau 1999, section 4, with the
scale as an unknown), solved in least squares.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DegenerateMotionError, InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.solvers.andreff import _andreff_normal
from handeye.solvers.motions import Motions
from handeye.solvers.registry import MotionSolver, get_solver
from handeye.solvers.scale_fit import (
    SCALE_MOMENTS,
    SCALE_WARN_DEVIATION,
    SCALE_WARN_GAIN,
    fit_scale,
    looks_scaled,
    scale_system,
)
from handeye.solvers.scaled import normalize_rotation
from handeye.solvers.stacked import Moments, gather_motions
from handeye.stats import t_ppf

__all__ = [
    "SCALE_ALPHA",
    "SCALE_METHODS",
    "SCALE_MIN_FOLDS",
    "SCALE_MODES",
    "SCALE_MOMENTS",
    "SCALE_WARN_DEVIATION",
    "SCALE_WARN_GAIN",
    "ScaleMismatch",
    "check_scale_mode",
    "rotation_only",
    "scale_inconsistency",
    "scale_jackknife",
    "scale_mismatch",
    "solve_with_scale",
]

SCALE_MODES = ("known", "estimate")
#: Two-sided false-alarm rate of the scale test against the factor's own noise (see
#: :func:`scale_mismatch`).
SCALE_ALPHA = 1e-2
#: Fewest leave-one-view-out folds for the factor's jackknife standard error.
SCALE_MIN_FOLDS = 4
#: Closed forms whose rotation step does not use the translations.
SCALE_METHODS = ("tsai", "park", "horaud", "andreff")


def check_scale_mode(scale: str, method: str) -> None:
    """Raise :class:`InvalidArgumentError` for an unknown mode or a method that cannot solve
    the scale."""
    if scale not in SCALE_MODES:
        raise InvalidArgumentError(f"scale: expected one of {SCALE_MODES}, got {scale!r}")
    if scale == "estimate" and method not in SCALE_METHODS:
        raise InvalidArgumentError(
            f"scale='estimate' needs a rotation step free of translations: use one of "
            f"{', '.join(SCALE_METHODS)}, not {method!r}"
        )


def rotation_only(method: str, m: Motions) -> NDArray[np.float64]:
    """R_X (3, 3) from the rotation equations of ``method`` alone."""
    if method == "andreff":
        _, _, rot_gram = _andreff_normal(m.stacked)
        _, vecs = np.linalg.eigh(rot_gram[0])
        return normalize_rotation(vecs[:, 0].reshape(3, 3))
    X = cast(MotionSolver, get_solver(method).func)(m)
    R: NDArray[np.float64] = np.asarray(X)[:3, :3]
    return R


def solve_with_scale(method: str, m: Motions) -> tuple[NDArray[np.float64], float]:
    """X (4, 4) with metric translation and the factor s (camera translations times s are
    metric), from motions whose camera translations share one unknown scale."""
    R = rotation_only(method, m)
    N3, rhs3, _ = scale_system(m, R)
    N, rhs = N3[0], rhs3[0]
    ev = np.linalg.eigvalsh(N)
    if ev[0] <= 1e-12 * ev[-1]:
        raise DegenerateMotionError(
            "scale='estimate': the motions do not determine translation and scale together "
            f"(normal matrix eigenvalues {ev[0]:.3g} .. {ev[-1]:.3g}), as when every camera "
            "motion rotates about one common point; add views that translate the camera"
        )
    x = np.linalg.solve(N, rhs)
    if x[3] <= 0:
        raise DegenerateMotionError(
            f"scale='estimate': the fitted scale is {x[3]:.3g} (must be positive); the camera "
            "translations do not follow the hand motions"
        )
    return make_transform(R, x[:3]), float(x[3])


@dataclass(frozen=True)
class ScaleMismatch:
    """The camera translations fit the hand motions far better after one common factor.

    Attributes
    ----------
    s : float
        The best factor: the camera translations times s fit the robot's metres.
    gain : float
        The translation residuals' RMS with s = 1 over that with s.
    sigma : float
        s's standard error, the jackknife over the views (NaN when it cannot be formed: moments
        without the views' motions, or fewer than :data:`SCALE_MIN_FOLDS` folds that fix s).
    limit : float
        The deviation ``|s - 1|`` beyond which the factor counts (see :func:`scale_mismatch`).
    """

    s: float
    gain: float
    sigma: float
    limit: float

    def describe(self) -> str:
        """``"0.8001 +- 0.0021"``: s with its standard error where there is one."""
        return f"{self.s:.4g}" + (f" +- {self.sigma:.2g}" if np.isfinite(self.sigma) else "")


def scale_mismatch(m: Motions | Moments, X: NDArray[np.float64]) -> ScaleMismatch | None:
    """The factor when the camera translations fit the hand motions far better after one common
    factor ``s``, else None; X (4, 4) gives R_X.

    Two conditions, both needed. Practical (:func:`handeye.solvers.scale_fit.looks_scaled`): s
    off 1 by more than :data:`SCALE_WARN_DEVIATION` (5 %, beyond the model errors real sets
    show: 0.5 % on ric_charuco, 6 % with a gain of 1.9 on ric_10x10) and the residual with it
    below a quarter of both that with s = 1 and that without the camera translations.
    Statistical: ``|s - 1|`` beyond ``t(1 - SCALE_ALPHA / 2, k - 1)`` times s's jackknife
    standard error over the views (k folds), so that where the motions fix s poorly (few
    views, small camera translations) an exact target size is not flagged in noise; on
    simulated captures of 6-20 views the jackknife's z-score of an exact size has a standard
    deviation of 0.9-1.2. With :class:`Moments` (no views) only the first applies.
    """
    s, res, _ = fit_scale(m, X[:3, :3])
    if not looks_scaled(s, res)[0]:
        return None
    sigma, k = scale_jackknife(m, X[:3, :3]) if isinstance(m, Motions) else (float("nan"), 0)
    limit = SCALE_WARN_DEVIATION
    if np.isfinite(sigma):
        limit = max(limit, t_ppf(1.0 - SCALE_ALPHA / 2.0, k - 1) * sigma)
    if abs(s[0] - 1.0) <= limit:
        return None
    gain = float(np.sqrt(res[0, 0] / max(res[0, 1], 1e-300)))
    return ScaleMismatch(float(s[0]), gain, sigma, float(limit))


def scale_jackknife(m: Motions, R: NDArray[np.float64]) -> tuple[float, int]:
    """Jackknife standard error over the views of the best common factor s at rotation R
    (3, 3), and the number k of leave-one-view-out folds whose motions fix s; NaN when k <
    :data:`SCALE_MIN_FOLDS`.

    Fold v holds the motions that do not involve view v: its moments are the set's minus those
    of v's motions, so all folds cost O(M) for M motions. R stays the full set's (its own
    noise is second order in s).
    """
    st = m.stacked
    full = Moments.of(st, SCALE_MOMENTS)
    touching = [np.flatnonzero((m.pairs == v).any(axis=1)) for v in np.unique(m.pairs)]
    own = Moments.concatenate(
        [Moments.of(gather_motions(st, idx[None]), SCALE_MOMENTS) for idx in touching]
    )
    s, _, ok = fit_scale(full - own, R)
    s = s[ok]
    k = len(s)
    if k < SCALE_MIN_FOLDS:
        return float("nan"), k
    return float(np.sqrt((k - 1) / k * np.sum((s - s.mean()) ** 2))), k


def scale_inconsistency(m: Motions | Moments, X: NDArray[np.float64]) -> str | None:
    """A warning when the camera translations fit the hand motions far better after one common
    factor (they look like structure-from-motion output of unknown scale), else None."""
    found = scale_mismatch(m, X)
    if found is None:
        return None
    return (
        f"the camera translations fit the robot motions {found.gain:.3g}x "
        f"better after scaling them by {found.describe()}: if they come from structure from "
        "motion or visual odometry (unknown scale), pass scale='estimate'; otherwise check the "
        "units and the target's size"
    )
