"""Which frames of a continuous recording were taken while the robot was still.

A frame stamped ``t`` is paired with the robot pose looked up at ``t``. The image's true time
differs from its stamp by a timing error: the exposure, the driver's latency and the jitter of
two clocks (what is left after a time offset is removed). Model: the timing error is at most
``tau`` = one frame period of a 30 Hz camera (:data:`TIMING_ERROR_S`, 33 ms), and while the
robot moves at angular speed ``w`` and linear speed ``v`` the paired pose is wrong by up to
``w * tau`` and ``v * tau``. A view is kept when that error is below the pose noise of a good
camera measurement of the board, :data:`POSE_NOISE_DEG` = 0.05 deg and :data:`POSE_NOISE_MM` =
0.5 mm (the camera noise of ``handeye demo``'s simulated capture): hence the default limits
``0.05 deg / 33 ms`` = 1.5 deg/s and ``0.5 mm / 33 ms`` = 15 mm/s. The same limits keep motion
blur below about half a pixel for a 10 ms exposure with a 1100 px focal length at 0.4 m
(0.015 deg and 0.15 mm during the exposure).

Frames are grouped into stops: consecutive still frames are one stop unless the robot's poses
at the two differ by more than the pose error the limits tolerate (``max_angular_deg_s *
TIMING_ERROR_S``, ``max_linear_mm_s * TIMING_ERROR_S``: 0.05 deg, 0.5 mm by default), which at
30 Hz a still robot never does between neighbouring frames. So a recording that holds frames only
at the stops (a tracker publishing one pose per stop, a camera triggered there) gives one view
per stop, not one view in all; each stop's view is its middle frame (:func:`stop_middles`).

The speeds are the larger of the robot's mean speeds over ``[t - tau, t]`` and ``[t, t + tau]``
(:meth:`handeye.io.tf_tree.TfTree.speeds`), so that wherever in ``[t - tau, t + tau]`` the image
was really taken the pose moved by at most speed times ``tau``; of the flange in the base;
the camera of an eye-in-hand setup moves faster by ``w`` times its lever arm (1.5 mm/s at 6 cm
for the limit's 1.5 deg/s), which the translation limit's margin absorbs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError
from handeye.geometry.se3 import pose_distance

__all__ = [
    "MAX_ANGULAR_DEG_S",
    "MAX_LINEAR_MM_S",
    "POSE_NOISE_DEG",
    "POSE_NOISE_MM",
    "TIMING_ERROR_S",
    "StillSelection",
    "select_still",
    "stop_middles",
]

#: Largest error between an image's stamp and its true time (one frame at 30 Hz), seconds.
TIMING_ERROR_S = 1.0 / 30.0
#: Rotation noise of a good camera pose of the board, degrees.
POSE_NOISE_DEG = 0.05
#: Translation noise of a good camera pose of the board, millimetres.
POSE_NOISE_MM = 0.5
#: Default angular speed limit of a still view: ``POSE_NOISE_DEG / TIMING_ERROR_S``, deg/s.
MAX_ANGULAR_DEG_S = POSE_NOISE_DEG / TIMING_ERROR_S
#: Default linear speed limit of a still view: ``POSE_NOISE_MM / TIMING_ERROR_S``, mm/s.
MAX_LINEAR_MM_S = POSE_NOISE_MM / TIMING_ERROR_S


@dataclass(frozen=True)
class StillSelection:
    """Which frames are still, and the figures the user is told.

    Attributes
    ----------
    keep : ndarray of bool, shape (N,)
        Per frame: both speeds below their limits.
    angular_deg_s, linear_mm_s : ndarray, shape (N,)
        The robot's speeds per frame.
    max_angular_deg_s, max_linear_mm_s : float
        The limits used.
    """

    keep: NDArray[np.bool_]
    angular_deg_s: NDArray[np.float64]
    linear_mm_s: NDArray[np.float64]
    max_angular_deg_s: float
    max_linear_mm_s: float

    @property
    def n_moving(self) -> int:
        """Frames left out for motion."""
        return int(np.count_nonzero(~self.keep))

    def describe(self) -> str:
        """One line: frames considered, kept, left out for motion, and the limits."""
        return (
            f"{len(self.keep)} frames considered, {int(self.keep.sum())} kept as still, "
            f"{self.n_moving} left out for motion (limits {self.max_angular_deg_s:.3g} deg/s, "
            f"{self.max_linear_mm_s:.3g} mm/s within +-{1e3 * TIMING_ERROR_S:.0f} ms)"
        )


def select_still(
    angular_rad_s: NDArray[np.float64],
    linear_m_s: NDArray[np.float64],
    max_angular_deg_s: float = MAX_ANGULAR_DEG_S,
    max_linear_mm_s: float = MAX_LINEAR_MM_S,
    what: str = "recording",
) -> StillSelection:
    """Frames whose robot speeds are both below the limits (see the module docstring).

    Parameters
    ----------
    angular_rad_s, linear_m_s : ndarray, shape (N,)
        Robot speeds at each frame, rad/s and m/s.
    max_angular_deg_s, max_linear_mm_s : float
        Limits, deg/s and mm/s (positive).
    what : str
        Names the recording in the error message.

    Raises
    ------
    DatasetError
        Non-positive limits, or no frame still: every image was taken while the robot moved,
        and the message gives the slowest frame's speeds.
    """
    for name, v in (
        ("max_angular_deg_s", max_angular_deg_s),
        ("max_linear_mm_s", max_linear_mm_s),
    ):
        if not (np.isfinite(v) and v > 0):
            raise DatasetError(f"{name}: expected a speed > 0, got {v!r}")
    w_deg = np.degrees(np.asarray(angular_rad_s, dtype=float))
    v_mm = 1e3 * np.asarray(linear_m_s, dtype=float)
    keep = (w_deg < max_angular_deg_s) & (v_mm < max_linear_mm_s)
    sel = StillSelection(keep, w_deg, v_mm, float(max_angular_deg_s), float(max_linear_mm_s))
    if len(keep) and not keep.any():
        # The slowest frame by its speeds relative to the limits.
        i = int(np.argmin(np.maximum(w_deg / max_angular_deg_s, v_mm / max_linear_mm_s)))
        raise DatasetError(
            f"{what}: all {len(keep)} images were taken while the robot moved (the slowest at "
            f"{w_deg[i]:.3g} deg/s, {v_mm[i]:.3g} mm/s; still limits "
            f"{max_angular_deg_s:.3g} deg/s, {max_linear_mm_s:.3g} mm/s): record the robot "
            "stopping at each view, or raise --max-angular-speed / --max-linear-speed"
        )
    return sel


def stop_middles(sel: StillSelection, T_base_flange: NDArray[np.float64]) -> NDArray[np.int64]:
    """The middle frame of each stop (see the module docstring), as indices into the frames.

    Parameters
    ----------
    sel : StillSelection
        The still frames (:func:`select_still`) of N frames.
    T_base_flange : ndarray, shape (K, 4, 4)
        The robot's pose at each of the K still frames (``sel.keep``'s True ones, in order),
        metres.

    Returns
    -------
    ndarray of int, shape (stops,)
        A stop is a run of still frames with no moving frame between neighbours and the robot's
        poses at neighbours apart by at most the limits times :data:`TIMING_ERROR_S`.
    """
    k = np.flatnonzero(sel.keep)
    rot, pos = pose_distance(T_base_flange[:-1], T_base_flange[1:])
    new = np.ones(len(k), dtype=bool)
    new[1:] = (
        (np.diff(k) > 1)
        | (np.degrees(rot) > sel.max_angular_deg_s * TIMING_ERROR_S)
        | (1e3 * pos > sel.max_linear_mm_s * TIMING_ERROR_S)
    )
    starts = np.flatnonzero(new)
    ends = np.r_[starts[1:], len(k)]  # exclusive
    return k[starts + (ends - 1 - starts) // 2].astype(np.int64)
