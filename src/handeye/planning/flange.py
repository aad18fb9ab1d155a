"""Robot flange poses that realise planned camera poses, for both setups.

A plan gives camera poses over the board, ``T_target_cam``. To drive the robot there the planner
needs the fixed transforms of the setup, at least roughly (from CAD or a previous calibration):

* eye-in-hand (camera on the flange): X = ``T_flange_cam``, Y = ``T_base_target`` (the board fixed
  in the robot base). The chain ``T_base_target = T_base_flange @ T_flange_cam @ T_cam_target``
  gives ``T_base_flange = Y @ T_target_cam @ inv(X)`` (the paper's ``T6 = Tg Tc^-1 X^-1``).
* eye-to-hand (camera fixed, board on the flange): X = ``T_base_cam``, Y = ``T_flange_target``.
  ``T_base_cam = T_base_flange @ T_flange_target @ T_target_cam`` gives
  ``T_base_flange = X @ inv(T_target_cam) @ inv(Y)``: the board is moved so that the fixed camera
  sees it from the planned relative viewpoints.

These are the same relations :func:`handeye.simulation.simulate_capture` uses.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.geometry.checks import check_transform, check_transforms
from handeye.geometry.se3 import invert
from handeye.setup import Setup

__all__ = ["camera_poses_from_flange", "flange_poses_from_camera"]


def flange_poses_from_camera(
    T_target_cam: ArrayLike, X: ArrayLike, Y: ArrayLike, setup: Setup | str = Setup.EYE_IN_HAND
) -> NDArray[np.float64]:
    """Flange poses in the robot base that put the camera at the planned poses over the board.

    Parameters
    ----------
    T_target_cam : array_like, shape (N, 4, 4)
        Planned camera poses in the board frame, metres (e.g. :func:`plan_star`).
    X : array_like, shape (4, 4)
        Rough hand-eye transform: ``T_flange_cam`` (eye-in-hand) or ``T_base_cam``
        (eye-to-hand), metres.
    Y : array_like, shape (4, 4)
        ``T_base_target`` (eye-in-hand: the board in the robot base) or ``T_flange_target``
        (eye-to-hand: the board on the flange), metres.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}

    Returns
    -------
    T_base_flange : ndarray, shape (N, 4, 4)
        Pose of the flange in the robot base for each view, metres.

    Raises
    ------
    InvalidPoseError
        Malformed transforms or an unknown setup.
    """
    setup = Setup.parse(setup)
    T = check_transforms(T_target_cam, "T_target_cam")
    X = check_transform(X, "X")
    Y = check_transform(Y, "Y")
    if setup == "eye_in_hand":
        return Y @ T @ invert(X)
    return X @ invert(T) @ invert(Y)


def camera_poses_from_flange(
    T_base_flange: ArrayLike, X: ArrayLike, Y: ArrayLike, setup: Setup | str = Setup.EYE_IN_HAND
) -> NDArray[np.float64]:
    """Camera poses in the board frame (N, 4, 4) from flange poses: the inverse of
    :func:`flange_poses_from_camera`, with the same X, Y and setup (metres)."""
    setup = Setup.parse(setup)
    F = check_transforms(T_base_flange, "T_base_flange")
    X = check_transform(X, "X")
    Y = check_transform(Y, "Y")
    if setup == "eye_in_hand":
        return invert(Y) @ F @ X
    return invert(Y) @ invert(F) @ X
