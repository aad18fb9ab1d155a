"""Maximum-likelihood hand-eye calibration with both noise sources: robot and camera.

The stochastic model is that of Ulrich & Hillemann (2021, "Hand-eye calibration of uncertain
robots", the model HALCON uses): the robot's reported flange poses are observations, not exact,
and so are the camera's measurements. The unknowns are X, Y and, per view, the true flange pose
``F_i``; the observations are

* the reported flange pose ``F~_i = F_i @ exp(xi_i)``, ``xi_i = [omega, v]`` Gaussian with
  standard deviations ``robot_rot`` (rad) and ``robot_trans`` (m) per axis, in the flange frame;
* with images, the detected image points of the target, predicted through the chain
  ``C_i = inv(H_i @ X) @ Y`` (``H_i = F_i`` eye-in-hand, ``inv(F_i)`` eye-to-hand) and projected
  with the given intrinsics: standard deviation ``pixel`` (px) per image axis (the reprojection
  hand-eye bundle of graph-based, g2o-style, calibration);
* without images, the measured target pose ``C~_i = C_i @ exp(eta_i)``, ``eta_i`` Gaussian with
  ``cam_rot`` (rad) and ``cam_trans`` (m) per axis in the target frame (the PnP covariance
  without its correlations, which need the image points).

Residuals are whitened by their standard deviations, so the cost is the negative log-likelihood
up to a constant, and rotations and translations are weighed by their noise, not by a chosen
metric (Strobl & Hirzinger 2006 derive such a metric-consistent weighting for pose errors; here
the weights are the estimated noise scales). The noise scales are estimated by variance-component
estimation (Förstner's iterated estimator: each group's scale is its weighted residual sum over
its redundancy number, re-solved until stable); any of them can be fixed.

The least squares is Levenberg-Marquardt on the arrowhead normal equations
(:mod:`handeye.refine.arrowhead`): each view's rows depend on X, Y and that view's flange pose
only, so the per-view unknowns are eliminated by the Schur complement and an iteration costs
O(N) small products. The Jacobian is analytic (:mod:`handeye.refine.chain_jacobian`: the
projection's derivative and the SE(3) right Jacobians), one pass over the rows where forward
differences took 18 evaluations of them. The solver replaced MINPACK's dense
Levenberg-Marquardt on the same residuals (equal solutions to about 1e-9): on a 68-view pose
set one pipeline run took 10.7 s against 54 s, the dense QR and the normal matrix's inverse
having grown with (12 + 6 N)^2 and worse.

Parametrisation: ``X = make_transform(R_X0 @ expm([omega_X]), t_X0 + dt_X)`` (the covariance's
parametrisation of :mod:`handeye.calibration.uncertainty`), Y likewise, ``F_i = F~_i @
exp(delta_i)``.

Robust loss (``loss="huber"`` or ``"cauchy"``, :mod:`handeye.refine.robust_loss`): every whitened
residual component enters through the M-estimator, by iteratively reweighted least squares inside
the variance-component loop: each round weighs the rows by ``psi(u) / u`` of the previous
solution's standardised residuals ``u``, and each group's scale is re-estimated robustly,
``1.4826 median |e / sqrt(1 - h)|`` (whitened residual ``e``, row leverage ``h``, so that
``e / sqrt(1 - h)`` is standard Gaussian under the model) instead of the sum of squares, which a
bad view inflates. A wrong robot pose then moves that view's own flange correction instead of
X: its robot rows are the ones downweighted.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.checks import check_refine_inputs
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import exp_se3, invert, log_se3, make_transform, right_jacobian_se3
from handeye.geometry.so3 import matrix_from_rotvec, right_jacobian
from handeye.refine.arrowhead import (
    ArrowheadBlocks,
    ArrowheadFit,
    levenberg_marquardt,
    leverages,
)
from handeye.refine.chain_jacobian import (
    flange_twist_jacobian,
    pixel_twist_jacobian,
    points_in_camera,
    pose_twist_jacobian,
    xy_twist_jacobian,
)
from handeye.refine.result import RefineResult
from handeye.refine.robust_loss import RobustScale, check_loss, irls_weights, residual_scale
from handeye.setup import Setup
from handeye.stats import MAD_TO_SIGMA

__all__ = ["NOISE_FLOORS", "NoiseScales", "refine_ml"]

#: Lower bounds of the estimated scales (exact data would drive them to zero): rad, m, px.
NOISE_FLOORS = {
    "robot_rot": 1e-9,
    "robot_trans": 1e-9,
    "pixel": 1e-6,
    "cam_rot": 1e-9,
    "cam_trans": 1e-9,
}
#: Starting scales of the estimation: rad, m, px.
_START = {
    "robot_rot": np.radians(0.02),
    "robot_trans": 2e-4,
    "pixel": 0.5,
    "cam_rot": np.radians(0.05),
    "cam_trans": 5e-4,
}


@dataclass(frozen=True)
class NoiseScales:
    """The noise scales of the model (standard deviations per axis) and how they were found.

    Attributes
    ----------
    values : dict of str to float
        ``robot_rot`` (rad), ``robot_trans`` (m), and ``pixel`` (px) with images or
        ``cam_rot`` (rad), ``cam_trans`` (m) without.
    fixed : tuple of str
        The scales the user fixed (not estimated).
    redundancy : dict of str to float
        Each group's redundancy number at the end (how many of its observations are checked).
    iterations : int
        Variance-component iterations run.
    converged : bool
        Whether the estimated scales settled (relative change below 1 %).
    """

    values: dict[str, float]
    fixed: tuple[str, ...]
    redundancy: dict[str, float]
    iterations: int
    converged: bool

    def describe(self) -> str:
        """One line in report units, e.g. ``"pixel 0.21 px, robot 0.012 deg / 0.11 mm"``."""
        v = self.values
        robot = f"robot {np.degrees(v['robot_rot']):.3g} deg / {1e3 * v['robot_trans']:.3g} mm"
        if "pixel" in v:
            return f"pixel {v['pixel']:.3g} px, {robot}"
        cam = f"camera {np.degrees(v['cam_rot']):.3g} deg / {1e3 * v['cam_trans']:.3g} mm"
        return f"{cam}, {robot}"


#: Relative change of every estimated scale at which the estimation stops (1 %: the
#: covariance scales with it, and its own sampling error is larger at these redundancies).
_VCE_TOL = 1e-2


@dataclass(frozen=True, eq=False)
class _Points:
    """The image observations of the model: per point its view, model point and pixel."""

    view: NDArray[np.int64]
    P: NDArray[np.float64]
    Q: NDArray[np.float64]
    K: NDArray[np.float64]
    dist: NDArray[np.float64]


#: The model's unknowns -> (X, Y, F).
_Unpack = Callable[[NDArray], tuple[NDArray, NDArray, NDArray]]
#: The model's unknowns -> the camera rows' Jacobian blocks (M, 12) and (M, 6), unwhitened.
_CamJac = Callable[[NDArray], tuple[NDArray, NDArray]]


def _camera_model(
    setup: Setup, Fm: NDArray, Cm: NDArray | None, X0: NDArray, Y0: NDArray, pts: _Points | None
) -> tuple[_Unpack, Callable[[NDArray], NDArray], _CamJac]:
    """The model's unknowns -> (X, Y, F), its unwhitened camera rows (image point errors (px)
    with ``pts``, else target pose twists against the measured ``Cm``) and their analytic
    Jacobian blocks against the global unknowns and each row's view's flange unknowns."""
    n = len(Fm)

    def unpack(z: NDArray) -> tuple[NDArray, NDArray, NDArray]:
        X = make_transform(X0[:3, :3] @ matrix_from_rotvec(z[:3]), X0[:3, 3] + z[3:6])
        Y = make_transform(Y0[:3, :3] @ matrix_from_rotvec(z[6:9]), Y0[:3, 3] + z[9:12])
        F = Fm @ exp_se3(z[12:].reshape(n, 6))
        return X, Y, F

    def cam_raw(z: NDArray) -> NDArray:
        """Unwhitened camera rows: image point errors (px) or target pose twists; ``z`` (nz,)
        or a batch (B, nz) of unknowns (rows (B, M)): the finite differences of
        :mod:`handeye.refine.ml_information` evaluate their steps at once."""
        Z = np.atleast_2d(z)
        b = len(Z)
        X = make_transform(X0[:3, :3] @ matrix_from_rotvec(Z[:, :3]), X0[:3, 3] + Z[:, 3:6])
        Y = make_transform(Y0[:3, :3] @ matrix_from_rotvec(Z[:, 6:9]), Y0[:3, 3] + Z[:, 9:12])
        F = Fm @ exp_se3(Z[:, 12:].reshape(b, n, 6))
        Cp = invert(setup.hand_poses(F) @ X[:, None]) @ Y[:, None]  # (B, n, 4, 4)
        if pts is not None:
            Cv = Cp[:, pts.view]
            p_cam = np.einsum("bpij,pj->bpi", Cv[..., :3, :3], pts.P) + Cv[..., :3, 3]
            uv = project_pinhole(p_cam.reshape(-1, 3), pts.K, pts.dist).reshape(b, -1, 2)
            out = (uv - pts.Q).reshape(b, -1)
        else:
            assert Cm is not None  # without image points the target poses are observed
            out = log_se3(invert(Cp) @ Cm).reshape(b, -1)
        return out if np.ndim(z) == 2 else out[0]

    def cam_jac(z: NDArray) -> tuple[NDArray, NDArray]:
        return _camera_jacobian(setup, z, *unpack(z), Cm, pts)

    return unpack, cam_raw, cam_jac


def _camera_jacobian(
    setup: Setup,
    z: NDArray,
    X: NDArray,
    Y: NDArray,
    F: NDArray,
    Cm: NDArray | None,
    pts: _Points | None,
) -> tuple[NDArray, NDArray]:
    """The camera rows' Jacobian blocks (M, 12) and (M, 6) at the unknowns ``z`` (whose X, Y
    and flange poses F (N, 4, 4) are given, metres) by the chain rule
    (:mod:`handeye.refine.chain_jacobian`): the left twist of each predicted ``T_cam_target``
    against the unknowns, then the rows' derivative with respect to that twist (pixels with
    ``pts``, else the twists against the measured ``Cm``)."""
    Cp = invert(setup.hand_poses(F) @ X) @ Y
    D = np.concatenate(
        [
            xy_twist_jacobian(Cp, _twist_map(X, z[:3]), _twist_map(Y, z[6:9])),
            flange_twist_jacobian(setup, X, F, right_jacobian_se3(z[12:].reshape(len(F), 6))),
        ],
        axis=2,
    )  # (n, 6, 18)
    if pts is not None:
        p_cam = points_in_camera(Cp[pts.view], pts.P)
        J = pixel_twist_jacobian(p_cam, pts.K, pts.dist) @ D[pts.view]
    else:
        assert Cm is not None  # without image points the target poses are observed
        J = pose_twist_jacobian(Cp, Cm)[1] @ D
    J = J.reshape(-1, 18)
    return J[:, :12], J[:, 12:]


def _twist_map(T: NDArray, w: NDArray) -> NDArray:
    """(6, 6): how ``[d omega, d t]`` moves ``T = make_transform(R0 @ exp(omega), t0 + t)``
    (radians, metres): by the right twist ``[J_r(omega) d omega, R^T d t]``."""
    out = np.zeros((6, 6))
    out[:3, :3] = right_jacobian(w)
    out[3:, 3:] = T[:3, :3].T
    return out


def refine_ml(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    X0: NDArray,
    Y0: NDArray,
    setup: Setup | str = Setup.EYE_IN_HAND,
    *,
    object_points: Sequence[NDArray] | None = None,
    uv: Sequence[NDArray] | None = None,
    K: NDArray | None = None,
    dist: NDArray | None = None,
    fixed: Mapping[str, float] | None = None,
    max_vce: int = 12,
    loss: str = "linear",
) -> RefineResult:
    """Maximum-likelihood (X, Y) with robot and camera noise (see the module docstring).

    Parameters
    ----------
    T_base_flange : ndarray, shape (N, 4, 4)
        Reported flange poses in the robot base, metres.
    T_cam_target : ndarray, shape (N, 4, 4)
        Measured target poses in the camera, metres (observations without images).
    X0, Y0 : ndarray, shape (4, 4)
        Start: ``T_flange_cam`` and ``T_base_target`` (eye-in-hand) or ``T_base_cam`` and
        ``T_flange_target`` (eye-to-hand).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    object_points, uv : sequence of ndarray, optional
        Per view: model points (M_i, 3) in the target frame, metres, and detected image points
        (M_i, 2), pixels. Given (with ``K``), the image points are the camera's observations.
    K, dist : ndarray, optional
        Camera matrix (3, 3), pixels, and distortion (OpenCV order; default none).
    fixed : mapping of str to float, optional
        Noise scales to hold fixed instead of estimating: ``robot_rot`` (rad), ``robot_trans``
        (m), ``pixel`` (px), ``cam_rot`` (rad), ``cam_trans`` (m).
    max_vce : int
        Most variance-component iterations (with a robust loss, twice as many).
    loss : {"linear", "huber", "cauchy"}
        Least squares, or an M-estimator on the whitened residuals (see the module docstring).

    Returns
    -------
    RefineResult
        X, Y; ``objective="ml"``; ``fun`` and ``fun0`` are the RMS whitened residual at the end
        and at the start (1 when the model fits); ``cov_xy`` (12, 12) is the covariance of
        ``[omega_X, dt_X, omega_Y, dt_Y]`` and ``noise`` the :class:`NoiseScales`; with a
        robust loss, ``robust_scale`` (its ``sigma`` is 1: the residuals are whitened by the
        group scales in ``noise``).

    Raises
    ------
    InvalidArgumentError
        A fixed scale with an unknown name or not positive; image points without ``K``.

    References
    ----------
    K. H. Strobl and G. Hirzinger, "Optimal hand-eye calibration", IROS 2006.
    M. Ulrich and M. Hillemann, "Generic hand-eye calibration of uncertain robots", ICRA 2021.
    W. Förstner, "Ein Verfahren zur Schätzung von Varianz- und Kovarianzkomponenten",
    Allgemeine Vermessungs-Nachrichten 86, 1979.
    """
    setup = Setup.parse(setup)
    check_loss(loss)
    Fm, Cm, X0, Y0 = check_refine_inputs(T_base_flange, T_cam_target, X0, Y0)
    n = len(Fm)
    images = uv is not None
    if images and (object_points is None or K is None):
        raise InvalidArgumentError("ml: image points need object_points and K")
    groups = _noise_groups(images)
    fixed = _check_fixed(fixed, groups)
    sig = {g: float(fixed.get(g, _START[g])) for g in groups}
    pts = None
    if images:
        assert object_points is not None and uv is not None and K is not None
        rows = [2 * len(q) for q in uv]
        pts = _image_points(object_points, uv, K, dist)
    else:
        rows = [6] * n
    gid = _group_ids(rows, n, images, groups)
    unpack, cam_raw, cam_jac = _camera_model(setup, Fm, Cm, X0, Y0, pts)
    problem = _Problem(cam_raw, cam_jac, groups, sig, gid, rows, n)
    z = np.zeros(12 + 6 * n)
    rw = np.ones(len(gid))  # square roots of the robust weights (1 for least squares)
    if loss != "linear":
        rw = _robust_start(problem, z, fixed, loss)
    t0 = time.perf_counter()
    vce = _run_vce(problem, z, rw, fixed, loss, max_vce)
    return _result(problem, vce, unpack, fixed, loss, t0, X0, Y0, setup)


def _noise_groups(images: bool) -> tuple[str, ...]:
    """The noise groups of the model: the camera's (pixel, or target pose rotation and
    translation), then the robot's rotation and translation."""
    groups: tuple[str, ...] = ("pixel",) if images else ("cam_rot", "cam_trans")
    groups += ("robot_rot", "robot_trans")
    return groups


