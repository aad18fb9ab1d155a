"""``handeye dataset init``: write a native ``dataset.yaml`` for a folder of images and poses.

    handeye dataset init FOLDER --target TARGET [--poses POSES | --pose-table FILE
        --convention SPEC] [--camera CAMERA | estimate] [--exclude PATTERN ...]

The images are the PNG / JPEG / BMP / TIFF files of ``FOLDER/images`` (or of FOLDER itself).
POSES (default: the images' folder) holds one 4 x 4 matrix file per view (``.txt`` / ``.csv`` /
``.npy``, ``T_base_flange``; ``--unit mm`` for millimetres), paired with the images by the same
stem (``0.png`` + ``0.txt``), else by the view number in the names (``000_image.jpg`` +
``000_pose.csv`` or ``000.csv``, ``img_01.png`` + ``pose_1.txt``); the rule used and the pairs
are printed, and files without a partner are named and left out. ``--pose-table FILE
--convention SPEC`` reads one table of every view's pose instead (a row per image, ``x y z`` and
a rotation as SPEC says: a preset such as ``ur`` or a mapping such as ``'{rotation: euler,
euler_seq: xyz, angle_unit: rad}'``), row i with the i-th image in view-number order, or by the
table's ``image`` column where it has one. ``--exclude PATTERN`` (a
case-sensitive glob on file names, repeatable) leaves files out before pairing, e.g. overlays
beside the images: ``--exclude '*_charuco*'``. Hidden files are ignored, and so are
``poses.csv`` and ``cam_target.csv`` in FOLDER (tables of a native data set, not matrices).
CAMERA is a ROS ``camera_info.yaml``, an OpenCV ``FileStorage`` YAML / XML or a Kalibr camchain
YAML, whose image size must be the images'; ``estimate`` (also without ``--camera``) leaves the
intrinsics to ``handeye calibrate`` to estimate from the views. TARGET is a YAML mapping, inline
(``'{type: chessboard, rows: 9, cols: 11, square_m: 0.0202}'``) or a file.

Everything is checked before anything is written; then ``FOLDER/dataset.yaml`` and
``FOLDER/poses.csv`` (native convention) are written, never replacing existing ones without
``--force``. The data set's notes record the pairing rule, every file left out and the camera
assumption (``handeye calibrate`` copies them into ``result.json`` and the report). Whether the
matrices are ``T_base_flange`` or its inverse is checked by ``handeye calibrate``'s setup check.
"""

from __future__ import annotations

import argparse
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from handeye.cli.args import add_setup_argument
from handeye.cli.limit_options import add_limit_arguments

