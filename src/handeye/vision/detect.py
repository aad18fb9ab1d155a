"""Find a calibration target in one image: image points, their ids and their model points.

:func:`detect` returns a :class:`Detection` whose ids index ``target.object_points()`` and follow
the target-frame convention of :mod:`handeye.vision.targets`. The ordering is made unambiguous
wherever the printed pattern allows it:

1. A grid detector (``findChessboardCorners``, ``findCirclesGrid``) returns its points in an order
   that depends on how the board appears in the image: it may be any map of the point layout onto
   itself, rotations *and* reflections. Every such relabelling is tried (the target's
   ``layout_automorphisms``).
2. Reflections are excluded geometrically: the camera sees the printed side, so the map from the
   target plane to the image keeps its orientation (the determinant of its affine fit is > 0). A
   view so oblique that this cannot be decided is rejected.
3. The pattern's marks choose among the remaining rotations: the colours of the chessboard's inner
   cells (sampled in the blurred image; the origin cell is dark), the one larger dot of an
   origin-marked circle grid (rejected unless exactly one dot is outstanding, relative to the local
   grid spacing, and it sits at a grid corner that can be the origin), the marker ids of ChArUco.
4. What the pattern cannot fix, one image cannot either: a chessboard with ``rows + cols`` even, a
   symmetric circle grid without origin dot, a square grid. Such a detection has
   ``n_orientations > 1``; its order is the candidate whose point 0 is nearest the top-left image
   corner, which is *not* consistent between views. :func:`handeye.vision.views.detect_views`
   makes it consistent from the previous view's pose (or a robot-predicted pose) and rejects a view
   that cannot be decided; the relabelling is :meth:`Detection.relabel`.

Subpixel refinement: ``cornerSubPix`` on chessboard corners (each corner's window the largest
that its neighbouring grid lines, the image border and the lens curvature allow; see
:mod:`handeye.vision.chessboard`); ChArUco corners are interpolated from the markers and refined
by OpenCV's ``CharucoDetector``; circle centres are the blob detector's centroids (see OpenCV's
note on the perspective bias of circle centres).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from handeye.errors import DetectionError, InvalidArgumentError
from handeye.vision.board_extent import not_found_reason, window_reason
from handeye.vision.chessboard import CornerResult, find_corners, grid_spacing
from handeye.vision.targets import (
    ARUCO_DICTIONARIES,
    ArucoGrid,
    Charuco,
    Chessboard,
    CircleGrid,
    Target,
)

__all__ = ["Detection", "detect", "read_image"]

#: Bump when a change alters what detect returns: cached detections of older versions expire.
DETECTOR_VERSION = "2"
#: Chessboard inner-cell contrast (grey levels, 0..255) below which colours are not trusted.
MIN_CELL_CONTRAST = 5.0
#: The origin dot's size / local spacing must exceed every other dot's by this factor.
MIN_ORIGIN_DOT_RATIO = 1.2
#: |sin| of the angle between the board's axes in the image below which a view is edge-on.
MIN_AXIS_SINE = 0.1


@dataclass(frozen=True, eq=False)
class Detection:
    """The target found in one image (or why not).

    Attributes
    ----------
    name : str
        The image's file name (or the name given), used in every message.
    success : bool
        Whether the target was found; if False, ``reason`` says why and the arrays are empty.
    reason : str
        Empty on success.
    ids : ndarray, shape (M,), int
        Indices into ``target.object_points()``, increasing.
    uv : ndarray, shape (M, 2), float64
        Image points, pixels (x right, y down, origin at the centre of the top-left pixel).
    object_points : ndarray, shape (M, 3), float64
        ``target.object_points()[ids]``, metres, target frame.
    image_size : tuple of int
        ``(width, height)`` in pixels.
    n_orientations : int
        How many rotations of the target the image cannot tell apart (1 = unambiguous).
    note : str
        Something the user should fix although the detection succeeded (e.g. a ChArUco board
        found in the other layout than the target's ``legacy`` says); empty otherwise.
    """

    name: str
    success: bool
    reason: str = ""
    ids: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    uv: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    object_points: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    image_size: tuple[int, int] = (0, 0)
    n_orientations: int = 1
    note: str = ""

    @property
    def ambiguous(self) -> bool:
        """True when the orientation could not be fixed from this image alone."""
        return self.n_orientations > 1

    def raise_if_failed(self) -> Detection:
        """Return self, or raise :class:`DetectionError` ``"<name>: <reason>"``."""
        if not self.success:
            raise DetectionError(f"{self.name}: {self.reason}")
        return self

    def relabel(self, perm: np.ndarray, target: Target) -> Detection:
        """The same image points with point ``i`` renamed ``perm[i]`` (a target symmetry).

        Parameters
        ----------
        perm : array_like, shape (N,), int
            A row of ``target.symmetry_permutations()``.
        target : Target
            The detected target.
        """
        perm = np.asarray(perm)
        ids = perm[self.ids]
        order = np.argsort(ids)
        return Detection(
            name=self.name,
            success=self.success,
            reason=self.reason,
            ids=ids[order],
            uv=self.uv[order],
            object_points=target.object_points()[ids[order]],
            image_size=self.image_size,
            n_orientations=self.n_orientations,
            note=self.note,
        )


def read_image(path: str | Path) -> np.ndarray:
    """Read an image file as 8-bit grayscale, shape (H, W) pixels, once its header's size is
    within :func:`handeye.limits.max_image_pixels`.

    Raises
    ------
    DetectionError
        ``"<path>: unreadable image (...)"`` if the file is missing, not an image, or of a
        format whose size cannot be read from its header
        (:func:`handeye.io.image_header.check_image_header`).
    ResourceLimitError
        More pixels than the limit (before decoding).
    """
    from handeye.io.image_header import check_image_header

    p = Path(path)
    if not p.is_file():
        raise DetectionError(f"{p}: unreadable image (no such file)")
    check_image_header(p, str(p), DetectionError)
    img = cv2.imread(str(p), cv2.IMREAD_GRAYSCALE)
    if img is None:
        raise DetectionError(f"{p}: unreadable image (OpenCV cannot decode it)")
    return img


def _to_gray(image: np.ndarray) -> np.ndarray:
    img = np.asarray(image)
    if img.ndim == 3 and img.shape[2] == 3:
        img = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    elif img.ndim == 3 and img.shape[2] == 4:
        img = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY)
    elif img.ndim != 2:
        raise InvalidArgumentError(f"image: expected shape (H, W) or (H, W, 3), got {img.shape}")
    if img.dtype != np.uint8:
        if img.dtype.kind == "f" and img.max(initial=0) <= 1.0:
            img = img * 255.0
        img = np.clip(img, 0, 255).astype(np.uint8)
    return img


def detect(
    image: np.ndarray | str | Path,
    target: Target,
    *,
    name: str | None = None,
    min_points: int | None = None,
    blob_params: Mapping[str, Any] | None = None,
    aruco_params: Mapping[str, Any] | None = None,
    raise_on_failure: bool = False,
    live: bool = False,
) -> Detection:
    """Detect ``target`` in ``image`` and order its points unambiguously where possible.

    Parameters
    ----------
    image : ndarray, shape (H, W) or (H, W, 3) BGR, or path
        The image; a path is read with :func:`read_image` (which raises on an unreadable file).
    target : Chessboard, Charuco or CircleGrid
        What to look for.
    name : str, optional
        Name used in messages; default the file name, or ``"image"``.
    min_points : int, optional
        Fewest points accepted (ChArUco and ArUco grids: default 4, PnP's minimum, whether
        they determine a pose is :func:`handeye.vision.detect_views`'s rule; chessboards and
        circle grids need every point).
    blob_params : mapping, optional
        Overrides of ``cv2.SimpleBlobDetector_Params`` attributes for circle grids.
    aruco_params : mapping, optional
        Overrides of ``cv2.aruco.DetectorParameters`` attributes for ChArUco, e.g.
        ``{"errorCorrectionRate": 1.0}`` for blurred markers.
    raise_on_failure : bool
        Raise :class:`DetectionError` instead of returning an unsuccessful detection.
    live : bool
        A live preview's detection, bounded in time: a chessboard's slowest search (a
        full-resolution retry, seconds on a partly visible board) is left out
        (:func:`handeye.vision.chessboard.find_corners`); other targets are unchanged.

    Returns
    -------
    Detection
        ``success`` False with a ``reason`` when the target is not found or is ambiguous in a
        way that cannot be resolved later (a reflection, no outstanding origin dot, ...).
    """
    if isinstance(image, str | Path):
        name = name or Path(image).name
        image = read_image(image)
    name = name or "image"
    gray = _to_gray(image)
    size = (int(gray.shape[1]), int(gray.shape[0]))
    if isinstance(target, Chessboard):
        det = _detect_chessboard(gray, target, name, size, live)
    elif isinstance(target, Charuco):
        det = _detect_charuco(gray, target, name, size, min_points, aruco_params)
    elif isinstance(target, CircleGrid):
        det = _detect_circles(gray, target, name, size, blob_params)
    elif isinstance(target, ArucoGrid):
        det = _detect_aruco_grid(gray, target, name, size, min_points, aruco_params)
    else:
        raise InvalidArgumentError(
            f"target: expected a Chessboard, Charuco or CircleGrid, got {target!r}"
        )
    if raise_on_failure:
        det.raise_if_failed()
    return det


def _fail(name: str, size: tuple[int, int], reason: str) -> Detection:
    return Detection(name=name, success=False, reason=reason, image_size=size)


def _success(name, size, target, ids, uv, n_orientations=1) -> Detection:
    ids = np.asarray(ids, dtype=np.int64)
    order = np.argsort(ids)
    ids = ids[order]
    return Detection(
        name=name,
        success=True,
        ids=ids,
        uv=np.asarray(uv, dtype=np.float64).reshape(-1, 2)[order],
        object_points=target.object_points()[ids],
        image_size=size,
        n_orientations=int(n_orientations),
    )


def _orientations(
    target: Target, raw_uv: np.ndarray, score, name: str, what: str
) -> tuple[np.ndarray | None, int, str]:
    """Choose the labelling of raw grid points (steps 1-4 of the module docstring).

    ``score(perm)`` rates a proper labelling (raw point k is target point perm[k]); lower is
    better, and labellings related by a target symmetry must score the same. ``score`` may return
    a string: the reason to reject the view. Returns (perm, n_orientations, reason).
    """
    P = target.object_points()[:, :2]
    proper = []
    for _M, perm, _ in target.layout_automorphisms():
        X = np.column_stack([P[perm], np.ones(len(perm))])
        coef, *_ = np.linalg.lstsq(X, raw_uv, rcond=None)
        A = coef[:2].T  # uv ~ A @ xy + b
        sine = np.linalg.det(A) / (np.linalg.norm(A[:, 0]) * np.linalg.norm(A[:, 1]))
        if abs(sine) < MIN_AXIS_SINE:
            return None, 0, f"{what} seen edge-on (|sin| of the axis angle {abs(sine):.3f})"
        if sine > 0:
            proper.append(perm)
    score_list = []
    for perm in proper:
        s = score(perm)
        if isinstance(s, str):
            return None, 0, s
        score_list.append(float(s))
    scores = np.array(score_list)
    best = scores.min()
    group = [p for p, s in zip(proper, scores, strict=True) if s <= best + 1e-9 * (1 + abs(best))]
    # Symmetric candidates score alike; among them take the one whose point 0 is nearest the
    # top-left image corner (deterministic, but not consistent across views).
    pick = min(group, key=lambda p: float(raw_uv[np.argmax(p == 0)].sum()))
    return pick, len(group), ""


def _detect_chessboard(gray, target: Chessboard, name, size, live: bool = False) -> Detection:
    found = find_corners(gray, target.rows, target.cols, live)
    if found.uv is None:
        return _fail(
            name,
            size,
            not_found_reason(gray, target.rows, target.cols, MIN_CELL_CONTRAST)
            or f"no chessboard with {target.rows}x{target.cols} inner corners found "
            "(findChessboardCornersSB and findChessboardCorners)",
        )
    raw = found.uv
    blurred = cv2.GaussianBlur(gray, (5, 5), 0).astype(np.float64)
    grid = raw.reshape(target.rows, target.cols, 2)
    window = window_reason(gray, blurred, grid, MIN_CELL_CONTRAST)
    if window:  # part of a larger board: its corners would name the wrong model points
        return _fail(name, size, window)
    r, c = np.mgrid[0 : target.rows - 1, 0 : target.cols - 1]
    r, c = r.ravel(), c.ravel()
    dark = target.cell_is_dark(r, c)
    corner_ids = np.stack(
        [
            r * target.cols + c,
            r * target.cols + c + 1,
            (r + 1) * target.cols + c,
            (r + 1) * target.cols + c + 1,
        ]
    )

    def score(perm):
        uv_by_id = np.empty_like(raw)
        uv_by_id[perm] = raw
        centres = uv_by_id[corner_ids].mean(axis=0)
        xi = np.clip(np.rint(centres[:, 0]).astype(int), 0, size[0] - 1)
        yi = np.clip(np.rint(centres[:, 1]).astype(int), 0, size[1] - 1)
        values = blurred[yi, xi]
        if dark.all():  # a single cell: compare it with the image around the board
            return float(values[dark].mean() - np.median(blurred))
        return float(values[dark].mean() - values[~dark].mean())

    perm, n, reason = _orientations(target, raw, score, name, "chessboard")
    if perm is None:
        return _fail(name, size, reason)
    contrast = -score(perm)
    if contrast < -MIN_CELL_CONTRAST and target.rows != target.cols:
        return _fail(
            name,
            size,
            f"chessboard colours are inverted (the cell at the origin is light; contrast "
            f"{contrast:.1f} grey levels): rows and cols are swapped, use rows: {target.cols}, "
            f"cols: {target.rows}",
        )
    if contrast < MIN_CELL_CONTRAST:
        return _fail(
            name,
            size,
            f"chessboard cell colours not distinguishable (contrast {contrast:.1f} grey levels "
            f"< {MIN_CELL_CONTRAST})",
        )
    return _chessboard_success(name, size, target, perm, found, n)


def _chessboard_success(name, size, target, perm, found: CornerResult, n: int) -> Detection:
    """The detection of the corners the per-corner check kept (at least 4 and not collinear)."""
    keep = found.valid
    assert found.uv is not None  # _detect_chessboard returned before on no corners
    if keep.sum() < max(4, target.rows * target.cols // 2):
        return _fail(
            name,
            size,
            f"corner check: only {int(keep.sum())} of {target.rows * target.cols} corners agree "
            f"with their neighbours (worst {found.worst_px:.1f} px off)",
        )
    return _success(name, size, target, perm[keep], found.uv[keep], n)


def _blob_detector(size, blob_params):
    params = cv2.SimpleBlobDetector_Params()
    params.maxArea = max(5000.0, 0.02 * size[0] * size[1])
    for key, value in (blob_params or {}).items():
        if not hasattr(params, key):
            raise InvalidArgumentError(
                f"blob_params: SimpleBlobDetector_Params has no attribute {key!r}"
            )
        setattr(params, key, value)
    return cv2.SimpleBlobDetector_create(params)


def _detect_circles(gray, target: CircleGrid, name, size, blob_params) -> Detection:
    """The dots of a circle grid (blob centres, pixels), oriented by the larger origin dot if
    the grid has one."""
    detector = _blob_detector(size, blob_params)
    ok, centres = _find_circle_grid(gray, target, detector)
    what = "asymmetric" if target.asymmetric else "symmetric"
    if not ok:
        return _fail(
            name, size, f"no {what} circle grid of {target.rows}x{target.cols} dots found"
        )
    raw = centres.reshape(-1, 2).astype(np.float64)
    if not target.origin_marker:
        perm, n, reason = _orientations(target, raw, lambda perm: 0.0, name, "circle grid")
        if perm is None:
            return _fail(name, size, reason)
        return _success(name, size, target, perm, raw, n)
    big, reason = _origin_dot(gray, target, detector, raw)
    if big is None:
        return _fail(name, size, reason)

    def score(perm):
        return 0.0 if perm[big] == 0 else 1.0

    perm, n, reason = _orientations(target, raw, score, name, "circle grid")
    if perm is None:
        return _fail(name, size, reason)
    if perm[big] != 0:
        return _fail(
            name,
            size,
            f"the larger dot is at a grid corner that cannot be the origin of a {target.rows}x"
            f"{target.cols} grid seen from the front (rows and cols swapped?)",
        )
    return _success(name, size, target, perm, raw, n)


def _find_circle_grid(gray, target: CircleGrid, detector):
    """OpenCV's circle grid search, retried with clustering: (found, centres in pixels)."""
    pattern = (target.cols, target.rows)
    kind = cv2.CALIB_CB_ASYMMETRIC_GRID if target.asymmetric else cv2.CALIB_CB_SYMMETRIC_GRID
    ok, centres = cv2.findCirclesGrid(gray, pattern, flags=kind, blobDetector=detector)
    if not ok:
        ok, centres = cv2.findCirclesGrid(
            gray, pattern, flags=kind | cv2.CALIB_CB_CLUSTERING, blobDetector=detector
        )
    return ok, centres


def _origin_dot(gray, target: CircleGrid, detector, raw: np.ndarray):
    """The index in ``raw`` (grid centres, pixels) of the single larger dot at a grid corner,
    from the blobs' sizes; (None, why) if there is none."""
    keypoints = detector.detect(gray)
    kp_xy = np.array([k.pt for k in keypoints])
    kp_size = np.array([k.size for k in keypoints])
    nearest = np.argmin(np.linalg.norm(raw[:, None] - kp_xy[None], axis=-1), axis=1)
    spacing = grid_spacing(raw.reshape(target.rows, target.cols, 2)).ravel()
    if np.any(np.linalg.norm(kp_xy[nearest] - raw, axis=1) > 0.25 * spacing):
        return None, "circle grid centres do not match the detected blobs"
    ratio = kp_size[nearest] / spacing
    order = np.argsort(ratio)
    big, runner_up = order[-1], order[-2]
    if ratio[big] < MIN_ORIGIN_DOT_RATIO * ratio[runner_up]:
        return None, (
            "no single larger origin dot: the largest dot is only "
            f"{ratio[big] / ratio[runner_up]:.2f} times the next (need >= {MIN_ORIGIN_DOT_RATIO})"
        )
    corners = {0, target.cols - 1, (target.rows - 1) * target.cols, target.rows * target.cols - 1}
    if int(big) not in corners:
        return None, "the larger dot is not at a corner of the circle grid"
    return big, ""


def _aruco_parameters(aruco_params):
    params = cv2.aruco.DetectorParameters()
    for key, value in (aruco_params or {}).items():
        if not hasattr(params, key):
            raise InvalidArgumentError(
                f"aruco_params: DetectorParameters has no attribute {key!r}"
            )
        setattr(params, key, value)
    return params


def _min_points(min_points, default: int) -> int:
    n = default if min_points is None else int(min_points)
    if n < 4:
        raise InvalidArgumentError(f"min_points: PnP needs at least 4 points, got {n}")
    return n


def _detect_aruco_grid(gray, target: ArucoGrid, name, size, min_points, aruco_params):
    """The grid's markers (sub-pixel corners); partial views are fine, unknown ids ignored."""
    min_points = _min_points(min_points, 4)
    params = _aruco_parameters(aruco_params)
    if not aruco_params or "cornerRefinementMethod" not in aruco_params:
        params.cornerRefinementMethod = cv2.aruco.CORNER_REFINE_SUBPIX
    if not aruco_params or "markerBorderBits" not in aruco_params:
        params.markerBorderBits = target.border_bits  # Kalibr prints two border bits
    dictionary = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARIES[target.dictionary])
    corners, ids, _ = cv2.aruco.ArucoDetector(dictionary, params).detectMarkers(gray)
    n_markers = 0 if ids is None else len(ids)
    k = np.zeros(0, dtype=np.int64) if ids is None else ids.ravel().astype(np.int64)
    k = k - target.first_id
    inside = (k >= 0) & (k < target.rows * target.cols)
    if n_markers and not inside.any():
        return _fail(
            name,
            size,
            f"{n_markers} markers found but none of ids {target.first_id}.."
            f"{target.first_id + target.rows * target.cols - 1} ({target.dictionary}): wrong "
            "first_id or dictionary?",
        )
    k = k[inside]
    if len(np.unique(k)) != len(k):
        return _fail(name, size, "a marker id of the grid was found twice")
    point_ids = (4 * k[:, None] + np.arange(4)[None]).ravel()
    if len(point_ids) < min_points:
        return _fail(
            name,
            size,
            f"only {len(k)} of the grid's {target.rows * target.cols} markers found "
            f"({len(point_ids)} corners, need >= {min_points})",
        )
    uv = np.concatenate([corners[i].reshape(4, 2) for i in np.nonzero(inside)[0]])
    if target.layout == "kalibr":
        uv = _refine_kalibr_corners(gray, uv, target)
    return _success(name, size, target, point_ids, uv)


