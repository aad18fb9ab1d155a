"""Levenberg-Marquardt for least squares whose normal matrix is an arrowhead.

The maximum-likelihood hand-eye problem has a few global unknowns (X and Y, 12) and a block of
local unknowns per view (its true flange pose, 6) that only that view's residuals depend on. Its
normal matrix is then an arrowhead: a dense global block, a 12 x 6 coupling block per view and a
block-diagonal local part. Eliminating the local blocks (the Schur complement, as in bundle
adjustment: Triggs et al., "Bundle adjustment: a modern synthesis", 2000, section 6) leaves a
12 x 12 system, so an iteration costs O(N) small dense products instead of a QR of a dense
(rows x (12 + 6 N)) Jacobian, and the marginal covariance of the global unknowns is the inverse
of the Schur complement.

The residual vector is laid out as ``[camera rows (each belongs to one view), local prior rows
(6 per view)]``: every camera row depends on the global unknowns and its view's local ones; the
prior rows are ``-w * l`` (a whitened zero-mean prior on the local unknowns), so their Jacobian
is ``-diag(w)``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

__all__ = [
    "ArrowheadBlocks",
    "ArrowheadFit",
    "jacobian_blocks",
    "leverages",
    "levenberg_marquardt",
    "normal_blocks",
]

#: Forward-difference step of the Jacobian (rad and m; the unknowns are corrections near 0).
STEP = 1e-7


@dataclass(frozen=True)
class ArrowheadBlocks:
    """The Jacobian of the camera rows by blocks, and the prior rows' weights.

    Attributes
    ----------
    Jg : ndarray, shape (M, G)
        Camera rows against the G global unknowns.
    Jl : ndarray, shape (M, L)
        Camera rows against their own view's L local unknowns.
    w_prior : ndarray, shape (N, L)
        Weights of the prior rows (their Jacobian is ``-diag(w_prior[i])`` in view i).
    starts : ndarray of int, shape (N,)
        First camera row of each view (rows are grouped by view, in view order).
    """

    Jg: NDArray[np.float64]
    Jl: NDArray[np.float64]
    w_prior: NDArray[np.float64]
    starts: NDArray[np.int64]

    def scaled(self, cam: NDArray, prior: NDArray) -> ArrowheadBlocks:
        """The blocks with camera rows scaled by ``cam`` (M,) and prior rows by ``prior``."""
        return ArrowheadBlocks(
            self.Jg * cam[:, None], self.Jl * cam[:, None], self.w_prior * prior, self.starts
        )


def jacobian_blocks(
    cam_fun: Callable[[NDArray], NDArray],
    z: NDArray,
    f0: NDArray,
    n_global: int,
    n_views: int,
    w_prior: NDArray,
    starts: NDArray[np.int64],
    batched: bool = False,
) -> ArrowheadBlocks:
    """Forward-difference blocks of the camera rows ``cam_fun(z)`` (M,) at ``z``.

    ``z`` is ``[global (n_global), local (n_views x L)]``. Each local direction is stepped in
    every view at once (view i's rows depend on view i's local unknowns only), so
    ``n_global + L`` evaluations suffice for any number of views. ``batched``: ``cam_fun``
    also takes a stack of unknowns (B, nz) and gives their rows (B, M), and the steps are
    evaluated in one call (on small problems numpy's per-call overhead dominates).
    """
    n_local = (len(z) - n_global) // n_views
    steps = np.zeros((n_global + n_local, len(z)))
    steps[np.arange(n_global), np.arange(n_global)] = STEP
    for k in range(n_local):
        steps[n_global + k, n_global + k :: n_local] = STEP
    if batched:
        rows = np.asarray(cam_fun(z + steps))
    else:
        rows = np.array([cam_fun(z + dz) for dz in steps])
    d = (rows - f0) / STEP  # (n_global + L, M)
    return ArrowheadBlocks(d[:n_global].T.copy(), d[n_global:].T.copy(), w_prior, starts)


def normal_blocks(
    J: ArrowheadBlocks,
) -> tuple[NDArray, NDArray, NDArray]:
    """``A`` (G, G), ``B`` (N, G, L), ``D`` (N, L, L): the normal matrix ``J^T J`` by blocks."""
    A = J.Jg.T @ J.Jg
    G, L = _by_view(J.Jg, J.starts), _by_view(J.Jl, J.starts)
    B, D = G.transpose(0, 2, 1) @ L, L.transpose(0, 2, 1) @ L
    idx = np.arange(J.Jl.shape[1])
    D[:, idx, idx] += J.w_prior**2
    return A, B, D


def _by_view(rows: NDArray, starts: NDArray[np.int64]) -> NDArray:
    """Rows (M, k) grouped by view as (N, m, k), m the most rows of a view, shorter views
    padded with zero rows (which add nothing to their products): each view's block products
    are then one batched matmul, where per-row outer products summed by view cost 4-8x more."""
    counts = np.diff(np.append(starts, len(rows)))
    m = int(counts.max(initial=0))
    if np.all(counts == m):
        return rows.reshape(len(starts), m, rows.shape[1])
    out = np.zeros((len(starts), m, rows.shape[1]))
    view = np.repeat(np.arange(len(starts)), counts)
    out[view, np.arange(len(rows)) - np.repeat(starts, counts)] = rows
    return out


def _schur(A: NDArray, B: NDArray, D: NDArray) -> tuple[NDArray, NDArray, NDArray]:
    """For the normal matrix ``[[A, B^T], [B, D]]`` (``B`` (N, G, L), view i's coupling in
    ``B[i]``): ``D^-1`` (N, L, L), ``B D^-1`` (N, G, L) and the inverse of the Schur complement
    ``A - sum B D^-1 B^T`` (G, G), the global block of the normal matrix's inverse."""
    Dinv = _inv(D)
    BDinv = np.einsum("ngl,nlk->ngk", B, Dinv)
    P = _inv(A - np.einsum("ngl,nhl->gh", BDinv, B))
    return Dinv, BDinv, P


def _solve_normal(
    A: NDArray, B: NDArray, D: NDArray, bg: NDArray, bl: NDArray
) -> tuple[NDArray, NDArray]:
    """Solve ``[[A, B^T], [B, D]] [x; y] = [bg; bl]`` by the Schur complement on A: x (G,) and
    y (N, L)."""
    Dinv, BDinv, P = _schur(A, B, D)
    x = P @ (bg - np.einsum("ngl,nl->g", BDinv, bl))
    y = np.einsum("nlk,nk->nl", Dinv, bl - np.einsum("ngl,g->nl", B, x))
    return x, y


def _inv(M: NDArray) -> NDArray:
    """Inverse of a symmetric positive (semi-)definite matrix or stack; pseudo-inverse if
    singular."""
    try:
        return np.linalg.inv(M)
    except np.linalg.LinAlgError:
        return np.linalg.pinv(M, hermitian=True)


def leverages(J: ArrowheadBlocks) -> tuple[NDArray, NDArray, NDArray]:
    """Per row, the diagonal of the hat matrix ``J (J^T J)^-1 J^T``: camera rows (M,), prior
    rows (N, L); and the global covariance block ``(J^T J)^-1[:G, :G]`` (G, G).

    ``1 - h`` is a row's redundancy number, what variance-component estimation needs.
    """
    Dinv, BDinv, P = _schur(*normal_blocks(J))
    E = -np.einsum("gh,nhl->ngl", P, BDinv)  # covariance of (global, local_i)
    Cl = Dinv - np.einsum("ngl,ngk->nlk", BDinv, E)  # covariance of local_i
    view = np.repeat(np.arange(len(J.starts)), np.diff(np.append(J.starts, len(J.Jg))))
    h_cam = (
        np.einsum("mg,gh,mh->m", J.Jg, P, J.Jg)
        + 2.0 * np.einsum("mg,mgl,ml->m", J.Jg, E[view], J.Jl)
        + np.einsum("ml,mlk,mk->m", J.Jl, Cl[view], J.Jl)
    )
    h_prior = J.w_prior**2 * np.einsum("nll->nl", Cl)
    return h_cam, h_prior, P


@dataclass(frozen=True)
class ArrowheadFit:
    """Result of :func:`levenberg_marquardt`: the unknowns, the whitened residuals and the
    Jacobian blocks at the solution, and the number of residual and Jacobian evaluations."""

    z: NDArray[np.float64]
    cam: NDArray[np.float64]
    prior: NDArray[np.float64]
    jac: ArrowheadBlocks
    nfev: int
    njev: int


def levenberg_marquardt(
    cam_fun: Callable[[NDArray], NDArray],
    jac_fun: Callable[[NDArray, NDArray], ArrowheadBlocks],
    z0: NDArray,
    n_global: int,
    w_prior: NDArray,
    *,
    max_iter: int = 100,
    tol: float = 1e-10,
) -> ArrowheadFit:
    """Minimise ``|cam_fun(z)|^2 + |w_prior * l|^2`` over ``z = [global, local]``.

    ``cam_fun(z)`` gives the whitened camera rows; ``jac_fun(z, cam)`` their blocks. Marquardt's
    damping scales the normal matrix's diagonal; a step is taken when it lowers the cost. Stops
    when a taken step lowers the cost by less than ``tol`` relative, or the step is below
    ``tol`` relative to ``z`` (plus 1e-12), or after ``max_iter`` Jacobians.
    """
    n_views, n_local = w_prior.shape
    z = np.asarray(z0, float).copy()

    def prior_rows(zz: NDArray) -> NDArray:
        return -w_prior * zz[n_global:].reshape(n_views, n_local)

    cam = cam_fun(z)
    prior = prior_rows(z)
    cost = float(cam @ cam + np.sum(prior**2))
    nfev, njev, lam = 1, 0, 1e-3
    J = jac_fun(z, cam)
    for _ in range(max_iter):
        njev += 1
        A, B, D = normal_blocks(J)
        bg = -(J.Jg.T @ cam)
        bl = -(np.add.reduceat(J.Jl * cam[:, None], J.starts, axis=0) - w_prior * prior)
        idx = np.arange(n_local)
        while True:
            Dl = D.copy()
            Dl[:, idx, idx] += np.einsum("nll->nl", D) * lam  # Marquardt: diagonal * (1 + lam)
            x, y = _solve_normal(A + np.diag(np.diag(A) * lam), B, Dl, bg, bl)
            step = np.concatenate([x, y.ravel()])
            z_new = z + step
            cam_new = cam_fun(z_new)
            prior_new = prior_rows(z_new)
            nfev += 1
            cost_new = float(cam_new @ cam_new + np.sum(prior_new**2))
            if np.isfinite(cost_new) and cost_new <= cost:
                break
            lam *= 10.0
            if lam > 1e16:
                return ArrowheadFit(z, cam, prior, J, nfev, njev)
        small_step = np.linalg.norm(step) <= tol * (np.linalg.norm(z) + 1e-12)
        small_gain = cost - cost_new <= tol * cost
        z, cam, prior, cost = z_new, cam_new, prior_new, cost_new
        lam = max(lam / 10.0, 1e-12)
        J = jac_fun(z, cam)
        if small_step or small_gain:
            break
    return ArrowheadFit(z, cam, prior, J, nfev, njev)
