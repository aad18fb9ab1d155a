"""The arrowhead Levenberg-Marquardt against dense references on a random nonlinear problem."""

import numpy as np
from scipy.optimize import least_squares

from handeye.refine.arrowhead import (
    ArrowheadBlocks,
    jacobian_blocks,
    levenberg_marquardt,
    leverages,
    normal_blocks,
)

G, L, N = 3, 2, 5
ROWS = [4, 3, 5, 4, 6]


def _problem(rng):
    """Camera rows of view i: a smooth nonlinear function of (global, local_i)."""
    a = [rng.normal(size=(m, G)) for m in ROWS]
    b = [rng.normal(size=(m, L)) for m in ROWS]
    y = [rng.normal(size=m) for m in ROWS]
    w = rng.uniform(0.5, 2.0, size=(N, L))
    starts = np.concatenate([[0], np.cumsum(ROWS)[:-1]]).astype(np.int64)

    def cam(z):
        g, loc = z[:G], z[G:].reshape(N, L)
        return np.concatenate(
            [
                np.sin(a[i] @ g) + b[i] @ loc[i] + 0.1 * (b[i] @ loc[i]) ** 2 - y[i]
                for i in range(N)
            ]
        )

    def jac(z, f0):
        return jacobian_blocks(cam, z, f0, G, N, w, starts)

    def full(z):
        return np.concatenate([cam(z), -(w * z[G:].reshape(N, L)).ravel()])

    return cam, jac, full, w


def test_solution_matches_dense_least_squares():
    """The arrowhead solver reaches the dense MINPACK solution of the same residuals: the same
    cost, and the same unknowns to the forward-difference Jacobian's precision."""
    cam, jac, full, w = _problem(np.random.default_rng(1))
    z0 = np.zeros(G + N * L)
    fit = levenberg_marquardt(cam, jac, z0, G, w)
    ref = least_squares(full, z0, method="lm", xtol=1e-14, ftol=1e-14)
    cost = np.sum(full(fit.z) ** 2)
    assert cost <= np.sum(ref.fun**2) * (1 + 1e-9)
    assert np.allclose(fit.z, ref.x, atol=1e-4)


def test_leverages_and_covariance_match_the_dense_hat_matrix():
    """Leverages of every row and the global covariance block equal the dense formulas."""
    cam, jac, full, w = _problem(np.random.default_rng(2))
    z = np.random.default_rng(3).normal(size=G + N * L) * 0.1
    blocks = jac(z, cam(z))
    h_cam, h_prior, P = leverages(blocks)
    J = np.zeros((sum(ROWS) + N * L, G + N * L))
    J[: sum(ROWS), :G] = blocks.Jg
    for i, (s, m) in enumerate(zip(blocks.starts, ROWS, strict=True)):
        J[s : s + m, G + L * i : G + L * (i + 1)] = blocks.Jl[s : s + m]
    J[sum(ROWS) :, G:] = -np.diag(w.ravel())
    Ninv = np.linalg.inv(J.T @ J)
    h = np.sum((J @ Ninv) * J, axis=1)
    assert np.allclose(np.concatenate([h_cam, h_prior.ravel()]), h, atol=1e-10)
    assert np.allclose(P, Ninv[:G, :G], atol=1e-10)


def test_normal_blocks_are_the_dense_normal_matrix_for_equal_and_unequal_views():
    """A, B, D equal the blocks of the dense J^T J (prior rows included), whether every view
    has the same number of rows (a reshape) or not (zero-padded views)."""
    rng = np.random.default_rng(4)
    for rows in ([4, 4, 4, 4, 4], ROWS):
        m = sum(rows)
        starts = np.concatenate([[0], np.cumsum(rows)[:-1]]).astype(np.int64)
        w = rng.uniform(0.5, 2.0, size=(N, L))
        blocks = ArrowheadBlocks(rng.normal(size=(m, G)), rng.normal(size=(m, L)), w, starts)
        J = np.zeros((m + N * L, G + N * L))
        J[:m, :G] = blocks.Jg
        for i, (s, k) in enumerate(zip(starts, rows, strict=True)):
            J[s : s + k, G + L * i : G + L * (i + 1)] = blocks.Jl[s : s + k]
        J[m:, G:] = -np.diag(w.ravel())
        JtJ = J.T @ J
        A, B, D = normal_blocks(blocks)
        assert np.allclose(A, JtJ[:G, :G], rtol=1e-13, atol=1e-13)
        for i in range(N):
            cols = slice(G + L * i, G + L * (i + 1))
            assert np.allclose(B[i], JtJ[:G, cols], rtol=1e-13, atol=1e-13)
            assert np.allclose(D[i], JtJ[cols, cols], rtol=1e-13, atol=1e-13)
