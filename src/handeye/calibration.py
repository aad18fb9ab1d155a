"""The frame-explicit calibration interface: poses named by their frames, setup by name.

Eye-in-hand (camera on the flange): pass ``T_base_flange`` (flange pose in the robot base, what
the controller reports) and ``T_cam_target`` (board pose in the camera, from PnP); the result's
X is ``T_flange_cam`` and the constant transform Y is ``T_base_target``.
Eye-to-hand (camera fixed, board on the flange): the same two inputs; X is ``T_base_cam`` and Y
is ``T_flange_target``. The inversion that OpenCV leaves to the user happens here.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import HandEyeWarning
from handeye.geometry.averaging import Spread, pose_spread
from handeye.geometry.checks import check_pose_pairs, check_transforms
from handeye.geometry.se3 import invert, pose_distance
from handeye.setup import Setup
from handeye.solvers.diagnostics import MotionDiagnostics, diagnose_motions, require_solvable
from handeye.solvers.motions import Motions, motions_from_poses
from handeye.solvers.registry import CLOSED_FORMS, get_solver


@dataclass(frozen=True, eq=False)
class CalibrationResult:
    """A hand-eye calibration with its residuals and diagnostics.

    Equality is identity: two results are equal only if they are the same object (comparing
    their arrays element by element would be ambiguous).

    Attributes
    ----------
    setup : Setup
        Eye-in-hand or eye-to-hand (a string value is converted).
    method : str
        The solver's registry name.
    X : ndarray, shape (4, 4)
        The hand-eye transform, metres: ``T_flange_cam`` (eye-in-hand) or ``T_base_cam``
        (eye-to-hand). Also available under that name.
    Y : ndarray, shape (4, 4)
        The transform that stays constant across views, metres: ``T_base_target`` (eye-in-hand)
        or ``T_flange_target`` (eye-to-hand), also available under that name. For AX = XB
        methods it is the mean of the per-view estimates ``H_i @ X @ T_cam_target[i]``; AX = YB
        methods solve it directly.
    rot_err_deg, trans_err_mm : ndarray, shape (N,)
        Per view: how far that view's estimate of Y lies from Y (degrees, millimetres).
    spread : Spread
        The per-view estimates of Y about their own mean (the closing-transform spread, the
        same figure as :func:`closing_spread`); for AX = XB methods that mean is Y itself.
    motion_rot_err_deg, motion_trans_err_mm : ndarray, shape (M,)
        Per motion: the AX = XB residual, angle and distance between ``A_k X`` and ``X B_k``.
    motions : Motions
        The relative motions the residuals refer to.
    diagnostics : MotionDiagnostics
        Rotation angles, axis spread and conditioning of the hand motions.
    warnings : tuple of str
        Soft problems found in the input.
    """

    setup: Setup
    method: str
    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    rot_err_deg: NDArray[np.float64]
    trans_err_mm: NDArray[np.float64]
    motion_rot_err_deg: NDArray[np.float64]
    motion_trans_err_mm: NDArray[np.float64]
    motions: Motions
    diagnostics: MotionDiagnostics
    spread: Spread
    warnings: tuple[str, ...] = field(default=())

    def __post_init__(self) -> None:
        object.__setattr__(self, "setup", Setup.parse(self.setup))

    def _named(self, owner: Setup, name: str, value: NDArray) -> NDArray[np.float64]:
        """``value`` if this result's setup is ``owner``, which names it ``name``."""
        if self.setup is not owner:
            raise AttributeError(
                f"{name} is not defined for {self.setup} (it belongs to {owner}): use "
                f"{' / '.join(self.frames)} (or .X / .Y)"
            )
        return value

    @property
    def T_flange_cam(self) -> NDArray[np.float64]:
        """Eye-in-hand X: the camera's pose in the flange, metres (AttributeError otherwise)."""
        return self._named(Setup.EYE_IN_HAND, "T_flange_cam", self.X)

    @property
    def T_base_target(self) -> NDArray[np.float64]:
        """Eye-in-hand Y: the target's pose in the base, metres (AttributeError otherwise)."""
        return self._named(Setup.EYE_IN_HAND, "T_base_target", self.Y)

    @property
    def T_base_cam(self) -> NDArray[np.float64]:
        """Eye-to-hand X: the camera's pose in the base, metres (AttributeError otherwise)."""
        return self._named(Setup.EYE_TO_HAND, "T_base_cam", self.X)

    @property
    def T_flange_target(self) -> NDArray[np.float64]:
        """Eye-to-hand Y: the target's pose in the flange, metres (AttributeError otherwise)."""
        return self._named(Setup.EYE_TO_HAND, "T_flange_target", self.Y)

    @property
    def frames(self) -> tuple[str, str]:
        """The frame names of (X, Y) for this setup."""
        return self.setup.frames

    @property
    def spread_deg(self) -> float:
        """RMS rotation deviation of the per-view Y estimates about their mean, degrees."""
        return self.spread.rot_rms_deg

    @property
    def spread_mm(self) -> float:
        """RMS translation deviation of the per-view Y estimates about their mean, mm."""
        return self.spread.trans_rms_mm


