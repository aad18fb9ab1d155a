"""Malformed arguments raise InvalidArgumentError (a HandEyeError and a ValueError) whose message
names the argument; the message is part of the contract."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from handeye.errors import HandEyeError, InvalidArgumentError
from handeye.experiments.common import make_noise
from handeye.kinematics import get_robot, solve_ik
from handeye.pipeline.selection import choose
from handeye.planning.baseline import random_baseline
from handeye.planning.predict import predict_monte_carlo
from handeye.planning.reach import reachable_star_plan, shift_plan
from handeye.planning.star import plan_star
from handeye.simulation import default_ground_truth
from handeye.simulation.camera import CameraModel, SimBoard

UR5E = get_robot("ur5e")


def _robot(**changes):
    return dataclasses.replace(UR5E, **changes)


CASES = {
    "baseline n": (
        lambda: random_baseline(0, np.random.default_rng(0)),
        r"n: expected a positive",
    ),
    "baseline distance": (
        lambda: random_baseline(3, np.random.default_rng(0), -1.0),
        r"distance: expected a positive number in metres",
    ),
    "baseline spread": (
        lambda: random_baseline(3, np.random.default_rng(0), distance_spread=1.5),
        r"distance_spread: expected a value in \[0, 1\)",
    ),
    "monte carlo trials": (
        lambda: predict_monte_carlo(plan_star(5, 0.06, 0.38), np.random.default_rng(0), 0),
        r"n_trials: expected a positive integer, got 0",
    ),
    "shift centre": (
        lambda: shift_plan(plan_star(5, 0.06, 0.38), [0.1]),
        r"centre_m: expected 2 finite numbers",
    ),
    "reach shrink": (
        lambda: reachable_star_plan(
            "ur5e", 5, 0.06, 0.38, *default_ground_truth("eye_in_hand"), shrink=1.5
        ),
        r"shrink: expected a factor in \(0, 1\)",
    ),
    "reach min_radius": (
        lambda: reachable_star_plan(
            "ur5e", 5, 0.06, 0.38, *default_ground_truth("eye_in_hand"), min_radius=1.0
        ),
        r"min_radius: expected 0 < min_radius <= radius",
    ),
    "select": (lambda: choose({}, "nope", False, False), r"select: unknown method 'nope'"),
    "ik tolerance": (
        lambda: solve_ik("ur5e", np.eye(4), position_tol=-1.0),
        r"position_tol: expected a positive finite number",
    ),
    "ik starts": (
        lambda: solve_ik("ur5e", np.eye(4), n_random_starts=-2),
        r"n_random_starts: expected an integer >= 0",
    ),
    "robot shape": (lambda: _robot(d=np.zeros(5)), r"d: expected shape \(6,\), got \(5,\)"),
    "robot finite": (lambda: _robot(d=np.full(6, np.nan)), r"d: contains non-finite values"),
    "robot convention": (lambda: _robot(convention="dh"), r"convention: expected one of"),
    "robot ik method": (lambda: _robot(ik_method="fast"), r"ik_method: expected one of"),
    "robot links": (lambda: _robot(a=np.zeros((2, 3))), r"a: expected a 1-D array"),
    "robot flange": (
        lambda: _robot(T_last_flange=np.diag([1.0, 1.0, -1.0, 1.0])),
        r"T_last_flange: not a rigid transform",
    ),
    "robot limits": (
        lambda: _robot(joint_lower=UR5E.joint_upper, joint_upper=UR5E.joint_lower),
        r"joint_lower\[0\] = .* is not below joint_upper\[0\]",
    ),
    "robot ur geometry": (
        lambda: _robot(name="bent", alpha=np.zeros(6)),
        r"bent: ik_method 'ur_analytic' needs the Universal Robots geometry",
    ),
    "ik joints": (
        lambda: solve_ik(
            _robot(
                name="snake",
                ik_method="numeric",
                **{k: np.zeros(17) for k in ("a", "alpha", "d")},
                joint_lower=np.full(17, -1.0),
                joint_upper=np.full(17, 1.0),
                theta_offset=None,
            ),
            np.eye(4),
        ),
        r"deterministic IK starts support up to 16 joints",
    ),
    "robot name": (lambda: get_robot("r2d2"), r"unknown robot 'r2d2'; known robots: "),
    "noise model": (lambda: make_noise("cauchy"), r"noise: unknown model 'cauchy'"),
    "camera size": (lambda: CameraModel(width_px=0), r"CameraModel: image size must be positive"),
    "camera focal": (lambda: CameraModel(fx_px=-1.0), r"CameraModel: focal lengths must be"),
    "camera dist": (lambda: CameraModel(dist=(0.0,)), r"CameraModel.dist: expected 5 finite"),
    "board": (lambda: SimBoard(rows=1), r"SimBoard: expected rows, cols >= 2"),
}


@pytest.mark.parametrize("case", list(CASES))
def test_invalid_argument(case: str) -> None:
    """Each malformed argument raises InvalidArgumentError naming it."""
    call, match = CASES[case]
    with pytest.raises(InvalidArgumentError, match=match) as info:
        call()
    assert isinstance(info.value, HandEyeError) and isinstance(info.value, ValueError)
