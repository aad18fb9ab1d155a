"""The views a run calibrates on: one record of every per-view array, subset in one place.

A stage that leaves views out (the robust stage) or replaces a view's board pose (a repaired
planar flip) does it through :meth:`Views.take` and :meth:`Views.with_flips`, so the poses,
names, files, image points, mirror poses and PnP covariances of a view never part company.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace

import numpy as np
from numpy.typing import NDArray

__all__ = ["Views"]


@dataclass(frozen=True, eq=False)
class Views:
    """Per view (N of them, in the data set's order): poses and what the later stages need.

    Attributes
    ----------
    T_base_flange, T_cam_target : ndarray, shape (N, 4, 4)
        Flange pose in the base and board pose in the camera, metres.
    names : list of str
        The views' names in the data set.
    files : list of str or None
        Each view's image file (None for pose-only data sets).
    rows : ndarray of int or None
        The rows of the detections (:class:`handeye.vision.ViewSet`) these views are; None
        while they are all of them, in order.
    T_cam_target_alt : ndarray, shape (N, 4, 4), or None
        With images of a planar target: each view's other planar (IPPE) board pose, metres, NaN
        where there is none (for the robust stage's flip repair).
    cov_cam_target : ndarray, shape (N, 6, 6), or None
        With images: each board pose's PnP covariance for one pixel of noise
        (:func:`handeye.vision.pnp.pose_covariance`, target frame, rad and m).
    object_points, uv : list of ndarray, or None
        With images: each view's detected points in the target frame (M_i, 3), metres, and
        their image points (M_i, 2), pixels.
    """

    T_base_flange: NDArray[np.float64]
    T_cam_target: NDArray[np.float64]
    names: list[str]
    files: list[str | None]
    rows: NDArray[np.int64] | None = None
    T_cam_target_alt: NDArray[np.float64] | None = None
    cov_cam_target: NDArray[np.float64] | None = None
    object_points: Sequence[NDArray[np.float64]] | None = None
    uv: Sequence[NDArray[np.float64]] | None = None

    def __len__(self) -> int:
        return len(self.T_base_flange)

    @property
    def with_px(self) -> bool:
        """Whether image points exist (pixel errors and the reprojection cost apply)."""
        return self.uv is not None

    def take(self, keep: NDArray[np.int64]) -> Views:
        """The views at the indices ``keep`` (increasing), every per-view field with them."""
        idx = [int(i) for i in keep]
        alt, cov = self.T_cam_target_alt, self.cov_cam_target
        return Views(
            T_base_flange=self.T_base_flange[keep],
            T_cam_target=self.T_cam_target[keep],
            names=[self.names[i] for i in idx],
            files=[self.files[i] for i in idx],
            rows=keep if self.rows is None else self.rows[keep],
            T_cam_target_alt=None if alt is None else alt[keep],
            cov_cam_target=None if cov is None else cov[keep],
            object_points=None
            if self.object_points is None
            else [self.object_points[i] for i in idx],
            uv=None if self.uv is None else [self.uv[i] for i in idx],
        )

    def with_flips(self, flipped: NDArray[np.bool_]) -> Views:
        """The views with the ``flipped`` ones' board pose and mirror pose swapped."""
        assert self.T_cam_target_alt is not None  # flips are only found with mirror poses
        f = flipped[:, None, None]
        return replace(
            self,
            T_cam_target=np.where(f, self.T_cam_target_alt, self.T_cam_target),
            T_cam_target_alt=np.where(f, self.T_cam_target, self.T_cam_target_alt),
        )

    def label(self, i: int) -> str:
        """View i's name in messages: its image file's name, else its name."""
        return str(self.files[i] or self.names[i]).split("/")[-1]
