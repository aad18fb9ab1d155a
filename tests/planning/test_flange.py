"""Flange poses from planned camera poses reproduce the camera poses through X, both setups."""

from __future__ import annotations

import numpy as np
import pytest

from handeye import calibrate
from handeye.errors import InvalidArgumentError, InvalidPoseError
from handeye.geometry.se3 import exp_se3, invert
from handeye.planning import camera_poses_from_flange, flange_poses_from_camera, plan_star
from handeye.simulation import NoiseModel, default_ground_truth, simulate_capture

EXACT = 1e-9


def _random_pose(rng):
    return exp_se3(np.concatenate([rng.normal(0, 1.0, 3), rng.normal(0, 0.5, 3)]))


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_flange_poses_reproduce_the_camera_poses(setup, rng):
    """Composing the flange poses with X and Y gives back the planned camera poses exactly."""
    T = plan_star(19, 0.06, 0.38, 6)
    X, Y = _random_pose(rng), _random_pose(rng)
    F = flange_poses_from_camera(T, X, Y, setup)
    if setup == "eye_in_hand":
        # T_target_cam = T_target_base @ T_base_flange @ T_flange_cam
        T_back = invert(Y) @ F @ X
    else:
        # T_target_cam = T_target_flange @ T_flange_base @ T_base_cam
        T_back = invert(Y) @ invert(F) @ X
    np.testing.assert_allclose(T_back, T, atol=EXACT)
    np.testing.assert_allclose(camera_poses_from_flange(F, X, Y, setup), T, atol=EXACT)


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_flange_poses_match_the_simulator(setup, rng):
    """The planner's flange poses are the simulator's true flange poses for the same X, Y."""
    T = plan_star(10, 0.08, 0.4, 3)
    X, Y = default_ground_truth(setup)
    cap = simulate_capture(T, rng, setup, NoiseModel(0, 0, 0, 0), X, Y)
    np.testing.assert_allclose(
        flange_poses_from_camera(T, X, Y, setup), cap.T_base_flange_true, atol=EXACT
    )


@pytest.mark.parametrize("setup", ["eye_in_hand", "eye_to_hand"])
def test_calibrating_the_exact_plan_recovers_x(setup, rng):
    """Driving the robot to the plan and observing the board exactly lets calibrate recover X."""
    T = plan_star(7, 0.08, 0.35, 3)
    X, Y = _random_pose(rng), _random_pose(rng)
    F = flange_poses_from_camera(T, X, Y, setup)
    res = calibrate(F, invert(T), setup, "park")
    np.testing.assert_allclose(res.X, X, atol=1e-8)


def test_bad_input_is_rejected():
    """A malformed X raises InvalidPoseError, an unknown setup InvalidArgumentError, naming it."""
    T = plan_star(5, 0.06, 0.38, 2)
    with pytest.raises(InvalidPoseError, match=r"X: expected shape \(4, 4\), got \(3, 3\)"):
        flange_poses_from_camera(T, np.eye(3), np.eye(4))
    with pytest.raises(InvalidArgumentError, match="setup: expected one of"):
        flange_poses_from_camera(T, np.eye(4), np.eye(4), "eye_on_hand")
