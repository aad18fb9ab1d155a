"""The one result type of every refiner: the refined (X, Y) and how they were reached."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handeye.setup import Setup
from handeye.solvers.motions import Motions

__all__ = ["OBJECTIVE_LABELS", "RefineResult"]

#: What each objective measures, with its unit, as reports print it.
OBJECTIVE_LABELS = {
    "paper": "paper objective e1 + e2",
    "paper-elementwise": "paper objective e1 + e2 (elementwise e2)",
    "geodesic": "geodesic objective (rad, translation weighted in rad/m)",
    "pose": "pose RMS (rad, rotation stage)",
    "reprojection": "reprojection RMS (px)",
    "ml": "whitened residual RMS (1 when the noise model fits)",
}


@dataclass(frozen=True, eq=False)
class RefineResult:
    """A refined hand-eye calibration and how it was reached.

    Equality is identity (the fields are arrays).

    Attributes
    ----------
    X : ndarray, shape (4, 4)
        Refined ``T_flange_cam`` (eye-in-hand) or ``T_base_cam`` (eye-to-hand), metres.
    Y : ndarray, shape (4, 4)
        ``T_base_target`` (eye-in-hand) or ``T_flange_target`` (eye-to-hand), metres: refined
        jointly by the least-squares bundle; for the refiners of X alone, the mean of the
        per-view estimates ``H_i @ X @ T_cam_target[i]``.
    fun, fun0 : float
        The optimised objective at the end and at the start (see ``objective``).
    nfev : int
        Objective (or residual) evaluations used, never above the budget.
    history : ndarray, shape (K, 2)
        Best-so-far curve: ``[evaluations, best value]`` each time the best value improved
        (for a population method, first after its initial population).
    time_s : float
        Wall time of the optimisation, seconds.
    X0 : ndarray, shape (4, 4)
        The start of X.
    setup : Setup
    optimizer : str
        What minimised: ``"gwo"``, ``"igwo"``, ``"de"``, ``"dlh-gwo-de"``, ``"lm"`` (also the ML
        refiner's MINPACK Levenberg-Marquardt), or ``"trf"``
        (``scipy.optimize.least_squares``) for the bundle.
    objective : str
        ``"paper"``, ``"paper-elementwise"``, ``"geodesic"`` (the motions' consistency, X alone)
        or ``"pose"``, ``"reprojection"`` (the bundle's costs, X and Y); :attr:`label` says
        what it measures.
    Y0 : ndarray, shape (4, 4) or None
        The start of Y (the bundle only).
    e1, e2, e1_0, e2_0 : float or None
        The paper's terms (eq. 7, e2 as norm ratio) at X and at X0, whatever objective was
        optimised (refiners of X only).
    lb, ub : ndarray, shape (7,) or None
        The metaheuristics' search box (empty for LM, None for the bundle).
    motions : Motions or None
        The motions the consistency objective was built on (refiners of X only).
    weight : float or None
        The geodesic objective's weight (rad/m), else None.
    cov_xy : ndarray, shape (12, 12) or None
        The maximum-likelihood refiner's covariance of ``[omega_X, dt_X, omega_Y, dt_Y]``
        (rad, m; see :mod:`handeye.calibration.uncertainty`), else None.
    noise : NoiseScales or None
        The noise scales the maximum-likelihood refiner estimated or was given, else None.
    robust_scale : RobustScale or None
        With a robust loss (:mod:`handeye.refine.robust_loss`): its estimated scale, else None.
    """

    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    fun: float
    fun0: float
    nfev: int
    history: NDArray[np.float64]
    time_s: float
    X0: NDArray[np.float64]
    setup: Setup
    optimizer: str
    objective: str
    Y0: NDArray[np.float64] | None = None
    e1: float | None = None
    e2: float | None = None
    e1_0: float | None = None
    e2_0: float | None = None
    lb: NDArray[np.float64] | None = None
    ub: NDArray[np.float64] | None = None
    motions: Motions | None = None
    weight: float | None = None
    cov_xy: NDArray[np.float64] | None = None
    noise: Any = None
    robust_scale: Any = None

    @property
    def label(self) -> str:
        """The objective and its unit, e.g. ``"reprojection RMS (px)"``."""
        return OBJECTIVE_LABELS[self.objective]
