"""Whether a chessboard found in an image is the whole printed board or a window of a larger one.

A ``rows x cols`` target given for a larger board is often not found at all, and sometimes found:
any ``rows x cols`` window of the larger grid is a valid answer to OpenCV's detectors (and so,
now and then, is a grid of every other corner). The window's corners then name the wrong model
points: the views disagree, and nothing says why. :func:`window_reason` names the cause:

1. Cells split in two (:func:`split_cells`): each cell of the found grid sampled at its four
   quadrants; a cell of two squares holds a dark and a light one side by side. Such a grid
   skips every other corner of a larger board.
2. What lies past each side (:func:`side_status`). Three strips of cells along the side are
   sampled, mapped by a homography fitted to the grid's three border rows a few columns either
   side (so that the lens's curvature stays small over the 1.25 squares extrapolated): the
   grid's border cells (half a square inside), the board's outer squares (a quarter square
   outside) and the cells one square farther (a quarter square past the outer squares' far
   edge; both near their inner edge, so that outer squares printed narrower than a square are
   seen). A printed board *ends* with its outer squares, which alternate against the border
   cells, and then its margin: paper, the surface it lies on, or the image's border. A larger
   board *continues*: the cells farther out alternate too, with at least
   :data:`CONTINUE_RATIO` of the border cells' contrast, and at least
   :data:`CONTINUE_AGREEMENT` of them take the colour of their border cell, as the continued
   pattern gives them. A side is *open* when its outer squares do not alternate (a print that
   ends at the border corners), *unclear* when it cannot be judged (its cells outside the image,
   or the border cells' contrast under the minimum).
3. Split cells or a side that continues refuse the view. When a side is open or unclear, and
   to name the size in a refusal, OpenCV's ``findChessboardCornersSB`` with ``CALIB_CB_LARGER``
   (the grid found may be larger than the size asked for) is asked for the whole board
   (:func:`larger_board`), whose answer counts only when every side of the grid it returns ends
   as a board's does; a larger board it finds refuses the view too. On a view of the whole,
   correct board no side continues, and unless one is open or unclear the search does not run.

:func:`not_found_reason` asks the same search when no grid of the given size is found (the
usual outcome of a size too small), and one for a board one corner smaller along each side (the
squares counted instead of the inner corners), so that message names the values too.

Frames and units: image points in pixels (x right, y down, origin at the centre of the top-left
pixel); grid coordinates ``(col, row)`` in squares, corner ``(r, c)`` of a grid at ``(c, r)``;
grey levels 0..255.
"""

from __future__ import annotations

from typing import Literal

import cv2
import numpy as np
from numpy.typing import NDArray

__all__ = [
    "CONTINUE_AGREEMENT",
    "CONTINUE_RATIO",
    "larger_board",
    "not_found_reason",
    "whole_board",
    "side_status",
    "split_cells",
    "window_reason",
]

#: A side continues when the cells one square beyond its outer squares alternate with at least
#: this fraction of the contrast of the grid's border cells (a continued chessboard: about 1;
#: paper, a plain surface or an illumination gradient: about 0); the outer squares themselves
#: must alternate (the other way) with that fraction for the side to be judged.
CONTINUE_RATIO = 0.5
#: ... and at least this fraction of those cells take the colour the continued pattern gives
#: them (clutter agrees with about half of them).
CONTINUE_AGREEMENT = 0.75
#: A grid's cells are split (two squares each) when the median difference between their halves
#: exceeds this fraction of the samples' contrast (a cell of one square: about 0; of two: about 1).
SPLIT_RATIO = 0.5
#: Fewest cells along a side, all three strips inside the image, for the side to be judged.
MIN_CELLS = 3
#: Sample offsets within a cell, in squares (a 3 x 3 patch of +-0.2 square around its centre:
#: clear of the cell's edges even if the extrapolation is off by a quarter of a square).
_PATCH = np.array([(dx, dy) for dy in (-0.2, 0.0, 0.2) for dx in (-0.2, 0.0, 0.2)])

Status = Literal["ends", "continues", "open", "unclear", "outside"]


