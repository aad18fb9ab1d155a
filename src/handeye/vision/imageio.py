"""Writing images (reading lives in :func:`handeye.vision.detect.read_image`)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from handeye.errors import DatasetError


def write_image(path: str | Path, image: np.ndarray) -> Path:
    """Write an 8-bit image (H, W) or (H, W, 3) to ``path`` (format from the suffix, e.g. .png).

    Raises
    ------
    DatasetError
        When OpenCV cannot encode or write the file; nothing is left half written silently.
    """
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(p), np.asarray(image)):
        raise DatasetError(f"{p}: could not write the image (unknown suffix or unwritable folder)")
    return p
