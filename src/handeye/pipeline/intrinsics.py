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

    ``"auto"`` refines the data set's camera when it has one, else estimates the intrinsics;
    ``"given"`` and ``"refine"`` without a camera matrix raise :class:`DatasetError`.
    """
    cam = dataset.camera
    mode = intrinsics
    if mode == "auto":
        mode = "refine" if cam is not None else "estimate"
    K = cam["K"] if cam is not None else None
    dist = cam["dist"] if cam is not None else None
    if mode in ("given", "refine") and K is None:
        raise DatasetError(
            f"{dataset.name}: intrinsics {mode!r} needs a camera matrix (none given)"
        )
    return mode, K, dist


def intrinsics_used(viewset: ViewSet) -> Intrinsics:
    """The intrinsics a detection settled on, with the image size."""
    return Intrinsics(
        mode=viewset.intrinsics_mode,
        K=viewset.K,
        dist=viewset.dist,
        rmse_px=viewset.intrinsics_rmse_px,
        image_size=viewset.image_size,
    )
