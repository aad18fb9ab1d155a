"""Pose tables in the conventions robot controllers and other tools write them in.

A pose table has one row per pose: a translation ``x, y, z`` followed by the rotation in a stated
convention. :class:`PoseConvention` states that convention (rotation kind, quaternion order, Euler
sequence, angle and length units, and whether the row is the pose itself or its inverse), and the
functions here translate rows to and from our in-memory form: ``T_a_b`` stacks of shape (N, 4, 4)
in metres (see ``docs/formats.md`` and ``docs/conventions.md``).

Rotation kinds
--------------
``"quat"``
    Unit quaternion, Hamilton, in ``quat_order`` ``"wxyz"`` (scalar first, ABB, our own order) or
    ``"xyzw"`` (scalar last, ROS, scipy's default).
``"rotvec"``
    Rotation vector ``axis * angle`` (Universal Robots' ``rx, ry, rz``).
``"euler"``
    Three angles in the order of ``euler_seq``, scipy's notation: upper case ``"ZYX"`` is
    intrinsic (rotate about z, then about the new y, then the new x), lower case ``"xyz"`` is
    extrinsic (about the fixed x, then fixed y, then fixed z). KUKA's ``A, B, C`` is intrinsic
    ``"ZYX"`` (A about z, B about y, C about x); Fanuc's ``W, P, R`` is extrinsic ``"xyz"``; both
    give ``R = Rz Ry Rx``.

Presets (:data:`PRESETS`, :meth:`PoseConvention.preset`): ``"kuka"``, ``"fanuc"``, ``"abb"``,
``"ur"``, ``"ros"``, ``"native"``.
"""

from __future__ import annotations

import csv
import io
import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

import numpy as np
from numpy.typing import ArrayLike

from handeye.errors import (
    DatasetError,
    HandEyeWarning,
    InvalidArgumentError,
    InvalidPoseError,
    listing,
)
from handeye.geometry.checks import check_transforms
from handeye.geometry.se3 import invert

if TYPE_CHECKING:
    from scipy.spatial.transform import Rotation

__all__ = [
    "PRESETS",
    "PoseConvention",
    "array_from_poses",
    "check_pose_stack",
    "poses_from_array",
    "parse_number",
    "read_named_pose_table",
    "table_header",
    "read_pose_table",
    "write_pose_table",
]

#: Tolerance on ``| |q| - 1 |`` for quaternions read from text: files print a limited number of
#: digits, so a quaternion within this distance of unit length is normalised (a rounding repair);
#: farther away it is an error, never silently rescaled.
QUAT_NORM_TOL = 1e-3

_LENGTH_SCALE = {"m": 1.0, "mm": 1e-3}
_EULER_AXES = set("xyzXYZ")


