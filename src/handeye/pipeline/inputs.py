"""The loading stage: the poses, names and side data of the views a run calibrates on.

With images and a target description the board poses come from detection (views it rejects are
listed with their reason); a pose-only data set gives its ``T_cam_target`` as they are.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError
from handeye.io.dataset import Dataset
from handeye.limits import check_view_count
from handeye.pipeline.detection import detect
from handeye.pipeline.intrinsics import intrinsics_used
from handeye.pipeline.records import Intrinsics, Progress
from handeye.pipeline.views import Views
from handeye.refine import RefineContext

if TYPE_CHECKING:
    from handeye.vision import ViewSet

__all__ = ["Inputs", "load_inputs"]


@dataclass(frozen=True)
class Inputs:
    """The kept views of a data set and what the later stages need besides them.

    Attributes
    ----------
    views : Views
        Every per-view array of the views to calibrate on (poses, names, files, image points,
        mirror poses, PnP covariances).
    skipped : list of (str, str)
        ``(file name, reason)`` of every view left out so far.
    intrinsics : Intrinsics or None
    viewset : ViewSet or None
        The detections (with images).
    K, dist : ndarray or None
        Camera matrix (3, 3), pixels, and distortion (OpenCV order) the image points were
        measured with (None without images).
    seed : int
        Seed of the stochastic refiners.
    loss : {"linear", "huber", "cauchy"}
        The least-squares refiners' loss.
    """

    views: Views
    skipped: list[tuple[str, str]]
    intrinsics: Intrinsics | None
    viewset: ViewSet | None
    K: NDArray | None = None
    dist: NDArray | None = None
    seed: int = 0
    loss: str = "linear"

    @property
    def with_px(self) -> bool:
        """Whether image points exist (pixel errors and the reprojection cost apply)."""
        return self.views.with_px

    @property
    def context(self) -> RefineContext:
        """The refiners' context: the views' image points with the intrinsics, the seed and
        the loss."""
        v = self.views
        return RefineContext(v.object_points, v.uv, self.K, self.dist, self.seed, loss=self.loss)


def load_inputs(
    dataset: Dataset,
    intrinsics: str,
    seed: int,
    progress: Progress | None,
    *,
    jobs: int | None = None,
    cache: bool = False,
) -> Inputs:
    """The views to calibrate on: detected with images and a target (``jobs`` processes,
    ``cache`` of detections by image content: see :func:`handeye.pipeline.detection.detect`),
    else the data set's poses.

    Raises :class:`DatasetError` when the data set has neither, and
    :class:`~handeye.errors.ResourceLimitError` before any work when it has more views than
    :func:`handeye.limits.max_views`.
    """
    check_view_count(len(dataset.view_names), dataset.name)
    if dataset.image_paths is not None and dataset.target is not None:
        vs = detect(dataset, intrinsics, progress, jobs=jobs, cache=cache)
        return _from_images(dataset, dataset.image_paths, vs, seed)
    if dataset.T_cam_target is None:
        raise DatasetError(
            f"{dataset.name}: neither camera poses nor images with a target description"
        )
    names = list(dataset.view_names)
    views = Views(dataset.T_base_flange, dataset.T_cam_target, names, [None] * len(names))
    return Inputs(views, skipped=[], intrinsics=None, viewset=None, seed=seed)


def _from_images(dataset: Dataset, image_paths: list[Path], vs: ViewSet, seed: int) -> Inputs:
    kept = [int(i) for i in vs.kept]
    views = Views(
        T_base_flange=dataset.T_base_flange[kept],
        T_cam_target=vs.T_cam_target,
        names=[dataset.view_names[i] for i in kept],
        files=[str(image_paths[i]) for i in kept],
        T_cam_target_alt=_mirror_poses(vs),
        cov_cam_target=_pose_covariances(vs),
        object_points=[d.object_points for d in vs.detections],
        uv=list(vs.uv),
    )
    return Inputs(
        views,
        skipped=[(Path(f).name, r) for f, r in vs.skipped],
        intrinsics=intrinsics_used(vs),
        viewset=vs,
        K=vs.K,
        dist=vs.dist,
        seed=seed,
    )


def _pose_covariances(vs: ViewSet) -> NDArray | None:
    """Each kept view's PnP covariance for one pixel of noise (K, 6, 6); None when a view's
    points do not fix its pose (the views are then judged without PnP shapes)."""
    from handeye.vision.pnp import pose_covariances

    points = [d.object_points for d in vs.detections]
    out = pose_covariances(vs.T_cam_target, points, vs.K, vs.dist)
    return out if np.isfinite(out).all() else None


def _mirror_poses(vs: ViewSet) -> NDArray:
    """Each kept view's other planar PnP solution (K, 4, 4), metres; NaN where none."""
    from handeye.vision.pnp import mirror_pose

    out = np.full((len(vs.detections), 4, 4), np.nan)
    for i, (det, T) in enumerate(zip(vs.detections, vs.T_cam_target, strict=True)):
        alt = mirror_pose(det, T, vs.K, vs.dist)
        if alt is not None:
            out[i] = alt
    return out