def constant_transform_estimates(
    T_base_flange: NDArray, T_cam_target: NDArray, X: NDArray, setup: Setup | str
) -> NDArray[np.float64]:
    """Per-view estimates (N, 4, 4) of the constant transform Y = H_i @ X @ T_cam_target[i]."""
    return Setup.parse(setup).hand_poses(T_base_flange) @ X @ T_cam_target


def closing_spread(
    T_base_flange: NDArray, T_cam_target: NDArray, X: NDArray, setup: Setup | str
) -> Spread:
    """Spread of the constant transform's per-view estimates about their mean (metres, radians)."""
    return pose_spread(constant_transform_estimates(T_base_flange, T_cam_target, X, setup))


def _solve(
    method: str, T_base_flange: NDArray, T_cam_target: NDArray, setup: Setup, motions: Motions
) -> tuple[NDArray, NDArray | None]:
    info = get_solver(method)
    if info.kind == "AX=XB":
        return info.func(motions), None
    # H_i X C_i = Y  <=>  C_i inv(Y) = inv(X) inv(H_i): P = C, Q = inv(H), U = inv(Y), V = inv(X).
    H = setup.hand_poses(T_base_flange)
    U, V = info.func(T_cam_target, invert(H))
    return invert(V), invert(U)


def calibrate(
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    setup: Setup | str = Setup.EYE_IN_HAND,
    method: str = "park",
    pairs: str | ArrayLike = "all",
    normalize: bool = False,
) -> CalibrationResult:
    """Hand-eye calibration from per-view robot and camera poses.

    Parameters
    ----------
    T_base_flange : array_like, shape (N, 4, 4)
        Pose of the flange in the robot base, one per view (metres). This is what the robot
        controller reports (OpenCV's ``gripper2base``), in both setups.
    T_cam_target : array_like, shape (N, 4, 4)
        Pose of the calibration target in the camera, one per view (metres); OpenCV's
        ``target2cam``, what ``cv2.solvePnP`` returns.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
        Camera on the flange, or camera fixed and target on the flange.
    method : str
        A closed form: ``"tsai"``, ``"park"``, ``"horaud"``, ``"andreff"``, ``"daniilidis"``
        (AX = XB) or ``"shah"``, ``"li"`` (AX = YB, solving X and Y together).
    pairs : {"all", "consecutive", "first"} or array of int, shape (M, 2)
        Which view pairs form the motions of AX = XB solvers. ``"all"`` makes the result
        independent of view order. AX = YB solvers use the views directly; the motions then
        serve only for diagnostics and residuals.
    normalize : bool
        Re-orthonormalise slightly non-orthonormal input rotations instead of raising.

    Returns
    -------
    CalibrationResult
        X (``T_flange_cam`` or ``T_base_cam``), Y, per-view and per-motion residuals in degrees
        and millimetres, and diagnostics.

    Raises
    ------
    InvalidPoseError
        Malformed poses, mismatched lengths, fewer than 3 views.
    DegenerateMotionError
        Rotations too small or about a single axis: X is not determined.
    """
    setup = Setup.parse(setup)
    F = check_transforms(T_base_flange, "T_base_flange", normalize=normalize)
    C = check_transforms(T_cam_target, "T_cam_target", normalize=normalize)
    check_pose_pairs(F, C, "T_base_flange", "T_cam_target")
    info = get_solver(method)
    motions = motions_from_poses(F, C, setup, pairs)
    diag = diagnose_motions(motions, F.shape[0])
    require_solvable(diag)
    for w in diag.warnings:
        warnings.warn(w, HandEyeWarning, stacklevel=2)
    X, Y = _solve(info.name, F, C, setup, motions)
    Y_views = constant_transform_estimates(F, C, X, setup)
    spread = pose_spread(Y_views)
    if Y is None:
        Y = spread.mean
    ang, dist = pose_distance(Y, Y_views)
    m_ang, m_dist = pose_distance(motions.A @ X, X @ motions.B)
    return CalibrationResult(
        setup=setup,
        method=info.name,
        X=X,
        Y=Y,
        rot_err_deg=np.degrees(ang),
        trans_err_mm=1e3 * dist,
        motion_rot_err_deg=np.degrees(m_ang),
        motion_trans_err_mm=1e3 * m_dist,
        motions=motions,
        diagnostics=diag,
        spread=spread,
        warnings=diag.warnings,
    )


def calibrate_all(
    T_base_flange: ArrayLike,
    T_cam_target: ArrayLike,
    setup: Setup | str = Setup.EYE_IN_HAND,
    methods: tuple[str, ...] | None = None,
    pairs: str | ArrayLike = "all",
    normalize: bool = False,
) -> dict[str, CalibrationResult]:
    """:func:`calibrate` with several methods (default :data:`~handeye.solvers.CLOSED_FORMS`)."""
    names = methods if methods is not None else CLOSED_FORMS
    with warnings.catch_warnings():
        # Warn once for the input, not once per method.
        first = calibrate(T_base_flange, T_cam_target, setup, names[0], pairs, normalize)
        warnings.simplefilter("ignore", HandEyeWarning)
        out = {names[0]: first}
        for n in names[1:]:
            out[n] = calibrate(T_base_flange, T_cam_target, setup, n, pairs, normalize)
    return out
