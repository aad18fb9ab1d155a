"""The noise model of a view's closing deviation: how robot and camera noise move ``H_i X C_i``.

For a hand-eye transform X and the constant transform Y, view i closes the chain
``Y_i = H_i @ X @ C_i`` (``H_i`` the hand pose: ``T_base_flange`` eye-in-hand, its inverse
eye-to-hand; ``C_i = T_cam_target[i]``). Its deviation is the twist
``delta_i = [omega, v]`` of ``inv(Y) @ Y_i`` in the target frame, to first order
``omega = rotvec(R_Y^T R_i)`` (rad), ``v = R_Y^T (t_i - t_Y)`` (m). Two noise sources move it:

* the robot: the reported flange pose is ``F_i @ exp(xi_i)``, ``xi_i`` Gaussian in the flange
  frame with ``robot_rot`` (rad) and ``robot_trans`` (m) per axis; it enters ``delta_i`` through
  the adjoint ``Ad(inv(X C_i))`` (eye-in-hand) or ``Ad(inv(Y_i))`` (eye-to-hand), so a view's
  translation deviation grows with its lever arm;
* the camera: the measured board pose is ``C_i @ exp(eta_i)``, ``eta_i`` in the target frame,
  which is ``delta_i``'s own frame. Its covariance is either ``sigma_px^2 S_i`` with a given
  per-view shape ``S_i`` (PnP's ``(J^T J)^-1`` for one pixel of noise: depth along the line of
  sight and rotation about the board's in-plane axes dominate, and both grow with distance and
  tilt), or, without image points, rotation, lateral and depth scales that grow with the view's
  distance as a pinhole camera's PnP errors do (:func:`noise_bases`).

So ``Sigma_i = Ad_i D_robot Ad_i^T + Sigma_cam,i`` and a good view's whitened deviation
``delta_i^T Sigma_i^-1 delta_i`` is chi-square with 6 degrees of freedom (each 3-D part with 3),
whatever the view's distance, tilt or lever arm. The scales are unknown; they are estimated by
maximum likelihood over the views judged good (:func:`fit_view_noise`), the residual sum
corrected for the 12 parameters of X and Y that the deviations were fitted with.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from functools import lru_cache
from typing import cast

import numpy as np
from numpy.typing import NDArray
from scipy.integrate import quad as integrate
from scipy.optimize import brentq

from handeye.geometry.averaging import mean_transform
from handeye.geometry.se3 import adjoint, invert
from handeye.geometry.so3 import rotvec_from_matrix
from handeye.setup import Setup
from handeye.stats import chi2_pdf, chi2_ppf, chi2_sf, holm, holm_levels

__all__ = [
    "SUSPECT_ALPHA",
    "SUSPECT_MIN_VIEWS",
    "ViewFlags",
    "ViewNoise",
    "flag_deviations",
    "closing_deviations",
    "fit_view_noise",
    "noise_from_scales",
    "noise_bases",
    "robot_adjoints",
    "whitened_scores",
]

#: A noise scale below this fraction of its start is treated as absent (the likelihood is flat
#: there; the bound keeps every covariance positive definite).
_MIN_RELATIVE_SCALE = 1e-6


def closing_deviations(
    H: NDArray[np.float64], X: NDArray[np.float64], C: NDArray[np.float64], Y: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Each view's deviation twist (N, 6), ``[omega (rad), v (m)]`` of ``inv(Y) H_i X C_i`` in
    the target frame, for hand poses H, board poses C (N, 4, 4) and X, Y (4, 4) in metres."""
    Yv = H @ X @ C
    RtY = Y[:3, :3].T
    omega = rotvec_from_matrix(RtY @ Yv[:, :3, :3])
    v = (Yv[:, :3, 3] - Y[:3, 3]) @ RtY.T
    out: NDArray[np.float64] = np.concatenate([omega, v], axis=1)
    return out


def robot_adjoints(
    H: NDArray[np.float64], X: NDArray[np.float64], C: NDArray[np.float64], setup: Setup
) -> NDArray[np.float64]:
    """Per view (N, 6, 6): how a flange-frame twist of the robot's error moves the view's
    deviation twist (see the module docstring); H, C (N, 4, 4), X (4, 4), metres."""
    XC = X @ C
    return adjoint(invert(XC if setup is Setup.EYE_IN_HAND else H @ XC))


