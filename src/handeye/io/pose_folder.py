"""Poses stored one per file: a folder of 4 x 4 matrices, paired with the images by name.

Many capture scripts save each view's robot pose next to its image as a text file of the 4 x 4
homogeneous matrix (``0.txt`` for ``0.png``; whitespace- or comma-separated, 16 numbers in row
order, ``#`` comments allowed), as CSV, or as a NumPy ``.npy`` array of shape (4, 4).
:func:`read_pose_folder` reads them in the images' order. The matrix is the pose of the
flange in the robot base, ``T_base_flange`` (``p_base = T @ p_flange``); translations in
``unit`` (metres by default, ``"mm"`` for millimetres) are converted to metres here.

:func:`pair_pose_files` pairs images with pose files named otherwise, by one documented rule:

1. **Same stem**: ``0.png`` + ``0.txt``. Used when it pairs every image or every pose file
   (several pose files of one stem: the first suffix of :data:`POSE_SUFFIXES` is read).
2. Otherwise the **view number**: the run of digits in the stem, ``000_image.jpg`` +
   ``000_pose.csv`` or ``000.csv``, ``img_01.png`` + ``pose_1.txt`` (compared as integers).
   A run that every file of its kind (images; pose files) holds at the same place is part of
   the name, not the number (the ``0`` of ``cam0_012.png``); a file left with no run or with
   several has no view number and no partner. Used when it pairs more views than rule 1.
   Two images (or two pose files) of one view number pair only if exactly one of them has the
   partner's stem; otherwise the pairing is refused, naming the files (an overlay such as
   ``000_image_charuco.jpg`` beside ``000_image.jpg``): leave the extra files out first.

Files without a partner are returned, for the caller to list.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from handeye.errors import DatasetError
from handeye.io.poses import (
    PoseConvention,
    check_pose_stack,
    parse_number,
    read_named_pose_table,
    table_header,
    text_lines,
)

__all__ = [
    "PAIRING_RULES",
    "POSE_SUFFIXES",
    "Pairing",
    "pair_pose_files",
    "pair_pose_table",
    "read_pose_files",
    "read_pose_folder",
    "read_pose_matrix",
]

#: Suffixes tried for each image stem, in this order.
POSE_SUFFIXES = (".txt", ".csv", ".npy")
_UNITS = {"m": 1.0, "mm": 1e-3}


def read_pose_matrix(path: str | Path, unit: str = "m") -> np.ndarray:
    """One 4 x 4 pose from a ``.txt`` / ``.csv`` / ``.npy`` file, translation in metres.

    Raises
    ------
    DatasetError
        Unreadable file, not 16 numbers, or an unknown ``unit``.
    """
    p = Path(path)
    if unit not in _UNITS:
        raise DatasetError(f"unit: expected one of {sorted(_UNITS)}, got {unit!r}")
    try:
        if p.suffix.lower() == ".npy":
            M = np.load(p, allow_pickle=False)
        else:
            lines = [ln.split("#", 1)[0] for ln in text_lines(p)]
            fields = " ".join(lines).replace(",", " ").replace(";", " ").split()
            M = np.array([parse_number(f) for f in fields], dtype=float)
    except (OSError, ValueError) as exc:
        raise DatasetError(f"{p}: cannot read a 4 x 4 matrix ({exc})") from None
    if M.dtype.kind not in "fiu":
        raise DatasetError(f"{p}: expected real numbers, got an array of {M.dtype}")
    M = np.asarray(M, dtype=float)
    if M.size != 16:
        raise DatasetError(f"{p}: expected a 4 x 4 matrix (16 numbers), got {M.size}")
    T = M.reshape(4, 4).copy()
    T[:3, 3] *= _UNITS[unit]
    return T


def read_pose_folder(
    folder: str | Path, names: Sequence[str], unit: str = "m"
) -> tuple[np.ndarray, list[Path]]:
    """The pose file of each image name (same stem, a suffix of :data:`POSE_SUFFIXES`).

    Parameters
    ----------
    folder : str or Path
        The folder of pose files.
    names : sequence of str
        Image file names (``"0.png"``), one per view.
    unit : {"m", "mm"}
        Unit of the translations in the files.

    Returns
    -------
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange pose in the base per view, metres.
    files : list of Path
        The file read per view.

    Raises
    ------
    DatasetError
        A view without a pose file (its name and the names tried), or a matrix that is not a
        rigid transform (the file and the problem).
    """
    d = Path(folder)
    if not d.is_dir():
        raise DatasetError(f"{d}: poses folder not found")
    files = []
    for n in names:
        stem = Path(n).stem
        found = [d / f"{stem}{s}" for s in POSE_SUFFIXES if (d / f"{stem}{s}").is_file()]
        if not found:
            tried = ", ".join(f"{stem}{s}" for s in POSE_SUFFIXES)
            raise DatasetError(f"{d}: no pose file for image {n} (tried {tried})")
        files.append(found[0])
    return read_pose_files(files, unit), files


def read_pose_files(files: Sequence[str | Path], unit: str = "m") -> np.ndarray:
    """The 4 x 4 pose of each file, checked as a rigid transform.

    Returns
    -------
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange pose in the base per file, metres.

    Raises
    ------
    DatasetError
        An unreadable file or a matrix that is not a rigid transform (the file and the problem).
    """
    paths = [Path(f) for f in files]
    T = np.array([read_pose_matrix(f, unit) for f in paths]).reshape(-1, 4, 4)
    for i, f in enumerate(paths):
        try:
            T[i] = check_pose_stack(T[i : i + 1], f.name)[0]
        except ValueError as exc:
            raise DatasetError(f"{f}: {exc}") from None
    return T


#: The pairing rules of :func:`pair_pose_files`, as the output states them.
PAIRING_RULES = {
    "same stem": "same stem (the file name without its suffix)",
    "table rows": (
        "table rows (row i of the pose table with the i-th image in view-number order, or by "
        "the table's image column where it has one)"
    ),
    "view number": (
        "view number (the run of digits in a file name that not every file of its kind holds, "
        "compared as an integer)"
    ),
}

#: Files named in a refusal, at most.
_NAMED = 4


@dataclass(frozen=True)
class Pairing:
    """Images paired with pose files, and the rule that paired them.

    Attributes
    ----------
    rule : {"same stem", "view number"}
        The key of :data:`PAIRING_RULES` used.
    pairs : list of (Path, Path)
        ``(image, pose file)`` per view, in the images' order.
    unpaired_images, unpaired_poses : list of Path
        Files left without a partner (pose files of a stem already read under another suffix
        among them), in the order given.
    """

    rule: str
    pairs: list[tuple[Path, Path]]
    unpaired_images: list[Path]
    unpaired_poses: list[Path]

    @property
    def images(self) -> list[Path]:
        """The paired images, one per view."""
        return [i for i, _ in self.pairs]

    @property
    def pose_files(self) -> list[Path]:
        """The paired pose files, one per view."""
        return [p for _, p in self.pairs]


def pair_pose_files(images: Sequence[str | Path], pose_files: Sequence[str | Path]) -> Pairing:
    """Pair image files with pose files by the module's rule (same stem, else view number).

    Parameters
    ----------
    images : sequence of str or Path
        Image files, in view order.
    pose_files : sequence of str or Path
        Candidate pose files (suffixes of :data:`POSE_SUFFIXES`), any order.

    Returns
    -------
    Pairing
        The pairs and the files left without a partner.

    Raises
    ------
    DatasetError
        Two files of one view number that no stem decides between (the files named, with an
        ``--exclude`` pattern to leave the extra ones out), or no pair at all.
    """
    ims = [Path(p) for p in images]
    poses, doubles = _one_per_stem([Path(p) for p in pose_files])
    by_stem = {p.stem: p for p in poses}
    stem_pairs = [(i, by_stem[i.stem]) for i in ims if i.stem in by_stem]
    _refuse_shared_stems(stem_pairs)
    rule, pairs = "same stem", stem_pairs
    covered = bool(stem_pairs) and len(stem_pairs) in (len(ims), len(poses))
    if not covered and ims and poses:
        number_pairs = _pairs_by_number(ims, poses)
        if len(number_pairs) > len(stem_pairs):
            rule, pairs = "view number", number_pairs
    if not pairs:
        raise DatasetError(
            f"no image pairs with a pose file, by stem or by view number (images "
            f"{_names(ims)}; pose files {_names(poses)})"
        )
    paired = {p for pair in pairs for p in pair}
    return Pairing(
        rule,
        pairs,
        [i for i in ims if i not in paired],
        [p for p in poses if p not in paired] + doubles,
    )


#: Header names of a pose table's image column, first match wins (case-insensitive).
TABLE_NAME_COLUMNS = ("image", "file", "filename", "name", "view")


def pair_pose_table(
    images: Sequence[str | Path], table: str | Path, convention: PoseConvention
) -> tuple[Pairing, NDArray[np.float64]]:
    """Pair image files with the rows of one pose table (rule ``"table rows"``).

    Parameters
    ----------
    images : sequence of str or Path
        Image files, in view-number order.
    table : str or Path
        A pose table (:func:`handeye.io.poses.read_named_pose_table`: one pose per row, in
        ``convention``; ``T_base_flange`` unless the convention says ``inverse``).
    convention : PoseConvention
        How a row encodes a pose (units, rotation kind and order).

    Returns
    -------
    Pairing, ndarray of shape (N, 4, 4)
        The pairs (each image with the table) and the paired rows' poses, metres. With a header
        column of :data:`TABLE_NAME_COLUMNS` rows pair with the images of that name (or stem);
        without one, row i with image i, and the counts must agree.

    Raises
    ------
    DatasetError
        The counts differ (both named), a named image is not among the images, or the table's
        own errors (file, line, column).
    """
    ims, path = [Path(p) for p in images], Path(table)
    header = [h.lower() for h in table_header(path) or []]
    column = next((c for c in TABLE_NAME_COLUMNS if c in header), None)
    names, T = read_named_pose_table(path, convention, name_column=column)
    if names is None:
        if len(T) != len(ims):
            raise DatasetError(
                f"{path}: {len(T)} pose rows but {len(ims)} images ({_names(ims)}); row i pairs "
                "with the i-th image in view-number order: give one row per image, leave images "
                "out with --exclude PATTERN, or add an 'image' column naming each row's image"
            )
        return Pairing("table rows", [(i, path) for i in ims], [], []), T
    by_name = {**{i.stem: i for i in ims}, **{i.name: i for i in ims}}
    missing = [n for n in names if n not in by_name and Path(n).name not in by_name]
    if missing:
        raise DatasetError(
            f"{path}: {len(missing)} row(s) name an image not in the folder: "
            f"{', '.join(missing[:_NAMED])}; images: {_names(ims)}"
        )
    rows: dict[Path, int] = {}
    for k, n in enumerate(names):
        image = by_name.get(n) or by_name[Path(n).name]
        if image in rows:
            raise DatasetError(f"{path}: rows {rows[image] + 1} and {k + 1} both name {n}")
        rows[image] = k
    paired = [i for i in ims if i in rows]
    pairing = Pairing(
        "table rows", [(i, path) for i in paired], [i for i in ims if i not in rows], []
    )
    return pairing, T[[rows[i] for i in paired]]


def _names(paths: Sequence[Path]) -> str:
    """At most :data:`_NAMED` file names and the count, or ``none``."""
    if not paths:
        return "none"
    shown = ", ".join(p.name for p in paths[:_NAMED])
    return shown if len(paths) <= _NAMED else f"{shown}, ... ({len(paths)} in all)"


def _one_per_stem(paths: list[Path]) -> tuple[list[Path], list[Path]]:
    """One pose file per stem (the first suffix of :data:`POSE_SUFFIXES`), and the others."""
    rank = {s: k for k, s in enumerate(POSE_SUFFIXES)}
    chosen: dict[str, Path] = {}
    for p in sorted(paths, key=lambda p: rank.get(p.suffix.lower(), len(rank))):
        chosen.setdefault(p.stem, p)
    kept = set(chosen.values())
    return [p for p in paths if p in kept], [p for p in paths if p not in kept]


def _view_numbers(paths: Sequence[Path]) -> dict[Path, int | None]:
    """Each file's view number: its one run of digits once the runs that every file holding
    several runs shares at the same place are set aside; None without exactly one."""
    runs = {p: [(k, m.group()) for k, m in enumerate(re.finditer(r"\d+", p.stem))] for p in paths}
    several = [set(r) for r in runs.values() if len(r) > 1]
    shared = set.intersection(*several) if len(several) > 1 else set()
    out: dict[Path, int | None] = {}
    for p, r in runs.items():
        left = [v for k, v in r if len(r) == 1 or (k, v) not in shared]
        out[p] = int(left[0]) if len(left) == 1 else None
    return out


def _pairs_by_number(images: list[Path], poses: list[Path]) -> list[tuple[Path, Path]]:
    """Images and pose files paired by view number, in the images' order; a number held by
    several files pairs the one image and pose file of one stem, else it is refused."""
    groups: dict[int, tuple[list[Path], list[Path]]] = {}
    for kind, files in enumerate((images, poses)):
        for p, n in _view_numbers(files).items():
            if n is not None:
                groups.setdefault(n, ([], []))[kind].append(p)
    partner: dict[Path, Path] = {}
    clashes = []
    for n, (ims, ps) in sorted(groups.items()):
        exact = [(i, p) for i in ims for p in ps if i.stem == p.stem]
        if len(ims) == 1 and len(ps) == 1:
            partner[ims[0]] = ps[0]
        elif len(exact) == 1:
            partner[exact[0][0]] = exact[0][1]
        elif ims and ps:
            clashes.append((n, ims, ps))
    if clashes:
        n, ims, ps = clashes[0]
        more = f" ({len(clashes) - 1} other view numbers likewise)" if len(clashes) > 1 else ""
        raise DatasetError(_clash_message(f"view number {n}{more}", ims, ps))
    return [(i, partner[i]) for i in images if i in partner]


def _refuse_shared_stems(stem_pairs: list[tuple[Path, Path]]) -> None:
    """Refuse two images of one stem (``0.png`` and ``0.jpg``): one pose file cannot be both's."""
    seen: dict[Path, list[Path]] = {}
    for i, p in stem_pairs:
        seen.setdefault(p, []).append(i)
    for p, ims in seen.items():
        if len(ims) > 1:
            raise DatasetError(_clash_message(f"stem {p.stem!r}", ims, [p]))


def _clash_message(what: str, ims: list[Path], ps: list[Path]) -> str:
    """One line naming files that share ``what`` (a view number, a stem) and what to do."""
    pattern = _exclude_pattern(ims if len(ims) > 1 else ps)
    example = f", e.g. --exclude '{pattern}'" if pattern else ""
    return (
        f"pairing: {_names(ims + ps)} all have {what}; leave the extra files out with "
        f"--exclude PATTERN (a glob on file names, repeatable){example}"
    )


def _exclude_pattern(files: list[Path]) -> str | None:
    """A glob that matches a longer name of ``files`` but not the shortest, when it is the
    shortest plus a prefix or a suffix (``000_image_charuco`` and ``000_image``), or the same
    stem with another suffix (``0.jpg`` and ``0.png``)."""
    short, *others = sorted(files, key=lambda p: len(p.stem))
    for p in others:
        if p.stem == short.stem:
            return f"*{p.suffix}" if p.suffix != short.suffix else None
        if p.stem.startswith(short.stem):
            return f"*{p.stem[len(short.stem) :]}*"
        if p.stem.endswith(short.stem):
            return f"*{p.stem[: -len(short.stem)]}*"
    return None
