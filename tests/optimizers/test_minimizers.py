"""The shared minimiser interface: convergence, budgets, bounds, determinism, start points."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.optimizers import OPTIMIZERS, BudgetExceededError
from handeye.optimizers.base import Problem

NAMES = sorted(OPTIMIZERS)
D = 7
LB = -2.0 * np.ones(D)
UB = 3.0 * np.ones(D)
SHIFT = np.linspace(-1.0, 1.5, D)


def shifted_sphere(X):
    return ((X - SHIFT) ** 2).sum(axis=1)


def ill_scaled(X):
    # Minimum at SHIFT, curvatures spanning 1e2.
    w = np.logspace(0, 2, D)
    return (w * (X - SHIFT) ** 2).sum(axis=1)


class Recorder:
    """Counts evaluated rows and checks that every row lies in the box."""

    def __init__(self, fun, lb, ub):
        self.fun, self.lb, self.ub = fun, lb, ub
        self.rows = 0
        self.calls = 0
        self.outside = 0

    def __call__(self, X):
        self.rows += X.shape[0]
        self.calls += 1
        self.outside += int(np.sum((X < self.lb) | (X > self.ub)))
        return self.fun(X)


# Population per minimiser for the convergence checks: generational DE/best/1 with F = 0.5
# stagnates at pop 30 on some seeds (scipy's differential_evolution with updating="deferred"
# does the same), so it gets 60.
CONVERGENCE_POP = {"gwo": 30, "igwo": 30, "de": 60, "dlh-gwo-de": 30}


@pytest.mark.parametrize("name", NAMES)
def test_converges_on_shifted_sphere(name):
    """Every minimiser approaches the known minimum of a shifted sphere (all of 5 seeds)."""
    for seed in range(5):
        res = OPTIMIZERS[name](
            shifted_sphere, LB, UB, budget=20_000, pop=CONVERGENCE_POP[name], seed=seed
        )
        assert res.fun < 1e-4
        assert np.abs(res.x - SHIFT).max() < 1e-2


@pytest.mark.parametrize(("name", "tol"), [("igwo", 1e-4), ("dlh-gwo-de", 1e-12)])
def test_dimension_learning_converges_on_ill_scaled(name, tol):
    """IGWO and DLH-GWO-DE also reach the minimum of an ill-scaled quadratic (plain GWO does
    not, reliably, at this budget)."""
    for seed in range(3):
        res = OPTIMIZERS[name](ill_scaled, LB, UB, budget=20_000, seed=seed)
        assert res.fun < tol


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("budget", [30, 31, 59, 121, 1000, 1237])
def test_budget_never_exceeded(name, budget):
    """nfe counts every evaluated row (initial population included) and never passes the budget."""
    rec = Recorder(shifted_sphere, LB, UB)
    res = OPTIMIZERS[name](rec, LB, UB, budget=budget, pop=30, seed=0)
    assert res.nfe == rec.rows <= budget
    assert res.history_nfe[-1] == res.nfe
    assert res.history_nfe[0] == 30
    per_iter = {"gwo": 30, "de": 30, "igwo": 60, "dlh-gwo-de": 120}[name]
    assert budget - res.nfe < per_iter  # it stops only when one more iteration cannot be paid
    assert res.nit == (res.nfe - 30) // per_iter


def test_problem_refuses_to_overrun():
    """The evaluation counter raises rather than evaluate past the budget."""
    p = Problem(shifted_sphere, LB, UB, budget=10, scale="box")
    p.evaluate(np.zeros((8, D)))
    with pytest.raises(BudgetExceededError, match="asked for 3 evaluations with 2 left of 10"):
        p.evaluate(np.zeros((3, D)))


@pytest.mark.parametrize("name", NAMES)
def test_budget_below_population_raises(name):
    """A budget that cannot pay for the initial population is an error."""
    with pytest.raises(ValueError, match="cannot pay for the initial population of 30"):
        OPTIMIZERS[name](shifted_sphere, LB, UB, budget=29, pop=30)


@pytest.mark.parametrize("name", NAMES)
@pytest.mark.parametrize("repair", ["clip", "midpoint"])
@pytest.mark.parametrize("scale", ["box", "none"])
def test_bounds_respected(name, repair, scale):
    """No evaluated row leaves the box, even when the minimum lies outside it."""
    lb, ub = np.zeros(D), np.ones(D)
    target = np.full(D, 5.0)  # outside: the constrained minimum is the corner ub

    def fun(X):
        return ((X - target) ** 2).sum(axis=1)

    rec = Recorder(fun, lb, ub)
    res = OPTIMIZERS[name](rec, lb, ub, budget=3000, seed=1, repair=repair, scale=scale)
    assert rec.outside == 0
    assert np.all((res.x >= lb) & (res.x <= ub))
    assert np.abs(res.x - ub).max() < 0.05


@pytest.mark.parametrize("name", NAMES)
def test_same_seed_same_result(name):
    """A run is a pure function of its seed; another seed gives another run."""
    a = OPTIMIZERS[name](shifted_sphere, LB, UB, budget=2000, seed=7)
    b = OPTIMIZERS[name](shifted_sphere, LB, UB, budget=2000, seed=7)
    c = OPTIMIZERS[name](shifted_sphere, LB, UB, budget=2000, seed=8)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.history_fun, b.history_fun)
    assert a.fun == b.fun
    assert not np.array_equal(a.x, c.x)


@pytest.mark.parametrize("name", NAMES)
def test_history_is_best_so_far(name):
    """The history is non-increasing and ends at the returned value."""
    res = OPTIMIZERS[name](ill_scaled, LB, UB, budget=3000, seed=2)
    assert np.all(np.diff(res.history_fun) <= 0)
    assert res.history_fun[-1] == res.fun
    assert np.all(np.diff(res.history_nfe) > 0)
    assert res.history.shape == (len(res.history_nfe), 2)
    assert res.time_s > 0


@pytest.mark.parametrize("name", NAMES)
def test_start_points_enter_initial_population(name):
    """A start point at the minimum is evaluated with the initial population."""
    starts = np.stack([SHIFT, SHIFT + 0.1])
    res = OPTIMIZERS[name](shifted_sphere, LB, UB, x0=starts, budget=300, seed=0)
    # Exact up to the round trip through unit-box coordinates.
    assert res.history_fun[0] < 1e-28
    assert res.fun < 1e-28
    np.testing.assert_allclose(res.x, SHIFT, atol=1e-14)


def test_start_outside_box_raises():
    """Start points must lie inside the box; the message names the component."""
    x0 = SHIFT.copy()
    x0[2] = 9.0
    with pytest.raises(ValueError, match=r"x0\[0\]: component 2 = 9.0 lies outside"):
        OPTIMIZERS["gwo"](shifted_sphere, LB, UB, x0=x0, budget=300)


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"pop": 2}, "pop: expected an integer >= 3"),
        ({"repair": "wrap"}, "repair: expected one of"),
        ({"scale": "log"}, "scale: expected one of"),
        ({"budget": 0}, "budget: expected a positive integer"),
    ],
)
def test_bad_options_raise(kwargs, match):
    """Invalid options are rejected with the argument's name."""
    with pytest.raises(ValueError, match=match):
        OPTIMIZERS["dlh-gwo-de"](shifted_sphere, LB, UB, **{"budget": 300, **kwargs})


