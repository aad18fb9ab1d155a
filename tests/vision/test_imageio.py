"""Report thumbnails: JPEG at the width asked, the marks where the points are and in their
colours, the picture within a few grey levels of the image, the same from a preview as from
the full image."""

from __future__ import annotations

import cv2
import numpy as np

from handeye.vision.image_batch import preview_of
from handeye.vision.imageio import thumbnail_jpeg

RED = (40, 40, 230)  # BGR


def _decoded(data: bytes) -> np.ndarray:
    img = cv2.imdecode(np.frombuffer(data, np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    return img.astype(int)


def _image(rng) -> np.ndarray:
    """A smooth 640 x 480 grey image (a ramp with mild noise), uint8."""
    ramp = np.add.outer(np.linspace(40, 120, 480), np.linspace(0, 80, 640))
    return np.clip(ramp + rng.normal(0, 2, ramp.shape), 0, 255).astype(np.uint8)


def test_thumbnail_is_a_jpeg_of_the_image_with_its_marks(rng):
    """A 320 px wide JPEG; outside the 8 x 8 blocks round the marks (where JPEG rings) within 4
    grey levels of the image scaled down (mean below 1); a circle of 3 px radius round each
    point, in its colour; a non-finite point skipped."""
    gray = _image(rng)
    uv = np.array([[200.0, 150.0], [500.0, 300.0], [np.nan, 10.0]])
    data = thumbnail_jpeg(gray, [(uv, RED, "circle")], 320)
    assert data[:3] == b"\xff\xd8\xff"
    img = _decoded(data)
    assert img.shape == (240, 320, 3)
    plain = cv2.resize(gray, (320, 240), interpolation=cv2.INTER_AREA).astype(int)
    away = np.ones((240, 320), bool)
    for x, y in (np.array([[200.0, 150.0], [500.0, 300.0]]) + 0.5) / 2 - 0.5:
        cx, cy = round(x), round(y)
        away[(cy - 4) // 8 * 8 : (cy + 12) // 8 * 8, (cx - 4) // 8 * 8 : (cx + 12) // 8 * 8] = (
            False
        )
        ring = img[cy, cx + 3]  # right on the circle
        assert ring[2] - ring[1] > 60, ring  # red, not grey
    err = np.abs(img[away] - plain[away][:, None])
    assert err.max() <= 4 and err.mean() < 1


def test_thumbnail_of_a_preview_is_that_of_the_image(rng):
    """Drawn on a preview of the thumbnail's width with the full image's size, the thumbnail
    is byte for byte the one drawn on the full image."""
    gray = _image(rng)
    marks = [(np.array([[100.0, 80.0]]), RED, "cross")]
    full = thumbnail_jpeg(gray, marks, 320)
    assert thumbnail_jpeg(preview_of(gray, 320), marks, 320, (640, 480)) == full
