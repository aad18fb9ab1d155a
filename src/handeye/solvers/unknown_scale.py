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


def _scale_system(
    m: Motions, R: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64], float]:
    """Normal matrix (4, 4), right-hand side (4,) and sum |t_A|^2 of the (t_X, s) system."""
    u = m.tb @ R.T  # R_X t_B
    J = np.concatenate([m.RA - np.eye(3), -u[:, :, None]], axis=2)  # (M, 3, 4)
    N = np.einsum("kai,kaj->ij", J, J)
    rhs = np.einsum("kai,ka->i", J, -m.ta)
    return N, rhs, float(np.einsum("ka,ka->", m.ta, m.ta))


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


def scale_inconsistency(m: Motions, X: NDArray[np.float64]) -> str | None:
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
