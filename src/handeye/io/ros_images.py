"""ROS image messages as arrays and files (``sensor_msgs/Image`` and ``CompressedImage``)."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError
from handeye.io.image_header import check_image_header
from handeye.limits import check_image_pixels

__all__ = ["image_array", "message_image", "write_image_message"]


def write_image_message(msg: Any, stem: Path, topic: str) -> Path:
    """One image message written as a file named ``stem`` plus its suffix, once its size
    (width * height pixels, from the message or the compressed data's header) is within
    :func:`handeye.limits.max_image_pixels`; a ResourceLimitError before anything is written
    otherwise."""
    from handeye.vision.imageio import write_image

    if hasattr(msg, "format"):  # CompressedImage: the bytes are a PNG or JPEG file already
        data = bytes(msg.data)
        check_image_header(data, f"{topic}: {stem.name}")
        suffix = (
            ".png"
            if data[:8] == b"\x89PNG\r\n\x1a\n"
            else ".jpg"
            if data[:2] == b"\xff\xd8"
            else None
        )
        if suffix is None:
            raise DatasetError(
                f"{topic}: compressed image format {msg.format!r} is neither PNG nor JPEG"
            )
        p = stem.with_suffix(suffix)
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(data)
        return p
    return write_image(stem.with_suffix(".png"), image_array(msg, topic))


#: Raw encodings read, and their channel count.
_ENCODINGS = {
    "mono8": 1,
    "8UC1": 1,
    "bgr8": 3,
    "8UC3": 3,
    "rgb8": 3,
    "bgra8": 4,
    "rgba8": 4,
    "8UC4": 4,
    "mono16": 1,
    "16UC1": 1,
}


def image_array(msg: Any, topic: str = "image") -> NDArray[np.uint8]:
    """A ``sensor_msgs/Image`` as an 8-bit grey (H, W) or BGR (H, W, 3) array.

    ``mono16`` / ``16UC1`` are scaled by their largest value to 8 bits; alpha is dropped.

    Raises
    ------
    DatasetError
        Another encoding (Bayer, floating point, YUV), or data shorter than ``height * step``.
    ResourceLimitError
        ``width * height`` over :func:`handeye.limits.max_image_pixels`, before the data is read.
    """
    enc, h, w, step = str(msg.encoding), int(msg.height), int(msg.width), int(msg.step)
    check_image_pixels(topic, w, h)
    if enc not in _ENCODINGS:
        raise DatasetError(
            f"{topic}: image encoding {enc!r} is not supported ({', '.join(_ENCODINGS)})"
        )
    c = _ENCODINGS[enc]
    wide = enc in ("mono16", "16UC1")
    data = np.frombuffer(bytes(msg.data), dtype=np.uint8)
    if data.size < h * step or step < w * c * (2 if wide else 1):
        raise DatasetError(
            f"{topic}: image data of {data.size} bytes is short for {w} x {h} {enc}"
        )
    rows = data[: h * step].reshape(h, step)
    if wide:
        px = rows[:, : 2 * w].copy().view(">u2" if msg.is_bigendian else "<u2").reshape(h, w)
        top = max(int(px.max()), 1)
        return (px.astype(np.float64) * (255.0 / top)).round().astype(np.uint8)
    img = rows[:, : w * c].reshape(h, w, c) if c > 1 else rows[:, :w]
    if enc.startswith("rgb"):
        img = img[..., 2::-1]
    elif c == 4:
        img = img[..., :3]
    return np.ascontiguousarray(img)


def message_image(msg: Any, topic: str = "image") -> NDArray[np.uint8]:
    """An Image or CompressedImage message as an 8-bit array (grey, or BGR for raw colour),
    (H, W) or (H, W, 3) pixels; its size is checked against
    :func:`handeye.limits.max_image_pixels` before decoding (ResourceLimitError)."""
    if hasattr(msg, "format"):
        from handeye.vision.imageio import decode_image

        return decode_image(bytes(msg.data), topic)
    return image_array(msg, topic)
