"""Closed forms for AX = YB: robot-world and hand-eye calibration at once (Shah; Li, Wang, Wu).

M. Shah, "Solving the robot-world/hand-eye calibration problem using the Kronecker product",
J. Mechanisms and Robotics 5(3):031007, 2013.
A. Li, L. Wang and D. Wu, "Simultaneous robot-world and hand-eye calibration using
dual-quaternions and Kronecker product", Int. J. Physical Sciences 5(10):1530-1536, 2010.

Mapping, in OpenCV's ``calibrateRobotWorldHandEye`` form ``P_i @ U = V @ Q_i`` per view:
P_i = the target pose in the camera (``world2cam``), Q_i = the base pose in the hand
(``base2gripper``), U = ``base2world``, V = ``gripper2cam``. :mod:`handeye.calibration` maps the
frames: for eye-in-hand with ``T_base_flange[i] @ X @ T_cam_target[i] = Y``, P = T_cam_target,
Q = inv(T_base_flange), U = inv(Y) and V = inv(X).
"""

from __future__ import annotations

import warnings

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeWarning
from handeye.geometry.se3 import make_transform
from handeye.solvers.scale_fit import SCALE_CONDITION, looks_scaled
from handeye.solvers.scaled import SCALE_TOLERANCE, block_scale, normalize_rotation


