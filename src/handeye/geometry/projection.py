"""Pinhole projection with OpenCV's lens distortion, in numpy (no cv2).

The one implementation behind :mod:`handeye.calibration.evaluation`'s reprojection residuals,
:meth:`handeye.simulation.CameraModel.project` and :meth:`handeye.planning.PinholeCamera.project`.
It follows ``cv2.projectPoints`` for points already in the camera frame: normalised coordinates
``x = X / Z``, ``y = Y / Z``, then radial (with the rational denominator) and tangential
distortion, then the camera matrix (skew ``K[0, 1]`` included).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError

__all__ = ["project_pinhole"]


def project_pinhole(
    p_cam: ArrayLike, K: ArrayLike, dist: ArrayLike | None = None
) -> NDArray[np.float64]:
    """Image points of camera-frame points through a pinhole with OpenCV distortion.

    Parameters
    ----------
    p_cam : array_like, shape (..., 3)
        Points in the camera frame, metres (in front of the camera: z > 0; other points give
        whatever the division gives, inf or a mirrored point).
    K : array_like, shape (3, 3)
        Camera matrix ``[[fx, s, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
    dist : array_like, shape (k,), optional
        ``k1, k2, p1, p2[, k3[, k4, k5, k6]]`` (OpenCV order); None means no distortion.
        Thin-prism and tilt terms (12 or 14 coefficients) must be zero.

    Returns
    -------
    ndarray, shape (..., 2)
        Pixels ``uv``; equal to ``cv2.projectPoints`` to rounding when the skew is zero
        (``cv2.projectPoints`` ignores ``K[0, 1]``; here it adds ``s * y_distorted`` to u).

    Raises
    ------
    InvalidArgumentError
        Non-zero thin-prism or tilt coefficients.
    """
    p = np.asarray(p_cam, dtype=float)
    K = np.asarray(K, dtype=float)
    d = np.zeros(8) if dist is None else np.asarray(dist, dtype=float).ravel()
    if d.size > 8:
        if np.any(d[8:] != 0):
            raise InvalidArgumentError(
                f"dist: thin-prism/tilt coefficients are not supported here, got {d.tolist()}"
            )
        d = d[:8]
    d = np.concatenate([d, np.zeros(8 - d.size)])
    k1, k2, p1, p2, k3, k4, k5, k6 = d
    z = p[..., 2]
    x = p[..., 0] / z
    y = p[..., 1] / z
    r2 = x * x + y * y
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / (1 + r2 * (k4 + r2 * (k5 + r2 * k6)))
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    u = K[0, 0] * xd + K[0, 1] * yd + K[0, 2]
    v = K[1, 1] * yd + K[1, 2]
    return np.stack([u, v], axis=-1)
