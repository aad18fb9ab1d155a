"""Chessboard inner corners in one image, each corner fitted and checked against its neighbours
and the grid's topology.

:func:`find_corners` finds the grid, fits every corner and checks it:

1. ``cv2.findChessboardCornersSB`` (with ``CALIB_CB_EXHAUSTIVE`` added when the fast pass finds
   nothing) finds the grid; the classic ``cv2.findChessboardCorners`` (adaptive threshold, on a
   halved copy of a large image) is the fallback. SB's ``CALIB_CB_ACCURACY`` is not used: it
   triples SB's time, and the fit below is more accurate on every real image set measured.
2. Every corner is fitted by :func:`handeye.vision.corner_fit.fit_corners` (a blurred
   X-junction: position, both edge directions, blur, contrast and level) on a disc of
   ``FIT_RADIUS`` times the view's typical square side (the median over the corners of the
   shortest distance to a row or column neighbour).
3. The per-corner check. Each corner is predicted from its neighbours (a homography fitted to the
   corners within two grid steps, the corner itself left out: locally the lens is nearly a
   homography). A corner is *suspect* when its distance to the prediction exceeds
   ``CORNER_TOLERANCE`` of the local square size (in pixels) or ``MIN_TOLERANCE_PX``, whichever
   is larger (a detector failure), or when it exceeds what a good corner of this view reaches
   with probability ``SUSPECT_ALPHA`` (something else than the corner's edges in its disc, such
   as an occluder's edge), or when the grid's topology around it is broken (below). A suspect
   corner takes, among its fit, the detector's own position and the fit started from the
   prediction, the one nearest the prediction made from the trusted corners, if that is within
   the tolerance; otherwise it is dropped, so one bad corner never spoils the view (PnP and the
   intrinsics work with the rest).
4. The topology check (:func:`topology_suspects`), which no residual rate can talk round: every
   cell of four corners must be a convex quadrilateral turning the same way as the board, with
   an area within ``CELL_AREA_RANGE`` of the median of the cells around it, and no two corners
   may be closer than ``MIN_CORNER_GAP`` of a square. A corner that slipped a row or a column
   (onto its neighbour, or onto the board's next corner beyond the grid) collapses or folds the
   cells on one side and doubles those on the other. It runs on the fitted corners and again on
   the result; a corner still breaking it is dropped.

The noise model behind the tolerance: a corner localised with a standard deviation of
``sigma`` (0.05 to 0.5 px on sharp to blurred, noisy images) is predicted from ~20 neighbours
with a standard deviation below ``sigma``, so a correct corner lies within ``3 * sqrt(2) *
sigma`` (< 2.2 px) of its prediction; the local homography's own error under lens distortion
grows with the square of the window and stays below 1% of a square for the distortions of
ordinary lenses. ``MIN_TOLERANCE_PX`` (2.5 px) covers the first, ``CORNER_TOLERANCE`` (10% of a
square) the second, and a corner off by a tenth of a square is a detector failure, not noise.
The finer test scales the same model by the view's own residuals (:func:`handeye.vision.robust.
norm_threshold`, two dimensions). Perspective changes the area of neighbouring cells by a few
percent (under 30% at 70 degrees of tilt on the smallest boards), far inside ``CELL_AREA_RANGE``.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import cv2
import numpy as np

from handeye.vision.corner_fit import fit_corners
from handeye.vision.robust import norm_threshold

__all__ = ["CornerResult", "find_corners", "grid_spacing", "topology_suspects"]

#: A corner farther than this fraction of the local square size from its neighbours'
#: prediction is re-detected (see the module docstring).
CORNER_TOLERANCE = 0.1
#: ... or farther than this many pixels, whichever is larger.
MIN_TOLERANCE_PX = 2.5
#: Chessboards are searched by the classic detector on a copy halved until its longest side is
#: at most this (pixels), then fitted at full resolution: its adaptive-threshold search grows
#: steeply with image size.
_SEARCH_MAX_SIDE = 960
#: Radius of a corner's fitting disc, in units of the view's typical square side. Measured on
#: seven real image sets (benchmarks/bench_detection.py --real): 0.35 gave a 1-14% higher
#: intrinsics RMS than 0.45 on every set, 0.55 was within 2% of 0.45 either way; the disc's
#: Gaussian weight (0.6 of the radius) keeps the next grid lines' edges light.
FIT_RADIUS = 0.45
#: A corner farther from its neighbours' prediction than a good corner is with this probability
#: (an isotropic Gaussian model of the residual, its scale the view's own corners') is suspect.
SUSPECT_ALPHA = 0.01
#: Along a row or column, a corner's second difference may reach this fraction of the local
#: step (a slip of one row or column makes it 1 to 2; perspective, up to 0.25 on a board at
#: 70 degrees, and lens distortion, a few hundredths, stay below).
LINE_BEND = 0.4
#: Two corners closer than this fraction of the local square side are one corner found twice.
MIN_CORNER_GAP = 0.5
#: The fit's start for the edges' blur (px): it fits the blur itself, and a start of 1.0 or
#: 1.5 px instead of the blur measured on the image's edges changed the intrinsics RMS of four
#: real image sets by under 2% (the measurement cost a tenth of the detection).
START_SPREAD_PX = 1.0
_SUBPIX_CRITERIA = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 1e-2)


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


def find_corners(gray: np.ndarray, rows: int, cols: int, live: bool = False) -> CornerResult:
    """Inner corners of a ``rows x cols`` chessboard in a grayscale image, each one checked.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8
        The image.
    rows, cols : int
        Inner corners along y and x (OpenCV's ``patternSize = (cols, rows)``).
    live : bool
        A live preview's search: findChessboardCorners is not retried at full resolution
        after failing on the downscaled copy (on a partly visible board that retry takes
        seconds: 5.7 s on a 1280 x 1024 frame, against 0.1 s for the rest).

    Returns
    -------
    CornerResult
        ``uv`` in pixels (x right, y down, origin at the centre of the top-left pixel).
    """
    pattern = (cols, rows)
    found = _find_sb(gray, pattern)
    detector = "sb"
    if found is None:
        found = _find_classic(gray, pattern, retry_full=not live)
        detector = "classic"
    if found is None:
        return CornerResult(None, np.zeros(rows * cols, bool), "")
    return _check_corners(gray, found.reshape(rows, cols, 2), detector)


def _find_sb(gray: np.ndarray, pattern: tuple[int, int]) -> np.ndarray | None:
    base = cv2.CALIB_CB_NORMALIZE_IMAGE
    for flags in (base, base | cv2.CALIB_CB_EXHAUSTIVE):
        ok, corners = cv2.findChessboardCornersSB(gray, pattern, flags=flags)
        if ok:
            return corners.reshape(-1, 2).astype(np.float64)
    return None


def _find_classic(
    gray: np.ndarray, pattern: tuple[int, int], retry_full: bool = True
) -> np.ndarray | None:
    """findChessboardCorners (on a downscaled copy first, then, with ``retry_full``, on the
    image), brought to within a fraction of a pixel by a small cornerSubPix window at full
    resolution (the fit starts there)."""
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
    elif not ok and scale > 1.0 and retry_full:
        ok, corners = cv2.findChessboardCorners(gray, pattern, flags=flags)
    if not ok:
        return None
    grid = corners.reshape(pattern[1], pattern[0], 2).astype(np.float64)
    half = int(np.clip(0.15 * np.median(grid_spacing(grid, np.min)), 2, 5))
    pts = np.ascontiguousarray(grid.reshape(-1, 1, 2), dtype=np.float32)
    return cv2.cornerSubPix(gray, pts, (half, half), (-1, -1), _SUBPIX_CRITERIA).reshape(-1, 2)


def grid_spacing(grid: np.ndarray, reduce=np.mean) -> np.ndarray:
    """Mean (or ``reduce``: ``np.min``, ``np.median``) image distance from each point of
    ``grid`` (rows, cols, 2), pixels, to its row and column neighbours, shape (rows, cols),
    pixels; NaN points and missing neighbours are left out (NaN where none is left)."""
    rows, cols = grid.shape[:2]
    d = np.full((rows, cols, 4), np.nan)
    dx = np.linalg.norm(np.diff(grid, axis=1), axis=-1)
    dy = np.linalg.norm(np.diff(grid, axis=0), axis=-1)
    d[:, 1:, 0], d[:, :-1, 1], d[1:, :, 2], d[:-1, :, 3] = dx, dx, dy, dy
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # a corner with no valid neighbour: NaN
        if reduce is np.min:
            return np.nanmin(d, axis=2)
        if reduce is np.median:
            return np.nanmedian(d, axis=2)
        return np.nanmean(d, axis=2)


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


def _edge_normals(grid: np.ndarray) -> np.ndarray:
    """Angles (radians) of the normals of each corner's row line and column line, (rows *
    cols, 2), from the grid's directions through the corner's neighbours."""
    p = _extend(grid, 1)
    along_row = p[1:-1, 2:] - p[1:-1, :-2]
    along_col = p[2:, 1:-1] - p[:-2, 1:-1]
    angles = [np.arctan2(t[..., 1], t[..., 0]) + 0.5 * np.pi for t in (along_row, along_col)]
    return np.stack(angles, axis=-1).reshape(-1, 2)


def _fit(gray: np.ndarray, lattice: np.ndarray, start: np.ndarray | None = None):
    """Corners fitted (:mod:`handeye.vision.corner_fit`) from ``start`` (rows, cols, 2; default
    the ``lattice`` itself; NaN rows are not fitted), the edges' directions and the disc's size
    taken from ``lattice``: (fitted (rows, cols, 2), converged
    (rows, cols)); a corner not fitted or not converged keeps its start."""
    start = lattice if start is None else start
    flat = start.reshape(-1, 2).copy()
    todo = np.all(np.isfinite(flat), axis=1)
    ok = np.zeros(len(flat), bool)
    if todo.any():
        radius = FIT_RADIUS * float(np.nanmedian(grid_spacing(lattice, np.min)))
        flat[todo], ok[todo] = fit_corners(
            gray,
            flat[todo],
            _edge_normals(lattice)[todo],
            START_SPREAD_PX,
            np.full(todo.sum(), radius),
        )
    return flat.reshape(lattice.shape), ok.reshape(lattice.shape[:2])


def predict_from_neighbours(grid: np.ndarray, valid: np.ndarray, radius: int = 2) -> np.ndarray:
    """Each grid point predicted by a homography fitted to its valid neighbours.

    Parameters
    ----------
    grid : ndarray, shape (rows, cols, 2)
        Image points, pixels.
    valid : ndarray, shape (rows, cols), bool
        Points that may serve as neighbours.
    radius : int
        Neighbours within this many grid steps (Chebyshev distance) are used; where fewer than
        6 valid neighbours (or all in one row or column) are found, the window grows.

    Returns
    -------
    ndarray, shape (rows, cols, 2)
        Predicted positions, pixels; NaN where fewer than 6 neighbours exist.
    """
    pred, done = _predict_batch(grid, valid, radius)
    for r, c in zip(*np.nonzero(~done), strict=True):
        pred[r, c] = _predict_one(grid, valid, r, c, radius)
    return pred


def _predict_batch(grid, valid, radius):
    """The homographies of every corner's (2 radius + 1)^2 neighbourhood at once (a batched,
    normalised DLT); ``done`` is False where the neighbourhood is too thin to fit."""
    rows, cols = grid.shape[:2]
    k = np.arange(-radius, radius + 1)
    dr, dc = (a.ravel() for a in np.meshgrid(k, k, indexing="ij"))
    keep = (dr != 0) | (dc != 0)
    dr, dc = dr[keep], dc[keep]
    rr = np.arange(rows)[:, None, None] + dr
    cc = np.arange(cols)[None, :, None] + dc
    inside = (rr >= 0) & (rr < rows) & (cc >= 0) & (cc < cols)
    rr_c, cc_c = np.clip(rr, 0, rows - 1), np.clip(cc, 0, cols - 1)
    w = (inside & valid[rr_c, cc_c]).astype(np.float64)  # (rows, cols, M)
    dst = grid[rr_c, cc_c]  # (rows, cols, M, 2)
    n = w.sum(axis=-1)
    centre = np.einsum("rcm,rcmk->rck", w, dst) / np.maximum(n, 1)[..., None]
    d = dst - centre[..., None, :]
    scale = np.sqrt(np.einsum("rcm,rcmk->rc", w, d**2) / np.maximum(n, 1)) + 1e-12
    u, v = d[..., 0] / scale[..., None], d[..., 1] / scale[..., None]
    x, y = np.broadcast_to(dc, u.shape).astype(float), np.broadcast_to(dr, u.shape).astype(float)
    z, o = np.zeros_like(u), np.ones_like(u)
    ax = np.stack([-x, -y, -o, z, z, z, u * x, u * y, u], axis=-1)
    ay = np.stack([z, z, z, -x, -y, -o, v * x, v * y, v], axis=-1)
    ata = np.einsum("rcm,rcmi,rcmj->rcij", w, ax, ax) + np.einsum("rcm,rcmi,rcmj->rcij", w, ay, ay)
    h = np.linalg.eigh(ata)[1][..., 0]  # the null vector: smallest eigenvalue
    with np.errstate(divide="ignore", invalid="ignore"):
        # The corner itself sits at grid offset (0, 0): H @ (0, 0, 1) = (h2, h5, h8).
        p = np.stack([h[..., 2], h[..., 5]], axis=-1) / h[..., 8:9]
    pred = centre + p * scale[..., None]
    used = w > 0
    rows_apart = np.where(used, dr, -radius).max(-1) > np.where(used, dr, radius).min(-1)
    cols_apart = np.where(used, dc, -radius).max(-1) > np.where(used, dc, radius).min(-1)
    done = (n >= 6) & rows_apart & cols_apart & np.all(np.isfinite(pred), axis=-1)
    return np.where(done[..., None], pred, np.nan), done


def _predict_one(grid, valid, r, c, radius):
    """:func:`predict_from_neighbours` for one corner, its window grown until it holds at least
    6 valid neighbours in more than one row and column (NaN if the grid has none)."""
    rows, cols = grid.shape[:2]
    rr, cc = np.mgrid[0:rows, 0:cols]
    for rad in range(radius, max(rows, cols) + 1):
        sel = valid & (np.abs(rr - r) <= rad) & (np.abs(cc - c) <= rad)
        sel[r, c] = False
        if sel.sum() >= 6 and len(np.unique(rr[sel])) > 1 and len(np.unique(cc[sel])) > 1:
            break
    else:
        return np.full(2, np.nan)
    src = np.column_stack([cc[sel], rr[sel]]).astype(np.float64)
    H, _ = cv2.findHomography(src, grid[sel], 0)
    if H is None:
        return np.full(2, np.nan)
    p = H @ np.array([c, r, 1.0])
    return p[:2] / p[2]


def topology_suspects(grid: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Corners that break the grid's topology (the module docstring's step 4), (rows, cols).

    Three rules, none a rate: every cell of four valid corners is a convex quadrilateral turning
    the board's way (the majority's), and a corner in two broken cells (in its only broken cell,
    at a grid corner) is suspect; along every row and column the valid corners step evenly, so
    a corner whose second difference exceeds ``LINE_BEND`` of the local step is suspect (at a
    line's end, its distance from the line continued through the next two); and no other corner
    lies closer than ``MIN_CORNER_GAP`` of the local square side.

    Parameters
    ----------
    grid : ndarray, shape (rows, cols, 2)
        Corner positions, pixels.
    valid : ndarray, shape (rows, cols), bool
        Corners to consider.
    """
    rows, cols = grid.shape[:2]
    suspect = _uneven_lines(grid, valid) | _uneven_lines(grid.transpose(1, 0, 2), valid.T).T
    if rows >= 2 and cols >= 2:
        broken, whole = _broken_cells(grid, valid)
        n_broken, n_cells = np.zeros((rows, cols)), np.zeros((rows, cols))
        for dr in (0, 1):
            for dc in (0, 1):
                n_broken[dr : rows - 1 + dr, dc : cols - 1 + dc] += broken
                n_cells[dr : rows - 1 + dr, dc : cols - 1 + dc] += whole
        suspect |= n_broken >= np.minimum(2, np.maximum(n_cells, 1))
    return (suspect | _too_close(grid, valid)) & valid


