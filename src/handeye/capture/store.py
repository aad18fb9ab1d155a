"""The capture's native data set, written view by view so that a crash loses nothing.

The folder is a native data set (:mod:`handeye.io.native`, ``docs/formats.md``) from its first
view on: ``dataset.yaml``, ``poses.csv`` (``T_base_flange`` per view, native convention: metres,
quaternion w x y z), ``images/view_NNN.png`` and, when the robot reports them, ``joints.csv``
(the joint angles of each view, radians; a file the native format does not read, kept for
re-planning). Each view is written in this order, every file through a temporary file renamed
into place (atomic on POSIX): the image, then the tables, then ``dataset.yaml``. A crash
between two steps leaves an image no table names (ignored) or a table one view ahead of an
unchanged ``dataset.yaml`` (the same description), never a half-written file; ``handeye
calibrate DIR`` reads the folder at any time.

``open_store`` refuses a folder that holds files unless ``resume`` (continue the capture data set
in it, views appended after its own) or ``overwrite`` (an earlier capture's contents removed
first; a folder holding anything a capture does not write is refused, naming it).
"""

from __future__ import annotations

import csv
import io
import os
import re
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import yaml
from numpy.typing import NDArray

from handeye.errors import DatasetError, InvalidArgumentError, listing
from handeye.io.native import FORMAT_NAME, FORMAT_VERSION, load_native
from handeye.io.output_folder import is_leftover
from handeye.io.poses import PRESETS, write_pose_table
from handeye.setup import Setup

__all__ = ["CaptureStore", "open_store"]

#: Files a capture writes besides its images (what --resume expects to find).
CAPTURE_FILES = ("dataset.yaml", "poses.csv", "joints.csv", "images", "calibration")


def _replace_text(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file renamed into place."""
    tmp = path.with_name(f".{path.name}.tmp")
    with open(tmp, "w", encoding="utf-8") as f:
        f.write(text)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


class CaptureStore:
    """A capture data set on disk (module docstring); :func:`open_store` makes one.

    Attributes
    ----------
    folder : Path
    setup : Setup
    names : list of str
        The views' image file names, in capture order.
    T_base_flange : ndarray, shape (N, 4, 4)
        Reported flange poses of the views, robot base, metres.
    q : list of ndarray or None
        Each view's joint angles, radians (None when the source gave none).
    """

    def __init__(self, folder: Path, setup: Setup, name: str, camera: dict, target: dict):
        self.folder = folder
        self.setup = setup
        self.name = name
        self.camera = camera
        self.target = target
        self.names: list[str] = []
        self.T_base_flange = np.zeros((0, 4, 4))
        self.q: list[NDArray[np.float64] | None] = []
        self.notes = ["written view by view by handeye capture"]

    def __len__(self) -> int:
        return len(self.names)

    @property
    def images(self) -> list[Path]:
        """The views' image files."""
        return [self.folder / "images" / n for n in self.names]

    def add(self, image: NDArray[np.uint8], T_base_flange: NDArray, q: NDArray | None) -> str:
        """Write one view (its image, pose in the base in metres, joint angles in radians or
        None) at once; returns its image file name."""
        from handeye.vision.imageio import write_image

        i = len(self.names)
        name = f"view_{i:03d}.png"
        while (self.folder / "images" / name).exists():  # an orphan of a crash: keep it
            i += 1
            name = f"view_{i:03d}.png"
        (self.folder / "images").mkdir(parents=True, exist_ok=True)
        tmp = write_image(self.folder / "images" / f".{name}.tmp.png", image)
        os.replace(tmp, self.folder / "images" / name)
        self.names.append(name)
        self.T_base_flange = np.concatenate([self.T_base_flange, np.asarray(T_base_flange)[None]])
        self.q.append(None if q is None else np.asarray(q, float))
        self._write_tables()
        return name

    def _write_tables(self) -> None:
        conv = PRESETS["native"]
        tmp = self.folder / ".poses.csv.tmp"
        write_pose_table(tmp, self.T_base_flange, conv, self.names, "image")
        os.replace(tmp, self.folder / "poses.csv")
        if any(q is not None for q in self.q):
            _replace_text(self.folder / "joints.csv", self._joints_text())
        cfg: dict[str, Any] = {
            "format": FORMAT_NAME,
            "version": FORMAT_VERSION,
            "name": self.name,
            "setup": str(self.setup),
            "robot_poses": {"file": "poses.csv", "convention": conv.to_dict()},
            "images": "images",
            "camera": self.camera,
            "target": self.target,
            "notes": self.notes,
        }
        _replace_text(self.folder / "dataset.yaml", yaml.safe_dump(cfg, sort_keys=False))

    def _joints_text(self) -> str:
        n = max(len(q) for q in self.q if q is not None)
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["image", *(f"q{j + 1}_rad" for j in range(n))])
        for name, q in zip(self.names, self.q, strict=True):
            w.writerow([name, *([f"{v:.17g}" for v in q] if q is not None else [""] * n)])
        return buf.getvalue()

    def dataset(self):
        """The data set as :func:`handeye.io.load_native` reads it from the folder."""
        return load_native(self.folder)