def _unit(part: slice) -> NDArray[np.float64]:
    out = np.zeros((6, 6))
    out[part, part] = np.eye(3)
    return out


#: The identity on a twist's rotation and on its translation part.
_ROT, _TRANS = _unit(slice(0, 3)), _unit(slice(3, 6))


def _robot_bases(adjoints: NDArray[np.float64]) -> list[NDArray[np.float64]]:
    """Per-view bases (N, 6, 6) of the robot's rotation and translation noise (flange frame,
    through ``adjoints``)."""
    At = np.swapaxes(adjoints, 1, 2)
    return [adjoints @ _ROT @ At, adjoints @ _TRANS @ At]


def noise_bases(
    adjoints: NDArray[np.float64],
    C: NDArray[np.float64],
    cam_shape: NDArray[np.float64] | None,
) -> tuple[tuple[str, ...], NDArray[np.float64]]:
    """The variance components' names and per-view covariance bases (K, N, 6, 6).

    Robot rotation and translation (flange frame, through ``adjoints``); then the camera:
    the PnP shape ``cam_shape`` (N, 6, 6) when given, else rotation (isotropic), and
    translation across and along the line of sight (the camera's x-y and z axes, rotated into
    the target frame by ``C``'s rotation: PnP's depth error is its largest), each twice: once
    the same for every view, once scaled by the view's distance as a pinhole camera scales
    PnP's errors (lateral translation and rotation standard deviations growing with the
    distance ``z``, depth with ``z^2``; ``z`` relative to the views' median distance), so that
    the fit finds which describes the data.
    """
    n = len(adjoints)
    bases = _robot_bases(adjoints)
    names: tuple[str, ...] = ("robot rotation", "robot translation")
    if cam_shape is not None:
        return names + ("camera pixels",), np.stack(bases + [cam_shape])
    Rt = np.swapaxes(C[:, :3, :3], 1, 2)  # camera axes in the target frame, as columns
    dist = np.linalg.norm(C[:, :3, 3], axis=1)
    z = dist / max(float(np.median(dist)), 1e-12)
    lateral = np.zeros((n, 6, 6))
    depth = np.zeros((n, 6, 6))
    lateral[:, 3:, 3:] = Rt[:, :, :2] @ np.swapaxes(Rt[:, :, :2], 1, 2)
    depth[:, 3:, 3:] = Rt[:, :, 2:] @ np.swapaxes(Rt[:, :, 2:], 1, 2)
    z2 = (z**2)[:, None, None]
    bases += [np.broadcast_to(_ROT, (n, 6, 6)), lateral, depth]
    bases += [z2 * _ROT, z2 * lateral, z2**2 * depth]
    cam = ("camera rotation", "camera lateral", "camera depth")
    return names + cam + tuple(f"{c} x distance" for c in cam), np.stack(bases)


#: Units of the variance components' standard deviations, for messages (value, factor).
_UNITS = {
    "robot rotation": ("deg", float(np.degrees(1.0))),
    "robot translation": ("mm", 1e3),
    "camera pixels": ("px", 1.0),
    "camera rotation": ("deg", float(np.degrees(1.0))),
    "camera translation": ("mm", 1e3),
    "camera lateral": ("mm", 1e3),
    "camera depth": ("mm", 1e3),
    "camera rotation x distance": ("deg", float(np.degrees(1.0))),
    "camera lateral x distance": ("mm", 1e3),
    "camera depth x distance": ("mm", 1e3),
}


