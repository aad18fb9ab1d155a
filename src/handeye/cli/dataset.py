"""``handeye dataset init``: write a native ``dataset.yaml`` for a folder of images and poses.

    handeye dataset init FOLDER --poses POSES --camera CAMERA --target TARGET

POSES is a folder of per-view 4 x 4 matrices named like the images (``0.txt`` / ``0.csv`` /
``0.npy`` for ``0.png``; ``--unit mm`` for millimetres). CAMERA is a ROS ``camera_info.yaml``,
an OpenCV ``FileStorage`` YAML / XML or a Kalibr camchain YAML. TARGET is a YAML mapping, inline
(``'{type: chessboard, rows: 9, cols: 11, square_m: 0.0202}'``) or a file. The images are the
PNG / JPEG files of ``FOLDER/images`` (or of FOLDER itself). Writes ``FOLDER/dataset.yaml`` and
``FOLDER/poses.csv`` (native convention) and prints what it inferred. Whether the matrices are
``T_base_flange`` or its inverse is checked by ``handeye calibrate``'s setup check.
"""

from __future__ import annotations

import argparse
from pathlib import Path

IMAGE_SUFFIXES = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "dataset",
        help="make a native data set (dataset.yaml) from a folder of images and poses",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    actions = p.add_subparsers(dest="action", metavar="ACTION", required=True)
    init = actions.add_parser("init", help="write FOLDER/dataset.yaml", description=__doc__)
    init.add_argument("folder", type=Path, help="folder of the data set (images in images/)")
    init.add_argument("--poses", type=Path, required=True, help="folder of 4 x 4 pose files")
    init.add_argument("--camera", type=Path, required=True, help="ROS / OpenCV / Kalibr file")
    init.add_argument("--target", required=True, help="target mapping (inline YAML or a file)")
    init.add_argument("--setup", choices=("eye_in_hand", "eye_to_hand"), default="eye_in_hand")
    init.add_argument("--unit", choices=("m", "mm"), default="m", help="pose translation unit")
    init.add_argument("--kalibr-camera", default=None, help="camera of a Kalibr chain (cam0)")
    init.add_argument("--force", action="store_true", help="replace an existing dataset.yaml")
    return p


def run(args: argparse.Namespace) -> int:
    """Write the data set; print what was inferred."""
    import yaml

    from handeye.errors import DatasetError
    from handeye.io.camera_files import read_camera_file
    from handeye.io.native import FORMAT_NAME, FORMAT_VERSION, load_native
    from handeye.io.pose_folder import read_pose_folder
    from handeye.io.poses import PRESETS, write_pose_table

    target = _target(args.target)
    folder = Path(args.folder)
    out = folder / "dataset.yaml"
    if out.exists() and not args.force:
        raise DatasetError(f"{out}: already exists (pass --force to replace it)")
    image_dir = folder / "images" if (folder / "images").is_dir() else folder
    images = sorted(
        (f for f in image_dir.iterdir() if f.suffix.lower() in IMAGE_SUFFIXES),
        key=_natural_key,
    )
    if not images:
        raise DatasetError(f"{image_dir}: no images ({', '.join(IMAGE_SUFFIXES)})")
    T, pose_files = read_pose_folder(args.poses, [f.name for f in images], args.unit)
    camera = read_camera_file(args.camera, args.kalibr_camera)
    write_pose_table(folder / "poses.csv", T, PRESETS["native"], [f.name for f in images], "image")
    cfg = {
        "format": FORMAT_NAME,
        "version": FORMAT_VERSION,
        "name": folder.resolve().name,
        "setup": args.setup,
        "robot_poses": {"file": "poses.csv", "convention": PRESETS["native"].to_dict()},
        "images": str(image_dir.relative_to(folder)) if image_dir != folder else ".",
        "camera": {
            "K": camera["K"].tolist(),
            "dist": camera["dist"].tolist(),
            "image_size": None if camera["image_size"] is None else list(camera["image_size"]),
        },
        "target": target,
        "notes": [f"made by handeye dataset init from {args.poses} and {args.camera}"],
    }
    out.write_text(yaml.safe_dump(cfg, sort_keys=False), encoding="utf-8")
    load_native(out)  # what was written reads back
    size = camera["image_size"]
    print(f"{out}: {len(images)} views ({images[0].name} .. {images[-1].name}) in {image_dir}")
    print(
        f"  poses: {len(pose_files)} files from {args.poses} ({pose_files[0].suffix}), unit "
        f"{args.unit}, read as T_base_flange ({args.setup}; direction checked by calibrate)"
    )
    print(
        f"  camera: {args.camera}: fx {camera['K'][0, 0]:.1f} fy {camera['K'][1, 1]:.1f} px, "
        f"{len(camera['dist'])} distortion coefficients, image size "
        f"{'not given' if size is None else f'{size[0]} x {size[1]}'}"
    )
    print(f"  target: {target}")
    return 0


def _natural_key(p: Path) -> tuple:
    """Sort 2.png before 10.png."""
    import re

    return tuple(int(t) if t.isdigit() else t for t in re.split(r"(\d+)", p.name))


def _target(text: str) -> dict:
    """The target mapping from inline YAML or a YAML file, checked."""
    import yaml

    from handeye.errors import DatasetError
    from handeye.vision import target_from_dict

    p = Path(text)
    src = p.read_text(encoding="utf-8") if p.is_file() else text
    try:
        d = yaml.safe_load(src)
    except yaml.YAMLError as exc:
        raise DatasetError(f"--target: invalid YAML ({exc})") from None
    if not isinstance(d, dict):
        raise DatasetError(
            f"--target: expected a mapping such as '{{type: chessboard, ...}}', got {d!r}"
        )
    try:
        target_from_dict(dict(d))
    except ValueError as exc:
        raise DatasetError(f"--target: {exc}") from None
    return d
