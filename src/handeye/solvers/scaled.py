"""Projection of a linear solve's 3x3 block onto SO(3), as the linear methods prescribe."""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DegenerateMotionError
from handeye.geometry.so3 import project_to_so3

#: A linear solve's rotation block must have unit scale within this for its translation to be
#: trusted (exact data: 1; noise moves it by about the relative noise level).
SCALE_TOLERANCE = 0.1


def block_scale(M: NDArray[np.float64]) -> float:
    """cbrt(|det M|): the scale of a 3x3 block that should be a rotation."""
    return float(np.cbrt(abs(np.linalg.det(M))))


def normalize_rotation(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """Nearest rotation to M after scaling it to |det| = 1; a negative det flips its sign first.

    A linear solve returns the rotation only up to scale, and up to sign when the null vector's
    sign is arbitrary; dividing by cbrt(det) fixes both before the SVD projection, which then
    cannot return a reflection (det(R) < 0 is corrected explicitly as a last resort).
    """
    det = np.linalg.det(M)
    if not np.isfinite(det) or abs(det) < np.finfo(np.float32).eps:
        raise DegenerateMotionError(
            f"the linear solve returned a singular rotation block (det = {det:.3g}); the motions "
            "do not determine the rotation"
        )
    return project_to_so3(np.cbrt(np.sign(det) / abs(det)) * M)


def normalize_rotations(M: NDArray[np.float64]) -> NDArray[np.float64]:
    """:func:`normalize_rotation` of each block of a stack (H, 3, 3), each on its own."""
    det = np.linalg.det(M)
    bad = ~np.isfinite(det) | (np.abs(det) < np.finfo(np.float32).eps)
    if bad.any():
        normalize_rotation(M[int(np.argmax(bad))])  # raises, naming the determinant
    with np.errstate(divide="ignore"):
        return project_to_so3(np.cbrt(np.sign(det) / np.abs(det))[:, None, None] * M)