@dataclass(frozen=True)
class ViewNoise:
    """Noise scales of the closing deviations and the per-view covariances they give.

    Attributes
    ----------
    names : tuple of str
        The variance components (see :func:`noise_bases`).
    sigmas : ndarray, shape (K,)
        Their standard deviations: rad, m, or px for the PnP shape.
    bases : ndarray, shape (K, N, 6, 6)
        Per-view covariance of each component for a unit standard deviation.
    inflation : float
        Variance factor for deviations measured against a fitted X and Y (6k / (6k - 12) for k
        views): residuals are smaller than the noise by the parameters they absorbed.
    """

    names: tuple[str, ...]
    sigmas: NDArray[np.float64]
    bases: NDArray[np.float64]
    inflation: float

    def covariances(self) -> NDArray[np.float64]:
        """Per-view covariance (N, 6, 6) of the deviation twist, rad and m."""
        out: NDArray[np.float64] = self.inflation * np.einsum(
            "k,knij->nij", self.sigmas**2, self.bases
        )
        return out

    def describe(self) -> str:
        """The scales with their units, for messages."""
        return ", ".join(
            f"{name} {f * s:.3g} {unit}"
            for name, s in zip(self.names, self.sigmas, strict=True)
            for unit, f in [_UNITS[name]]
        )


def whitened_scores(
    dev: NDArray[np.float64], cov: NDArray[np.float64], part: slice = slice(0, 6)
) -> NDArray[np.float64]:
    """``delta_i^T Sigma_i^-1 delta_i`` (N,) over ``part`` of the twist (all 6, rotation
    ``slice(0, 3)`` or translation ``slice(3, 6)``): chi-square with that many degrees of
    freedom for a good view."""
    d = dev[:, part]
    S = cov[:, part, part]
    out: NDArray[np.float64] = np.einsum("ni,ni->n", d, np.linalg.solve(S, d[..., None])[..., 0])
    return out


def fit_view_noise(
    dev: NDArray[np.float64],
    names: tuple[str, ...],
    bases: NDArray[np.float64],
    mask: NDArray[np.bool_],
    absorbed: float = 12.0,
    robust: bool = False,
) -> ViewNoise:
    """Maximum-likelihood noise scales of the deviations ``dev`` (N, 6) of the views in
    ``mask`` (twists ``[omega (rad), v (m)]`` in the target frame, :func:`closing_deviations`),
    which were measured against an X and Y that took ``absorbed`` parameters' worth of their
    freedom (12 when both were fitted to those views); ``names`` and ``bases`` (K, N, 6, 6),
    per unit scale in the deviations' units, from :func:`noise_bases`.

    The Gaussian negative log-likelihood (times 2) ``f = sum_i log det Sigma_i + delta_i^T
    Sigma_i^-1 delta_i``, with ``Sigma_i = sum_k theta_k B_ki``, is minimised over the
    variances ``theta_k >= floor_k`` by projected Newton steps (:func:`_newton_step`) with a
    backtracking line search, until the Newton decrement (the predicted decrease of ``f``) is
    below :data:`_DECREMENT`. A component the data do not show has its optimum on the bound:
    ``df/dtheta_k > 0`` there, which the first step that reaches the bound sees, and it stays
    there (a fixed-point or log-scale iteration only approaches it geometrically). The bound is
    1e-12 of the start's variance so that an absent source (an exact robot) stays
    representable. ``f`` is constant along the differences of collinear components (robot
    translation is camera lateral plus depth), so only their sum is determined. On 400 views
    drawn from the model the fitted covariances are within 10 % of the true ones.

    ``robust``: the likelihood of a multivariate Student-t law with :data:`T_DOF` degrees of
    freedom instead (``(nu + 6) log(1 + e_i / nu)`` in place of ``e_i``), so that a bad view's
    pull on the scales is bounded; its scale matrices are divided by the factor that makes them
    consistent for Gaussian views (:func:`_t_consistency`).
    """
    k = int(mask.sum())
    D, B = dev[mask], bases[:, mask]
    lik = _Likelihood(D, B, robust)
    # Start: each component alone fits the deviations' outer products in least squares
    # (``sum_i delta_i^T B_ki delta_i / sum_i |B_ki|^2``), and has a K-th share of that.
    DD = (D[:, :, None] * D[:, None, :]).reshape(-1)
    theta = np.maximum(lik.Bf @ DD / np.einsum("kj,kj->k", lik.Bf, lik.Bf), 1e-30) / len(B)
    scale, floor = theta, _MIN_RELATIVE_SCALE**2 * theta
    f, parts = lik.value(theta)
    for _ in range(_NEWTON_ROUNDS):
        g, H = lik.derivatives(parts)
        step = _newton_step(theta, g, H, floor, scale)
        decrease = -float(g @ step)
        if decrease < _DECREMENT:
            break
        found = _line_search(lik, theta, f, g, step, floor)
        if found is None:  # no decrease left at floating-point precision
            break
        theta, f, parts = found
    inflation = 6.0 * k / max(6.0 * k - absorbed, 1.0)
    if robust:
        inflation /= _t_consistency()
    return ViewNoise(names, np.sqrt(theta), bases, inflation)


