"""Numerical inverse kinematics of any serial chain (e.g. the 7-joint Panda).

Levenberg-Marquardt damped least squares ``dq = J^T (J J^T + lambda I)^-1 e`` on the twist error,
projected onto the joint limits, run in one vectorised batch from many starts: the seed, the
middle of the joint ranges, a deterministic Halton set inside the limits and, when an ``rng`` is
given, random starts. A redundant arm has a continuum of solutions; the distinct ones found are
returned. An "unreachable" verdict from the numerical solver means no start converged: it is
strong evidence, not a proof; the reason says whether the pose is reachable when joint limits
are ignored.
"""

from __future__ import annotations

import numpy as np

from handeye.errors import InvalidArgumentError
from handeye.kinematics.forward import _fk, _jacobian_and_fk, _pose_errors, _twist_error
from handeye.kinematics.ik_common import (
    _CONVERGED,
    IKResult,
    _gauss_newton_polish,
    _limited_step,
    _out_of_reach_reason,
    _sort_by_reference,
    _unique_rows,
)
from handeye.kinematics.robots import Robot

_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53)


def _halton(count: int, dim: int) -> np.ndarray:
    """First ``count`` points (from index 1) of the Halton sequence in [0, 1)^dim."""
    if dim > len(_PRIMES):
        raise InvalidArgumentError(f"deterministic IK starts support up to {len(_PRIMES)} joints")
    out = np.zeros((count, dim))
    for j, base in enumerate(_PRIMES[:dim]):
        for i in range(count):
            f, r, k = 1.0, 0.0, i + 1
            while k > 0:
                f /= base
                r += f * (k % base)
                k //= base
            out[i, j] = r
    return out


def _lm_batch(
    robot: Robot,
    T_target: np.ndarray,
    q0: np.ndarray,
    lower: np.ndarray,
    upper: np.ndarray,
    max_iterations: int,
) -> np.ndarray:
    """Levenberg-Marquardt on the twist error from every start at once, projected on the box."""
    q = np.clip(q0, lower, upper)
    S, n = q.shape
    cost = np.sum(_twist_error(T_target, _fk(robot, q)) ** 2, axis=-1)
    lam = np.full(S, 1e-2)
    for _ in range(max_iterations):
        active = (cost > _CONVERGED**2) & (lam < 1e6)
        if not active.any():
            break
        idx = np.flatnonzero(active)
        J, T = _jacobian_and_fk(robot, q[idx])
        e = _twist_error(T_target, T)
        dq = _limited_step(J, e, q[idx], lower, upper, lam[idx])
        q_new = np.clip(q[idx] + dq, lower, upper)
        cost_new = np.sum(_twist_error(T_target, _fk(robot, q_new)) ** 2, axis=-1)
        better = cost_new < cost[idx]
        q[idx[better]] = q_new[better]
        cost[idx[better]] = cost_new[better]
        lam[idx] = np.where(better, np.maximum(lam[idx] * 0.2, 1e-12), lam[idx] * 8.0)
    return q


def _numeric_starts(
    robot: Robot,
    q_seed: np.ndarray | None,
    rng: np.random.Generator | None,
    n_deterministic: int,
    n_random: int,
) -> np.ndarray:
    lo, hi = robot.joint_lower, robot.joint_upper
    margin = 0.05 * (hi - lo)
    starts = [robot.joint_middle[None]]
    if q_seed is not None:
        starts.insert(0, np.clip(q_seed, lo, hi)[None])
    starts.append(lo + margin + _halton(n_deterministic, robot.n_joints) * (hi - lo - 2 * margin))
    if rng is not None and n_random > 0:
        starts.append(rng.uniform(lo, hi, size=(n_random, robot.n_joints)))
    return np.concatenate(starts, axis=0)


def _solve_numeric(
    robot: Robot,
    T_target: np.ndarray,
    q_seed: np.ndarray | None,
    ref: np.ndarray,
    rng: np.random.Generator | None,
    position_tol: float,
    rotation_tol: float,
    n_deterministic: int,
    n_random: int,
    max_iterations: int,
) -> IKResult:
    n = robot.n_joints
    empty = np.zeros((0, n))
    reason = _out_of_reach_reason(robot, T_target)
    if reason is not None:
        return IKResult(False, None, empty, np.nan, np.nan, reason, "numeric")
    lo, hi = robot.joint_lower, robot.joint_upper
    starts = _numeric_starts(robot, q_seed, rng, n_deterministic, n_random)
    q = _lm_batch(robot, T_target, starts, lo, hi, max_iterations)
    q = _gauss_newton_polish(robot, T_target, q, lo, hi)
    pos, rot = _pose_errors(T_target, _fk(robot, q))
    ok = (pos <= position_tol) & (rot <= rotation_tol)
    if ok.any():
        sols = _unique_rows(_sort_by_reference(q[ok], ref), 1e-4, periodic=False)
        pos, rot = _pose_errors(T_target, _fk(robot, sols[0]))
        return IKResult(True, sols[0], sols, float(pos), float(rot), None, "numeric")
    best = int(np.argmin(pos + rot * 0.1))
    free = np.full(n, np.inf)
    q_free = _lm_batch(robot, T_target, starts, -free, free, max_iterations)
    q_free = _gauss_newton_polish(robot, T_target, q_free, -free, free)
    pos_f, rot_f = _pose_errors(T_target, _fk(robot, q_free))
    if np.any((pos_f <= position_tol) & (rot_f <= rotation_tol)):
        reason = (
            "joint limits: the pose is reachable when joint limits are ignored, but none of "
            f"{starts.shape[0]} starts found a solution within them (best within limits misses "
            f"by {pos[best]:.3g} m and {rot[best]:.3g} rad)"
        )
    else:
        reason = (
            f"no solution found: the best of {starts.shape[0]} starts misses by {pos[best]:.3g} m "
            f"and {rot[best]:.3g} rad, even ignoring joint limits (the pose is likely outside "
            "the workspace)"
        )
    return IKResult(False, None, empty, float(pos[best]), float(rot[best]), reason, "numeric")