def window_reason(
    gray: NDArray[np.uint8],
    image: NDArray[np.float64],
    grid: NDArray[np.float64],
    min_contrast: float,
) -> str:
    """Why a found grid is a window of a larger chessboard (one line), or ``""`` if it is not.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8
        The image, for OpenCV's search of the whole board.
    image : ndarray, shape (H, W), float
        The same image lightly blurred (grey levels 0..255), for the samples.
    grid : ndarray, shape (rows, cols, 2)
        The found inner corners, pixels, in the detector's row-major order (rows along its
        first axis).
    min_contrast : float
        Border cells' contrast (grey levels) below which a side is unclear.
    """
    rows, cols = grid.shape[:2]
    cause, unclear = _window_cause(image, grid, min_contrast)
    if not cause and not unclear:
        return ""
    found = larger_board(gray, rows, cols, min_contrast)
    if not cause:
        if found is None:
            return ""
        cause = f"findChessboardCornersSB finds the whole board around the {rows}x{cols} found"
    return f"chessboard larger than rows: {rows}, cols: {cols}: {_fix(found)} ({cause})"


def _fix(found: tuple[int, int] | None) -> str:
    """What to set: the size found, or how to count."""
    if found is None:
        return "count its inner corners (one fewer than the squares along each side) and set them"
    return f"set rows: {found[0]}, cols: {found[1]}"


def _window_cause(
    image: NDArray[np.float64], grid: NDArray[np.float64], min_contrast: float
) -> tuple[str, bool]:
    """``(cause, unclear)``: what shows that ``grid`` (rows, cols, 2) is part of a larger board
    (``""`` if nothing does), and whether a side could not be judged or does not end as a
    board's does (its outer squares not seen: :func:`side_status`'s ``"unclear"`` and
    ``"open"``)."""
    rows, cols = grid.shape[:2]
    split = split_cells(image, grid, min_contrast)
    if split:
        return (
            f"the {rows}x{cols} grid found takes every other corner of a larger board: its cells "
            f"are half dark, half light along its {split}",
            False,
        )
    by_axis = _statuses(image, grid, min_contrast)
    more = [
        f"more than {n} {axis}"
        for n, (axis, st) in zip((rows, cols), by_axis.items(), strict=True)
        if "continues" in st
    ]
    unclear = any(v in ("unclear", "open") for st in by_axis.values() for v in st)
    if not more:
        return "", unclear
    return (
        f"the pattern continues beyond the {rows}x{cols} inner corners found: the board has "
        f"{' and '.join(more)} of inner corners",
        unclear,
    )


def split_cells(image: NDArray[np.float64], grid: NDArray[np.float64], min_contrast: float) -> str:
    """Along which axes (``"rows"``, ``"cols"``, both or ``""``) the cells of ``grid`` (R, C, 2),
    pixels, are split into dark and light halves, as when a detector returns every other
    corner of a board larger than the pattern asked for.

    Each cell is sampled at its four quadrants' centres (0.3 and 0.7 of the way along each
    side, bilinear between its corners): in a cell that is one square the four agree; a cell
    two squares wide holds a dark and a light square side by side. An axis is split when the
    median difference across it exceeds :data:`SPLIT_RATIO` of the samples' contrast (their
    90th minus 10th percentile), which must reach ``min_contrast`` (grey levels).
    """
    g = np.asarray(grid, dtype=np.float64)
    p00, p01, p10, p11 = g[:-1, :-1], g[:-1, 1:], g[1:, :-1], g[1:, 1:]
    q = {}
    for u in (0.3, 0.7):  # along the grid's columns (x)
        for v in (0.3, 0.7):  # along its rows (y)
            uv = (1 - u) * (1 - v) * p00 + u * (1 - v) * p01 + (1 - u) * v * p10 + u * v * p11
            q[u, v] = _pixels(image, uv)
    values = np.concatenate([x.ravel() for x in q.values()])
    contrast = np.percentile(values, 90) - np.percentile(values, 10)
    if contrast < min_contrast:
        return ""
    across_x = np.median(np.abs(np.concatenate([q[0.3, v] - q[0.7, v] for v in (0.3, 0.7)])))
    across_y = np.median(np.abs(np.concatenate([q[u, 0.3] - q[u, 0.7] for u in (0.3, 0.7)])))
    axes = [
        name for name, d in (("rows", across_y), ("cols", across_x)) if d > SPLIT_RATIO * contrast
    ]
    return " and ".join(axes)