#: The noise fit stops when a Newton step would lower ``f`` (twice the negative log-likelihood)
#: by less than this: the log-likelihood is then within 1e-6 of its maximum, and the variances
#: within about 1e-3 of their own standard errors of it.
_DECREMENT = 1e-6
#: Newton steps of the noise fit at most (it takes 2-9, mostly 5-8, on simulated captures of
#: 10-40 views, pose or PnP).
_NEWTON_ROUNDS = 50


#: What the derivatives of ``f`` reuse from its value: ``Sigma_i^-1`` (k, 6, 6), ``u_i =
#: Sigma_i^-1 delta_i`` (k, 6) and the whitened squares ``e_i = delta_i^T u_i`` (k,).
_Parts = tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]


class _Likelihood:
    """``f(theta)`` of :func:`fit_view_noise` and its derivatives, for deviations ``D`` (k, 6)
    and bases ``B`` (K, k, 6, 6)."""

    def __init__(self, D: NDArray[np.float64], B: NDArray[np.float64], robust: bool) -> None:
        self.D, self.B, self.robust = D, B, robust
        # The bases flattened (components, views x 36): sums over views and matrix entries
        # become matrix-vector products.
        self.Bf = B.reshape(len(B), -1)

    def value(self, theta: NDArray[np.float64]) -> tuple[float, _Parts]:
        """``f`` at the variances ``theta`` (K,), and what its derivatives reuse."""
        S = (theta @ self.Bf).reshape(len(self.D), 6, 6)
        Si = cast(NDArray[np.float64], np.linalg.inv(S))
        u: NDArray[np.float64] = (Si @ self.D[..., None])[..., 0]
        e: NDArray[np.float64] = np.einsum("ni,ni->n", self.D, u)
        rho = (T_DOF + 6.0) * np.log1p(e / T_DOF) if self.robust else e
        return float(np.linalg.slogdet(S)[1].sum() + rho.sum()), (Si, u, e)

    def derivatives(self, parts: _Parts) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """The gradient (K,) and the Hessian (K, K) of ``f`` in the variances, at the point
        whose ``parts`` :meth:`value` gave."""
        Si, u, e = parts
        K = len(self.B)
        if self.robust:
            w, dw = (T_DOF + 6.0) / (T_DOF + e), (T_DOF + 6.0) / (T_DOF + e) ** 2
        else:
            w, dw = np.ones(len(e)), np.zeros(len(e))
        V = (self.B @ u[..., None])[..., 0]  # B_ki u_i, (K, k, 6)
        a = np.einsum("kni,ni->kn", V, u)  # u_i^T B_ki u_i
        g = self.Bf @ Si.reshape(-1) - a @ w
        # tr(Si B_k Si B_l) over the views, and sum_i w_i u_i^T B_k Si B_l u_i.
        fisher = ((Si @ self.B) @ Si).reshape(K, -1) @ self.Bf.T
        wV = (V * w[:, None]).reshape(K, -1)
        H = 2.0 * wV @ (Si @ V[..., None]).reshape(K, -1).T - fisher - (a * dw) @ a.T
        return g, H


