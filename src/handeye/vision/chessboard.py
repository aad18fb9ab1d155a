"""Chessboard inner corners in one image, each corner refined in its own window and checked
against its neighbours.

:func:`find_corners` runs OpenCV's two chessboard detectors, refines and checks every corner:

1. ``cv2.findChessboardCornersSB`` with ``CALIB_CB_ACCURACY`` (its sub-pixel localisation) is the
   first choice; with ``CALIB_CB_EXHAUSTIVE`` added when the fast pass finds nothing.
2. The classic ``cv2.findChessboardCorners`` (adaptive threshold, on a halved copy of a large
   image) followed by ``cv2.cornerSubPix`` is the fallback.
3. Every corner is refined by ``cornerSubPix`` in the largest window that the geometry allows
   (:func:`window_half`): ``cornerSubPix`` assumes that every edge in its window runs through the
   corner, and the more edge pixels it sees, the more noise they average. So the square window
   stops ``WINDOW_MARGIN`` gradient widths short of the four grid lines that do not pass through
   the corner (their distance and direction measured on the detected grid, the blur on the
   image's own edges: :func:`edge_spread`), stays inside the image, and stops where the lens's
   curvature of the corner's own edges (:func:`line_curvature`) would bias it by more than
   ``CURVATURE_BIAS_PX``. On a steeply tilted board the window follows the foreshortened side;
   on a large, sharp square it grows well beyond OpenCV's customary 11 px.
4. The per-corner check. Each corner is predicted from its neighbours (a homography fitted to the
   corners within two grid steps, the corner itself left out: locally the lens is nearly a
   homography). A corner is *suspect* when its distance to the prediction exceeds
   ``CORNER_TOLERANCE`` of the local square size (in pixels) or ``MIN_TOLERANCE_PX``, whichever
   is larger (a detector failure), or when it exceeds what a good corner of this view reaches
   with probability ``SUSPECT_ALPHA`` (something else than the corner's edges in its window,
   such as an occluder's edge). A suspect corner takes, among cornerSubPix in its window, in a
   window of half the size, the detector's own position and cornerSubPix started from the
   prediction, the one nearest the prediction made from the trusted corners, if that is within
   the tolerance; otherwise it is dropped, so one bad corner never spoils the view (PnP and the
   intrinsics work with the rest).

The noise model behind the tolerance: a corner localised with a standard deviation of
``sigma`` (0.05 to 0.5 px on sharp to blurred, noisy images) is predicted from ~20 neighbours
with a standard deviation below ``sigma``, so a correct corner lies within ``3 * sqrt(2) *
sigma`` (< 2.2 px) of its prediction; the local homography's own error under lens distortion
grows with the square of the window and stays below 1% of a square for the distortions of
ordinary lenses. ``MIN_TOLERANCE_PX`` (2.5 px) covers the first, ``CORNER_TOLERANCE`` (10% of a
square) the second, and a corner off by a tenth of a square is a detector failure, not noise.
The finer test scales the same model by the view's own residuals (:func:`handeye.vision.robust.
norm_threshold`, two dimensions).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from scipy.special import erf

from handeye.vision.robust import norm_threshold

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
#: A cornerSubPix window stays this many standard deviations of an edge's gradient profile clear
#: of the grid lines that do not pass through its corner: a Gaussian profile has 3e-5 of its
#: weight beyond 4 sigma, so a foreign edge at the edge of a window of half size h pulls the
#: corner by at most about 3e-5 h (0.003 px for h = 100 px); see :func:`window_half`.
WINDOW_MARGIN = 4.0
#: cornerSubPix's bias on a corner whose two edges curve with curvature kappa (1/px), in a
#: window of half size h, is about this times kappa h^2 (measured on a supersampled drawing of
#: two crossing arcs: 0.17-0.26 for h of 16-50 px, crossing angles 60-90 deg, either bending).
CURVATURE_BIAS_COEF = 0.25
#: The largest curvature bias a window may bring (px): a tenth of what the best detectors
#: reach on sharp images (0.03-0.1 px).
CURVATURE_BIAS_PX = 0.01
#: Variance (px^2) that cornerSubPix's gradient adds to an edge's profile: its central
#: difference spans 2 px (a box, variance 1/3) on bilinearly interpolated samples (1/6).
SUBPIX_GRADIENT_VAR = 0.5
#: A corner farther from its neighbours' prediction than a good corner is with this probability
#: (an isotropic Gaussian model of the residual, its scale the view's own corners') is suspect.
SUSPECT_ALPHA = 0.01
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
    grid = corners.reshape(pattern[1], pattern[0], 2).astype(np.float64)
    return _subpix(gray, grid, _windows(gray, grid)).reshape(-1, 2)


def _spacing(grid: np.ndarray, reduce=np.mean) -> np.ndarray:
    """Mean (or ``reduce``) image distance from each grid point to its row and column
    neighbours, shape (rows, cols), pixels."""
    rows, cols = grid.shape[:2]
    d = np.full((rows, cols, 4), np.nan)
    dx = np.linalg.norm(np.diff(grid, axis=1), axis=-1)
    dy = np.linalg.norm(np.diff(grid, axis=0), axis=-1)
    d[:, 1:, 0], d[:, :-1, 1], d[1:, :, 2], d[:-1, :, 3] = dx, dx, dy, dy
    return np.nanmin(d, axis=2) if reduce is np.min else np.nanmean(d, axis=2)


def _extend(grid: np.ndarray, n: int = 2) -> np.ndarray:
    """The grid (rows, cols, 2) extended by ``n`` points on every side, each row and column
    continued by the parabola through its last three points (the board's outer edges lie one
    step beyond; a parabola follows the shrinking or growing steps of a distorted lens)."""
    for axis in (0, 1):
        g = np.moveaxis(grid, axis, 0)
        if len(g) >= 3:
            lo = [
                g[0] + k * (g[0] - g[1]) + 0.5 * k * (k + 1) * (g[2] - 2 * g[1] + g[0])
                for k in range(n, 0, -1)
            ]
            hi = [
                g[-1] + k * (g[-1] - g[-2]) + 0.5 * k * (k + 1) * (g[-3] - 2 * g[-2] + g[-1])
                for k in range(1, n + 1)
            ]
        else:
            lo = [g[0] - k * (g[1] - g[0]) for k in range(n, 0, -1)]
            hi = [g[-1] + k * (g[-1] - g[-2]) for k in range(1, n + 1)]
        grid = np.moveaxis(np.concatenate([np.stack(lo), g, np.stack(hi)]), 0, axis)
    return grid


def _line_distances(grid: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Distance from each corner to the four neighbouring grid lines that do not pass through
    it (rows r - 1, r + 1, columns c - 1, c + 1), and those lines' unit normals.

    Returns ``d`` (rows, cols, 4), pixels, and ``n`` (rows, cols, 4, 2). A line is taken locally
    as the straight line through its point next to the corner, along the line's own direction
    there (its neighbours on either side); beyond the grid it is the board's outer edge.
    """
    rows, cols = grid.shape[:2]
    p = _extend(grid)
    c0 = p[2:-2, 2:-2]
    d, n = [], []
    for dr, dc in ((-1, 0), (1, 0), (0, -1), (0, 1)):
        at = p[2 + dr : 2 + dr + rows, 2 + dc : 2 + dc + cols]
        if dr:  # a row line, running along the columns
            t = p[2 + dr : 2 + dr + rows, 3:-1] - p[2 + dr : 2 + dr + rows, 1:-3]
        else:  # a column line, running along the rows
            t = p[3:-1, 2 + dc : 2 + dc + cols] - p[1:-3, 2 + dc : 2 + dc + cols]
        nrm = np.stack([-t[..., 1], t[..., 0]], axis=-1)
        nrm /= np.linalg.norm(nrm, axis=-1, keepdims=True)
        d.append(np.abs(np.sum(nrm * (c0 - at), axis=-1)))
        n.append(nrm)
    return np.stack(d, axis=-1), np.stack(n, axis=-2)