def test_bad_bounds_raise():
    """lb must be strictly below ub."""
    with pytest.raises(ValueError, match=r"need lb < ub, got lb\[1\]"):
        OPTIMIZERS["de"](shifted_sphere, [0.0, 1.0], [1.0, 1.0], budget=100)


@pytest.mark.parametrize("name", ["de", "dlh-gwo-de"])
def test_f_cr_validated(name):
    """DE's F and CR must lie in [0, 1]."""
    with pytest.raises(ValueError, match="CR: expected a value in"):
        OPTIMIZERS[name](shifted_sphere, LB, UB, budget=300, CR=1.5)


def test_nan_never_wins():
    """A NaN fitness counts as +inf, so the best point is always a finite one."""

    def fun(X):
        f = shifted_sphere(X)
        return np.where(X[:, 0] > 0.5, np.nan, f)

    res = OPTIMIZERS["dlh-gwo-de"](fun, LB, UB, budget=2000, seed=0)
    assert np.isfinite(res.fun) and res.x[0] <= 0.5


def test_literal_selection_differs_from_greedy():
    """greedy=False (the paper's literal eq. 18) is a different algorithm, still convergent."""
    a = OPTIMIZERS["dlh-gwo-de"](shifted_sphere, LB, UB, budget=6000, seed=4, greedy=True)
    b = OPTIMIZERS["dlh-gwo-de"](shifted_sphere, LB, UB, budget=6000, seed=4, greedy=False)
    assert not np.array_equal(a.history_fun, b.history_fun)
    assert b.fun < 1e-3
