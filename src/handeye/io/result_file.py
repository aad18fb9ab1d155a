"""``result.json``, the versioned result of ``handeye calibrate``: its pose blocks, its JSON
Schema and its loader.

The format (``docs/result-format.md``; the schema ships in the package, :func:`schema_path`) is
versioned ``MAJOR.MINOR``: a minor version only adds keys, so a reader of 1.0 reads every 1.x
file; a new major version renames or removes keys, and :func:`load_result` refuses a major
version it does not know.

External conventions translated here (and nowhere else): each transform is written as its
4 x 4 matrix, its translation in metres, its rotation as a unit quaternion in both orders
(``quat_xyzw``, ROS; ``quat_wxyz``, ours; w >= 0) and as roll, pitch, yaw in degrees, the
extrinsic (fixed-axis) x-y-z convention of ROS and URDF: ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.
Paths are written relative to a stated folder, with ``/`` as separator.
"""

from __future__ import annotations

import json
import math
import os
import re
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import HandEyeError, ResultFileError
from handeye.geometry.checks import check_transform
from handeye.geometry.so3 import matrix_from_quat_wxyz, quat_wxyz_from_matrix
from handeye.setup import Setup

__all__ = [
    "MAX_TRANSLATION_M",
    "RESULT_MAX_BYTES",
    "RESULT_MAX_DEPTH",
    "SCHEMA_VERSION",
    "SavedResult",
    "load_result",
    "pose_entry",
    "relative_path",
    "rpy_from_matrix",
    "schema_path",
]

#: The version of the ``result.json`` format this module writes and reads (``MAJOR.MINOR``).
SCHEMA_VERSION = "1.2"

#: The rotation conventions, as ``result.json`` states them in its ``conventions`` block.
CONVENTIONS = {
    "T_a_b": "pose of frame b in frame a (p_a = T_a_b @ p_b), 4 x 4 row-major, metres",
    "cam": "the camera's optical frame, the one PnP works in (x right, y down, z forward)",
    "quat_xyzw": "unit quaternion (x, y, z, w), Hamilton, w >= 0 (ROS order)",
    "quat_wxyz": "the same quaternion in the order (w, x, y, z)",
    "rpy_deg": "roll, pitch, yaw in degrees, extrinsic (fixed-axis) x-y-z as in ROS and URDF: "
    "R = Rz(yaw) @ Ry(pitch) @ Rx(roll)",
    "paths": "dataset.path is relative to the folder holding result.json; every view's file "
    "is relative to dataset.folder; '/' separates; absolute where no relative path exists",
}


#: Largest ``result.json`` read (bytes), refused before it is read: a file holds about 1 kB a
#: view, so 64 MiB is over 50 000 views.
RESULT_MAX_BYTES = 64 * 1024 * 1024
#: Deepest nesting of arrays and objects read, refused before parsing (the format's own is 6:
#: ``methods.<name>.<pose>.matrix`` rows); Python's parser would recurse into a deeper one.
RESULT_MAX_DEPTH = 32
#: Largest translation (metres) of a transform read: a hand-eye or board transform lies within
#: a robot cell, so beyond this the file is no calibration result (or is in millimetres).
MAX_TRANSLATION_M = 100.0
#: How closely a pose block's five forms must agree (matrix entries, metres): the writer prints
#: all from one matrix with every digit (they agree to ~1e-15); an edited block does not.
AGREE_TOL = 1e-6
#: The verdict levels a file may state.
VERDICT_LEVELS = ("good", "usable", "do not use")

_VERSION = re.compile(r"[0-9]+\.[0-9]+")
#: A JSON string literal (escapes included), blanked before counting brackets.
_JSON_STRING = re.compile(rb'"[^"\\]*(?:\\.[^"\\]*)*"')
_DEPTH_CHUNK = 1 << 22


def schema_path() -> Path:
    """The JSON Schema of ``result.json`` (draft 2020-12) shipped in the package."""
    return Path(str(files("handeye") / "schemas" / "result.schema.json"))


