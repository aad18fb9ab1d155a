"""The elementwise 4x4 symmetric eigenvector: against LAPACK, stack-independent, degenerate."""

from __future__ import annotations

import numpy as np

from handeye.geometry.sym4 import smallest_eigenvectors


def _symmetric(rng, n):
    A = rng.normal(size=(n, 4, 4))
    return A + np.swapaxes(A, -1, -2)


def _with_spectrum(rng, eigenvalues, vectors=False):
    Q = np.linalg.qr(rng.normal(size=(len(eigenvalues), 4, 4)))[0]
    S = Q * eigenvalues[:, None, :] @ np.swapaxes(Q, -1, -2)
    return (S, Q) if vectors else S


def _angle(v, u):
    """Distance between unit vectors up to sign, (H,)."""
    sign = np.sign(np.einsum("hi,hi->h", v, u))[:, None]
    return np.linalg.norm(v - sign * u, axis=1)


def test_smallest_eigenvector_matches_eigh():
    """On random symmetric matrices the vector is eigh's (up to sign) to 1e-13 over the gap."""
    rng = np.random.default_rng(0)
    S = _symmetric(rng, 2000)
    w, V = np.linalg.eigh(S)
    v = smallest_eigenvectors(S)
    gap = (w[:, 1] - w[:, 0]) / np.abs(w).max(axis=1)
    assert np.all(_angle(v, V[..., 0]) * gap < 1e-13)
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0, atol=1e-15)
    assert np.all(v[:, 0] >= 0)


def test_smallest_eigenvector_with_close_gap_and_large_offset():
    """A gap of 1e-3 under an offset of 1e3: within 3x of eigh's error against the truth."""
    rng = np.random.default_rng(1)
    ev = np.stack([np.zeros(500), np.full(500, 1e-3), rng.uniform(0.5, 1, 500), np.ones(500)], 1)
    S, Q = _with_spectrum(rng, ev + 1e3, vectors=True)
    _, V = np.linalg.eigh(S)
    ours, lapack = _angle(smallest_eigenvectors(S), Q[..., 0]), _angle(V[..., 0], Q[..., 0])
    assert ours.max() <= 3.0 * lapack.max()


def test_multiple_smallest_eigenvalue_falls_back_to_an_eigenvector():
    """A double smallest eigenvalue returns a unit vector of its eigenspace (eigh's choice)."""
    rng = np.random.default_rng(2)
    S = _with_spectrum(rng, np.array([[0.0, 0.0, 1.0, 2.0], [1.0, 1.0, 1.0, 1.0]]))
    v = smallest_eigenvectors(S)
    resid = np.einsum("hij,hj->hi", S, v) - np.array([0.0, 1.0])[:, None] * v
    assert np.abs(resid).max() < 1e-12
    assert np.allclose(np.linalg.norm(v, axis=1), 1.0)


def test_each_matrix_is_solved_alone_bit_for_bit():
    """A matrix's vector is the same bits alone, in a stack, and at any position in it."""
    rng = np.random.default_rng(3)
    S = _symmetric(rng, 40)
    S[7] = _with_spectrum(rng, np.array([[0.0, 0.0, 1.0, 2.0]]))[0]  # the eigh fallback
    stacked = smallest_eigenvectors(S)
    for h in (0, 7, 39):
        assert np.array_equal(smallest_eigenvectors(S[h : h + 1])[0], stacked[h])
    assert np.array_equal(smallest_eigenvectors(S[::-1])[::-1], stacked)
    assert smallest_eigenvectors(np.zeros((0, 4, 4))).shape == (0, 4)