def _pixels(image: NDArray[np.float64], uv: NDArray[np.float64]) -> NDArray[np.float64]:
    """Grey levels at points ``uv`` (..., 2), pixels, nearest pixel, clipped to the image."""
    h, w = image.shape
    x = np.clip(np.rint(uv[..., 0]).astype(int), 0, w - 1)
    y = np.clip(np.rint(uv[..., 1]).astype(int), 0, h - 1)
    out: NDArray[np.float64] = image[y, x]
    return out


def side_status(image: NDArray[np.float64], g: NDArray[np.float64], min_contrast: float) -> Status:
    """What lies past row 0 of grid ``g`` (R, C, 2), pixels; ``image`` grey levels 0..255.

    ``"continues"``: the outer squares alternate against the border cells and the cells one
    square farther with them (see the module docstring); ``"ends"``: the outer squares
    alternate and the cells farther do not; ``"open"``: the outer squares do not alternate
    (printed under a third of a square wide, or the grid's row 0 is not the board's);
    ``"outside"``: fewer than :data:`MIN_CELLS` of the strips' cells in the image;
    ``"unclear"``: border cells below ``min_contrast``, or a grid too small to judge.
    """
    R, C = g.shape[:2]
    if R < 2 or C < 3:
        return "unclear"
    Hs = _local_homographies(g)
    strips = _strip_means(image, Hs)  # border cells, outer squares, one square farther
    ok = np.isfinite(strips).all(axis=0)
    even = np.arange(C - 1) % 2 == 0
    if ok.sum() < MIN_CELLS or not (ok & even).any() or not (ok & ~even).any():
        # The strips leave the image: nothing beyond this side is in view, for OpenCV's
        # larger-board search either (not asked: it costs a detection).
        return "outside"
    d_border, d_outer, d_past = strips[:, ok & even].mean(1) - strips[:, ok & ~even].mean(1)
    if abs(d_border) < min_contrast:
        return "unclear"
    if -d_outer / d_border < CONTINUE_RATIO:
        return "open"
    # A continued chessboard: each cell two squares out has its border cell's colour.
    past = strips[2, ok]
    expected = np.sign(strips[0, ok] - strips[0, ok].mean())
    agree = np.mean(np.sign(past - past.mean()) == expected)
    if d_past / d_border >= CONTINUE_RATIO and agree >= CONTINUE_AGREEMENT:
        return "continues"
    return "ends"


def _statuses(image: NDArray[np.float64], grid: NDArray[np.float64], min_contrast: float):
    """:func:`side_status` of the four sides of ``grid`` (rows, cols, 2): ``{"rows": [before
    row 0, after the last row], "cols": [before column 0, after the last column]}``."""
    t = grid.transpose(1, 0, 2)
    return {
        "rows": [side_status(image, s, min_contrast) for s in (grid, grid[::-1])],
        "cols": [side_status(image, s, min_contrast) for s in (t, t[::-1])],
    }


def _local_homographies(g: NDArray[np.float64]) -> NDArray[np.float64]:
    """For each cell column c of ``g`` (R, C, 2): the homography grid coordinates -> pixels
    fitted to rows 0..2 and columns c - 1 .. c + 2, (C - 1, 3, 3); all at once by a normalised
    DLT (the least singular vector of each block's 2M x 9 system; NaN where degenerate)."""
    R, C = g.shape[:2]
    blocks = []
    for c in range(C - 1):
        c0, c1 = max(0, c - 1), min(C, c + 3)
        rr, cc = np.mgrid[0 : min(R, 3), c0:c1]
        blocks.append((np.column_stack([cc.ravel(), rr.ravel()]), g[rr.ravel(), cc.ravel()]))
    m = max(len(src) for src, _ in blocks)
    # Blocks at the ends hold fewer points: repeat their first point (a repeated equation
    # changes nothing in a least-squares null vector).
    src = np.stack([np.concatenate([b[0], np.repeat(b[0][:1], m - len(b[0]), 0)]) for b in blocks])
    dst = np.stack([np.concatenate([b[1], np.repeat(b[1][:1], m - len(b[1]), 0)]) for b in blocks])
    return _dlt(src.astype(np.float64), dst.astype(np.float64))


