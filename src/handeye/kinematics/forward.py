"""Forward kinematics and the geometric Jacobian of a serial arm, from its DH table (or the
chain of a URDF arm, :meth:`handeye.kinematics.Robot.joint_frames`).

Frames and units: ``T_base_flange`` is the pose of the flange in the robot base (frame 0 of the
DH table), in metres; joint angles ``q`` are in radians, one column per joint. Jacobians and pose
errors are twists ``[omega, v]`` (rotation first) in the base frame: ``omega`` is the rotation
vector of ``R_base_target @ R_base_flange^T`` and ``v`` the flange origin's displacement.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from handeye.errors import InvalidPoseError
from handeye.geometry.checks import check_transform, check_transforms
from handeye.geometry.se3 import pose_distance
from handeye.geometry.so3 import rotvec_from_matrix
from handeye.kinematics.robots import Robot, RobotModel, get_robot


def _check_q(robot: Robot, q: ArrayLike, name: str = "q", exact: bool = False) -> np.ndarray:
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


def _check_poses(T: ArrayLike, name: str, single: bool) -> np.ndarray:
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


def _chain(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Joint-axis frames (..., n, 4, 4) (z = axis, origin on it) and ``T_base_flange``."""
    if not isinstance(robot, RobotModel):
        return robot.joint_frames(q)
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


def _fk(robot: Robot, q: np.ndarray) -> np.ndarray:
    return _chain(robot, q)[1]


def _jacobian_and_fk(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    axes, T_flange = _chain(robot, q)
    z = axes[..., :3, 2]
    o = axes[..., :3, 3]
    p = T_flange[..., None, :3, 3]
    J = np.swapaxes(np.concatenate([z, np.cross(z, p - o)], axis=-1), -1, -2)  # (..., 6, m)
    E = robot.joint_coupling
    return (J if E is None else J @ E), T_flange


def forward_kinematics(robot: Robot | str, q: ArrayLike) -> np.ndarray:
    """Pose of the flange in the robot base for joint angles ``q``.

    Parameters
    ----------
    robot : Robot or str
        Robot model (a DH :class:`RobotModel` or a URDF arm) or registry name (``"ur5e"``,
        ``"panda"``).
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


def geometric_jacobian(robot: Robot | str, q: ArrayLike) -> np.ndarray:
    """Geometric Jacobian of the flange in the base frame.

    Parameters
    ----------
    robot : Robot or str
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


def within_joint_limits(robot: Robot | str, q: ArrayLike, tol: float = 0.0) -> np.ndarray:
    """Whether each configuration lies within the joint limits (inclusive, widened by ``tol``).

    Parameters
    ----------
    robot : Robot or str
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