def edge_spread(gray: np.ndarray, grid: np.ndarray) -> float:
    """Standard deviation of the chessboard's edge profile in the image (blur, optics and pixel
    together), pixels.

    Every edge between two neighbouring corners is sampled across its middle half (9 profiles
    normal to it, 0.25 px apart along the normal, reaching 0.4 of the distance to the next
    parallel line); the profiles, each normalised by its own plateaus, are pooled, and a
    blurred step ``a erf(t / (sqrt(2) s)) + b`` is fitted to their mean.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8
    grid : ndarray, shape (rows, cols, 2)
        Corner positions, pixels.
    """
    step = 0.25
    ts, fs = [], []
    img = gray.astype(np.float32)
    d, _ = _line_distances(grid)
    for axis in (1, 0):
        a = grid[:, :-1] if axis == 1 else grid[:-1]
        b = grid[:, 1:] if axis == 1 else grid[1:]
        t = (b - a).reshape(-1, 2)
        nrm = np.stack([-t[:, 1], t[:, 0]], axis=1) / np.linalg.norm(t, axis=1, keepdims=True)
        # Distance to the parallel lines next to the edge: the row (or column) spacing there.
        sep = np.minimum(*(d[..., :2] if axis == 1 else d[..., 2:]).transpose(2, 0, 1))
        sep = np.minimum(sep[:, :-1], sep[:, 1:]) if axis == 1 else np.minimum(sep[:-1], sep[1:])
        k = np.arange(1, max(2, int(0.4 * np.min(sep) / step)) + 1)
        tt = np.concatenate([-k[::-1], [0], k]) * step
        along = np.linspace(-0.25, 0.25, 9)
        mid = (0.5 * (a + b)).reshape(-1, 2)
        pts = (
            mid[:, None, None]
            + along[None, :, None, None] * t[:, None, None]
            + tt[None, None, :, None] * nrm[:, None, None]
        )
        prof = cv2.remap(
            img,
            pts[..., 0].astype(np.float32).reshape(len(mid), -1),
            pts[..., 1].astype(np.float32).reshape(len(mid), -1),
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_REPLICATE,
        ).reshape(len(mid), len(along), len(tt))
        prof = prof.mean(axis=1)
        q = max(1, len(tt) // 4)
        lo, hi = prof[:, :q].mean(axis=1), prof[:, -q:].mean(axis=1)
        ok = np.abs(hi - lo) > 1.0
        # Each profile rising from -1 to 1 (a falling edge's divided by its negative contrast).
        fs.append((prof[ok] - 0.5 * (hi + lo)[ok, None]) / (0.5 * (hi - lo)[ok, None]))
        ts.append(tt)
    n = min(len(t) for t in ts)  # both sampled alike about 0: keep the common middle
    t = ts[0][(len(ts[0]) - n) // 2 :][:n]
    pooled = np.concatenate([f[:, (f.shape[1] - n) // 2 :][:, :n] for f in fs])
    if not len(pooled):
        return float(t[-1])  # no edge with contrast: the widest spread the profiles can tell
    f = pooled.mean(axis=0)
    best = (np.inf, float(t[-1]))
    for s in np.arange(0.2, max(0.3, t[-1]), 0.05):
        basis = np.column_stack([erf(t / (np.sqrt(2.0) * s)), np.ones_like(t)])
        coef, *_ = np.linalg.lstsq(basis, f, rcond=None)
        res = float(np.sum((basis @ coef - f) ** 2))
        if res < best[0]:
            best = (res, float(s))
    return best[1]


def line_curvature(grid: np.ndarray) -> np.ndarray:
    """Curvature of the grid lines at each corner (the larger of its row's and its column's),
    1 / pixels.

    A homography keeps lines straight, so the curvature is the lens distortion's. Each line's
    offsets normal to its straight fit are fitted by a cubic in the point index (a parabola on
    lines of 3 or 4 points), which averages the corners' noise; the curvature is the cubic's
    second derivative over the squared step along the line.

    Parameters
    ----------
    grid : ndarray, shape (rows, cols, 2)
        Corner positions, pixels.

    Returns
    -------
    ndarray, shape (rows, cols)
    """
    out = np.zeros(grid.shape[:2])
    for axis in (0, 1):
        lines = grid if axis == 0 else grid.transpose(1, 0, 2)  # each lines[i] is one line
        m = lines.shape[1]
        if m < 3:
            continue
        idx = np.arange(m) - 0.5 * (m - 1)
        deg = 2 if m < 5 else 3
        kap = np.empty(lines.shape[:2])
        for i, line in enumerate(lines):
            centred = line - line.mean(axis=0)
            direction = np.linalg.svd(centred, full_matrices=False)[2][0]
            normal = np.array([-direction[1], direction[0]])
            coef = np.polyfit(idx, centred @ normal, deg)
            step = np.gradient(centred @ direction, idx)
            with np.errstate(divide="ignore", invalid="ignore"):
                kap[i] = np.abs(np.polyval(np.polyder(coef, 2), idx)) / step**2
        out = np.maximum(out, kap if axis == 0 else kap.T)
    return out


def window_half(
    grid: np.ndarray,
    spread: float,
    image_size: tuple[int, int] | None = None,
    kappa: np.ndarray | None = None,
) -> np.ndarray:
    """Largest ``cornerSubPix`` half window (pixels, integer, at least 2) for each corner whose
    square window stays ``WINDOW_MARGIN`` gradient widths clear of every grid line that does
    not pass through the corner.

    Inside such a window every edge runs through the corner, which is the model
    ``cornerSubPix`` solves; the larger the window, the more edge pixels average the noise. A
    square window of half size h reaches a line with unit normal n at distance d when
    ``h (|n_x| + |n_y|) = d``; the gradient of the line's blurred edge, as ``cornerSubPix``
    computes it, has a standard deviation ``sqrt(spread^2 + SUBPIX_GRADIENT_VAR)`` across it.

    Parameters
    ----------
    grid : ndarray, shape (rows, cols, 2)
        Corner positions, pixels.
    spread : float
        The image's edge spread (:func:`edge_spread`), pixels.
    image_size : (width, height), optional
        Pixels; when given, every window also stays inside the image (OpenCV would fill the
        outside by replicating the border, which draws edges that are not there).
    kappa : ndarray, shape (rows, cols), optional
        The lines' curvature, 1 / pixels; default :func:`line_curvature` of ``grid``.

    Returns
    -------
    ndarray, shape (rows, cols), int
    """
    d, n = _line_distances(grid)
    margin = WINDOW_MARGIN * np.sqrt(spread**2 + SUBPIX_GRADIENT_VAR)
    h = np.min((d - margin) / np.abs(n).sum(axis=-1), axis=-1)
    # The corner's own edges, curved by the lens, pull cornerSubPix by about
    # CURVATURE_BIAS_COEF * kappa * h^2: the window stops where that reaches CURVATURE_BIAS_PX.
    kappa = line_curvature(grid) if kappa is None else kappa
    with np.errstate(divide="ignore"):
        h = np.minimum(h, np.sqrt(CURVATURE_BIAS_PX / (CURVATURE_BIAS_COEF * kappa)))
    if image_size is not None:
        # The window and the one pixel its gradient needs stay inside the image.
        w, hgt = image_size
        x, y = grid[..., 0], grid[..., 1]
        h = np.minimum(h, np.min([x, y, w - 1 - x, hgt - 1 - y], axis=0) - 1)
    return np.maximum(2, np.floor(np.nan_to_num(h, nan=2.0))).astype(int)


def _windows(gray: np.ndarray, grid: np.ndarray) -> np.ndarray:
    """The cornerSubPix half windows (rows, cols) of :func:`window_half` for a detected grid:
    the lines' curvature is measured on the corners refined once without its limit (a
    detector's own corners are too noisy for a second difference on a foreshortened board)."""
    spread, size = edge_spread(gray, grid), gray.shape[::-1]
    first = window_half(grid, spread, size, kappa=np.zeros(grid.shape[:2]))
    refined = _subpix(gray, grid, first).reshape(grid.shape)
    return window_half(grid, spread, size, kappa=line_curvature(refined))


def _subpix(gray: np.ndarray, uv: np.ndarray, half: np.ndarray) -> np.ndarray:
    """cornerSubPix of every point (N, 2), each with its own half window ``half`` (N,), px."""
    half = np.asarray(half, dtype=int).ravel()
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
    tol = np.maximum(MIN_TOLERANCE_PX, CORNER_TOLERANCE * _spacing(grid))
    # Every corner re-refined by cornerSubPix in the largest window its neighbours allow; a
    # corner it moves by more than the tolerance keeps its detected position and faces the
    # neighbour check.
    half = _windows(gray, grid)
    large = _subpix(gray, grid, half).reshape(grid.shape)
    moved = np.linalg.norm(large - grid, axis=-1) <= tol
    first = np.where(moved[..., None], large, grid)
    pred = predict_from_neighbours(first, np.ones((rows, cols), bool))
    off = np.linalg.norm(first - pred, axis=-1)
    gross = ~(off <= tol)  # NaN predictions count as suspect
    suspect = gross.copy()
    if (~gross).sum() >= 2:
        rule = norm_threshold(off[~gross], SUSPECT_ALPHA, dof=2)
        suspect |= (off > rule.threshold) & (rule.sigma > 0)
    if not suspect.any():
        return CornerResult(first.reshape(-1, 2), np.ones(rows * cols, bool), detector)
    # Predict again from the trusted corners only: a bad corner must not pull its neighbours'
    # predictions (and two bad neighbours must not excuse each other). Each suspect takes, of
    # its candidates (the large window's, a half-size window's, the detector's and cornerSubPix
    # started from the prediction), the one nearest its prediction, if within the tolerance.
    pred = predict_from_neighbours(first, ~suspect)
    small = _subpix(gray, grid, np.maximum(2, half // 2)).reshape(grid.shape)
    out = first.copy()
    valid = np.ones((rows, cols), bool)
    redetected, worst = 0, 0.0
    for r, c in zip(*np.nonzero(suspect), strict=True):
        if not np.all(np.isfinite(pred[r, c])):
            valid[r, c] = False
            worst = max(worst, float(np.nan_to_num(off[r, c])))
            continue
        again = _subpix(gray, pred[r, c][None], half[r, c][None])[0]
        cands = np.stack([large[r, c], small[r, c], grid[r, c], again])
        dist = np.linalg.norm(cands - pred[r, c], axis=1)
        best = int(np.argmin(dist))
        if dist[best] <= tol[r, c]:
            out[r, c] = cands[best]
            redetected += int(gross[r, c])
        else:
            valid[r, c] = False
            worst = max(worst, float(np.linalg.norm(first[r, c] - pred[r, c])))
    return CornerResult(out.reshape(-1, 2), valid.ravel(), detector, redetected, worst)
