"""Refinement of a closed-form calibration: one registry of refiners, one result type.

- :mod:`.metaheuristics`: :func:`refine`, X alone on the motions' consistency objective by GWO,
  IGWO, DE, DLH-GWO-DE or Levenberg-Marquardt;
- :mod:`.bundle`: :func:`refine_xy`, X and Y jointly by least squares on the pose or the
  reprojection cost;
- :mod:`.ml`: :func:`refine_ml`, maximum likelihood with robot and camera noise, its noise
  scales estimated, and the covariance of X and Y;
- :mod:`.ml_information`: :func:`view_information`, each view's Fisher information of (X, Y)
  under that model (for choosing capture poses);
- :mod:`.registry`: every refiner by name behind :func:`run_refiner`;
- :mod:`.result`: :class:`RefineResult`, what each of them returns.
"""

from handeye.refine.bundle import BUNDLE_COSTS, refine_xy
from handeye.refine.metaheuristics import REFINE_OPTIMIZERS, refine
from handeye.refine.ml import NoiseScales, refine_ml
from handeye.refine.ml_information import view_information
from handeye.refine.registry import (
    REFINERS,
    NotApplicable,
    RefineContext,
    Refiner,
    get_refiner,
    run_refiner,
)
from handeye.refine.result import OBJECTIVE_LABELS, RefineResult

__all__ = [
    "BUNDLE_COSTS",
    "OBJECTIVE_LABELS",
    "REFINERS",
    "REFINE_OPTIMIZERS",
    "NoiseScales",
    "NotApplicable",
    "RefineContext",
    "RefineResult",
    "Refiner",
    "get_refiner",
    "refine",
    "refine_ml",
    "refine_xy",
    "run_refiner",
    "view_information",
]
