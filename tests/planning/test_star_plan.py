"""A star plan end to end: the default ground truth, the plan with and without a robot, and the
errors predicted for it."""

from __future__ import annotations

import numpy as np
import pytest

from handeye.errors import InvalidArgumentError
from handeye.planning import (
    default_step,
    flange_poses_from_camera,
    plan_star,
    predict_monte_carlo,
    random_baseline,
    reachable_star_plan,
    tsai_bound,
)
from handeye.planning.star_plan import default_plan_ground_truth, predict_plan, star_plan
from handeye.simulation import NoiseModel, default_ground_truth

EXACT = 1e-12


def test_default_ground_truth_eye_in_hand_puts_the_board_half_a_metre_along_base_x():
    """Eye-in-hand: the simulator's X, and the board axis-aligned at (0.5, 0, 0) m in the base."""
    X, Y = default_plan_ground_truth("eye_in_hand")
    np.testing.assert_array_equal(X, default_ground_truth("eye_in_hand")[0])
    expected = np.eye(4)
    expected[0, 3] = 0.5
    np.testing.assert_array_equal(Y, expected)


def test_default_ground_truth_eye_to_hand_is_the_simulators():
    """Eye-to-hand: the simulator's (X, Y) unchanged."""
    for got, want in zip(
        default_plan_ground_truth("eye_to_hand"), default_ground_truth("eye_to_hand"), strict=True
    ):
        np.testing.assert_array_equal(got, want)


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_star_plan_without_robot_is_the_star_and_its_flange_poses(setup):
    """Without a robot: plan_star at the default step, flange poses from (X, Y), centre zero."""
    X, Y = default_plan_ground_truth(setup)
    plan = star_plan(19, 0.06, 0.38, X, Y, setup=setup)
    T = plan_star(19, 0.06, 0.38, default_step(19, 0.06, 0.38))
    np.testing.assert_array_equal(plan.T_target_cam, T)
    np.testing.assert_allclose(
        plan.T_base_flange, flange_poses_from_camera(T, X, Y, setup), atol=EXACT
    )
    assert plan.q is None and plan.reach is None and plan.reachable
    assert plan.radius == 0.06 and plan.step == default_step(19, 0.06, 0.38)
    np.testing.assert_array_equal(plan.centre_m, np.zeros(2))


def test_star_plan_with_robot_is_the_reachability_search():
    """With a robot, the plan is reachable_star_plan's, its joint angles included."""
    X, Y = default_plan_ground_truth("eye_in_hand")
    plan = star_plan(9, 0.06, 0.38, X, Y, robot="ur5e")
    rp = reachable_star_plan("ur5e", 9, 0.06, 0.38, X, Y)
    np.testing.assert_array_equal(plan.T_base_flange, rp.T_base_flange)
    np.testing.assert_array_equal(plan.q, rp.q)
    assert plan.reachable == rp.reachable and plan.step == rp.step


def test_predict_plan_without_trials_is_the_tsai_bound():
    """trials=0 gives Tsai's bound only."""
    X, Y = default_plan_ground_truth("eye_in_hand")
    T = plan_star(9, 0.06, 0.38, 4)
    pred = predict_plan(T, NoiseModel(), X, Y)
    assert pred.bound.rot_sigma_rad == tsai_bound(T, NoiseModel(), X).rot_sigma_rad
    assert pred.monte_carlo is None and pred.random_monte_carlo is None


def test_predict_plan_with_trials_needs_an_rng():
    """trials > 0 without a Generator is an argument error, not an AttributeError mid-run."""
    X, Y = default_plan_ground_truth("eye_in_hand")
    T = plan_star(9, 0.06, 0.38, 4)
    with pytest.raises(
        InvalidArgumentError, match=r"rng: trials = 5 needs a numpy.random.Generator"
    ):
        predict_plan(T, NoiseModel(), X, Y, trials=5)


def test_predict_plan_draws_the_plan_then_the_random_baseline_from_one_generator():
    """The Monte Carlo runs and the random baseline come from rng in that order."""
    X, Y = default_plan_ground_truth("eye_in_hand")
    T = plan_star(9, 0.06, 0.38, 4)
    noise = NoiseModel()
    pred = predict_plan(
        T, noise, X, Y, trials=5, rng=np.random.default_rng(3), compare_random=True
    )
    rng = np.random.default_rng(3)
    mc = predict_monte_carlo(T, rng, 5, noise=noise, X=X, Y=Y)
    R = random_baseline(9, rng, 0.38)
    mr = predict_monte_carlo(R, rng, 5, noise=noise, X=X, Y=Y)
    assert pred.monte_carlo.rot_median_rad == mc.rot_median_rad
    assert pred.random_monte_carlo.trans_p95_m == mr.trans_p95_m
    assert pred.random_bound.rot_sigma_rad == tsai_bound(R, noise, X).rot_sigma_rad
