"""handeye: robot hand-eye calibration.

Frame-explicit API: :func:`calibrate` takes ``T_base_flange`` and ``T_cam_target`` stacks and a
``setup``; OpenCV drop-ins: :func:`calibrate_hand_eye`, :func:`calibrate_robot_world_hand_eye`.

The public names below are imported on first use, so ``import handeye`` (and the command line's
``--help``) does not load numpy, scipy and the whole library.

The subpackages, bottom layer first (``docs/architecture.md`` has the import layers):

- :mod:`handeye.geometry`: SO(3) and SE(3) for stacks of poses; :mod:`handeye.setup`: the two
  setups and their frame names; :mod:`handeye.errors`: exceptions and warnings.
- :mod:`handeye.solvers`: the closed forms of AX = XB and AX = YB; :mod:`handeye.kinematics`:
  robot kinematics; :mod:`handeye.vision`: targets, detection, PnP, intrinsics;
  :mod:`handeye.io`: data-set readers and writers, pose-table conventions.
- :mod:`handeye.calibration`: the frame-explicit interface; :mod:`handeye.opencv_compat`: the
  OpenCV drop-ins; :mod:`handeye.objectives` and :mod:`handeye.optimizers`: costs and
  minimisers.
- :mod:`handeye.refine`: every refiner behind one registry and one result type.
- :mod:`handeye.simulation`: synthetic captures with ground truth; :mod:`handeye.planning`:
  capture plans and their predicted errors; :mod:`handeye.experiments`: the paper's experiments.
- :mod:`handeye.evaluation`: held-out errors, spread and reprojection residuals;
  :mod:`handeye.pipeline`: a data set on disk to a checked calibration (``handeye calibrate``);
  :mod:`handeye.report`: the figures and the HTML report; :mod:`handeye.cli`: the command.
"""

import importlib
import sys
import types

from handeye.errors import (
    DatasetError,
    DegenerateMotionError,
    DetectionError,
    HandEyeError,
    HandEyeWarning,
    InvalidArgumentError,
    InvalidPoseError,
    MissingDependencyError,
)

#: Public name -> the module that defines it, imported by :func:`__getattr__` on first use.
_LAZY = {
    "AXXB_METHODS": "handeye.solvers",
    "AXYB_METHODS": "handeye.solvers",
    "SOLVERS": "handeye.solvers",
    "UnknownMethodError": "handeye.solvers",
    "solve_batch": "handeye.solvers.batch",
    "CalibrationResult": "handeye.calibration",
    "calibrate": "handeye.calibration",
    "calibrate_all": "handeye.calibration",
    "closing_spread": "handeye.calibration",
    "calibrate_hand_eye": "handeye.opencv_compat",
    "calibrate_robot_world_hand_eye": "handeye.opencv_compat",
    "plan_star": "handeye.planning.star",
    "plan_optimal": "handeye.planning.optimal",
    "load_urdf": "handeye.kinematics.urdf",
    "RefineResult": "handeye.refine",
    "refine": "handeye.refine",
    "__version__": "handeye._version",
}

__all__ = [
    "AXXB_METHODS",
    "AXYB_METHODS",
    "SOLVERS",
    "CalibrationResult",
    "DatasetError",
    "DegenerateMotionError",
    "DetectionError",
    "HandEyeError",
    "HandEyeWarning",
    "InvalidArgumentError",
    "InvalidPoseError",
    "MissingDependencyError",
    "RefineResult",
    "UnknownMethodError",
    "__version__",
    "calibrate",
    "calibrate_all",
    "calibrate_hand_eye",
    "calibrate_robot_world_hand_eye",
    "closing_spread",
    "plan_optimal",
    "load_urdf",
    "plan_star",
    "refine",
    "solve_batch",
]


def __getattr__(name: str) -> object:
    """The public name ``name``, imported from its module on first use and then cached."""
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'handeye' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


class _Package(types.ModuleType):
    """The ``handeye`` module itself, so that submodule imports cannot shadow a public name."""

    def __setattr__(self, name: str, value: object) -> None:
        # Importing the submodule handeye.refine binds the name ``refine`` on the package;
        # ``handeye.refine`` stays the function, as the public API says.
        if name in _LAZY and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Package
