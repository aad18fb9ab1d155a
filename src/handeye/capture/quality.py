"""Whether a live frame is fit to be a calibration view, and why not.

A frame is checked for: the target found (the detector's own reason otherwise, e.g. a board
partly out of view); every point of the target in the image and clear of its border (partly out
of view); the board near enough (its squares, or the spacing of its points, at least
:attr:`FrameLimits.min_spacing_px` pixels: too far); the image sharp (the edge blur, estimated as
``contrast / (sqrt(2 pi) * steepest gradient)``, the standard deviation in pixels of a Gaussian
blur of a step edge, at most :attr:`FrameLimits.max_blur_px`: blurred); and still (the robot's
pose unchanged for :attr:`FrameLimits.still_s` seconds within :attr:`FrameLimits.still_mm` and
:attr:`FrameLimits.still_deg`, and the target's image points moved by at most
:attr:`FrameLimits.max_shift_px` since the previous frame: moving).

Units: pixels in the image (x right, y down), metres and degrees as the names say, seconds.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from handeye.errors import HandEyeError, InvalidArgumentError

__all__ = ["FrameCheck", "FrameLimits", "Stillness", "check_frame", "edge_blur_px"]


@dataclass(frozen=True)
class FrameLimits:
    """The limits a frame must meet to be captured (module docstring)."""

    max_blur_px: float = 2.5
    min_spacing_px: float = 12.0
    border_px: float = 4.0
    max_shift_px: float = 1.0
    still_s: float = 0.5
    still_mm: float = 0.5
    still_deg: float = 0.1

    def __post_init__(self) -> None:
        for name in ("max_blur_px", "min_spacing_px", "max_shift_px", "still_mm", "still_deg"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v > 0):
                raise InvalidArgumentError(f"{name}: expected a number > 0, got {v}")
        for name in ("border_px", "still_s"):
            v = getattr(self, name)
            if not (np.isfinite(v) and v >= 0):
                raise InvalidArgumentError(f"{name}: expected a number >= 0, got {v}")


@dataclass(frozen=True, eq=False)
class FrameCheck:
    """One frame's verdict.

    Attributes
    ----------
    usable : bool
        No reason against capturing it.
    reasons : list of str
        Why not (empty when usable), one short sentence each.
    uv : ndarray, shape (M, 2)
        The detected image points, pixels (empty when not found).
    T_cam_target : ndarray, shape (4, 4) or None
        The board's pose in the camera by PnP (target description's frame), metres.
    blur_px, spacing_px : float
        The edge blur and the points' spacing, pixels (nan when not measured).
    still_for_s : float
        How long the robot has been still, seconds.
    image_size : tuple of int
        (width, height), pixels.
    """

    usable: bool
    reasons: list[str]
    uv: NDArray[np.float64]
    T_cam_target: NDArray[np.float64] | None
    blur_px: float
    spacing_px: float
    still_for_s: float
    image_size: tuple[int, int]
    reproj_rmse_px: float = float("nan")
    extra: dict = field(default_factory=dict)

    def to_dict(self) -> dict:
        """For the page: plain numbers and lists (pixels, seconds)."""
        return {
            "usable": self.usable,
            "reasons": list(self.reasons),
            "uv": np.round(self.uv, 2).tolist(),
            "found": self.T_cam_target is not None,
            "blur_px": _num(self.blur_px),
            "spacing_px": _num(self.spacing_px),
            "still_for_s": _num(self.still_for_s),
            "reproj_rmse_px": _num(self.reproj_rmse_px),
            "image_size": list(self.image_size),
        }


def _num(v: float) -> float | None:
    return round(float(v), 3) if np.isfinite(v) else None


def edge_blur_px(gray: NDArray, box: tuple[int, int, int, int] | None = None) -> float:
    """The blur of the image's strongest edges, pixels: ``contrast / (sqrt(2 pi) g)`` with the
    contrast the 2nd-98th percentile range of grey levels and ``g`` the 99.5th percentile of the
    gradient's magnitude (grey levels per pixel), over ``box`` = (x0, y0, x1, y1) or the whole
    image. A step edge blurred by a Gaussian of standard deviation ``s`` gives ``s``."""
    g = np.asarray(gray, float)
    if box is not None:
        x0, y0, x1, y1 = box
        g = g[y0:y1, x0:x1]
    if g.shape[0] < 3 or g.shape[1] < 3:
        return float("nan")
    gy, gx = np.gradient(g)
    steep = float(np.percentile(np.hypot(gx, gy), 99.5))
    lo, hi = np.percentile(g, [2.0, 98.0])
    if steep <= 0:
        return float("inf")
    return float((hi - lo) / (np.sqrt(2.0 * np.pi) * steep))


def _spacing(uv: NDArray) -> float:
    """The median distance from each point to its nearest neighbour, pixels."""
    if len(uv) < 2:
        return float("nan")
    d = np.linalg.norm(uv[:, None, :] - uv[None, :, :], axis=-1)
    np.fill_diagonal(d, np.inf)
    return float(np.median(d.min(axis=1)))


def _box(uv: NDArray, size: tuple[int, int], pad: float) -> tuple[int, int, int, int]:
    lo = np.floor(uv.min(axis=0) - pad).astype(int)
    hi = np.ceil(uv.max(axis=0) + pad).astype(int)
    return (max(lo[0], 0), max(lo[1], 0), min(hi[0], size[0]), min(hi[1], size[1]))


def _gray(image: NDArray) -> NDArray[np.uint8]:
    img = np.asarray(image)
    if img.ndim == 3:
        # BGR to grey with ITU-R 601 weights (what OpenCV's cvtColor uses).
        img = img[..., 0] * 0.114 + img[..., 1] * 0.587 + img[..., 2] * 0.299
    return np.asarray(np.clip(np.rint(img), 0, 255), dtype=np.uint8)


def check_frame(
    image: NDArray,
    target,
    K: NDArray,
    dist: NDArray,
    limits: FrameLimits,
    *,
    still_for_s: float,
    previous_uv: NDArray | None = None,
) -> FrameCheck:
    """Detect ``target`` in ``image`` and judge the frame (module docstring).

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, 3)
        8-bit grey or BGR.
    target : Chessboard, Charuco, CircleGrid or ArucoGrid
    K, dist : array_like
        Intrinsics (pixels) and OpenCV distortion coefficients, for the pose by PnP.
    limits : FrameLimits
    still_for_s : float
        How long the robot has been still (from :class:`Stillness`), seconds.
    previous_uv : ndarray, shape (M, 2), optional
        The previous frame's image points, for the image motion test.
    """
    from handeye.vision.detect import detect
    from handeye.vision.pnp import estimate_pose

    gray = _gray(image)
    size = (int(gray.shape[1]), int(gray.shape[0]))
    reasons = []
    if still_for_s < limits.still_s:
        reasons.append(f"moving: robot still for {still_for_s:.1f} s of {limits.still_s:g} s")
    det = detect(gray, target, live=True)  # a frame's check must not stall the page
    if not det.success:
        # No blur figure: over the whole image it would measure the background as well.
        reasons.append(f"target not found: {det.reason}")
        return FrameCheck(
            False, reasons, np.zeros((0, 2)), None, np.nan, np.nan, still_for_s, size
        )
    uv = det.uv
    spacing = _spacing(uv)
    blur = edge_blur_px(gray, _box(uv, size, 2.0 * spacing))
    reasons += _geometry_reasons(det, target, uv, size, spacing, blur, limits)
    if previous_uv is not None and previous_uv.shape == uv.shape:
        shift = float(np.max(np.linalg.norm(uv - previous_uv, axis=1)))
        if shift > limits.max_shift_px:
            reasons.append(f"moving: the target moved {shift:.1f} px since the last frame")
    try:
        pose = estimate_pose(det, K, dist)
    except HandEyeError as exc:
        reasons.append(f"no pose: {exc}")
        return FrameCheck(False, reasons, uv, None, blur, spacing, still_for_s, size)
    return FrameCheck(
        not reasons, reasons, uv, pose.T_cam_target, blur, spacing, still_for_s, size,
        pose.reproj_rmse_px,
    )  # fmt: skip


def _geometry_reasons(det, target, uv, size, spacing, blur, limits: FrameLimits) -> list[str]:
    """Partly out of view, too far, blurred."""
    out = []
    total = len(det.object_points) if target is None else len(target.object_points())
    inside = (uv >= limits.border_px) & (uv <= np.array(size) - 1 - limits.border_px)
    if not np.all(inside):
        out.append(
            f"partly out of view: {int(np.sum(~inside.all(axis=1)))} points within "
            f"{limits.border_px:g} px of the image border"
        )
    elif total and len(uv) < total:
        out.append(f"partly out of view: {len(uv)} of {total} points found")
    if spacing < limits.min_spacing_px:
        out.append(
            f"too far: points {spacing:.1f} px apart (at least {limits.min_spacing_px:g} px)"
        )
    if blur > limits.max_blur_px:
        out.append(f"blurred: edges {blur:.1f} px wide (limit {limits.max_blur_px:g} px)")
    return out


class Stillness:
    """How long the robot has stood still: fed every pose sample, it keeps the time of the last
    sample that was more than ``still_mm`` / ``still_deg`` away from the pose held since the one
    before (so a slow creep counts as motion too).

    Parameters
    ----------
    limits : FrameLimits
    """

    def __init__(self, limits: FrameLimits) -> None:
        self.limits = limits
        self._anchor: NDArray[np.float64] | None = None
        self._since = float("nan")

    def reset(self) -> None:
        """Forget the pose held: the next sample starts a new still period (a move was
        commanded)."""
        self._anchor = None

    def update(self, T_base_flange: NDArray, stamp: float) -> float:
        """Feed a sample (flange pose in the base, metres; time in seconds); returns how long
        the robot has been still, seconds."""
        from handeye.geometry.se3 import pose_distance

        moved = True
        if self._anchor is not None:
            ang, dist = pose_distance(self._anchor, T_base_flange)
            moved = bool(
                1e3 * dist > self.limits.still_mm or np.degrees(ang) > self.limits.still_deg
            )
        if moved:
            self._anchor = np.asarray(T_base_flange, float)
            self._since = stamp
        return max(0.0, stamp - self._since)