def _newton_step(
    theta: NDArray[np.float64],
    g: NDArray[np.float64],
    H: NDArray[np.float64],
    floor: NDArray[np.float64],
    scale: NDArray[np.float64],
) -> NDArray[np.float64]:
    """The projected Newton step (K,) of the variances: components at their floor whose
    gradient pushes them down stay there (the likelihood's optimum is on the bound); a step
    that would take a component below its floor puts it on the floor and the others are solved
    again without it (the next step frees it if the gradient there points up). Solved in units
    of ``scale`` (the start's variances: ``f`` is badly scaled in raw ones, rad^2 against m^2;
    not the current ones, which would make a component at its floor unable to leave it)."""
    Hs, gs = scale[:, None] * H * scale, scale * g
    lower = (floor - theta) / scale  # the step that reaches the floor
    fixed = (lower > -1e-9) & (gs > 0)
    step = lower.copy()
    while not fixed.all():
        free = ~fixed
        step = np.where(fixed, lower, 0.0)
        rhs = -gs[free] - Hs[free][:, fixed] @ lower[fixed]
        step[free] = _saddle_free_solve(Hs[free][:, free], rhs)
        below = free & (step < lower)
        if not below.any():
            break
        fixed |= below
    out: NDArray[np.float64] = scale * step
    return out


def _saddle_free_solve(H: NDArray[np.float64], rhs: NDArray[np.float64]) -> NDArray[np.float64]:
    """``|H|^+ rhs``, H's eigenvalues taken by their magnitude: the Newton step where H is
    positive definite, a descent direction where it is not (far from the optimum ``f`` need not
    be convex), and only on the directions the data determine: some components are exactly
    collinear (robot translation is camera lateral plus depth; a camera scale and its distance
    twin where the views' distances are equal), and ``f`` is constant along their differences."""
    w, V = np.linalg.eigh(H)
    mag = np.abs(w)
    keep = mag > 1e-10 * mag.max()
    out: NDArray[np.float64] = V[:, keep] @ ((V[:, keep].T @ rhs) / mag[keep])
    return out


def _line_search(
    lik: _Likelihood,
    theta: NDArray[np.float64],
    f: float,
    g: NDArray[np.float64],
    step: NDArray[np.float64],
    floor: NDArray[np.float64],
) -> tuple[NDArray[np.float64], float, _Parts] | None:
    """The first of the step, half of it, a quarter... (kept above the floor) that lowers
    ``f`` by at least 1e-4 of its linear prediction (Armijo); None when none does."""
    t = 1.0
    for _ in range(40):
        new = np.maximum(theta + t * step, floor)
        f_new, parts = lik.value(new)
        if f_new <= f + 1e-4 * float(g @ (new - theta)):
            return new, f_new, parts
        t *= 0.5
    return None


#: Degrees of freedom of the Student-t likelihood of the robust noise fit: heavy enough tails
#: that a view 5 sigma out weighs a third of a typical one.
T_DOF = 4.0


@lru_cache(maxsize=1)
def _t_consistency() -> float:
    """c such that Student-t (:data:`T_DOF`) scale matrices fitted to 6-D Gaussian deviations
    are ``c`` times their covariance: the root of ``E[(nu + 6) u / (nu + u)] = 6`` with
    ``u = chi2_6 / c`` (the fixed point of the t likelihood's scale), by quadrature."""
    nu = T_DOF

    def excess(c: float) -> float:
        f = lambda x: (nu + 6.0) * (x / c) / (nu + x / c) * chi2_pdf(x, 6)  # noqa: E731
        return float(integrate(f, 0.0, np.inf)[0]) - 6.0

    return float(brentq(excess, 0.05, 1.0))


#: Probability that a capture of good views has any view flagged by :func:`flag_deviations`
#: (family-wise over its views, Holm's step-down; each view's rotation and translation tests
#: together), under the noise model of this module.
SUSPECT_ALPHA = 0.01
#: Below this many views the noise scales are too uncertain to flag anything.
SUSPECT_MIN_VIEWS = 5
#: Deviations whose RMS is below this (rad, m) are floating-point round-off of exact data
#: (metre-scale poses carry ~1e-16 m of it), not noise to judge views against.
ROUNDOFF = 1e-12