@dataclass(frozen=True)
class PoseConvention:
    """How a row of numbers encodes a pose.

    A row is ``x, y, z`` followed by the rotation components (:attr:`columns` gives their names).

    Parameters
    ----------
    rotation : {"quat", "rotvec", "euler"}
        Rotation kind (see the module docstring).
    quat_order : {"wxyz", "xyzw"}
        Component order of a quaternion row; only for ``rotation="quat"``.
    euler_seq : str
        Three axes in scipy's notation (upper case intrinsic, lower case extrinsic), in the order
        the angles appear in the row; only for ``rotation="euler"``.
    angle_unit : {"rad", "deg"}
        Unit of Euler angles and of the rotation-vector norm.
    length_unit : {"m", "mm"}
        Unit of ``x, y, z``.
    inverse : bool
        False: the row is the pose itself, ``T_ref_body`` (e.g. ``T_base_flange``, a controller's
        reading). True: the row is its inverse ``T_body_ref`` and is inverted on reading (and
        written inverted).
    angle_names : tuple of str, optional
        Column names of the rotation components, e.g. ``("a", "b", "c")`` for KUKA. Defaults:
        ``qw qx qy qz`` / ``qx qy qz qw``, ``rx ry rz``, and ``ez ey ex`` (after the Euler axes).
    """

    rotation: Literal["quat", "rotvec", "euler"] = "quat"
    quat_order: Literal["wxyz", "xyzw"] = "wxyz"
    euler_seq: str = "ZYX"
    angle_unit: Literal["rad", "deg"] = "rad"
    length_unit: Literal["m", "mm"] = "m"
    inverse: bool = False
    angle_names: tuple[str, ...] | None = field(default=None)

    def __post_init__(self) -> None:
        if self.rotation not in ("quat", "rotvec", "euler"):
            raise InvalidArgumentError(
                f"rotation: expected 'quat', 'rotvec' or 'euler', got {self.rotation!r}"
            )
        if self.quat_order not in ("wxyz", "xyzw"):
            raise InvalidArgumentError(
                f"quat_order: expected 'wxyz' or 'xyzw', got {self.quat_order!r}"
            )
        if self.angle_unit not in ("rad", "deg"):
            raise InvalidArgumentError(
                f"angle_unit: expected 'rad' or 'deg', got {self.angle_unit!r}"
            )
        if self.length_unit not in _LENGTH_SCALE:
            raise InvalidArgumentError(
                f"length_unit: expected 'm' or 'mm', got {self.length_unit!r}"
            )
        seq = self.euler_seq
        if (
            len(seq) != 3
            or not set(seq) <= _EULER_AXES
            or not (seq.isupper() or seq.islower())
            or seq[0].lower() == seq[1].lower()
            or seq[1].lower() == seq[2].lower()
        ):
            raise InvalidArgumentError(
                f"euler_seq: expected three axes from x, y, z, all upper case (intrinsic) or all "
                f"lower case (extrinsic), no axis twice in a row, got {seq!r}"
            )
        if self.angle_names is not None:
            object.__setattr__(self, "angle_names", tuple(self.angle_names))
            n_rot = 4 if self.rotation == "quat" else 3
            if len(self.angle_names) != n_rot:
                raise InvalidArgumentError(
                    f"angle_names: expected {n_rot} names for rotation={self.rotation!r}, "
                    f"got {len(self.angle_names)}"
                )

    @property
    def n_values(self) -> int:
        """Number of numbers in a row: 7 for a quaternion, 6 otherwise."""
        return 7 if self.rotation == "quat" else 6

    @property
    def columns(self) -> tuple[str, ...]:
        """Column names of a row, translation first, e.g. ``("x", "y", "z", "qw", "qx", ...)``."""
        if self.angle_names is not None:
            rot = self.angle_names
        elif self.rotation == "quat":
            rot = tuple("q" + c for c in self.quat_order)
        elif self.rotation == "rotvec":
            rot = ("rx", "ry", "rz")
        else:
            rot = tuple("e" + c.lower() for c in self.euler_seq)
            if len(set(rot)) < 3:  # proper Euler sequences repeat an axis: number the names
                rot = tuple(f"e{i}{c.lower()}" for i, c in enumerate(self.euler_seq, 1))
        return ("x", "y", "z", *rot)

    @classmethod
    def preset(cls, name: str, **overrides: Any) -> PoseConvention:
        """The convention of a named controller or tool, optionally with fields overridden.

        Parameters
        ----------
        name : str
            One of :data:`PRESETS` (case-insensitive): ``"kuka"`` (mm, deg, A B C = intrinsic ZYX),
            ``"fanuc"`` (mm, deg, W P R = extrinsic xyz), ``"abb"`` (mm, quaternion wxyz), ``"ur"``
            (m, rotation vector in rad), ``"ros"`` (m, quaternion xyzw), ``"native"`` (m, wxyz).
        **overrides
            Fields to replace, e.g. ``inverse=True``.
        """
        key = name.lower()
        if key not in PRESETS:
            raise InvalidArgumentError(
                f"preset: unknown name {name!r}; known: {', '.join(sorted(PRESETS))}"
            )
        return replace(PRESETS[key], **overrides)

    def to_dict(self) -> dict[str, object]:
        """The convention as plain YAML/JSON-able values (inverse of :meth:`from_dict`)."""
        out: dict[str, object] = {
            "rotation": self.rotation,
            "length_unit": self.length_unit,
            "inverse": self.inverse,
        }
        if self.rotation == "quat":
            out["quat_order"] = self.quat_order
        else:
            out["angle_unit"] = self.angle_unit
        if self.rotation == "euler":
            out["euler_seq"] = self.euler_seq
        if self.angle_names is not None:
            out["angle_names"] = list(self.angle_names)
        return out

    @classmethod
    def from_dict(cls, data: dict[str, object]) -> PoseConvention:
        """Build a convention from a mapping; ``{"preset": name, ...}`` starts from a preset.

        Raises
        ------
        InvalidArgumentError
            On an unknown key or value (also a ``ValueError``).
        """
        data = dict(data)
        known = {f for f in cls.__dataclass_fields__}
        preset = data.pop("preset", None)
        unknown = set(data) - known
        if unknown:
            raise InvalidArgumentError(
                f"pose convention: unknown key(s) [{listing(map(repr, sorted(unknown)))}]; known: "
                "preset, " + ", ".join(sorted(known))
            )
        if "angle_names" in data and data["angle_names"] is not None:
            data["angle_names"] = tuple(data["angle_names"])  # type: ignore[arg-type]
        if preset is not None:
            return cls.preset(str(preset), **data)
        return cls(**data)  # type: ignore[arg-type]


