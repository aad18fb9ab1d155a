"""Hand-eye costs over candidate populations: the paper's eq. (7) and a geodesic AX = XB cost.

Candidates are X = ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand), given either as
an array (P, 7) of ``[q0 qx qy qz Px Py Pz]`` (the paper's eq. 9: a quaternion wxyz, then the
translation in metres) or as transforms (P, 4, 4). A 7-vector's quaternion is normalised and
sign-fixed (w >= 0) inside the cost, so an optimiser may search the box freely. Every cost
returns (P,) values without a Python loop over candidates or motions.

Inside this module A_k, B_k are the motions of :func:`handeye.solvers.motions_from_poses`,
``A_k @ X == X @ B_k`` on exact data, M of them.

The paper's cost (eq. 7-8), with ``Â_k = X B_k X^-1 = [R̂_k, p̂_k; 0, 1]``::

    e1 = sqrt( (1/M) sum_k ||R_A_k - R̂_k||_F^2 )
    e2 = sqrt( (1/M) sum_k ( ||p_A_k - p̂_k|| / ||p_A_k|| )^2 )       (variant "norm", default)
    e2 = sqrt( (1/M) sum_k sum_c ( (p_A_k,c - p̂_k,c) / p_A_k,c )^2 )  (variant "elementwise")
    fobj = e1 + e2

The paper prints the division inside the norm. Read literally, element by element, e2 is unbounded
whenever a component of p_A_k approaches zero and is dominated by the smallest components even
on benign data; the norm ratio is scale-free and matches the magnitudes of the paper's Table 1
(e2 about 2.8e-3), so it is the default. e1 is dimensionless and e2 relative: consistency
residuals, not accuracy.

Fast form of the default cost. ``||R_A - R̂||_F^2 = 6 - 2 tr(R_A^T R_X R_B R_X^T)`` and, with
``u = R_X^T t_X``, ``||p_A - p̂|| = ||R_X^T p_A - p_B + (R_B - I) u||``; summed over the motions
both are polynomials in the entries of R_X and u whose coefficients are motion sums computed once
(a (3, 3, 3, 3) tensor for e1; a constant, 3x3, 3, 3x3x3 and 3x3 moments for e2). One evaluation
then costs O(81) per candidate whatever M is. The sums lose a little precision to cancellation
(absolute error near 1e-15 M in the squared terms, so values are exact to about 1e-8 only when the
residual itself is that small); ``form="direct"`` evaluates the per-motion residuals instead.

The geodesic cost::

    f = sqrt( (1/M) sum_k theta_k^2 ) + w sqrt( (1/M) sum_k ||p_A_k - p̂_k||^2 )

with ``theta_k`` the angle (rad) of ``R_A_k^T R̂_k`` and the translation residual in metres. The
weight w (rad per metre) plays the role of Strobl & Hirzinger's (2006) ratio of rotation to
translation noise: by default it is re-estimated from the residuals of a reference solution X_ref
(usually the closed form) as ``w = RMS(theta) / RMS(||p_A - p̂||)``, so that both terms carry equal
weight there; a fixed weight can be given instead.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import DegenerateMotionError, InvalidArgumentError, InvalidPoseError
from handeye.geometry.so3 import (
    QUAT_OUTER_TO_MATRIX,
    matrix_from_quat_wxyz,
    quat_wxyz_canonical,
    quat_wxyz_from_matrix,
)
from handeye.solvers.motions import Motions

E2_VARIANTS = ("norm", "elementwise")
OBJECTIVES = ("paper", "paper-elementwise", "geodesic")

#: Floor on quaternion norms, so a zero 4-vector gives a finite (bad) cost, not NaN.
_QNORM_FLOOR = 1e-300


def _motion_arrays(motions: Motions | tuple) -> tuple[NDArray, NDArray]:
    if isinstance(motions, Motions):
        A, B = motions.A, motions.B
    else:
        A, B = motions
    A = np.asarray(A, dtype=float)
    B = np.asarray(B, dtype=float)
    if A.ndim != 3 or A.shape[1:] != (4, 4) or A.shape != B.shape:
        raise InvalidPoseError(
            f"motions: expected A, B of equal shape (M, 4, 4), got {A.shape}, {B.shape}"
        )
    if A.shape[0] < 1:
        raise InvalidArgumentError("motions: need at least one motion, got 0")
    return A, B


def decode(x: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Rotations (P, 3, 3) and translations (P, 3) of candidates (P, 7) or (P, 4, 4).

    A 7-vector's quaternion is normalised and given w >= 0 first (the fitness-side normalisation
    the optimisers rely on).
    """
    x = np.asarray(x, dtype=float)
    if x.ndim == 3 and x.shape[1:] == (4, 4):
        return x[:, :3, :3], x[:, :3, 3]
    if x.ndim == 2 and x.shape[1] == 7:
        q = x[:, :4]
        n = np.sqrt((q * q).sum(axis=1, keepdims=True))
        q = q / np.maximum(n, _QNORM_FLOOR)
        q = np.where(q[:, :1] < 0, -q, q)
        return matrix_from_quat_wxyz(q), x[:, 4:]
    raise InvalidArgumentError(
        f"x: expected candidates of shape (P, 7) or (P, 4, 4), got {x.shape}"
    )


