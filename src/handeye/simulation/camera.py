"""A simulated camera and calibration board: pinhole intrinsics with lens distortion, image size,
and a chessboard's corners in the simulator's target frame.

Frames: the simulator's target frame (``target``) has its origin at the board centre and z along
the board normal towards the camera (the frame of :mod:`handeye.simulation.views` and
:func:`handeye.plan_star`). The printed chessboard has its own frame (``board``), that of
:class:`handeye.vision.targets.Chessboard`: origin at the inner corner (0, 0), x along a row, y
down the columns, z into the board. The two are related by the fixed
:attr:`SimBoard.T_target_board`: a half turn about x about the grid centre.

Lens model: OpenCV's (Brown-Conrady) ``(k1, k2, p1, p2, k3)``; :meth:`CameraModel.project` is
tested against ``cv2.projectPoints``. This module is numpy-only.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError
from handeye.geometry.projection import project_pinhole
from handeye.geometry.se3 import make_transform

if TYPE_CHECKING:
    from handeye.vision.targets import Chessboard

__all__ = ["CameraModel", "SimBoard"]


@dataclass(frozen=True)
class CameraModel:
    """Pinhole camera with OpenCV lens distortion (pixels).

    Parameters
    ----------
    width_px, height_px : int
        Image size.
    fx_px, fy_px, cx_px, cy_px : float
        Focal lengths and principal point, pixels (x right, y down, origin at the centre of
        the top-left pixel).
    dist : tuple of 5 float
        ``(k1, k2, p1, p2, k3)``.

    Defaults: a 1280 x 1024 sensor with f = 1100 px (about 60 x 50 deg, the planner's
    :class:`handeye.planning.PinholeCamera`), principal point a few pixels off centre, and
    moderate barrel distortion, typical of an 8 mm lens on a 2/3" machine-vision camera.
    """

    width_px: int = 1280
    height_px: int = 1024
    fx_px: float = 1100.0
    fy_px: float = 1100.0
    cx_px: float = 643.5
    cy_px: float = 509.0
    dist: tuple[float, float, float, float, float] = (-0.12, 0.08, 4e-4, -3e-4, 0.0)

    def __post_init__(self) -> None:
        if self.width_px < 1 or self.height_px < 1:
            raise InvalidArgumentError(
                f"CameraModel: image size must be positive, got {self.width_px} x "
                f"{self.height_px} px"
            )
        if not (self.fx_px > 0 and self.fy_px > 0):
            raise InvalidArgumentError(
                f"CameraModel: focal lengths must be positive, got {self.fx_px}, {self.fy_px} px"
            )
        d = tuple(float(v) for v in self.dist)
        if len(d) != 5 or not np.all(np.isfinite(d)):
            raise InvalidArgumentError(
                f"CameraModel.dist: expected 5 finite coefficients, got {d!r}"
            )
        object.__setattr__(self, "dist", d)

    @property
    def K(self) -> NDArray[np.float64]:
        """Camera matrix (3, 3), pixels."""
        return np.array(
            [[self.fx_px, 0.0, self.cx_px], [0.0, self.fy_px, self.cy_px], [0.0, 0.0, 1.0]]
        )

    @property
    def dist_coeffs(self) -> NDArray[np.float64]:
        """Distortion coefficients (5,) in OpenCV's order."""
        return np.array(self.dist, dtype=float)

    @property
    def image_size(self) -> tuple[int, int]:
        """``(width, height)`` in pixels."""
        return (int(self.width_px), int(self.height_px))

    def project(self, p_cam: ArrayLike) -> NDArray[np.float64]:
        """Image points uv (..., 2) of camera-frame points p_cam (..., 3), metres.

        Points at or behind the camera (z <= 0) give NaN.
        """
        p = np.asarray(p_cam, dtype=float)
        # NaN in, NaN out: a point at or behind the camera has no image.
        p = np.where((p[..., 2] > 0)[..., None], p, np.nan)
        return project_pinhole(p, self.K, self.dist_coeffs)

    def in_image(self, uv: ArrayLike, margin_px: float = 0.0) -> NDArray[np.bool_]:
        """Whether image points uv (..., 2) lie at least ``margin_px`` inside the image."""
        uv = np.asarray(uv, dtype=float)
        with np.errstate(invalid="ignore"):
            return (
                (uv[..., 0] >= margin_px)
                & (uv[..., 0] <= self.width_px - 1 - margin_px)
                & (uv[..., 1] >= margin_px)
                & (uv[..., 1] <= self.height_px - 1 - margin_px)
            )


@dataclass(frozen=True)
class SimBoard:
    """A printed chessboard: ``rows x cols`` inner corners ``square_m`` apart.

    Default: 5 x 8 inner corners of 20 mm squares, i.e. 6 x 9 printed squares (0.12 x 0.18 m),
    inside the planner's 0.2 x 0.15 m visibility box; ``rows + cols`` is odd, so one image fixes
    the board's orientation.
    """

    rows: int = 5
    cols: int = 8
    square_m: float = 0.02
    T_target_board: NDArray[np.float64] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.rows < 2 or self.cols < 2 or not (0 < self.square_m <= 1.0):
            raise InvalidArgumentError(
                f"SimBoard: expected rows, cols >= 2 and 0 < square_m <= 1 (metres), got "
                f"{self.rows}, {self.cols}, {self.square_m}"
            )
        centre = 0.5 * np.array([(self.cols - 1) * self.square_m, (self.rows - 1) * self.square_m])
        R = np.diag([1.0, -1.0, -1.0])  # half turn about x: board z (into it) -> target -z
        t = -R @ np.array([centre[0], centre[1], 0.0])
        object.__setattr__(self, "T_target_board", make_transform(R, t))

    def chessboard(self) -> Chessboard:
        """The equivalent :class:`handeye.vision.targets.Chessboard` (board frame)."""
        from handeye.vision.targets import Chessboard

        return Chessboard(rows=self.rows, cols=self.cols, square_m=self.square_m)

    def board_points(self) -> NDArray[np.float64]:
        """Inner corners in the board frame (rows * cols, 3), metres; id = row * cols + col
        (:meth:`handeye.vision.targets.Chessboard.object_points`)."""
        r, c = np.mgrid[0 : self.rows, 0 : self.cols]
        return np.column_stack(
            [c.ravel() * self.square_m, r.ravel() * self.square_m, np.zeros(r.size)]
        )

    def target_points(self) -> NDArray[np.float64]:
        """Inner corners in the simulator's target frame (rows * cols, 3), metres, z = 0."""
        P = self.board_points()
        return P @ self.T_target_board[:3, :3].T + self.T_target_board[:3, 3]

    def outline_target(self) -> NDArray[np.float64]:
        """The four outer corners of the printed squares in the target frame (4, 3), metres."""
        s = self.square_m
        w, h = (self.cols + 1) * s / 2.0, (self.rows + 1) * s / 2.0
        return np.array([[-w, -h, 0.0], [w, -h, 0.0], [w, h, 0.0], [-w, h, 0.0]])