def solve_shah(
    P: NDArray[np.float64], Q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(U, V), each (4, 4), of P[i] @ U = V @ Q[i] by Shah's Kronecker method; metres.

    The rotations come from the top singular pair of ``sum kron(R_Q, R_P)`` (column-major
    vectorisation), the translations from one 6-unknown least squares.
    """
    n = len(P)
    RP, RQ = P[:, :3, :3], Q[:, :3, :3]
    K = (
        (RQ.reshape(n, 9).T @ RP.reshape(n, 9))
        .reshape(3, 3, 3, 3)
        .transpose(0, 2, 1, 3)
        .reshape(9, 9)
    )
    Uk, _, Vt = np.linalg.svd(K)
    RU = normalize_rotation(Vt[0].reshape(3, 3).T)
    RV = normalize_rotation(Uk[:, 0].reshape(3, 3).T)
    tU, tV = _translations(P, Q, RV)
    return make_transform(RU, tU), make_transform(RV, tV)


def _translations(
    P: NDArray[np.float64], Q: NDArray[np.float64], RV: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Least-squares (t_U, t_V) of ``R_P t_U + t_P = R_V t_Q + t_V`` for a fixed rotation R_V."""
    n = len(P)
    C = np.zeros((n, 3, 6))
    C[:, :, :3] = -P[:, :3, :3]
    C[:, :, 3:] = np.eye(3)
    d = P[:, :3, 3] - Q[:, :3, 3] @ RV.T
    # asarray: numpy's stub types lstsq's solution as `floating` on some Python targets.
    x = np.asarray(
        np.linalg.lstsq(C.reshape(3 * n, 6), d.reshape(3 * n), rcond=None)[0], dtype=np.float64
    )
    return x[:3], x[3:]


def solve_li(
    P: NDArray[np.float64], Q: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(U, V), each (4, 4), of P[i] @ U = V @ Q[i] by Li, Wang and Wu's linear system; metres.

    Unknowns [vec(R_U), vec(R_V), t_U, t_V] (row-major vec), eq. (19), solved jointly in least
    squares; the rotation blocks are then projected onto SO(3). Blocks off unit scale (beyond
    :data:`~handeye.solvers.scaled.SCALE_TOLERANCE`): camera translations (P's) of another
    scale, when one common factor fits them far better
    (:func:`~handeye.solvers.scale_fit.looks_scaled`), keep the joint solution with its
    translations divided by the block's factor (metric); otherwise the motions leave the scale
    free, and rotations and translations are re-solved in two steps, with a warning.
    """
    n = len(P)
    RP, tP = P[:, :3, :3], P[:, :3, 3]
    RQ, tQ = Q[:, :3, :3], Q[:, :3, 3]
    eye3 = np.eye(3)
    M = np.zeros((n, 12, 24))
    M[:, :9, :9] = np.einsum("kij,ab->kiajb", RP, eye3).reshape(n, 9, 9)
    M[:, :9, 9:18] = -np.einsum("ij,kba->kiajb", eye3, RQ).reshape(n, 9, 9)
    M[:, 9:, 9:18] = np.einsum("ij,kb->kijb", eye3, tQ).reshape(n, 3, 9)
    M[:, 9:, 18:21] = -RP
    M[:, 9:, 21:24] = eye3
    rhs = np.zeros((n, 12))
    rhs[:, 9:] = tP
    A = M.reshape(12 * n, 24)
    x: NDArray[np.float64]
    x, *_ = np.linalg.lstsq(  # type: ignore[assignment]  # stub: float64 in, `floating` out
        A, rhs.reshape(12 * n), rcond=None
    )
    bu, bv = x[:9].reshape(3, 3), x[9:18].reshape(3, 3)
    su, sv = block_scale(bu), block_scale(bv)
    if max(abs(su - 1.0), abs(sv - 1.0)) <= SCALE_TOLERANCE:
        return (
            make_transform(normalize_rotation(bu), x[18:21]),
            make_transform(normalize_rotation(bv), x[21:24]),
        )
    # As in Andreff's method: with every motion about one common point the joint system leaves
    # the rotations' scale free. Rotations from the homogeneous rotation rows' null vector, then
    # the translations by least squares (Shah's translation step).
    rot_rows = M[:, :9, :18].reshape(9 * n, 18)
    _, _, Vt = np.linalg.svd(rot_rows, full_matrices=False)
    RU = normalize_rotation(Vt[-1, :9].reshape(3, 3))
    RV = normalize_rotation(Vt[-1, 9:].reshape(3, 3))
    if looks_scaled(*_scale_fit(P, Q, RV))[0]:
        # Camera translations of another scale, which the blocks absorb (both are the true
        # rotations over the factor, and so are the translations): the joint solve, rescaled.
        return (
            make_transform(normalize_rotation(bu), x[18:21] / sv),
            make_transform(normalize_rotation(bv), x[21:24] / sv),
        )
    warnings.warn(
        f"li: the joint linear system does not fix the rotations' scale (blocks {su:.3g}, "
        f"{sv:.3g}, expected 1), as when the motions rotate about a common point or the data "
        "hold outliers; rotations taken from the rotation equations alone and translations "
        "re-solved",
        HandEyeWarning,
        stacklevel=3,
    )
    tU, tV = _translations(P, Q, RV)
    return make_transform(RU, tU), make_transform(RV, tV)


def _scale_fit(
    P: NDArray[np.float64], Q: NDArray[np.float64], RV: NDArray[np.float64]
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """(s (1,), residual sums of squares (1, 3)) of the least squares of
    ``R_P t_U + s t_P = R_V t_Q + t_V`` over (t_U, t_V): with s = 1, with the best s, with
    s = 0 (the view form of :func:`handeye.solvers.scale_fit.fit_scale`; NaN when s is not
    determined)."""
    n = len(P)
    C = np.zeros((n, 3, 7))
    C[:, :, :3] = P[:, :3, :3]
    C[:, :, 3:6] = -np.eye(3)
    C[:, :, 6] = P[:, :3, 3]
    A, d = C.reshape(3 * n, 7), (Q[:, :3, 3] @ RV.T).reshape(3 * n)
    ev = np.linalg.eigvalsh(A.T @ A)
    if ev[0] <= SCALE_CONDITION * ev[-1]:
        return np.full(1, np.nan), np.full((1, 3), np.nan)
    fits = [
        (cols, target, np.linalg.lstsq(cols, target, rcond=None)[0])
        for cols, target in ((A[:, :6], d - A[:, 6]), (A, d), (A[:, :6], d))
    ]
    res = np.array([[float(np.sum((c @ x - t) ** 2)) for c, t, x in fits]])
    return np.array([fits[1][2][6]]), res
