"""A chessboard target smaller than the printed board is refused naming the cause and, where
OpenCV finds the whole board, the values to set; the whole board never is."""

from __future__ import annotations

import cv2
import numpy as np
import pytest
from render import centred_pose, render

from handeye.simulation.render import render_target
from handeye.vision import Chessboard, detect, project_points
from handeye.vision.board_extent import (
    larger_board,
    side_status,
    split_cells,
    window_reason,
)
from handeye.vision.detect import MIN_CELL_CONTRAST

BIG = Chessboard(7, 10, 0.025)
#: Board poses (XYZ Euler angles, degrees): the last two turn the board a quarter and three
#: quarters, so that its rows run up the image.
POSES = [(10, -5, 0), (-25, 15, 200), (0, 20, 90), (30, 0, 270)]


def _image(T, K, distorted=False):
    if not distorted:
        return render(BIG, T, K)
    rng = np.random.default_rng(5)
    dist = [-0.2, 0.08, 0.0, 0.0, 0.0]
    return render_target(BIG, T, K, (800, 600), 1.2, dist=dist, noise_sigma=3.0, rng=rng)


def _corners(T, K, rows, cols, r0=0, c0=0, step=1, distorted=False):
    """The true image points (rows, cols, 2) of BIG's corners from (r0, c0), ``step`` apart."""
    P = BIG.object_points().reshape(BIG.rows, BIG.cols, 3)
    P = P[r0 : r0 + step * rows : step, c0 : c0 + step * cols : step]
    dist = np.array([-0.2, 0.08, 0.0, 0.0, 0.0]) if distorted else None
    uv = project_points(T, np.ascontiguousarray(P.reshape(-1, 3)), K, dist)
    return uv.reshape(rows, cols, 2)


def _blurred(img):
    return cv2.GaussianBlur(img, (5, 5), 0).astype(np.float64)


@pytest.mark.parametrize("angles", POSES)
@pytest.mark.parametrize("distorted", [False, True])
def test_a_window_of_a_larger_board_is_named_with_the_values_to_set(K_synth, angles, distorted):
    """A 6 x 9 window of a 7 x 10 board (at either corner, the board turned any way, through a
    distorted lens with noise) continues past one row side and one column side; the refusal
    says so and names rows: 7, cols: 10, which OpenCV's larger search finds."""
    T = centred_pose(BIG, *angles, 0.7)
    img = _image(T, K_synth, distorted)
    for r0, c0 in [(0, 0), (1, 1)]:
        grid = _corners(T, K_synth, 6, 9, r0, c0, distorted=distorted)
        why = window_reason(img, _blurred(img), grid, MIN_CELL_CONTRAST)
        assert why == (
            "chessboard larger than rows: 6, cols: 9: set rows: 7, cols: 10 (the pattern "
            "continues beyond the 6x9 inner corners found: the board has more than 6 rows and "
            "more than 9 cols of inner corners)"
        ), why


@pytest.mark.parametrize("angles", POSES)
def test_a_window_one_side_short_names_that_side(K_synth, angles):
    """7 x 9 and 6 x 10 windows of the 7 x 10 board: only the short axis continues."""
    T = centred_pose(BIG, *angles, 0.7)
    img = _image(T, K_synth)
    why = window_reason(img, _blurred(img), _corners(T, K_synth, 7, 9, 0, 1), MIN_CELL_CONTRAST)
    assert why.endswith("the board has more than 9 cols of inner corners)")
    why = window_reason(img, _blurred(img), _corners(T, K_synth, 6, 10, 1, 0), MIN_CELL_CONTRAST)
    assert why.endswith("the board has more than 6 rows of inner corners)")


@pytest.mark.parametrize("angles", [*POSES, (35, -30, 45), (-40, 10, 135), (5, 40, 315)])
@pytest.mark.parametrize("distorted", [False, True])
def test_the_whole_board_is_never_a_window(K_synth, angles, distorted):
    """The 7 x 10 board's own corners: every side ends (the renderer's white margin of one
    square, then the grey background), nothing is refused."""
    T = centred_pose(BIG, *angles, 0.7)
    img = _image(T, K_synth, distorted)
    grid = _corners(T, K_synth, 7, 10, distorted=distorted)
    image = _blurred(img)
    assert window_reason(img, image, grid, MIN_CELL_CONTRAST) == ""
    t = grid.transpose(1, 0, 2)
    for side in (grid, grid[::-1], t, t[::-1]):
        assert side_status(image, side, MIN_CELL_CONTRAST) == "ends"


