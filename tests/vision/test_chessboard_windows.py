"""The chessboard corners' cornerSubPix windows (handeye.vision.chessboard): their geometry on
exact grids, the edge spread and line curvature they are built from, and the refined corners on
rendered boards against the truth."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from render import centred_pose, render

from handeye.vision import Chessboard, project_points
from handeye.vision.chessboard import (
    CURVATURE_BIAS_COEF,
    CURVATURE_BIAS_PX,
    SUBPIX_GRADIENT_VAR,
    WINDOW_MARGIN,
    _check_corners,
    edge_spread,
    line_curvature,
    window_half,
)

S = 30.0  # square, pixels


def _grid(rows=6, cols=8, angle_deg=0.0, origin=(100.0, 100.0)) -> np.ndarray:
    """Exact corners (rows, cols, 2) of a fronto-parallel board of S-pixel squares."""
    a = np.radians(angle_deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    rr, cc = np.mgrid[0:rows, 0:cols].astype(float)
    return np.stack([cc * S, rr * S], axis=-1) @ R.T + np.asarray(origin)


def _drawn_board(blur: float, rows=6, cols=8) -> tuple[np.ndarray, np.ndarray]:
    """(image, corners) of an axis-aligned board whose edges lie on pixel boundaries, blurred by a
    Gaussian of ``blur`` px: every edge's profile is a 1 px box convolved with that Gaussian."""
    img = np.full((300, 360), 235.0)
    x0, y0 = 60, 60  # top-left of the outer squares, in pixel edges
    for r in range(rows + 1):
        for c in range(cols + 1):
            if (r + c) % 2 == 0:
                ys, xs = y0 + int(r * S), x0 + int(c * S)
                img[ys : ys + int(S), xs : xs + int(S)] = 20.0
    img = cv2.GaussianBlur(img, (0, 0), blur)
    corners = _grid(rows, cols, origin=(x0 + S - 0.5, y0 + S - 0.5))
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), corners


def test_window_keeps_its_margin_from_the_neighbouring_lines():
    """On an axis-aligned grid every window (border corners too) ends the margin short of the
    next line; turned 45 degrees the square window shrinks by sqrt(2)."""
    spread = 1.0
    margin = WINDOW_MARGIN * np.sqrt(spread**2 + SUBPIX_GRADIENT_VAR)
    h = window_half(_grid(), spread, (1000, 1000))
    assert np.all(h == np.floor(S - margin))
    h45 = window_half(_grid(angle_deg=45.0, origin=(400.0, 200.0)), spread, (1000, 1000))
    assert np.all(h45 == np.floor((S - margin) / np.sqrt(2.0)))


def test_window_stays_inside_the_image():
    """A corner 8 px from the image's left edge gets a window of at most 7 px (one pixel kept
    for the gradient), at least 2."""
    g = _grid(origin=(8.0, 100.0))
    h = window_half(g, 1.0, (1000, 1000))
    assert np.all(h[:, 0] == 7) and h[:, 1:].min() > 7
    assert window_half(_grid(origin=(0.0, 100.0)), 1.0, (1000, 1000)).min() == 2


def test_line_curvature_of_straight_and_bent_lines():
    """Rows bent into parabolas y = kappa x^2 / 2 have curvature kappa at their vertex (the
    straight columns none); a homography keeps lines straight, so a perspective grid has none."""
    kappa = 1e-3
    g = _grid(cols=9, origin=(0.0, 0.0))
    x = g[..., 0] - 4 * S
    bent = g.copy()
    bent[..., 1] += 0.5 * kappa * x**2
    k = line_curvature(bent)
    assert k[:, 4] == pytest.approx(kappa, rel=0.02)
    H = np.array([[1.0, 0.2, 50.0], [0.05, 0.8, 40.0], [4e-4, 2e-4, 1.0]])
    p = np.concatenate([g, np.ones(g.shape[:2] + (1,))], axis=-1) @ H.T
    assert line_curvature(p[..., :2] / p[..., 2:]).max() < 1e-9


def test_window_bounded_by_the_curvature_bias():
    """On bent lines the window stops where the curvature bias would reach its budget."""
    kappa = 1e-3
    g = _grid(cols=9, origin=(50.0, 50.0))
    g[..., 1] += 0.5 * kappa * (g[..., 0] - 50.0 - 4 * S) ** 2
    h = window_half(g, 1.0, (1000, 1000))
    limit = np.sqrt(CURVATURE_BIAS_PX / (CURVATURE_BIAS_COEF * kappa))
    assert h.max() <= limit and h[:, 4].min() == np.floor(limit)


@pytest.mark.parametrize("blur", [0.7, 1.5, 2.5])
def test_edge_spread_measures_the_blur(blur):
    """The edge spread of a drawn board is the profile's standard deviation, sqrt(blur^2 + 1/12)
    (the Gaussian and the pixel's box), within 10%."""
    img, corners = _drawn_board(blur)
    assert edge_spread(img, corners) == pytest.approx(np.hypot(blur, np.sqrt(1 / 12)), rel=0.1)


@pytest.fixture(scope="module")
def tilted():
    """A 7 x 9 board 62 deg from the optical axis, its true corners and an 11 px window's."""
    board = Chessboard(7, 9, 0.02)
    K = np.array([[800.0, 0, 399.5], [0, 800.0, 299.5], [0, 0, 1]])
    T = centred_pose(board, 62, 0, 35, 0.5)
    img = render(board, T, K)
    truth = project_points(T, board.object_points(), K, None).reshape(7, 9, 2)
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_COUNT, 30, 1e-3)
    fixed = cv2.cornerSubPix(
        img, truth.reshape(-1, 1, 2).astype(np.float32), (11, 11), (-1, -1), crit
    )
    return img, truth, fixed.reshape(7, 9, 2)


def test_tilted_board_corners_follow_the_foreshortened_square(tilted):
    """On a steeply tilted board (where an 11 px window reaches the next line and moves a corner
    by over 1 px) every refined corner stays within 0.3 px of the truth, median below 0.1 px."""
    img, truth, fixed = tilted
    assert np.linalg.norm(fixed - truth, axis=-1).max() > 1.0
    start = truth + np.random.default_rng(0).normal(0, 0.3, truth.shape)
    res = _check_corners(img, start, "sb")
    err = np.linalg.norm(res.uv - truth.reshape(-1, 2), axis=1)
    assert res.valid.all() and err.max() < 0.3 and np.median(err) < 0.1


def test_occluder_edge_in_a_window_does_not_pull_the_corner(tilted):
    """A grey patch next to a corner (its edges inside the neighbours' windows, farther than the
    gross tolerance allows to see) leaves every kept corner within 0.5 px of the truth."""
    img, truth, _ = tilted
    img = img.copy()
    x, y = np.rint(truth[3, 4]).astype(int)
    img[y - 6 : y + 6, x + 4 : x + 30] = 128
    res = _check_corners(img, truth.copy(), "sb")
    err = np.linalg.norm(res.uv - truth.reshape(-1, 2), axis=1)[res.valid]
    assert res.valid.sum() >= 60 and err.max() < 0.5
