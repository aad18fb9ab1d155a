"""Calibration target descriptions: chessboard, ChArUco and circle grids.

Every target is a frozen dataclass whose :meth:`object_points` gives the model points in the
**target frame**, in metres, on the plane z = 0. All targets share one frame convention, that of
OpenCV's calibration samples: looking at the printed side of the board, held so that the origin
is at the top-left of the grid, **x points right** (along a row, increasing column index),
**y points down** (increasing row index) and **z = x cross y points into the board**, away from
the viewer. A camera that sees the board therefore has the target's z axis pointing away from it
(``T_cam_target[2, 2] > 0``). Point ``id = row * cols + col``.

- :class:`Chessboard`: ``rows x cols`` *inner* corners, ``square_m`` apart. The origin is the inner
  corner ``(0, 0)`` whose inner cell (the square between corners (0, 0) and (1, 1)) is dark.
- :class:`Charuco`: ``squares_x x squares_y`` squares. Origin at the outer top-left corner of the
  board as drawn by ``cv2.aruco.CharucoBoard.generateImage``; the corner with OpenCV's ChArUco id
  ``k`` is object point ``k``, at ``((k % (squares_x - 1) + 1) * square_m,
  (k // (squares_x - 1) + 1) * square_m, 0)``.
- :class:`CircleGrid`: dot centres ``pitch_m`` apart. Symmetric: ``(col * pitch_m, row *
  pitch_m)``. Asymmetric (OpenCV convention, ``cols`` dots per row): ``((2 * col + row % 2) *
  pitch_m, row * pitch_m)``, so dots within a row are ``2 * pitch_m`` apart. With
  ``origin_marker=True`` (the ROS-Industrial "modified circle grid" of the ``ric_10x10`` set) one
  dot at a grid corner is larger and is the origin; x and y then follow from the rule above
  (origin top-left, z into the board). ROS-Industrial's own frame for that board has z out of the
  page: theirs and ours share the origin with ``x_ours = y_theirs``, ``y_ours = x_theirs``,
  ``z_ours = -z_theirs``.

A pattern can look identical after a rotation about its normal (a chessboard whose ``rows + cols``
is even looks the same after 180 degrees; a square grid after 90). :meth:`symmetries` lists those
rotations; a detector cannot tell them apart from one image, so :mod:`handeye.vision.views`
resolves them across views (see there).

Targets are described in plain dicts (for YAML) by :func:`target_from_dict` / ``to_dict``.
"""

from __future__ import annotations

from dataclasses import MISSING, Field, asdict, dataclass, fields
from functools import lru_cache
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

from handeye.errors import InvalidArgumentError

__all__ = [
    "ArucoGrid",
    "Charuco",
    "Chessboard",
    "CircleGrid",
    "Target",
    "target_from_dict",
]

#: OpenCV's predefined ArUco dictionaries, by name (values of ``cv2.aruco.DICT_*``).
ARUCO_DICTIONARIES = {
    "DICT_4X4_50": 0,
    "DICT_4X4_100": 1,
    "DICT_4X4_250": 2,
    "DICT_4X4_1000": 3,
    "DICT_5X5_50": 4,
    "DICT_5X5_100": 5,
    "DICT_5X5_250": 6,
    "DICT_5X5_1000": 7,
    "DICT_6X6_50": 8,
    "DICT_6X6_100": 9,
    "DICT_6X6_250": 10,
    "DICT_6X6_1000": 11,
    "DICT_7X7_50": 12,
    "DICT_7X7_100": 13,
    "DICT_7X7_250": 14,
    "DICT_7X7_1000": 15,
    "DICT_ARUCO_ORIGINAL": 16,
    "DICT_APRILTAG_16h5": 17,
    "DICT_APRILTAG_25h9": 18,
    "DICT_APRILTAG_36h10": 19,
    "DICT_APRILTAG_36h11": 20,
}


def _check_count(name: str, value: Any, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise InvalidArgumentError(f"{name}: expected an integer >= {minimum}, got {value!r}")
    return int(value)


def _check_length(name: str, value: Any) -> float:
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"{name}: expected a length in metres, got {value!r}") from None
    if not np.isfinite(v) or v <= 0:
        raise InvalidArgumentError(f"{name}: expected a positive length in metres, got {value!r}")
    if v > 1.0:
        raise InvalidArgumentError(
            f"{name}: {v} m is larger than 1 m; lengths are in metres (millimetres given?)"
        )
    return v


