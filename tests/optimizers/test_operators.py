"""The building blocks: GWO hunting, dimension learning, DE/best/1 mutation, binomial crossover,
DLH-GWO-DE's four candidate packs and its selection, against per-element reference loops."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.optimizers.base import (
    binomial_crossover,
    de_best_1_mutation,
    distinct_pair,
    dlh_candidates,
    gwo_candidates,
    repair_bounds,
)
from handeye.optimizers.dlh_gwo_de import candidate_packs, select

P, D = 12, 5


@pytest.fixture
def pack():
    return np.random.default_rng(11).random((P, D))


def test_gwo_matches_reference_loop(pack):
    """The vectorised hunting step equals Mirjalili's per-wolf, per-dimension loop."""
    leaders = pack[:3]
    got = gwo_candidates(pack, leaders, 1.3, np.random.default_rng(5))
    r = np.random.default_rng(5).random((2, 3, P, D))
    ref = np.empty((P, D))
    for i in range(P):
        for d in range(D):
            xs = []
            for k in range(3):
                A = 2 * 1.3 * r[0, k, i, d] - 1.3
                C = 2 * r[1, k, i, d]
                Dk = abs(C * leaders[k, d] - pack[i, d])
                xs.append(leaders[k, d] - A * Dk)
            ref[i, d] = sum(xs) / 3
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-15)


def test_gwo_with_a_zero_is_leader_mean(pack):
    """With a = 0 (the last iteration) A = 0, so every wolf lands on the leaders' mean."""
    got = gwo_candidates(pack, pack[[4, 7, 9]], 0.0, np.random.default_rng(0))
    np.testing.assert_allclose(got, np.broadcast_to(pack[[4, 7, 9]].mean(0), (P, D)), atol=1e-15)


def test_dlh_matches_reference_loop(pack):
    """Dimension learning equals a loop over wolves and dimensions with the same draws: the
    neighbour is the k-th wolf (in index order) within radius ||X_i - X_gwo_i||."""
    X_gwo = pack + 0.4 * np.random.default_rng(2).normal(size=(P, D))
    got = dlh_candidates(pack, X_gwo, np.random.default_rng(9))
    r = np.random.default_rng(9).random((3, P, D))
    ref = np.empty((P, D))
    for i in range(P):
        R = np.linalg.norm(pack[i] - X_gwo[i])
        nb = [j for j in range(P) if np.linalg.norm(pack[i] - pack[j]) <= R or j == i]
        for d in range(D):
            n = nb[int(r[0, i, d] * len(nb))]
            rr = int(r[1, i, d] * P)
            ref[i, d] = pack[i, d] + r[2, i, d] * (pack[n, d] - pack[rr, d])
    np.testing.assert_allclose(got, ref, rtol=0, atol=1e-14)


def test_dlh_neighbourhoods_are_nontrivial(pack):
    """The reference test above is not vacuous: radii give neighbourhoods of several sizes."""
    X_gwo = pack + 0.4 * np.random.default_rng(2).normal(size=(P, D))
    R = np.linalg.norm(pack - X_gwo, axis=1)
    dist = np.linalg.norm(pack[:, None] - pack[None], axis=2)
    sizes = (dist <= R[:, None]).sum(1)
    assert sizes.min() == 1 and sizes.max() > 3


def test_dlh_of_a_collapsed_pack_stays_put():
    """When all wolves coincide every difference is zero and DLH returns the pack."""
    X = np.tile(np.arange(D, dtype=float), (P, 1))
    got = dlh_candidates(X, X + 1.0, np.random.default_rng(0))
    np.testing.assert_array_equal(got, X)


def test_distinct_pair_properties():
    """p1 != p2, both != i, and every admissible index occurs (P = 5, stacked shape)."""
    rng = np.random.default_rng(0)
    p1, p2 = distinct_pair(5, rng, (4000, 5))
    i = np.arange(5)
    assert np.all(p1 != i) and np.all(p2 != i) and np.all(p1 != p2)
    for col in range(5):
        assert set(np.unique(p1[:, col])) == set(range(5)) - {col}
        assert set(np.unique(p2[:, col])) == set(range(5)) - {col}


def test_de_best_1_mutation_structure():
    """U_i - x_best = F (X_p1 - X_p2) for some p1 != p2 != i (rows chosen so the pair is
    identifiable from the difference)."""
    X = (2.0 ** np.arange(P))[:, None] * np.ones((P, D))
    best = np.full(D, 0.25)
    F = 0.7
    U = de_best_1_mutation(X, best, F, np.random.default_rng(3))
    for i in range(P):
        diff = (U[i] - best) / F
        hits = [
            (a, b)
            for a in range(P)
            for b in range(P)
            if np.allclose(X[a] - X[b], diff, rtol=0, atol=1e-9)
        ]
        assert len(hits) == 1
        a, b = hits[0]
        assert a != b and a != i and b != i


def test_de_mutation_of_a_stack_uses_each_pack():
    """For a stack (2, P, D) each pack's differences come from that pack only."""
    X = np.stack([np.zeros((P, D)), np.ones((P, D)) * np.arange(P)[:, None]])
    U = de_best_1_mutation(X, np.zeros(D), 1.0, np.random.default_rng(0))
    np.testing.assert_array_equal(U[0], 0.0)  # pack 0 is constant: no difference
    assert np.all(np.abs(U[1]).max(axis=1) > 0)  # pack 1 rows are distinct


