"""Joint local least-squares refinement of X and the constant transform Y over all views.

Two costs, both minimised with ``scipy.optimize.least_squares`` from a closed-form start:

``"reprojection"`` (needs image points and intrinsics)
    For each view the board pose is predicted through the robot chain, ``C_i = inv(H_i @ X) @ Y``
    (``H_i`` = ``T_base_flange[i]`` eye-in-hand, its inverse eye-to-hand), the target's model
    points are projected, and the residual is detected minus projected image points (pixels).
    This is the maximum-likelihood estimate under isotropic Gaussian corner noise and exact robot
    poses, the quantity the held-out pixel error measures.
``"pose"`` (works without images)
    ``E_i = inv(Y) @ H_i @ X @ C_i`` should be the identity. Separably, as in the two-step
    closed forms: first the rotations minimise ``sum_i |rotvec(R_E_i)|^2`` (6 unknowns, from the
    start), then the translations solve the linear least squares ``t_H_i + R_H_i t_X + R_H_i R_X
    t_C_i = t_Y`` exactly, which minimises the closing spread's translation part for those
    rotations. No weight between metres and radians is needed.

Parametrisation: ``X = X0 @ exp(dx)``, ``Y = Y0 @ exp(dy)`` (twists [omega, v]; rotation vectors
only for the first stage of ``"pose"``). Both costs' Jacobians are analytic (SE(3) and SO(3)
right Jacobians; for the pixels, :mod:`handeye.refine.chain_jacobian`).

Robust loss (``loss="huber"`` or ``"cauchy"``, :mod:`handeye.refine.robust_loss`): each residual
component (a pixel coordinate, a rotation-vector or a translation component) enters through the
M-estimator with its scale estimated from the residuals (normalised MAD at the start, then
re-estimated at each solution until it settles), so a bad view's components weigh little. The
nonlinear stages use ``least_squares``' loss with ``f_scale`` = tuning constant times the scale;
the linear translation stage of ``"pose"`` is solved by iteratively reweighted least squares.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.checks import check_refine_inputs
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import exp_se3, invert, make_transform, right_jacobian_se3
from handeye.geometry.so3 import (
    matrix_from_rotvec,
    right_jacobian,
    right_jacobian_inv,
    rotvec_from_matrix,
)
from handeye.refine.chain_jacobian import (
    pixel_twist_jacobian,
    points_in_camera,
    xy_twist_jacobian,
)
from handeye.refine.result import RefineResult
from handeye.refine.robust_loss import (
    MAX_SCALE_ROUNDS,
    SCALE_TOL,
    TUNING,
    RobustScale,
    check_loss,
    irls_weights,
    residual_scale,
)
from handeye.setup import Setup

__all__ = ["BUNDLE_COSTS", "refine_xy"]

BUNDLE_COSTS = ("reprojection", "pose")

#: A loss name of :data:`handeye.refine.robust_loss.ROBUST_LOSSES`.
Loss = str

#: A residual function of the local parameters ``z``.
_Residuals = Callable[[NDArray], NDArray]


def refine_xy(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    X0: NDArray,
    Y0: NDArray,
    setup: Setup | str = Setup.EYE_IN_HAND,
    cost: str = "reprojection",
    *,
    object_points: Sequence[NDArray] | None = None,
    uv: Sequence[NDArray] | None = None,
    K: NDArray | None = None,
    dist: NDArray | None = None,
    loss: Loss = "linear",
    max_nfev: int = 2000,
) -> RefineResult:
    """Refine (X, Y) jointly by local least squares over every view.

    Parameters
    ----------
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange pose in the robot base per view, metres.
    T_cam_target : ndarray, shape (N, 4, 4)
        Board pose in the camera per view, metres (used by ``"pose"``).
    X0, Y0 : ndarray, shape (4, 4)
        Start: ``T_flange_cam`` and ``T_base_target`` (eye-in-hand) or ``T_base_cam`` and
        ``T_flange_target`` (eye-to-hand), e.g. from a closed form.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    cost : {"reprojection", "pose"}
        See the module docstring.
    object_points, uv : sequence of ndarray
        Per view: model points (M_i, 3) in the target frame, metres, and detected image points
        (M_i, 2), pixels (``"reprojection"`` only).
    K, dist : ndarray
        Camera matrix (3, 3) and distortion (``"reprojection"`` only).
    loss : {"linear", "huber", "cauchy"}
        Least squares, or an M-estimator whose scale is estimated from the residuals (see the
        module docstring).
    max_nfev : int
        Budget of residual evaluations.

    Returns
    -------
    RefineResult
        X, Y; ``fun0`` and ``fun`` are the RMS residual at the start and at the end (pixels, or
        radians for ``"pose"``'s rotation stage); ``nfev`` and ``history`` count residual
        evaluations (the Jacobians are analytic: none is spent on them); with a robust loss,
        ``robust_scale`` holds the final scale (of the pixels, or of the rotation stage in
        radians).
    """
    setup = Setup.parse(setup)
    if cost not in BUNDLE_COSTS:
        raise InvalidArgumentError(f"cost: expected one of {BUNDLE_COSTS}, got {cost!r}")
    check_loss(loss)
    F, C, X0, Y0 = check_refine_inputs(T_base_flange, T_cam_target, X0, Y0)
    H = setup.hand_poses(F)
    if cost == "reprojection":
        if object_points is None or uv is None or K is None:
            raise InvalidArgumentError("cost 'reprojection' needs object_points, uv and K")
        residuals, jacobian = _reprojection_residuals(H, X0, Y0, object_points, uv, K, dist)
        n_per, n_z = 2, 12  # residual components per point (for the RMS), unknowns
    else:
        residuals, jacobian = _rotation_residuals(H, C, X0[:3, :3], Y0[:3, :3])
        n_per, n_z = 3, 6
    t0 = time.perf_counter()
    run = _minimise(residuals, jacobian, n_z, n_per, loss, max_nfev)
    if cost == "reprojection":
        X = X0 @ exp_se3(run.z[:6])
        Y = Y0 @ exp_se3(run.z[6:])
    else:
        RX = X0[:3, :3] @ matrix_from_rotvec(run.z[:3])
        RY = Y0[:3, :3] @ matrix_from_rotvec(run.z[3:])
        X, Y = _pose_translations(H, C, RX, RY, loss, np.r_[X0[:3, 3], Y0[:3, 3]])
    return RefineResult(
        X=X,
        Y=Y,
        fun=run.rms_final,
        fun0=run.rms_start,
        nfev=run.nfev,
        history=run.history,
        time_s=time.perf_counter() - t0,
        X0=X0,
        setup=setup,
        optimizer="trf",
        objective=cost,
        Y0=Y0,
        robust_scale=run.scale,
    )


def _reprojection_residuals(
    H: NDArray,
    X0: NDArray,
    Y0: NDArray,
    object_points: Sequence[NDArray],
    uv: Sequence[NDArray],
    K: NDArray,
    dist: NDArray | None,
) -> tuple[_Residuals, _Residuals]:
    """Detected minus projected image points (pixels) of every view, as a function of the
    twists ``z = [dx, dy]`` (12,) of ``X = X0 @ exp(dx)``, ``Y = Y0 @ exp(dy)``, and their
    Jacobian (2M, 12): :mod:`handeye.refine.chain_jacobian`'s derivative of the pixels with
    respect to the left twist of each predicted ``T_cam_target``, times that twist's against
    X's and Y's, whose right twists are ``J_r(dx) d`` and ``J_r(dy) d``
    (:func:`~handeye.geometry.se3.right_jacobian_se3`); exact, where finite differences cost
    twelve more evaluations of the residuals per Jacobian."""
    view = np.concatenate([np.full(len(q), i) for i, q in enumerate(uv)])
    P = np.concatenate([np.asarray(p, float) for p in object_points])
    Q = np.concatenate([np.asarray(q, float) for q in uv])
    K = np.asarray(K, float)
    dist = np.zeros(5) if dist is None else np.asarray(dist, float)

    def chain(z: NDArray) -> tuple[NDArray, NDArray]:
        """The predicted ``T_cam_target`` per view and the model points in the camera (m)."""
        X = X0 @ exp_se3(z[:6])
        Y = Y0 @ exp_se3(z[6:])
        Cp = invert(H @ X) @ Y
        return Cp, points_in_camera(Cp[view], P)

    def residuals(z: NDArray) -> NDArray:
        return (Q - project_pinhole(chain(z)[1], K, dist)).ravel()

    def jacobian(z: NDArray) -> NDArray:
        Cp, p_cam = chain(z)
        D = xy_twist_jacobian(Cp, right_jacobian_se3(z[:6]), right_jacobian_se3(z[6:]))
        J: NDArray = -(pixel_twist_jacobian(p_cam, K, dist) @ D[view])
        return J.reshape(-1, 12)

    return residuals, jacobian


def _rotation_residuals(
    H: NDArray, C: NDArray, RX0: NDArray, RY0: NDArray
) -> tuple[_Residuals, _Residuals]:
    """Stage 1 of ``"pose"``: the rotation vectors of ``R_E_i`` (radians) as a function of the
    rotation vectors ``z = [wx, wy]`` (6,) of ``R_X = R_X0 exp(wx)``, ``R_Y = R_Y0 exp(wy)``,
    and their Jacobian (3N, 6). The translations do not enter these residuals.

    With ``E_i = R_Y^T R_H_i R_X R_C_i`` and ``r_i = log(E_i)``: a change d of wx moves E_i to
    ``E_i exp(R_C_i^T J_r(wx) d)``, one of wy to ``E_i exp(-E_i^T J_r(wy) d)``, so
    ``dr_i/dwx = J_r^-1(r_i) R_C_i^T J_r(wx)`` and ``dr_i/dwy = -J_r^-1(r_i) E_i^T J_r(wy)``
    (:func:`~handeye.geometry.so3.right_jacobian`); exact, where finite differences cost six
    more evaluations of the residuals per Jacobian."""
    RH, RC = H[:, :3, :3], C[:, :3, :3]
    RCt = np.swapaxes(RC, -1, -2)

    def rotations(z: NDArray) -> NDArray:
        RX = RX0 @ matrix_from_rotvec(z[:3])
        RY = RY0 @ matrix_from_rotvec(z[3:6])
        E: NDArray = np.swapaxes(RY, -1, -2) @ RH @ RX @ RC
        return E

    def residuals(z: NDArray) -> NDArray:
        return rotvec_from_matrix(rotations(z)).ravel()

    def jacobian(z: NDArray) -> NDArray:
        E = rotations(z)
        Jinv = right_jacobian_inv(rotvec_from_matrix(E))
        dx = Jinv @ RCt @ right_jacobian(z[:3])
        dy = -(Jinv @ np.swapaxes(E, -1, -2)) @ right_jacobian(z[3:6])
        return np.concatenate([dx, dy], axis=2).reshape(-1, 6)

    return residuals, jacobian


def _pose_translations(
    H: NDArray,
    C: NDArray,
    RX: NDArray,
    RY: NDArray,
    loss: Loss = "linear",
    u0: NDArray | None = None,
) -> tuple[NDArray, NDArray]:
    """Stage 2 of ``"pose"``, exact: X and Y with the translations that minimise the closing
    spread's translation part for the rotations ``RX``, ``RY`` (in the M-estimator's sense for
    a robust ``loss``: iteratively reweighted from the start's translations ``u0`` = [t_X0,
    t_Y0], the scale re-estimated each round; the least-squares solution would be a start
    already pulled by the bad views)."""
    # t_Y = t_H + R_H t_X + R_H R_X t_C is linear in (t_X, t_Y); solve it in least squares.
    RH = H[:, :3, :3]
    n = len(H)
    A = np.concatenate([RH, -np.broadcast_to(np.eye(3), (n, 3, 3))], axis=2).reshape(-1, 6)
    b = -(H[:, :3, 3] + np.einsum("nij,nj->ni", RH @ RX, C[:, :3, 3])).ravel()
    if loss == "linear" or u0 is None:
        u = np.linalg.lstsq(A, b, rcond=None)[0]
    if loss != "linear":
        u = _irls_linear(A, b, u if u0 is None else np.asarray(u0, float), loss)
    return make_transform(RX, u[:3]), make_transform(RY, u[3:])


def _irls_linear(A: NDArray, b: NDArray, u: NDArray, loss: Loss) -> NDArray:
    """The M-estimate of ``A u = b`` from the least-squares ``u``: weights from the residuals
    scaled by their robust scale, re-solved until the solution settles."""
    for _ in range(10 * MAX_SCALE_ROUNDS):
        r = A @ u - b
        sigma = residual_scale(r, A.shape[1])
        if not sigma > 0:
            break
        sw = np.sqrt(irls_weights(r / sigma, loss))
        new = np.linalg.lstsq(A * sw[:, None], b * sw, rcond=None)[0]
        done = float(np.linalg.norm(new - u)) <= 1e-9 * max(float(np.linalg.norm(u)), 1.0)
        u = new
        if done:
            break
    return u


@dataclass(frozen=True)
class _Run:
    """One ``least_squares`` run: the solution, the RMS at start and end, the evaluations."""

    z: NDArray
    rms_start: float
    rms_final: float
    nfev: int
    history: NDArray
    scale: RobustScale | None = None


def _rms(r: NDArray, n_per: int) -> float:
    """RMS per point of a residual vector with ``n_per`` components per point."""
    return float(np.sqrt(np.mean(r**2) * n_per))


def _minimise(
    residuals: _Residuals,
    jacobian: _Residuals,
    n_z: int,
    n_per: int,
    loss: Loss,
    max_nfev: int,
) -> _Run:
    """``least_squares`` (trf) from ``z = 0`` with the residuals' Jacobian ``jacobian(z)``,
    recording the best-so-far RMS per evaluation; with a robust loss, re-run with the scale
    re-estimated at each solution until it settles (the budget is shared by the rounds)."""
    from scipy.optimize import least_squares

    trace: list[tuple[int, float]] = []
    counter = [0]

    def tracked(z: NDArray) -> NDArray:
        r = residuals(z)
        counter[0] += 1
        rms = _rms(r, n_per)
        if not trace or rms < trace[-1][1]:
            trace.append((counter[0], rms))
        return r

    z = np.zeros(n_z)
    r0 = residuals(z)
    rms_start = _rms(r0, n_per)
    scale = None
    sigma = 0.0 if loss == "linear" else residual_scale(r0, n_z)
    if not sigma > 0:  # least squares, or a start whose median residual is already zero
        z = least_squares(
            tracked, z, jac=jacobian, method="trf", max_nfev=max_nfev, x_scale="jac"
        ).x
    else:
        rounds, converged = 0, False
        while sigma > 0 and rounds < MAX_SCALE_ROUNDS and counter[0] < max_nfev:
            rounds += 1
            z = least_squares(
                tracked,
                z,
                jac=jacobian,
                method="trf",
                loss="huber" if loss == "huber" else "cauchy",  # scipy's rho for the two
                f_scale=TUNING[loss] * sigma,
                max_nfev=max(max_nfev - counter[0], 1),
                x_scale="jac",
            ).x
            new = residual_scale(residuals(z), n_z)
            converged = abs(new - sigma) <= SCALE_TOL * sigma
            sigma = new
            if converged:
                break
        low = int(np.sum(irls_weights(residuals(z) / sigma, loss) < 0.5)) if sigma > 0 else 0
        scale = RobustScale(loss, sigma, rounds, converged, low)
    return _Run(
        z=z,
        rms_start=rms_start,
        rms_final=_rms(residuals(z), n_per),
        nfev=int(counter[0]),
        history=np.array(trace, dtype=float).reshape(-1, 2),
        scale=scale,
    )
