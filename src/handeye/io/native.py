"""The native ``handeye`` dataset format: a folder with ``dataset.yaml``, pose tables and images.

::

    my_capture/
      dataset.yaml      setup, camera, target, pose conventions (below)
      poses.csv         one row per view: image file name (or view name) + T_base_flange
      cam_target.csv    optional: one row per view, same names, + T_cam_target
      images/           optional: the images named in poses.csv

``dataset.yaml``::

    format: handeye-dataset
    version: 1
    name: my_capture
    setup: eye_in_hand            # or eye_to_hand
    robot_poses:
      file: poses.csv
      convention: {preset: native}   # or e.g. {preset: kuka}, {rotation: quat, quat_order: xyzw}
    cam_target_poses:             # optional
      file: cam_target.csv
      convention: {preset: native}
    images: images                # optional; folder of the images, relative to dataset.yaml
    camera:                       # optional
      K: [[fx, 0, cx], [0, fy, cy], [0, 0, 1]]
      dist: [k1, k2, p1, p2, k3]
      image_size: [width, height]
    target:                       # optional; see handeye.io.dataset for the keys
      {type: charuco, squares_x: 5, squares_y: 7, square_m: 0.036195, marker_m: 0.018256,
       dictionary: DICT_6X6_250}
    notes: []

The pose tables are read by :func:`handeye.io.poses.read_named_pose_table` with the stated
convention; the name column is ``image`` when the data set has images, ``view`` otherwise
(either is read). With
images, the view names are the image file names (relative to the images folder). See
``docs/formats.md``.
"""

from __future__ import annotations

import shutil
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from handeye.errors import DatasetError, HandEyeWarning, InvalidArgumentError
from handeye.io._common import (
    check_image_file,
    check_keys,
    contained_path,
    image_size_of,
    load_yaml,
)
from handeye.io.dataset import Dataset
from handeye.io.output_folder import OutputFiles
from handeye.io.poses import PRESETS, PoseConvention, read_named_pose_table, write_pose_table

__all__ = ["FORMAT_NAME", "FORMAT_VERSION", "load_native", "save_native"]

FORMAT_NAME = "handeye-dataset"
FORMAT_VERSION = 1

#: The keys of ``dataset.yaml`` and of its blocks; any other key is refused, with a suggestion.
TOP_KEYS = (
    "format", "version", "name", "setup", "robot_poses", "cam_target_poses", "images", "camera",
    "target", "notes",
)  # fmt: skip
POSE_BLOCK_KEYS = ("file", "convention")
CAMERA_KEYS = ("K", "dist", "image_size")


def _convention(block: Any, where: str) -> PoseConvention:
    if block is None:
        return PRESETS["native"]
    if not isinstance(block, dict):
        raise DatasetError(f"{where}: convention must be a mapping, got {block!r}")
    try:
        return PoseConvention.from_dict(block)
    except (TypeError, ValueError) as exc:
        raise DatasetError(f"{where}: convention: {exc}") from None


def _pose_block(
    cfg: dict[str, Any], key: str, yaml_path: Path, allow_outside: bool
) -> tuple[Path, PoseConvention]:
    block = cfg[key]
    where = f"{yaml_path}: {key}"
    if not isinstance(block, dict) or "file" not in block:
        raise DatasetError(f"{where}: expected a mapping with 'file' (and optional 'convention')")
    check_keys(block, POSE_BLOCK_KEYS, where)
    if not isinstance(block["file"], str):
        raise DatasetError(f"{where}: file: expected a file name, got {block['file']!r}")
    path = contained_path(yaml_path.parent, block["file"], f"{where}: file", allow_outside)
    return path, _convention(block.get("convention"), where)


def _check_schema(cfg: dict[str, Any], yaml_path: Path) -> None:
    """Refuse unknown keys (suggesting the closest known one) and values of the wrong type."""
    check_keys(cfg, TOP_KEYS, str(yaml_path))
    _check_header(cfg, yaml_path)
    _check_strings(cfg, yaml_path)
    _check_blocks(cfg, yaml_path)


def _check_header(cfg: dict[str, Any], yaml_path: Path) -> None:
    """Refuse another format or version, or a missing ``setup`` or ``robot_poses``."""
    fmt, version = cfg.get("format"), cfg.get("version")
    if fmt != FORMAT_NAME:
        raise DatasetError(f"{yaml_path}: format: expected {FORMAT_NAME!r}, got {fmt!r}")
    if isinstance(version, bool) or version != FORMAT_VERSION:
        raise DatasetError(f"{yaml_path}: version: expected {FORMAT_VERSION}, got {version!r}")
    for key in ("setup", "robot_poses"):
        if key not in cfg:
            raise DatasetError(f"{yaml_path}: missing required key {key!r}")