def _dlt(src: NDArray[np.float64], dst: NDArray[np.float64]) -> NDArray[np.float64]:
    """Homographies (B, 3, 3) mapping ``src`` (B, M, 2) to ``dst`` (B, M, 2), normalised DLT."""

    def norm(p):
        mu = p.mean(axis=1, keepdims=True)
        sc = np.sqrt(2.0) / (np.linalg.norm(p - mu, axis=-1).mean(axis=1) + 1e-12)
        T = np.zeros((len(p), 3, 3))
        T[:, 0, 0] = T[:, 1, 1] = sc
        T[:, :2, 2] = -sc[:, None] * mu[:, 0]
        T[:, 2, 2] = 1.0
        return (p - mu) * sc[:, None, None], T

    (x, Ts), (u, Td) = norm(src), norm(dst)
    z, o = np.zeros(x.shape[:2]), np.ones(x.shape[:2])
    X, Y, U, V = x[..., 0], x[..., 1], u[..., 0], u[..., 1]
    ax = np.stack([-X, -Y, -o, z, z, z, U * X, U * Y, U], axis=-1)
    ay = np.stack([z, z, z, -X, -Y, -o, V * X, V * Y, V], axis=-1)
    a = np.concatenate([ax, ay], axis=1)
    h = np.linalg.eigh(np.einsum("bmi,bmj->bij", a, a))[1][..., 0].reshape(-1, 3, 3)
    H = np.linalg.solve(Td, h @ Ts)  # Td^-1 h Ts
    with np.errstate(invalid="ignore", divide="ignore"):
        H = H / H[:, 2:3, 2:3]
    finite = np.asarray(np.isfinite(H).all(axis=(1, 2)), dtype=bool)
    out: NDArray[np.float64] = np.where(finite[:, None, None], H, np.nan)
    return out


#: The strips :func:`side_status` samples: grid row (y) of the patch centres and the patch's
#: scale (the outer squares and the cells beyond them near their inner edge, so that outer
#: squares printed narrower than a square are still seen).
_STRIPS = ((0.5, 1.0), (-0.25, 0.5), (-1.25, 0.5))


def _strip_means(image: NDArray[np.float64], Hs: NDArray[np.float64]) -> NDArray[np.float64]:
    """Mean grey level (3, C - 1) of each cell of the :data:`_STRIPS` along a side, cell c's
    patch (:data:`_PATCH` scaled) centred at grid point ``(c + 0.5, y)`` and mapped by its
    homography ``Hs[c]``; NaN where a patch leaves the image or the board plane's horizon."""
    centre_y = np.array([y0 for y0, _ in _STRIPS])[:, None, None]
    scale = np.array([k for _, k in _STRIPS])[:, None, None]
    x = np.arange(len(Hs))[None, :, None] + 0.5 + scale * _PATCH[:, 0]  # (3, C - 1, 9)
    y = np.broadcast_to(centre_y + scale * _PATCH[:, 1], x.shape)
    pts = np.einsum("cij,scpj->scpi", Hs, np.stack([x, y, np.ones_like(x)], axis=-1))
    with np.errstate(invalid="ignore", divide="ignore"):
        uv = pts[..., :2] / pts[..., 2:]
    h, w = image.shape
    inside = (
        (pts[..., 2] > 0)
        & (uv[..., 0] >= 0)
        & (uv[..., 1] >= 0)
        & (uv[..., 0] <= w - 1)
        & (uv[..., 1] <= h - 1)
    )
    xi = np.where(inside, np.rint(np.nan_to_num(uv[..., 0])), 0).astype(int)
    yi = np.where(inside, np.rint(np.nan_to_num(uv[..., 1])), 0).astype(int)
    vals = np.where(inside, image[yi, xi], np.nan)
    out: NDArray[np.float64] = vals.mean(axis=-1)  # NaN if any sample is outside
    return out


def larger_board(
    gray: NDArray[np.uint8], rows: int, cols: int, min_contrast: float
) -> tuple[int, int] | None:
    """The size (rows', cols') of a whole chessboard in ``gray`` larger than ``rows x cols``
    inner corners, as a target would describe it, or None (:func:`whole_board`)."""
    found = whole_board(gray, rows, cols, min_contrast)
    return found if found is not None and found[0] * found[1] > rows * cols else None


