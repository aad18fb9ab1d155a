"""Motion quaternions with consistent signs, and Horaud's eq. (47) estimate of q_X from them.

R. Horaud and F. Dornaika, "Hand-eye calibration", Int. J. Robotics Research 14(3):195-210, 1995.

Mapping: q_A, q_B are the quaternions (w, x, y, z) of the motion rotations (A_k hand, B_k camera),
q_X that of the hand-eye rotation, so that q_A q_X = q_X q_B. The sign fix needs a rough q_X and
Horaud's estimate needs sign-consistent quaternions, so both live here, below
:mod:`~handeye.solvers.motions` (which caches the fixed quaternions) and the solvers. The
computation is the stacked one of :mod:`handeye.solvers.stacked`, run on one set.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.solvers.stacked import consistent_stacked, horaud_quaternions


def horaud_quaternion(qa: NDArray[np.float64], qb: NDArray[np.float64]) -> NDArray[np.float64]:
    """q_X (4,) from sign-consistent motion quaternions (M, 4) by eq. (47) (one set of
    :func:`handeye.solvers.stacked.horaud_quaternions`)."""
    q: NDArray[np.float64] = horaud_quaternions(qa[None], qb[None])[0]
    return q


def consistent_quaternions(
    qa: NDArray[np.float64], qb: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Quaternions (M, 4) of motion rotations with matching signs, so that q_A q_X = q_X q_B
    (one set of :func:`handeye.solvers.stacked.consistent_stacked`)."""
    a, b = consistent_stacked(qa[None], qb[None])
    return a[0], b[0]
