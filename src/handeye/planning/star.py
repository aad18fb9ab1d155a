"""The paper's capture-pose scheme: camera positions on the vertices of a star polygon.

Li, Xiao, Lai, Hu, "Improved Gray Wolf Optimization Method for Hand Eye Calibration", Machinery
Design & Manufacture 2023, section 3 and figure 2 (described there for 5 views; its experiments
use N = 19, r = 0.06 m and |Pc| = 0.38 m).

Frames and units: the target (board) frame has its origin at the board's geometric centre and
its z axis along the board normal towards the camera; a camera looks along its own +z. Poses are
``T_target_cam`` (the camera's pose in the board frame), metres and radians.

Construction, for N views, circumradius r, distance |Pc| and star step s (gcd(s, N) = 1):

* the reference frame C0 sits at ``(0, 0, |Pc|)`` above the board centre, its z axis aimed at the
  centre; the star {N/s} lies in C0's xy plane, i.e. in the plane ``z = |Pc|`` of the board frame;
* view k is at ``p_k = (r cos(phi_k), r sin(phi_k), |Pc|)`` with ``phi_k = 2 pi s k / N``: the
  vertices in the order the star's edges visit them, counter-clockwise about the board normal;
* view 0 looks at the centre with its x axis tangent to the circle,
  ``x_0 = (-sin phi_0, cos phi_0, 0)``;
* view k+1 is view k rotated about the axis through the board centre perpendicular to the
  vertical plane that contains the edge ``p_k -> p_(k+1)``. That axis is horizontal, so the
  rotation keeps the component of ``p_k`` along it; ``|p_k| = |p_(k+1)|`` and the edge is
  perpendicular to the axis, so the rotation by ``2 atan((c/2)/|Pc|)`` (c = the edge length
  ``2 r sin(pi s / N)``) maps ``p_k`` exactly onto ``p_(k+1)``, and the optical axis, which
  points at the centre, keeps pointing at it.

Consequences used by the predictor: every camera (and hence hand) motion between consecutive
views rotates by ``2 atan(r sin(pi s / N) / |Pc|)``, and consecutive rotation axes are
``2 pi s / N`` apart. The paper does not say which star it uses for N != 5; ``step=None``
chooses the s that minimises Tsai's translation bound (see :func:`default_step`).
"""

from __future__ import annotations

from math import gcd

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.planning.predict import tsai_bound

__all__ = ["default_step", "plan_star", "star_rotation_angle", "valid_steps"]


def _check_positive(value: float, name: str) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        msg = f"{name}: expected a positive number in metres, got {value!r}"
        raise InvalidArgumentError(msg) from None
    if not (np.isfinite(v) and v > 0):
        raise InvalidArgumentError(
            f"{name}: expected a positive finite number in metres, got {value!r}"
        )
    return v


def _check_n(n: int) -> int:
    if isinstance(n, bool) or not isinstance(n, int | np.integer) or n < 3:
        raise InvalidArgumentError(f"n: expected an integer number of views >= 3, got {n!r}")
    return int(n)


def valid_steps(n: int, distinct: bool = True) -> tuple[int, ...]:
    """Star steps s for ``n`` views: 1 <= s < n with gcd(s, n) = 1.

    Parameters
    ----------
    n : int
        Number of views, >= 3.
    distinct : bool
        If True (default), only s <= n / 2: the star {n/(n-s)} is {n/s} traversed the other way
        round, with the same predicted errors.

    Returns
    -------
    tuple of int
    """
    n = _check_n(n)
    top = n // 2 if distinct else n - 1
    return tuple(s for s in range(1, top + 1) if gcd(s, n) == 1)


def star_rotation_angle(n: int, radius: float, distance: float, step: int) -> float:
    """Rotation angle between consecutive views of the star {n/step}, radians.

    ``2 atan((c / 2) / distance)`` with the edge length ``c = 2 radius sin(pi step / n)``;
    ``radius`` and ``distance`` in metres.
    """
    c = 2.0 * radius * np.sin(np.pi * step / n)
    return float(2.0 * np.arctan2(c / 2.0, distance))


def default_step(n: int, radius: float, distance: float) -> int:
    """The star step s that minimises the Tsai translation bound of the plan.

    The bound is :func:`handeye.planning.predict.tsai_bound` (eq. 5-6) of the plan over the
    candidates :func:`valid_steps` (n), evaluated with the simulator's default noise levels
    (:class:`handeye.simulation.NoiseModel`: camera 0.05 deg / 0.5 mm, robot 0.01 deg / 0.1 mm,
    standard deviations per axis) and the simulator's default eye-in-hand hand-eye transform
    (:func:`handeye.simulation.default_ground_truth`, a camera about 0.1 m off the flange).
    The translation bound contains the rotation term weighted by |Pc|, so it accounts for both
    errors; ties (within 1e-12 relative) go to the smaller rotation bound, then to the smaller s.
    """
    n = _check_n(n)
    radius = _check_positive(radius, "radius")
    distance = _check_positive(distance, "distance")
    best: tuple[float, float, int] | None = None
    for s in valid_steps(n):
        b = tsai_bound(_star(n, radius, distance, s))
        key = (b.trans_sigma_m, b.rot_sigma_rad, s)
        if (
            best is None
            or key[0] < best[0] * (1 - 1e-12)
            or (abs(key[0] - best[0]) <= 1e-12 * best[0] and key[1:] < best[1:])
        ):
            best = key
    assert best is not None  # valid_steps(n) always contains 1
    return best[2]


