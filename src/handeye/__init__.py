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
  OpenCV drop-ins; :mod:`handeye.refine.objectives` and :mod:`handeye.optimizers`: costs and
  minimisers.
- :mod:`handeye.refine`: every refiner behind one registry and one result type.
- :mod:`handeye.simulation`: synthetic captures with ground truth; :mod:`handeye.planning`:
  capture plans and their predicted errors; :mod:`handeye.experiments`: the paper's experiments.
- :mod:`handeye.calibration.evaluation`: held-out errors, spread and reprojection residuals;
  :mod:`handeye.pipeline`: a data set on disk to a checked calibration (``handeye calibrate``);
  :mod:`handeye.report`: the figures and the HTML report; :mod:`handeye.cli`: the command.
"""

import importlib
import importlib.machinery
import sys
import types
import warnings

from handeye.errors import (
    DatasetError,
    DegenerateMotionError,
    DetectionError,
    HandEyeError,
    HandEyeWarning,
    InvalidArgumentError,
    InvalidPoseError,
    MissingDependencyError,
    ResourceLimitError,
    ResultFileError,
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
    "SavedResult": "handeye.io.result_file",
    "load_result": "handeye.io.result_file",
    "RefineResult": "handeye.refine",
    "refine_x": "handeye.refine",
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
    "ResourceLimitError",
    "RefineResult",
    "ResultFileError",
    "SavedResult",
    "UnknownMethodError",
    "__version__",
    "calibrate",
    "calibrate_all",
    "calibrate_hand_eye",
    "calibrate_robot_world_hand_eye",
    "closing_spread",
    "load_result",
    "plan_optimal",
    "load_urdf",
    "plan_star",
    "refine",
    "refine_x",
    "solve_batch",
]


def __getattr__(name: str) -> object:
    """The public name ``name``, imported from its module on first use and then cached."""
    if name == "refine":  # the refinement package (callable as refine_x until 0.3)
        return importlib.import_module("handeye.refine")
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'handeye' has no attribute {name!r}")
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


#: Modules moved in 0.2, old name -> new name: importing the old one gives the new module with a
#: ``DeprecationWarning``, for one release (the old names go in 0.3).
_MOVED_MODULES = {
    "handeye.robust": "handeye.vision.robust",
    "handeye.objectives": "handeye.refine.objectives",
    "handeye.robust_fit": "handeye.calibration.robust_fit",
    "handeye.view_noise": "handeye.calibration.view_noise",
    "handeye.plausibility": "handeye.calibration.plausibility",
    "handeye.uncertainty": "handeye.calibration.uncertainty",
    "handeye.evaluation": "handeye.calibration.evaluation",
}


class _MovedModules:
    """The import finder and loader of :data:`_MOVED_MODULES` (on ``sys.meta_path``)."""

    def __init__(self) -> None:
        self._specs: dict[str, importlib.machinery.ModuleSpec | None] = {}

    def find_spec(
        self, name: str, path: object = None, target: object = None, /
    ) -> importlib.machinery.ModuleSpec | None:
        if name not in _MOVED_MODULES:
            return None
        return importlib.machinery.ModuleSpec(name, self)  # type: ignore[arg-type]

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        new = _MOVED_MODULES[spec.name]
        warnings.warn(
            f"{spec.name} moved to {new}; the old name goes in 0.3", DeprecationWarning, 2
        )
        module = importlib.import_module(new)
        # The import system sets the module's __spec__ to the old name's; exec_module puts
        # the module's own back.
        self._specs[spec.name] = module.__spec__
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        old = module.__spec__.name if module.__spec__ is not None else ""
        module.__spec__ = self._specs.pop(old, module.__spec__)


sys.meta_path.append(_MovedModules())  # type: ignore[arg-type]
