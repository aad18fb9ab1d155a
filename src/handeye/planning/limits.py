"""Limits on the cost of planning, checked before any work with a message saying what to change.

The cost of :func:`handeye.planning.predict_plan` is dominated by solving AX = XB over motion
pairs: Tsai's bound takes every pair of views once (N (N - 1) / 2 pairs), and the Monte Carlo
prediction solves the pairs of its pairing (every pair, or the N - 1 consecutive ones) once per
trial, twice with the random baseline. The limits are in these units, not in seconds:

Measured with ``handeye plan`` on the project's 2-core machine (2026-12-16): 100 views with
the default 200 trials 2.9 s, 200 views 34 s, 400 views 94 s; 400 views with ``--trials 0``
(the bound only) 6.4 s. Hence:

- :data:`MAX_PLAN_VIEWS` views: the bound over 500 views is 124 750 pairs, about 10 s;
- :data:`MAX_MC_PAIR_SOLVES` pair solves in the Monte Carlo: the default 200 trials of a
  100-view plan with every pair are 990 000 (2.9 s); 2e6 allows about twice that.
"""

from __future__ import annotations

from handeye.errors import InvalidArgumentError

__all__ = ["MAX_MC_PAIR_SOLVES", "MAX_PLAN_VIEWS", "check_plan_cost", "mc_pair_solves"]

MAX_PLAN_VIEWS = 500
MAX_MC_PAIR_SOLVES = 2_000_000


def mc_pair_solves(n_views: int, trials: int, pairs: str, compare_random: bool) -> int:
    """Motion pairs the Monte Carlo prediction solves: trials x pairs (x 2 with the baseline)."""
    n_pairs = n_views * (n_views - 1) // 2 if pairs == "all" else n_views - 1
    return trials * n_pairs * (2 if compare_random else 1)


def check_plan_cost(n_views: int, trials: int, pairs: str, compare_random: bool) -> None:
    """Refuse a plan whose prediction would exceed :data:`MAX_PLAN_VIEWS` or
    :data:`MAX_MC_PAIR_SOLVES`, naming the options to change.

    Raises
    ------
    InvalidArgumentError
        Too many views, or too many Monte Carlo pair solves (the message gives the largest
        ``trials`` that fits, and the consecutive pairing's count).
    """
    if n_views > MAX_PLAN_VIEWS:
        raise InvalidArgumentError(
            f"--views: at most {MAX_PLAN_VIEWS} views per plan, got {n_views} (Tsai's bound "
            f"alone would solve {n_views * (n_views - 1) // 2} view pairs)"
        )
    cost = mc_pair_solves(n_views, trials, pairs, compare_random)
    if cost > MAX_MC_PAIR_SOLVES:
        per_trial = mc_pair_solves(n_views, 1, pairs, compare_random)
        fits = MAX_MC_PAIR_SOLVES // per_trial
        consecutive = mc_pair_solves(n_views, trials, "consecutive", compare_random)
        hint = f"--trials {fits} or fewer" if fits else "--trials 0"
        raise InvalidArgumentError(
            f"--trials {trials} with {n_views} views and --pairs {pairs}: the Monte Carlo would "
            f"solve {cost} motion pairs, more than the limit {MAX_MC_PAIR_SOLVES}; use {hint}, "
            f"or --pairs consecutive ({consecutive} pairs)"
        )
