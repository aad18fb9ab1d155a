"""The detection stage: the data set's target found in its images, one board pose per kept view."""

from __future__ import annotations

import warnings
from pathlib import Path
from typing import TYPE_CHECKING, Any

from handeye.errors import DatasetError, HandEyeWarning
from handeye.io.dataset import Dataset
from handeye.pipeline.intrinsics import intrinsics_request
from handeye.pipeline.records import Progress

if TYPE_CHECKING:
    from handeye.vision import Target, ViewSet

__all__ = ["check_image_size", "detect", "target_from_dataset"]


def target_from_dataset(target: dict[str, Any]) -> Target:
    """A :mod:`handeye.vision` target from a :class:`~handeye.io.Dataset` target dictionary.

    The data set's target dictionaries follow :func:`handeye.vision.target_from_dict`'s schema;
    a malformed entry raises :class:`~handeye.errors.DatasetError`.
    """
    from handeye.vision import target_from_dict

    try:
        return target_from_dict(dict(target))
    except ValueError as exc:
        raise DatasetError(f"target: {exc}") from None


def check_image_size(
    dataset: Dataset,
    mode: str,
    size: tuple[int, int] | None = None,
    file: str | Path | None = None,
) -> None:
    """Compare the camera's ``image_size`` with the images' size.

    ``size`` is the images' ``(width, height)`` as detection found it in ``file`` (the size the
    intrinsics are used with); without it the first image is read. A mismatch means the
    intrinsics belong to another resolution: with ``mode="given"`` it raises
    :class:`DatasetError`; with ``"refine"`` or ``"estimate"`` it warns
    (:class:`~handeye.errors.HandEyeWarning`) that the images' size is the one used.
    """
    cam, paths = dataset.camera, dataset.image_paths
    stated = None if cam is None else cam.get("image_size")
    if stated is None or not paths:
        return
    if size is None:
        from handeye.vision import read_image

        h, w = read_image(paths[0]).shape[:2]
        where = Path(paths[0]).name
    else:
        w, h = size
        where = Path(file).name if file is not None else "as detected"
    if tuple(stated) == (w, h):
        return
    what = (
        f"{dataset.name}: camera image_size {stated[0]} x {stated[1]} differs from the images' "
        f"{w} x {h} ({where})"
    )
    if mode == "given":
        raise DatasetError(
            f"{what}: the intrinsics belong to another resolution; give the camera of these "
            "images, or use --intrinsics estimate"
        )
    warnings.warn(
        f"{what}; intrinsics {mode!r} uses the images' size {w} x {h}",
        HandEyeWarning,
        stacklevel=3,
    )


def detect(
    dataset: Dataset,
    intrinsics: str,
    progress: Progress | None,
    *,
    jobs: int | None = None,
    cache: bool = False,
) -> ViewSet:
    """:func:`handeye.vision.detect_views` on the data set's images, intrinsics as requested
    (see :func:`~handeye.pipeline.intrinsics.intrinsics_request`).

    ``jobs``: detection processes (None or 0: every core; 1: this process). ``cache``: look up
    and store detections by image content in :func:`handeye.vision.detection_cache.
    default_cache_dir`. The camera's stated ``image_size`` is checked against the size the
    detection read (:func:`check_image_size`), each image being read once.
    """
    from handeye.vision import DetectionCache, detect_views

    paths, target_dict = dataset.image_paths, dataset.target
    if paths is None or target_dict is None:
        raise DatasetError(f"{dataset.name}: detection needs images and a target description")
    target = target_from_dataset(target_dict)
    mode, K, dist = intrinsics_request(dataset, intrinsics)
    cb = None
    if progress is not None:
        progress("detect", 0, len(paths))
        cb = lambda i, n, f: progress("detect", i, n)  # noqa: E731
    vs = detect_views(
        paths,
        target,
        K=K,
        dist=dist,
        intrinsics=mode,
        T_base_flange=dataset.T_base_flange,
        setup=dataset.setup,
        progress=cb,
        jobs=jobs,
        cache=DetectionCache() if cache else None,
    )
    first = next(d.name for d in vs.found if d is not None and d.success)
    check_image_size(dataset, mode, vs.image_size, first)
    if progress is not None:
        progress("detect", len(paths), len(paths))
    return vs