def _star(n: int, radius: float, distance: float, step: int) -> NDArray[np.float64]:
    phi = 2.0 * np.pi * step * np.arange(n) / n
    p = np.stack([radius * np.cos(phi), radius * np.sin(phi), np.full(n, distance)], axis=1)
    z0 = -p[0] / np.linalg.norm(p[0])
    x0 = np.array([-np.sin(phi[0]), np.cos(phi[0]), 0.0])
    R = np.empty((n, 3, 3))
    R[0] = np.stack([x0, np.cross(z0, x0), z0], axis=1)
    vertical = np.array([0.0, 0.0, 1.0])
    for k in range(n - 1):
        edge = p[k + 1] - p[k]
        axis = np.cross(vertical, edge)
        axis /= np.linalg.norm(axis)
        # Sign and angle from the two positions projected on the plane normal to the axis.
        a = p[k] - (p[k] @ axis) * axis
        b = p[k + 1] - (p[k + 1] @ axis) * axis
        angle = np.arctan2(np.cross(a, b) @ axis, a @ b)
        R[k + 1] = matrix_from_rotvec(angle * axis) @ R[k]
    return make_transform(R, p)


def plan_star(
    n: int, radius: float, distance: float, step: int | None = None
) -> NDArray[np.float64]:
    """Camera poses of the paper's star-polygon scheme, in the target (board) frame.

    Parameters
    ----------
    n : int
        Number of views N >= 3.
    radius : float
        Circumradius r of the star, metres.
    distance : float
        Height |Pc| of the star's plane above the board centre, metres (the paper: 0.38 m with
        r = 0.06 m and N = 19).
    step : int, optional
        Star step s, 1 <= s < n, coprime with n ({5/2} is the pentagram, s = 1 the convex
        polygon). Default: :func:`default_step`, the s that minimises Tsai's translation bound
        at the simulator's default noise levels.

    Returns
    -------
    T_target_cam : ndarray, shape (n, 4, 4)
        Pose of the camera in the board frame for each view, in visiting order, metres. The
        board frame has its origin at the board centre and z along the normal towards the
        cameras; every camera's +z (optical axis) passes through the board centre.

    Raises
    ------
    InvalidArgumentError
        n < 3, a non-positive radius or distance, or a step not coprime with n.

    See Also
    --------
    handeye.planning.flange_poses_from_camera : the robot poses of the plan.
    handeye.planning.tsai_bound, handeye.planning.predict_monte_carlo : its predicted errors.

    Examples
    --------
    The paper's plan: 19 views on a star of radius 0.06 m, 0.38 m above the board.

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, rotation_angle
    >>> T_target_cam = handeye.plan_star(19, radius=0.06, distance=0.38)
    >>> T_target_cam.shape
    (19, 4, 4)
    >>> np.allclose(T_target_cam[:, 2, 3], 0.38)  # every camera 0.38 m above the board
    True
    >>> z, p = T_target_cam[:, :3, 2], T_target_cam[:, :3, 3]  # optical axes, camera origins
    >>> np.allclose(np.sum(z * p, axis=1), -np.linalg.norm(p, axis=1))  # all aim at the centre
    True
    >>> moves = invert(T_target_cam[:-1]) @ T_target_cam[1:]  # consecutive camera motions
    >>> angles = np.degrees(rotation_angle(moves[:, :3, :3]))
    >>> print(f"{angles.min():.3f} to {angles.max():.3f} deg")  # the same angle each time
    15.060 to 15.060 deg
    """
    n = _check_n(n)
    radius = _check_positive(radius, "radius")
    distance = _check_positive(distance, "distance")
    if step is None:
        step = default_step(n, radius, distance)
    if isinstance(step, bool) or not isinstance(step, int | np.integer):
        raise InvalidArgumentError(f"step: expected an integer star step, got {step!r}")
    step = int(step)
    if not (1 <= step < n) or gcd(step, n) != 1:
        raise InvalidArgumentError(
            f"step: expected 1 <= s < {n} with gcd(s, {n}) = 1 so that the star {{{n}/s}} "
            f"visits every vertex once, got {step} (valid: {list(valid_steps(n, False))})"
        )
    return _star(n, radius, distance, step)