def rpy_from_matrix(R: ArrayLike) -> NDArray[np.float64]:
    """Roll, pitch, yaw (radians) of a rotation (3, 3): ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)``.

    Extrinsic (fixed-axis) x-y-z, as ROS and URDF write it; pitch in [-pi/2, pi/2]. Near pitch =
    +-pi/2 yaw and roll are each ill-determined but their combination is not: roll is taken from
    ``Ry(pitch)^T Rz(yaw)^T R`` (which is ``Rx(roll)``), so the three angles rebuild R to
    rounding error everywhere, the singularity included (there yaw = 0).
    """
    R = np.asarray(R, dtype=float)
    yaw = np.arctan2(R[1, 0], R[0, 0])
    pitch = np.arctan2(-R[2, 0], np.hypot(R[0, 0], R[1, 0]))
    cy, sy, cp, sp = np.cos(yaw), np.sin(yaw), np.cos(pitch), np.sin(pitch)
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    M = Ry.T @ Rz.T @ R
    return np.array([np.arctan2(M[2, 1], M[1, 1]), pitch, yaw])


def _matrix_from_rpy(rpy: ArrayLike) -> NDArray[np.float64]:
    """The rotation (3, 3) ``R = Rz(yaw) @ Ry(pitch) @ Rx(roll)`` of roll, pitch, yaw (radians),
    the inverse of :func:`rpy_from_matrix`."""
    r, p, y = np.asarray(rpy, dtype=float)
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    Rz = np.array([[cy, -sy, 0.0], [sy, cy, 0.0], [0.0, 0.0, 1.0]])
    Ry = np.array([[cp, 0.0, sp], [0.0, 1.0, 0.0], [-sp, 0.0, cp]])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cr, -sr], [0.0, sr, cr]])
    out: NDArray[np.float64] = Rz @ Ry @ Rx
    return out


def pose_entry(T: ArrayLike, name: str = "T") -> dict[str, list[Any]]:
    """A transform's ``result.json`` block: matrix, xyz (m), quaternions, rpy (deg).

    Parameters
    ----------
    T : array_like, shape (4, 4)
        The pose ``T_a_b`` of frame b in frame a, metres.
    name : str
        Its name in error messages.

    Returns
    -------
    dict
        ``matrix`` (4 x 4 rows), ``xyz_m`` (translation, metres), ``quat_xyzw`` and
        ``quat_wxyz`` (w >= 0), ``rpy_deg`` (extrinsic x-y-z, degrees; see the module).
    """
    T = check_transform(T, name, warn_units=False)
    w, x, y, z = (float(v) for v in quat_wxyz_from_matrix(T[:3, :3]))
    rpy = np.degrees(rpy_from_matrix(T[:3, :3]))
    return {
        "matrix": T.tolist(),
        "xyz_m": [float(v) for v in T[:3, 3]],
        "quat_xyzw": [x, y, z, w],
        "quat_wxyz": [w, x, y, z],
        "rpy_deg": [float(v) for v in rpy],
    }


def relative_path(path: str | os.PathLike[str], folder: str | os.PathLike[str]) -> str:
    """``path`` relative to ``folder`` (both taken from the working directory if relative),
    ``/``-separated; the absolute path where none exists (another drive)."""
    p, f = os.path.abspath(path), os.path.abspath(folder)
    try:
        rel = os.path.relpath(p, f)
    except ValueError:
        rel = p
    return Path(rel).as_posix()


