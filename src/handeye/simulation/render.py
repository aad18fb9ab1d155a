"""Rendered images of planar calibration targets under a known pose and camera.

The pattern is drawn in a texture whose pixel (c, r) has its centre at target-frame point
``((c + 0.5) / px_per_m - margin, (r + 0.5) / px_per_m - margin, 0)``; the ideal (undistorted)
image is the texture warped by the exact plane-to-image homography ``K [r1 r2 t] A``, so the
ground truth is exact up to sampling. With lens distortion, every output pixel is looked up in
the ideal image at its undistorted position (``cv2.undistortPoints`` iterated to convergence),
which is how a real lens moves the pattern. Then an optional Gaussian blur (optics, defocus)
and Gaussian grey-level noise (sensor), clipped to 8 bits.

Frames: ``T_cam_target`` here is in the target's own frame, that of
:mod:`handeye.vision.targets` (origin at the first grid point, z into the board). The simulator
works in a board-centred frame; :func:`render_view` converts.
OpenCV is imported inside the functions (``import handeye.simulation`` stays light).
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import ArrayLike, NDArray

__all__ = ["PX_PER_M", "render_target", "render_view", "target_texture"]

#: Default texture resolution: 0.25 mm per texture pixel.
PX_PER_M = 4000.0


@lru_cache(maxsize=8)
def _ideal_pixel_map(
    K: tuple[float, ...], dist: tuple[float, ...], width: int, height: int
) -> tuple[NDArray[np.float32], tuple[float, float]]:
    """Undistorted position (H, W, 2) of every pixel of a distorted image, and the top-left
    corner (x0, y0) of their bounding box less 2 pixels (cached: it depends on the camera only)."""
    import cv2

    Km = np.array(K).reshape(3, 3)
    yy, xx = np.mgrid[0:height, 0:width].astype(np.float64)
    pix = np.stack([xx.ravel(), yy.ravel()], axis=1).reshape(-1, 1, 2)
    crit = (cv2.TERM_CRITERIA_COUNT | cv2.TERM_CRITERIA_EPS, 40, 1e-10)
    # OpenCV 4 names the iterated undistortion undistortPointsIter; OpenCV 5 folds it into
    # undistortPoints with a criteria argument (and drops the other name).
    if hasattr(cv2, "undistortPointsIter"):
        ideal = cv2.undistortPointsIter(pix, Km, np.array(dist), None, Km, crit)
    else:
        ideal = cv2.undistortPoints(pix, Km, np.array(dist), None, None, Km, crit)
    ideal = ideal.reshape(height, width, 2)
    x0, y0 = np.floor(ideal.reshape(-1, 2).min(axis=0)) - 2
    out = ideal.astype(np.float32)
    out.flags.writeable = False
    return out, (float(x0), float(y0))


@lru_cache(maxsize=8)
def _cached_texture(target, px_per_m: float) -> tuple[NDArray[np.uint8], float]:
    img, margin = target_texture(target, px_per_m)
    img.flags.writeable = False
    return img, margin


def target_texture(target, px_per_m: float = PX_PER_M) -> tuple[NDArray[np.uint8], float]:
    """Texture image (uint8, light background) of a chessboard or circle grid, and its margin.

    Parameters
    ----------
    target : handeye.vision.targets.Chessboard, CircleGrid or ArucoGrid
    px_per_m : float
        Texture pixels per metre.

    Returns
    -------
    texture : ndarray, shape (H, W), uint8
    margin_m : float
        Distance from the texture's top-left corner to the target origin along x and y, metres.
    """
    import cv2

    from handeye.vision.targets import ArucoGrid, Chessboard, CircleGrid

    if isinstance(target, Chessboard):
        s = target.square_m
        margin = 2.0 * s
        w = (target.cols - 1) * s + 2 * margin
        h = (target.rows - 1) * s + 2 * margin
        W, H = int(round(w * px_per_m)), int(round(h * px_per_m))
        yy, xx = np.mgrid[0:H, 0:W]
        x = (xx + 0.5) / px_per_m - margin
        y = (yy + 0.5) / px_per_m - margin
        inside = (x > -s) & (x < target.cols * s) & (y > -s) & (y < target.rows * s)
        dark = (np.floor(x / s) + np.floor(y / s)) % 2 == 0
        img = np.full((H, W), 235, np.uint8)
        img[inside & dark] = 20
        return img, margin
    if isinstance(target, CircleGrid):
        p = target.pitch_m
        margin = 1.5 * p
        P = target.object_points()
        w = P[:, 0].max() + 2 * margin
        h = P[:, 1].max() + 2 * margin
        W, H = int(round(w * px_per_m)), int(round(h * px_per_m))
        img = np.full((H, W), 235, np.uint8)
        radius = 0.3 * p
        for i, (x, y, _) in enumerate(P):
            r = 0.42 * p if (target.origin_marker and i == 0) else radius
            centre = (
                int(round((x + margin) * px_per_m * 16)),
                int(round((y + margin) * px_per_m * 16)),
            )
            cv2.circle(img, centre, int(round(r * px_per_m * 16)), 20, -1, cv2.LINE_AA, shift=4)
        return img, margin
    if isinstance(target, ArucoGrid):
        return _aruco_grid_texture(target, px_per_m)
    raise TypeError(f"target: expected a Chessboard, CircleGrid or ArucoGrid, got {target!r}")


def _aruco_grid_texture(target, px_per_m: float) -> tuple[NDArray[np.uint8], float]:
    """OpenCV's own drawing of the grid (``GridBoard.generateImage``), one gap of white margin.

    The board must span a whole number of texture pixels (within 1e-6) so that OpenCV's drawing
    is not rescaled: marker and gap sizes in multiples of ``1 / px_per_m``.
    """
    margin = max(target.gap_m, 0.25 * target.marker_m)
    w = target.cols * target.marker_m + (target.cols - 1) * target.gap_m
    h = target.rows * target.marker_m + (target.rows - 1) * target.gap_m
    dims = np.array([w, h, margin, target.marker_m, target.gap_m]) * px_per_m
    if np.any(np.abs(dims - np.rint(dims)) > 1e-6):
        raise ValueError(
            f"target: marker_m and gap_m must be multiples of {1 / px_per_m} m for rendering"
        )
    W, H, M = (int(v) for v in np.rint(dims[:3]))
    if target.layout == "kalibr":
        m, g = (int(v) for v in np.rint(dims[3:]))
        return _kalibr_texture(target, W, H, M, m, g), margin
    img = target.cv_board().generateImage((W + 2 * M, H + 2 * M), marginSize=M, borderBits=1)
    return np.asarray(img, dtype=np.uint8), margin


def _kalibr_texture(target, W: int, H: int, M: int, m: int, g: int) -> NDArray[np.uint8]:
    """Kalibr's AprilGrid as ``kalibr_create_target_pdf`` prints it, in texture pixels (board
    W x H, margin M, marker m, gap g): tag k is OpenCV's marker ``first_id + k`` with two border
    bits turned a half turn, in the print cell of :meth:`ArucoGrid.marker_cells`, with a black
    g x g square at each of its corners (Kalibr's ``symmCorners``)."""
    import cv2

    from handeye.vision.targets import ARUCO_DICTIONARIES

    img = np.full((H + 2 * M, W + 2 * M), 255, np.uint8)
    dictionary = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARIES[target.dictionary])
    for k, (row, col) in enumerate(target.marker_cells()):
        x, y = M + col * (m + g), M + row * (m + g)
        for cx, cy in ((x - g, y - g), (x + m, y - g), (x + m, y + m), (x - g, y + m)):
            img[cy : cy + g, cx : cx + g] = 0
        tag = cv2.aruco.generateImageMarker(dictionary, target.first_id + k, m, borderBits=2)
        img[y : y + m, x : x + m] = np.rot90(tag, 2)
    return img