@dataclass(frozen=True)
class ViewFlags:
    """Which views deviate beyond what their noise explains (:func:`flag_deviations`).

    Attributes
    ----------
    rot_dev_deg, trans_dev_mm : ndarray, shape (N,)
        Each view's rotation and translation deviation of the constant transform (deg, mm).
    rot_limit_deg, trans_limit_mm : ndarray, shape (N,)
        The deviation, in the view's own direction, beyond which it is flagged at its level:
        its covariance sets it, so it differs from view to view (NaN when not judged).
    rot_flagged, trans_flagged : ndarray of bool, shape (N,)
    noise : ViewNoise or None
        The scales the views were judged by (None when not judged).
    alpha : float
        The family-wise false-alarm rate over the views.
    levels : ndarray, shape (N,)
        Each view's level in Holm's test (``alpha / (N - rank)``), shared by its two tests.
    why_not : str or None
        Why nothing was judged (too few views, exact data), else None.
    """

    rot_dev_deg: NDArray[np.float64]
    trans_dev_mm: NDArray[np.float64]
    rot_limit_deg: NDArray[np.float64]
    trans_limit_mm: NDArray[np.float64]
    rot_flagged: NDArray[np.bool_]
    trans_flagged: NDArray[np.bool_]
    noise: ViewNoise | None
    alpha: float
    why_not: str | None
    levels: NDArray[np.float64] = field(default_factory=lambda: np.zeros(0))

    def reasons(self) -> dict[int, list[str]]:
        """Per flagged view index, one reason per failed test, with the numbers."""
        out: dict[int, list[str]] = {}
        tests = (
            (self.trans_flagged, self.trans_dev_mm, self.trans_limit_mm, "translation", "mm"),
            (self.rot_flagged, self.rot_dev_deg, self.rot_limit_deg, "rotation", "deg"),
        )
        n = len(self.rot_dev_deg)
        for flagged, dev, lim, what, unit in tests:
            for i in np.flatnonzero(flagged):
                out.setdefault(int(i), []).append(
                    f"{what} deviation of the constant transform {dev[i]:.3g} {unit} > this "
                    f"view's limit {lim[i]:.3g} {unit} (chi-square 3 dof; family-wise "
                    f"false-alarm rate {self.alpha:.2g} over {n} views, Holm; noise "
                    f"{self.noise.describe() if self.noise else '-'})"
                )
        return out


def _limits(
    dev: NDArray[np.float64], cov: NDArray[np.float64], part: slice, q: NDArray[np.float64]
) -> NDArray[np.float64]:
    """Per view, the deviation length along its own direction at which its whitened score
    reaches ``q`` (per view; along the largest-variance axis where the deviation is zero)."""
    d = dev[:, part]
    S = cov[:, part, part]
    norm = np.linalg.norm(d, axis=1)
    _, vecs = np.linalg.eigh(S)
    u = np.where(norm[:, None] > 0, d / np.maximum(norm, 1e-300)[:, None], vecs[:, :, -1])
    quad = np.einsum("ni,ni->n", u, np.linalg.solve(S, u[..., None])[..., 0])
    out: NDArray[np.float64] = np.sqrt(q / quad)
    return out


def noise_from_scales(
    H: NDArray[np.float64],
    X: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    cam_shape: NDArray[np.float64] | None,
    scales: Mapping[str, float],
) -> ViewNoise:
    """The closing deviations' noise model with given scales: the maximum-likelihood fit's
    (:class:`handeye.refine.ml.NoiseScales` values: ``robot_rot`` rad, ``robot_trans`` m, and
    ``pixel`` px with the PnP shapes ``cam_shape``, or ``cam_rot`` rad and ``cam_trans`` m per
    axis in the target frame without). The scales are the noise itself (the fit corrected
    them for the parameters it absorbed): no inflation."""
    A = robot_adjoints(H, X, C, setup)
    sig = [scales["robot_rot"], scales["robot_trans"]]
    if "pixel" in scales:
        if cam_shape is None:
            raise ValueError("noise_from_scales: a pixel scale needs the PnP shapes")
        names, bases = noise_bases(A, C, cam_shape)
        sig.append(scales["pixel"])
    else:
        n = len(A)
        cam = [np.broadcast_to(_ROT, (n, 6, 6)), np.broadcast_to(_TRANS, (n, 6, 6))]
        names = ("robot rotation", "robot translation", "camera rotation", "camera translation")
        bases = np.stack(_robot_bases(A) + cam)
        sig += [scales["cam_rot"], scales["cam_trans"]]
    return ViewNoise(names, np.asarray(sig, dtype=float), bases, 1.0)