def _refine_kalibr_corners(gray, uv: np.ndarray, target: ArucoGrid) -> np.ndarray:
    """Kalibr's tag corners refined to the X-corner each forms with its corner square.

    The corner squares touch the tags, so the marker contour OpenCV fits runs into them and its
    corners sit pixels off; ``cv2.cornerSubPix`` (as Kalibr does) moves each to the saddle
    point. The window's half-width is 0.8 of the smaller of the tag's border (2 of its 10 bits)
    and the gap, measured on the tag's image side, so that it sees only that X-corner.
    """
    quads = uv.reshape(-1, 4, 2)
    side = np.linalg.norm(quads - np.roll(quads, 1, axis=1), axis=2).min()
    bit_px = side / (6 + 2 * target.border_bits)
    gap_px = side * target.gap_m / target.marker_m
    half = max(2, int(0.8 * min(2 * bit_px, gap_px)))
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 40, 0.01)
    pts = np.ascontiguousarray(uv, dtype=np.float32).reshape(-1, 1, 2)
    cv2.cornerSubPix(gray, pts, (half, half), (-1, -1), criteria)
    return pts.reshape(-1, 2).astype(np.float64)


def _detect_charuco(gray, target: Charuco, name, size, min_points, aruco_params) -> Detection:
    min_points = _min_points(min_points, 4)
    params = _aruco_parameters(aruco_params)
    board, corners, ids, n_markers = _charuco_corners(gray, target, params)
    n = 0 if ids is None else len(ids)
    note = ""
    if n_markers > 0 and (n < min_points or n < n_markers // 4):
        # Markers but (almost) no corners: the board may be in the other layout (OpenCV's
        # legacy pattern for an even number of rows moves the markers to the other squares),
        # or squares_x and squares_y swapped (the marker ids then sit in other squares).
        found = _charuco_alternative(gray, target, params, max(min_points, 2 * n))
        if found is not None and found[0].squares_x != target.squares_x:
            return _fail(name, size, _charuco_swapped(target, found[0], found[4], n, n_markers))
        if found is not None:
            board, corners, ids, n = found[1:]
            note = (
                f"ChArUco board found in {'OpenCV' if target.legacy else 'the legacy'} layout "
                f"(the target says legacy: {str(target.legacy).lower()}; set legacy: "
                f"{str(not target.legacy).lower()})"
            )
    if n < min_points:
        return _fail(
            name,
            size,
            f"only {n} ChArUco corners found from {n_markers} markers (need >= {min_points}; "
            "the other layout and squares_x, squares_y swapped tried where they differ)",
        )
    ids = ids.ravel().astype(np.int64)
    if board.checkCharucoCornersCollinear(ids.astype(np.int32).reshape(-1, 1)):
        return _fail(name, size, f"the {n} ChArUco corners found are collinear")
    det = _success(name, size, target, ids, corners.reshape(-1, 2))
    return dataclasses.replace(det, note=note) if note else det


def _charuco_alternative(gray, target: Charuco, params, at_least: int):
    """``(other target, board, corners, ids, n)`` of the description that finds the most
    ChArUco corners (at least ``at_least``) among the other layout and, for a board that is not
    square, squares_x and squares_y swapped in either layout; None if none does. The layouts
    differ only for an even squares_y (OpenCV's ``setLegacyPattern``)."""
    swapped = dataclasses.replace(target, squares_x=target.squares_y, squares_y=target.squares_x)
    flip = not target.legacy
    others = [dataclasses.replace(target, legacy=flip)] if target.squares_y % 2 == 0 else []
    if target.squares_x != target.squares_y:
        others.append(swapped)
        if swapped.squares_y % 2 == 0:
            others.append(dataclasses.replace(swapped, legacy=flip))
    best = None
    for other in others:
        board, corners, ids, _ = _charuco_corners(gray, other, params)
        n = 0 if ids is None else len(ids)
        if n >= at_least and (best is None or n > best[4]):
            best = (other, board, corners, ids, n)
    return best


def _charuco_swapped(target: Charuco, other: Charuco, n_other: int, n: int, n_markers: int) -> str:
    """The refusal of a ChArUco board found with squares_x and squares_y swapped (one line)."""
    legacy = f", legacy: {str(other.legacy).lower()}" if other.legacy != target.legacy else ""
    return (
        f"squares_x and squares_y swapped: use squares_x: {other.squares_x}, squares_y: "
        f"{other.squares_y}{legacy} ({n_other} ChArUco corners from {n_markers} markers with "
        f"them, {n} as given; squares_x counts the squares along the board's x axis, "
        "docs/formats.md)"
    )


def _charuco_corners(gray, target: Charuco, params):
    """``(board, corners, ids, n_markers)`` of OpenCV's CharucoDetector for ``target``."""
    board = target.cv_board()
    detector = cv2.aruco.CharucoDetector(board, cv2.aruco.CharucoParameters(), params)
    corners, ids, _marker_corners, marker_ids = detector.detectBoard(gray)
    return board, corners, ids, 0 if marker_ids is None else len(marker_ids)