#: Named conventions of common controllers and tools.
PRESETS: dict[str, PoseConvention] = {
    "kuka": PoseConvention(
        rotation="euler",
        euler_seq="ZYX",
        angle_unit="deg",
        length_unit="mm",
        angle_names=("a", "b", "c"),
    ),
    "fanuc": PoseConvention(
        rotation="euler",
        euler_seq="xyz",
        angle_unit="deg",
        length_unit="mm",
        angle_names=("w", "p", "r"),
    ),
    "abb": PoseConvention(rotation="quat", quat_order="wxyz", length_unit="mm"),
    "ur": PoseConvention(rotation="rotvec", angle_unit="rad", length_unit="m"),
    "ros": PoseConvention(rotation="quat", quat_order="xyzw", length_unit="m"),
    "native": PoseConvention(rotation="quat", quat_order="wxyz", length_unit="m"),
}


# --------------------------------------------------------------------------------------------
# in-memory conversions


def _row_problems(rows: np.ndarray, convention: PoseConvention) -> list[tuple[int, str]]:
    """(row index, message) for each row that does not encode a pose; rows has shape (N, k)."""
    problems: list[tuple[int, str]] = []
    names = convention.columns
    for i, row in enumerate(rows):
        bad = [names[j] for j in range(len(row)) if not math.isfinite(row[j])]
        if bad:
            problems.append((i, f"non-finite value in column(s) {', '.join(bad)}"))
            continue
        if convention.rotation == "quat":
            norm = float(np.linalg.norm(row[3:7]))
            if abs(norm - 1.0) > QUAT_NORM_TOL:
                problems.append(
                    (i, f"quaternion norm is {norm:.6g}, not 1 (tolerance {QUAT_NORM_TOL:g})")
                )
    return problems


def _rotation_from_rows(rot: np.ndarray, convention: PoseConvention) -> Rotation:
    from scipy.spatial.transform import Rotation  # imported when used: 0.4 s at start-up

    if convention.rotation == "quat":
        return Rotation.from_quat(rot, scalar_first=convention.quat_order == "wxyz")
    degrees = convention.angle_unit == "deg"
    if convention.rotation == "rotvec":
        return Rotation.from_rotvec(rot, degrees=degrees)
    return Rotation.from_euler(convention.euler_seq, rot, degrees=degrees)


