"""Batch solves of many view subsets: equal to single solves, validated, vectorised."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
from solver_cases import make_case

import handeye
from handeye import InvalidArgumentError
from handeye.solvers import CLOSED_FORMS, solve_batch


def _single(method, case, s):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", handeye.HandEyeWarning)
        try:
            return handeye.calibrate(
                case.T_base_flange[s], case.T_cam_target[s], case.setup, method
            ).X
        except handeye.DegenerateMotionError:
            return np.full((4, 4), np.nan)


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
@pytest.mark.parametrize("k", [3, 5, 11])
@pytest.mark.parametrize("method", CLOSED_FORMS)
def test_batch_equals_single_solves_bit_for_bit(method, k, setup):
    """Every row of a batch solve is bitwise the X of calibrate() on that subset alone."""
    case = make_case(3, setup, n=14, cam_noise=(1e-3, 1e-3))
    rng = np.random.default_rng(k)
    subsets = np.array([rng.choice(14, k, replace=False) for _ in range(25)])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", handeye.HandEyeWarning)
        out = solve_batch(method, case.T_base_flange, case.T_cam_target, subsets, setup)
    for h, s in enumerate(subsets):
        assert np.array_equal(out.X[h], _single(method, case, s), equal_nan=True), h
    assert out.solvable.all()


def test_batch_marks_degenerate_subsets():
    """A subset whose hand motions share one axis comes back NaN and unsolvable."""
    case = make_case(5, n=6)
    F = case.T_base_flange.copy()
    ang = np.radians([0.0, 20.0, 45.0])
    R = np.stack([[[1, 0, 0], [0, np.cos(a), -np.sin(a)], [0, np.sin(a), np.cos(a)]] for a in ang])
    F[:3, :3, :3] = R
    C = np.linalg.inv(case.X) @ np.linalg.inv(F) @ case.Y
    out = solve_batch("park", F, C, [[0, 1, 2], [0, 3, 4]])
    assert out.solvable.tolist() == [False, True]
    assert np.isnan(out.X[0]).all() and np.isfinite(out.X[1]).all()


def test_batch_recovers_x_exactly():
    """On exact data every subset of a batch gives the true X."""
    case = make_case(8, n=10)
    rng = np.random.default_rng(0)
    subsets = np.array([rng.choice(10, 4, replace=False) for _ in range(50)])
    out = solve_batch("park", case.T_base_flange, case.T_cam_target, subsets)
    assert np.allclose(out.X, case.X, atol=1e-9)


@pytest.mark.parametrize(
    ("subsets", "match"),
    [
        ([[0, 1]], "at least 3 views"),
        ([[0, 1, 1]], r"subsets\[0\]: repeats a view"),
        ([[0, 1, 99]], r"indices must lie in \[0, 9\]"),
        ([[0.0, 1.0, 2.0]], "integer array of shape"),
    ],
)
def test_batch_rejects_bad_subsets(subsets, match):
    """Malformed subsets raise InvalidArgumentError naming the problem."""
    case = make_case(1, n=10)
    with pytest.raises(InvalidArgumentError, match=match):
        solve_batch("park", case.T_base_flange, case.T_cam_target, subsets)