def flag_deviations(
    H: NDArray[np.float64],
    X: NDArray[np.float64],
    C: NDArray[np.float64],
    setup: Setup,
    cam_shape: NDArray[np.float64] | None = None,
    alpha: float = SUSPECT_ALPHA,
    noise: ViewNoise | None = None,
) -> ViewFlags:
    """Views whose closing deviation under X is beyond what robot and camera noise explain.

    Each view's rotation and translation deviation of the constant transform (the chordal
    mean of ``H_i X C_i`` over the views) is whitened by its own covariance
    (:class:`ViewNoise`); the two chi-square (3 dof) tests of a view give its p-value
    (twice the smaller, Bonferroni within the view), and Holm's step-down test over the views
    flags at the family-wise rate ``alpha``: on a capture of good views, some view is flagged
    with probability at most ``alpha``, however many views it has. The scales are ``noise``
    when given (the final fit's, :func:`noise_from_scales`), else one fit over all views with a
    Student-t likelihood (:func:`fit_view_noise` with ``robust``), so that a bad view does not
    hide itself by inflating them, while every good view's evidence stays in the fit.

    Parameters
    ----------
    H, C : ndarray, shape (N, 4, 4)
        Hand poses (``T_base_flange`` eye-in-hand, its inverse eye-to-hand) and board poses in
        the camera, metres.
    X : ndarray, shape (4, 4)
        The calibration's hand-eye transform, metres.
    setup : Setup
    cam_shape : ndarray, shape (N, 6, 6), optional
        Each board pose's covariance for one pixel of noise
        (:func:`handeye.vision.pnp.pose_covariance`); without it the camera noise is modelled
        per axis (rotation, lateral and depth translation).
    alpha : float
        The family-wise false-alarm rate over the views.
    noise : ViewNoise, optional
        The scales to judge by (default: fitted here).
    """
    n = len(H)
    dev = closing_deviations(H, X, C, mean_transform(H @ X @ C))
    rot_deg = np.degrees(np.linalg.norm(dev[:, :3], axis=1))
    trans_mm = 1e3 * np.linalg.norm(dev[:, 3:], axis=1)
    why = None
    if n < SUSPECT_MIN_VIEWS:
        why = f"{n} views, fewer than the {SUSPECT_MIN_VIEWS} the noise scales need"
    elif float(np.sqrt(np.mean(dev**2))) < ROUNDOFF:
        why = "the deviations are round-off (exact data)"
    if why is not None:
        nan, none = np.full(n, np.nan), np.zeros(n, dtype=bool)
        return ViewFlags(rot_deg, trans_mm, nan, nan, none, none, None, alpha, why)
    if noise is None:
        names, bases = noise_bases(robot_adjoints(H, X, C, setup), C, cam_shape)
        noise = fit_view_noise(dev, names, bases, np.ones(n, dtype=bool), 12.0, robust=True)
    cov = noise.covariances()
    e_rot = whitened_scores(dev, cov, slice(0, 3))
    e_trans = whitened_scores(dev, cov, slice(3, 6))
    p_rot, p_trans = chi2_sf(e_rot, 3), chi2_sf(e_trans, 3)
    p_view = np.minimum(1.0, 2.0 * np.minimum(p_rot, p_trans))
    flagged = holm(p_view, alpha)
    levels = holm_levels(p_view, alpha)
    q = np.array([chi2_ppf(1.0 - lv / 2.0, 3) for lv in levels])
    return ViewFlags(
        rot_deg,
        trans_mm,
        np.degrees(_limits(dev, cov, slice(0, 3), q)),
        1e3 * _limits(dev, cov, slice(3, 6), q),
        flagged & (2.0 * p_rot <= levels),
        flagged & (2.0 * p_trans <= levels),
        noise,
        alpha,
        None,
        levels,
    )