def _check_fixed(fixed: Mapping[str, float] | None, groups: tuple[str, ...]) -> dict[str, float]:
    """The fixed noise scales as a dict, each checked to name one of ``groups`` and be positive."""
    fixed = dict(fixed or {})
    for k, v in fixed.items():
        if k not in groups or not v > 0:
            raise InvalidArgumentError(
                f"ml: fixed noise scale {k}={v!r}: expected a positive value for one of "
                f"{', '.join(groups)}"
            )
    return fixed


def _image_points(
    object_points: Sequence[NDArray], uv: Sequence[NDArray], K: NDArray, dist: NDArray | None
) -> _Points:
    """The image observations of all views stacked: model points (m, target frame) and pixels."""
    return _Points(
        view=np.concatenate([np.full(len(q), i) for i, q in enumerate(uv)]),
        P=np.concatenate([np.asarray(p, float) for p in object_points]),
        Q=np.concatenate([np.asarray(q, float) for q in uv]),
        K=np.asarray(K, float),
        dist=np.zeros(5) if dist is None else np.asarray(dist, float),
    )


def _group_ids(rows: list[int], n: int, images: bool, groups: tuple[str, ...]) -> NDArray:
    """Group of each residual row (camera rows, then 6 flange rows per view), for the variance
    components: index into ``groups``."""
    n_cam = int(sum(rows))
    gid = np.empty(n_cam + 6 * n, dtype=int)
    if images:
        gid[:n_cam] = 0
    else:
        gid[:n_cam] = np.tile([0, 0, 0, 1, 1, 1], n)
    gid[n_cam:] = np.tile([len(groups) - 2] * 3 + [len(groups) - 1] * 3, n)
    return gid


