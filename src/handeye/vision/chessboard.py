"""Chessboard inner corners in one image, each corner checked against its neighbours.

:func:`find_corners` runs OpenCV's two chessboard detectors and checks every corner:

1. ``cv2.findChessboardCornersSB`` with ``CALIB_CB_ACCURACY`` (its sub-pixel localisation) is the
   first choice; with ``CALIB_CB_EXHAUSTIVE`` added when the fast pass finds nothing.
2. The classic ``cv2.findChessboardCorners`` (adaptive threshold, on a halved copy of a large
   image) followed by ``cv2.cornerSubPix`` is the fallback.
3. The per-corner check. Each corner is predicted from its neighbours (a homography fitted to the
   corners within two grid steps, the corner itself left out: locally the lens is nearly a
   homography), and re-refined by ``cornerSubPix``. A corner is *suspect* when its distance to
   the prediction exceeds ``CORNER_TOLERANCE`` of the local square size (in pixels) or
   ``MIN_TOLERANCE_PX``, whichever is larger. A suspect corner is re-detected by ``cornerSubPix``
   started from the prediction and kept if it then agrees; otherwise it is dropped, so one bad
   corner never spoils the view (PnP and the intrinsics work with the rest).

The noise model behind the tolerance: a corner localised with a standard deviation of
``sigma`` (0.05 to 0.5 px on sharp to blurred, noisy images) is predicted from ~20 neighbours
with a standard deviation below ``sigma``, so a correct corner lies within ``3 * sqrt(2) *
sigma`` (< 2.2 px) of its prediction; the local homography's own error under lens distortion
grows with the square of the window and stays below 1% of a square for the distortions of
ordinary lenses. ``MIN_TOLERANCE_PX`` (2.5 px) covers the first, ``CORNER_TOLERANCE`` (10% of a
square) the second, and a corner off by a tenth of a square is a detector failure, not noise.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

__all__ = ["CornerResult", "find_corners"]

#: A corner farther than this fraction of the local square size from its neighbours'
#: prediction is re-detected (see the module docstring).
CORNER_TOLERANCE = 0.1
#: ... or farther than this many pixels, whichever is larger.
MIN_TOLERANCE_PX = 2.5
#: Chessboards are searched by the classic detector on a copy halved until its longest side is
#: at most this (pixels), then refined at full resolution: its adaptive-threshold search grows
#: steeply with image size.
_SEARCH_MAX_SIDE = 960
#: Extra findChessboardCornersSB flags. CALIB_CB_ACCURACY triples its time (about 0.25 -> 0.8 s
#: for an 800 x 600 image on a shared core) and makes the kept corners a little more accurate at
#: the 99th percentile (benchmarks/bench_detection.py, measured both ways).
SB_EXTRA_FLAGS = cv2.CALIB_CB_ACCURACY
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 50, 1e-3)


@dataclass(frozen=True)
class CornerResult:
    """Corners found in one image, in the detector's raw grid order.

    Attributes
    ----------
    uv : ndarray, shape (rows * cols, 2), or None
        Corner positions, pixels; None when no detector found the board. Row-major in the
        detector's order (which is any symmetry of the grid; :mod:`handeye.vision.detect` fixes
        it).
    valid : ndarray, shape (rows * cols,), bool
        False for a corner dropped by the per-corner check.
    detector : str
        ``"sb"`` or ``"classic"``; empty when nothing was found.
    redetected : int
        How many corners the per-corner check re-detected and kept.
    worst_px : float
        Largest distance of a dropped corner from its prediction, pixels (0 if none dropped).
    """

    uv: np.ndarray | None
    valid: np.ndarray
    detector: str
    redetected: int = 0
    worst_px: float = 0.0


def find_corners(gray: np.ndarray, rows: int, cols: int) -> CornerResult:
    """Inner corners of a ``rows x cols`` chessboard in a grayscale image, each one checked.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8
        The image.
    rows, cols : int
        Inner corners along y and x (OpenCV's ``patternSize = (cols, rows)``).

    Returns
    -------
    CornerResult
        ``uv`` in pixels (x right, y down, origin at the centre of the top-left pixel).
    """
    pattern = (cols, rows)
    found = _find_sb(gray, pattern)
    detector = "sb"
    if found is None:
        found = _find_classic(gray, pattern)
        detector = "classic"
    if found is None:
        return CornerResult(None, np.zeros(rows * cols, bool), "")
    return _check_corners(gray, found.reshape(rows, cols, 2), detector)


def _find_sb(gray: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    base = cv2.CALIB_CB_NORMALIZE_IMAGE | SB_EXTRA_FLAGS
    for flags in (base, base | cv2.CALIB_CB_EXHAUSTIVE):
        ok, corners = cv2.findChessboardCornersSB(gray, pattern, flags=flags)
        if ok:
            return corners.reshape(-1, 2).astype(np.float64)
    return None


def _find_classic(gray: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    """findChessboardCorners (a downscaled copy first) + cornerSubPix at full resolution."""
    flags = cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE
    scale, small = 1.0, gray
    while max(small.shape) > _SEARCH_MAX_SIDE:
        small = cv2.resize(small, None, fx=0.5, fy=0.5, interpolation=cv2.INTER_AREA)
        scale *= 2.0
    try:
        ok, corners = cv2.findChessboardCorners(small, pattern, flags=flags)
    except cv2.error:
        # An image of a few pixels fails OpenCV's own threshold assertions: no board in it.
        return None
    if ok and scale > 1.0:
        # INTER_AREA halving maps pixel centres x -> (x + 0.5) / 2 - 0.5.
        corners = (corners + 0.5) * scale - 0.5
    elif not ok and scale > 1.0:
        ok, corners = cv2.findChessboardCorners(gray, pattern, flags=flags)
    if not ok:
        return None
    raw = corners.reshape(-1, 2).astype(np.float64)
    return _subpix(gray, raw, _spacing(raw.reshape(pattern[1], pattern[0], 2), np.min))


def _spacing(grid: np.ndarray, reduce=np.mean) -> np.ndarray:
    """Mean (or ``reduce``) image distance from each grid point to its row and column
    neighbours, shape (rows, cols), pixels."""
    rows, cols = grid.shape[:2]
    d = np.full((rows, cols, 4), np.nan)
    dx = np.linalg.norm(np.diff(grid, axis=1), axis=-1)
    dy = np.linalg.norm(np.diff(grid, axis=0), axis=-1)
    d[:, 1:, 0], d[:, :-1, 1], d[1:, :, 2], d[:-1, :, 3] = dx, dx, dy, dy
    return np.nanmin(d, axis=2) if reduce is np.min else np.nanmean(d, axis=2)


def _subpix(gray: np.ndarray, uv: np.ndarray, min_spacing: np.ndarray) -> np.ndarray:
    """cornerSubPix of every point (N, 2), its half window 0.4 of the point's shortest
    neighbour distance ``min_spacing`` (N,), 2..11 px, so that the window never reaches the
    next corner, even on a steeply tilted board."""
    half = np.clip((0.4 * np.asarray(min_spacing, dtype=float)).astype(int), 2, 11).ravel()
    out = np.asarray(uv, dtype=np.float64).reshape(-1, 2).copy()
    for h in np.unique(half):
        sel = half == h
        pts = np.ascontiguousarray(out[sel], dtype=np.float32).reshape(-1, 1, 2)
        out[sel] = cv2.cornerSubPix(
            gray, pts, (int(h), int(h)), (-1, -1), _SUBPIX_CRITERIA
        ).reshape(-1, 2)
    return out


def predict_from_neighbours(grid: np.ndarray, valid: np.ndarray, radius: int = 2) -> np.ndarray:
    """Each grid point predicted by a homography fitted to its valid neighbours.

    Parameters
    ----------
    grid : ndarray, shape (rows, cols, 2)
        Image points, pixels.
    valid : ndarray, shape (rows, cols), bool
        Points that may serve as neighbours.
    radius : int
        Neighbours within this many grid steps (Chebyshev distance) are used; the window grows
        until at least 6 valid neighbours are found.

    Returns
    -------
    ndarray, shape (rows, cols, 2)
        Predicted positions, pixels; NaN where fewer than 6 neighbours exist.
    """
    rows, cols = grid.shape[:2]
    rr, cc = np.mgrid[0:rows, 0:cols]
    pred = np.full_like(grid, np.nan)
    for r in range(rows):
        for c in range(cols):
            for rad in range(radius, max(rows, cols) + 1):
                sel = valid & (np.abs(rr - r) <= rad) & (np.abs(cc - c) <= rad)
                sel[r, c] = False
                if sel.sum() >= 6 and len(np.unique(rr[sel])) > 1 and len(np.unique(cc[sel])) > 1:
                    break
            else:
                continue
            src = np.column_stack([cc[sel], rr[sel]]).astype(np.float64)
            H, _ = cv2.findHomography(src, grid[sel], 0)
            if H is None:
                continue
            p = H @ np.array([c, r, 1.0])
            pred[r, c] = p[:2] / p[2]
    return pred


def _check_corners(gray: np.ndarray, grid: np.ndarray, detector: str) -> CornerResult:
    """The per-corner check of the module docstring, on a (rows, cols, 2) grid."""
    rows, cols = grid.shape[:2]
    spacing = _spacing(grid)
    short = _spacing(grid, np.min)
    tol = np.maximum(MIN_TOLERANCE_PX, CORNER_TOLERANCE * spacing)
    # Every corner re-refined by cornerSubPix; a corner it moves by more than the tolerance
    # keeps its detected position and faces the neighbour check. For the SB detector's corners
    # three versions compete per view: SB's, cornerSubPix's and their mean (their errors are
    # partly independent); the one that agrees best with the board's local geometry (least
    # median distance of the corners to their neighbours' prediction) is kept.
    refined = _subpix(gray, grid.reshape(-1, 2), short.ravel()).reshape(rows, cols, 2)
    moved = np.linalg.norm(refined - grid, axis=-1) <= tol
    versions = [np.where(moved[..., None], refined, grid)]
    if detector == "sb":
        versions += [np.where(moved[..., None], 0.5 * (refined + grid), grid), grid]
    best = None
    for v in versions:
        p = predict_from_neighbours(v, np.ones((rows, cols), bool))
        score = float(np.nanmedian(np.linalg.norm(v - p, axis=-1)))
        if best is None or score < best[0]:
            best = (score, v, p)
    assert best is not None
    _, grid, pred = best
    off = np.linalg.norm(grid - pred, axis=-1)
    suspect = ~(off <= tol)  # NaN predictions count as suspect
    if not suspect.any():
        return CornerResult(grid.reshape(-1, 2), np.ones(rows * cols, bool), detector)
    # Predict again from the trusted corners only: a bad corner must not pull its neighbours'
    # predictions (and two bad neighbours must not excuse each other).
    pred = predict_from_neighbours(grid, ~suspect)
    out = grid.copy()
    valid = np.ones((rows, cols), bool)
    redetected, worst = 0, 0.0
    for r, c in zip(*np.nonzero(suspect), strict=True):
        if not np.all(np.isfinite(pred[r, c])):
            valid[r, c] = False
            worst = max(worst, float(np.nan_to_num(off[r, c])))
            continue
        again = _subpix(gray, pred[r, c][None], short[r, c][None])[0]
        if np.linalg.norm(again - pred[r, c]) <= tol[r, c]:
            out[r, c] = again
            redetected += 1
        else:
            valid[r, c] = False
            worst = max(worst, float(np.linalg.norm(grid[r, c] - pred[r, c])))
    return CornerResult(out.reshape(-1, 2), valid.ravel(), detector, redetected, worst)
