"""The intrinsics stage: which intrinsics detection is asked for, and the record of those used."""

from __future__ import annotations

from typing import TYPE_CHECKING

from numpy.typing import NDArray

from handeye.errors import DatasetError
from handeye.io.dataset import Dataset
from handeye.pipeline.records import Intrinsics

if TYPE_CHECKING:
    from handeye.vision import ViewSet

__all__ = ["intrinsics_request", "intrinsics_used"]


def intrinsics_request(
    dataset: Dataset, intrinsics: str
) -> tuple[str, NDArray | None, NDArray | None]:
    """``(mode, K, dist)`` for :func:`handeye.vision.detect_views`.

    ``"auto"`` keeps the data set's camera unless the images show it inconsistent
    (:mod:`handeye.vision.intrinsics_select`), and estimates the intrinsics without one;
    ``"given"`` and ``"refine"`` without a camera matrix raise :class:`DatasetError`.
    """
    cam = dataset.camera
    mode = intrinsics
    if mode == "auto" and cam is None:
        mode = "estimate"
    K = cam["K"] if cam is not None else None
    dist = cam["dist"] if cam is not None else None
    if mode in ("given", "refine") and K is None:
        raise DatasetError(
            f"{dataset.name}: intrinsics {mode!r} needs a camera matrix, and the data set gives "
            "none (its intrinsics are to be estimated): use --intrinsics auto or estimate, or "
            "add the camera to the data set"
        )
    return mode, K, dist


def intrinsics_used(viewset: ViewSet) -> Intrinsics:
    """The intrinsics a detection settled on, with the image size, the parameters fitted and
    their covariance, and how the model was chosen."""
    i = viewset.intrinsics
    return Intrinsics(
        mode=i.mode,
        K=i.K,
        dist=i.dist,
        rmse_px=i.rmse_px,
        image_size=viewset.image_size,
        free=i.free,
        cov=i.cov,
        choice=None if i.test is None else i.test.describe(),
        changes=i.changes(),
    )
