"""Small helpers shared by the dataset readers (private)."""

from __future__ import annotations

import math
import struct
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from handeye.errors import DatasetError
from handeye.io.poses import QUAT_NORM_TOL

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


def load_yaml(path: Path) -> Any:
    """Parse a YAML file, turning every failure into a DatasetError that names the file."""
    if not path.is_file():
        raise DatasetError(f"{path}: file not found")
    try:
        with path.open(encoding="utf-8") as fh:
            return yaml.safe_load(fh)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise DatasetError(f"{path}: {where}invalid YAML ({problem})") from None


def number(value: Any, where: str) -> float:
    """A finite float from a YAML/CSV value, or a DatasetError naming ``where``."""
    if isinstance(value, bool):
        raise DatasetError(f"{where}: expected a number, got {value!r}")
    try:
        out = float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(out):
        raise DatasetError(f"{where}: non-finite value {value!r}")
    return out


def pose_from_xyz_quat_xyzw(values: dict[str, Any], where: str) -> np.ndarray:
    """T (4, 4) from a mapping with keys x, y, z (metres), qx, qy, qz, qw (Hamilton)."""
    from scipy.spatial.transform import Rotation

    if not isinstance(values, dict):
        raise DatasetError(f"{where}: expected a mapping with x, y, z, qx, qy, qz, qw")
    keys = ("x", "y", "z", "qx", "qy", "qz", "qw")
    missing = [k for k in keys if k not in values]
    if missing:
        raise DatasetError(f"{where}: missing key(s) {', '.join(missing)}")
    v = [number(values[k], f"{where}: {k}") for k in keys]
    norm = math.sqrt(sum(c * c for c in v[3:]))
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise DatasetError(
            f"{where}: quaternion norm is {norm:.6g}, not 1 (tolerance {QUAT_NORM_TOL:g})"
        )
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat(v[3:]).as_matrix()  # scipy's default order is x, y, z, w
    T[:3, 3] = v[:3]
    return T


def png_size(path: Path) -> tuple[int, int] | None:
    """(width, height) of a PNG file from its header, or None if it is not a PNG."""
    with path.open("rb") as fh:
        head = fh.read(24)
    if len(head) < 24 or head[:8] != _PNG_SIGNATURE or head[12:16] != b"IHDR":
        return None
    width, height = struct.unpack(">II", head[16:24])
    return int(width), int(height)


def image_size_of(paths: list[Path], where: str) -> tuple[tuple[int, int] | None, str | None]:
    """Common (width, height) of PNG images, and a note if it could not be read."""
    sizes: dict[tuple[int, int], Path] = {}
    for p in paths:
        size = png_size(p)
        if size is None:
            return None, f"image size not read: {p.name} is not a PNG"
        sizes.setdefault(size, p)
    if len(sizes) > 1:
        listing = ", ".join(f"{w}x{h} ({p.name})" for (w, h), p in sizes.items())
        raise DatasetError(f"{where}: images differ in size: {listing}")
    return next(iter(sizes)), None
