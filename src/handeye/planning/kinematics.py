"""Forward and inverse kinematics of serial arms, for checking that a capture plan is reachable.

Everything here is pure numpy. The arms the planner targets are described completely by their
manufacturers' published Denavit-Hartenberg tables (see :mod:`handeye.planning.robots`), and the
two solvers needed are short: the Universal Robots closed form and a damped least-squares solver.
Libraries such as ``roboticstoolbox-python`` or ``ikpy`` would add heavy dependencies (spatialmath,
swift, matplotlib, compiled extensions, URDF parsing) for no gain in accuracy, and would bring
their own frame and unit conventions that we would have to translate.

Frames and units: ``T_base_flange`` is the pose of the flange in the robot base (frame 0 of the
DH table), in metres; joint angles ``q`` are in radians, one column per joint. Jacobians and pose
errors are twists ``[omega, v]`` (rotation first) in the base frame: ``omega`` is the rotation
vector of ``R_base_target @ R_base_flange^T`` and ``v`` the flange origin's displacement.

Inverse kinematics
------------------
``"ur_analytic"`` (UR3e/UR5e/UR10e geometry): the closed form of Hawkins, "Analytic inverse
kinematics for the Universal Robots UR-5/UR-10 arms" (2013). With ``p05 = p06 - d6 z6`` the wrist
point, ``theta1 = atan2(p05y, p05x) + {asin, pi - asin}(d4 / |p05_xy|)``; in frame 1 the rotation
is ``R16 = Rz(theta2 + theta3 + theta4) Ry(-theta5) Rz(theta6)``, which gives ``theta5`` (two
signs) and ``theta6``; joints 2-4 are then a planar two-link problem (two elbow signs). This
yields up to 8 solutions, distinct modulo 2 pi. At the wrist singularity (``sin theta5 = 0``)
only ``theta6 + theta2 + theta3 + theta4`` is determined and ``theta6`` is set from the seed.
Each solution is polished by Gauss-Newton steps to machine precision.

``"numeric"`` (any chain, e.g. the 7-joint Panda): Levenberg-Marquardt damped least squares
``dq = J^T (J J^T + lambda I)^-1 e`` on the twist error, projected onto the joint limits, run
in one vectorised batch from many starts: the seed, the middle of the joint ranges, a
deterministic Halton set inside the limits and, when an ``rng`` is given, random starts. A
redundant arm has a continuum of solutions; the distinct ones found are returned. An
"unreachable" verdict from the numerical solver means no start converged: it is strong evidence,
not a proof; the reason says whether the pose is reachable when joint limits are ignored.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from handeye.errors import HandEyeError, InvalidPoseError
from handeye.geometry.checks import check_transform, check_transforms
from handeye.geometry.se3 import invert, pose_distance
from handeye.geometry.so3 import rotvec_from_matrix
from handeye.planning.robots import RobotModel, get_robot

__all__ = [
    "IKResult",
    "ReachabilityReport",
    "forward_kinematics",
    "geometric_jacobian",
    "inverse_kinematics",
    "is_reachable",
    "solve_ik",
    "within_joint_limits",
]

# The solvers iterate until the twist error is below this (metres / radians); the verdict uses
# the looser, user-facing position_tol / rotation_tol.
_CONVERGED = 1e-13
_LIMIT_SLACK = 1e-12
_TWO_PI = 2.0 * np.pi


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


def _check_q(robot: RobotModel, q: object, name: str = "q", exact: bool = False) -> np.ndarray:
    try:
        arr = np.asarray(q, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise InvalidPoseError(f"{name}: not a numeric array ({exc})") from None
    n = robot.n_joints
    ok = arr.shape == (n,) if exact else (arr.ndim >= 1 and arr.shape[-1] == n)
    if not ok:
        want = f"({n},)" if exact else f"(..., {n})"
        raise InvalidPoseError(
            f"{name}: expected shape {want} for robot {robot.name!r}, got {arr.shape}"
        )
    bad = np.argwhere(~np.isfinite(arr))
    if bad.size:
        idx = ", ".join(str(int(i)) for i in bad[0])
        raise InvalidPoseError(f"{name}[{idx}]: not finite ({arr[tuple(bad[0])]})")
    return arr


def _check_poses(T: object, name: str, single: bool) -> np.ndarray:
    """Validate one pose (4, 4) or a stack (N, 4, 4); return a float64 (N, 4, 4) array."""
    if single:
        return check_transform(T, name)[None]
    return check_transforms(T, name)


def _twist_error(T_target: np.ndarray, T: np.ndarray) -> np.ndarray:
    """Twist ``[omega, dp]`` in the base frame taking ``T`` to ``T_target``, shape (..., 6)."""
    R_err = T_target[..., :3, :3] @ np.swapaxes(T[..., :3, :3], -1, -2)
    return np.concatenate(
        [rotvec_from_matrix(R_err), T_target[..., :3, 3] - T[..., :3, 3]], axis=-1
    )


def _pose_errors(T_target: np.ndarray, T: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position error (m) and rotation angle error (rad) between two pose stacks."""
    rot, pos = pose_distance(T_target, T)
    return pos, rot