def test_every_other_corner_is_not_the_boards_squares(K_synth):
    """A grid of every other corner (cells of two squares, each half dark and half light) is
    refused as not the board's squares, along the axes it skips."""
    T = centred_pose(BIG, 10, -5, 0, 0.7)
    img = _image(T, K_synth)
    image = _blurred(img)
    assert split_cells(image, _corners(T, K_synth, 4, 5, step=2), MIN_CELL_CONTRAST) == (
        "rows and cols"
    )
    P = BIG.object_points().reshape(7, 10, 3)[0:6, 0:10:2]
    cols_only = project_points(T, np.ascontiguousarray(P.reshape(-1, 3)), K_synth)
    assert split_cells(image, cols_only.reshape(6, 5, 2), MIN_CELL_CONTRAST) == "cols"
    assert split_cells(image, _corners(T, K_synth, 7, 10), MIN_CELL_CONTRAST) == ""
    why = window_reason(img, image, cols_only.reshape(6, 5, 2), MIN_CELL_CONTRAST)
    assert why.startswith("chessboard larger than rows: 6, cols: 5: set rows: 10, cols: 7 (the ")
    assert why.endswith("6x5 grid found takes every other corner of a larger board: its cells "
                        "are half dark, half light along its cols)")  # fmt: skip


@pytest.mark.parametrize("angles", POSES[:3])
def test_a_board_not_found_at_the_size_given_names_the_larger_one(K_synth, angles):
    """detect with 6 x 9 (or 9 x 6) on an image of the 7 x 10 board: refused, never found as a
    window, the reason naming the board's size in the given size's order."""
    T = centred_pose(BIG, *angles, 0.7)
    img = _image(T, K_synth, distorted=True)
    for given, named in [((6, 9), "rows: 7, cols: 10"), ((9, 6), "rows: 10, cols: 7")]:
        d = detect(img, Chessboard(*given, 0.025), name="v.png")
        assert not d.success
        assert d.reason.startswith(
            f"no chessboard with {given[0]}x{given[1]} inner corners found, but one of "
        ), d.reason
        assert f": set {named} (the board is larger" in d.reason
    assert larger_board(img, 7, 10, MIN_CELL_CONTRAST) is None
    assert detect(img, BIG).success


def test_the_larger_search_is_trusted_only_for_a_whole_board(K_synth):
    """With the board half out of the image, OpenCV's larger search returns part of it: no
    size is named (the sides of what it found do not end as a board's)."""
    T = centred_pose(BIG, 10, -5, 0, 0.7)
    T[0, 3] += 0.22  # about 280 px to the right: its last two columns leave the image
    img = _image(T, K_synth)
    ok, _, meta = cv2.findChessboardCornersSBWithMeta(img, (6, 4), cv2.CALIB_CB_LARGER)
    assert ok and meta.size < BIG.rows * BIG.cols  # OpenCV's answer: part of the board
    assert larger_board(img, 4, 6, MIN_CELL_CONTRAST) is None


@pytest.mark.parametrize("angles", POSES[:3])
def test_squares_counted_instead_of_inner_corners_are_named(K_synth, angles):
    """A 6 x 9 board described by its squares, 7 x 10 (or 10 x 7): not found, the reason naming
    the board's inner corners in the given size's order."""
    board = Chessboard(6, 9, 0.025)
    img = render(board, centred_pose(board, *angles, 0.7), K_synth)
    for given, named in [((7, 10), "rows: 6, cols: 9"), ((10, 7), "rows: 9, cols: 6")]:
        d = detect(img, Chessboard(*given, 0.025))
        assert d.reason == (
            f"no chessboard with {given[0]}x{given[1]} inner corners found, but one of "
            f"{named.replace('rows: ', '').replace(', cols: ', 'x')}: set {named} (the board is "
            "smaller than the target says; inner corners are one fewer than the squares along "
            "each side)"
        ), d.reason
