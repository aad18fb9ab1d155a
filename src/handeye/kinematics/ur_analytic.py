"""Closed-form inverse kinematics of the Universal Robots e-Series geometry (UR3e/UR5e/UR10e).

The closed form of Hawkins, "Analytic inverse kinematics for the Universal Robots UR-5/UR-10
arms" (2013). With ``p05 = p06 - d6 z6`` the wrist point,
``theta1 = atan2(p05y, p05x) + {asin, pi - asin}(d4 / |p05_xy|)``; in frame 1 the rotation is
``R16 = Rz(theta2 + theta3 + theta4) Ry(-theta5) Rz(theta6)``, which gives ``theta5`` (two
signs) and ``theta6``; joints 2-4 are then a planar two-link problem (two elbow signs). This
yields up to 8 solutions, distinct modulo 2 pi. At the wrist singularity (``sin theta5 = 0``)
only ``theta6 + theta2 + theta3 + theta4`` is determined and ``theta6`` is set from the seed.
Each solution is polished by Gauss-Newton steps to machine precision.
"""

from __future__ import annotations

import numpy as np

from handeye.geometry.se3 import invert
from handeye.kinematics.forward import _fk, _link_transforms, _pose_errors
from handeye.kinematics.ik_common import (
    _LIMIT_SLACK,
    _TWO_PI,
    IKResult,
    _gauss_newton_polish,
    _out_of_reach_reason,
    _sort_by_reference,
    _unique_rows,
)
from handeye.kinematics.robots import RobotModel

#: A slightly out-of-range elbow cosine is clipped; the Gauss-Newton polish finishes the job.
_ELBOW_TOL = 1e-7