def vector_from_transform(T: ArrayLike) -> NDArray[np.float64]:
    """Search vector(s) ``[q0 qx qy qz Px Py Pz]`` (..., 7) of transforms (..., 4, 4)."""
    T = np.asarray(T, dtype=float)
    return np.concatenate([quat_wxyz_from_matrix(T[..., :3, :3]), T[..., :3, 3]], axis=-1)


def transform_from_vector(x: ArrayLike) -> NDArray[np.float64]:
    """Transform(s) (..., 4, 4) of search vectors (..., 7); the quaternion is normalised."""
    x = np.asarray(x, dtype=float)
    q = quat_wxyz_canonical(x[..., :4] / np.linalg.norm(x[..., :4], axis=-1, keepdims=True))
    T = np.zeros(x.shape[:-1] + (4, 4))
    T[..., :3, :3] = matrix_from_quat_wxyz(q)
    T[..., :3, 3] = x[..., 4:]
    T[..., 3, 3] = 1.0
    return T


class _MotionCost:
    """Shared per-motion algebra: the residuals of Â_k = X B_k X^-1 against A_k."""

    def __init__(self, motions: Motions | tuple):
        A, B = _motion_arrays(motions)
        self.M = A.shape[0]
        self.RA, self.pA = A[:, :3, :3], A[:, :3, 3]
        self.RB, self.pB = B[:, :3, :3], B[:, :3, 3]

    def _hat_A(self, R: NDArray, t: NDArray) -> tuple[NDArray, NDArray]:
        """R̂ (P, M, 3, 3) and p̂ (P, M, 3) of X B_k X^-1 for every candidate and motion."""
        RXRB = np.einsum("pij,mjk->pmik", R, self.RB)
        Rh = np.einsum("pmik,plk->pmil", RXRB, R)
        # p̂ = R_X p_B + t_X - R̂ t_X
        ph = np.einsum("pij,mj->pmi", R, self.pB) + t[:, None, :]
        ph -= np.einsum("pmij,pj->pmi", Rh, t)
        return Rh, ph