class _Problem:
    """The whitened least squares of one variance-component round: the camera rows and the
    flange rows, each weighed by its robust weight over its group's current scale."""

    def __init__(
        self,
        cam_raw: Callable[[NDArray], NDArray],
        cam_jac: _CamJac,
        groups: tuple[str, ...],
        sig: dict[str, float],
        gid: NDArray,
        rows: list[int],
        n: int,
    ) -> None:
        self.cam_raw = cam_raw
        self.cam_jac = cam_jac
        self.groups = groups
        self.sig = sig  # the current scale of each group, updated in place
        self.gid = gid
        self.n = n
        self.n_cam = int(sum(rows))
        self.starts = np.concatenate([[0], np.cumsum(rows)[:-1]]).astype(np.int64)
        # The current weights: robust weight / sigma of each row's group.
        self.w = np.empty(len(gid))

    def sigma_rows(self) -> NDArray:
        """Each row's group scale (px, rad or m)."""
        return np.array([self.sig[g] for g in self.groups])[self.gid]

    def standardised(self, zz: NDArray) -> NDArray:
        """Residual rows over their group's scale, without the robust weights."""
        return np.concatenate([self.cam_raw(zz), -zz[12:]]) * (1.0 / self.sigma_rows())

    def cam_fun(self, zz: NDArray) -> NDArray:
        """The weighted camera rows (of a stack of unknowns too: :func:`_camera_model`)."""
        return self.w[: self.n_cam] * self.cam_raw(zz)

    def w_prior(self) -> NDArray:
        """The weights of the flange rows, (N, 6)."""
        return self.w[self.n_cam :].reshape(self.n, 6)

    def jac_fun(self, zz: NDArray, f0: NDArray) -> ArrowheadBlocks:
        """Analytic arrowhead Jacobian of the weighted rows at ``zz`` (``f0``, the rows there,
        is not needed)."""
        Jg, Jl = self.cam_jac(zz)
        w = self.w[: self.n_cam, None]
        return ArrowheadBlocks(w * Jg, w * Jl, self.w_prior(), self.starts)


