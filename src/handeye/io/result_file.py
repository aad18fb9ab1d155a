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
import os
from dataclasses import dataclass
from importlib.resources import files
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import HandEyeError, ResultFileError
from handeye.geometry.checks import check_transform
from handeye.geometry.so3 import quat_wxyz_from_matrix
from handeye.setup import Setup

__all__ = [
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
    """A ``result.json`` read back by :func:`load_result`.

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
        """A view's ``file`` entry as a path (relative to the data set's folder)."""
        folder = self.path.parent / self.data["dataset"]["folder"]
        return Path(os.path.normpath(folder / file))


def _version(data: dict[str, Any], path: Path) -> str:
    """The file's schema version, refused when missing, malformed or of an unknown major."""
    version = data.get("schema_version")
    if version is None:
        raise ResultFileError(
            f"{path}: no schema_version: written by a handeye older than the versioned format "
            f"({SCHEMA_VERSION}); run handeye calibrate again to write it"
        )
    parts = str(version).split(".")
    if len(parts) != 2 or not all(p.isdigit() for p in parts):
        raise ResultFileError(f"{path}: schema_version {version!r} is not MAJOR.MINOR")
    major = SCHEMA_VERSION.split(".")[0]
    if parts[0] != major:
        raise ResultFileError(
            f"{path}: schema_version {version} has major version {parts[0]}; this handeye reads "
            f"{major}.x: use the handeye version that wrote it"
        )
    return str(version)


def load_result(path: str | os.PathLike[str]) -> SavedResult:
    """Read a ``result.json`` written by ``handeye calibrate``.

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
        The file is missing, not JSON, has no or an unknown major ``schema_version``, or lacks
        its setup's transforms; one line naming the file and what to do.
    """
    p = Path(path)
    if p.is_dir():
        p = p / "result.json"
    try:
        data = json.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise ResultFileError(f"{p}: cannot read ({exc.strerror or exc})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ResultFileError(f"{p}: not a JSON file ({exc})") from None
    if not isinstance(data, dict):
        raise ResultFileError(f"{p}: expected a JSON object, got {type(data).__name__}")
    version = _version(data, p)
    try:
        setup = Setup.parse(data.get("setup", ""))
        X, Y = (check_transform(data[k]["matrix"], k, warn_units=False) for k in setup.frames)
    except (KeyError, TypeError) as exc:
        raise ResultFileError(f"{p}: missing or malformed entry {exc}") from None
    except HandEyeError as exc:
        raise ResultFileError(f"{p}: {exc}") from None
    return SavedResult(p, version, setup, X, Y, data)
