"""Where a guided capture reads the robot's pose and the camera's image: one small interface
each, and the sources that need no optional package.

A pose source's ``read()`` returns a :class:`PoseSample` (the flange pose ``T_base_flange`` in
the robot base, metres; joint angles in radians when the source knows them; the time the sample
was taken, seconds on ``time.monotonic``'s clock). An image source's ``read()`` returns a
:class:`Frame` (an 8-bit image, grey (H, W) or BGR (H, W, 3), and its time). ``close()`` releases
the device. A source that cannot deliver raises :class:`~handeye.errors.HandEyeError` with one
line saying why.

Here: :class:`TablePoseSource` (the last row of a pose table a robot program appends to, in any
convention of :mod:`handeye.io.poses`), :class:`FolderImageSource` (the newest image of a
folder), :class:`OpenCVCamera` (``cv2.VideoCapture``, through :mod:`handeye.vision`). The ROS 2
and UR RTDE sources are in :mod:`handeye.capture.optional_sources`, the simulated cell in
:mod:`handeye.capture.simulated`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeError

__all__ = [
    "IMAGE_SUFFIXES",
    "FolderImageSource",
    "Frame",
    "ImageSource",
    "Mover",
    "OpenCVCamera",
    "PoseSample",
    "PoseSource",
    "TablePoseSource",
]

#: Image files a folder source reads.
IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


@dataclass(frozen=True, eq=False)
class PoseSample:
    """One reading of the robot.

    Attributes
    ----------
    T_base_flange : ndarray, shape (4, 4)
        Pose of the flange in the robot base, metres.
    q : ndarray, shape (n,) or None
        Joint angles, radians, when the source reports them.
    stamp : float
        When it was read, seconds (``time.monotonic``).
    """

    T_base_flange: NDArray[np.float64]
    q: NDArray[np.float64] | None
    stamp: float


@dataclass(frozen=True, eq=False)
class Frame:
    """One camera image: ``image`` (H, W) grey or (H, W, 3) BGR, 8 bits; ``stamp`` seconds
    (``time.monotonic``)."""

    image: NDArray[np.uint8]
    stamp: float


@runtime_checkable
class PoseSource(Protocol):
    """Anything with ``read() -> PoseSample``, ``describe() -> str`` and ``close()``."""

    def read(self) -> PoseSample: ...

    def describe(self) -> str: ...

    def close(self) -> None: ...


@runtime_checkable
class ImageSource(Protocol):
    """Anything with ``read() -> Frame``, ``describe() -> str`` and ``close()``."""

    def read(self) -> Frame: ...

    def describe(self) -> str: ...

    def close(self) -> None: ...


@runtime_checkable
class Mover(Protocol):
    """A robot the capture may command: ``move_to(q)`` starts a joint move to ``q`` (radians)
    and returns at once; the pose source reports the motion."""

    def move_to(self, q: NDArray[np.float64]) -> None: ...


class TablePoseSource:
    """The last row of a pose table that a robot program appends to (one row per pose).

    Parameters
    ----------
    path : str or Path
        The table (comma, semicolon, tab or space separated, an optional header, an optional
        name column), read again at every ``read()``.
    convention : PoseConvention
        How a row encodes the pose (:mod:`handeye.io.poses`; e.g. the ``ur`` preset for
        x, y, z, rx, ry, rz in metres and a rotation vector). The pose is ``T_base_flange``.
    """

    def __init__(self, path: str | Path, convention) -> None:
        self.path = Path(path)
        self.convention = convention
        if not self.path.is_file():
            raise HandEyeError(f"--poses: {self.path} is not a file")

    def read(self) -> PoseSample:
        """The table's last pose (metres, the base frame), with the file's read time."""
        from handeye.io.poses import read_named_pose_table

        stamp = time.monotonic()
        _, T = read_named_pose_table(self.path, self.convention)
        if len(T) == 0:
            raise HandEyeError(f"--poses: {self.path} holds no pose yet")
        return PoseSample(T[-1], None, stamp)

    def describe(self) -> str:
        return f"pose table {self.path} (last row)"

    def close(self) -> None:
        return None


class FolderImageSource:
    """The newest image file of a folder (by modification time), e.g. where a camera driver
    saves its frames.

    Parameters
    ----------
    folder : str or Path
        A folder of ``.png``, ``.jpg``, ... files.
    """

    def __init__(self, folder: str | Path) -> None:
        self.folder = Path(folder)
        if not self.folder.is_dir():
            raise HandEyeError(f"--images: {self.folder} is not a folder")

    def newest(self) -> Path:
        """The newest image file (raises when there is none)."""
        files = [p for p in self.folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
        if not files:
            raise HandEyeError(f"--images: no image in {self.folder} yet")
        return max(files, key=lambda p: (p.stat().st_mtime_ns, p.name))

    def read(self) -> Frame:
        """The newest image, grey or BGR, 8 bits."""
        from handeye.vision.detect import read_image

        stamp = time.monotonic()
        return Frame(read_image(self.newest()), stamp)

    def describe(self) -> str:
        return f"image folder {self.folder} (newest file)"

    def close(self) -> None:
        return None


class OpenCVCamera:
    """A camera through OpenCV's ``VideoCapture``.

    Parameters
    ----------
    device : int or str
        A device index (``0``) or a stream URL / file OpenCV opens.
    """

    def __init__(self, device: int | str) -> None:
        from handeye.vision.video import open_video

        self.device = device
        self._cap = open_video(device)

    def read(self) -> Frame:
        """The camera's next frame."""
        from handeye.vision.video import read_video_frame

        stamp = time.monotonic()
        return Frame(read_video_frame(self._cap, str(self.device)), stamp)

    def describe(self) -> str:
        return f"OpenCV camera {self.device}"

    def close(self) -> None:
        self._cap.release()
