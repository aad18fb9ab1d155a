"""The Fisher information of (X, Y) that each view contributes under the maximum-likelihood model.

The model is :func:`handeye.refine.refine_ml`'s with image points (its camera rows and its
arrowhead Jacobian blocks, :mod:`handeye.refine.arrowhead`, are reused here, not re-derived):
per view, the target's model points seen through the chain ``C_i = inv(H_i @ X) @ Y`` and
projected with the camera's intrinsics, pixel noise
``pixel`` (px) per image axis, and the reported flange pose ``F~_i = F_i @ exp(xi_i)`` with
Gaussian ``xi_i = [omega, v]``, ``robot_rot`` (rad) and ``robot_trans`` (m) per axis.

At exact observations (the residuals vanish) the Jacobian of the whitened residuals with
respect to ``[omega_X, dt_X, omega_Y, dt_Y, delta_1, ..., delta_N]`` is block sparse: view i's
rows depend on (X, Y) and on its own flange correction ``delta_i``. Eliminating ``delta_i``
(the Schur complement of its 6 x 6 block) leaves a 12 x 12 information matrix per view, and the
information of a set of views is their sum: it does not depend on the views' order, and adding
or removing a view is one addition. The inverse of the sum is the Cramér-Rao bound of
``[omega_X, dt_X, omega_Y, dt_Y]``, the parametrisation of :mod:`handeye.calibration.uncertainty`
(its upper-left 6 x 6 block is the predicted covariance of X).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import invert
from handeye.refine.arrowhead import jacobian_blocks, normal_blocks
from handeye.refine.ml import _camera_model, _Points
from handeye.setup import Setup

__all__ = ["view_information"]


def view_information(
    T_base_flange: ArrayLike,
    X: ArrayLike,
    Y: ArrayLike,
    points_target: ArrayLike,
    K: ArrayLike,
    dist: ArrayLike | None = None,
    *,
    setup: Setup | str = Setup.EYE_IN_HAND,
    pixel: float = 0.2,
    robot_rot: float = np.radians(0.01),
    robot_trans: float = 1e-4,
) -> NDArray[np.float64]:
    """Per-view Fisher information of (X, Y), flange corrections eliminated (module docstring).

    Parameters
    ----------
    T_base_flange : array_like, shape (N, 4, 4)
        Flange poses in the robot base, metres.
    X, Y : array_like, shape (4, 4)
        ``T_flange_cam`` and ``T_base_target`` (eye-in-hand) or ``T_base_cam`` and
        ``T_flange_target`` (eye-to-hand), metres.
    points_target : array_like, shape (M, 3)
        The target's model points in the target frame, metres, all seen in every view.
    K : array_like, shape (3, 3)
        Camera matrix, pixels.
    dist : array_like, optional
        Distortion coefficients in OpenCV's order (default none).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    pixel : float
        Image-point noise, pixels per axis.
    robot_rot, robot_trans : float
        Flange-pose noise per axis in the flange frame, radians and metres.

    Returns
    -------
    ndarray, shape (N, 12, 12)
        Information of ``[omega_X (rad), dt_X (m), omega_Y (rad), dt_Y (m)]`` per view.

    Raises
    ------
    InvalidArgumentError
        A noise scale that is not positive, or no model points.
    """
    setup = Setup.parse(setup)
    for name, v in (("pixel", pixel), ("robot_rot", robot_rot), ("robot_trans", robot_trans)):
        if not (np.isfinite(v) and v > 0):
            raise InvalidArgumentError(f"{name}: expected a positive noise scale, got {v!r}")
    F = np.asarray(T_base_flange, float).reshape(-1, 4, 4)
    X = np.asarray(X, float)
    Y = np.asarray(Y, float)
    P = np.asarray(points_target, float).reshape(-1, 3)
    if len(P) == 0:
        raise InvalidArgumentError("points_target: expected at least one model point, got none")
    Kf = np.asarray(K, float)
    dist_f = np.zeros(5) if dist is None else np.asarray(dist, float)
    n, m = len(F), len(P)
    # Exact observations: the pixels the model predicts at (X, Y, F).
    C = invert(setup.hand_poses(F) @ X) @ Y
    p_cam = np.einsum("nij,mj->nmi", C[:, :3, :3], P) + C[:, None, :3, 3]
    uv = project_pinhole(p_cam, Kf, dist_f).reshape(-1, 2)
    pts = _Points(view=np.repeat(np.arange(n), m), P=np.tile(P, (n, 1)), Q=uv, K=Kf, dist=dist_f)
    _, cam_raw, _ = _camera_model(setup, F, None, X, Y, pts)
    w_prior = np.tile([1.0 / robot_rot] * 3 + [1.0 / robot_trans] * 3, (n, 1))

    def cam_fun(z: NDArray) -> NDArray:
        return cam_raw(z) / pixel

    z = np.zeros(12 + 6 * n)
    starts = np.arange(n, dtype=np.int64) * 2 * m
    J = jacobian_blocks(cam_fun, z, cam_fun(z), 12, n, w_prior, starts, batched=True)
    _, B, D = normal_blocks(J)  # B (N, 12, 6) coupling, D (N, 6, 6) with the prior
    A = np.add.reduceat(J.Jg[:, :, None] * J.Jg[:, None, :], starts, axis=0)  # per view
    info = A - B @ np.linalg.solve(D, np.swapaxes(B, 1, 2))
    return 0.5 * (info + np.swapaxes(info, 1, 2))