# --------------------------------------------------------------------------------------------
# Forward kinematics and Jacobian
# --------------------------------------------------------------------------------------------


def _link_transforms(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    """DH link transforms ``T_{i-1,i}`` for every joint, shape (..., n, 4, 4)."""
    th = q + robot.theta_offset
    ct, st = np.cos(th), np.sin(th)
    ca, sa = np.cos(robot.alpha), np.sin(robot.alpha)
    a, d = robot.a, robot.d
    T = np.zeros(th.shape + (4, 4))
    if robot.convention == "standard":  # Rz(theta) Tz(d) Tx(a) Rx(alpha)
        T[..., 0, 0], T[..., 0, 1], T[..., 0, 2], T[..., 0, 3] = ct, -st * ca, st * sa, a * ct
        T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st, ct * ca, -ct * sa, a * st
        T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = sa, ca, d
    else:  # modified: Rx(alpha_{i-1}) Tx(a_{i-1}) Rz(theta) Tz(d)
        T[..., 0, 0], T[..., 0, 1], T[..., 0, 3] = ct, -st, a
        T[..., 1, 0], T[..., 1, 1], T[..., 1, 2], T[..., 1, 3] = st * ca, ct * ca, -sa, -sa * d
        T[..., 2, 0], T[..., 2, 1], T[..., 2, 2], T[..., 2, 3] = st * sa, ct * sa, ca, ca * d
    T[..., 3, 3] = 1.0
    return T


def _chain(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint-axis frames (..., n, 4, 4) (z = axis, origin on it) and ``T_base_flange``."""
    L = _link_transforms(robot, q)
    n = robot.n_joints
    frames = np.empty_like(L)
    frames[..., 0, :, :] = L[..., 0, :, :]
    for i in range(1, n):
        frames[..., i, :, :] = frames[..., i - 1, :, :] @ L[..., i, :, :]
    T_flange = frames[..., n - 1, :, :] @ robot.T_last_flange
    if robot.convention == "standard":
        # Joint i turns about z of frame i - 1; frame 0 is the base itself.
        axes = np.empty_like(frames)
        axes[..., 0, :, :] = np.eye(4)
        axes[..., 1:, :, :] = frames[..., :-1, :, :]
    else:
        axes = frames
    return axes, T_flange


def _fk(robot: RobotModel, q: np.ndarray) -> np.ndarray:
    return _chain(robot, q)[1]


def _jacobian_and_fk(robot: RobotModel, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    axes, T_flange = _chain(robot, q)
    z = axes[..., :3, 2]
    o = axes[..., :3, 3]
    p = T_flange[..., None, :3, 3]
    J = np.concatenate([z, np.cross(z, p - o)], axis=-1)  # (..., n, 6)
    return np.swapaxes(J, -1, -2), T_flange


def forward_kinematics(robot: RobotModel | str, q: object) -> np.ndarray:
    """Pose of the flange in the robot base for joint angles ``q``.

    Parameters
    ----------
    robot : RobotModel or str
        Robot model or registry name (``"ur5e"``, ``"panda"``).
    q : array_like, shape (..., n)
        Joint angles in radians, ``n = robot.n_joints``; leading axes broadcast. Joint limits
        are not enforced here (see :func:`within_joint_limits`).

    Returns
    -------
    T_base_flange : ndarray, shape (..., 4, 4)
        Pose of the flange in the base frame, metres.
    """
    robot = get_robot(robot)
    return _fk(robot, _check_q(robot, q))


def geometric_jacobian(robot: RobotModel | str, q: object) -> np.ndarray:
    """Geometric Jacobian of the flange in the base frame.

    Parameters
    ----------
    robot : RobotModel or str
        Robot model or registry name.
    q : array_like, shape (..., n)
        Joint angles in radians.

    Returns
    -------
    J : ndarray, shape (..., 6, n)
        Rows 0-2 map joint rates (rad/s) to the flange's angular velocity in the base frame
        (rad/s), rows 3-5 to the velocity of the flange origin in the base frame (m/s).
    """
    robot = get_robot(robot)
    return _jacobian_and_fk(robot, _check_q(robot, q))[0]


def within_joint_limits(robot: RobotModel | str, q: object, tol: float = 0.0) -> np.ndarray:
    """Whether each configuration lies within the joint limits (inclusive, widened by ``tol``).

    Parameters
    ----------
    robot : RobotModel or str
        Robot model or registry name.
    q : array_like, shape (..., n)
        Joint angles in radians.
    tol : float
        Slack in radians added on both sides of every range.

    Returns
    -------
    ndarray of bool, shape (...)
    """
    robot = get_robot(robot)
    q = _check_q(robot, q)
    return np.all((q >= robot.joint_lower - tol) & (q <= robot.joint_upper + tol), axis=-1)


# --------------------------------------------------------------------------------------------
# Results
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class IKResult:
    """Outcome of :func:`solve_ik` for one target pose.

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


# --------------------------------------------------------------------------------------------
# Shared solver pieces
# --------------------------------------------------------------------------------------------


def _reach_bound(robot: RobotModel) -> tuple[np.ndarray, float]:
    """A point fixed by link 1 (the shoulder) and an upper bound on the flange's distance to it.

    Every DH link translates by a vector of length sqrt(a^2 + d^2) whatever the joint angles, so
    the sum of those lengths bounds the reach (triangle inequality).
    """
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
    robot: RobotModel,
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


def _out_of_reach_reason(robot: RobotModel, T_target: np.ndarray) -> str | None:
    shoulder, reach = _reach_bound(robot)
    dist = float(np.linalg.norm(T_target[:3, 3] - shoulder))
    if dist > reach:
        return (
            f"out of workspace: the flange is {dist:.4f} m from the shoulder at "
            f"{(np.round(shoulder, 4) + 0.0).tolist()} m, beyond the reach bound of {reach:.4f} m"
        )
    return None


# --------------------------------------------------------------------------------------------
# Universal Robots closed form
# --------------------------------------------------------------------------------------------


def _ur_candidates(
    robot: RobotModel, T06: np.ndarray, theta6_ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form DH angles for a stack of wrist poses ``T06`` (N, 4, 4).

    Returns the DH angles (N, 8, 6), a validity mask (N, 8), the wrist point's distance from the
    base axis (N,) and the shoulder-wrist distance in the arm plane per branch (N, 8).
    """
    a2, a3 = robot.a[1], robot.a[2]
    d4, d6 = robot.d[3], robot.d[5]
    N = T06.shape[0]
    p05 = T06[:, :3, 3] - d6 * T06[:, :3, 2]
    r_xy = np.hypot(p05[:, 0], p05[:, 1])
    phi = np.arctan2(p05[:, 1], p05[:, 0])
    ratio = d4 / np.maximum(r_xy, 1e-300)
    shoulder_ok = np.abs(ratio) <= 1.0 + 1e-12
    # Joint 1 puts the wrist point at height d4 in frame 1: r sin(theta1 - phi) = d4.
    s = np.arcsin(np.clip(ratio, -1.0, 1.0))
    th1 = np.stack([phi + s, phi + np.pi - s], axis=1)  # (N, 2)

    # Link 1 (standard DH, a1 = 0) at the two candidate angles.
    c1, s1 = np.cos(th1), np.sin(th1)
    ca, sa = np.cos(robot.alpha[0]), np.sin(robot.alpha[0])
    T01 = np.zeros((N, 2, 4, 4))
    T01[..., 0, 0], T01[..., 0, 1], T01[..., 0, 2] = c1, -s1 * ca, s1 * sa
    T01[..., 1, 0], T01[..., 1, 1], T01[..., 1, 2] = s1, c1 * ca, -c1 * sa
    T01[..., 2, 1], T01[..., 2, 2], T01[..., 2, 3] = sa, ca, robot.d[0]
    T01[..., 3, 3] = 1.0
    T16 = invert(T01) @ T06[:, None]  # (N, 2, 4, 4)

    # R16 = Rz(theta234) Ry(-theta5) Rz(theta6): its last row is [s5 c6, -s5 s6, c5].
    r20, r21, r22 = T16[..., 2, 0], T16[..., 2, 1], T16[..., 2, 2]
    s5abs = np.hypot(r20, r21)
    th5_pos = np.arctan2(s5abs, r22)
    th5 = np.stack([th5_pos, -th5_pos], axis=-1)  # (N, 2, 2)
    sign = np.array([1.0, -1.0])
    th6 = np.arctan2(-r21[..., None] * sign, r20[..., None] * sign)
    singular = (s5abs < 1e-12)[..., None]
    th6 = np.where(singular, theta6_ref[:, None, None], th6)

    def strip_wrist(th6: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        # Remove links 6 and 5: T14 = T16 T56^-1 T45^-1; joints 2-4 then form a planar arm.
        q56 = np.zeros((N, 2, 2, 6))
        q56[..., 4] = th5 - robot.theta_offset[4]
        q56[..., 5] = th6 - robot.theta_offset[5]
        L = _link_transforms(robot, q56)
        T14 = T16[:, :, None] @ invert(L[..., 5, :, :]) @ invert(L[..., 4, :, :])
        px, py = T14[..., 0, 3], T14[..., 1, 3]
        c3 = (px**2 + py**2 - a2**2 - a3**2) / (2.0 * a2 * a3)
        return np.arctan2(T14[..., 1, 0], T14[..., 0, 0]), px, py, c3

    th234, px, py, c3 = strip_wrist(th6)
    # Near the wrist singularity theta6 trades against theta2 + theta3 + theta4, but not for
    # free: it moves frame 4 on a circle of radius d5 around the wrist point. If the elbow
    # cannot reach with the seed's theta6, turn frame 4 towards (or away from) the shoulder.
    elbow_tol = 1e-7  # a slightly out-of-range c3 is clipped; the Gauss-Newton polish finishes
    retry = (s5abs < 1e-6)[..., None] & (np.abs(c3) > 1.0 + elbow_tol)
    if retry.any():
        p15 = T16[..., :3, 3] - d6 * T16[..., :3, 2]  # (N, 2, 3), wrist point in frame 1
        too_far = np.hypot(px, py) > abs(a2) + abs(a3)
        toward = np.where(too_far, 1.0, -1.0)
        # z4 in frame 1 is (sin theta234, -cos theta234, 0); frame 4 = p15 - d5 z4.
        th234_alt = np.arctan2(toward * p15[..., None, 0], -toward * p15[..., None, 1])
        # theta6 from R16 = Rz(theta234) Ry(-theta5) Rz(theta6).
        c5_, s5_ = np.cos(th5), np.sin(th5)
        c, s_ = np.cos(th234_alt), np.sin(th234_alt)
        R16 = T16[:, :, None, :3, :3]
        Rz_inv = np.zeros(th234_alt.shape + (3, 3))
        Rz_inv[..., 0, 0], Rz_inv[..., 0, 1], Rz_inv[..., 1, 0] = c, s_, -s_
        Rz_inv[..., 1, 1], Rz_inv[..., 2, 2] = c, 1.0
        Ry = np.zeros(th5.shape + (3, 3))
        Ry[..., 0, 0], Ry[..., 0, 2], Ry[..., 2, 0] = c5_, s5_, -s5_
        Ry[..., 2, 2], Ry[..., 1, 1] = c5_, 1.0
        R = Ry @ Rz_inv @ R16  # Ry(theta5) Rz(-theta234) R16 = Rz(theta6)
        th6 = np.where(retry, np.arctan2(R[..., 1, 0], R[..., 0, 0]), th6)
        th234_r, px_r, py_r, c3_r = strip_wrist(th6)
        th234, px, py, c3 = (
            np.where(retry, x, y)
            for x, y in ((th234_r, th234), (px_r, px), (py_r, py), (c3_r, c3))
        )
    dist = np.hypot(px, py)
    elbow_ok = np.abs(c3) <= 1.0 + elbow_tol
    th3_pos = np.arccos(np.clip(c3, -1.0, 1.0))
    th3 = np.stack([th3_pos, -th3_pos], axis=-1)  # (N, 2, 2, 2)
    th2 = np.arctan2(py, px)[..., None] - np.arctan2(a3 * np.sin(th3), a2 + a3 * np.cos(th3))
    th4 = th234[..., None] - th2 - th3

    shape = (N, 2, 2, 2)
    theta = np.stack(
        [
            np.broadcast_to(th1[:, :, None, None], shape),
            th2,
            th3,
            th4,
            np.broadcast_to(th5[..., None], shape),
            np.broadcast_to(th6[..., None], shape),
        ],
        axis=-1,
    ).reshape(N, 8, 6)
    valid = np.broadcast_to(shoulder_ok[:, None, None, None] & elbow_ok[..., None], shape)
    valid = valid.reshape(N, 8)
    dist8 = np.broadcast_to(dist[..., None], shape).reshape(N, 8)
    return theta, valid, r_xy, dist8


def _choose_turns(
    q: np.ndarray, lower: np.ndarray, upper: np.ndarray, ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Shift each joint by a multiple of 2 pi into its limits, as close to ``ref`` as possible.

    Returns the shifted angles and a mask of rows for which every joint fits.
    """
    k_min = np.ceil((lower - _LIMIT_SLACK - q) / _TWO_PI)
    k_max = np.floor((upper + _LIMIT_SLACK - q) / _TWO_PI)
    # |q + 2 pi k - ref| is convex in k, so the clipped rounded optimum is the best feasible k.
    k = np.clip(np.round((ref - q) / _TWO_PI), k_min, k_max)
    fits = np.all(k_min <= k_max, axis=-1)
    return np.clip(q + _TWO_PI * k, lower, upper), fits


def _solve_ur(
    robot: RobotModel,
    T_target: np.ndarray,
    theta: np.ndarray,
    valid: np.ndarray,
    r_xy: float,
    dist: np.ndarray,
    ref: np.ndarray,
    position_tol: float,
    rotation_tol: float,
) -> IKResult:
    """Finish the closed form for one pose: polish, deduplicate, fit the limits, verdict."""
    n = robot.n_joints
    empty = np.zeros((0, n))
    d4 = robot.d[3]
    a2, a3 = abs(robot.a[1]), abs(robot.a[2])
    if not valid.any():
        if abs(d4) > r_xy:
            reason = (
                f"out of workspace: the wrist point is {r_xy:.4f} m from the base axis, closer "
                f"than the shoulder offset |d4| = {abs(d4):.4f} m"
            )
        else:
            reason = (
                f"out of workspace: the arm would need {float(dist.min()):.4f} m between "
                f"shoulder and wrist in the arm plane, but its links span "
                f"[{abs(a2 - a3):.4f}, {a2 + a3:.4f}] m"
            )
        bound = _out_of_reach_reason(robot, T_target)
        return IKResult(False, None, empty, np.nan, np.nan, bound or reason, "ur_analytic")

    q = theta[valid] - robot.theta_offset
    inf = np.full(n, np.inf)
    q = _gauss_newton_polish(robot, T_target, q, -inf, inf)
    q = (q + np.pi) % _TWO_PI - np.pi
    q = _unique_rows(q, 1e-6, periodic=True)
    pos, rot = _pose_errors(T_target, _fk(robot, q))
    exact = (pos <= position_tol) & (rot <= rotation_tol)
    q, pos, rot = q[exact], pos[exact], rot[exact]
    if q.shape[0] == 0:
        return IKResult(
            False,
            None,
            empty,
            np.nan,
            np.nan,
            "no solution found: the closed-form candidates do not reproduce the pose "
            f"(position_tol = {position_tol:.1e} m, rotation_tol = {rotation_tol:.1e} rad)",
            "ur_analytic",
        )
    shifted, fits = _choose_turns(q, robot.joint_lower, robot.joint_upper, ref)
    if not fits.any():
        bad = np.flatnonzero(
            (np.ceil((robot.joint_lower - _LIMIT_SLACK - q[0]) / _TWO_PI))
            > np.floor((robot.joint_upper + _LIMIT_SLACK - q[0]) / _TWO_PI)
        )
        j = int(bad[0])
        reason = (
            f"joint limits: {q.shape[0]} solution(s) reach the pose but none is within the "
            f"joint limits (e.g. joint {j} = {q[0, j]:.4f} rad (mod 2 pi) outside "
            f"[{robot.joint_lower[j]:.4f}, {robot.joint_upper[j]:.4f}])"
        )
        return IKResult(False, None, empty, float(pos[0]), float(rot[0]), reason, "ur_analytic")
    sols = _sort_by_reference(shifted[fits], ref)
    pos, rot = _pose_errors(T_target, _fk(robot, sols[0]))
    return IKResult(True, sols[0], sols, float(pos), float(rot), None, "ur_analytic")


# --------------------------------------------------------------------------------------------
# Numerical solver
# --------------------------------------------------------------------------------------------

_PRIMES = (2, 3, 5, 7, 11, 13, 17, 19, 23, 29, 31, 37, 41, 43, 47, 53)


def _halton(count: int, dim: int) -> np.ndarray:
    """First ``count`` points (from index 1) of the Halton sequence in [0, 1)^dim."""
    if dim > len(_PRIMES):
        raise HandEyeError(f"deterministic IK starts support up to {len(_PRIMES)} joints")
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
    robot: RobotModel,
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
    robot: RobotModel,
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
    robot: RobotModel,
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


# --------------------------------------------------------------------------------------------
# Public IK API
# --------------------------------------------------------------------------------------------


def _check_options(
    position_tol: float, rotation_tol: float, n_det: int, n_rand: int, max_iter: int
) -> None:
    for name, val in (("position_tol", position_tol), ("rotation_tol", rotation_tol)):
        if not (np.isfinite(val) and val > 0):
            raise HandEyeError(f"{name}: expected a positive finite number, got {val!r}")
    for name, val, least in (
        ("n_deterministic_starts", n_det, 0),
        ("n_random_starts", n_rand, 0),
        ("max_iterations", max_iter, 1),
    ):
        if int(val) != val or val < least:
            raise HandEyeError(f"{name}: expected an integer >= {least}, got {val!r}")


def solve_ik(
    robot: RobotModel | str,
    T_base_flange: object,
    q_seed: object | None = None,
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
    robot : RobotModel or str
        Robot model or registry name. ``robot.ik_method`` selects the closed form
        (``"ur_analytic"``) or the numerical solver (``"numeric"``).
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
    robot: RobotModel,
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
    if robot.ik_method == "ur_analytic":
        if ur_cache is None:
            T06 = T @ invert(robot.T_last_flange)
            theta, valid, r_xy, dist = _ur_candidates(
                robot, T06[None], np.array([ref[5] + robot.theta_offset[5]])
            )
            ur_cache = (theta[0], valid[0], float(r_xy[0]), dist[0])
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


def inverse_kinematics(
    robot: RobotModel | str,
    T_base_flange: object,
    q_seed: object | None = None,
    rng: np.random.Generator | None = None,
    **options: float,
) -> np.ndarray:
    """All joint solutions within the limits that put the flange at ``T_base_flange``.

    Parameters
    ----------
    robot : RobotModel or str
        Robot model or registry name.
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
    robot: RobotModel | str,
    T_base_flange: object,
    q_seed: object | None = None,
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
    robot : RobotModel or str
        Robot model or registry name.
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
    if robot.ik_method == "ur_analytic" and N > 0:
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
