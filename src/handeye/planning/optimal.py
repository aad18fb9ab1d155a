"""Optimal capture poses for the user's robot: :func:`plan_optimal`.

Candidates (:mod:`.candidates`: camera poses that see the whole board within a distance and tilt
range, reachable within the joint limits, the camera and flange clear of the table and the base)
are scored by the Fisher information of (X, Y) under the maximum-likelihood refiner's noise model
(:func:`handeye.refine.view_information`: image-point noise and flange-pose noise); greedy
selection and exchange passes (:mod:`.design`) choose the ``n`` views that minimise the predicted
covariance of X, and :mod:`.route` orders them to keep the joint-space travel short.

Frames and units: ``T_target_cam`` camera poses in the board frame (origin at the board centre,
z towards the camera, the frame of :func:`handeye.plan_star`), ``T_base_flange`` flange poses in
the robot base, metres; X is ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand), Y is
``T_base_target`` or ``T_flange_target``; joint angles in radians; the predicted standard
deviations of X in degrees (rotation about the camera's axes) and millimetres (along X's parent
frame's axes), the parametrisation of :mod:`handeye.calibration.uncertainty`.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.checks import check_transform
from handeye.kinematics import Robot, geometric_jacobian, get_robot
from handeye.planning.candidates import (
    BoardModel,
    CandidatePool,
    Clearance,
    PoseRange,
    candidate_pool,
)
from handeye.planning.design import Selection, greedy_exchange, x_covariance
from handeye.planning.route import short_route
from handeye.planning.star_plan import default_plan_ground_truth
from handeye.refine.ml_information import view_information
from handeye.setup import Setup
from handeye.simulation.camera import CameraModel, SimBoard

__all__ = [
    "DesignNoise",
    "OptimalPlan",
    "board_model",
    "plan_optimal",
    "pool_information",
    "x_sigmas",
]


@dataclass(frozen=True)
class DesignNoise:
    """The noise the design assumes (standard deviations per axis).

    Defaults: the simulator's realistic capture (:class:`handeye.simulation.PnPNoise`: 0.2 px
    corner noise; :class:`handeye.simulation.FlangeNoise`: 0.01 deg / 0.1 mm).

    Attributes
    ----------
    pixel_px : float
        Image-point noise, pixels per axis.
    robot_rot_deg, robot_trans_mm : float
        Flange-pose noise in the flange frame, degrees and millimetres per axis.
    """

    pixel_px: float = 0.2
    robot_rot_deg: float = 0.01
    robot_trans_mm: float = 0.1

    @classmethod
    def from_joint_noise(
        cls, robot: Robot | str, q: ArrayLike, joint_deg: float, pixel_px: float = 0.2
    ) -> DesignNoise:
        """The flange noise that independent joint errors of ``joint_deg`` (degrees per joint)
        cause, averaged over the configurations ``q`` (N, n) (radians): per axis the RMS over
        configurations of the flange-frame twist's standard deviation, ``J`` Σ ``J^T`` with
        the geometric Jacobian ``J`` rotated into the flange frame."""
        from handeye.kinematics import forward_kinematics

        qa = np.atleast_2d(np.asarray(q, float))
        J = geometric_jacobian(robot, qa)  # (N, 6, n), base frame
        R = forward_kinematics(robot, qa)[:, :3, :3]
        Rt = np.swapaxes(R, 1, 2)
        Jb = np.concatenate([Rt @ J[:, :3], Rt @ J[:, 3:]], axis=1)
        var = np.radians(joint_deg) ** 2 * np.einsum("nij,nij->ni", Jb, Jb)  # diag of J J^T
        rot = float(np.sqrt(var[:, :3].mean()))
        trans = float(np.sqrt(var[:, 3:].mean()))
        return cls(pixel_px, float(np.degrees(rot)), 1e3 * trans)


def x_sigmas(cov_X: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Per-axis standard deviations of X from its covariance (6, 6) of ``[omega (rad), dt
    (m)]``: rotation in degrees (3,), translation in millimetres (3,)."""
    d = np.sqrt(np.clip(np.diag(np.asarray(cov_X, float)), 0.0, None))
    return np.degrees(d[:3]), 1e3 * d[3:]