@dataclass(frozen=True, eq=False)
class SavedResult:
    """A ``result.json`` read back by :func:`load_result`, its fields checked.

    Attributes
    ----------
    path : Path
        The file read.
    schema_version : str
        Its format version (``MAJOR.MINOR``).
    setup : Setup
        Eye-in-hand or eye-to-hand.
    X, Y : ndarray, shape (4, 4)
        The chosen method's hand-eye transform (``T_flange_cam`` or ``T_base_cam``) and constant
        transform (``T_base_target`` or ``T_flange_target``), metres.
    data : dict
        The whole file as parsed.
    """

    path: Path
    schema_version: str
    setup: Setup
    X: NDArray[np.float64]
    Y: NDArray[np.float64]
    data: dict[str, Any]

    @property
    def frames(self) -> tuple[str, str]:
        """The names of (X, Y), e.g. ``("T_flange_cam", "T_base_target")``."""
        return self.setup.frames

    @property
    def verdict(self) -> str | None:
        """``"good"``, ``"usable"`` or ``"do not use"`` (None when the file has none)."""
        v = self.data.get("verdict")
        return None if v is None else str(v["level"])

    def resolve(self, file: str) -> Path:
        """A view's ``file`` entry as a path: relative to the data set's folder
        (``dataset.folder``, itself relative to the folder holding the file).

        Raises
        ------
        ResultFileError
            The file has no ``dataset.folder``, it names a file rather than a folder, or
            ``file`` is not a relative path inside it (absolute, or ``..`` leading out).
        """
        dataset = self.data.get("dataset")
        if not isinstance(dataset, dict) or "folder" not in dataset:
            raise ResultFileError(f"{self.path}: no dataset.folder to resolve {file!r} from")
        folder = self.path.parent / dataset["folder"]
        if folder.exists() and not folder.is_dir():
            raise ResultFileError(
                f"{self.path}: dataset.folder {dataset['folder']!r} is a file, not a folder"
            )
        rel = os.path.normpath(str(file))
        if "\x00" in rel or os.path.isabs(rel) or rel == ".." or rel.startswith(".." + os.sep):
            raise ResultFileError(
                f"{self.path}: view file {file!r} is not a path inside dataset.folder (absolute, "
                "or '..' leading out of it); view files are relative to the data set's folder"
            )
        return Path(os.path.normpath(folder / rel))


def _nesting_depth(raw: bytes) -> int:
    """The deepest nesting of arrays and objects in JSON text, strings skipped; counted in
    chunks, so that a file of brackets costs a bounded amount of memory and no recursion."""
    bare = np.frombuffer(_JSON_STRING.sub(b'""', raw), dtype=np.uint8)
    depth = deepest = 0
    for start in range(0, len(bare), _DEPTH_CHUNK):
        c = bare[start : start + _DEPTH_CHUNK]
        step = ((c == ord("[")) | (c == ord("{"))).astype(np.int64)
        step -= (c == ord("]")) | (c == ord("}"))
        run = depth + np.cumsum(step)
        deepest = max(deepest, int(run.max(initial=depth)))
        depth = int(run[-1]) if len(run) else depth
    return deepest


class _Refused(ValueError):
    """A JSON text the parser would read but ``result.json`` never holds (its hooks' refusal)."""


def _unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """An object's keys, refused when one repeats (the parser would keep the last silently)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            raise _Refused(
                f"duplicate key {key[:40]!r}: an object names each key once (a parser keeps "
                "one of them silently); remove the other"
            )
        out[key] = value
    return out


def _no_constant(name: str) -> Any:
    raise _Refused(f"{name} is not a JSON number (the format writes null where none exists)")


def _read_json(p: Path) -> Any:
    """The parsed file, refused (one line naming it) when missing, too large, nested too
    deeply, not UTF-8 JSON, holding NaN / Infinity or a duplicate key."""
    try:
        size = p.stat().st_size
        if size > RESULT_MAX_BYTES:
            raise ResultFileError(
                f"{p}: {size} bytes, more than the {RESULT_MAX_BYTES} a result.json may hold"
            )
        raw = p.read_bytes()
    except OSError as exc:
        raise ResultFileError(f"{p}: cannot read ({exc.strerror or exc})") from None
    depth = _nesting_depth(raw)
    if depth > RESULT_MAX_DEPTH:
        raise ResultFileError(
            f"{p}: arrays and objects nested {depth} deep, more than the {RESULT_MAX_DEPTH} a "
            "result.json may hold; not a result of handeye calibrate"
        )
    try:
        return json.loads(
            raw.decode("utf-8"), object_pairs_hook=_unique_keys, parse_constant=_no_constant
        )
    except _Refused as exc:
        raise ResultFileError(f"{p}: {exc}") from None
    except (ValueError, UnicodeDecodeError) as exc:  # JSONDecodeError, over-long integers
        raise ResultFileError(f"{p}: not a JSON file ({str(exc)[:200]})") from None


def _version(data: dict[str, Any], path: Path) -> str:
    """The file's schema version, refused when missing, malformed or of an unknown major."""
    version = data.get("schema_version")
    if version is None:
        raise ResultFileError(
            f"{path}: no schema_version: written by a handeye older than the versioned format "
            f"({SCHEMA_VERSION}); run handeye calibrate again to write it"
        )
    if not isinstance(version, str) or not _VERSION.fullmatch(version):
        raise ResultFileError(f"{path}: schema_version {str(version)[:40]!r} is not MAJOR.MINOR")
    major = SCHEMA_VERSION.split(".")[0]
    found = version.split(".")[0]
    if found != major:
        raise ResultFileError(
            f"{path}: schema_version {version} has major version {found}; this handeye reads "
            f"{major}.x: use the handeye version that wrote it"
        )
    return version


