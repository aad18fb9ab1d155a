"""Next-best views: from the views captured so far, the poses that most reduce the predicted
uncertainty of X, one at a time, with the predicted standard deviations after each.

The views captured so far give X and Y by a closed form (Park), unless guesses are given, and
their information under the maximum-likelihood model (:func:`handeye.refine.view_information`,
at the reported flange poses); candidates are drawn as for :func:`handeye.planning.plan_optimal`
(visible, clear, reachable) about that Y, and each proposal is the candidate that lowers the
criterion of the summed information most (greedy, so proposal 1 is the best single next view,
proposal 2 the best after it, ...).

Frames and units: the views' ``T_cam_target`` are board poses in the camera in the target
description's own frame (as a data set stores them), converted here to the planner's board frame
(origin at the board centre, z towards the camera) by the board model's ``T_target_board``; the
proposals' ``T_target_cam`` are in the planner's frame, ``T_base_flange`` in the robot base,
metres; joint angles in radians.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.calibration import calibrate
from handeye.errors import InvalidArgumentError
from handeye.geometry.checks import check_pose_pairs, check_transform, check_transforms
from handeye.geometry.se3 import invert
from handeye.kinematics import Robot, get_robot
from handeye.planning.candidates import (
    BoardModel,
    CandidatePool,
    Clearance,
    PoseRange,
    candidate_pool,
)
from handeye.planning.design import criterion as design_criterion
from handeye.planning.design import greedy_exchange, x_covariance
from handeye.planning.optimal import DesignNoise, board_model, pool_information, x_sigmas
from handeye.setup import Setup
from handeye.simulation.camera import CameraModel, SimBoard

__all__ = ["NextViews", "camera_model_from_dict", "next_best_views"]


@dataclass(frozen=True, eq=False)
class NextViews:
    """Proposals of :func:`next_best_views`, best first.

    Attributes
    ----------
    T_target_cam : ndarray, shape (k, 4, 4)
        Proposed camera poses in the planner's board frame, metres.
    T_base_flange : ndarray, shape (k, 4, 4)
        Their flange poses in the robot base, metres.
    q : ndarray, shape (k, n_joints)
        Joint angles, radians.
    sigma_rot_deg, sigma_trans_mm : ndarray, shape (k + 1, 3)
        Predicted standard deviations of X per axis with the views so far (row 0) and after
        each proposal (row i: the first i proposals added), degrees and millimetres.
    criterion_values : ndarray, shape (k + 1,)
        The criterion at each of those steps.
    criterion : str
    X, Y : ndarray, shape (4, 4)
        The X and Y the proposals assume (the closed form on the views so far, or the guesses).
    pool : CandidatePool
    """

    T_target_cam: NDArray[np.float64]
    T_base_flange: NDArray[np.float64]
    q: NDArray[np.float64]
    sigma_rot_deg: NDArray[np.float64]
    sigma_trans_mm: NDArray[np.float64]
    criterion_values: NDArray[np.float64]
    criterion: str
    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    pool: CandidatePool

    def describe(self) -> list[str]:
        """One line per step: the predicted std of X (deg, mm per axis) and the criterion."""
        out = []
        for i in range(len(self.criterion_values)):
            r = " / ".join(f"{v:.4f}" for v in self.sigma_rot_deg[i])
            t = " / ".join(f"{v:.3f}" for v in self.sigma_trans_mm[i])
            head = "views so far" if i == 0 else f"+ proposal {i}"
            out.append(
                f"{head:<14} std of X: rotation {r} deg, translation {t} mm "
                f"(criterion {self.criterion} {self.criterion_values[i]:.4g})"
            )
        return out


def camera_model_from_dict(camera: dict) -> CameraModel:
    """The planner's camera from a data set's camera dictionary (``K``, ``dist``,
    ``image_size``; see :class:`handeye.io.Dataset`).

    Raises
    ------
    InvalidArgumentError
        No image size (the visibility test needs it), or distortion terms beyond OpenCV's first
        five that are not zero (the planner's camera model has five).
    """
    size = camera.get("image_size")
    if size is None:
        raise InvalidArgumentError(
            "camera: the data set gives no image_size; the planner needs it to keep the board "
            "in view (add image_size: [width, height] to the camera)"
        )
    K = np.asarray(camera["K"], float)
    d = np.zeros(5)
    dist = np.asarray(camera.get("dist", np.zeros(5)), float).ravel()
    if dist.size > 5 and np.any(dist[5:] != 0):
        raise InvalidArgumentError(
            f"camera: {dist.size} distortion coefficients; the planner models k1, k2, p1, p2, k3"
        )
    d[: min(5, dist.size)] = dist[:5]
    return CameraModel(
        int(size[0]),
        int(size[1]),
        K[0, 0],
        K[1, 1],
        K[0, 2],
        K[1, 2],
        (float(d[0]), float(d[1]), float(d[2]), float(d[3]), float(d[4])),
    )


def next_best_views(
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    k: int = 5,
    *,
    setup: Setup | str = Setup.EYE_IN_HAND,
    robot: Robot | str = "ur5e",
    target: BoardModel | SimBoard | object | None = None,
    camera: CameraModel | None = None,
    X_guess: ArrayLike | None = None,
    Y_guess: ArrayLike | None = None,
    criterion: str = "A",
    pool_size: int = 300,
    poses: PoseRange | None = None,
    clearance: Clearance | None = None,
    noise: DesignNoise | None = None,
    q_home: ArrayLike | None = None,
    rng: np.random.Generator | int = 0,
    progress: Callable[[str, int, int], None] | None = None,
) -> NextViews:
    """The ``k`` next capture poses that most reduce the predicted uncertainty of X.

    Parameters
    ----------
    T_base_flange : array_like, shape (N, 4, 4)
        Reported flange poses of the views captured so far, robot base, metres.
    T_cam_target : array_like, shape (N, 4, 4)
        Their board poses in the camera, in the target description's frame, metres.
    k : int
        Proposals wanted.
    setup, robot, camera, criterion, pool_size, poses, clearance, noise, q_home, rng, progress
        As in :func:`handeye.planning.plan_optimal`.
    target : BoardModel, SimBoard or target description, optional
        The board the views saw (default the simulator's chessboard).
    X_guess, Y_guess : array_like, shape (4, 4), optional
        X and Y (Y in the planner's board frame); default: Park's closed form on the views so
        far (needs at least 3 views with rotation between them).

    Returns
    -------
    NextViews

    Raises
    ------
    InvalidPoseError, DegenerateMotionError
        Malformed views, or (without guesses) views that do not determine X.
    HandEyeError
        Too few candidate poses pass the checks.
    """
    setup = Setup.parse(setup)
    robot = get_robot(robot)
    if int(k) != k or k < 1:
        raise InvalidArgumentError(f"k: expected a positive number of proposals, got {k!r}")
    F = check_transforms(T_base_flange, "T_base_flange")
    C_board = check_transforms(T_cam_target, "T_cam_target")
    check_pose_pairs(F, C_board, "T_base_flange", "T_cam_target")
    board = board_model(target)
    camera = camera or CameraModel()
    noise = noise or DesignNoise()
    poses = poses or PoseRange()
    C = C_board @ invert(board.T_target_board)  # board pose in the camera, planner's frame
    if X_guess is None or Y_guess is None:
        res = calibrate(F, C, setup, method="park")
        X = res.X if X_guess is None else check_transform(X_guess, "X_guess")
        Y = res.Y if Y_guess is None else check_transform(Y_guess, "Y_guess")
    else:
        X, Y = check_transform(X_guess, "X_guess"), check_transform(Y_guess, "Y_guess")
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    pool = candidate_pool(
        pool_size, gen, X, Y, setup=setup, robot=robot, camera=camera, board=board,
        poses=poses, clearance=clearance, q_home=q_home, progress=progress,
    )  # fmt: skip
    base = pool_information(F, X, Y, board, camera, setup, noise).sum(axis=0)
    info = pool_information(pool.T_base_flange, X, Y, board, camera, setup, noise)
    lever = 0.5 * (poses.distance_m[0] + poses.distance_m[1])
    sel = greedy_exchange(
        info, min(int(k), len(pool)), criterion, lever_m=lever, base=base, max_passes=0
    )
    return _steps(sel.indices, sel.criterion, base, info, pool, X, Y, lever)


def _steps(idx, kind, base, info, pool, X, Y, lever) -> NextViews:
    """The proposals with the predicted sigmas and criterion after each."""
    S = [base]
    for j in idx:
        S.append(S[-1] + info[j])
    rot, trans = zip(*(x_sigmas(x_covariance(s)) for s in S), strict=True)
    return NextViews(
        T_target_cam=pool.T_target_cam[idx],
        T_base_flange=pool.T_base_flange[idx],
        q=pool.q[idx],
        sigma_rot_deg=np.array(rot),
        sigma_trans_mm=np.array(trans),
        criterion_values=np.array([design_criterion(s, kind, lever) for s in S]),
        criterion=kind,
        X=X,
        Y=Y,
        pool=pool,
    )
