"""Small helpers shared by the dataset readers (private)."""

from __future__ import annotations

import difflib
import math
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from handeye.errors import DatasetError, listing
from handeye.geometry.so3 import matrix_from_quat_wxyz
from handeye.io.image_header import PNG_SIGNATURE, image_size
from handeye.io.poses import QUAT_NORM_TOL, parse_number, text_lines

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

    Refused: files over :data:`YAML_MAX_BYTES`, text that is not UTF-8, anchors and aliases
    (:func:`parse_yaml`).
    """
    check_yaml_size(path, "a data set's YAML")
    return parse_yaml("\n".join(text_lines(path)), str(path))


def parse_yaml(text: str, where: str, loader: type[NoAliasLoader] | None = None) -> Any:
    """Parse YAML ``text`` (from ``where``, named in the messages) with :class:`NoAliasLoader`
    (or ``loader``, a subclass): the package's one YAML parser. Text over
    :data:`YAML_MAX_BYTES`, anchors and aliases and malformed YAML raise DatasetError."""
    if len(text) > YAML_MAX_BYTES:
        raise DatasetError(
            f"{where}: {len(text)} characters of YAML, more than the {YAML_MAX_BYTES} accepted"
        )
    try:
        return yaml.load(text, Loader=loader or NoAliasLoader)  # noqa: S506 (a SafeLoader)
    except RecursionError:
        raise DatasetError(f"{where}: invalid YAML (nested too deeply)") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f"line {mark.line + 1}: " if mark is not None else ""
        problem = getattr(exc, "problem", None) or str(exc)
        raise DatasetError(f"{where}: {at}invalid YAML ({problem})") from None


def yaml_argument(text: str, option: str) -> Any:
    """A command-line option's YAML: the file ``text`` names when it is one, else ``text``
    itself (inline YAML), parsed by :func:`parse_yaml`; errors name the file or ``option``."""
    path = Path(text)
    try:
        is_file = path.is_file()
    except OSError:  # inline YAML longer than a file name may be (ENAMETOOLONG)
        is_file = False
    return load_yaml(path) if is_file else parse_yaml(text, option)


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
        if head == PNG_SIGNATURE and b"IEND" not in tail:
            raise DatasetError(
                f"{where}: {path.name} is a truncated PNG (no IEND chunk at its end): copy the "
                "image again, or leave its view out of the data set"
            )


def image_size_of(paths: list[Path], where: str) -> tuple[tuple[int, int] | None, str | None]:
    """Common (width, height) of the images from their headers, and a note if it could not be
    read."""
    sizes: dict[tuple[int, int], Path] = {}
    for p in paths:
        size = image_size(p)
        if size is None:
            return None, f"image size not read: {p.name} has no header this package reads"
        sizes.setdefault(size, p)
    if len(sizes) > 1:
        shown = listing(f"{w}x{h} ({p.name})" for (w, h), p in sizes.items())
        raise DatasetError(f"{where}: images differ in size: {shown}")
    return next(iter(sizes)), None