@dataclass(frozen=True, eq=False)
class _VCE:
    """Where the variance-component loop ended: the unknowns, the last solve and its weights."""

    z: NDArray
    fit: ArrowheadFit
    rw_used: NDArray
    nfev: int
    trace: list[tuple[int, float]]
    fun0: float
    converged: bool
    redund: dict[str, float]
    it: int


def _robust_start(problem: _Problem, z: NDArray, fixed: Mapping[str, float], loss: str) -> NDArray:
    """The camera groups' start scales (in place on ``problem.sig``) from the start's residuals
    (flange rows: 0); returns the square roots of the start's robust weights."""
    e0 = problem.cam_raw(z)
    gid_cam = problem.gid[: problem.n_cam]
    for gi, g in enumerate(problem.groups[:-2]):
        if g not in fixed:
            problem.sig[g] = max(residual_scale(e0[gid_cam == gi], 12), NOISE_FLOORS[g])
    return np.sqrt(irls_weights(problem.standardised(z), loss))


def _run_vce(
    problem: _Problem,
    z: NDArray,
    rw: NDArray,
    fixed: Mapping[str, float],
    loss: str,
    max_vce: int,
) -> _VCE:
    """Variance-component estimation from the unknowns ``z`` and the square roots ``rw`` of the
    robust weights (with a robust loss, IRLS inside it): alternate the weighted
    Levenberg-Marquardt solve and the re-estimation of the scales (in place on ``problem.sig``)
    until stable."""
    n_cam = problem.n_cam
    w = problem.w
    robust = loss != "linear"
    rw_used = rw
    nfev = 0
    trace: list[tuple[int, float]] = []
    fun0 = float("nan")
    converged = False
    redund: dict[str, float] = {}
    it = 0
    for it in range(1, (2 if robust else 1) * max_vce + 1):
        w[:] = rw / problem.sigma_rows()
        if it == 1:
            fun0 = float(
                np.sqrt(np.mean(np.concatenate([problem.cam_fun(z), w[n_cam:] * z[12:]]) ** 2))
            )
        fit = levenberg_marquardt(problem.cam_fun, problem.jac_fun, z, 12, problem.w_prior())
        z = fit.z
        nfev += fit.nfev
        e = np.concatenate([fit.cam, fit.prior.ravel()]) if not robust else problem.standardised(z)
        trace.append((nfev, float(np.sqrt(np.mean(e**2)))))
        h_cam, h_prior, _ = leverages(fit.jac)
        h = np.concatenate([h_cam, h_prior.ravel()])  # 1 - h: each row's redundancy
        change = _update_scales(
            problem.sig, e, h, problem.gid, problem.groups, fixed, redund, robust
        )
        rw_used = rw
        if robust:
            rw = np.sqrt(irls_weights(problem.standardised(z), loss))
            change = max(change, float(np.max(np.abs(rw - rw_used))))
        if change < _VCE_TOL:
            converged = True
            break
    return _VCE(z, fit, rw_used, nfev, trace, fun0, converged, redund, it)


