"""Drop-in replacements for OpenCV's ``calibrateHandEye`` and ``calibrateRobotWorldHandEye``.

Same arguments, same meaning, same outputs (``R`` (3, 3) and ``t`` (3, 1), float64), and the same
all-pairs motions in OpenCV's order, so results agree with OpenCV's to rounding wherever OpenCV
is right. The differences are deliberate: bad input raises a :class:`~handeye.HandEyeError`
naming the view instead of an assertion or NaN, degenerate motions raise
:class:`~handeye.DegenerateMotionError` instead of returning garbage, and quaternion signs are
made consistent.

OpenCV's names read ``a2b`` = the pose of frame a in frame b (it maps a-coordinates to b):
``gripper2base`` is our ``T_base_flange``, ``target2cam`` is ``T_cam_target`` and the result
``cam2gripper`` is ``T_flange_cam``. For eye-to-hand, OpenCV's recipe is to pass ``base2gripper``
in the ``gripper2base`` slot and read ``cam2base`` from the output; that works here too. The
frame-explicit :func:`handeye.calibrate` does that inversion for you.
"""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from functools import lru_cache
from typing import cast

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidPoseError
from handeye.geometry.checks import check_pose_pairs, check_rotations, warn_if_millimetres
from handeye.geometry.se3 import invert, make_transform
from handeye.geometry.so3 import matrix_from_rotvec
from handeye.setup import Setup
from handeye.solvers.diagnostics import diagnose_motions, require_solvable
from handeye.solvers.motions import motions_from_parts, motions_from_poses
from handeye.solvers.registry import MotionSolver, PoseSolver, get_solver
from handeye.solvers.tsai import OPENCV_P_WINDOW, solve_tsai


def _rotations(R: ArrayLike | Sequence[ArrayLike], name: str) -> NDArray[np.float64]:
    """3x3 matrices or Rodrigues vectors (3,), (3, 1), (1, 3), one per view, as (N, 3, 3)."""
    try:
        arr = np.asarray(R, dtype=float)
    except (TypeError, ValueError):
        arr = None  # ragged: fall through to the per-view loop, which names the bad view
    if arr is not None and arr.size == 0:
        raise InvalidPoseError(f"{name}: no views (an empty list); at least 3 are needed")
    if arr is not None and arr.ndim == 3 and arr.shape[1:] == (3, 3):
        return arr
    if arr is not None and arr.ndim in (2, 3) and arr[0].size == 3:
        return matrix_from_rotvec(arr.reshape(len(arr), 3))
    try:
        # A non-iterable R raises TypeError here, which is reported below.
        items = [np.asarray(r, dtype=float) for r in cast(Iterable[ArrayLike], R)]
    except (TypeError, ValueError) as exc:
        raise InvalidPoseError(f"{name}: cannot be read as numeric arrays ({exc})") from None
    out = np.empty((len(items), 3, 3))
    for i, r in enumerate(items):
        if r.shape == (3, 3):
            out[i] = r
        elif r.size == 3 and r.ndim <= 2:
            out[i] = matrix_from_rotvec(r.reshape(3))
        else:
            raise InvalidPoseError(
                f"{name}[{i}]: expected a 3x3 rotation matrix or a 3x1 Rodrigues vector, "
                f"got shape {r.shape}"
            )
    return out


def _translations(t: ArrayLike | Sequence[ArrayLike], name: str) -> NDArray[np.float64]:
    try:
        arr = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is not None and arr.ndim in (2, 3) and arr.shape[1:] in ((3,), (3, 1), (1, 3)):
        return arr.reshape(len(arr), 3)
    try:
        # A non-iterable t raises TypeError here, which is reported below.
        items = [np.asarray(v, dtype=float) for v in cast(Iterable[ArrayLike], t)]
    except (TypeError, ValueError) as exc:
        raise InvalidPoseError(f"{name}: cannot be read as numeric arrays ({exc})") from None
    out = np.empty((len(items), 3))
    for i, v in enumerate(items):
        if v.size != 3 or v.ndim > 2:
            raise InvalidPoseError(f"{name}[{i}]: expected a 3x1 translation, got {v.shape}")
        out[i] = v.reshape(3)
    return out