def _uneven_lines(grid, valid):
    """Corners breaking the even steps along the rows of ``grid`` (see
    :func:`topology_suspects`), (rows, cols): every run of three valid neighbours is tested at
    its middle corner, and a row's first and last corner by the line through the next two."""
    out = np.zeros(valid.shape, bool)
    if grid.shape[1] < 3:
        return out
    p0, p1, p2 = grid[:, :-2], grid[:, 1:-1], grid[:, 2:]
    three = valid[:, :-2] & valid[:, 1:-1] & valid[:, 2:]
    second = np.linalg.norm(p2 - 2 * p1 + p0, axis=-1)
    with np.errstate(invalid="ignore"):
        out[:, 1:-1] = three & (second > LINE_BEND * 0.5 * np.linalg.norm(p2 - p0, axis=-1))
        # The ends: the line continued through the next two corners.
        out[:, 0] = three[:, 0] & (
            second[:, 0] > LINE_BEND * np.linalg.norm(p2 - p1, axis=-1)[:, 0]
        )
        out[:, -1] = three[:, -1] & (
            second[:, -1] > LINE_BEND * np.linalg.norm(p1 - p0, axis=-1)[:, -1]
        )
    return out


def _broken_cells(grid, valid):
    """(broken, whole) per cell, shape (rows - 1, cols - 1): see :func:`topology_suspects`."""
    quad = np.stack([grid[:-1, :-1], grid[:-1, 1:], grid[1:, 1:], grid[1:, :-1]], axis=2)
    whole = valid[:-1, :-1] & valid[:-1, 1:] & valid[1:, 1:] & valid[1:, :-1]
    e = np.roll(quad, -1, axis=2) - quad  # the four edges, in order
    nxt = np.roll(e, -1, axis=2)
    turn = e[..., 0] * nxt[..., 1] - e[..., 1] * nxt[..., 0]
    sign = np.sign(np.median(turn.sum(axis=2)[whole])) if whole.any() else 1.0
    convex = np.all(turn * sign > 0, axis=2)
    return whole & ~convex, whole