def poses_from_array(rows: ArrayLike, convention: PoseConvention) -> np.ndarray:
    """Poses from rows of numbers in a stated convention.

    Parameters
    ----------
    rows : array_like, shape (N, k) or (k,)
        One pose per row, ``x, y, z`` then the rotation, ``k = convention.n_values``.
    convention : PoseConvention
        How a row encodes the pose.

    Returns
    -------
    T : ndarray, shape (N, 4, 4) or (4, 4)
        The poses, translation in metres. With ``convention.inverse`` the rows are inverted, so
        ``T`` is always the pose the caller names (e.g. ``T_base_flange``).

    Raises
    ------
    InvalidPoseError
        Wrong shape, a non-finite value, or a quaternion whose norm is off by more than
        :data:`QUAT_NORM_TOL` (message names the row).
    """
    arr = np.asarray(rows, dtype=float)
    single = arr.ndim == 1
    if single:
        arr = arr[None, :]
    k = convention.n_values
    if arr.ndim != 2 or arr.shape[1] != k:
        raise InvalidPoseError(
            f"rows: expected shape (N, {k}) or ({k},) for columns "
            f"{', '.join(convention.columns)}, got {np.shape(rows)}"
        )
    problems = _row_problems(arr, convention)
    if problems:
        i, msg = problems[0]
        raise InvalidPoseError(f"rows[{i}]: {msg}")
    T = np.tile(np.eye(4), (arr.shape[0], 1, 1))
    T[:, :3, :3] = _rotation_from_rows(arr[:, 3:], convention).as_matrix()
    T[:, :3, 3] = arr[:, :3] * _LENGTH_SCALE[convention.length_unit]
    if convention.inverse:
        T = invert(T)
    return T[0] if single else T


#: Rotation matrices read from a file deviate from orthonormal by their printed rounding: up
#: to this max |R^T R - I| (4 decimals and more) they are re-orthonormalised, with a note.
READ_ROUNDING_ATOL = 1e-4


def check_pose_stack(T: ArrayLike, name: str = "T") -> np.ndarray:
    """Validate a stack of rigid transforms and return it as a float64 (N, 4, 4) array.

    The readers' name for :func:`handeye.geometry.check_transforms` (no unit warning: the
    readers convert units themselves, from the stated convention). Rotations off orthonormal
    by at most :data:`READ_ROUNDING_ATOL` (a matrix printed with a few decimals) are
    re-orthonormalised, with a :class:`HandEyeWarning` saying how many and how far.

    Raises
    ------
    InvalidPoseError
        Wrong shape, non-finite entries, last row not [0, 0, 0, 1], or a rotation that is not
        orthonormal with determinant +1 beyond the rounding of a printed matrix; the message
        names the index.
    """
    return check_transforms(T, name, warn_units=False, min_count=0, rounding=READ_ROUNDING_ATOL)


def _euler_angles(rot: Rotation, convention: PoseConvention) -> np.ndarray:
    """Euler angles of ``rot``; scipy's gimbal-lock warning becomes a HandEyeWarning that names
    the poses (their angles reproduce the rotation only to about the 1e-7 rad lock threshold)."""
    seq = convention.euler_seq
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        # euler_seq is one of scipy's 24 sequences (checked in __post_init__), as a plain str.
        rad = rot.as_euler(seq, degrees=False)  # type: ignore[call-overload]
    if any("Gimbal lock" in str(w.message) for w in caught):
        proper = seq[0].lower() == seq[2].lower()
        mid = rad[:, 1]
        near = np.abs(np.sin(mid) if proper else np.cos(mid)) < 1e-6
        idx = np.flatnonzero(near)
        where = ", ".join(f"T[{i}]" for i in idx[:5]) + (" ..." if len(idx) > 5 else "")
        warnings.warn(
            f"Euler sequence {seq!r}: {len(idx)} pose(s) at gimbal lock ({where}); their third "
            "angle is set to zero and the angles reproduce the rotation to about 1e-7 rad. A "
            "quaternion or rotation-vector convention has no such singularity",
            HandEyeWarning,
            stacklevel=3,
        )
    return np.degrees(rad) if convention.angle_unit == "deg" else rad


