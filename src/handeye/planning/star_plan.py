"""A star capture plan for a stated ground truth, end to end: camera poses, flange poses (adapted
to a robot's reach when one is given) and the errors predicted for them.

This is what ``handeye plan`` computes; the command line only parses, prints and writes.
Frames and units: ``T_target_cam`` camera poses in the board frame, ``T_base_flange`` flange
poses in the robot base, metres; X is ``T_flange_cam`` (eye-in-hand) or ``T_base_cam``
(eye-to-hand), Y is ``T_base_target`` or ``T_flange_target``; joint angles in radians.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import partial

import numpy as np
from numpy.typing import NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import make_transform
from handeye.kinematics import Robot
from handeye.planning.baseline import random_baseline
from handeye.planning.flange import flange_poses_from_camera
from handeye.planning.predict import (
    MonteCarloPrediction,
    TsaiBound,
    predict_monte_carlo,
    tsai_bound,
)
from handeye.planning.reach import ReachablePlan, reachable_star_plan
from handeye.planning.star import default_step, plan_star
from handeye.setup import Setup
from handeye.simulation import NoiseModel, default_ground_truth


def default_plan_ground_truth(
    setup: Setup | str,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The (X, Y) a plan assumes when the user gives neither, metres.

    Eye-in-hand: X is the simulator's camera on the flange
    (:func:`handeye.simulation.default_ground_truth`) and Y = ``T_base_target`` puts the board in
    the base's xy plane, its axes parallel to the base's, its origin 0.5 m along the base's x axis,
    so the camera looks down on it. Eye-to-hand: the simulator's X = ``T_base_cam`` and
    Y = ``T_flange_target``.
    """
    X, Y = default_ground_truth(setup)
    if setup == "eye_in_hand":
        Y = make_transform(np.eye(3), [0.5, 0.0, 0.0])
    return X, Y


@dataclass(frozen=True, eq=False)
class StarPlanResult:
    """A star plan as :func:`star_plan` made it.

    Attributes
    ----------
    T_target_cam : ndarray, shape (N, 4, 4)
        Camera poses in the board frame, metres, in visiting order.
    T_base_flange : ndarray, shape (N, 4, 4)
        The flange poses that put the camera (eye-in-hand) or the board (eye-to-hand) there.
    q : ndarray, shape (N, n), or None
        Joint angles in radians (NaN rows where unreachable); None without a robot.
    radius : float
        Circumradius of the star actually planned, metres (smaller than asked if shrunk).
    step : int
        Star step (views visited as {N/step}).
    centre_m : ndarray, shape (2,)
        Point of the board plane the optical axes meet at, metres in the board frame.
    reach : ReachablePlan or None
        The reachability search, when a robot was given.
    """

    T_target_cam: NDArray[np.float64]
    T_base_flange: NDArray[np.float64]
    q: NDArray[np.float64] | None
    radius: float
    step: int
    centre_m: NDArray[np.float64]
    reach: ReachablePlan | None

    @property
    def reachable(self) -> bool:
        """True without a robot, else whether the robot reaches every view."""
        return self.reach is None or bool(self.reach.reachable)


def star_plan(
    n: int,
    radius: float,
    distance: float,
    X: NDArray,
    Y: NDArray,
    *,
    setup: Setup | str = Setup.EYE_IN_HAND,
    step: int | None = None,
    robot: Robot | str | None = None,
    adapt: bool = True,
    min_radius: float | None = None,
    shrink: float = 0.8,
    centre_search_m: float = 0.0,
) -> StarPlanResult:
    """The star plan {n/step} of circumradius ``radius`` at height ``distance`` over the board,
    with its flange poses for the ground truth (X, Y); with a robot, adapted until reachable.

    Parameters
    ----------
    n : int
        Number of views.
    radius, distance : float
        Circumradius of the star and height of its plane above the board centre, metres.
    X, Y : array_like, shape (4, 4)
        Hand-eye transform and board pose of ``setup`` (see the module docstring), metres.
    setup : {"eye_in_hand", "eye_to_hand"}
    step : int, optional
        Star step; default :func:`handeye.planning.default_step` (or the reachability search's).
    robot : Robot or str, optional
        With a robot, :func:`handeye.planning.reachable_star_plan` decides reachability and,
        if ``adapt``, moves the centre (within ``centre_search_m`` metres) and shrinks the radius
        (by ``shrink``, down to ``min_radius``) until every view is reachable.

    Returns
    -------
    StarPlanResult
    """
    if robot is not None:
        rp = reachable_star_plan(
            robot, n, radius, distance, X, Y, step=step, setup=setup, adapt=adapt,
            min_radius=min_radius, shrink=shrink, centre_search_m=centre_search_m,
        )  # fmt: skip
        return StarPlanResult(
            rp.T_target_cam, rp.T_base_flange, rp.q, rp.radius, rp.step, rp.centre_m, rp
        )
    step = default_step(n, radius, distance) if step is None else step
    T = plan_star(n, radius, distance, step)
    F = flange_poses_from_camera(T, X, Y, setup)
    return StarPlanResult(T, F, None, radius, step, np.zeros(2), None)


@dataclass(frozen=True, eq=False)
class PlanPrediction:
    """Errors predicted for a plan by :func:`predict_plan`.

    Attributes
    ----------
    bound : TsaiBound
        Tsai's first-order bound (eq. 5-6) for the plan.
    monte_carlo : MonteCarloPrediction or None
        Simulated calibrations of the plan; None when no trials were asked for.
    random_monte_carlo : MonteCarloPrediction or None
        The same for a random baseline of as many views, when asked for.
    random_bound : TsaiBound or None
        Tsai's bound for that random baseline.
    """

    bound: TsaiBound
    monte_carlo: MonteCarloPrediction | None = None
    random_monte_carlo: MonteCarloPrediction | None = None
    random_bound: TsaiBound | None = None


def predict_plan(
    T_target_cam: NDArray,
    noise: NoiseModel,
    X: NDArray,
    Y: NDArray,
    *,
    setup: Setup | str = Setup.EYE_IN_HAND,
    trials: int = 0,
    rng: np.random.Generator | None = None,
    method: str = "tsai",
    pairs: str = "all",
    compare_random: bool = False,
    distance: float = 0.38,
) -> PlanPrediction:
    """Tsai's bound for the camera poses ``T_target_cam`` (board frame, metres) and, with
    ``trials`` > 0, a Monte Carlo prediction under ``noise`` drawn from ``rng``.

    With ``compare_random``, a random baseline of as many views at ``distance`` metres is drawn
    from the same ``rng`` after the plan's trials and predicted the same way. X and Y as in
    :func:`star_plan`; ``method`` and ``pairs`` as in :func:`handeye.planning.predict_monte_carlo`.
    """
    bound = tsai_bound(T_target_cam, noise, X)
    if not trials:
        return PlanPrediction(bound)
    if rng is None:
        raise InvalidArgumentError(
            f"rng: trials = {trials} needs a numpy.random.Generator, got None"
        )
    monte_carlo = partial(
        predict_monte_carlo,
        rng=rng,
        n_trials=trials,
        setup=setup,
        noise=noise,
        method=method,
        pairs=pairs,
        X=X,
        Y=Y,
    )
    mc = monte_carlo(T_target_cam)
    if not compare_random:
        return PlanPrediction(bound, mc)
    R = random_baseline(len(T_target_cam), rng, distance)
    mr = monte_carlo(R)
    return PlanPrediction(bound, mc, mr, tsai_bound(R, noise, X))
