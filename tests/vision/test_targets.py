import cv2
import numpy as np
import pytest

from handeye.vision.targets import Charuco, Chessboard, CircleGrid, target_from_dict

EXACT = 1e-12


@pytest.mark.parametrize(
    "rows, cols, expected",
    [(6, 9, 1), (7, 10, 1), (6, 8, 2), (5, 7, 2), (5, 5, 2), (6, 6, 4), (2, 3, 1)],
)
def test_chessboard_symmetry_rule(rows, cols, expected):
    """A chessboard is 180-deg symmetric iff rows + cols is even; square & even rows adds 90."""
    t = Chessboard(rows, cols, 0.02)
    assert len(t.symmetries()) == expected
    assert (rows + cols) % 2 == 1 or expected > 1


@pytest.mark.parametrize(
    "target, expected",
    [
        (CircleGrid(10, 10, 0.0254), 4),
        (CircleGrid(10, 10, 0.0254, origin_marker=True), 1),
        (CircleGrid(6, 9, 0.02), 2),
        (CircleGrid(11, 4, 0.02, asymmetric=True), 1),
        (CircleGrid(4, 11, 0.02, asymmetric=True), 2),
        (Charuco(5, 7, 0.036195, 0.018256), 1),
    ],
)
def test_symmetry_counts(target, expected):
    """Origin dots and markers fix the orientation; bare symmetric grids do not."""
    assert len(target.symmetries()) == expected


@pytest.mark.parametrize(
    "target",
    [Chessboard(6, 8, 0.03), CircleGrid(10, 10, 0.0254), CircleGrid(4, 11, 0.02, asymmetric=True)],
)
def test_symmetries_are_rotations_mapping_points(target):
    """Each symmetry S is a rotation about z with object_points[perm] == S @ object_points."""
    P = target.object_points()
    for S, perm in zip(target.symmetries(), target.symmetry_permutations(), strict=True):
        assert np.allclose(S[:3, :3].T @ S[:3, :3], np.eye(3), atol=EXACT)
        assert np.isclose(np.linalg.det(S[:3, :3]), 1.0)
        assert np.allclose(S[2], [0, 0, 1, 0])
        moved = P @ S[:3, :3].T + S[:3, 3]
        assert np.allclose(P[perm], moved, atol=EXACT)


def test_charuco_points_match_opencv():
    """Charuco object points equal cv2.aruco.CharucoBoard.getChessboardCorners by id."""
    t = Charuco(5, 7, 0.036195, 0.018256, "DICT_6X6_250")
    assert np.allclose(t.object_points(), t.cv_board().getChessboardCorners(), atol=1e-9)


def test_chessboard_and_circle_points_layout():
    """Point id = row * cols + col at (col * pitch, row * pitch); asymmetric rows shift."""
    P = Chessboard(3, 4, 0.02).object_points()
    assert P.shape == (12, 3)
    assert np.allclose(P[5], [0.02, 0.02, 0.0])
    A = CircleGrid(3, 4, 0.01, asymmetric=True).object_points()
    assert np.allclose(A[4], [0.01, 0.01, 0.0]) and np.allclose(A[1], [0.02, 0.0, 0.0])


@pytest.mark.parametrize(
    "target",
    [
        Chessboard(6, 9, 0.025),
        Charuco(5, 7, 0.036195, 0.018256, "DICT_6X6_250", legacy=True),
        CircleGrid(10, 10, 0.0254, origin_marker=True),
        CircleGrid(4, 11, 0.02, asymmetric=True),
    ],
)
def test_dict_round_trip(target):
    """target_from_dict(t.to_dict()) == t."""
    d = target.to_dict()
    assert target_from_dict(d) == target
    assert d["type"] in ("chessboard", "charuco", "circle_grid")


def test_from_dict_charuco_integer_dictionary_and_defaults():
    """ROS-Industrial style integer dictionary ids map to OpenCV names; optional keys default."""
    t = target_from_dict(
        {
            "type": "charuco",
            "squares_x": 5,
            "squares_y": 7,
            "square_m": 0.036195,
            "marker_m": 0.018256,
            "dictionary": cv2.aruco.DICT_6X6_250,
        }
    )
    assert t.dictionary == "DICT_6X6_250" and t.legacy is False


@pytest.mark.parametrize(
    "d, match",
    [
        ({"rows": 3}, "'type' key"),
        ({"type": "hexagon"}, "target type"),
        ({"type": "chessboard", "rows": 6, "cols": 9}, r"missing keys \['square_m'\]"),
        (
            {"type": "chessboard", "rows": 6, "cols": 9, "square_m": 0.02, "size": 1},
            "unknown keys",
        ),
        ({"type": "chessboard", "rows": 6, "cols": 9, "square_m": 25.0}, "millimetres"),
        ({"type": "chessboard", "rows": 1, "cols": 9, "square_m": 0.02}, "rows: expected"),
        (
            {
                "type": "circle_grid",
                "rows": 4,
                "cols": 11,
                "pitch_m": 0.02,
                "asymmetric": True,
                "origin_marker": True,
            },
            "origin_marker",
        ),
        (
            {
                "type": "charuco",
                "squares_x": 5,
                "squares_y": 7,
                "square_m": 0.02,
                "marker_m": 0.03,
                "dictionary": "DICT_6X6_250",
            },
            "marker_m",
        ),
        (
            {
                "type": "charuco",
                "squares_x": 5,
                "squares_y": 7,
                "square_m": 0.03,
                "marker_m": 0.02,
                "dictionary": "DICT_9X9",
            },
            "dictionary",
        ),
    ],
)
def test_from_dict_errors(d, match):
    """Malformed target descriptions raise ValueError naming the key."""
    with pytest.raises(ValueError, match=match):
        target_from_dict(d)


def test_layout_automorphisms_are_computed_once_and_read_only():
    """Each detection asks for its target's layout maps: an equal target gets the same arrays
    (computed once), which cannot be written, and each map moves the points onto themselves."""
    grid = CircleGrid(4, 5, 0.02)
    first, again = grid.layout_automorphisms(), CircleGrid(4, 5, 0.02).layout_automorphisms()
    assert first is not again and all(a[1] is b[1] for a, b in zip(first, again, strict=True))
    P = np.column_stack([grid.object_points()[:, :2], np.ones(grid.n_points)])
    for M, perm, _ in first:
        np.testing.assert_allclose(P[perm, :2], P @ M[:2].T, atol=1e-12)
        with pytest.raises(ValueError, match="read-only"):
            perm[0] = 1
