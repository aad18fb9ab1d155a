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


#: Thumbnails' JPEG quality, with full-resolution colour (4:4:4): the one-pixel coloured marks
#: keep their colour, and the pictures differ from lossless by about one grey level (mean), not
#: visible at any zoom, at a quarter of the bytes and a tenth of the encoding time of a PNG.
THUMBNAIL_JPEG_QUALITY = 95


def thumbnail_jpeg(
    gray: np.ndarray,
    marks: list[tuple[np.ndarray, tuple[int, int, int], str]],
    width: int = 320,
    full_size: tuple[int, int] | None = None,
) -> bytes:
    """A small JPEG of an image with points marked, for reports.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8
        The image, or a preview of it (:func:`handeye.vision.image_batch.preview_of`).
    marks : list of (uv, colour, shape)
        Points (M, 2) in the full image's pixels, a BGR colour, and ``"cross"`` or ``"circle"``.
    width : int
        Thumbnail width, pixels (the height keeps the aspect ratio).
    full_size : (int, int), optional
        ``(W, H)`` of the full image when ``gray`` is a preview of it: the marks and the
        thumbnail's height follow the full image (default ``gray``'s own size). A preview of
        the thumbnail's width gives the very thumbnail the full image would.

    Returns
    -------
    bytes
        The JPEG file's content (quality :data:`THUMBNAIL_JPEG_QUALITY`, 4:4:4).
    """
    w, h = full_size if full_size is not None else (gray.shape[1], gray.shape[0])
    s = width / float(w)
    size = (width, max(1, round(h * s)))
    if (gray.shape[1], gray.shape[0]) == size:
        small = gray  # a preview of this width already (resize would copy it unchanged)
    else:
        small = cv2.resize(gray, size, interpolation=cv2.INTER_AREA)
    img = cv2.cvtColor(small, cv2.COLOR_GRAY2BGR)
    for uv, colour, shape in marks:
        for p in _thumbnail_pixels(uv, s):
            if shape == "circle":
                cv2.circle(img, p, 3, colour, 1, cv2.LINE_AA)
            else:
                cv2.drawMarker(img, p, colour, cv2.MARKER_CROSS, 5, 1)
    params = [
        cv2.IMWRITE_JPEG_QUALITY, THUMBNAIL_JPEG_QUALITY,
        cv2.IMWRITE_JPEG_SAMPLING_FACTOR, cv2.IMWRITE_JPEG_SAMPLING_FACTOR_444,
    ]  # fmt: skip
    ok, buf = cv2.imencode(".jpg", img, params)
    if not ok:
        raise DatasetError("thumbnail: OpenCV could not encode the JPEG")
    return bytes(buf)


def _thumbnail_pixels(uv, s: float) -> list[tuple[int, int]]:
    """The finite points of ``uv`` (full-image pixels) as integer thumbnail pixels at scale
    ``s``: pixel centres scale about the centre of the top-left pixel."""
    uv = np.asarray(uv, dtype=float).reshape(-1, 2)
    uv = uv[np.isfinite(uv).all(axis=1)]
    p = np.rint((uv + 0.5) * s - 0.5).astype(int)
    return [(int(x), int(y)) for x, y in p]


def encode_png(image: np.ndarray) -> bytes:
    """The PNG file bytes of an 8-bit image (H, W) or (H, W, 3) (e.g. a ROS CompressedImage).

    Raises
    ------
    DatasetError
        When OpenCV cannot encode the array.
    """
    ok, buf = cv2.imencode(".png", np.asarray(image))
    if not ok:
        raise DatasetError(f"cannot encode an image of shape {np.shape(image)} as PNG")
    return bytes(buf.tobytes())


def decode_image(data: bytes, name: str = "image") -> np.ndarray:
    """An encoded image file's bytes (PNG, JPEG, ...) as 8-bit grayscale, shape (H, W) pixels,
    once the header's size is within :func:`handeye.limits.max_image_pixels`.

    Raises
    ------
    DatasetError
        When the header's size cannot be read
        (:func:`handeye.io.image_header.check_image_header`) or OpenCV cannot decode the bytes.
    ResourceLimitError
        More pixels than the limit (before decoding).
    """
    from handeye.io.image_header import check_image_header

    check_image_header(data, name)
    img = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise DatasetError(f"{name}: cannot decode the image bytes")
    return np.asarray(img)
