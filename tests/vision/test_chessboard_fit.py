"""The chessboard corners (handeye.vision.chessboard, handeye.vision.corner_fit): the X-junction
fit on drawn and rendered boards against the truth, the batched
neighbour prediction against OpenCV's findHomography, and the topology check against slips of
one row or column."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from render import centred_pose, render

from handeye.vision import Chessboard, project_points
from handeye.vision.chessboard import (
    _check_corners,
    _predict_one,
    predict_from_neighbours,
    topology_suspects,
)
from handeye.vision.corner_fit import fit_corners

S = 30.0  # square, pixels


def _grid(rows=6, cols=8, angle_deg=0.0, origin=(100.0, 100.0)) -> np.ndarray:
    """Exact corners (rows, cols, 2) of a fronto-parallel board of S-pixel squares."""
    a = np.radians(angle_deg)
    R = np.array([[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]])
    rr, cc = np.mgrid[0:rows, 0:cols].astype(float)
    return np.stack([cc * S, rr * S], axis=-1) @ R.T + np.asarray(origin)


def _drawn_board(blur: float, rows=6, cols=8, gradient=0.0) -> tuple[np.ndarray, np.ndarray]:
    """(image, corners) of an axis-aligned board whose edges lie on pixel boundaries, blurred by a
    Gaussian of ``blur`` px, lit with a linear falloff of ``gradient`` per pixel along x."""
    img = np.full((300, 360), 235.0)
    x0, y0 = 60, 60  # top-left of the outer squares, in pixel edges
    for r in range(rows + 1):
        for c in range(cols + 1):
            if (r + c) % 2 == 0:
                ys, xs = y0 + int(r * S), x0 + int(c * S)
                img[ys : ys + int(S), xs : xs + int(S)] = 20.0
    img = cv2.GaussianBlur(img, (0, 0), blur) * (1.0 - gradient * np.arange(360))[None]
    corners = _grid(rows, cols, origin=(x0 + S - 0.5, y0 + S - 0.5))
    return np.clip(np.rint(img), 0, 255).astype(np.uint8), corners


@pytest.mark.parametrize(("blur", "gradient"), [(0.8, 0.0), (1.6, 0.0), (1.2, 1.5e-3)])
def test_fit_finds_drawn_corners(blur, gradient):
    """Started 0.7 px off, every corner of a drawn board is fitted back within 0.03 px (0.05 px
    under a 45% falloff of the light across the image, which the model does not have); all
    converge."""
    img, truth = _drawn_board(blur, gradient=gradient)
    start = truth + np.random.default_rng(1).uniform(-0.5, 0.5, truth.shape)
    theta = np.tile([0.5 * np.pi, 0.0], (truth.size // 2, 1))
    uv, ok = fit_corners(img, start.reshape(-1, 2), theta, 1.0, np.full(truth.size // 2, 13.0))
    assert ok.all()
    assert np.abs(uv - truth.reshape(-1, 2)).max() < (0.05 if gradient else 0.03)


def test_fit_reports_a_corner_it_cannot_fit():
    """A start on a flat grey area does not converge: the start comes back, flagged."""
    img = np.full((100, 100), 128, np.uint8)
    uv, ok = fit_corners(
        img, np.array([[50.0, 50.0]]), np.array([[0.0, 1.6]]), 1.0, np.array([9.0])
    )
    assert not ok[0] and np.array_equal(uv, [[50.0, 50.0]])


@pytest.fixture(scope="module")
def tilted():
    """A 7 x 9 board 62 deg from the optical axis and its true corners."""
    board = Chessboard(7, 9, 0.02)
    K = np.array([[800.0, 0, 399.5], [0, 800.0, 299.5], [0, 0, 1]])
    T = centred_pose(board, 62, 0, 35, 0.5)
    img = render(board, T, K)
    return img, project_points(T, board.object_points(), K, None).reshape(7, 9, 2)


def test_tilted_board_corners_are_fitted(tilted):
    """On a steeply tilted board every corner stays within 0.3 px of the truth, median below
    0.1 px, from starts 0.3 px off."""
    img, truth = tilted
    start = truth + np.random.default_rng(0).normal(0, 0.3, truth.shape)
    res = _check_corners(img, start, "sb")
    err = np.linalg.norm(res.uv - truth.reshape(-1, 2), axis=1)
    assert res.valid.all() and err.max() < 0.3 and np.median(err) < 0.1


def test_occluder_edge_near_a_corner_does_not_pull_it(tilted):
    """A grey patch next to a corner leaves every kept corner within 0.5 px of the truth."""
    img, truth = tilted
    img = img.copy()
    x, y = np.rint(truth[3, 4]).astype(int)
    img[y - 6 : y + 6, x + 4 : x + 30] = 128
    res = _check_corners(img, truth.copy(), "sb")
    err = np.linalg.norm(res.uv - truth.reshape(-1, 2), axis=1)[res.valid]
    assert res.valid.sum() >= 60 and err.max() < 0.5


def test_batched_prediction_equals_findhomography():
    """The batched DLT predicts every corner of an exact perspective grid as OpenCV's
    findHomography on the same neighbours does, within 1e-4 px (its own LM tolerance), also
    with some corners not valid; with 0.3 px of noise (the two minimise different errors)
    within 0.05 px."""
    H = np.array([[1.0, 0.2, 50.0], [0.05, 0.8, 40.0], [4e-4, 2e-4, 1.0]])
    g = _grid(7, 9, angle_deg=20.0, origin=(300.0, 100.0))
    p = np.concatenate([g, np.ones(g.shape[:2] + (1,))], axis=-1) @ H.T
    exact = p[..., :2] / p[..., 2:]
    valid = np.ones(g.shape[:2], bool)
    valid[2, 3] = valid[0, 0] = valid[5, 7] = False
    for pts, tol in (
        (exact, 1e-4),
        (exact + np.random.default_rng(2).normal(0, 0.3, g.shape), 0.05),
    ):
        pred = predict_from_neighbours(pts, valid)
        ref = np.array([[_predict_one(pts, valid, r, c, 2) for c in range(9)] for r in range(7)])
        assert np.abs(pred - ref).max() < tol


def _slips(grid: np.ndarray) -> list[tuple[tuple[int, int], np.ndarray]]:
    """Slips of one row or column: inside, onto the neighbour; at the border, onto the next
    corner beyond the grid (as a grid found inside a larger board would); at a grid corner."""
    out = []
    for (r, c), (dr, dc) in [
        ((3, 4), (-1, 0)),
        ((2, 5), (0, 1)),
        ((0, 3), (-1, 0)),
        ((3, 8), (0, 1)),
        ((0, 0), (0, -1)),
        ((6, 2), (1, 0)),
    ]:
        g = grid.copy()
        g[r, c] = (
            grid[r, c]
            + (grid[min(r + 1, 6), c] - grid[max(r - 1, 0), c]) / (1 + (0 < r < 6)) * dr
            + (grid[r, min(c + 1, 8)] - grid[r, max(c - 1, 0)]) / (1 + (0 < c < 8)) * dc
        )
        out.append(((r, c), g))
    return out


def test_topology_flags_every_slip_and_nothing_else(tilted):
    """Each slip of one row or column is flagged at the slipped corner; the exact tilted grid
    and a 45-degree perspective grid flag nothing."""
    _, truth = tilted
    assert not topology_suspects(truth, np.ones((7, 9), bool)).any()
    H = np.array([[1.0, 0.4, 50.0], [0.0, 0.7, 40.0], [1e-3, 6e-4, 1.0]])
    g = _grid(7, 9, origin=(20.0, 20.0))
    p = np.concatenate([g, np.ones(g.shape[:2] + (1,))], axis=-1) @ H.T
    assert not topology_suspects(p[..., :2] / p[..., 2:], np.ones((7, 9), bool)).any()
    for (r, c), slipped in _slips(truth):
        flags = topology_suspects(slipped, np.ones((7, 9), bool))
        assert flags[r, c], (r, c)


def test_a_slipped_corner_is_never_kept_where_it_slipped(tilted):
    """Started with one corner a row or column off, the check re-fits it at the truth (within
    0.3 px) or drops it; every other corner is kept."""
    img, truth = tilted
    for (r, c), slipped in _slips(truth):
        res = _check_corners(img, slipped, "sb")
        k = r * 9 + c
        assert (not res.valid[k]) or np.linalg.norm(res.uv[k] - truth[r, c]) < 0.3, (r, c)
        assert res.valid.sum() >= 62


def test_a_live_search_leaves_out_only_the_full_resolution_retry(monkeypatch):
    """On a board the searches miss, find_corners retries findChessboardCorners at full
    resolution (the slow step on a partly visible board); live=True stops after the
    downscaled copy; on a board the downscaled search finds, both give the same corners."""
    import handeye.vision.chessboard as chessboard

    img = np.full((1200, 1600), 128, np.uint8)  # larger than the downscaled search's side
    sizes: list[tuple[int, ...]] = []
    classic = cv2.findChessboardCorners
    monkeypatch.setattr(
        chessboard.cv2,
        "findChessboardCorners",
        lambda gray, *a, **k: sizes.append(gray.shape) or classic(gray, *a, **k),
    )
    assert chessboard.find_corners(img, 6, 8).uv is None
    assert sizes[-1] == img.shape  # the full-resolution retry
    sizes.clear()
    assert chessboard.find_corners(img, 6, 8, live=True).uv is None
    assert sizes and all(s != img.shape for s in sizes)
    board, _ = _drawn_board(1.0)
    board = cv2.resize(board, None, fx=4.0, fy=4.0, interpolation=cv2.INTER_CUBIC)
    full, live = chessboard.find_corners(board, 6, 8), chessboard.find_corners(board, 6, 8, True)
    assert full.uv is not None and np.array_equal(full.uv, live.uv)
