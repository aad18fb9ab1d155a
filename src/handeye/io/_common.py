"""Small helpers shared by the dataset readers (private)."""

from __future__ import annotations

import difflib
import math
import struct
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from handeye.errors import DatasetError
from handeye.geometry.so3 import matrix_from_quat_wxyz
from handeye.io.poses import QUAT_NORM_TOL, parse_number, text_lines

_PNG_SIGNATURE = b"\x89PNG\r\n\x1a\n"


#: Largest YAML file read (bytes). A data set's YAML describes the capture, not the poses (a
#: ROS-Industrial ``cal_data.yaml`` lists ~60 bytes per view): 8 MiB is over 100 000 views, and
#: parsing it stays under a second and a few hundred MB.
YAML_MAX_BYTES = 8 * 1024 * 1024


class NoAliasLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing anchors and aliases: an alias bomb ("billion laughs")
    expands a few hundred bytes into gigabytes, and no data set format here needs them."""

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        if isinstance(event, yaml.AliasEvent) or getattr(event, "anchor", None) is not None:
            raise yaml.YAMLError(
                f"line {event.start_mark.line + 1}: YAML anchors and aliases (&name, *name) are "
                "not accepted; write the values out"
            )
        return super().compose_node(parent, index)


def check_yaml_size(path: Path, what: str) -> None:
    """Refuse a missing file or one over :data:`YAML_MAX_BYTES` before parsing it; ``what``
    names the kind of file in the message (e.g. "a camera file")."""
    if not path.is_file():
        raise DatasetError(f"{path}: file not found")
    size = path.stat().st_size
    if size > YAML_MAX_BYTES:
        raise DatasetError(f"{path}: {size} bytes, more than the {YAML_MAX_BYTES} {what} may hold")


def load_yaml(path: Path) -> Any:
    """Parse a YAML file, turning every failure into a DatasetError that names the file.

    Refused: files over :data:`YAML_MAX_BYTES`, text that is not UTF-8, anchors and aliases.
    """
    check_yaml_size(path, "a data set's YAML")
    text = "\n".join(text_lines(path))
    try:
        return yaml.load(text, Loader=NoAliasLoader)  # noqa: S506 (a SafeLoader subclass)
    except RecursionError:
        raise DatasetError(f"{path}: invalid YAML (nested too deeply)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise DatasetError(f"{path}: {where}invalid YAML ({problem})") from None


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``choices`` to ``word``, or ``""``."""
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f" (did you mean {close[0]!r}?)" if close else ""


def check_keys(block: dict[str, Any], allowed: Iterable[str], where: str) -> None:
    """Refuse a key of ``block`` outside ``allowed``, suggesting the closest allowed key."""
    allowed = list(allowed)
    for key in block:
        if key not in allowed:
            raise DatasetError(
                f"{where}: unknown key {key!r}{did_you_mean(key, allowed)}; allowed: "
                f"{', '.join(allowed)}"
            )


def contained_path(root: Path, relative: Any, where: str, allow_outside: bool) -> Path:
    """``root / relative``, refused unless it resolves (symlinks followed) inside ``root``.

    An absolute ``relative`` or one with ``..`` that leaves the data set would otherwise make a
    data set read any file the user can read; ``allow_outside`` accepts it on purpose.
    """
    path = root / str(relative)
    if allow_outside:
        return path
    base = root.resolve()
    real = path.resolve()
    if not real.is_relative_to(base):
        raise DatasetError(
            f"{where}: {relative!s} resolves to {real}, outside the data set folder {base}; move "
            "the file into the data set, or pass --allow-outside-paths (allow_outside_paths=True)"
        )
    return path


def number(value: Any, where: str) -> float:
    """A finite float from a YAML/CSV value, or a DatasetError naming ``where``: a YAML number,
    or text that :func:`~handeye.io.poses.parse_number` reads (``1e-05``, which YAML 1.1 leaves
    a string), the same rule for every reader."""
    if isinstance(value, bool):
        raise DatasetError(f"{where}: expected a number, got {value!r}")
    try:
        out = parse_number(value.strip()) if isinstance(value, str) else float(value)
    except (TypeError, ValueError):
        raise DatasetError(f"{where}: expected a number, got {value!r}") from None
    if not math.isfinite(out):
        raise DatasetError(f"{where}: non-finite value {value!r}")
    return out


def pose_from_xyz_quat_xyzw(values: dict[str, Any], where: str) -> np.ndarray:
    """T (4, 4) from a mapping with keys x, y, z (metres), qx, qy, qz, qw (Hamilton)."""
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
    # Normalised first, as scipy's Rotation.from_quat did (without its 0.4 s import).
    qx, qy, qz, qw = (c / norm for c in v[3:])
    T[:3, :3] = matrix_from_quat_wxyz([qw, qx, qy, qz])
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


#: JPEG start-of-frame markers (SOF0-SOF15 but DHT, JPG and DAC), whose segment holds the size.
_JPEG_SOF = frozenset(range(0xC0, 0xD0)) - {0xC4, 0xC8, 0xCC}
#: Segments read before a JPEG's start of frame (EXIF, ICC, thumbnails: a handful in practice).
_JPEG_MAX_SEGMENTS = 64


def jpeg_size(path: Path) -> tuple[int, int] | None:
    """(width, height) of a JPEG file from its start-of-frame segment, or None if it is not a
    JPEG whose header reads plainly (the segments before the frame are skipped by their
    lengths, at most :data:`_JPEG_MAX_SEGMENTS` of them)."""
    with path.open("rb") as fh:
        if fh.read(2) != b"\xff\xd8":
            return None
        for _ in range(_JPEG_MAX_SEGMENTS):
            head = fh.read(4)
            if len(head) < 4 or head[0] != 0xFF:
                return None
            if head[1] in _JPEG_SOF:
                body = fh.read(5)  # precision, height, width
                if len(body) < 5:
                    return None
                height, width = struct.unpack(">HH", body[1:5])
                return int(width), int(height)
            fh.seek(struct.unpack(">H", head[2:4])[0] - 2, 1)
    return None


def header_image_size(path: Path) -> tuple[int, int] | None:
    """(width, height) of a PNG or JPEG file from its header alone (no decoding), else None."""
    return png_size(path) or jpeg_size(path)


def check_image_file(path: Path, where: str) -> None:
    """Refuse a missing image, or a PNG cut short (no ``IEND`` chunk at its end), before a
    decoder reads it: a truncated PNG otherwise fails deep inside the decoder."""
    if not path.is_file():
        raise DatasetError(f"{where}: image not found: {path}")
    if path.suffix.lower() == ".png":
        with path.open("rb") as fh:
            head = fh.read(8)
            fh.seek(max(path.stat().st_size - 12, 0))
            tail = fh.read()
        if head == _PNG_SIGNATURE and b"IEND" not in tail:
            raise DatasetError(
                f"{where}: {path.name} is a truncated PNG (no IEND chunk at its end)"
            )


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
