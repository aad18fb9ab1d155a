"""Live cameras through OpenCV's ``VideoCapture`` (the guided capture's camera source)."""

from __future__ import annotations

from typing import Any

import numpy as np

from handeye.errors import HandEyeError

__all__ = ["open_video", "read_video_frame"]


def open_video(device: int | str) -> Any:
    """An opened ``cv2.VideoCapture`` of a device index or a stream URL / file.

    Raises
    ------
    HandEyeError
        OpenCV cannot open it.
    """
    import cv2

    cap = cv2.VideoCapture(device)
    if not cap.isOpened():
        cap.release()
        raise HandEyeError(f"--camera-device: OpenCV cannot open {device!r}")
    return cap


def read_video_frame(cap: Any, name: str) -> np.ndarray:
    """The next frame of an opened capture, 8-bit BGR (H, W, 3) or grey (H, W).

    Raises
    ------
    HandEyeError
        No frame (the camera was unplugged, the stream ended).
    """
    ok, frame = cap.read()
    if not ok or frame is None:
        raise HandEyeError(f"camera {name}: no frame (unplugged, busy or at the stream's end)")
    return np.asarray(frame, dtype=np.uint8)
