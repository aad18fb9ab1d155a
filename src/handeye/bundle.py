"""Former home of the joint least-squares refinement: :mod:`handeye.refine.bundle`."""

from handeye.refine.bundle import BUNDLE_COSTS, refine_xy

__all__ = ["BUNDLE_COSTS", "refine_xy"]
