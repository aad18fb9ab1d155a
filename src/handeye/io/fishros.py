"""Reader of the fishros ``handeye-calib`` pose-pair CSV files.

Lines alternate ``hand,x,y,z,rx,ry,rz`` and ``eye,x,y,z,rx,ry,rz``; a ``hand`` line and the
``eye`` line right after it form one pair. Metres and degrees; ``R = Rz(rz) Ry(ry) Rx(rx)``
(extrinsic ``xyz`` Euler). ``hand`` is the controller's tool pose in the base, our
``T_base_flange``; ``eye`` is the marker pose in the camera, ``T_cam_target``. Neither is
inverted. Lines that do not start with ``hand`` or ``eye`` (a printed result matrix at the end of
a file) are skipped and listed in ``Dataset.notes``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handeye.errors import DatasetError
from handeye.io.dataset import Dataset
from handeye.io.poses import PoseConvention, _split, parse_number, poses_from_array, text_lines
from handeye.setup import Setup

__all__ = ["FISHROS_CONVENTION", "is_fishros_csv", "load_fishros"]

#: The convention of both line kinds: metres, degrees, extrinsic xyz Euler angles.
FISHROS_CONVENTION = PoseConvention(
    rotation="euler", euler_seq="xyz", angle_unit="deg", length_unit="m"
)

_KINDS = ("hand", "eye")


def is_fishros_csv(path: Path) -> bool:
    """True if the first non-blank line of ``path`` starts with ``hand`` or ``eye``."""
    try:
        with path.open(encoding="utf-8-sig") as fh:
            for raw in fh:
                if raw.strip():
                    return _split(raw.strip())[0].lower() in _KINDS
    except (OSError, UnicodeDecodeError):
        return False
    return False


def load_fishros(path: str | Path) -> Dataset:
    """Load one fishros pose-pair CSV file.

    Parameters
    ----------
    path : str or Path
        The CSV file (e.g. ``base_aubo_i5_data.csv``).

    Returns
    -------
    Dataset
        Eye-in-hand, ``T_base_flange`` from the ``hand`` lines and ``T_cam_target`` from the
        ``eye`` lines (metres), view names ``pair00``, ``pair01``, ... in file order; no images,
        camera or target. Skipped non-data lines are listed in ``notes``.

    Raises
    ------
    DatasetError
        Missing file, no pairs, a ``hand`` line not followed by an ``eye`` line (or an ``eye`` line
        without its ``hand``), a line without 7 fields, a non-numeric or non-finite value; the
        message names the file and line.
    """
    path = Path(path)
    _check_file(path)
    hand, eye, skipped = _read_pairs(path)
    if not hand:
        raise DatasetError(f"{path}: no hand/eye pairs found")
    notes = [
        "hand = controller tool pose (T_base_flange), eye = marker in camera (T_cam_target); "
        "metres, degrees, R = Rz(rz) Ry(ry) Rx(rx)"
    ]
    if skipped:
        notes.append(
            f"{len(skipped)} non-data line(s) skipped (not starting with hand/eye): lines "
            f"{', '.join(map(str, skipped))}"
        )
    return Dataset(
        name=path.stem,
        setup=Setup.EYE_IN_HAND,
        T_base_flange=poses_from_array(np.array(hand), FISHROS_CONVENTION),
        T_cam_target=poses_from_array(np.array(eye), FISHROS_CONVENTION),
        image_paths=None,
        view_names=[f"pair{k:02d}" for k in range(len(hand))],
        camera=None,
        target=None,
        source=path,
        notes=notes,
        extra={"skipped_lines": skipped},
    )


def _check_file(path: Path) -> None:
    """Refuse a folder (naming the fishros CSV files in it) or a missing file."""
    if path.is_dir():
        found = sorted(p.name for p in path.glob("*.csv") if is_fishros_csv(p))
        raise DatasetError(
            f"{path}: a fishros data set is one CSV file; pass one of: "
            f"{', '.join(found) if found else '(no fishros CSV found here)'}"
        )
    if not path.is_file():
        raise DatasetError(f"{path}: file not found")


def _read_pairs(path: Path) -> tuple[list[list[float]], list[list[float]], list[int]]:
    """The ``hand`` and ``eye`` rows (x, y, z m; rx, ry, rz deg) in file order, checked to
    alternate, and the 1-based numbers of the skipped non-data lines."""
    hand: list[list[float]] = []
    eye: list[list[float]] = []
    skipped: list[int] = []
    pending: int | None = None  # line number of a hand line waiting for its eye line
    for lineno, raw in enumerate(text_lines(path), 1):
        line = raw.strip()
        if not line:
            continue
        fields = _split(line)
        kind = fields[0].lower()
        if kind not in _KINDS:
            skipped.append(lineno)
            continue
        values = _line_values(path, lineno, kind, fields)
        pending = _check_pairing(path, lineno, kind, pending)
        (hand if kind == "hand" else eye).append(values)
    if pending is not None:
        raise DatasetError(f"{path}: line {pending}: 'hand' line without a following 'eye' line")
    return hand, eye, skipped


def _line_values(path: Path, lineno: int, kind: str, fields: list[str]) -> list[float]:
    """The six finite numbers (x, y, z m; rx, ry, rz deg) of a ``hand`` or ``eye`` line."""
    if len(fields) != 7:
        raise DatasetError(
            f"{path}: line {lineno}: expected 7 fields ({kind},x,y,z,rx,ry,rz), got {len(fields)}"
        )
    values = []
    for name, f in zip(("x", "y", "z", "rx", "ry", "rz"), fields[1:], strict=True):
        try:
            v = parse_number(f)
        except ValueError:
            raise DatasetError(
                f"{path}: line {lineno}: column {name}: {f!r} is not a number"
            ) from None
        if not np.isfinite(v):
            raise DatasetError(f"{path}: line {lineno}: column {name}: non-finite value")
        values.append(v)
    return values


def _check_pairing(path: Path, lineno: int, kind: str, pending: int | None) -> int | None:
    """Check that a ``hand`` line follows an ``eye`` line (or none) and an ``eye`` line a
    ``hand`` line; returns the line number of the hand line now waiting, if any."""
    if kind == "hand":
        if pending is not None:
            raise DatasetError(
                f"{path}: line {lineno}: 'hand' line follows the 'hand' line {pending} "
                "without an 'eye' line in between"
            )
        return lineno
    if pending is None:
        raise DatasetError(f"{path}: line {lineno}: 'eye' line without a preceding 'hand' line")
    return None
