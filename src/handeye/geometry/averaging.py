"""Means of rotations and poses, and the spread of a pose stack about its mean.

The spread of a transform that should stay constant across views (for eye-in-hand the board pose in
the base, ``T_base_target``) is the calibration's self-consistency measure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.geometry.se3 import make_transform, pose_distance
from handeye.geometry.so3 import project_to_so3


def mean_rotation(R: ArrayLike) -> NDArray[np.float64]:
    """Chordal L2 mean (..., 3, 3) of rotations (..., N, 3, 3) along axis -3: the rotation
    nearest to their arithmetic mean."""
    return project_to_so3(np.mean(np.asarray(R, dtype=float), axis=-3))


def mean_transform(T: ArrayLike) -> NDArray[np.float64]:
    """Mean pose (..., 4, 4) of stacks (..., N, 4, 4) along axis -3: chordal mean rotation,
    mean translation."""
    T = np.asarray(T, dtype=float)
    return make_transform(mean_rotation(T[..., :3, :3]), T[..., :3, 3].mean(axis=-2))


@dataclass(frozen=True)
class Spread:
    """Deviation of each pose of a stack from the stack's mean pose.

    Attributes
    ----------
    mean : ndarray, shape (4, 4)
        The mean pose (metres).
    rot_dev_rad : ndarray, shape (N,)
        Geodesic angle between each pose's rotation and the mean rotation, radians.
    trans_dev_m : ndarray, shape (N,)
        Distance between each pose's origin and the mean origin, metres.
    """

    mean: NDArray[np.float64]
    rot_dev_rad: NDArray[np.float64]
    trans_dev_m: NDArray[np.float64]

    @property
    def rot_rms_deg(self) -> float:
        """Root-mean-square rotation deviation, degrees."""
        return float(np.degrees(np.sqrt(np.mean(self.rot_dev_rad**2))))

    @property
    def trans_rms_mm(self) -> float:
        """Root-mean-square translation deviation, millimetres."""
        return float(1e3 * np.sqrt(np.mean(self.trans_dev_m**2)))


def pose_spread(T: ArrayLike) -> Spread:
    """Spread of a pose stack (N, 4, 4) about its :func:`mean_transform`."""
    T = np.asarray(T, dtype=float)
    mean = mean_transform(T)
    ang, dist = pose_distance(mean, T)
    return Spread(mean=mean, rot_dev_rad=ang, trans_dev_m=dist)
