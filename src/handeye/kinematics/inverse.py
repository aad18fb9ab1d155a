"""Inverse kinematics and reachability of capture poses: :func:`solve_ik` for one pose,
:func:`is_reachable` for a plan.

Each robot model names its solver: ``"ur_analytic"`` (:mod:`handeye.kinematics.ur_analytic`, the
closed form for the UR e-Series) or ``"numeric"`` (:mod:`handeye.kinematics.numeric_ik`, damped
least squares from many starts, for any chain). A URDF arm that equals a built-in UR model
(:mod:`handeye.kinematics.urdf`) is solved by that model's closed form, each solution polished
and judged on the URDF chain. Frames and units as in :mod:`handeye.kinematics.forward`.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING, TypedDict

import numpy as np
from numpy.typing import ArrayLike

from handeye.errors import InvalidArgumentError
from handeye.geometry.se3 import invert
from handeye.kinematics.forward import _check_poses, _check_q, _fk, _pose_errors
from handeye.kinematics.ik_common import (
    IKResult,
    _gauss_newton_polish,
    _sort_by_reference,
    _unique_rows,
)
from handeye.kinematics.numeric_ik import _solve_numeric
from handeye.kinematics.robots import Robot, RobotModel, get_robot
from handeye.kinematics.ur_analytic import _solve_ur, _ur_candidates
from handeye.kinematics.urdf import UrdfRobot

if TYPE_CHECKING:
    # typing.Unpack is Python 3.11+; typing_extensions (a dependency of mypy) has it for 3.10.
    from typing_extensions import Unpack


@dataclass(frozen=True, eq=False)
class ReachabilityReport:
    """Per-pose outcome of :func:`is_reachable` over a stack of N target poses.

    Attributes
    ----------
    reachable : ndarray of bool, shape (N,)
    reasons : tuple of (str or None), length N
        None for reachable poses, else :attr:`IKResult.reason`.
    q : ndarray, shape (N, n)
        Chosen joint angles in radians; NaN rows for unreachable poses.
    position_error_m, rotation_error_rad : ndarray, shape (N,)
        Errors of the chosen configurations (see :class:`IKResult`).
    results : tuple of IKResult, length N
    """

    reachable: np.ndarray
    reasons: tuple[str | None, ...]
    q: np.ndarray
    position_error_m: np.ndarray
    rotation_error_rad: np.ndarray
    results: tuple[IKResult, ...]

    @property
    def unreachable_indices(self) -> np.ndarray:
        """Indices of the poses that are not reachable, shape (M,)."""
        return np.flatnonzero(~self.reachable)


def _check_options(
    position_tol: float, rotation_tol: float, n_det: int, n_rand: int, max_iter: int
) -> None:
    for name, val in (("position_tol", position_tol), ("rotation_tol", rotation_tol)):
        if not (np.isfinite(val) and val > 0):
            raise InvalidArgumentError(f"{name}: expected a positive finite number, got {val!r}")
    for name, val, least in (
        ("n_deterministic_starts", n_det, 0),
        ("n_random_starts", n_rand, 0),
        ("max_iterations", max_iter, 1),
    ):
        if int(val) != val or val < least:
            raise InvalidArgumentError(f"{name}: expected an integer >= {least}, got {val!r}")


class IKOptions(TypedDict, total=False):
    """The solver options of :func:`solve_ik`, which the plural functions pass on."""

    position_tol: float
    rotation_tol: float
    n_deterministic_starts: int
    n_random_starts: int
    max_iterations: int


def solve_ik(
    robot: Robot | str,
    T_base_flange: ArrayLike,
    q_seed: ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    *,
    position_tol: float = 1e-6,
    rotation_tol: float = 1e-6,
    n_deterministic_starts: int = 24,
    n_random_starts: int = 16,
    max_iterations: int = 200,
) -> IKResult:
    """Inverse kinematics for one flange pose, with a reachability verdict.

    Parameters
    ----------
    robot : Robot or str
        Robot model (DH or URDF) or registry name. ``robot.ik_method`` says which solver runs:
        the closed form (``"ur_analytic"``) or the numerical solver (``"numeric"``).
    T_base_flange : array_like, shape (4, 4)
        Target pose of the flange in the robot base, metres.
    q_seed : array_like, shape (n,), optional
        Joint angles in radians to stay close to: the solutions are sorted by distance to it, the
        closed form picks the 2 pi turn of each joint closest to it, and the numerical solver
        starts from it first. Default: the middle of the joint ranges.
    rng : numpy.random.Generator, optional
        Source of ``n_random_starts`` extra random starts for the numerical solver; without it
        the solver is deterministic. Unused by the closed form.
    position_tol : float
        Largest flange position error in metres for a solution to count.
    rotation_tol : float
        Largest flange rotation error in radians for a solution to count.
    n_deterministic_starts : int
        Number of Halton-sequence starts inside the joint limits (numerical solver).
    n_random_starts : int
        Number of random starts drawn from ``rng`` (numerical solver).
    max_iterations : int
        Iteration budget of the damped least-squares solver.

    Returns
    -------
    IKResult
        ``reachable``, ``q`` (closest to the seed), all ``solutions`` within the joint limits
        that meet ``position_tol`` and ``rotation_tol``, the errors of ``q`` and the ``reason``
        when unreachable. The solvers themselves converge to ~1e-13 m and rad; the tolerances
        only decide what counts (the defaults accept poses whose rotation is orthonormal to
        1e-6, as input validation does).

    Raises
    ------
    InvalidPoseError
        If ``T_base_flange`` is not a rigid transform or ``q_seed`` has the wrong shape.
    """
    robot = get_robot(robot)
    _check_options(
        position_tol, rotation_tol, n_deterministic_starts, n_random_starts, max_iterations
    )
    T = _check_poses(T_base_flange, "T_base_flange", single=True)
    seed = None if q_seed is None else _check_q(robot, q_seed, "q_seed", exact=True)
    return _solve_one(
        robot,
        T[0],
        seed,
        rng,
        position_tol,
        rotation_tol,
        n_deterministic_starts,
        n_random_starts,
        max_iterations,
        ur_cache=None,
    )


def _solve_one(
    robot: Robot,
    T: np.ndarray,
    seed: np.ndarray | None,
    rng: np.random.Generator | None,
    position_tol: float,
    rotation_tol: float,
    n_deterministic: int,
    n_random: int,
    max_iterations: int,
    ur_cache: tuple[np.ndarray, np.ndarray, float, np.ndarray] | None,
) -> IKResult:
    ref = robot.joint_middle if seed is None else seed
    if isinstance(robot, UrdfRobot) and robot.match is not None:
        return _solve_matched(robot, T, seed, position_tol, rotation_tol)
    if isinstance(robot, RobotModel) and robot.ik_method == "ur_analytic":
        if ur_cache is None:
            T06 = T @ invert(robot.T_last_flange)
            thetas, valids, r_xys, dists = _ur_candidates(
                robot, T06[None], np.array([ref[5] + robot.theta_offset[5]])
            )
            ur_cache = (thetas[0], valids[0], float(r_xys[0]), dists[0])
        theta, valid, r_xy, dist = ur_cache
        return _solve_ur(robot, T, theta, valid, r_xy, dist, ref, position_tol, rotation_tol)
    return _solve_numeric(
        robot,
        T,
        seed,
        ref,
        rng,
        position_tol,
        rotation_tol,
        n_deterministic,
        n_random,
        max_iterations,
    )


def _solve_matched(
    robot: UrdfRobot,
    T: np.ndarray,
    seed: np.ndarray | None,
    position_tol: float,
    rotation_tol: float,
) -> IKResult:
    """A URDF arm equal to a built-in UR model: that model's closed form on the pose moved into
    its frames, then each solution polished and judged on the URDF chain itself."""
    m = robot.match
    assert m is not None
    T_dh = invert(m.T_base_dhbase) @ T @ invert(m.T_dhflange_tip)
    res = _solve_one(m.model, T_dh, seed, None, position_tol, rotation_tol, 0, 0, 1, None)
    if not res.reachable:
        return IKResult(
            False, None, res.solutions, res.position_error_m, res.rotation_error_rad,
            res.reason, "ur_analytic",
        )  # fmt: skip
    lo, hi = robot.joint_lower, robot.joint_upper
    q = _gauss_newton_polish(robot, T, res.solutions, lo, hi)
    pos, rot = _pose_errors(T, _fk(robot, q))
    q = q[(pos <= position_tol) & (rot <= rotation_tol)]
    if q.shape[0] == 0:  # pragma: no cover - the match holds to 1e-9 by construction
        return IKResult(False, None, q, float(pos.min()), float(rot.min()),
                        "no solution found: the closed form misses on the URDF chain",
                        "ur_analytic")  # fmt: skip
    ref = robot.joint_middle if seed is None else seed
    sols = _unique_rows(_sort_by_reference(q, ref), 1e-9, periodic=False)
    p0, r0 = _pose_errors(T, _fk(robot, sols[0]))
    return IKResult(True, sols[0], sols, float(p0), float(r0), None, "ur_analytic")


def inverse_kinematics(
    robot: Robot | str,
    T_base_flange: ArrayLike,
    q_seed: ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    **options: Unpack[IKOptions],
) -> np.ndarray:
    """All joint solutions within the limits that put the flange at ``T_base_flange``.

    Parameters
    ----------
    robot : Robot or str
        Robot model (DH or URDF) or registry name.
    T_base_flange : array_like, shape (4, 4)
        Target pose of the flange in the robot base, metres.
    q_seed : array_like, shape (n,), optional
        Reference joint angles in radians (see :func:`solve_ik`).
    rng : numpy.random.Generator, optional
        Random starts for the numerical solver.
    **options
        ``position_tol``, ``rotation_tol``, ``n_deterministic_starts``, ``n_random_starts``,
        ``max_iterations`` of :func:`solve_ik`.

    Returns
    -------
    q : ndarray, shape (K, n)
        Solutions in radians, closest to the seed first; K = 0 if the pose is unreachable. For
        the UR closed form K <= 8, solutions distinct modulo 2 pi per joint; for a redundant arm,
        the distinct solutions the starts converged to.
    """
    return solve_ik(robot, T_base_flange, q_seed, rng, **options).solutions


def is_reachable(
    robot: Robot | str,
    T_base_flange: ArrayLike,
    q_seed: ArrayLike | None = None,
    rng: np.random.Generator | None = None,
    *,
    chain_seeds: bool = True,
    position_tol: float = 1e-6,
    rotation_tol: float = 1e-6,
    n_deterministic_starts: int = 24,
    n_random_starts: int = 16,
    max_iterations: int = 200,
) -> ReachabilityReport:
    """Reachability of every pose of a stack, with joint angles and a reason per pose.

    Parameters
    ----------
    robot : Robot or str
        Robot model (DH or URDF) or registry name.
    T_base_flange : array_like, shape (N, 4, 4)
        Target poses of the flange in the robot base, metres, e.g. a capture plan in visiting
        order.
    q_seed : array_like, shape (n,), optional
        Reference joint angles in radians for the first pose (default: middle of the ranges).
    rng : numpy.random.Generator, optional
        Random starts for the numerical solver.
    chain_seeds : bool
        If True, each reachable pose's solution seeds the next pose, so consecutive
        configurations stay close (short robot motions between captures).
    position_tol, rotation_tol, n_deterministic_starts, n_random_starts, max_iterations
        As in :func:`solve_ik`.

    Returns
    -------
    ReachabilityReport
        Per-pose ``reachable`` flags, ``reasons``, joint angles ``q`` (NaN rows where
        unreachable), errors and the full :class:`IKResult` objects.

    Raises
    ------
    InvalidPoseError
        If the stack has the wrong shape or a pose is not a rigid transform; the message names
        the index.
    """
    robot = get_robot(robot)
    _check_options(
        position_tol, rotation_tol, n_deterministic_starts, n_random_starts, max_iterations
    )
    T = _check_poses(T_base_flange, "T_base_flange", single=False)
    seed = None if q_seed is None else _check_q(robot, q_seed, "q_seed", exact=True)
    N, n = T.shape[0], robot.n_joints
    caches: list[tuple[np.ndarray, np.ndarray, float, np.ndarray] | None] = [None] * N
    if isinstance(robot, RobotModel) and robot.ik_method == "ur_analytic" and N > 0:
        # The closed form is vectorised over the whole stack; only theta6 at a wrist
        # singularity depends on the seed, which then is the first pose's reference.
        ref6 = (robot.joint_middle if seed is None else seed)[5] + robot.theta_offset[5]
        T06 = T @ invert(robot.T_last_flange)
        theta, valid, r_xy, dist = _ur_candidates(robot, T06, np.full(N, ref6))
        caches = [(theta[i], valid[i], float(r_xy[i]), dist[i]) for i in range(N)]
    results = []
    for i in range(N):
        res = _solve_one(
            robot,
            T[i],
            seed,
            rng,
            position_tol,
            rotation_tol,
            n_deterministic_starts,
            n_random_starts,
            max_iterations,
            caches[i],
        )
        results.append(res)
        if chain_seeds and res.reachable:
            seed = res.q
    q = np.full((N, n), np.nan)
    for i, res in enumerate(results):
        if res.reachable:
            q[i] = res.q
    return ReachabilityReport(
        reachable=np.array([r.reachable for r in results], dtype=bool),
        reasons=tuple(r.reason for r in results),
        q=q,
        position_error_m=np.array([r.position_error_m for r in results]),
        rotation_error_rad=np.array([r.rotation_error_rad for r in results]),
        results=tuple(results),
    )