def _read_joints(folder: Path, names: list[str]) -> list[NDArray[np.float64] | None]:
    path = folder / "joints.csv"
    if not path.is_file():
        return [None] * len(names)
    rows = {}
    with open(path, encoding="utf-8", newline="") as f:
        for row in list(csv.reader(f))[1:]:
            if row and all(row[1:]):
                rows[row[0]] = np.array([float(v) for v in row[1:]])
    return [rows.get(n) for n in names]


def open_store(
    folder: str | Path,
    setup: Setup | str,
    camera: dict,
    target: dict,
    *,
    resume: bool = False,
    overwrite: bool = False,
    name: str | None = None,
) -> CaptureStore:
    """The capture data set in ``folder`` (created, resumed or emptied first).

    Parameters
    ----------
    folder : str or Path
    setup : Setup or str
    camera : dict
        ``K`` (3 x 3, pixels), ``dist``, ``image_size`` [width, height].
    target : dict
        The target description (:func:`handeye.vision.target_from_dict`'s schema).
    resume, overwrite : bool
        What to do with a folder that holds files (module docstring).
    name : str, optional
        The data set's name (default the folder's).

    Raises
    ------
    InvalidArgumentError
        ``folder`` is a file; it holds files and neither ``resume`` nor ``overwrite``; both.
    DatasetError
        ``resume`` on a folder that is not a data set of this setup.
    """
    path = Path(folder)
    if resume and overwrite:
        raise InvalidArgumentError("--resume and --overwrite: choose one")
    if path.exists() and not path.is_dir():
        raise InvalidArgumentError(f"--out: {path} exists and is not a folder")
    entries = sorted(p.name for p in path.iterdir()) if path.is_dir() else []
    setup = Setup.parse(setup)
    if entries and resume:
        return _resumed(path, setup, camera, target)
    if entries and not overwrite:
        raise InvalidArgumentError(
            f"--out: {path} already holds files ({listing(entries)}); pass --resume to add views "
            "to the capture in it, --overwrite to delete them and start again, or choose another "
            "folder"
        )
    foreign = _foreign(path, entries)
    if foreign:
        raise InvalidArgumentError(
            f"--out: {path} holds files no capture wrote ({listing(foreign)}); --overwrite "
            "replaces only an earlier capture: move them, or choose another folder"
        )
    if Path.cwd().resolve().is_relative_to(path.resolve()):
        raise InvalidArgumentError(f"--out: {path} is or holds the current folder; choose another")
    for e in entries:
        p = path / e
        shutil.rmtree(p) if p.is_dir() and not p.is_symlink() else p.unlink()
    path.mkdir(parents=True, exist_ok=True)
    return CaptureStore(path, setup, name or path.resolve().name, camera, target)


def _foreign(path: Path, entries: list[str]) -> list[str]:
    """What a folder holds that no capture writes (:data:`CAPTURE_FILES`, view_NNN.png images
    and their staged copies in images/, a calibration folder and what its writer leaves beside
    it when a calibration is killed): --overwrite deletes none of it."""
    out = [e for e in entries if e not in CAPTURE_FILES and not is_leftover(e, "calibration")]
    for sub in ("images", "calibration"):
        if (path / sub).is_symlink() or ((path / sub).exists() and not (path / sub).is_dir()):
            out.append(sub)
    images = path / "images"
    if images.is_dir() and not images.is_symlink():
        out += [
            f"images/{p.name}"
            for p in sorted(images.iterdir())
            if p.is_symlink() or not _VIEW_IMAGE.fullmatch(p.name)
        ]
    return out


#: The images a capture writes, and their staged copies (module docstring).
_VIEW_IMAGE = re.compile(r"\.?view_\d{3,}\.png(\.tmp\.png)?")


def _resumed(path: Path, setup: Setup, camera: dict, target: dict) -> CaptureStore:
    """The store of an earlier capture in ``path``, its views loaded."""
    if not (path / "dataset.yaml").is_file():
        raise DatasetError(f"--resume: {path} holds no dataset.yaml (not a handeye capture)")
    ds = load_native(path)
    if ds.setup != setup:
        raise DatasetError(f"--resume: {path} is a {ds.setup} capture, not {setup}")
    if ds.image_paths is None:
        raise DatasetError(f"--resume: {path} has no images (not a handeye capture)")
    store = CaptureStore(path, setup, ds.name, ds.camera or camera, ds.target or target)
    store.names = [p.name for p in ds.image_paths]
    store.T_base_flange = np.asarray(ds.T_base_flange, float)
    store.q = _read_joints(path, store.names)
    store.notes = list(ds.notes) or store.notes
    return store
