"""Refinement of a closed-form calibration: one registry of refiners, one result type.

- :mod:`.metaheuristics`: :func:`refine_x`, X alone on the motions' consistency objective by
  GWO, IGWO, DE, DLH-GWO-DE or Levenberg-Marquardt;
- :mod:`.objectives`: those consistency objectives (the paper's eq. 7, a geodesic cost);
- :mod:`.bundle`: :func:`refine_xy`, X and Y jointly by least squares on the pose or the
  reprojection cost;
- :mod:`.ml`: :func:`refine_ml`, maximum likelihood with robot and camera noise, its noise
  scales estimated, and the covariance of X and Y;
- :mod:`.ml_information`: :func:`view_information`, each view's Fisher information of (X, Y)
  under that model (for choosing capture poses);
- :mod:`.registry`: every refiner by name behind :func:`run_refiner`;
- :mod:`.result`: :class:`RefineResult`, what each of them returns.

Until 0.2 the function :func:`refine_x` was ``handeye.refine``, the name of this package: this
module stays callable as that function (``handeye.refine(...)``) with a ``DeprecationWarning``
for one release, and ``handeye.refine.refine`` likewise.
"""

import sys
import types
import warnings
from typing import Any

from handeye.refine.bundle import BUNDLE_COSTS, refine_xy
from handeye.refine.metaheuristics import REFINE_OPTIMIZERS, refine_x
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
    "refine_ml",
    "refine_x",
    "refine_xy",
    "run_refiner",
    "view_information",
]

_RENAMED = "handeye.refine(...) is now handeye.refine_x(...); the old name goes in 0.3"


def __getattr__(name: str) -> Any:
    """``handeye.refine.refine``: the old name of :func:`refine_x`, with a warning."""
    if name == "refine":
        warnings.warn(_RENAMED, DeprecationWarning, stacklevel=2)
        return refine_x
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


class _CallablePackage(types.ModuleType):
    """This package, callable as the old ``handeye.refine`` function for one release."""

    def __call__(self, *args: Any, **kwargs: Any) -> RefineResult:
        warnings.warn(_RENAMED, DeprecationWarning, stacklevel=2)
        return refine_x(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