def _result(
    problem: _Problem,
    vce: _VCE,
    unpack: _Unpack,
    fixed: Mapping[str, float],
    loss: str,
    t0: float,
    X0: NDArray,
    Y0: NDArray,
    setup: Setup,
) -> RefineResult:
    """The result at the end of the loop: X, Y, the covariance of ``[omega_X, dt_X, omega_Y,
    dt_Y]`` at the final scales, the final RMS whitened residual and the noise scales."""
    n, n_cam, z = problem.n, problem.n_cam, vce.z
    # The covariance with the final scales: the last solve's weights differ from them by less
    # than the convergence tolerance; rescale the Jacobian's rows to the final scales.
    w_final = vce.rw_used / problem.sigma_rows()
    ratio = w_final / problem.w
    cov = leverages(vce.fit.jac.scaled(ratio[:n_cam], ratio[n_cam:].reshape(n, 6)))[2]
    res_final = float(
        np.sqrt(
            np.mean(
                np.concatenate([w_final[:n_cam] * problem.cam_raw(z), w_final[n_cam:] * z[12:]])
                ** 2
            )
        )
    )
    robust = loss != "linear"
    rscale = (
        RobustScale(loss, 1.0, vce.it, vce.converged, int(np.sum(vce.rw_used**2 < 0.5)))
        if robust
        else None
    )
    X, Y, _ = unpack(z)
    noise = NoiseScales(dict(problem.sig), tuple(sorted(fixed)), vce.redund, vce.it, vce.converged)
    return RefineResult(
        X=X,
        Y=Y,
        fun=res_final,
        fun0=vce.fun0,
        nfev=vce.nfev,
        history=np.array(vce.trace, dtype=float).reshape(-1, 2),
        time_s=time.perf_counter() - t0,
        X0=X0,
        setup=setup,
        optimizer="lm",
        objective="ml",
        Y0=Y0,
        cov_xy=cov,
        noise=noise,
        robust_scale=rscale,
    )