def _too_close(grid, valid):
    """Corners with another valid corner nearer than ``MIN_CORNER_GAP`` of their square side."""
    out = np.zeros(valid.shape, bool)
    idx = np.flatnonzero(valid.ravel())
    if len(idx) < 2:
        return out
    pts = grid.reshape(-1, 2)[idx]
    side = grid_spacing(np.where(valid[..., None], grid, np.nan), np.median).ravel()[idx]
    side = np.where(np.isfinite(side), side, np.nanmedian(side))
    # All pairs at once: a board's few hundred corners make a matrix of a few MB at most.
    gap = np.linalg.norm(pts[:, None] - pts[None], axis=-1)
    np.fill_diagonal(gap, np.inf)
    close = gap < MIN_CORNER_GAP * np.minimum(side[:, None], side[None])
    out.ravel()[idx[close.any(axis=1)]] = True
    return out


def _check_corners(gray: np.ndarray, grid: np.ndarray, detector: str) -> CornerResult:
    """The per-corner and topology checks of the module docstring, on a (rows, cols, 2) grid."""
    rows, cols = grid.shape[:2]
    tol = np.maximum(MIN_TOLERANCE_PX, CORNER_TOLERANCE * grid_spacing(grid))
    fitted, converged = _fit(gray, grid)
    # A fit that did not converge, or moved a corner by more than the tolerance, leaves the
    # detector's position to face the neighbour check.
    near = converged & (np.linalg.norm(fitted - grid, axis=-1) <= tol)
    first = np.where(near[..., None], fitted, grid)
    suspect = _suspects(first, tol)
    if not suspect.any():
        return CornerResult(first.reshape(-1, 2), np.ones(rows * cols, bool), detector)
    # Predict again from the trusted corners only: a bad corner must not pull its neighbours'
    # predictions (and two bad neighbours must not excuse each other). Each suspect takes, of
    # its candidates (its fit, the detector's corner, the fit started from the prediction), the
    # one nearest its prediction, if within the tolerance.
    pred = predict_from_neighbours(first, ~suspect)
    lattice = np.where((suspect & np.isfinite(pred).all(axis=-1))[..., None], pred, first)
    again, again_ok = _fit(gray, lattice, np.where(suspect[..., None], pred, np.nan))
    cands = np.stack([fitted, grid, again])  # (3, rows, cols, 2)
    usable = np.stack([converged, np.ones_like(converged), again_ok])
    dist = np.where(usable, np.linalg.norm(cands - pred, axis=-1), np.inf)
    dist = np.where(np.isfinite(dist), dist, np.inf)
    best = np.argmin(dist, axis=0)
    pick = np.take_along_axis(cands, best[None, ..., None], axis=0)[0]
    ok = np.take_along_axis(dist, best[None], axis=0)[0] <= tol
    out = np.where((suspect & ok)[..., None], pick, first)
    valid = ~suspect | ok
    # The result faces the topology check again; a corner still breaking it is dropped.
    valid &= ~topology_suspects(out, valid)
    redetected = int((suspect & ok & valid).sum())
    off = np.linalg.norm(first - pred, axis=-1)
    worst = float(np.nan_to_num(np.max(off[~valid], initial=0.0), nan=0.0, posinf=0.0))
    return CornerResult(out.reshape(-1, 2), valid.ravel(), detector, redetected, worst)


def _suspects(first: np.ndarray, tol: np.ndarray) -> np.ndarray:
    """Corners far from their neighbours' prediction (gross, or beyond what this view's good
    corners reach) or breaking the grid's topology, (rows, cols)."""
    pred = predict_from_neighbours(first, np.ones(first.shape[:2], bool))
    off = np.linalg.norm(first - pred, axis=-1)
    gross = ~(off <= tol)  # NaN predictions count as suspect
    suspect = gross | topology_suspects(first, np.ones(first.shape[:2], bool))
    if (~gross).sum() >= 2:
        rule = norm_threshold(off[~gross], SUSPECT_ALPHA, dof=2)
        suspect |= (off > rule.threshold) & (rule.sigma > 0)
    return suspect