def _got(value: Any) -> str:
    """A short description of a JSON value for a message."""
    return f"{type(value).__name__} {str(value)[:40]!r}" if value is not None else "null"


def _numbers(value: Any, shape: tuple[int, ...], where: str) -> NDArray[np.float64]:
    """Nested JSON lists of numbers of ``shape`` (no booleans, strings or nulls), finite."""
    if len(shape) > 1:
        if not isinstance(value, list) or len(value) != shape[0]:
            raise ResultFileError(
                f"{where}: expected {shape[0]} rows of {shape[1]}, got {_got(value)}"
            )
        return np.array([_numbers(v, shape[1:], f"{where}[{i}]") for i, v in enumerate(value)])
    if not isinstance(value, list) or len(value) != shape[0]:
        raise ResultFileError(f"{where}: expected {shape[0]} numbers, got {_got(value)}")
    out = np.empty(shape[0])
    for i, v in enumerate(value):
        if isinstance(v, bool) or not isinstance(v, int | float):
            raise ResultFileError(f"{where}[{i}]: expected a number, got {_got(v)}")
        try:
            out[i] = float(v)
        except OverflowError:  # an integer beyond any float
            out[i] = math.inf
        if not math.isfinite(out[i]):
            raise ResultFileError(f"{where}[{i}]: {str(v)[:40]} is not a finite number")
    return out


def _disagree(where: str, what: str, by: float) -> ResultFileError:
    return ResultFileError(
        f"{where}: disagrees with matrix (its {what}) by {by:.3g} (tolerance {AGREE_TOL:g}): the "
        "block was edited; make its forms agree, or run handeye calibrate again"
    )


def _pose_block(block: Any, name: str) -> NDArray[np.float64]:
    """The transform of a pose block, its five forms checked against each other: the matrix
    rigid, its translation within :data:`MAX_TRANSLATION_M`, xyz_m, both quaternions and
    rpy_deg the matrix's within :data:`AGREE_TOL`."""
    if not isinstance(block, dict):
        raise ResultFileError(
            f"missing or malformed entry {name!r}: expected a pose block (matrix, xyz_m, "
            f"quat_xyzw, quat_wxyz, rpy_deg), got {_got(block)}"
        )
    try:
        T = check_transform(
            _numbers(block.get("matrix"), (4, 4), f"{name}.matrix"), f"{name}.matrix",
            warn_units=False,
        )  # fmt: skip
    except HandEyeError as exc:
        raise ResultFileError(str(exc)) from None
    R, t = T[:3, :3], T[:3, 3]
    far = float(np.abs(t).max())
    if far > MAX_TRANSLATION_M:
        raise ResultFileError(
            f"{name}.matrix: translation {far:.6g} m is beyond {MAX_TRANSLATION_M:g} m, no "
            "transform of a robot cell (millimetres written as metres?)"
        )
    off = float(np.abs(_numbers(block.get("xyz_m"), (3,), f"{name}.xyz_m") - t).max())
    if off > AGREE_TOL:
        raise _disagree(f"{name}.xyz_m", "translation, m", off)
    x, y, z, w = _numbers(block.get("quat_xyzw"), (4,), f"{name}.quat_xyzw")
    quats = {
        "quat_xyzw": [w, x, y, z],
        "quat_wxyz": list(_numbers(block.get("quat_wxyz"), (4,), f"{name}.quat_wxyz")),
    }
    for key, q in quats.items():
        norm = float(np.linalg.norm(q))
        if not abs(norm - 1.0) <= AGREE_TOL:
            raise ResultFileError(f"{name}.{key}: norm {norm:.6g}, not a unit quaternion")
        off = float(np.abs(matrix_from_quat_wxyz(np.asarray(q) / norm) - R).max())
        if off > AGREE_TOL:
            raise _disagree(f"{name}.{key}", "rotation, matrix entries", off)
    rpy = np.radians(_numbers(block.get("rpy_deg"), (3,), f"{name}.rpy_deg"))
    off = float(np.abs(_matrix_from_rpy(rpy) - R).max())
    if off > AGREE_TOL:
        raise _disagree(f"{name}.rpy_deg", "rotation, matrix entries", off)
    return T