def _ur_candidates(
    robot: RobotModel, T06: np.ndarray, theta6_ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Closed-form DH angles for a stack of wrist poses ``T06`` (N, 4, 4).

    Returns the DH angles (N, 8, 6), a validity mask (N, 8), the wrist point's distance from the
    base axis (N,) and the shoulder-wrist distance in the arm plane per branch (N, 8).
    """
    th1, shoulder_ok, r_xy = _shoulder_angles(robot, T06)
    T16 = invert(_link1(robot, th1)) @ T06[:, None]  # (N, 2, 4, 4)
    th5, th6, s5abs = _wrist_angles(T16, theta6_ref)
    th234, px, py, c3 = _strip_wrist(robot, T16, th5, th6)
    # Near the wrist singularity theta6 trades against theta2 + theta3 + theta4, but not for
    # free: it moves frame 4 on a circle of radius d5 around the wrist point. If the elbow
    # cannot reach with the seed's theta6, turn frame 4 towards (or away from) the shoulder.
    retry = (s5abs < 1e-6)[..., None] & (np.abs(c3) > 1.0 + _ELBOW_TOL)
    if retry.any():
        th6 = np.where(retry, _theta6_turning_frame4(robot, T16, th5, px, py), th6)
        th234_r, px_r, py_r, c3_r = _strip_wrist(robot, T16, th5, th6)
        th234, px, py, c3 = (
            np.where(retry, x, y)
            for x, y in ((th234_r, th234), (px_r, px), (py_r, py), (c3_r, c3))
        )
    th2, th3, th4, elbow_ok = _elbow_angles(robot, th234, px, py, c3)
    shape = th2.shape  # (N, 2, 2, 2): shoulder, wrist, elbow branches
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
    ).reshape(-1, 8, 6)
    valid = np.broadcast_to(shoulder_ok[:, None, None, None] & elbow_ok[..., None], shape)
    dist8 = np.broadcast_to(np.hypot(px, py)[..., None], shape).reshape(-1, 8)
    return theta, valid.reshape(-1, 8), r_xy, dist8


def _shoulder_angles(
    robot: RobotModel, T06: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two theta1 (N, 2), whether they exist (N,), the wrist point's distance from the
    base axis (N,)."""
    d4, d6 = robot.d[3], robot.d[5]
    p05 = T06[:, :3, 3] - d6 * T06[:, :3, 2]
    r_xy = np.hypot(p05[:, 0], p05[:, 1])
    phi = np.arctan2(p05[:, 1], p05[:, 0])
    ratio = d4 / np.maximum(r_xy, 1e-300)
    shoulder_ok = np.abs(ratio) <= 1.0 + 1e-12
    # Joint 1 puts the wrist point at height d4 in frame 1: r sin(theta1 - phi) = d4.
    s = np.arcsin(np.clip(ratio, -1.0, 1.0))
    th1 = np.stack([phi + s, phi + np.pi - s], axis=1)
    return th1, shoulder_ok, r_xy


def _link1(robot: RobotModel, th1: np.ndarray) -> np.ndarray:
    """Link 1's transform (standard DH, a1 = 0) at the angles ``th1`` (N, 2): (N, 2, 4, 4)."""
    c1, s1 = np.cos(th1), np.sin(th1)
    ca, sa = np.cos(robot.alpha[0]), np.sin(robot.alpha[0])
    T01 = np.zeros(th1.shape + (4, 4))
    T01[..., 0, 0], T01[..., 0, 1], T01[..., 0, 2] = c1, -s1 * ca, s1 * sa
    T01[..., 1, 0], T01[..., 1, 1], T01[..., 1, 2] = s1, c1 * ca, -c1 * sa
    T01[..., 2, 1], T01[..., 2, 2], T01[..., 2, 3] = sa, ca, robot.d[0]
    T01[..., 3, 3] = 1.0
    return T01


def _wrist_angles(
    T16: np.ndarray, theta6_ref: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The two theta5 and their theta6 (N, 2, 2) from ``R16``, and ``|sin theta5|`` (N, 2);
    at the wrist singularity theta6 is the seed's ``theta6_ref`` (N,)."""
    # R16 = Rz(theta234) Ry(-theta5) Rz(theta6): its last row is [s5 c6, -s5 s6, c5].
    r20, r21, r22 = T16[..., 2, 0], T16[..., 2, 1], T16[..., 2, 2]
    s5abs = np.hypot(r20, r21)
    th5_pos = np.arctan2(s5abs, r22)
    th5 = np.stack([th5_pos, -th5_pos], axis=-1)
    sign = np.array([1.0, -1.0])
    th6 = np.arctan2(-r21[..., None] * sign, r20[..., None] * sign)
    singular = (s5abs < 1e-12)[..., None]
    th6 = np.where(singular, theta6_ref[:, None, None], th6)
    return th5, th6, s5abs


def _strip_wrist(
    robot: RobotModel, T16: np.ndarray, th5: np.ndarray, th6: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """The planar arm of joints 2-4 left by removing links 6 and 5: ``theta2 + theta3 +
    theta4``, frame 4's position (px, py) in frame 1 and the elbow cosine, each (N, 2, 2)."""
    a2, a3 = robot.a[1], robot.a[2]
    # T14 = T16 T56^-1 T45^-1.
    q56 = np.zeros(th5.shape + (6,))
    q56[..., 4] = th5 - robot.theta_offset[4]
    q56[..., 5] = th6 - robot.theta_offset[5]
    L = _link_transforms(robot, q56)
    T14 = T16[:, :, None] @ invert(L[..., 5, :, :]) @ invert(L[..., 4, :, :])
    px, py = T14[..., 0, 3], T14[..., 1, 3]
    c3 = (px**2 + py**2 - a2**2 - a3**2) / (2.0 * a2 * a3)
    return np.arctan2(T14[..., 1, 0], T14[..., 0, 0]), px, py, c3


def _theta6_turning_frame4(
    robot: RobotModel, T16: np.ndarray, th5: np.ndarray, px: np.ndarray, py: np.ndarray
) -> np.ndarray:
    """Near the wrist singularity: the theta6 (N, 2, 2) that turns frame 4 towards the shoulder
    (when the elbow is too far) or away from it (too near)."""
    a2, a3 = robot.a[1], robot.a[2]
    p15 = T16[..., :3, 3] - robot.d[5] * T16[..., :3, 2]  # (N, 2, 3), wrist point in frame 1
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
    return np.arctan2(R[..., 1, 0], R[..., 0, 0])


def _elbow_angles(
    robot: RobotModel, th234: np.ndarray, px: np.ndarray, py: np.ndarray, c3: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """theta2, theta3, theta4 of the planar arm for both elbow signs (N, 2, 2, 2), and whether
    the elbow reaches (N, 2, 2)."""
    a2, a3 = robot.a[1], robot.a[2]
    elbow_ok = np.abs(c3) <= 1.0 + _ELBOW_TOL
    th3_pos = np.arccos(np.clip(c3, -1.0, 1.0))
    th3 = np.stack([th3_pos, -th3_pos], axis=-1)
    th2 = np.arctan2(py, px)[..., None] - np.arctan2(a3 * np.sin(th3), a2 + a3 * np.cos(th3))
    th4 = th234[..., None] - th2 - th3
    return th2, th3, th4, elbow_ok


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
    if not valid.any():
        reason = _out_of_reach_reason(robot, T_target) or _workspace_reason(robot, r_xy, dist)
        return IKResult(False, None, empty, np.nan, np.nan, reason, "ur_analytic")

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
        reason = _joint_limits_reason(robot, q)
        return IKResult(False, None, empty, float(pos[0]), float(rot[0]), reason, "ur_analytic")
    sols = _sort_by_reference(shifted[fits], ref)
    pos, rot = _pose_errors(T_target, _fk(robot, sols[0]))
    return IKResult(True, sols[0], sols, float(pos), float(rot), None, "ur_analytic")


def _workspace_reason(robot: RobotModel, r_xy: float, dist: np.ndarray) -> str:
    """Why no closed-form branch exists: the shoulder offset or the arm's reach."""
    d4 = robot.d[3]
    a2, a3 = abs(robot.a[1]), abs(robot.a[2])
    if abs(d4) > r_xy:
        return (
            f"out of workspace: the wrist point is {r_xy:.4f} m from the base axis, closer "
            f"than the shoulder offset |d4| = {abs(d4):.4f} m"
        )
    return (
        f"out of workspace: the arm would need {float(dist.min()):.4f} m between "
        f"shoulder and wrist in the arm plane, but its links span "
        f"[{abs(a2 - a3):.4f}, {a2 + a3:.4f}] m"
    )


def _joint_limits_reason(robot: RobotModel, q: np.ndarray) -> str:
    """Why none of the solutions ``q`` (K, n) fits the limits, naming the first joint of the
    first solution that no turn of 2 pi brings inside."""
    bad = np.flatnonzero(
        (np.ceil((robot.joint_lower - _LIMIT_SLACK - q[0]) / _TWO_PI))
        > np.floor((robot.joint_upper + _LIMIT_SLACK - q[0]) / _TWO_PI)
    )
    j = int(bad[0])
    return (
        f"joint limits: {q.shape[0]} solution(s) reach the pose but none is within the "
        f"joint limits (e.g. joint {j} = {q[0, j]:.4f} rad (mod 2 pi) outside "
        f"[{robot.joint_lower[j]:.4f}, {robot.joint_upper[j]:.4f}])"
    )