@pytest.mark.parametrize("seed", range(5))
def test_crossover_cr_zero_still_takes_j_rand(seed):
    """CR = 0: exactly one coordinate per row comes from the mutant (j_rand)."""
    X = np.zeros((P, D))
    U = np.ones((P, D))
    V = binomial_crossover(X, U, 0.0, np.random.default_rng(seed))
    np.testing.assert_array_equal(V.sum(axis=1), np.ones(P))


def test_crossover_cr_one_takes_the_mutant():
    """CR = 1: every coordinate comes from the mutant."""
    V = binomial_crossover(np.zeros((P, D)), np.ones((P, D)), 1.0, np.random.default_rng(0))
    np.testing.assert_array_equal(V, 1.0)


def test_crossover_rate_and_stack():
    """The fraction taken from U is CR + (1 - CR)/D on average; stacks (K, P, D) work."""
    X = np.zeros((3, 2000, D))
    V = binomial_crossover(X, X + 1.0, 0.3, np.random.default_rng(1))
    assert V.shape == X.shape
    assert abs(V.mean() - (0.3 + 0.7 / D)) < 0.01
    assert np.all(V.sum(axis=2) >= 1)


def test_repair_rules():
    """clip puts values on the bound; midpoint halfway between the previous value and it."""
    lb, ub = np.zeros(3), np.ones(3)
    V = np.array([[-1.0, 0.5, 2.0]])
    prev = np.array([[0.2, 0.4, 0.6]])
    np.testing.assert_array_equal(repair_bounds(V, prev, lb, ub, "clip"), [[0.0, 0.5, 1.0]])
    np.testing.assert_array_equal(repair_bounds(V, prev, lb, ub, "midpoint"), [[0.1, 0.5, 0.8]])


def test_candidate_packs(pack):
    """The four packs: X_gwo guided by the three fittest wolves, X_dlh, and the mutated and
    crossed-over V_gwo, V_dlh whose coordinates each come from their own pack or a mutant;
    all inside the box."""
    f = np.arange(P, dtype=float)[::-1]  # fittest: wolves P-1, P-2, P-3
    lb, ub = np.zeros(D), np.ones(D)
    packs = candidate_packs(
        pack, f, pack[-1], 0.0, 0.5, 0.0, lb, ub, "midpoint", np.random.default_rng(4)
    )
    assert packs.shape == (4, P, D)
    assert np.all((packs >= lb) & (packs <= ub))
    # a = 0: the GWO pack is the mean of the three fittest wolves.
    np.testing.assert_allclose(packs[0], np.broadcast_to(pack[-3:].mean(0), (P, D)), atol=1e-15)
    # CR = 0: V differs from its own pack in exactly the j_rand coordinate (or equals it there
    # by chance, which has probability zero here).
    for k_v, k_x in [(2, 0), (3, 1)]:
        changed = packs[k_v] != packs[k_x]
        np.testing.assert_array_equal(changed.sum(axis=1), np.ones(P))
    # Same draws, same packs.
    again = candidate_packs(
        pack, f, pack[-1], 0.0, 0.5, 0.0, lb, ub, "midpoint", np.random.default_rng(4)
    )
    np.testing.assert_array_equal(packs, again)


def test_candidate_packs_reference(pack):
    """The packs equal the operators composed by hand on the same random stream."""
    f = np.random.default_rng(1).random(P)
    lb, ub = np.zeros(D), np.ones(D)
    got = candidate_packs(
        pack, f, pack[3], 0.8, 0.5, 0.9, lb, ub, "clip", np.random.default_rng(6)
    )
    rng = np.random.default_rng(6)
    Xg = np.clip(gwo_candidates(pack, pack[np.argsort(f)[:3]], 0.8, rng), lb, ub)
    Xd = np.clip(dlh_candidates(pack, Xg, rng), lb, ub)
    XX = np.stack([Xg, Xd])
    V = np.clip(
        binomial_crossover(XX, de_best_1_mutation(XX, pack[3], 0.5, rng), 0.9, rng), lb, ub
    )
    np.testing.assert_array_equal(got, np.concatenate([XX, V]))


def test_select_greedy_and_literal():
    """Each wolf takes its fittest candidate; greedy keeps the current wolf when fitter."""
    X = np.zeros((3, 2))
    f = np.array([0.5, 0.5, 0.5])
    packs = np.stack([np.full((3, 2), k + 1.0) for k in range(4)])
    fp = np.array([[0.9, 0.1, 0.9], [0.2, 0.9, 0.9], [0.9, 0.9, 0.8], [0.9, 0.9, 0.7]])
    Xn, fn = select(packs, fp, X, f, greedy=False)
    np.testing.assert_array_equal(Xn[:, 0], [2.0, 1.0, 4.0])
    np.testing.assert_array_equal(fn, [0.2, 0.1, 0.7])
    Xg, fg = select(packs, fp, X, f, greedy=True)
    np.testing.assert_array_equal(Xg[:, 0], [2.0, 1.0, 0.0])
    np.testing.assert_array_equal(fg, [0.2, 0.1, 0.5])
