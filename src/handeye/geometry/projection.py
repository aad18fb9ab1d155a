"""Pinhole projection with OpenCV's lens distortion, in numpy (no cv2).

The one implementation behind :mod:`handeye.calibration.evaluation`'s reprojection residuals,
:meth:`handeye.simulation.CameraModel.project` and :meth:`handeye.planning.PinholeCamera.project`.
It follows ``cv2.projectPoints`` for points already in the camera frame: normalised coordinates
``x = X / Z``, ``y = Y / Z``, then radial (with the rational denominator) and tangential
distortion, then the camera matrix (skew ``K[0, 1]`` included). :func:`project_pinhole_jacobian`
adds the derivative with respect to the camera-frame point, which the refiners' analytic
Jacobians compose with the chain's.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError

__all__ = ["project_pinhole", "project_pinhole_jacobian"]

_F64 = NDArray[np.float64]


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
    x, y, r2 = _normalised(p)
    xd, yd, _, _ = _distorted(x, y, r2, _coefficients(dist))
    return _pixels(K, xd, yd)


def project_pinhole_jacobian(
    p_cam: ArrayLike, K: ArrayLike, dist: ArrayLike | None = None
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """:func:`project_pinhole`'s image points and their derivative with respect to the point.

    Parameters are :func:`project_pinhole`'s (the same ``Raises``).

    Returns
    -------
    uv : ndarray, shape (..., 2)
        Pixels, bit for bit :func:`project_pinhole`'s.
    J : ndarray, shape (..., 2, 3)
        ``d uv / d p_cam``, pixels per metre: the chain rule through the normalised
        coordinates, the distortion (radial with its rational denominator, tangential) and
        the camera matrix with its skew.
    """
    p = np.asarray(p_cam, dtype=float)
    K = np.asarray(K, dtype=float)
    d = _coefficients(dist)
    x, y, r2 = _normalised(p)
    xd, yd, radial, den = _distorted(x, y, r2, d)
    k1, k2, p1, p2, k3, k4, k5, k6 = d
    d_num = k1 + r2 * (2 * k2 + 3 * k3 * r2)
    d_den = k4 + r2 * (2 * k5 + 3 * k6 * r2)
    d_radial = (d_num - radial * d_den) / den  # d radial / d r2
    cross = 2 * x * y * d_radial + 2 * p1 * x + 2 * p2 * y  # d xd / d y = d yd / d x
    xd_x = radial + 2 * x * x * d_radial + 2 * p1 * y + 6 * p2 * x
    yd_y = radial + 2 * y * y * d_radial + 6 * p1 * y + 2 * p2 * x
    # d uv / d (x, y): the camera matrix's upper 2 x 2 block times the distortion's Jacobian.
    ux, uy = K[0, 0] * xd_x + K[0, 1] * cross, K[0, 0] * cross + K[0, 1] * yd_y
    vx, vy = K[1, 1] * cross, K[1, 1] * yd_y
    # d (x, y) / d p_cam = [[1, 0, -x], [0, 1, -y]] / z.
    rows = [[ux, uy, -(ux * x + uy * y)], [vx, vy, -(vx * x + vy * y)]]
    J = np.stack([np.stack(r, axis=-1) for r in rows], axis=-2) / p[..., 2, None, None]
    return _pixels(K, xd, yd), J


def _coefficients(dist: ArrayLike | None) -> NDArray[np.float64]:
    """The eight coefficients ``k1, k2, p1, p2, k3, k4, k5, k6`` of ``dist`` (missing ones
    zero), refusing non-zero thin-prism or tilt terms."""
    d = np.zeros(8) if dist is None else np.asarray(dist, dtype=float).ravel()
    if d.size > 8:
        if np.any(d[8:] != 0):
            raise InvalidArgumentError(
                f"dist: thin-prism/tilt coefficients are not supported here, got {d.tolist()}"
            )
        d = d[:8]
    return np.concatenate([d, np.zeros(8 - d.size)])


def _normalised(p: NDArray[np.float64]) -> tuple[_F64, _F64, _F64]:
    """Normalised coordinates ``x = X / Z``, ``y = Y / Z`` and ``r2 = x^2 + y^2``."""
    z = p[..., 2]
    x = p[..., 0] / z
    y = p[..., 1] / z
    return x, y, x * x + y * y


def _distorted(x: _F64, y: _F64, r2: _F64, d: _F64) -> tuple[_F64, _F64, _F64, _F64]:
    """Distorted normalised coordinates ``xd``, ``yd``, the radial factor and its rational
    denominator (OpenCV's model)."""
    k1, k2, p1, p2, k3, k4, k5, k6 = d
    den = 1 + r2 * (k4 + r2 * (k5 + r2 * k6))
    radial = (1 + r2 * (k1 + r2 * (k2 + r2 * k3))) / den
    xd = x * radial + 2 * p1 * x * y + p2 * (r2 + 2 * x * x)
    yd = y * radial + p1 * (r2 + 2 * y * y) + 2 * p2 * x * y
    return xd, yd, radial, den


def _pixels(K: _F64, xd: _F64, yd: _F64) -> _F64:
    """The camera matrix applied to distorted normalised coordinates: pixels (..., 2)."""
    u = K[0, 0] * xd + K[0, 1] * yd + K[0, 2]
    v = K[1, 1] * yd + K[1, 2]
    return np.stack([u, v], axis=-1)