def array_from_poses(T: ArrayLike, convention: PoseConvention) -> np.ndarray:
    """Rows of numbers in a stated convention from poses (inverse of :func:`poses_from_array`).

    Parameters
    ----------
    T : array_like, shape (N, 4, 4) or (4, 4)
        Poses, translation in metres.
    convention : PoseConvention
        Target convention. Quaternions are written with w >= 0 (canonical sign), rotation vectors
        with angle in [0, pi], Euler angles in scipy's canonical ranges.

    Returns
    -------
    rows : ndarray, shape (N, k) or (k,)
        ``x, y, z`` in ``convention.length_unit`` then the rotation components.

    Raises
    ------
    InvalidPoseError
        If ``T`` is not a stack of rigid transforms.
    """
    arr = np.asarray(T, dtype=float)
    single = arr.shape == (4, 4)
    stack = check_pose_stack(arr[None] if single else arr, "T")
    if convention.inverse:
        stack = invert(stack)
    from scipy.spatial.transform import Rotation

    rot = Rotation.from_matrix(stack[:, :3, :3])
    if convention.rotation == "quat":
        q = rot.as_quat(canonical=True, scalar_first=True)  # canonical: w >= 0
        r = q if convention.quat_order == "wxyz" else q[:, [1, 2, 3, 0]]
    elif convention.rotation == "rotvec":
        r = rot.as_rotvec(degrees=convention.angle_unit == "deg")
    else:
        r = _euler_angles(rot, convention)
    rows = np.concatenate([stack[:, :3, 3] / _LENGTH_SCALE[convention.length_unit], r], axis=1)
    return rows[0] if single else rows


# --------------------------------------------------------------------------------------------
# files


#: A number as text files write it: ASCII digits, an optional sign, point and exponent, or
#: nan / inf / infinity (read, then refused as non-finite by the callers). Python's ``float``
#: also takes ``0.5_0`` (0.50), other scripts' digits and surrounding whitespace.
_NUMBER = re.compile(
    r"[+-]?(?:(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][+-]?[0-9]+)?|nan|inf|infinity)", re.IGNORECASE
)


def parse_number(text: str) -> float:
    """The number a text field writes, for every text reader of :mod:`handeye.io`.

    Stricter than ``float``: plain ASCII decimal notation only (``1``, ``-0.25``, ``.5``,
    ``1e-05``; ``nan`` and ``inf`` are read for the caller to refuse as non-finite), the field
    already stripped. Units are the caller's (the value is returned as written).

    Raises
    ------
    ValueError
        Anything else: ``0.5_0``, ``1,5``, ``0x10``, non-ASCII digits, blanks, a NUL.
    """
    if not _NUMBER.fullmatch(text):
        raise ValueError(f"{text!r} is not a number")
    return float(text)


def _is_number(text: str) -> bool:
    try:
        parse_number(text)
    except ValueError:
        return False
    return True


def _split(line: str) -> list[str]:
    """Split one line on comma, semicolon or tab (in that order of preference), else whitespace."""
    for delim in (",", ";", "\t"):
        if delim in line:
            return [f.strip() for f in next(csv.reader(io.StringIO(line), delimiter=delim))]
    return line.split()