def _setup(data: dict[str, Any]) -> Setup:
    """The file's setup, and its ``hand_eye`` and ``constant`` keys (where present) its own."""
    value = data.get("setup")
    if not isinstance(value, str):
        raise ResultFileError(f"setup: expected 'eye_in_hand' or 'eye_to_hand', got {_got(value)}")
    try:
        setup = Setup.parse(value)
    except HandEyeError as exc:
        raise ResultFileError(str(exc)) from None
    for key, frame in zip(("hand_eye", "constant"), setup.frames, strict=True):
        if key in data and data[key] != frame:
            raise ResultFileError(
                f"{key}: {_got(data[key])} is not the {setup} transform {frame!r}"
            )
    return setup


def _check_verdict(value: Any) -> None:
    if value is None:
        return
    if (
        not isinstance(value, dict)
        or value.get("level") not in VERDICT_LEVELS
        or not isinstance(value.get("reason"), str)
    ):
        raise ResultFileError(
            f"verdict: expected null or {{level: one of {', '.join(VERDICT_LEVELS)}; reason: "
            f"text}}, got {_got(value)}"
        )


def _check_dataset(value: Any) -> None:
    """``dataset``: name, path and folder strings, path and folder relative (an absolute one
    only on another drive, where no relative one exists) and the folder that of the path."""
    if value is None:
        return
    if not isinstance(value, dict):
        raise ResultFileError(
            f"dataset: expected an object (name, path, folder), got {_got(value)}"
        )
    for key in ("name", "path", "folder"):
        if not isinstance(value.get(key), str) or "\x00" in value[key]:
            raise ResultFileError(
                f"dataset.{key}: expected a path as text, got {_got(value.get(key))}"
            )
    path, folder = value["path"], value["folder"]
    for key in ("path", "folder"):
        if os.path.isabs(value[key]) and not os.path.splitdrive(value[key])[0]:
            raise ResultFileError(
                f"dataset.{key}: {value[key][:80]!r} is absolute; the format writes it relative "
                "to the folder holding result.json"
            )
    own = {os.path.normpath(path), os.path.normpath(os.path.dirname(path) or ".")}
    if os.path.normpath(folder) not in own:
        raise ResultFileError(
            f"dataset.folder: {folder[:80]!r} is neither dataset.path {path[:80]!r} nor its "
            "folder; the views' files are found from it"
        )


def load_result(path: str | os.PathLike[str]) -> SavedResult:
    """Read a ``result.json`` written by ``handeye calibrate``, checking every field it reads.

    Parameters
    ----------
    path : str or path-like
        The file, or the output folder holding it.

    Returns
    -------
    SavedResult
        X and Y (metres) with the whole file.

    Raises
    ------
    ResultFileError
        One line naming the file and the field: the file missing, over
        :data:`RESULT_MAX_BYTES`, nested over :data:`RESULT_MAX_DEPTH`, not JSON, with NaN or a
        duplicate key; no or an unknown major ``schema_version``; an unknown setup; its
        transforms missing, not numbers, not rigid, beyond :data:`MAX_TRANSLATION_M` or their
        forms (matrix, xyz_m, quat_xyzw, quat_wxyz, rpy_deg) disagreeing; a malformed verdict
        or dataset block (paths absolute, or the folder not the data set's).
    """
    p = Path(path)
    if p.is_dir():
        p = p / "result.json"
    data = _read_json(p)
    if not isinstance(data, dict):
        raise ResultFileError(f"{p}: expected a JSON object, got {type(data).__name__}")
    version = _version(data, p)
    try:
        setup = _setup(data)
        X, Y = (_pose_block(data.get(k), k) for k in setup.frames)
        _check_verdict(data.get("verdict"))
        _check_dataset(data.get("dataset"))
    except ResultFileError as exc:
        raise ResultFileError(f"{p}: {exc}") from None
    return SavedResult(p, version, setup, X, Y, data)
