"""What both inverse-kinematics solvers share: the result type, the convergence tolerances, the
reach bound, limit-projected damped steps, Gauss-Newton polishing and de-duplication of solutions.

Frames and units as in :mod:`handeye.kinematics.forward`: metres, radians, twists ``[omega, v]``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye.kinematics.forward import _fk, _jacobian_and_fk, _twist_error
from handeye.kinematics.robots import Robot, RobotModel

# The solvers iterate until the twist error is below this (metres / radians); the verdict uses
# the looser, user-facing position_tol / rotation_tol.
_CONVERGED = 1e-13
_LIMIT_SLACK = 1e-12
_TWO_PI = 2.0 * np.pi


@dataclass(frozen=True, eq=False)
class IKResult:
    """Outcome of :func:`~handeye.kinematics.inverse.solve_ik` for one target pose.

    Attributes
    ----------
    reachable : bool
        True if at least one solution within the joint limits reproduces the target to
        ``position_tol`` and ``rotation_tol``.
    q : ndarray, shape (n,), or None
        The solution closest (Euclidean, radians) to the reference: ``q_seed`` if given, else the
        middle of the joint ranges. None when unreachable.
    solutions : ndarray, shape (K, n)
        All distinct solutions found within the joint limits, closest to the reference first;
        K = 0 when unreachable.
    position_error_m : float
        ``|t_fk - t_target|`` of ``q`` (or of the best attempt when unreachable; NaN when the
        closed form has no candidate at all), metres.
    rotation_error_rad : float
        Angle of ``R_target^T R_fk`` for the same configuration, radians.
    reason : str or None
        Why the pose is unreachable (``"out of workspace: ..."``, ``"joint limits: ..."``,
        ``"no solution found: ..."``); None when reachable.
    method : str
        ``"ur_analytic"`` or ``"numeric"``.
    """

    reachable: bool
    q: np.ndarray | None
    solutions: np.ndarray
    position_error_m: float
    rotation_error_rad: float
    reason: str | None
    method: str


def _reach_bound(robot: Robot) -> tuple[np.ndarray, float]:
    """A point fixed by link 1 (the shoulder) and an upper bound on the flange's distance to it.

    Every DH link translates by a vector of length sqrt(a^2 + d^2) whatever the joint angles, so
    the sum of those lengths bounds the reach (triangle inequality).
    """
    if not isinstance(robot, RobotModel):
        return robot.reach_bound()
    a, d, al = robot.a, robot.d, robot.alpha
    if robot.convention == "standard":
        shoulder = np.array([0.0, 0.0, d[0]])
        reach = abs(a[0]) + np.hypot(a[1:], d[1:]).sum()
    else:
        ca, sa = np.cos(al[0]), np.sin(al[0])
        shoulder = np.array([a[0], -sa * d[0], ca * d[0]])
        reach = np.hypot(a[1:], d[1:]).sum()
    return shoulder, float(reach + np.linalg.norm(robot.T_last_flange[:3, 3]))


def _limited_step(
    J: np.ndarray,
    e: np.ndarray,
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    lam: np.ndarray | None,
) -> np.ndarray:
    """Least-squares joint step for ``J dq = e`` that leaves joints blocked at a limit alone.

    ``lam`` None gives the Gauss-Newton (pseudo-inverse) step, else the damped step
    ``J^T (J J^T + lam I)^-1 e``. A joint sitting on a limit whose step points outwards is
    removed from ``J`` and the step recomputed (an active set), so the other joints take over
    instead of the whole step being clipped into a crawl along the box face.
    """
    blocked = np.zeros(q.shape, dtype=bool)
    for _ in range(3):
        Jm = np.where(blocked[:, None, :], 0.0, J)
        if lam is None:
            # pinv with a cut-off: at a singularity the minimum-norm step stays finite.
            dq = (np.linalg.pinv(Jm, rcond=1e-10) @ e[..., None])[..., 0]
        else:
            A = Jm @ np.swapaxes(Jm, -1, -2) + lam[:, None, None] * np.eye(6)
            dq = (np.swapaxes(Jm, -1, -2) @ np.linalg.solve(A, e[..., None]))[..., 0]
        dq[blocked] = 0.0
        new = ((q <= lower + _LIMIT_SLACK) & (dq < 0)) | ((q >= upper - _LIMIT_SLACK) & (dq > 0))
        if not new.any():
            break
        blocked |= new
    return dq


def _gauss_newton_polish(
    robot: Robot,
    T_target: np.ndarray,
    q: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    iterations: int = 8,
) -> np.ndarray:
    """Undamped Newton steps on the twist error, kept only where they reduce it."""
    q = q.copy()
    cost = np.sum(_twist_error(T_target, _fk(robot, q)) ** 2, axis=-1)
    for _ in range(iterations):
        todo = cost > _CONVERGED**2
        if not todo.any():
            break
        J, T = _jacobian_and_fk(robot, q[todo])
        e = _twist_error(T_target, T)
        dq = _limited_step(J, e, q[todo], lower, upper, None)
        q_new = np.clip(q[todo] + dq, lower, upper)
        cost_new = np.sum(_twist_error(T_target, _fk(robot, q_new)) ** 2, axis=-1)
        better = cost_new < cost[todo]
        idx = np.flatnonzero(todo)[better]
        q[idx] = q_new[better]
        cost[idx] = cost_new[better]
    return q


def _unique_rows(q: np.ndarray, tol: float, periodic: bool) -> np.ndarray:
    """Keep the first of each group of rows equal within ``tol`` (modulo 2 pi if periodic)."""
    keep: list[int] = []
    for i in range(q.shape[0]):
        dup = False
        for j in keep:
            diff = q[i] - q[j]
            if periodic:
                diff = (diff + np.pi) % _TWO_PI - np.pi
            if np.max(np.abs(diff)) <= tol:
                dup = True
                break
        if not dup:
            keep.append(i)
    return q[keep]


def _sort_by_reference(q: np.ndarray, ref: np.ndarray) -> np.ndarray:
    order = np.argsort(np.linalg.norm(q - ref, axis=-1), kind="stable")
    return q[order]


def _out_of_reach_reason(robot: Robot, T_target: np.ndarray) -> str | None:
    shoulder, reach = _reach_bound(robot)
    dist = float(np.linalg.norm(T_target[:3, 3] - shoulder))
    if dist > reach:
        return (
            f"out of workspace: the flange is {dist:.4f} m from the shoulder at "
            f"{(np.round(shoulder, 4) + 0.0).tolist()} m, beyond the reach bound of {reach:.4f} m"
        )
    return None