@dataclass(frozen=True, eq=False)
class OptimalPlan:
    """A plan made by :func:`plan_optimal`, in capture order.

    Attributes
    ----------
    T_target_cam : ndarray, shape (n, 4, 4)
        Camera poses in the board frame, metres (also :attr:`T_board_cam`).
    T_base_flange : ndarray, shape (n, 4, 4)
        Flange poses in the robot base, metres.
    q : ndarray, shape (n, n_joints)
        Joint angles, radians.
    cov_X : ndarray, shape (6, 6)
        Predicted covariance of X's ``[omega (rad), dt (m)]``.
    sigma_rot_deg, sigma_trans_mm : ndarray, shape (3,)
        Predicted standard deviations of X per axis, degrees and millimetres.
    criterion : str
        ``"A"``, ``"D"`` or ``"E"``.
    value, greedy_value : float
        The criterion of the plan, and after greedy selection alone.
    swaps : int
        Exchanges the exchange passes made.
    travel_rad, unordered_travel_rad : float
        Joint-space travel in capture order, and in the order of selection, radians.
    pool : CandidatePool
        The candidates the views were chosen from.
    indices : ndarray of int, shape (n,)
        The chosen candidates, in capture order.
    setup : Setup
    X, Y : ndarray, shape (4, 4)
        The hand-eye transform and board pose assumed, metres.
    noise : DesignNoise
    """

    T_target_cam: NDArray[np.float64]
    T_base_flange: NDArray[np.float64]
    q: NDArray[np.float64]
    cov_X: NDArray[np.float64]
    sigma_rot_deg: NDArray[np.float64]
    sigma_trans_mm: NDArray[np.float64]
    criterion: str
    value: float
    greedy_value: float
    swaps: int
    travel_rad: float
    unordered_travel_rad: float
    pool: CandidatePool
    indices: NDArray[np.int64]
    setup: Setup
    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    noise: DesignNoise

    @property
    def T_board_cam(self) -> NDArray[np.float64]:
        """The camera poses in the board frame (the same array as :attr:`T_target_cam`)."""
        return self.T_target_cam

    @property
    def robot(self) -> str:
        """The robot model's name."""
        return self.pool.robot

    def prediction(self) -> dict[str, Any]:
        """The predicted errors and the route as plain numbers (for the plan file)."""
        return {
            "criterion": self.criterion,
            "criterion_value": self.value,
            "greedy_criterion_value": self.greedy_value,
            "sigma_rot_deg": [float(v) for v in self.sigma_rot_deg],
            "sigma_trans_mm": [float(v) for v in self.sigma_trans_mm],
            "joint_travel_rad": self.travel_rad,
            "unordered_joint_travel_rad": self.unordered_travel_rad,
        }

    def describe(self) -> str:
        """Lines: the pool, the criterion, the predicted sigmas and the route."""
        r, t = self.sigma_rot_deg, self.sigma_trans_mm
        return "\n".join(
            [
                self.pool.describe(),
                f"criterion {self.criterion}: {self.value:.4g} after {self.swaps} exchange(s) "
                f"(greedy {self.greedy_value:.4g})",
                "predicted std of X: rotation "
                + " / ".join(f"{v:.4f}" for v in r)
                + " deg, translation "
                + " / ".join(f"{v:.3f}" for v in t)
                + " mm (per axis)",
                f"joint-space travel {self.travel_rad:.2f} rad in capture order "
                f"({self.unordered_travel_rad:.2f} rad in the order chosen)",
            ]
        )


def board_model(target: BoardModel | SimBoard | Any | None) -> BoardModel:
    """The planner's board from a :class:`BoardModel`, a simulator :class:`SimBoard`, or any
    target description with ``object_points()`` (:mod:`handeye.vision.targets`); default the
    simulator's chessboard."""
    if target is None or isinstance(target, SimBoard):
        return BoardModel.from_sim_board(target)
    if isinstance(target, BoardModel):
        return target
    if hasattr(target, "object_points"):
        return BoardModel.from_object_points(target.object_points())
    raise InvalidArgumentError(
        f"target: expected a BoardModel, SimBoard or target description, got {type(target)!r}"
    )


def pool_information(
    pool_F: NDArray,
    X: NDArray,
    Y: NDArray,
    board: BoardModel,
    camera: CameraModel,
    setup: Setup,
    noise: DesignNoise,
) -> NDArray[np.float64]:
    """Per-view information (P, 12, 12) of flange poses ``pool_F`` (metres) under ``noise``."""
    return view_information(
        pool_F, X, Y, board.points, camera.K, camera.dist_coeffs, setup=setup,
        pixel=noise.pixel_px, robot_rot=np.radians(noise.robot_rot_deg),
        robot_trans=1e-3 * noise.robot_trans_mm,
    )  # fmt: skip