def _check_strings(cfg: dict[str, Any], yaml_path: Path) -> None:
    """Refuse a ``name``, ``setup`` or ``images`` that is not a string, and ``notes`` that are
    not a list of strings."""
    for key in ("name", "setup", "images"):
        if cfg.get(key) is not None and not isinstance(cfg[key], str):
            raise DatasetError(f"{yaml_path}: {key}: expected a string, got {cfg[key]!r}")
    notes = cfg.get("notes")
    if notes is not None and not (
        isinstance(notes, list) and all(isinstance(n, str) for n in notes)
    ):
        raise DatasetError(
            f"{yaml_path}: notes: expected a list of strings (- one note per line), got {notes!r}"
        )


def _check_blocks(cfg: dict[str, Any], yaml_path: Path) -> None:
    """Refuse a ``camera`` or ``target`` that is not a mapping, and unknown camera keys."""
    for key, allowed in (("camera", CAMERA_KEYS), ("target", None)):
        block = cfg.get(key)
        if block is None:
            continue
        if not isinstance(block, dict):
            raise DatasetError(f"{yaml_path}: {key}: expected a mapping, got {block!r}")
        if allowed is not None:
            check_keys(block, allowed, f"{yaml_path}: {key}")


def _table_notes(caught: Sequence[warnings.WarningMessage]) -> list[str]:
    """The HandEyeWarnings of reading the pose tables as notes; other warnings re-issued."""
    notes = []
    for w in caught:
        if issubclass(w.category, HandEyeWarning):
            notes.append(str(w.message))
        else:
            warnings.warn_explicit(w.message, w.category, w.filename, w.lineno)
    return notes


def load_native(path: str | Path, allow_outside_paths: bool = False) -> Dataset:
    """Load a data set in the native format.

    Parameters
    ----------
    path : str or Path
        The folder holding ``dataset.yaml``, or that file.
    allow_outside_paths : bool
        Accept pose tables, an images folder and images that resolve (symlinks followed) outside
        the folder of ``dataset.yaml``; refused by default.

    Returns
    -------
    Dataset
        As described in ``dataset.yaml``; poses in metres (translated from the stated conventions).

    Raises
    ------
    DatasetError
        Missing ``dataset.yaml``, pose table or image; invalid YAML; a wrong ``format`` or
        ``version``; a missing ``setup`` or ``robot_poses``; an unknown key (the closest known
        one suggested) or a value of the wrong type; a path outside the data set; an unknown
        convention; a malformed pose table (file and line named); camera-pose names that do not
        match the robot-pose names; images of different sizes or a truncated PNG.
    """
    path = Path(path)
    yaml_path = path / "dataset.yaml" if path.is_dir() else path
    root = yaml_path.parent
    cfg = load_yaml(yaml_path)
    if not isinstance(cfg, dict):
        raise DatasetError(f"{yaml_path}: expected a mapping at the top level")
    _check_schema(cfg, yaml_path)
    has_images = cfg.get("images") is not None
    # Either name column is read (write_pose_table's default is "view").
    name_column = ("image", "view") if has_images else ("view", "image")
    robot_file, robot_conv = _pose_block(cfg, "robot_poses", yaml_path, allow_outside_paths)
    # The tables' soft problems (a header ordered unlike the convention) become the set's notes.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", HandEyeWarning)
        names, T_base_flange = read_named_pose_table(
            robot_file, robot_conv, name_column=name_column
        )
    assert names is not None
    T_cam_target = None
    if cfg.get("cam_target_poses") is not None:
        cam_file, cam_conv = _pose_block(cfg, "cam_target_poses", yaml_path, allow_outside_paths)
        with warnings.catch_warnings(record=True) as caught_cam:
            warnings.simplefilter("always", HandEyeWarning)
            cam_names, T_cam_target = read_named_pose_table(
                cam_file, cam_conv, name_column=name_column
            )
        caught += caught_cam
        assert cam_names is not None
        if cam_names != names:
            diff = next(
                (i for i, (a, b) in enumerate(zip(names, cam_names, strict=False)) if a != b),
                min(len(names), len(cam_names)),
            )
            raise DatasetError(
                f"{cam_file}: view names differ from {robot_file.name} ({len(cam_names)} rows vs "
                f"{len(names)}; first difference at data row {diff + 1})"
            )
    image_paths = None
    if has_images:
        image_dir = contained_path(
            root, cfg["images"], f"{yaml_path}: images", allow_outside_paths
        )
        if not image_dir.is_dir():
            raise DatasetError(f"{yaml_path}: images: folder not found: {image_dir}")
        image_paths = [
            contained_path(image_dir, n, f"{robot_file}: data row {i + 1}", allow_outside_paths)
            for i, n in enumerate(names)
        ]
        for i, p in enumerate(image_paths):
            check_image_file(p, f"{robot_file}: data row {i + 1}")
        image_size_of(image_paths, f"{yaml_path}: images")  # one size for all, or an error
    try:
        return Dataset(
            name=str(cfg.get("name", root.name)),
            setup=cfg["setup"],
            T_base_flange=T_base_flange,
            T_cam_target=T_cam_target,
            image_paths=image_paths,
            view_names=names,
            camera=cfg.get("camera"),
            target=cfg.get("target"),
            source=root,
            notes=list(cfg.get("notes") or []) + _table_notes(caught),
        )
    except DatasetError as exc:
        raise DatasetError(f"{yaml_path}: {exc}") from None


