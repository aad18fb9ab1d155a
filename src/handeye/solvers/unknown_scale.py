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

from typing import cast

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DegenerateMotionError, InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.solvers.andreff import _andreff_normal
from handeye.solvers.motions import Motions
from handeye.solvers.registry import MotionSolver, get_solver
from handeye.solvers.scaled import normalize_rotation
from handeye.solvers.stacked import (
    TRANSLATION_MOMENTS,
    MomentFunction,
    Moments,
    moments_RA_t_of,
    sum_RA_of,
)

SCALE_MODES = ("known", "estimate")
#: Closed forms whose rotation step does not use the translations.
SCALE_METHODS = ("tsai", "park", "horaud", "andreff")
#: Warn when the best common factor differs from 1 by more than this ...
SCALE_WARN_DEVIATION = 0.05
#: ... and the translation residual with it is below this fraction of the residual without.
SCALE_WARN_GAIN = 0.5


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


#: The moments of the (t_X, s) system: the translation's, and ``ta_tb``, ``tb_tb``, ``ta_ta``
#: (sums of the outer products of the motions' translations).
SCALE_MOMENTS: dict[str, MomentFunction] = {
    **TRANSLATION_MOMENTS,
    "ta_tb": lambda m: np.swapaxes(m.ta, -1, -2) @ m.tb,
    "tb_tb": lambda m: np.swapaxes(m.tb, -1, -2) @ m.tb,
    "ta_ta": lambda m: np.swapaxes(m.ta, -1, -2) @ m.ta,
}


def _scale_system(
    m: Motions | Moments, R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Normal matrix (4, 4), right-hand side (4,) and sum |t_A|^2 of the (t_X, s) system, from
    the motions' :data:`SCALE_MOMENTS` (a one-set :class:`Moments` or the motions themselves).

    Rows ``J_k = [R_A - I, -R t_B]``, right-hand side ``-t_A``: ``J^T J`` and ``J^T (-t_A)`` are
    sums of the moments, so no per-motion work happens here.
    """
    mo = m if isinstance(m, Moments) else Moments.of(m.stacked, SCALE_MOMENTS)
    S = sum_RA_of(mo)[0]
    W_ta, W_tb = (w[0] for w in moments_RA_t_of(mo))
    tb_sum, ta_sum = mo["tb_sum"][0], mo["ta_sum"][0]
    # sum (R_A - I)^T R t_B = sum_{i,l} R[i, l] W_tb[i, :, l] - R sum t_B.
    cross = np.einsum("il,ijl->j", R, W_tb) - R @ tb_sum
    N = np.empty((4, 4))
    N[:3, :3] = 2.0 * mo["count"][0] * np.eye(3) - S - S.T
    N[:3, 3] = N[3, :3] = -cross
    N[3, 3] = np.trace(mo["tb_tb"][0])  # |R t_B|^2 = |t_B|^2
    rhs = np.empty(4)
    rhs[:3] = ta_sum - np.einsum("iji->j", W_ta)  # -sum (R_A - I)^T t_A
    rhs[3] = np.sum(R * mo["ta_tb"][0])  # sum (R t_B) . t_A
    return N, rhs, float(np.trace(mo["ta_ta"][0]))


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
    N, rhs, _ = _scale_system(m, R)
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


def scale_inconsistency(m: Motions | Moments, X: NDArray[np.float64]) -> str | None:
    """A warning when the camera translations fit the hand motions far better after one common
    factor (they look like structure-from-motion output of unknown scale), else None."""
    R, t = X[:3, :3], X[:3, 3]
    N, rhs, taa = _scale_system(m, R)
    ev = np.linalg.eigvalsh(N)
    if ev[0] <= 1e-8 * ev[-1]:
        return None  # the scale is not determined by these motions: nothing to compare
    x = np.linalg.solve(N, rhs)
    res_fit = max(taa - float(rhs @ x), 0.0)
    x1 = np.concatenate([t, [1.0]])
    res_one = max(float(x1 @ N @ x1 - 2.0 * rhs @ x1 + taa), 0.0)
    s = float(x[3])
    if abs(s - 1.0) > SCALE_WARN_DEVIATION and res_fit < SCALE_WARN_GAIN**2 * res_one:
        gain = np.sqrt(res_one / max(res_fit, 1e-300))
        return (
            f"the camera translations fit the robot motions {gain:.3g}x "
            f"better after scaling them by {s:.4g}: if they come from structure from motion or "
            "visual odometry (unknown scale), pass scale='estimate'; otherwise check the units"
        )
    return None
