"""The result of a calibration: X and Y named by their frames, residuals and diagnostics."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from handeye.calibration.robust_fit import RobustReport
from handeye.calibration.uncertainty import Uncertainty
from handeye.geometry.averaging import Spread
from handeye.setup import Setup
from handeye.solvers.diagnostics import MotionDiagnostics
from handeye.solvers.motions import Motions

__all__ = ["CalibrationResult"]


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
        Per motion: the AX = XB residual, angle and distance between ``A_k X`` and ``X B_k``
        (empty with ``pairs="all"`` above :data:`STREAM_MOTIONS` motions, whose arrays the
        bounded-memory solve does not form; ``diagnostics`` then holds their sums).
    motions : Motions
        The relative motions the residuals refer to (empty in the same case).
    diagnostics : MotionDiagnostics
        Rotation angles, axis spread and conditioning of the hand motions.
    warnings : tuple of str
        Soft problems found in the input.
    inliers : ndarray of bool, shape (N,)
        The views the calibration used (all of them unless ``robust`` left some out). Per-view
        residuals cover every view; the spread, Y and the motions cover the inliers.
    robust : RobustReport or None
        With ``robust="ransac"`` or ``"lmeds"``: each outlier with its residual, the threshold,
        the noise scales and the flipped board poses.
    scale : float
        The factor the camera translations were multiplied by (1 unless ``scale="estimate"``).
    uncertainty : Uncertainty or None
        X's covariance, sigmas and 95 % bounds by a bootstrap over views (``calibrate(...,
        bootstrap=B, rng=...)``), else None.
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
    inliers: NDArray[np.bool_] = field(default_factory=lambda: np.zeros(0, dtype=bool))
    robust: RobustReport | None = None
    scale: float = 1.0
    uncertainty: Uncertainty | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "setup", Setup.parse(self.setup))
        if len(self.inliers) == 0:
            object.__setattr__(self, "inliers", np.ones(len(self.rot_err_deg), dtype=bool))

    def _named(self, owner: Setup, name: str, value: NDArray[np.float64]) -> NDArray[np.float64]:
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