class PaperObjective(_MotionCost):
    """The paper's fitness, eq. (7): ``fobj = e1 + e2``, for candidate populations.

    Parameters
    ----------
    motions : Motions or (A, B)
        Relative motions, ``A, B`` of shape (M, 4, 4), metres.
    e2_variant : {"norm", "elementwise"}
        ``"norm"``: ``||p_A - p̂|| / ||p_A||`` per motion (default); ``"elementwise"``: the
        literal component-wise ratio (unbounded as a component of p_A approaches zero).
    form : {"moments", "direct"}
        ``"moments"`` (default for the norm variant): precomputed motion sums, cost independent
        of M; ``"direct"``: per-motion residuals, (P, M) work. The element-wise variant is always
        direct.

    Calling the object on candidates (P, 7) or (P, 4, 4) returns fobj (P,); :meth:`e1`,
    :meth:`e2` and :meth:`terms` give the parts; :meth:`residuals` the vector whose squared sum
    is ``e1^2 + e2^2`` (for least squares).
    """

    def __init__(self, motions: Motions | tuple, e2_variant: str = "norm", form: str = "moments"):
        super().__init__(motions)
        if e2_variant not in E2_VARIANTS:
            raise InvalidArgumentError(
                f"e2_variant: expected one of {E2_VARIANTS}, got {e2_variant!r}"
            )
        if form not in ("moments", "direct"):
            raise InvalidArgumentError(f"form: expected 'moments' or 'direct', got {form!r}")
        self.e2_variant = e2_variant
        self.form = "direct" if e2_variant == "elementwise" else form
        norm_a = np.linalg.norm(self.pA, axis=1)
        if e2_variant == "norm" and np.any(norm_a == 0):
            k = int(np.argmin(norm_a))
            raise DegenerateMotionError(
                f"motions: A[{k}] has zero translation; the norm ratio e2 is undefined"
            )
        self._pA_norm = norm_a
        if self.form == "moments":
            self._precompute()

    def _precompute(self) -> None:
        RA, RB, a, b = self.RA, self.RB, self.pA, self.pB
        # e1: sum_k tr(R_A^T R_X R_B R_X^T) = sum R_X[i,l] R_X[j,m] K[i,j,l,m].
        self._K = np.einsum("kij,klm->iljm", RA, RB).reshape(9, 9)
        # e2 with weights w_k = 1 / ||a_k||^2 and D_k = R_B,k - I, u = R_X^T t_X:
        # sum w ||R^T a - b + D u||^2 = c0 + u^T Q u - 2 g.u + 2 R[i,l] G[i,l,m] u[m] - 2 R:H.
        w = 1.0 / self._pA_norm**2
        D = RB - np.eye(3)
        self._c0 = float((w * ((a * a).sum(1) + (b * b).sum(1))).sum())
        self._Q = np.einsum("k,kji,kjl->il", w, D, D)
        self._g = np.einsum("k,kji,kj->i", w, D, b)
        self._G = np.einsum("k,ki,klm->ilm", w, a, D).reshape(9, 3)
        self._H = np.einsum("k,ki,kl->il", w, a, b).reshape(9)
        # For the 7-vector path: the rotation as a linear map of the quaternion products, and
        # the e2 moments stacked so that one matmul gives R G and R:H together.
        self._RGH = np.concatenate([2.0 * self._G, -2.0 * self._H[:, None]], axis=1)
        self._2g = 2.0 * self._g

    def _terms_moments(self, R: NDArray, t: NDArray) -> tuple[NDArray, NDArray]:
        return self._moments_from_flat(R.reshape(R.shape[0], 9), t)

    def _terms_poly(self, x: NDArray) -> tuple[NDArray, NDArray]:
        # Raw quaternions: R_flat = (q q^T)_flat C / |q|^2 normalises exactly, and the sign of
        # q drops out of every product q_a q_b.
        P = x.shape[0]
        q = x[:, :4]
        inv = 1.0 / np.maximum(np.einsum("pi,pi->p", q, q), _QNORM_FLOOR)
        Rf = (np.einsum("pi,pj->pij", q, q).reshape(P, 16) @ QUAT_OUTER_TO_MATRIX) * inv[:, None]
        return self._moments_from_flat(Rf, x[:, 4:])

    def _moments_from_flat(self, Rf: NDArray, t: NDArray) -> tuple[NDArray, NDArray]:
        P = Rf.shape[0]
        tr = np.einsum("pa,pa->p", Rf @ self._K, Rf)
        u = np.einsum("pjb,pj->pb", Rf.reshape(P, 3, 3), t)
        rgh = Rf @ self._RGH
        v = u @ self._Q + rgh[:, :3] - self._2g
        s = np.einsum("pa,pa->p", v, u) + rgh[:, 3]
        e1sq = (6.0 * self.M - 2.0 * tr) * (1.0 / self.M)
        e2sq = (s + self._c0) * (1.0 / self.M)
        # Cancellation can leave tiny negative values at an exact fit.
        return np.sqrt(np.maximum(e1sq, 0.0)), np.sqrt(np.maximum(e2sq, 0.0))

    def _terms_direct(self, R: NDArray, t: NDArray) -> tuple[NDArray, NDArray]:
        Rh, ph = self._hat_A(R, t)
        dR = self.RA[None] - Rh
        e1 = np.sqrt((dR * dR).sum(axis=(2, 3)).mean(axis=1))
        dp = self.pA[None] - ph
        if self.e2_variant == "norm":
            ratio2 = (dp * dp).sum(axis=2) / self._pA_norm**2
        else:
            with np.errstate(divide="ignore", invalid="ignore"):
                ratio2 = ((dp / self.pA[None]) ** 2).sum(axis=2)
        return e1, np.sqrt(ratio2.mean(axis=1))

    def terms(self, x: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(e1, e2), each shape (P,), of candidates (P, 7) or (P, 4, 4)."""
        x = np.asarray(x, dtype=float)
        if self.form == "moments":
            if x.ndim == 2 and x.shape[1] == 7:
                return self._terms_poly(x)
            return self._terms_moments(*decode(x))
        return self._terms_direct(*decode(x))

    def e1(self, x: ArrayLike) -> NDArray[np.float64]:
        """Rotation term e1 (P,), dimensionless."""
        return self.terms(x)[0]

    def e2(self, x: ArrayLike) -> NDArray[np.float64]:
        """Translation term e2 (P,), relative."""
        return self.terms(x)[1]

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        e1, e2 = self.terms(x)
        return e1 + e2

    def residuals(self, T: NDArray) -> NDArray[np.float64]:
        """Residual vector (12 M,) of one candidate T (4, 4): squared sum = e1^2 + e2^2."""
        Rh, ph = self._hat_A(T[None, :3, :3], T[None, :3, 3])
        r1 = (self.RA - Rh[0]).reshape(-1)
        dp = self.pA - ph[0]
        if self.e2_variant == "norm":
            r2 = (dp / self._pA_norm[:, None]).reshape(-1)
        else:
            r2 = (dp / self.pA).reshape(-1)
        return np.concatenate([r1, r2]) / np.sqrt(self.M)


def _angles(R: NDArray) -> NDArray[np.float64]:
    """Rotation angles (...) of rotation matrices (..., 3, 3), accurate near 0 and pi."""
    # Kept over geometry.rotation_angle (same values to 1e-15): the quaternion route costs 12x
    # here and makes a geodesic evaluation (P = 120, M = 210) 20 % slower.
    s = 0.5 * np.sqrt(
        (R[..., 2, 1] - R[..., 1, 2]) ** 2
        + (R[..., 0, 2] - R[..., 2, 0]) ** 2
        + (R[..., 1, 0] - R[..., 0, 1]) ** 2
    )
    c = 0.5 * (R[..., 0, 0] + R[..., 1, 1] + R[..., 2, 2] - 1.0)
    return np.arctan2(s, c)


class GeodesicObjective(_MotionCost):
    """Geodesic AX = XB cost: RMS rotation angle (rad) + w * RMS translation residual (m).

    Parameters
    ----------
    motions : Motions or (A, B)
        Relative motions (M, 4, 4), metres.
    weight : float, optional
        w in radians per metre. Default: re-estimated from the residuals of ``X_ref``.
    X_ref : array_like, shape (4, 4), optional
        Reference solution for the weight (e.g. the closed form); required without ``weight``.

    See the module docstring for the formula and the meaning of the weight.
    """

    def __init__(
        self,
        motions: Motions | tuple,
        weight: float | None = None,
        X_ref: ArrayLike | None = None,
    ):
        super().__init__(motions)
        if weight is None:
            if X_ref is None:
                raise InvalidArgumentError(
                    "GeodesicObjective: give either weight or X_ref, got neither"
                )
            ang, trans = self.rms_parts(np.asarray(X_ref, dtype=float)[None])
            if trans[0] <= 0 or ang[0] <= 0:
                # An exact fit leaves nothing to estimate from: weigh a radian like a metre.
                weight = 1.0
            else:
                weight = float(ang[0] / trans[0])
        if not (np.isfinite(weight) and weight > 0):
            raise InvalidArgumentError(
                f"weight: expected a positive finite number, got {weight!r}"
            )
        self.weight = float(weight)

    def rms_parts(self, x: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(RMS angle in rad, RMS translation residual in m), each (P,)."""
        R, t = decode(x)
        Rh, ph = self._hat_A(R, t)
        E = np.einsum("mji,pmjk->pmik", self.RA, Rh)  # R_A^T R̂
        ang = _angles(E)
        dp = self.pA[None] - ph
        return np.sqrt((ang * ang).mean(axis=1)), np.sqrt((dp * dp).sum(axis=2).mean(axis=1))

    def __call__(self, x: ArrayLike) -> NDArray[np.float64]:
        ang, trans = self.rms_parts(x)
        return ang + self.weight * trans

    def residuals(self, T: NDArray) -> NDArray[np.float64]:
        """Residual vector (6 M,) of one candidate T (4, 4): rotation vectors of R_A^T R̂
        (rad) and w (p_A - p̂); its squared sum is ``RMS(theta)^2 + w^2 RMS(dp)^2`` times 1."""
        from handeye.geometry.so3 import rotvec_from_matrix

        Rh, ph = self._hat_A(T[None, :3, :3], T[None, :3, 3])
        E = np.einsum("mji,mjk->mik", self.RA, Rh[0])
        r1 = rotvec_from_matrix(E).reshape(-1)
        r2 = (self.weight * (self.pA - ph[0])).reshape(-1)
        return np.concatenate([r1, r2]) / np.sqrt(self.M)


def make_objective(
    name: str, motions: Motions | tuple, X_ref: ArrayLike | None = None, **kwargs
) -> PaperObjective | GeodesicObjective:
    """An objective by name: ``"paper"`` (e1 + e2, norm ratio), ``"paper-elementwise"``,
    ``"geodesic"`` (weight from ``X_ref`` unless ``weight=`` is given)."""
    if name == "paper":
        return PaperObjective(motions, "norm", **kwargs)
    if name == "paper-elementwise":
        return PaperObjective(motions, "elementwise", **kwargs)
    if name == "geodesic":
        return GeodesicObjective(motions, X_ref=X_ref, **kwargs)
    raise InvalidArgumentError(f"objective: expected one of {OBJECTIVES}, got {name!r}")