def plan_optimal(
    n: int,
    robot: Robot | str = "ur5e",
    setup: Setup | str = Setup.EYE_IN_HAND,
    target: BoardModel | SimBoard | Any | None = None,
    camera: CameraModel | None = None,
    X_guess: ArrayLike | None = None,
    Y_guess: ArrayLike | None = None,
    criterion: str = "A",
    *,
    pool_size: int = 300,
    poses: PoseRange | None = None,
    clearance: Clearance | None = None,
    noise: DesignNoise | None = None,
    q_home: ArrayLike | None = None,
    rng: np.random.Generator | int = 0,
    max_passes: int = 20,
    progress: Callable[[str, int, int], None] | None = None,
) -> OptimalPlan:
    """The ``n`` capture poses that minimise the predicted covariance of X (module docstring).

    Parameters
    ----------
    n : int
        Views to plan, at least 3.
    robot : Robot or str
        Robot model (``"ur5e"``, ``"panda"`` or a :class:`Robot`).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    target : BoardModel, SimBoard or target description, optional
        The calibration board (default the simulator's 5 x 8 chessboard of 20 mm squares).
    camera : CameraModel, optional
        Intrinsics, distortion and image size (default the simulator's camera).
    X_guess, Y_guess : array_like, shape (4, 4), optional
        Rough hand-eye transform and board pose (see the module docstring), metres; default
        :func:`handeye.planning.default_plan_ground_truth`.
    criterion : {"A", "D", "E"}
        What "smallest covariance" means (:mod:`handeye.planning.design`); the lever length of
        A and E is the middle of the pose range's distances.
    pool_size : int
        Candidate poses to choose from.
    poses : PoseRange, optional
        Distance, tilt and roll ranges of the candidates (default :class:`PoseRange`).
    clearance : Clearance, optional
        Table and base clearance (default :class:`Clearance`).
    noise : DesignNoise, optional
        The noise assumed (default :class:`DesignNoise`).
    q_home : array_like, optional
        Joint angles (radians) the IK solutions and the route start nearest to.
    rng : numpy.random.Generator or int
        Source (or seed) of the candidate poses.
    max_passes : int
        Most exchange passes.
    progress : callable, optional
        ``progress(step, i, n)`` while the candidates are drawn (see
        :func:`handeye.planning.candidate_pool`).

    Returns
    -------
    OptimalPlan

    Raises
    ------
    InvalidArgumentError
        ``n`` below 3 or above ``pool_size``, an unknown criterion.
    HandEyeError
        Too few candidate poses pass the checks (the message says which check and what to do).

    Examples
    --------
    >>> import handeye
    >>> plan = handeye.plan_optimal(8, pool_size=60)
    >>> plan.T_board_cam.shape, plan.q.shape
    ((8, 4, 4), (8, 6))
    """
    setup = Setup.parse(setup)
    if int(n) != n or n < 3:
        raise InvalidArgumentError(f"n: expected at least 3 views, got {n!r}")
    if int(pool_size) != pool_size or pool_size < n:
        raise InvalidArgumentError(
            f"pool_size: expected an integer >= n = {n} candidates, got {pool_size!r}"
        )
    robot = get_robot(robot)
    X0, Y0 = default_plan_ground_truth(setup)
    X = X0 if X_guess is None else check_transform(X_guess, "X_guess")
    Y = Y0 if Y_guess is None else check_transform(Y_guess, "Y_guess")
    camera = camera or CameraModel()
    board = board_model(target)
    poses = poses or PoseRange()
    noise = noise or DesignNoise()
    gen = rng if isinstance(rng, np.random.Generator) else np.random.default_rng(rng)
    pool = candidate_pool(
        pool_size, gen, X, Y, setup=setup, robot=robot, camera=camera, board=board,
        poses=poses, clearance=clearance, q_home=q_home, progress=progress,
    )  # fmt: skip
    info = pool_information(pool.T_base_flange, X, Y, board, camera, setup, noise)
    lever = 0.5 * (poses.distance_m[0] + poses.distance_m[1])
    sel = greedy_exchange(info, n, criterion, lever_m=lever, max_passes=max_passes)
    return _assemble(sel, info, pool, setup, X, Y, noise, q_home)


def _assemble(
    sel: Selection,
    info: NDArray,
    pool: CandidatePool,
    setup: Setup,
    X: NDArray,
    Y: NDArray,
    noise: DesignNoise,
    q_home: ArrayLike | None,
) -> OptimalPlan:
    """The plan of a selection: capture order, predicted covariance, sigmas."""
    route = short_route(pool.q[sel.indices], q_home)
    idx = sel.indices[route.order]
    cov = x_covariance(info[idx].sum(axis=0))
    rot, trans = x_sigmas(cov)
    return OptimalPlan(
        T_target_cam=pool.T_target_cam[idx],
        T_base_flange=pool.T_base_flange[idx],
        q=pool.q[idx],
        cov_X=cov,
        sigma_rot_deg=rot,
        sigma_trans_mm=trans,
        criterion=sel.criterion,
        value=sel.value,
        greedy_value=sel.greedy_value,
        swaps=sel.swaps,
        travel_rad=route.travel_rad,
        unordered_travel_rad=route.initial_travel_rad,
        pool=pool,
        indices=idx,
        setup=setup,
        X=X,
        Y=Y,
        noise=noise,
    )