def _read_lines(path: Path) -> list[tuple[int, list[str]]]:
    """(1-based line number, fields) of every non-blank, non-comment line."""
    if not path.is_file():
        raise DatasetError(f"{path}: file not found")
    out = []
    for lineno, raw in enumerate(text_lines(path), 1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        out.append((lineno, _split(line)))
    return out


def text_lines(path: Path) -> list[str]:
    """The lines of a UTF-8 text file (a leading byte-order mark dropped, as Excel's "CSV UTF-8"
    writes it), or a DatasetError naming the file, the line and the byte offset of the first
    byte that is not UTF-8, or of a NUL byte."""
    data = path.read_bytes()
    try:
        text = data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        line = data[: exc.start].count(b"\n") + 1
        raise DatasetError(
            f"{path}: line {line}: not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
            f"{exc.start}); save the file as UTF-8"
        ) from None
    nul = data.find(b"\x00")
    if nul >= 0:  # text has none; a field would read it as part of a number or a name
        line = data[:nul].count(b"\n") + 1
        raise DatasetError(
            f"{path}: line {line}: a NUL byte (offset {nul}): not a text file, or one damaged; "
            "save it as UTF-8 text"
        )
    return text.splitlines()


def _warn_reordered(path: Path, header: list[str], idx: list[int], names: tuple[str, ...]) -> None:
    """Warn when a header orders the convention's columns differently from the convention.

    The columns are read by the header's names, which is right when the header is; a header
    relabelled by hand (swapped names over unchanged numbers) reads a plausible but wrong pose,
    so the disagreement is named for the user to confirm.
    """
    if idx == sorted(idx):
        return
    order = ", ".join(header[i] for i in sorted(idx))
    warnings.warn(
        f"{path.name}: the header orders the pose columns {order}, not as the convention "
        f"({', '.join(names)}); they are read by the header's names: if the header was "
        "relabelled by hand, fix it (a wrong header gives a wrong pose, not an error)",
        HandEyeWarning,
        stacklevel=4,
    )


def _check_positional(
    path: Path, header: list[str], idx: list[int], names: tuple[str, ...], lineno: int
) -> None:
    """Refuse a header that names a convention column where the positional reading puts
    another: the header and the convention then disagree about what the numbers are."""
    for j, c in enumerate(idx):
        h = header[c].strip().lower()
        if h in names and h != names[j]:
            raise DatasetError(
                f"{path}: line {lineno}: the header names column {c + 1} {header[c]!r}, but "
                f"without all of {', '.join(names)} in the header the columns are read by "
                f"position and column {c + 1} is {names[j]!r}; name every column as the "
                "convention does, or fix the convention (e.g. quat_order)"
            )


def _resolve_columns(
    path: Path,
    header: list[str] | None,
    n_fields: int,
    wanted: Sequence[str | int] | None,
    names: tuple[str, ...],
    lineno: int,
    header_line: int = 1,
) -> list[int]:
    """Indices of the pose columns in a row (``lineno`` the first data line's number)."""
    if wanted is not None:
        return _given_columns(path, header, wanted, names, lineno)
    if header is None:
        if n_fields != len(names):
            raise DatasetError(
                f"{path}: line {lineno}: expected {len(names)} columns "
                f"({', '.join(names)}), got {n_fields}; pass columns= to select them"
            )
        return list(range(len(names)))
    low = [h.lower() for h in header]
    if all(n in low for n in names):
        by_name = [low.index(n) for n in names]
        # Called here, not deeper: its stacklevel points at read_named_pose_table's caller.
        _warn_reordered(path, header, by_name, names)
        return by_name
    if len(header) == len(names):
        _check_positional(path, header, list(range(len(names))), names, header_line)
        return list(range(len(names)))
    missing = [n for n in names if n not in low]
    raise DatasetError(
        f"{path}: line {lineno}: header {header} lacks column(s) {missing} and has "
        f"{len(header)} columns, not {len(names)}; pass columns= to select them"
    )


def _given_columns(
    path: Path,
    header: list[str] | None,
    wanted: Sequence[str | int],
    names: tuple[str, ...],
    lineno: int,
) -> list[int]:
    """Indices of the pose columns given by ``columns=``, by header name or index."""
    if len(wanted) != len(names):
        raise DatasetError(
            f"{path}: columns= lists {len(wanted)} columns, the convention needs {len(names)} "
            f"({', '.join(names)})"
        )
    idx = []
    for c in wanted:
        if isinstance(c, str):
            if header is None:
                raise DatasetError(
                    f"{path}: column name {c!r} given but the file has no header line"
                )
            low = [h.lower() for h in header]
            if c.lower() not in low:
                raise DatasetError(f"{path}: line {lineno}: no column {c!r} in header {header}")
            idx.append(low.index(c.lower()))
        else:
            idx.append(int(c))
    return idx


def read_named_pose_table(
    path: str | Path,
    convention: PoseConvention,
    columns: Sequence[str | int] | None = None,
    name_column: str | int | tuple[str, ...] | None = None,
) -> tuple[list[str] | None, np.ndarray]:
    """Read a pose table and, optionally, a column of view names.

    Parameters
    ----------
    path : str or Path
        Text table: comma, semicolon, tab or whitespace separated; ``#`` comments and blank lines
        ignored. The first line is a header if none of its fields is a number.
    convention : PoseConvention
        How the pose columns encode a pose.
    columns : sequence of str or int, optional
        The pose columns, in the convention's order (:attr:`PoseConvention.columns`), by header
        name or 0-based index. Default: the convention's column names if the header has them all,
        else every column but ``name_column`` (the row must then have exactly
        ``convention.n_values`` such fields).
    name_column : str, int or tuple of str, optional
        Column holding a view name (e.g. an image file name), by header name or index; a tuple
        of header names takes the first the header has (e.g. ``("image", "view")``).

    Returns
    -------
    names : list of str or None
        The view names, None without ``name_column``.
    T : ndarray, shape (N, 4, 4)
        The poses in metres (inverted if ``convention.inverse``).

    Raises
    ------
    DatasetError
        Missing file, no data rows, a row with the wrong number of fields, a non-numeric or
        non-finite value or an invalid quaternion; the message names the file, line and column.
    """
    path = Path(path)
    header, header_line, lines = _split_header(path, _read_lines(path))
    names = convention.columns
    n_fields = len(header) if header is not None else len(lines[0][1])
    name_idx = _name_index(path, header, name_column, n_fields)
    cols_wanted = columns
    if name_idx is not None and cols_wanted is None:
        cols_wanted = _columns_beside_names(
            path, header, names, n_fields, name_idx, lines[0][0], header_line
        )
    idx = _resolve_columns(path, header, n_fields, cols_wanted, names, lines[0][0], header_line)
    values, view_names = _read_rows(path, lines, n_fields, idx, names, name_idx)
    problems = _row_problems(values, convention)
    if problems:
        r, msg = problems[0]
        raise DatasetError(f"{path}: line {lines[r][0]}: {msg}")
    T = poses_from_array(values, convention)
    return (view_names if name_idx is not None else None), T


def table_header(path: str | Path) -> list[str] | None:
    """The header fields of a pose table (None when its first line holds a number)."""
    path = Path(path)
    return _split_header(path, _read_lines(path))[0]


def _split_header(
    path: Path, lines: list[tuple[int, list[str]]]
) -> tuple[list[str] | None, int, list[tuple[int, list[str]]]]:
    """The header's fields (None if the first line holds a number), the first line's number and
    the data lines; refuses a table without data rows."""
    if not lines:
        raise DatasetError(f"{path}: no data rows")
    header = None
    header_line = lines[0][0]
    if not any(_is_number(f) for f in lines[0][1]):
        header = lines[0][1]
        lines = lines[1:]
    if not lines:
        raise DatasetError(f"{path}: header line but no data rows")
    return header, header_line, lines


def _name_index(
    path: Path,
    header: list[str] | None,
    name_column: str | int | tuple[str, ...] | None,
    n_fields: int,
) -> int | None:
    """Index of the view-name column (a tuple of names: the first the header has), or None."""
    if isinstance(name_column, tuple):
        low_header = [h.lower() for h in header] if header is not None else []
        name_column = next((n for n in name_column if n.lower() in low_header), name_column[0])
    if name_column is None:
        return None
    if isinstance(name_column, str):
        low = [h.lower() for h in header] if header is not None else []
        if name_column.lower() not in low:
            raise DatasetError(
                f"{path}: name column {name_column!r} not found in header "
                f"{header if header is not None else '(no header line)'}"
            )
        return low.index(name_column.lower())
    return int(name_column) % n_fields


def _columns_beside_names(
    path: Path,
    header: list[str] | None,
    names: tuple[str, ...],
    n_fields: int,
    name_idx: int,
    first_line: int,
    header_line: int,
) -> list[int] | None:
    """Without ``columns=``, beside a name column: every other column, by position, unless the
    header names all the convention's columns (None: they are read by name)."""
    has_names = header is not None and all(n in [h.lower() for h in header] for n in names)
    if has_names:
        return None
    positional = [i for i in range(n_fields) if i != name_idx]
    if len(positional) != len(names):
        raise DatasetError(
            f"{path}: line {first_line}: expected {len(names) + 1} columns (a name and "
            f"{', '.join(names)}), got {n_fields}"
        )
    if header is not None:
        _check_positional(path, header, positional, names, header_line)
    return positional


def _read_rows(
    path: Path,
    lines: list[tuple[int, list[str]]],
    n_fields: int,
    idx: list[int],
    names: tuple[str, ...],
    name_idx: int | None,
) -> tuple[np.ndarray, list[str]]:
    """The pose columns ``idx`` of every data line as numbers, (N, len(names)), and the view
    names (empty without a name column)."""
    values = np.empty((len(lines), len(names)))
    view_names: list[str] = []
    for r, (lineno, fields) in enumerate(lines):
        if len(fields) != n_fields:
            raise DatasetError(
                f"{path}: line {lineno}: expected {n_fields} fields, got {len(fields)}"
            )
        _fill_row(path, lineno, fields, idx, names, values[r])
        if name_idx is not None:
            view_names.append(fields[name_idx])
    return values, view_names


def _fill_row(
    path: Path,
    lineno: int,
    fields: list[str],
    idx: list[int],
    names: tuple[str, ...],
    out: np.ndarray,
) -> None:
    """Write the numbers of one line's pose columns ``idx`` into ``out`` (a row of the table)."""
    for j, c in enumerate(idx):
        if c >= len(fields) or c < -len(fields):
            raise DatasetError(f"{path}: line {lineno}: no column {c} (row has {len(fields)})")
        try:
            out[j] = parse_number(fields[c])
        except ValueError:
            raise DatasetError(
                f"{path}: line {lineno}: column {names[j]}: {fields[c]!r} is not a number"
            ) from None


def read_pose_table(
    path: str | Path,
    convention: PoseConvention,
    columns: Sequence[str | int] | None = None,
) -> np.ndarray:
    """Read a pose table into a stack of poses in metres.

    See :func:`read_named_pose_table` for the file format, ``columns`` and the errors.

    Returns
    -------
    T : ndarray, shape (N, 4, 4)
        One pose per data row, translation in metres; inverted if ``convention.inverse`` so it is
        always the pose the caller names (e.g. ``T_base_flange``).
    """
    return read_named_pose_table(path, convention, columns=columns)[1]


def write_pose_table(
    path: str | Path,
    T: ArrayLike,
    convention: PoseConvention,
    names: Sequence[str] | None = None,
    name_column: str = "view",
    header: bool = True,
) -> None:
    """Write poses as a comma-separated table in a stated convention.

    Parameters
    ----------
    path : str or Path
        Output file (overwritten).
    T : array_like, shape (N, 4, 4)
        Poses, translation in metres.
    convention : PoseConvention
        Convention of the written rows (see :func:`array_from_poses`).
    names : sequence of str, optional
        One view name per pose, written as the first column ``name_column``.
    header : bool
        Write a header line of column names (read back automatically).

    Numbers are written with 17 significant digits, so reading the file back reproduces ``T`` to
    rounding.

    Raises
    ------
    InvalidPoseError
        If ``T`` is not a stack of rigid transforms, or ``names`` has the wrong length.
    """
    rows = array_from_poses(np.asarray(T, dtype=float).reshape(-1, 4, 4), convention)
    if names is not None and len(names) != len(rows):
        raise InvalidPoseError(f"names: expected {len(rows)} names, got {len(names)}")
    buf = io.StringIO()
    writer = csv.writer(buf, lineterminator="\n")
    if header:
        writer.writerow(([name_column] if names is not None else []) + list(convention.columns))
    for i, row in enumerate(rows):
        fields = [f"{v:.17g}" for v in row]
        if names is not None:
            fields.insert(0, str(names[i]))
        writer.writerow(fields)
    Path(path).write_text(buf.getvalue(), encoding="utf-8")
