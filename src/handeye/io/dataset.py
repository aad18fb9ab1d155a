"""The in-memory form every dataset reader returns.

A :class:`Dataset` holds one calibration capture in our frames and units (``docs/conventions.md``):
robot poses ``T_base_flange`` in metres, optional camera-to-target poses ``T_cam_target`` (data
sets that ship poses instead of images), optional image paths, the camera intrinsics and the
target description when the source gives them. Readers translate every external convention before
building one; ``docs/formats.md`` states each reader's translation.

Camera dictionary
-----------------
``K``: ndarray (3, 3), pixels. ``dist``: ndarray (k,), OpenCV order ``k1, k2, p1, p2[, k3, ...]``
(zeros when the source gives none). ``image_size``: ``(width, height)`` in pixels, or None.

Target dictionary
-----------------
The schema of :func:`handeye.vision.targets.target_from_dict`, lengths in metres: ``type`` is one
of :data:`TARGET_TYPES`; ``chessboard``: ``rows``, ``cols`` (inner corners), ``square_m``;
``charuco``: ``squares_x``, ``squares_y``, ``square_m``, ``marker_m``, ``dictionary`` (OpenCV name
such as ``"DICT_6X6_250"``); ``circle_grid``: ``rows``, ``cols`` (dots), ``pitch_m``,
``asymmetric``, ``origin_marker`` (one larger dot marks the origin); ``aruco`` (OpenCV's grid
of markers: ``rows``, ``cols``, ``marker_m``, ``gap_m``, ``dictionary``, ``first_id``);
``aprilgrid`` (Kalibr's: ``rows``, ``cols``, ``tag_m``, ``spacing`` = gap / tag size).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from handeye.errors import DatasetError, listing
from handeye.io.poses import check_pose_stack, parse_number
from handeye.setup import Setup

__all__ = ["SETUPS", "TARGET_TYPES", "Dataset"]

SETUPS = tuple(s.value for s in Setup)

TARGET_TYPES = ("chessboard", "charuco", "circle_grid", "aruco", "aprilgrid")


@dataclass
class Dataset:
    """One calibration capture in our frames and units.

    Parameters
    ----------
    name : str
        Short name (e.g. the folder or file stem).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
        Stored as a :class:`~handeye.setup.Setup`. Eye-in-hand: the camera rides on the flange
        and the target is static (unknowns ``T_flange_cam``, ``T_base_target``). Eye-to-hand:
        the flange holds the target and the camera is static (unknowns ``T_base_cam``,
        ``T_flange_target``).
    T_base_flange : ndarray, shape (N, 4, 4)
        Pose of the flange in the robot base, one per view, metres.
    T_cam_target : ndarray, shape (N, 4, 4) or None
        Pose of the target in the camera, one per view, metres; None when only images are given.
    image_paths : list of Path or None
        One image per view, or None for pose-only data.
    view_names : list of str
        One unique name per view (e.g. the image file name).
    camera : dict or None
        ``K``, ``dist``, ``image_size`` (see the module docstring), or None if not given.
    target : dict or None
        Board description (see the module docstring), or None if not given.
    source : Path
        The file or folder the data came from.
    notes : list of str
        Human-readable remarks of the reader (what was skipped and why, assumptions made).
    extra : dict
        Format-specific extras (initial guesses, time stamps), documented per reader.

    Raises
    ------
    DatasetError
        Inconsistent lengths, an unknown setup, a malformed camera or target dictionary.
    InvalidPoseError
        A pose stack that is not a stack of rigid transforms.
    """

    name: str
    setup: Setup
    T_base_flange: np.ndarray
    T_cam_target: np.ndarray | None
    image_paths: list[Path] | None
    view_names: list[str]
    camera: dict[str, Any] | None
    target: dict[str, Any] | None
    source: Path
    notes: list[str] = field(default_factory=list)
    extra: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.setup not in SETUPS:
            raise DatasetError(
                f"{self.name}: setup must be 'eye_in_hand' or 'eye_to_hand', got {self.setup!r}"
            )
        self.setup = Setup(self.setup)
        n = self._check_poses()
        self._check_view_names(n)
        if self.image_paths is not None:
            self.image_paths = [Path(p) for p in self.image_paths]
            if len(self.image_paths) != n:
                raise DatasetError(f"{self.name}: {n} views but {len(self.image_paths)} images")
        self.source = Path(self.source)
        self.notes = list(self.notes)
        if self.camera is not None:
            self.camera = _check_camera(self.camera, self.name)
        if self.target is not None:
            self.target = _check_target(self.target, self.name)

    def _check_poses(self) -> int:
        """Check and convert the pose stacks (at least one view, equal lengths); returns N."""
        self.T_base_flange = check_pose_stack(self.T_base_flange, "T_base_flange")
        n = len(self.T_base_flange)
        if n == 0:
            raise DatasetError(f"{self.name}: no views")
        if self.T_cam_target is not None:
            self.T_cam_target = check_pose_stack(self.T_cam_target, "T_cam_target")
            if len(self.T_cam_target) != n:
                raise DatasetError(
                    f"{self.name}: {n} robot poses but {len(self.T_cam_target)} camera poses"
                )
        return n

    def _check_view_names(self, n: int) -> None:
        """Convert the view names to str and check there are ``n`` of them, all different."""
        self.view_names = [str(v) for v in self.view_names]
        if len(self.view_names) != n:
            raise DatasetError(f"{self.name}: {n} views but {len(self.view_names)} view names")
        if len(set(self.view_names)) != n:
            dup = sorted({v for v in self.view_names if self.view_names.count(v) > 1})
            raise DatasetError(f"{self.name}: duplicate view names [{listing(map(repr, dup))}]")

    def __len__(self) -> int:
        return len(self.T_base_flange)

    @property
    def n_views(self) -> int:
        """Number of views."""
        return len(self.T_base_flange)

    def subset(self, indices: Sequence[int], note: str | None = None) -> Dataset:
        """A dataset with only the given views, in the given order.

        Parameters
        ----------
        indices : sequence of int
            Views to keep.
        note : str, optional
            Appended to ``notes`` (e.g. why views were left out).
        """
        idx = list(indices)
        return replace(
            self,
            T_base_flange=self.T_base_flange[idx],
            T_cam_target=None if self.T_cam_target is None else self.T_cam_target[idx],
            image_paths=None if self.image_paths is None else [self.image_paths[i] for i in idx],
            view_names=[self.view_names[i] for i in idx],
            notes=self.notes + ([note] if note else []),
            extra=dict(self.extra),
        )


def _holds_bool(value: Any) -> bool:
    """Whether ``value`` is or nests a boolean (numpy would cast ``[true, 0]`` to ``[1, 0]``)."""
    if isinstance(value, list | tuple):
        return any(_holds_bool(v) for v in value)
    return isinstance(value, bool | np.bool_)


def _float_array(value: Any, where: str) -> np.ndarray:
    """``value`` as a float array, or a DatasetError naming ``where`` and the value: numbers,
    or text :func:`~handeye.io.poses.parse_number` reads (the rule of every reader; numpy's
    cast would read ``"0.5_0"`` as 0.5); booleans refused."""
    if isinstance(value, str) or value is None or _holds_bool(value):
        raise DatasetError(f"{where}: expected numbers, got {value!r:.80}")
    try:
        raw = np.asarray(value)
        if raw.dtype.kind == "U":
            return np.vectorize(parse_number, otypes=[float])(raw)
        if raw.dtype.kind not in "fiu":
            raise ValueError(raw.dtype)
        return raw.astype(float)
    except (TypeError, ValueError):
        raise DatasetError(f"{where}: expected numbers, got {value!r:.80}") from None


def _check_camera(camera: dict[str, Any], name: str) -> dict[str, Any]:
    if not isinstance(camera, dict):
        raise DatasetError(f"{name}: camera: expected a mapping with K, dist, image_size")
    out = dict(camera)
    if "K" not in out:
        raise DatasetError(f"{name}: camera: missing 'K' (3x3 intrinsic matrix)")
    K = _float_array(out["K"], f"{name}: camera: K")
    if K.shape != (3, 3) or not np.all(np.isfinite(K)):
        raise DatasetError(f"{name}: camera: K must be a finite 3x3 matrix, got shape {K.shape}")
    if K[0, 0] <= 0 or K[1, 1] <= 0 or np.any(K[2] != [0.0, 0.0, 1.0]):
        raise DatasetError(
            f"{name}: camera: K must have fx, fy > 0 and last row [0, 0, 1], got {K.tolist()}"
        )
    out["K"] = K
    dist = out.get("dist")
    dist = np.zeros(5) if dist is None else _float_array(dist, f"{name}: camera: dist")
    dist = dist.reshape(-1)
    if dist.size not in (4, 5, 8, 12, 14) or not np.all(np.isfinite(dist)):
        raise DatasetError(
            f"{name}: camera: dist must hold 4, 5, 8, 12 or 14 finite coefficients, got "
            f"{dist.size}"
        )
    out["dist"] = dist
    size = out.get("image_size")
    if size is not None:
        ok = isinstance(size, list | tuple) and len(size) == 2
        ok = ok and all(isinstance(s, int | float) and not isinstance(s, bool) for s in size)
        if not ok or any(not np.isfinite(s) or int(s) != s or s <= 0 for s in size):
            raise DatasetError(
                f"{name}: camera: image_size must be (width, height) in pixels, got {size!r}"
            )
        out["image_size"] = (int(size[0]), int(size[1]))
    else:
        out["image_size"] = None
    return out


def _check_target(target: dict[str, Any], name: str) -> dict[str, Any]:
    """A copy of the target dictionary, checked: a known type, counts as int, lengths in m."""
    if not isinstance(target, dict):
        raise DatasetError(f"{name}: target: expected a mapping with 'type', got {target!r}")
    out = dict(target)
    kind = out.get("type")
    if kind not in TARGET_TYPES:
        raise DatasetError(
            f"{name}: target: type must be one of {', '.join(TARGET_TYPES)}, got {kind!r}"
        )
    for key in ("rows", "cols", "squares_x", "squares_y"):
        if key in out and out[key] is not None:
            out[key] = _check_count(out[key], f"{name}: target: {key}")
    for key in [k for k in out if isinstance(k, str) and k.endswith("_m")]:
        if out[key] is not None:
            out[key] = _check_length_m(out[key], f"{name}: target: {key}")
    return out


def _check_count(v: Any, where: str) -> int:
    """A board count (rows, columns, squares) as an int, checked to be a positive integer."""
    number = isinstance(v, int | float) and not isinstance(v, bool)
    if not (number and np.isfinite(v) and int(v) == v and v > 0):
        raise DatasetError(f"{where} must be a positive integer, got {v!r}")
    return int(v)


def _check_length_m(value: Any, where: str) -> float:
    """A board length (metres) as a float, checked to be a positive scalar of at most 1 m."""
    arr = _float_array(value, where)
    if arr.ndim != 0:
        raise DatasetError(f"{where} must be a length in metres")
    v = float(arr)
    if not np.isfinite(v) or v <= 0:
        raise DatasetError(f"{where} must be a positive length in metres")
    if v > 1.0:
        raise DatasetError(f"{where} = {v} m is implausibly large (millimetres given?)")
    return v