if TYPE_CHECKING:
    import numpy as np
    from numpy.typing import NDArray

    from handeye.io.pose_folder import Pairing
    from handeye.io.poses import PoseConvention

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")
#: The files ``dataset init`` writes into FOLDER (never read as per-view pose files there).
WRITTEN = ("dataset.yaml", "poses.csv")
#: Native pose tables in FOLDER that are not per-view matrices.
TABLES = ("poses.csv", "cam_target.csv")
#: File names listed in the output and the notes, at most (first ones, then the count).
LISTED = 4


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "dataset",
        help="make a native data set (dataset.yaml) from a folder of images and poses",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    init = actions.add_parser(
        "init",
        help="write FOLDER/dataset.yaml",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    init.add_argument("folder", type=Path, help="folder of the data set (images in images/)")
    init.add_argument(
        "--poses",
        type=Path,
        default=None,
        help="folder of 4 x 4 pose files (default: the images' folder)",
    )
    init.add_argument(
        "--pose-table",
        type=Path,
        default=None,
        metavar="FILE",
        help="instead of --poses: one table of every view's pose, a row per image (x y z and a "
        "rotation, in --convention); row i pairs with the i-th image in view-number order, or "
        "by the table's 'image' column where it has one",
    )
    init.add_argument(
        "--convention",
        default=None,
        metavar="SPEC",
        help="the pose table's convention (required with --pose-table): a preset (kuka, fanuc, "
        "abb, ur, ros, native) or a mapping, inline YAML or a file, e.g. '{rotation: euler, "
        "euler_seq: xyz, angle_unit: rad, length_unit: m}' (see docs/formats.md)",
    )
    init.add_argument(
        "--camera",
        default=None,
        help="ROS / OpenCV / Kalibr camera file, or 'estimate' (the default): intrinsics "
        "estimated from the views by handeye calibrate",
    )
    init.add_argument("--target", required=True, help="target mapping (inline YAML or a file)")
    init.add_argument(
        "--exclude",
        action="append",
        default=[],
        metavar="PATTERN",
        help="leave out the image and pose files whose name matches this glob (repeatable)",
    )
    add_setup_argument(init, "eye_in_hand", "where the camera is")
    init.add_argument(
        "--unit",
        choices=("m", "mm"),
        default=None,
        help="pose translation unit (default m; a --convention mapping may state its own)",
    )
    init.add_argument("--kalibr-camera", default=None, help="camera of a Kalibr chain (cam0)")
    init.add_argument(
        "--force", action="store_true", help="replace an existing dataset.yaml and poses.csv"
    )
    add_limit_arguments(init, views=False)
    return p


@dataclass(frozen=True)
class _Found:
    """What ``dataset init`` read and checked, before anything is written.

    ``T_base_flange`` (N, 4, 4) is in metres, one per pair; ``camera`` is None when the
    intrinsics are to be estimated; ``size`` is the images' (width, height) in pixels;
    ``pose_dir`` is the pose files' folder, or the pose table (then read in ``convention``).
    """

    folder: Path
    image_dir: Path
    pose_dir: Path
    pairing: Pairing
    excluded: list[Path]
    T_base_flange: NDArray
    camera: dict[str, Any] | None
    camera_arg: str | None
    size: tuple[int, int]
    convention: dict[str, object] | None = None


def run(args: argparse.Namespace) -> int:
    """Check everything, then write the data set; print what was inferred."""
    target = _target(args.target)
    found = _find(args)
    cfg = _config(found, target, args.setup)
    out = _write(found, cfg, args.force)
    _print(found, out, target, args)
    return 0


def _find(args: argparse.Namespace) -> _Found:
    """Images, pose files, their pairing, the poses, the camera and the images' size, checked."""
    from handeye.errors import DatasetError
    from handeye.io.pose_folder import POSE_SUFFIXES, pair_pose_files, read_pose_files

    folder = Path(args.folder)
    _refuse_existing(folder, args.force)
    image_dir = folder / "images" if (folder / "images").is_dir() else folder
    pose_dir = Path(args.poses) if args.poses is not None else image_dir
    if not image_dir.is_dir():
        raise DatasetError(f"{image_dir}: folder not found")
    images, left_images = _files(image_dir, IMAGE_SUFFIXES, args.exclude)
    if not images:
        raise DatasetError(
            f"{image_dir}: no images ({', '.join(IMAGE_SUFFIXES)}){_but(left_images)}"
        )
    left_poses: list[Path] = []
    convention = None
    if args.pose_table is not None:
        pairing, T, conv = _table_pairing(images, args)
        pose_dir, convention = Path(args.pose_table), conv.to_dict()
    else:
        _check_pose_dir(pose_dir, args)
        own = TABLES if pose_dir.resolve() == folder.resolve() else ()
        poses, left_poses = _files(pose_dir, POSE_SUFFIXES, args.exclude, own)
        if not poses:
            raise DatasetError(
                f"{pose_dir}: no pose files ({', '.join(POSE_SUFFIXES)}){_but(left_poses)}"
            )
        pairing = pair_pose_files(images, poses)
        T = read_pose_files(pairing.pose_files, args.unit or "m")
    camera = _camera(args.camera, args.kalibr_camera)
    size = _image_size(pairing.images)
    _check_camera_size(camera, size, args.camera, pairing.images[0])
    excluded = list(dict.fromkeys(left_images + left_poses))  # one folder may hold both
    return _Found(
        folder, image_dir, pose_dir, pairing, excluded, T, camera, args.camera, size, convention
    )


def _check_pose_dir(pose_dir: Path, args: argparse.Namespace) -> None:
    """Refuse a --poses that is not a folder (a table given there says to use --pose-table),
    and a --convention without --pose-table."""
    from handeye.errors import DatasetError

    if args.convention is not None:
        raise DatasetError("--convention: applies to --pose-table only (a pose table's rows)")
    if pose_dir.is_file():
        raise DatasetError(
            f"{pose_dir}: is a file; --poses takes a folder of per-view 4 x 4 matrix files: "
            f"for a table of every view's pose use --pose-table {pose_dir} --convention SPEC"
        )
    if not pose_dir.is_dir():
        raise DatasetError(f"{pose_dir}: poses folder not found")


def _table_pairing(
    images: list[Path], args: argparse.Namespace
) -> tuple[Pairing, NDArray[np.float64], PoseConvention]:
    """The images paired with --pose-table's rows, their poses, and --convention."""
    from handeye.errors import DatasetError
    from handeye.io.pose_folder import pair_pose_table

    if args.poses is not None:
        raise DatasetError("--poses and --pose-table: give one of them")
    if args.convention is None:
        raise DatasetError(
            "--pose-table needs --convention: a preset (kuka, fanuc, abb, ur, ros, native) or "
            "a mapping such as '{rotation: euler, euler_seq: xyz, angle_unit: rad}'"
        )
    if not Path(args.pose_table).is_file():
        raise DatasetError(f"{args.pose_table}: pose table not found")
    conv = _convention(args.convention, args.unit)
    return (*pair_pose_table(images, args.pose_table, conv), conv)


def _convention(text: str, unit: str | None) -> PoseConvention:
    """--convention: a preset name or a mapping (inline YAML or a file); ``--unit`` fills the
    length unit a mapping does not state, and must agree with a preset's."""
    from handeye.errors import DatasetError, InvalidArgumentError
    from handeye.io._common import yaml_argument
    from handeye.io.poses import PRESETS, PoseConvention

    if text.lower() in PRESETS:
        conv = PRESETS[text.lower()]
        if unit is not None and unit != conv.length_unit:
            raise DatasetError(
                f"--unit {unit}: the preset {text!r} states {conv.length_unit}; drop --unit or "
                f"give a mapping, e.g. '{{preset: {text.lower()}, length_unit: {unit}}}'"
            )
        return conv
    data = yaml_argument(text, "--convention")
    if not isinstance(data, dict):
        raise DatasetError(
            f"--convention: expected a preset ({', '.join(PRESETS)}) or a mapping such as "
            f"'{{rotation: euler, euler_seq: xyz, angle_unit: rad}}', got {data!r}"
        )
    if unit is not None:
        data.setdefault("length_unit", unit)
    try:
        return PoseConvention.from_dict(data)
    except (InvalidArgumentError, ValueError, TypeError) as exc:
        raise DatasetError(f"--convention: {exc}") from None


def _but(excluded: list[Path]) -> str:
    """`` (N left out by --exclude)`` when the patterns left out every candidate, else ''."""
    return f" ({len(excluded)} left out by --exclude)" if excluded else ""


def _refuse_existing(folder: Path, force: bool) -> None:
    """Refuse to replace a ``dataset.yaml`` or ``poses.csv`` in ``folder`` without ``force``."""
    from handeye.errors import DatasetError

    for name in WRITTEN:
        if (folder / name).exists() and not force:
            raise DatasetError(f"{folder / name}: already exists (pass --force to replace it)")


def _files(
    folder: Path, suffixes: Sequence[str], patterns: Sequence[str], skip: Sequence[str] = ()
) -> tuple[list[Path], list[Path]]:
    """The files of ``folder`` with one of ``suffixes`` (not hidden, not in ``skip``), sorted 2
    before 10, split into those kept and those an ``--exclude`` pattern matches."""
    from fnmatch import fnmatchcase

    files = sorted(
        (
            f
            for f in folder.iterdir()
            if f.suffix.lower() in suffixes
            and not f.name.startswith(".")
            and f.name not in skip
            and f.is_file()
        ),
        key=_natural_key,
    )
    left = [f for f in files if any(fnmatchcase(f.name, p) for p in patterns)]
    return [f for f in files if f not in left], left


def _camera(arg: str | None, kalibr_camera: str | None) -> dict[str, Any] | None:
    """The camera file's intrinsics, or None for ``estimate`` (and without ``--camera``)."""
    from handeye.errors import DatasetError
    from handeye.io.camera_files import read_camera_file

    if arg is None or arg == "estimate":
        if kalibr_camera is not None:
            raise DatasetError("--kalibr-camera: needs a Kalibr --camera file")
        return None
    from handeye.io.dataset import _check_camera  # the reader's own check, before any write

    return _check_camera(read_camera_file(arg, kalibr_camera), f"--camera {arg}")


def _image_size(paths: Sequence[Path]) -> tuple[int, int]:
    """The images' (width, height) in pixels from their headers, each within the pixel limit
    (:func:`handeye.limits.check_image_pixels`); the first and last image are read (and so
    refused) when their header does not say; images of two sizes are refused."""
    from handeye.errors import DatasetError, listing
    from handeye.io.image_header import image_size
    from handeye.limits import check_image_pixels

    sizes: dict[tuple[int, int], Path] = {}
    for k, p in enumerate(paths):
        size = image_size(p)
        if size is None and k in (0, len(paths) - 1):
            from handeye.vision import read_image

            h, w = read_image(p).shape[:2]
            size = (int(w), int(h))
        if size is not None:
            check_image_pixels(str(p), *size)
            sizes.setdefault(size, p)
    if len(sizes) > 1:
        shown = listing(f"{w} x {h} ({p.name})" for (w, h), p in sizes.items())
        raise DatasetError(f"{paths[0].parent}: images differ in size: {shown}")
    return next(iter(sizes))


def _check_camera_size(
    camera: dict[str, Any] | None, size: tuple[int, int], arg: str | None, image: Path
) -> None:
    """Refuse a camera calibrated at another resolution than the images' ``size`` (width,
    height, pixels): its stated image size differs, or its principal point lies outside."""
    from handeye.errors import DatasetError

    if camera is None:
        return
    w, h = size
    advice = "give the camera file of this resolution, or --camera estimate"
    stated = camera["image_size"]
    if stated is not None and tuple(stated) != (w, h):
        raise DatasetError(
            f"--camera {arg}: calibrated for {stated[0]} x {stated[1]} images, but the images "
            f"are {w} x {h} ({image.name}): {advice}"
        )
    cx, cy = float(camera["K"][0, 2]), float(camera["K"][1, 2])
    if not (0 <= cx <= w and 0 <= cy <= h):
        raise DatasetError(
            f"--camera {arg}: principal point ({cx:.1f}, {cy:.1f}) px lies outside the {w} x "
            f"{h} images ({image.name}): {advice}"
        )


def _listing(names: Sequence[str]) -> str:
    """At most :data:`LISTED` names, then the count: ``a, b, c, d, ... (15 in all)``."""
    shown = ", ".join(names[:LISTED])
    return shown if len(names) <= LISTED else f"{shown}, ... ({len(names)} in all)"


def _pair_listing(found: _Found) -> str:
    """The pairs, ``image + pose file``: the first ones, the last and the count."""
    if found.pairing.rule == "table rows":
        ims = [i.name for i in found.pairing.images]
        return f"{_listing(ims)} with the rows of {found.pose_dir.name}"
    pairs = [f"{i.name} + {p.name}" for i, p in found.pairing.pairs]
    if len(pairs) <= LISTED + 1:
        return ", ".join(pairs)
    return f"{', '.join(pairs[:LISTED])}, ..., {pairs[-1]} ({len(pairs)} pairs)"


def _left_out(found: _Found) -> list[str]:
    """What was left out and why, one line each (bounded)."""
    p = found.pairing
    lines = []
    if found.excluded:
        lines.append(f"left out by --exclude: {_listing([f.name for f in found.excluded])}")
    if p.unpaired_images:
        names = _listing([f.name for f in p.unpaired_images])
        lines.append(f"images without a pose file, left out: {names}")
    if p.unpaired_poses:
        names = _listing([f.name for f in p.unpaired_poses])
        lines.append(f"pose files without an image, left out: {names}")
    return lines


def _camera_note(found: _Found) -> str | None:
    """The camera's assumption, for the data set's notes; None for a camera of stated size."""
    w, h = found.size
    if found.camera is None:
        how = "--camera estimate" if found.camera_arg else "no --camera given"
        return (
            f"camera: none ({how}): handeye calibrate estimates the intrinsics from the "
            f"{w} x {h} images"
        )
    if found.camera["image_size"] is None:
        return f"camera: {found.camera_arg} states no image size; the images are {w} x {h}"
    return None


def _config(found: _Found, target: dict, setup: str) -> dict[str, Any]:
    """The ``dataset.yaml`` mapping, its notes stating every pairing, file left out and guess."""
    from handeye.io.native import FORMAT_NAME, FORMAT_VERSION
    from handeye.io.pose_folder import PAIRING_RULES
    from handeye.io.poses import PRESETS

    cam = found.camera
    camera_note = _camera_note(found)
    source = found.camera_arg if cam is not None else "no camera file"
    notes = [
        f"made by handeye dataset init from {found.pose_dir} and {source}",
        f"pairing of images and pose files: {PAIRING_RULES[found.pairing.rule]}: "
        f"{_pair_listing(found)}",
        *_left_out(found),
        *([f"pose table read in convention {found.convention}"] if found.convention else []),
        *([camera_note] if camera_note else []),
    ]
    folder, image_dir = found.folder, found.image_dir
    return {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": folder.resolve().name,
        "setup": setup,
        "robot_poses": {"file": "poses.csv", "convention": PRESETS["native"].to_dict()},
        "images": str(image_dir.relative_to(folder)) if image_dir != folder else ".",
        "camera": None
        if cam is None
        else {
            "K": cam["K"].tolist(),
            "dist": cam["dist"].tolist(),
            "image_size": None if cam["image_size"] is None else list(cam["image_size"]),
        },
        "target": target,
        "notes": notes,
    }


def _write(found: _Found, cfg: dict[str, Any], force: bool) -> Path:
    """Write ``poses.csv`` and ``dataset.yaml`` all at once, once they read back as a data set
    from the staged files beside them; on any error neither is written and nothing is left
    behind (:class:`~handeye.io.output_folder.OutputFiles`)."""
    import yaml

    from handeye.errors import DatasetError
    from handeye.io.native import load_native
    from handeye.io.output_folder import OutputFiles
    from handeye.io.poses import PRESETS, write_pose_table

    folder = found.folder
    names = [i.name for i in found.pairing.images]
    # dataset.yaml last: a reader finds a data set only once the table it names is in place.
    files = OutputFiles([(folder / n, None) for n in WRITTEN[::-1]], overwrite=force)
    try:
        with files as (poses, yaml_tmp):
            write_pose_table(poses, found.T_base_flange, PRESETS["native"], names, "image")
            trial = {**cfg, "robot_poses": {**cfg["robot_poses"], "file": poses.name}}
            yaml_tmp.write_text(yaml.safe_dump(trial, sort_keys=False), encoding="utf-8")
            try:
                load_native(yaml_tmp)  # what is written reads back
            except DatasetError as exc:  # named by the files it would be, not the staged ones
                message = str(exc).replace(str(yaml_tmp), str(folder / "dataset.yaml"))
                message = message.replace(str(poses), str(folder / "poses.csv"))
                raise DatasetError(f"{message} (as it would be written; nothing was)") from None
            yaml_tmp.write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    except OSError as exc:
        raise DatasetError(f"{folder}: cannot write the data set ({exc.strerror})") from None
    return folder / "dataset.yaml"


def _print(found: _Found, out: Path, target: dict, args: argparse.Namespace) -> None:
    """What was inferred: views, pairing rule and pairs, files left out, poses, camera, target."""
    from handeye.io.pose_folder import PAIRING_RULES

    p = found.pairing
    ims = p.images
    print(f"{out}: {len(ims)} views ({ims[0].name} .. {ims[-1].name}) in {found.image_dir}")
    print(f"  pairing: {PAIRING_RULES[p.rule]}")
    print(f"  pairs: {_pair_listing(found)}")
    for line in _left_out(found):
        print(f"  {line}")
    if found.convention is not None:
        what = f"{len(p.pairs)} rows of {found.pose_dir} in convention {found.convention}"
    else:
        suffixes = ", ".join(sorted({f.suffix for f in p.pose_files}))
        what = f"{len(p.pairs)} files from {found.pose_dir} ({suffixes}), unit {args.unit or 'm'}"
    print(f"  poses: {what}, read as T_base_flange ({args.setup}; direction checked by calibrate)")
    w, h = found.size
    cam = found.camera
    if cam is None:
        print(f"  {_camera_note(found)}")
    else:
        size = (
            f"not given (the images are {w} x {h})"
            if cam["image_size"] is None
            else f"{w} x {h}, the images'"
        )
        print(
            f"  camera: {args.camera}: fx {cam['K'][0, 0]:.1f} fy {cam['K'][1, 1]:.1f} px, "
            f"{len(cam['dist'])} distortion coefficients, image size {size}"
        )
    print(f"  target: {target}")


def _natural_key(p: Path) -> tuple:
    """Sort 2.png before 10.png."""
    import re

    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name))


def _target(text: str) -> dict:
    """The target mapping from inline YAML or a YAML file, checked."""
    from handeye.errors import DatasetError
    from handeye.io._common import yaml_argument
    from handeye.vision import target_from_dict

    d = yaml_argument(text, "--target")
    if not isinstance(d, dict):
        raise DatasetError(
            f"--target: expected a mapping such as '{{type: chessboard, ...}}', got {d!r}"
        )
    try:
        target_from_dict(dict(d))
    except ValueError as exc:
        raise DatasetError(f"--target: {exc}") from None
    return d