#: Rows whose redundancy ``1 - h`` is below this do not enter the robust scale estimate (the fit
#: nearly reproduces them, so their standardised residual is numerically unreliable).
_MIN_REDUNDANCY = 0.05


def _update_scales(
    sig: dict[str, float],
    e: NDArray,
    h: NDArray,
    gid: NDArray,
    groups: tuple[str, ...],
    fixed: Mapping[str, float],
    redund: dict[str, float],
    robust: bool,
) -> float:
    """One variance-component step in place on ``sig`` from the whitened residuals ``e`` and
    leverages ``h``: Förstner's sum of squares over the redundancy, or (``robust``) the
    normalised MAD of the standardised residuals; returns the largest relative change."""
    change = 0.0
    for gi, g in enumerate(groups):
        m = gid == gi
        r_g = float(np.sum(1.0 - h[m]))
        redund[g] = r_g
        if g in fixed or r_g <= 0.5:
            continue
        if robust:
            ok = m & (1.0 - h > _MIN_REDUNDANCY)
            if ok.sum() < 6:
                continue
            std = np.abs(e[ok]) / np.sqrt(1.0 - h[ok])
            new = sig[g] * MAD_TO_SIGMA * float(np.median(std))
        else:
            new = sig[g] * float(np.sqrt(np.sum(e[m] ** 2) / r_g))
        new = max(new, NOISE_FLOORS[g])
        change = max(change, abs(new - sig[g]) / sig[g])
        sig[g] = new
    return change
