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
from handeye.pipeline.detection import detect
from handeye.pipeline.intrinsics import intrinsics_used
from handeye.pipeline.records import Intrinsics, Progress
from handeye.refine import RefineContext

if TYPE_CHECKING:
    from handeye.vision import ViewSet

__all__ = ["Inputs", "load_inputs"]


@dataclass(frozen=True)
class Inputs:
    """The kept views of a data set and what the later stages need of them.

    Attributes
    ----------
    T_base_flange, T_cam_target : ndarray, shape (N, 4, 4)
        Flange pose in the base and board pose in the camera per kept view, metres.
    view_names : list of str
    files : list of str or None
        Image file per kept view (None for pose-only data sets).
    skipped : list of (str, str)
        ``(file name, reason)`` of every view detection left out.
    intrinsics : Intrinsics or None
    viewset : ViewSet or None
        The detections (with images).
    context : RefineContext
        Image points and intrinsics for the refiners and the pixel errors (None without images).
    viewset_rows : ndarray of int or None
        The rows of ``viewset`` these views are (None: all of them, in order); set when a later
        stage leaves views out.
    T_cam_target_alt : ndarray, shape (N, 4, 4), or None
        With images of a planar target: each view's other planar (IPPE) board pose, metres, NaN
        where there is none (for the robust stage's flip repair); None without images.
    cov_cam_target : ndarray, shape (N, 6, 6), or None
        With images: each board pose's PnP covariance for one pixel of noise
        (:func:`handeye.vision.pnp.pose_covariance`, target frame, rad and m), which the robust
        stage and the suspect flags judge each view's deviation by; None without images.
    """

    T_base_flange: NDArray
    T_cam_target: NDArray
    view_names: list[str]
    files: list[str | None]
    skipped: list[tuple[str, str]]
    intrinsics: Intrinsics | None
    viewset: ViewSet | None
    context: RefineContext
    viewset_rows: NDArray | None = None
    T_cam_target_alt: NDArray | None = None
    cov_cam_target: NDArray | None = None

    @property
    def with_px(self) -> bool:
        """Whether image points exist (pixel errors and the reprojection cost apply)."""
        return self.context.uv is not None


def load_inputs(dataset: Dataset, intrinsics: str, seed: int, progress: Progress | None) -> Inputs:
    """The views to calibrate on: detected with images and a target, else the data set's poses.

    Raises :class:`DatasetError` when the data set has neither.
    """
    if dataset.image_paths is not None and dataset.target is not None:
        return _from_images(dataset, dataset.image_paths, intrinsics, seed, progress)
    if dataset.T_cam_target is None:
        raise DatasetError(
            f"{dataset.name}: neither camera poses nor images with a target description"
        )
    names = list(dataset.view_names)
    return Inputs(
        T_base_flange=dataset.T_base_flange,
        T_cam_target=dataset.T_cam_target,
        view_names=names,
        files=[None] * len(names),
        skipped=[],
        intrinsics=None,
        viewset=None,
        context=RefineContext(seed=seed),
    )


def _from_images(
    dataset: Dataset,
    image_paths: list[Path],
    intrinsics: str,
    seed: int,
    progress: Progress | None,
) -> Inputs:
    vs = detect(dataset, intrinsics, progress)
    kept = [int(i) for i in vs.kept]
    return Inputs(
        T_base_flange=dataset.T_base_flange[kept],
        T_cam_target=vs.T_cam_target,
        view_names=[dataset.view_names[i] for i in kept],
        files=[str(image_paths[i]) for i in kept],
        skipped=[(Path(f).name, r) for f, r in vs.skipped],
        intrinsics=intrinsics_used(vs),
        viewset=vs,
        context=RefineContext(
            [d.object_points for d in vs.detections], list(vs.uv), vs.K, vs.dist, seed
        ),
        T_cam_target_alt=_mirror_poses(vs),
        cov_cam_target=_pose_covariances(vs),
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