def _rot_z_about(k: int, centre: np.ndarray) -> np.ndarray:
    """(4, 4) rotation by k * 90 deg about the z axis through ``centre`` (2,)."""
    c, s = [(1, 0), (0, 1), (-1, 0), (0, -1)][k % 4]
    S = np.eye(4)
    S[:2, :2] = [[c, -s], [s, c]]
    S[:2, 3] = centre - S[:2, :2] @ centre
    return S


def _match(points: np.ndarray, moved: np.ndarray, tol: float) -> np.ndarray | None:
    """Permutation p with points[p[i]] == moved[i] (within tol), or None if there is none."""
    d = np.linalg.norm(moved[:, None, :] - points[None, :, :], axis=-1)
    p = np.argmin(d, axis=1)
    if np.all(d[np.arange(len(p)), p] < tol) and len(np.unique(p)) == len(p):
        return p
    return None


class Target:
    """Common behaviour of the target dataclasses (not instantiated itself)."""

    kind: ClassVar[str] = ""
    if TYPE_CHECKING:
        # Every concrete target is a dataclass: this lets asdict() accept self.
        __dataclass_fields__: ClassVar[dict[str, Field[Any]]]

    def object_points(self) -> np.ndarray:
        """Model points, shape (N, 3), metres, in the target frame (z = 0)."""
        raise NotImplementedError

    @property
    def n_points(self) -> int:
        """Number of model points N."""
        return len(self.object_points())

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (``type`` plus the fields) that :func:`target_from_dict` reads back."""
        return {"type": self.kind, **asdict(self)}

    # --- pattern symmetries -------------------------------------------------------------------
    def _scale(self) -> float:
        raise NotImplementedError

    def _labels_preserved(self, S: np.ndarray, perm: np.ndarray) -> bool:
        """Whether the rigid map S (4, 4), which permutes the points by perm, keeps the pattern."""
        return True

    def layout_automorphisms(self) -> list[tuple[np.ndarray, np.ndarray, bool]]:
        """Maps of the point layout onto itself, ignoring colours and markers.

        Returns a list of ``(M, perm, proper)``: M (3, 3) acts on homogeneous xy of the target
        plane, ``object_points()[perm[i]] == M @ object_points()[i]``, and ``proper`` is False for
        reflections. These are the relabellings a grid detector may return. The arrays are
        read-only: they are computed once per target (every detection of a run asks).
        """
        return list(_layout_automorphisms(self))

    def symmetries(self) -> np.ndarray:
        """Rotations of the target about its normal under which the printed pattern looks the same.

        Returns
        -------
        S : ndarray, shape (K, 4, 4)
            Rigid transforms of the target frame (``S[0]`` is the identity): point ``i`` moves
            to the position of point ``perm[i]`` (see :meth:`symmetry_permutations`). One image
            cannot tell a pose ``T_cam_target`` from ``T_cam_target @ inv(S[k])``; K == 1 means
            the pattern fixes its own orientation.
        """
        return self._symmetries()[0]

    def symmetry_permutations(self) -> np.ndarray:
        """(K, N) int: ``object_points()[perm[k][i]] == S[k] @ object_points()[i]``."""
        return self._symmetries()[1]

    def _symmetries(self) -> tuple[np.ndarray, np.ndarray]:
        Ss, perms = [], []
        for M, perm, proper in self.layout_automorphisms():
            if not proper:
                continue
            S = np.eye(4)
            S[:2, :2] = M[:2, :2]
            S[:2, 3] = M[:2, 2]
            if self._labels_preserved(S, perm):
                Ss.append(S)
                perms.append(perm)
        return np.array(Ss), np.array(perms)


@lru_cache(maxsize=16)
def _layout_automorphisms(target: Target) -> tuple[tuple[np.ndarray, np.ndarray, bool], ...]:
    """:meth:`Target.layout_automorphisms` of ``target`` (a frozen dataclass, so equal targets
    share one entry), its arrays read-only since every caller shares them."""
    P = target.object_points()[:, :2]
    centre = 0.5 * (P.min(axis=0) + P.max(axis=0))
    out = []
    for reflect in (False, True):
        for k in range(4):
            S = _rot_z_about(k, np.zeros(2))[:2, :2]
            if reflect:
                S = S @ np.diag([1.0, -1.0])
            M = np.eye(3)
            M[:2, :2] = S
            M[:2, 2] = centre - S @ centre
            moved = P @ M[:2, :2].T + M[:2, 2]
            perm = _match(P, moved, 1e-6 * target._scale())
            if perm is not None:
                M.setflags(write=False)
                perm.setflags(write=False)
                out.append((M, perm, not reflect))
    return tuple(out)


@dataclass(frozen=True)
class Chessboard(Target):
    """Chessboard with ``rows x cols`` inner corners ``square_m`` metres apart.

    Parameters
    ----------
    rows, cols : int
        Inner corners along y (per column) and along x (per row); at least 2 each.
    square_m : float
        Side of one square, metres.

    Notes
    -----
    The pattern is 180-degree symmetric exactly when ``rows + cols`` is even (both even or both
    odd): the colour of the cell at each grid corner then repeats at the opposite corner. A square
    board (``rows == cols``) is also 90-degree symmetric when ``rows`` is even. With ``rows +
    cols`` odd, the dark inner cell at the origin fixes the orientation in every view.
    """

    rows: int
    cols: int
    square_m: float
    kind: ClassVar[str] = "chessboard"

    def __post_init__(self) -> None:
        object.__setattr__(self, "rows", _check_count("rows", self.rows, 2))
        object.__setattr__(self, "cols", _check_count("cols", self.cols, 2))
        object.__setattr__(self, "square_m", _check_length("square_m", self.square_m))

    def object_points(self) -> np.ndarray:
        """Inner corners, shape (rows * cols, 3), metres; id = row * cols + col."""
        r, c = np.mgrid[0 : self.rows, 0 : self.cols]
        return np.column_stack(
            [c.ravel() * self.square_m, r.ravel() * self.square_m, np.zeros(r.size)]
        )

    def cell_is_dark(self, row: np.ndarray, col: np.ndarray) -> np.ndarray:
        """Colour of the inner cell between corners (row, col) and (row + 1, col + 1)."""
        return (np.asarray(row) + np.asarray(col)) % 2 == 0

    def _scale(self) -> float:
        return self.square_m

    def _labels_preserved(self, S: np.ndarray, perm: np.ndarray) -> bool:
        r, c = np.mgrid[0 : self.rows - 1, 0 : self.cols - 1]
        centres = np.column_stack([(c.ravel() + 0.5), (r.ravel() + 0.5)]) * self.square_m
        moved = centres @ S[:2, :2].T + S[:2, 3]
        mc = np.rint(moved[:, 0] / self.square_m - 0.5).astype(int)
        mr = np.rint(moved[:, 1] / self.square_m - 0.5).astype(int)
        return bool(np.all(self.cell_is_dark(r.ravel(), c.ravel()) == self.cell_is_dark(mr, mc)))


@dataclass(frozen=True)
class Charuco(Target):
    """ChArUco board of ``squares_x x squares_y`` squares with ArUco markers in the light squares.

    Parameters
    ----------
    squares_x, squares_y : int
        Number of squares along x (columns) and y (rows).
    square_m, marker_m : float
        Side of a chessboard square and of a marker, metres (``marker_m < square_m``).
    dictionary : str
        OpenCV predefined dictionary name, e.g. ``"DICT_6X6_250"``.
    legacy : bool
        OpenCV's pre-4.6 layout for boards with an even number of rows (``setLegacyPattern``).

    Notes
    -----
    Every corner has a unique id from the markers, so the orientation is never ambiguous.
    """

    squares_x: int
    squares_y: int
    square_m: float
    marker_m: float
    dictionary: str = "DICT_6X6_250"
    legacy: bool = False
    kind: ClassVar[str] = "charuco"

    def __post_init__(self) -> None:
        object.__setattr__(self, "squares_x", _check_count("squares_x", self.squares_x, 2))
        object.__setattr__(self, "squares_y", _check_count("squares_y", self.squares_y, 2))
        object.__setattr__(self, "square_m", _check_length("square_m", self.square_m))
        object.__setattr__(self, "marker_m", _check_length("marker_m", self.marker_m))
        if self.marker_m >= self.square_m:
            raise InvalidArgumentError(
                f"marker_m: the marker ({self.marker_m} m) must be smaller than the square "
                f"({self.square_m} m)"
            )
        if isinstance(self.dictionary, int | np.integer) and not isinstance(self.dictionary, bool):
            names = {v: k for k, v in ARUCO_DICTIONARIES.items()}
            if int(self.dictionary) not in names:
                raise InvalidArgumentError(
                    f"dictionary: unknown OpenCV dictionary id {self.dictionary}"
                )
            object.__setattr__(self, "dictionary", names[int(self.dictionary)])
        if not isinstance(self.dictionary, str) or self.dictionary not in ARUCO_DICTIONARIES:
            raise InvalidArgumentError(
                f"dictionary: expected one of {sorted(ARUCO_DICTIONARIES)}, "
                f"got {self.dictionary!r}"
            )
        object.__setattr__(self, "legacy", bool(self.legacy))

    def object_points(self) -> np.ndarray:
        """Chessboard corners, ((squares_x - 1) * (squares_y - 1), 3), metres, by ChArUco id."""
        r, c = np.mgrid[0 : self.squares_y - 1, 0 : self.squares_x - 1]
        return np.column_stack(
            [(c.ravel() + 1) * self.square_m, (r.ravel() + 1) * self.square_m, np.zeros(r.size)]
        )

    def _scale(self) -> float:
        return self.square_m

    def _labels_preserved(self, S: np.ndarray, perm: np.ndarray) -> bool:
        return bool(np.all(perm == np.arange(len(perm))))

    def cv_board(self):
        """The equivalent ``cv2.aruco.CharucoBoard`` (imports cv2)."""
        import cv2

        dictionary = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARIES[self.dictionary])
        board = cv2.aruco.CharucoBoard(
            (self.squares_x, self.squares_y), self.square_m, self.marker_m, dictionary
        )
        board.setLegacyPattern(self.legacy)
        return board


@dataclass(frozen=True)
class CircleGrid(Target):
    """Grid of dark dots, symmetric or asymmetric, optionally with a larger origin dot.

    Parameters
    ----------
    rows, cols : int
        Dots along y and dots per row along x (OpenCV's ``patternSize = (cols, rows)``).
    pitch_m : float
        Symmetric: distance between neighbouring dot centres, metres. Asymmetric: distance
        between rows (dots in a row are ``2 * pitch_m`` apart), as in OpenCV's samples.
    asymmetric : bool
        Odd rows shifted by ``pitch_m`` (OpenCV's ``CALIB_CB_ASYMMETRIC_GRID``).
    origin_marker : bool
        One dot at a grid corner is larger and marks the origin (symmetric grids only).
    """

    rows: int
    cols: int
    pitch_m: float
    asymmetric: bool = False
    origin_marker: bool = False
    kind: ClassVar[str] = "circle_grid"

    def __post_init__(self) -> None:
        object.__setattr__(self, "rows", _check_count("rows", self.rows, 2))
        object.__setattr__(self, "cols", _check_count("cols", self.cols, 2))
        object.__setattr__(self, "pitch_m", _check_length("pitch_m", self.pitch_m))
        object.__setattr__(self, "asymmetric", bool(self.asymmetric))
        object.__setattr__(self, "origin_marker", bool(self.origin_marker))
        if self.asymmetric and self.origin_marker:
            raise InvalidArgumentError(
                "origin_marker: only symmetric circle grids carry an origin dot"
            )

    def object_points(self) -> np.ndarray:
        """Dot centres, shape (rows * cols, 3), metres; id = row * cols + col."""
        r, c = np.mgrid[0 : self.rows, 0 : self.cols]
        r, c = r.ravel(), c.ravel()
        x = (2 * c + r % 2) if self.asymmetric else c
        return np.column_stack([x * self.pitch_m, r * self.pitch_m, np.zeros(r.size)])

    def _scale(self) -> float:
        return self.pitch_m

    def _labels_preserved(self, S: np.ndarray, perm: np.ndarray) -> bool:
        return not self.origin_marker or perm[0] == 0


@dataclass(frozen=True)
class ArucoGrid(Target):
    """Grid of square markers (OpenCV's ``aruco.GridBoard``; Kalibr's AprilGrid).

    Parameters
    ----------
    rows, cols : int
        Markers along y and along x.
    marker_m : float
        Side of one marker (its black border included), metres.
    gap_m : float
        Gap between neighbouring markers, metres.
    dictionary : str
        OpenCV predefined dictionary, e.g. ``"DICT_APRILTAG_36h11"`` (Kalibr's tags).
    first_id : int
        Id of the first marker; ids increase along a row, then from row to row.
    layout : {"opencv", "kalibr"}
        ``"opencv"``: OpenCV's ``aruco.GridBoard`` (first marker top-left, rows going down,
        markers upright, one border bit). ``"kalibr"``: Kalibr's AprilGrid as its
        ``kalibr_create_target_pdf`` prints it (first tag bottom-left, rows going up, each tag
        turned a half turn from OpenCV's drawing of the same id, two border bits, and a black
        square of the gap's size at every tag corner).

    Notes
    -----
    Target frame as for every target: origin at the top-left corner of the printed grid's
    top-left marker, x along a row, y down the print, z into the board. Point ``4 * k + c`` is
    corner ``c`` of marker ``k`` in OpenCV's order (the marker's own top-left, top-right,
    bottom-right, bottom-left); markers are ``marker_m + gap_m`` apart. Every marker's id is
    unique, so the orientation is never ambiguous, and a view may show only part of the grid.

    A Kalibr AprilGrid (``tagRows``, ``tagCols``, ``tagSize``, ``tagSpacing``) is
    ``ArucoGrid(tagRows, tagCols, tagSize, tagSize * tagSpacing, "DICT_APRILTAG_36h11",
    layout="kalibr")`` (:func:`target_from_dict` type ``aprilgrid``). Its tag k lies in print
    row ``rows - 1 - k // cols`` (from the top), column ``k % cols``; Kalibr's own target frame
    (origin at tag 0's bottom-left corner, x along a row, y up the print, z out of it) is
    ``p_kalibr = (x, h - y, -z)`` with ``h = rows * marker_m + (rows - 1) * gap_m``, the
    transform :meth:`T_kalibr_target`.
    """

    rows: int
    cols: int
    marker_m: float
    gap_m: float
    dictionary: str = "DICT_APRILTAG_36h11"
    first_id: int = 0
    layout: str = "opencv"
    kind: ClassVar[str] = "aruco"

    def __post_init__(self) -> None:
        object.__setattr__(self, "rows", _check_count("rows", self.rows, 1))
        object.__setattr__(self, "cols", _check_count("cols", self.cols, 1))
        if self.rows * self.cols < 2:
            raise InvalidArgumentError("rows, cols: a grid needs at least 2 markers")
        object.__setattr__(self, "marker_m", _check_length("marker_m", self.marker_m))
        object.__setattr__(self, "gap_m", _check_length("gap_m", self.gap_m))
        object.__setattr__(self, "first_id", _check_count("first_id", self.first_id, 0))
        if not isinstance(self.dictionary, str) or self.dictionary not in ARUCO_DICTIONARIES:
            raise InvalidArgumentError(
                f"dictionary: expected one of {sorted(ARUCO_DICTIONARIES)}, "
                f"got {self.dictionary!r}"
            )
        if self.layout not in ("opencv", "kalibr"):
            raise InvalidArgumentError(
                f"layout: expected 'opencv' or 'kalibr', got {self.layout!r}"
            )

    @property
    def border_bits(self) -> int:
        """Width of each marker's black border in code bits: 1 (OpenCV), 2 (Kalibr)."""
        return 2 if self.layout == "kalibr" else 1

    def marker_cells(self) -> np.ndarray:
        """(row, col) of each marker in the print, row 0 at the top: shape (rows * cols, 2)."""
        k = np.arange(self.rows * self.cols)
        row = k // self.cols
        if self.layout == "kalibr":
            row = self.rows - 1 - row
        return np.column_stack([row, k % self.cols])

    def object_points(self) -> np.ndarray:
        """Marker corners, shape (4 * rows * cols, 3), metres; id = 4 * marker + corner."""
        cells = self.marker_cells()
        pitch = self.marker_m + self.gap_m
        tl = cells[:, ::-1] * pitch
        m = self.marker_m
        offsets = np.array([[0.0, 0.0], [m, 0.0], [m, m], [0.0, m]])
        if self.layout == "kalibr":
            offsets = m - offsets  # each tag turned a half turn about its centre
        xy = (tl[:, None, :] + offsets[None]).reshape(-1, 2)
        return np.column_stack([xy, np.zeros(len(xy))])

    def T_kalibr_target(self) -> np.ndarray:
        """Pose (4, 4) of this target frame in Kalibr's AprilGrid frame, metres (module
        docstring of the class): ``p_kalibr = T_kalibr_target() @ p_target``."""
        h = self.rows * self.marker_m + (self.rows - 1) * self.gap_m
        return np.array([[1.0, 0, 0, 0], [0, -1.0, 0, h], [0, 0, -1.0, 0], [0, 0, 0, 1.0]])

    def _scale(self) -> float:
        return self.marker_m

    def _labels_preserved(self, S: np.ndarray, perm: np.ndarray) -> bool:
        return bool(np.all(perm == np.arange(len(perm))))

    def cv_board(self):
        """The equivalent ``cv2.aruco.GridBoard`` of the ``"opencv"`` layout (imports cv2)."""
        import cv2

        if self.layout != "opencv":
            raise InvalidArgumentError(
                f"layout {self.layout!r}: OpenCV's GridBoard draws only the 'opencv' layout"
            )
        dictionary = cv2.aruco.getPredefinedDictionary(ARUCO_DICTIONARIES[self.dictionary])
        ids = np.arange(self.first_id, self.first_id + self.rows * self.cols, dtype=np.int32)
        return cv2.aruco.GridBoard(
            (self.cols, self.rows), self.marker_m, self.gap_m, dictionary, ids
        )


def _aprilgrid(d: dict[str, Any]) -> ArucoGrid:
    """Kalibr's AprilGrid keys (``rows``, ``cols``, ``tag_m``, ``spacing`` = gap / tag size)."""
    allowed = {"type", "rows", "cols", "tag_m", "spacing", "first_id"}
    unknown = set(d) - allowed
    missing = {"rows", "cols", "tag_m", "spacing"} - set(d)
    if unknown or missing:
        raise InvalidArgumentError(
            f"target (aprilgrid): unknown keys {sorted(unknown)}, missing keys {sorted(missing)}; "
            f"allowed {sorted(allowed - {'type'})}"
        )
    tag = _check_length("tag_m", d["tag_m"])
    try:
        spacing = float(d["spacing"])
    except (TypeError, ValueError):
        raise InvalidArgumentError(f"spacing: expected a ratio, got {d['spacing']!r}") from None
    return ArucoGrid(
        d["rows"],
        d["cols"],
        tag,
        tag * spacing,
        "DICT_APRILTAG_36h11",
        d.get("first_id", 0),
        layout="kalibr",
    )


_TYPES: dict[str, type[Chessboard] | type[Charuco] | type[CircleGrid] | type[ArucoGrid]] = {
    "chessboard": Chessboard,
    "charuco": Charuco,
    "circle_grid": CircleGrid,
    "aruco": ArucoGrid,
}


def target_from_dict(d: dict[str, Any]) -> Chessboard | Charuco | CircleGrid | ArucoGrid:
    """Build a target from a plain dict, e.g. one read from YAML.

    Keys: ``type`` (``"chessboard"``, ``"charuco"``, ``"circle_grid"``) and the fields of that
    class, lengths in metres:

    - chessboard: ``rows``, ``cols`` (inner corners), ``square_m``;
    - charuco: ``squares_x``, ``squares_y``, ``square_m``, ``marker_m``, ``dictionary`` (name
      such as ``"DICT_6X6_250"`` or OpenCV's integer id), ``legacy`` (optional, default False);
    - circle_grid: ``rows``, ``cols``, ``pitch_m``, ``asymmetric`` and ``origin_marker`` (optional,
      default False);
    - aruco (OpenCV ``GridBoard``): ``rows``, ``cols``, ``marker_m``, ``gap_m``, ``dictionary``
      (default ``"DICT_APRILTAG_36h11"``), ``first_id`` (default 0), ``layout`` (default
      ``"opencv"``, or ``"kalibr"``);
    - aprilgrid (Kalibr): ``rows``, ``cols`` (tagRows, tagCols), ``tag_m`` (tagSize),
      ``spacing`` (tagSpacing, the gap over the tag size), ``first_id`` (default 0); read as an
      ``aruco`` grid of ``DICT_APRILTAG_36h11`` tags in the ``"kalibr"`` layout.

    Raises
    ------
    InvalidArgumentError
        On an unknown type, a missing or unknown key, or an invalid value; the message names it.
    """
    if not isinstance(d, dict) or "type" not in d:
        raise InvalidArgumentError(f"target: expected a dict with a 'type' key, got {d!r}")
    kind = d["type"]
    if kind == "aprilgrid":
        return _aprilgrid(d)
    if not isinstance(kind, str) or kind not in _TYPES:
        raise InvalidArgumentError(f"target type: expected one of {sorted(_TYPES)}, got {kind!r}")
    cls = _TYPES[kind]
    names = {f.name for f in fields(cls)}
    required = {f.name for f in fields(cls) if f.default is MISSING}
    given = set(d) - {"type"}
    unknown = given - names
    if unknown:
        raise InvalidArgumentError(
            f"target ({kind}): unknown keys {sorted(unknown)}; allowed {sorted(names)}"
        )
    missing = required - given
    if missing:
        raise InvalidArgumentError(f"target ({kind}): missing keys {sorted(missing)}")
    return cls(**{k: d[k] for k in given})