def render_target(
    target,
    T_cam_target: ArrayLike,
    K: ArrayLike,
    size: tuple[int, int] = (800, 600),
    blur: float = 0.8,
    *,
    dist: ArrayLike | None = None,
    noise_sigma: float = 0.0,
    rng: np.random.Generator | None = None,
    background: int = 128,
    px_per_m: float = PX_PER_M,
) -> NDArray[np.uint8]:
    """Grayscale image (H, W) uint8 of ``target`` at ``T_cam_target`` seen by camera K.

    Parameters
    ----------
    target : Chessboard or CircleGrid
        The target, in its own frame (:mod:`handeye.vision.targets`).
    T_cam_target : array_like, shape (4, 4)
        Pose of the target in the camera, metres.
    K : array_like, shape (3, 3)
        Camera matrix, pixels.
    size : (int, int)
        ``(width, height)`` of the image, pixels.
    blur : float
        Standard deviation of the Gaussian blur, pixels (0: none).
    dist : array_like, shape (5,), optional
        OpenCV distortion ``(k1, k2, p1, p2, k3)``; None: an ideal pinhole.
    noise_sigma : float
        Standard deviation of additive Gaussian grey-level noise (0..255 scale); needs ``rng``.
    rng : numpy.random.Generator, optional
        Source of the image noise.
    background : int
        Grey level outside the texture.
    px_per_m : float
        Texture resolution.
    """
    import cv2

    tex, margin = _cached_texture(target, float(px_per_m))
    # texture pixel centre (c, r) -> target (x, y): x = (c + 0.5) / px_per_m - margin
    A = np.array(
        [
            [1 / px_per_m, 0, 0.5 / px_per_m - margin],
            [0, 1 / px_per_m, 0.5 / px_per_m - margin],
            [0, 0, 1],
        ]
    )
    K = np.asarray(K, dtype=float)
    T = np.asarray(T_cam_target, dtype=float)
    H = K @ np.column_stack([T[:3, 0], T[:3, 1], T[:3, 3]]) @ A
    width, height = int(size[0]), int(size[1])
    d = None if dist is None else np.asarray(dist, dtype=float).ravel()
    if d is None or not np.any(d):
        canvas = np.full((height, width), background, np.uint8)
        img = cv2.warpPerspective(
            tex,
            H,
            (width, height),
            dst=canvas,
            flags=cv2.INTER_AREA,
            borderMode=cv2.BORDER_TRANSPARENT,
        )
    else:
        ideal, (x0, y0) = _ideal_pixel_map(
            tuple(K.ravel().tolist()), tuple(d.tolist()), width, height
        )
        x1, y1 = ideal.reshape(-1, 2).max(axis=0) + 2
        shift = np.array([[1.0, 0.0, -x0], [0.0, 1.0, -y0], [0.0, 0.0, 1.0]])
        big = (int(x1 - x0) + 1, int(y1 - y0) + 1)
        canvas = np.full((big[1], big[0]), background, np.uint8)
        ideal_img = cv2.warpPerspective(
            tex,
            shift @ H,
            big,
            dst=canvas,
            flags=cv2.INTER_AREA,
            borderMode=cv2.BORDER_TRANSPARENT,
        )
        img = cv2.remap(
            ideal_img,
            ideal[..., 0] - np.float32(x0),
            ideal[..., 1] - np.float32(y0),
            cv2.INTER_LINEAR,
            borderMode=cv2.BORDER_CONSTANT,
            borderValue=int(background),
        )
    if blur > 0:
        img = cv2.GaussianBlur(img, (0, 0), blur)
    if noise_sigma > 0:
        if rng is None:
            raise ValueError("rng: image noise needs a numpy.random.Generator")
        noisy = img.astype(np.float64) + rng.normal(0.0, noise_sigma, img.shape)
        img = np.clip(np.rint(noisy), 0, 255).astype(np.uint8)
    return img  # type: ignore[return-value]  # cv2's stubs type a uint8 warp or blur as MatLike


def render_view(
    board,
    camera,
    T_cam_target: ArrayLike,
    rng: np.random.Generator | None = None,
    *,
    blur: float = 0.8,
    noise_sigma: float = 1.0,
) -> NDArray[np.uint8]:
    """Image of a simulator board (:class:`~handeye.simulation.camera.SimBoard`) seen by a
    :class:`~handeye.simulation.camera.CameraModel`, with blur and sensor noise.

    Parameters
    ----------
    board : SimBoard
    camera : CameraModel
    T_cam_target : array_like, shape (4, 4)
        Pose of the simulator's board-centred target frame in the camera, metres.
    rng : numpy.random.Generator, optional
        Source of the image noise (required when ``noise_sigma > 0``).
    blur, noise_sigma : float
        As in :func:`render_target`.
    """
    T_cam_board = np.asarray(T_cam_target, dtype=float) @ board.T_target_board
    return render_target(
        board.chessboard(),
        T_cam_board,
        camera.K,
        camera.image_size,
        blur,
        dist=camera.dist_coeffs,
        noise_sigma=noise_sigma,
        rng=rng,
    )