def whole_board(
    gray: NDArray[np.uint8], rows: int, cols: int, min_contrast: float
) -> tuple[int, int] | None:
    """The size (rows', cols') of a whole chessboard in ``gray`` of at least ``rows x cols``
    inner corners, as a target would describe it, or None.

    OpenCV's ``findChessboardCornersSB`` with ``CALIB_CB_LARGER`` (the grid found may be larger
    than the size asked for), for both orientations of the given size. Its answer is taken only
    when every side of the grid it returns ends as a board's does (:func:`side_status`: the
    outer squares alternate, nothing beyond them does): on real images it sometimes adds a row
    along the board's edge, or returns part of the board. Which of the grid's sides is rows is
    read as the target frame defines it (:func:`_target_sizes`: the origin's inner cell dark);
    where both readings are valid, the given size's order is kept.
    """
    image = cv2.GaussianBlur(gray, (5, 5), 0).astype(np.float64)
    for pattern in dict.fromkeys([(cols, rows), (rows, cols)]):
        try:
            ok, corners, meta = cv2.findChessboardCornersSBWithMeta(
                gray, pattern, cv2.CALIB_CB_LARGER
            )
        except cv2.error:  # OpenCV asserts on images smaller than its search window
            continue
        if not ok or meta is None:
            continue
        grid = np.asarray(corners, dtype=np.float64).reshape(*meta.shape[:2], 2)
        sides = _statuses(image, grid, min_contrast)
        sizes = _target_sizes(gray, grid)
        if sizes and all(st == "ends" for v in sides.values() for st in v):
            same_order = [sz for sz in sizes if (sz[0] <= sz[1]) == (rows <= cols)]
            return (same_order or sizes)[0]
    return None


def _target_sizes(gray: NDArray[np.uint8], grid: NDArray[np.float64]) -> list[tuple[int, int]]:
    """The (rows, cols) under which a found grid (h, w, 2), pixels, is a valid target frame.

    The target frame seen from the front: x along a row, y down the rows, the cell between
    corners (0, 0) and (1, 1) dark. The grid is made proper first (its x and y axes in the
    image's orientation: x cross y > 0 with the image's y down), then each of its four rotations
    whose origin cell is darker than the next cell along x gives its shape.
    """
    x = grid[0, -1] - grid[0, 0]
    y = grid[-1, 0] - grid[0, 0]
    g = grid if x[0] * y[1] - x[1] * y[0] > 0 else grid[:, ::-1]
    out = []
    for k in range(4):
        r = np.rot90(g, k)  # a rotation of the indices keeps the frame proper
        if r.shape[0] < 2 or r.shape[1] < 3:
            continue
        origin = _grey(gray, r[:2, :2].reshape(-1, 2).mean(axis=0))
        beside = _grey(gray, r[:2, 1:3].reshape(-1, 2).mean(axis=0))
        if origin < beside:
            out.append((int(r.shape[0]), int(r.shape[1])))
    return list(dict.fromkeys(out))


def _grey(gray: NDArray[np.uint8], uv: NDArray[np.float64]) -> float:
    """Mean grey level of the 3 x 3 pixels around ``uv`` (pixels), clipped to the image."""
    h, w = gray.shape
    x = int(np.clip(np.rint(uv[0]), 1, w - 2))
    y = int(np.clip(np.rint(uv[1]), 1, h - 2))
    return float(gray[y - 1 : y + 2, x - 1 : x + 2].mean())


def not_found_reason(gray: NDArray[np.uint8], rows: int, cols: int, min_contrast: float) -> str:
    """The refusal of a board not found at ``rows x cols`` when a whole board of another size is
    in the image, naming its size (one line); ``""`` if there is none.

    A larger board (:func:`larger_board`: the target smaller than the print), else one of at
    least ``(rows - 1) x (cols - 1)`` (:func:`whole_board`: the squares counted instead of the
    inner corners, one more along each side).
    """
    found = larger_board(gray, rows, cols, min_contrast)
    if found is None and min(rows, cols) > 2:
        found = whole_board(gray, rows - 1, cols - 1, min_contrast)
    if found is None or found == (rows, cols):
        return ""
    n, n_found = rows * cols, found[0] * found[1]
    if n_found == n:
        what = "rows and cols swapped"
    else:
        what = f"the board is {'larger' if n_found > n else 'smaller'} than the target says"
    return (
        f"no chessboard with {rows}x{cols} inner corners found, but one of {found[0]}x{found[1]}: "
        f"set rows: {found[0]}, cols: {found[1]} ({what}; inner corners are one fewer than the "
        "squares along each side)"
    )