def _parts(
    R: ArrayLike | Sequence[ArrayLike],
    t: ArrayLike | Sequence[ArrayLike],
    r_name: str,
    t_name: str,
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """Validated rotations (N, 3, 3) and translations (N, 3) of OpenCV-style pose lists."""
    Rs = check_rotations(_rotations(R, r_name), r_name)
    ts = _translations(t, t_name)
    if len(Rs) != len(ts):
        raise InvalidPoseError(
            f"{r_name} and {t_name} must have one entry per view, got {len(Rs)} and {len(ts)}"
        )
    if not np.isfinite(ts).all():
        i = int(np.argmax(~np.isfinite(ts).all(axis=1)))
        raise InvalidPoseError(f"{t_name}[{i}]: contains non-finite values (NaN or inf)")
    warn_if_millimetres(ts, t_name)
    return Rs, ts


def _poses(
    R: ArrayLike | Sequence[ArrayLike],
    t: ArrayLike | Sequence[ArrayLike],
    r_name: str,
    t_name: str,
) -> NDArray[np.float64]:
    return make_transform(*_parts(R, t, r_name, t_name))


@lru_cache(maxsize=32)
def _opencv_pairs(n: int) -> NDArray[np.int64]:
    # OpenCV forms Hg_ij = inv(Hg[j]) Hg[i], Hc_ij = Hc[j] inv(Hc[i]) for i < j: our pair (j, i).
    i, j = np.triu_indices(n, k=1)
    p = np.stack([j, i], axis=1).astype(np.int64)
    p.flags.writeable = False
    return p


def calibrate_hand_eye(
    R_gripper2base: ArrayLike,
    t_gripper2base: ArrayLike,
    R_target2cam: ArrayLike,
    t_target2cam: ArrayLike,
    method: str | int = "tsai",
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """OpenCV-compatible ``calibrateHandEye``: returns ``(R_cam2gripper, t_cam2gripper)``.

    Parameters
    ----------
    R_gripper2base : sequence of (3, 3) or (3,) / (3, 1) Rodrigues vectors
        Rotation of the flange pose in the robot base (``T_base_flange``), per view.
    t_gripper2base : sequence of (3,) or (3, 1)
        Flange position in the base, per view (metres, or any unit used consistently).
    R_target2cam, t_target2cam : sequences
        Target pose in the camera (``T_cam_target``), per view.
    method : str or int
        ``"tsai"``, ``"park"``, ``"horaud"``, ``"andreff"``, ``"daniilidis"`` or OpenCV's
        ``cv2.CALIB_HAND_EYE_*`` constant (0 to 4).

    Returns
    -------
    R_cam2gripper : ndarray, shape (3, 3)
        Rotation of the camera pose in the flange (``T_flange_cam``).
    t_cam2gripper : ndarray, shape (3, 1)
        Camera position in the flange, in the unit of the inputs.

    Examples
    --------
    Eye-in-hand on exact synthetic data, passed the way ``cv2.calibrateHandEye`` takes it:
    rotation and translation parts, OpenCV's ``gripper2base`` being our ``T_base_flange``.

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, make_transform, matrix_from_rotvec
    >>> rotvecs = [[0, 0, 0], [0.4, 0, 0], [0, 0.5, 0.1], [-0.3, 0.2, 0.6], [0.2, -0.4, -0.3]]
    >>> t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    >>> T_base_flange = make_transform(matrix_from_rotvec(rotvecs), t)  # 5 views, metres
    >>> T_flange_cam = make_transform(matrix_from_rotvec([0.1, -0.2, 0.3]), [0.05, -0.02, 0.1])
    >>> T_base_target = make_transform(matrix_from_rotvec([0, 0.2, 1.0]), [0.8, 0.1, -0.05])
    >>> T_cam_target = invert(T_flange_cam) @ invert(T_base_flange) @ T_base_target
    >>> R_gripper2base, t_gripper2base = T_base_flange[:, :3, :3], T_base_flange[:, :3, 3]
    >>> R_target2cam, t_target2cam = T_cam_target[:, :3, :3], T_cam_target[:, :3, 3]
    >>> R_cam2gripper, t_cam2gripper = handeye.calibrate_hand_eye(
    ...     R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, method="tsai"
    ... )
    >>> R_cam2gripper.shape, t_cam2gripper.shape
    ((3, 3), (3, 1))
    >>> np.allclose(R_cam2gripper, T_flange_cam[:3, :3])
    True
    >>> print(np.round(1e3 * t_cam2gripper[:, 0], 3).tolist())  # camera in the flange, mm
    [50.0, -20.0, 100.0]
    """
    info = get_solver(method, kind="AX=XB")
    RF, tF = _parts(R_gripper2base, t_gripper2base, "R_gripper2base", "t_gripper2base")
    RC, tC = _parts(R_target2cam, t_target2cam, "R_target2cam", "t_target2cam")
    check_pose_pairs(RF, RC, "R_gripper2base", "R_target2cam")
    m = motions_from_parts(RF, tF, RC, tC, _opencv_pairs(len(RF)), Setup.EYE_IN_HAND)
    require_solvable(diagnose_motions(m, len(RF)))
    if info.name == "tsai":
        X = solve_tsai(m, p_window=OPENCV_P_WINDOW)
    else:
        X = cast(MotionSolver, info.func)(m)  # kind="AX=XB" was asked for
    return X[:3, :3].copy(), X[:3, 3:].copy()


def calibrate_robot_world_hand_eye(
    R_world2cam: ArrayLike,
    t_world2cam: ArrayLike,
    R_base2gripper: ArrayLike,
    t_base2gripper: ArrayLike,
    method: str | int = "shah",
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """OpenCV-compatible ``calibrateRobotWorldHandEye``.

    Solves ``T_cam_world[i] @ T_world_base = T_cam_flange @ T_flange_base[i]`` for every view.

    Parameters
    ----------
    R_world2cam, t_world2cam : sequences
        Pose of the world (calibration target) frame in the camera, ``T_cam_world``, per view.
    R_base2gripper, t_base2gripper : sequences
        Pose of the robot base in the flange, ``T_flange_base``, per view.
    method : str or int
        ``"shah"`` or ``"li"``, or OpenCV's ``cv2.CALIB_ROBOT_WORLD_HAND_EYE_*`` (0 or 1).

    Returns
    -------
    R_base2world, t_base2world : ndarray, shapes (3, 3), (3, 1)
        ``T_world_base``: the robot base in the world (target) frame.
    R_gripper2cam, t_gripper2cam : ndarray, shapes (3, 3), (3, 1)
        ``T_cam_flange``: the flange in the camera frame.

    Examples
    --------
    Eye-in-hand on exact synthetic data with the board as OpenCV's world: ``world2cam`` is
    ``T_cam_target`` and ``base2gripper`` is ``T_flange_base = inv(T_base_flange)``.

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, make_transform, matrix_from_rotvec
    >>> rotvecs = [[0, 0, 0], [0.4, 0, 0], [0, 0.5, 0.1], [-0.3, 0.2, 0.6], [0.2, -0.4, -0.3]]
    >>> t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    >>> T_base_flange = make_transform(matrix_from_rotvec(rotvecs), t)  # 5 views, metres
    >>> T_flange_cam = make_transform(matrix_from_rotvec([0.1, -0.2, 0.3]), [0.05, -0.02, 0.1])
    >>> T_base_target = make_transform(matrix_from_rotvec([0, 0.2, 1.0]), [0.8, 0.1, -0.05])
    >>> T_cam_target = invert(T_flange_cam) @ invert(T_base_flange) @ T_base_target
    >>> T_flange_base = invert(T_base_flange)
    >>> R_base2world, t_base2world, R_gripper2cam, t_gripper2cam = (
    ...     handeye.calibrate_robot_world_hand_eye(
    ...         T_cam_target[:, :3, :3], T_cam_target[:, :3, 3],
    ...         T_flange_base[:, :3, :3], T_flange_base[:, :3, 3], method="shah",
    ...     )
    ... )
    >>> T_world_base = make_transform(R_base2world, t_base2world[:, 0])
    >>> T_cam_flange = make_transform(R_gripper2cam, t_gripper2cam[:, 0])
    >>> np.allclose(T_world_base, invert(T_base_target))  # the base in the board frame
    True
    >>> np.allclose(T_cam_flange, invert(T_flange_cam))  # the flange in the camera frame
    True
    """
    info = get_solver(method, kind="AX=YB")
    P = _poses(R_world2cam, t_world2cam, "R_world2cam", "t_world2cam")
    Q = _poses(R_base2gripper, t_base2gripper, "R_base2gripper", "t_base2gripper")
    check_pose_pairs(P, Q, "R_world2cam", "R_base2gripper")
    # The hand motions of this chain are those of T_base_flange = inv(Q).
    m = motions_from_poses(invert(Q), P, "eye_in_hand", "all")
    require_solvable(diagnose_motions(m, len(P)))
    U, V = cast(PoseSolver, info.func)(P, Q)  # kind="AX=YB" was asked for
    return U[:3, :3].copy(), U[:3, 3:].copy(), V[:3, :3].copy(), V[:3, 3:].copy()
