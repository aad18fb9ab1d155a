"""After each view: the predicted uncertainty of X and the next suggested views.

With 3 views or more, :func:`handeye.planning.next_best_views` proposes the next ``k`` views
(greedy on the design criterion, each after the ones before) from X and Y by Park's closed form
on the views so far; the predicted covariance of X is that of the summed Fisher information of
the views so far under the design's noise model (:func:`handeye.planning.optimal.pool_information`,
:func:`handeye.planning.design.x_covariance`), with the 95 % bounds of the rotation and
translation error norms (:func:`handeye.stats.norm_quantile`). With 1 or 2 views (or views that
do not determine X yet) the covariance is not determined; the suggestions are the rest of a
3-view optimal design (:func:`handeye.planning.plan_optimal`) made after the first view from a
guess of X (``PlanOptions.X_guess``, default the planner's) and the Y the first view then implies.

Frames and units: the views' ``T_cam_target`` are in the target description's frame (as PnP on
its object points gives them), converted to the planner's board frame by the board model's
``T_target_board``; ``T_base_flange`` in the robot base; metres, radians; sigmas and bounds in
degrees and millimetres as named.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DegenerateMotionError, HandEyeWarning, InvalidArgumentError
from handeye.geometry.se3 import invert
from handeye.kinematics import Robot
from handeye.planning.candidates import PoseRange
from handeye.planning.optimal import DesignNoise
from handeye.setup import Setup

__all__ = ["Goal", "Guidance", "PlanOptions", "guidance"]


@dataclass(frozen=True)
class Goal:
    """The user's target: X's predicted 95 % bounds of the rotation error (degrees) and the
    translation error (millimetres) at most these."""

    rot_deg_95: float = 0.1
    trans_mm_95: float = 1.0

    def __post_init__(self) -> None:
        for name in ("rot_deg_95", "trans_mm_95"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InvalidArgumentError(f"goal {name}: expected a number > 0, got {v}")


@dataclass(frozen=True)
class PlanOptions:
    """How the suggestions are planned (as ``handeye plan --next``'s options).

    Attributes
    ----------
    robot : str or Robot
        The robot model (``"ur5e"``, ``"panda"``, or a URDF arm from
        :func:`handeye.kinematics.load_urdf`).
    k : int
        Suggestions shown.
    pool : int
        Candidate poses drawn.
    criterion : {"A", "D", "E"}
    noise : DesignNoise
    poses : PoseRange
    seed : int
    X_guess : ndarray, shape (4, 4) or None
        A rough X (metres) for the first suggestions; default the planner's
        (:func:`handeye.planning.default_plan_ground_truth`).
    """

    robot: Robot | str = "ur5e"
    k: int = 3
    pool: int = 300
    criterion: str = "A"
    noise: DesignNoise = field(default_factory=DesignNoise)
    poses: PoseRange = field(default_factory=PoseRange)
    seed: int = 0
    X_guess: NDArray[np.float64] | None = None


@dataclass(frozen=True, eq=False)
class Guidance:
    """The prediction after the views so far and the suggestions, best first.

    Attributes
    ----------
    n_views : int
    determined : bool
        Whether the views so far determine X (the sigmas and bounds are finite).
    sigma_rot_deg, sigma_trans_mm : ndarray, shape (3,)
        Predicted standard deviations of X per axis with the views so far (inf: not determined).
    rot_deg_95, trans_mm_95 : float
        Predicted 95 % bounds of the rotation and translation error norms.
    met : bool
        Both bounds within the goal.
    q : ndarray, shape (k, n_joints)
        Suggested joint targets, radians.
    T_base_flange : ndarray, shape (k, 4, 4)
        Their flange poses in the base, metres.
    after_rot_deg_95, after_trans_mm_95 : ndarray, shape (k,)
        The predicted bounds after each suggestion is added (nan before X is determined).
    X, Y : ndarray, shape (4, 4)
        The X and Y (planner's board frame) the prediction assumes.
    note : str
        What the suggestions are (one line).
    starter : Guidance or None
        The whole starting design these suggestions come from (pass it back as ``starter``).
    """

    n_views: int
    determined: bool
    sigma_rot_deg: NDArray[np.float64]
    sigma_trans_mm: NDArray[np.float64]
    rot_deg_95: float
    trans_mm_95: float
    met: bool
    q: NDArray[np.float64]
    T_base_flange: NDArray[np.float64]
    after_rot_deg_95: NDArray[np.float64]
    after_trans_mm_95: NDArray[np.float64]
    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    note: str
    starter: Guidance | None = None


def _bounds(info: NDArray) -> tuple[NDArray, NDArray, float, float]:
    """Sigmas (deg, mm per axis) and 95 % norm bounds (deg, mm) from summed information."""
    from handeye.calibration.uncertainty import bounds_95
    from handeye.planning.design import x_covariance
    from handeye.planning.optimal import x_sigmas

    cov = x_covariance(info)
    if not np.all(np.isfinite(cov)):
        inf3 = np.full(3, np.inf)
        return inf3, inf3, np.inf, np.inf
    rot, trans = x_sigmas(cov)
    return rot, trans, *bounds_95(cov)


def guidance(
    T_base_flange: NDArray,
    T_cam_target: NDArray,
    *,
    setup: Setup,
    target,
    camera,
    goal: Goal,
    options: PlanOptions,
    q_now: NDArray | None = None,
    starter: Guidance | None = None,
) -> Guidance:
    """The prediction and suggestions after the views so far (module docstring).

    Parameters
    ----------
    T_base_flange : ndarray, shape (N, 4, 4)
        The views' reported flange poses, robot base, metres (N >= 1).
    T_cam_target : ndarray, shape (N, 4, 4)
        Their board poses in the camera (target description's frame), metres.
    setup : Setup
    target : target description (:mod:`handeye.vision.targets`)
    camera : CameraModel
        The planner's camera (:func:`handeye.planning.next_view.camera_model_from_dict`).
    goal : Goal
    options : PlanOptions
    q_now : ndarray, optional
        The arm's joint angles now (radians): the suggestions' IK solutions are taken nearest.
    starter : Guidance, optional
        The starting design made after the first view, reused while X is not determined.
    """
    if len(T_base_flange) >= 3:
        try:
            return _next_views(T_base_flange, T_cam_target, setup, target, camera, goal,
                               options, q_now)  # fmt: skip
        except DegenerateMotionError:
            pass
    if starter is None:
        starter = _starter(T_base_flange, T_cam_target, setup, target, camera, options, q_now)
    return _rest_of_starter(starter, len(T_base_flange))


def _next_views(F, C, setup, target, camera, goal, o: PlanOptions, q_now) -> Guidance:
    from handeye.planning.next_view import next_best_views
    from handeye.planning.optimal import board_model, pool_information

    with warnings.catch_warnings():
        # Its closed form's soft warnings (few views, ...): the capture shows the view count
        # itself, and the calibration reports its own.
        warnings.simplefilter("ignore", HandEyeWarning)
        nv = next_best_views(
            F, C, o.k, setup=setup, robot=o.robot, target=target, camera=camera,
            criterion=o.criterion, pool_size=o.pool, poses=o.poses, noise=o.noise,
            q_home=q_now, rng=o.seed + len(F),
        )  # fmt: skip
    board = board_model(target)
    info0 = pool_information(F, nv.X, nv.Y, board, camera, setup, o.noise).sum(axis=0)
    info = pool_information(nv.T_base_flange, nv.X, nv.Y, board, camera, setup, o.noise)
    rot, trans, rot95, trans95 = _bounds(info0)
    after = [_bounds(info0 + info[: i + 1].sum(axis=0))[2:] for i in range(len(info))]
    a_rot, a_trans = (np.array(v, float) for v in zip(*after, strict=True))
    return Guidance(
        len(F), bool(np.isfinite(rot95)), rot, trans, rot95, trans95,
        rot95 <= goal.rot_deg_95 and trans95 <= goal.trans_mm_95,
        nv.q, nv.T_base_flange, a_rot, a_trans, nv.X, nv.Y,
        f"next-best views for {nv.pool.robot} ({nv.pool.describe()})",
    )  # fmt: skip


def _starter(F, C, setup, target, camera, o: PlanOptions, q_now) -> Guidance:
    """A 3-view optimal design from the guessed X and the Y the first view implies."""
    from handeye.planning.optimal import board_model, plan_optimal
    from handeye.planning.star_plan import default_plan_ground_truth

    X = default_plan_ground_truth(setup)[0] if o.X_guess is None else o.X_guess
    C_plan = C[0] @ invert(board_model(target).T_target_board)
    Y = F[0] @ X @ C_plan if setup == Setup.EYE_IN_HAND else invert(F[0]) @ X @ C_plan
    plan = plan_optimal(
        3, o.robot, setup, target, camera, X, Y, o.criterion, pool_size=o.pool,
        poses=o.poses, noise=o.noise, q_home=q_now, rng=o.seed,
    )  # fmt: skip
    inf3, nan3 = np.full(3, np.inf), np.full(3, np.nan)
    return Guidance(
        0, False, inf3, inf3, np.inf, np.inf, False, plan.q, plan.T_base_flange, nan3, nan3,
        X, Y, "a starting design of 3 views (X is not determined before 3 views)",
    )  # fmt: skip


def _rest_of_starter(g: Guidance, n: int) -> Guidance:
    """The starter's views not taken yet (the first view was the user's own)."""
    import dataclasses

    skip = min(max(n - 1, 0), len(g.q) - 1)
    return dataclasses.replace(
        g, n_views=n, starter=g, q=g.q[skip:], T_base_flange=g.T_base_flange[skip:],
        after_rot_deg_95=g.after_rot_deg_95[skip:], after_trans_mm_95=g.after_trans_mm_95[skip:],
    )  # fmt: skip