def _plain(value: Any) -> Any:
    """Numpy values to plain Python for YAML."""
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, dict):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_plain(v) for v in value]
    if isinstance(value, Path):
        return str(value)
    return value


def save_native(
    dataset: Dataset,
    path: str | Path,
    convention: PoseConvention | None = None,
    overwrite: bool = False,
) -> Path:
    """Write a data set in the native format (images are copied into ``images/``); poses in
    metres, in ``convention``'s frames and units.

    Parameters
    ----------
    dataset : Dataset
        The data set to write. With images, the view names written are the image file names.
    path : str or Path
        Output folder (created).
    convention : PoseConvention, optional
        Convention of the written pose tables; default the native one (metres, quaternion wxyz).
    overwrite : bool
        Allow replacing the files of an earlier data set (else nothing is replaced).

    Returns
    -------
    Path
        The written ``dataset.yaml``.

    Raises
    ------
    DatasetError
        Two images share a file name, or a file to write (``dataset.yaml``, a pose table, an
        image) exists and ``overwrite`` is False: checked before anything is written; the
        files are then placed all at once (``dataset.yaml`` last).

    ``Dataset.extra`` is not written; everything else round-trips through :func:`load_native`.
    """
    out = Path(path)
    conv = convention if convention is not None else PRESETS["native"]
    names = list(dataset.view_names)
    if dataset.image_paths is not None:
        names = [p.name for p in dataset.image_paths]
        if len(set(names)) != len(names):
            dup = sorted({n for n in names if names.count(n) > 1})
            raise DatasetError(f"{dataset.name}: images share file names {dup}")
    name_column = "image" if dataset.image_paths is not None else "view"
    cfg: dict[str, Any] = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": dataset.name,
        "setup": str(dataset.setup),  # a plain str: yaml.safe_dump refuses str subclasses
        "robot_poses": {"file": "poses.csv", "convention": conv.to_dict()},
    }
    tables = {"poses.csv": dataset.T_base_flange}
    if dataset.T_cam_target is not None:
        tables["cam_target.csv"] = dataset.T_cam_target
        cfg["cam_target_poses"] = {"file": "cam_target.csv", "convention": conv.to_dict()}
    copies = []
    if dataset.image_paths is not None:
        cfg["images"] = "images"
        pairs = zip(dataset.image_paths, names, strict=True)
        copies = [(src, out / "images" / n) for src, n in pairs]
        copies = [(src, dst) for src, dst in copies if src.resolve() != dst.resolve()]
    cfg["camera"] = _plain(dataset.camera)
    cfg["target"] = _plain(dataset.target)
    cfg["notes"] = list(dataset.notes)
    # dataset.yaml last: a reader finds a data set only once every file it names is in place.
    dests = [out / n for n in tables] + [d for _, d in copies] + [out / "dataset.yaml"]
    with _output_files(out, dests, bool(copies), overwrite) as staged:
        for tmp, T in zip(staged, tables.values(), strict=False):
            write_pose_table(tmp, T, conv, names, name_column)
        for tmp, (src, _) in zip(staged[len(tables) :], copies, strict=False):
            shutil.copy2(src, tmp)
        staged[-1].write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    return out / "dataset.yaml"


def _output_files(out: Path, dests: list[Path], images: bool, overwrite: bool) -> OutputFiles:
    """The files of :func:`save_native` checked (before anything is written) and staged; the
    folders they go into are created, and removed again when the check refuses them."""
    made = [d for d in (out, out / "images")[: 1 + images] if not d.exists()]
    for d in made:
        d.mkdir(parents=True)
    try:
        return OutputFiles([(d, None) for d in dests], overwrite)
    except BaseException as exc:
        for d in reversed(made):
            d.rmdir()
        if isinstance(exc, InvalidArgumentError):
            raise DatasetError(str(exc)) from None
        raise
