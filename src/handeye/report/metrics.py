"""The pinhole projection under the name :mod:`handeye.bundle` imports.

Everything else that lived here is :mod:`handeye.evaluation`; new code calls
:func:`handeye.geometry.projection.project_pinhole`.
"""

from __future__ import annotations

from handeye.geometry.projection import project_pinhole as project_points_np

__all__ = ["project_points_np"]
