"""Reader of ROS-Industrial ``industrial_calibration`` example data (``cal_data.yaml``).

Layout: ``cal_data.yaml`` lists ``{pose: poses/N.yaml, image: images/N.png}`` pairs and holds the
target finder settings, the intrinsics ``fx, fy, cx, cy`` and initial guesses. Each pose file has
``x, y, z`` (metres) and ``qx, qy, qz, qw`` (Hamilton, any key order): the pose of the robot's
flange (the camera mount, or the target mount when ``static_camera: true``) in the robot base.

Frame translation: the pose files are ``T_base_flange`` unchanged. ``static_camera: false`` is
eye-in-hand, ``true`` eye-to-hand. The initial guesses ``camera_mount_to_camera_guess`` and
``target_mount_to_target_guess`` (pose of the camera / target in its mount) become, in
``Dataset.extra["initial_guess"]``, ``T_flange_cam`` and ``T_base_target`` for eye-in-hand, and
``T_base_cam`` and ``T_flange_target`` for eye-to-hand.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from handeye.errors import DatasetError
from handeye.io._common import (
    check_image_file,
    contained_path,
    image_size_of,
    load_yaml,
    number,
    pose_from_xyz_quat_xyzw,
)
from handeye.io.dataset import Dataset
from handeye.setup import Setup

__all__ = ["ARUCO_DICTIONARIES", "load_ros_industrial"]

_DIST_KEYS = ("k1", "k2", "p1", "p2", "k3")

#: OpenCV's predefined ArUco dictionaries by their enum value (``cv2.aruco.DICT_*``).
ARUCO_DICTIONARIES: dict[int, str] = {
    **{
        4 * i + j: f"DICT_{s}X{s}_{n}"
        for i, s in enumerate((4, 5, 6, 7))
        for j, n in enumerate((50, 100, 250, 1000))
    },
    16: "DICT_ARUCO_ORIGINAL",
    17: "DICT_APRILTAG_16h5",
    18: "DICT_APRILTAG_25h9",
    19: "DICT_APRILTAG_36h10",
    20: "DICT_APRILTAG_36h11",
    21: "DICT_ARUCO_MIP_36h12",
}


def _target(finder: Any, where: str) -> tuple[dict[str, Any] | None, str | None]:
    """Our target description from a ``target_finder`` block, or (None, note)."""
    if not isinstance(finder, dict) or "type" not in finder:
        return None, "no target_finder block with a type: target left undescribed"
    kind = finder["type"]

    def need(key: str) -> Any:
        if key not in finder:
            raise DatasetError(f"{where}: target_finder ({kind}) lacks {key!r}")
        return finder[key]

    def dictionary() -> str:
        d = need("dictionary")
        if isinstance(d, str):
            return d
        code = int(number(d, f"{where}: target_finder: dictionary"))
        if code not in ARUCO_DICTIONARIES:
            raise DatasetError(f"{where}: target_finder: unknown ArUco dictionary {code}")
        return ARUCO_DICTIONARIES[code]

    if kind == "ModifiedCircleGridTargetFinder":
        return {
            "type": "circle_grid",
            "rows": int(number(need("rows"), f"{where}: target_finder: rows")),
            "cols": int(number(need("cols"), f"{where}: target_finder: cols")),
            "pitch_m": number(need("spacing"), f"{where}: target_finder: spacing"),
            "asymmetric": False,
            "origin_marker": True,
        }, None
    if kind == "CharucoGridTargetFinder":
        return {
            "type": "charuco",
            "squares_x": int(number(need("cols"), f"{where}: target_finder: cols")),
            "squares_y": int(number(need("rows"), f"{where}: target_finder: rows")),
            "square_m": number(need("chessboard_dim"), f"{where}: target_finder: chessboard_dim"),
            "marker_m": number(
                need("aruco_marker_dim"), f"{where}: target_finder: aruco_marker_dim"
            ),
            "dictionary": dictionary(),
        }, None
    if kind == "ArucoGridTargetFinder":
        return {
            "type": "aruco",
            "rows": int(number(need("rows"), f"{where}: target_finder: rows")),
            "cols": int(number(need("cols"), f"{where}: target_finder: cols")),
            "marker_m": number(
                need("aruco_marker_dim"), f"{where}: target_finder: aruco_marker_dim"
            ),
            "gap_m": number(need("marker_gap"), f"{where}: target_finder: marker_gap"),
            "dictionary": dictionary(),
        }, None
    return None, f"target_finder type {kind!r} is not translated: target left undescribed"


def load_ros_industrial(path: str | Path, allow_outside_paths: bool = False) -> Dataset:
    """Load an ``industrial_calibration`` data set (``cal_data.yaml`` + poses/ + images/).

    Parameters
    ----------
    path : str or Path
        The folder holding ``cal_data.yaml``, or that file itself (any name).
    allow_outside_paths : bool
        Accept ``pose`` and ``image`` entries that resolve (symlinks followed) outside the folder
        of ``cal_data.yaml``; refused by default.

    Returns
    -------
    Dataset
        ``T_base_flange`` from the pose files (metres), ``T_cam_target`` None, one image per view
        (``view_names`` are the image file names, in the order of the ``data`` list), the camera
        from ``intrinsics`` (no distortion in the file: ``dist`` zeros, stated in ``notes``) with
        the image size read from the PNG headers, the target from ``target_finder``, and
        ``extra["initial_guess"]`` (see the module docstring).

    Raises
    ------
    DatasetError
        Missing file (the YAML, a pose or an image), invalid YAML, a malformed ``data`` entry, a
        pose with a missing, non-numeric or non-finite value or a non-unit quaternion, missing
        intrinsics.
    """
    path = Path(path)
    yaml_path = path / "cal_data.yaml" if path.is_dir() else path
    root = yaml_path.parent
    cfg = load_yaml(yaml_path)
    if not isinstance(cfg, dict):
        raise DatasetError(f"{yaml_path}: expected a mapping at the top level")
    poses, images = _read_views(cfg, yaml_path, allow_outside_paths)
    notes: list[str] = []
    camera = _camera(cfg, yaml_path, images, notes)
    setup = _setup(cfg, yaml_path)
    target, target_note = _target(cfg.get("target_finder"), str(yaml_path))
    if target_note:
        notes.append(target_note)
    guess = _initial_guess(cfg, yaml_path, setup)
    return Dataset(
        name=root.name,
        setup=setup,
        T_base_flange=np.stack(poses),
        T_cam_target=None,
        image_paths=images,
        view_names=[p.name for p in images],
        camera=camera,
        target=target,
        source=yaml_path,
        notes=notes,
        extra={"initial_guess": guess},
    )


def _read_views(
    cfg: dict[str, Any], yaml_path: Path, allow_outside: bool
) -> tuple[list[np.ndarray], list[Path]]:
    """Per entry of the ``data`` list: its ``T_base_flange`` (metres, from the pose file) and
    its image file, both checked to exist."""
    root = yaml_path.parent
    entries = cfg.get("data")
    if not isinstance(entries, list) or not entries:
        raise DatasetError(f"{yaml_path}: expected a non-empty list under 'data'")
    poses, images = [], []
    for i, entry in enumerate(entries):
        where = f"{yaml_path}: data[{i}]"
        if not isinstance(entry, dict) or "pose" not in entry or "image" not in entry:
            raise DatasetError(
                f"{where}: expected a mapping with 'pose' and 'image', got {entry!r}"
            )
        pose_file = contained_path(root, entry["pose"], f"{where}: pose", allow_outside)
        image_file = contained_path(root, entry["image"], f"{where}: image", allow_outside)
        check_image_file(image_file, where)
        pose_yaml = load_yaml(pose_file)
        poses.append(pose_from_xyz_quat_xyzw(pose_yaml, str(pose_file)))
        images.append(image_file)
    return poses, images


def _camera(
    cfg: dict[str, Any], yaml_path: Path, images: list[Path], notes: list[str]
) -> dict[str, Any]:
    """The camera from ``intrinsics`` (K pixels; dist zeros if none is given) and the images'
    size; what was assumed is appended to ``notes``."""
    intr = cfg.get("intrinsics")
    if not isinstance(intr, dict):
        raise DatasetError(f"{yaml_path}: missing 'intrinsics' (fx, fy, cx, cy)")
    missing = [k for k in ("fx", "fy", "cx", "cy") if k not in intr]
    if missing:
        raise DatasetError(f"{yaml_path}: intrinsics: missing {', '.join(missing)}")
    fx, fy, cx, cy = (
        number(intr[k], f"{yaml_path}: intrinsics: {k}") for k in ("fx", "fy", "cx", "cy")
    )
    if any(k in intr for k in _DIST_KEYS):
        dist = np.array(
            [number(intr.get(k, 0.0), f"{yaml_path}: intrinsics: {k}") for k in _DIST_KEYS]
        )
    else:
        dist = np.zeros(5)
        notes.append("no distortion coefficients in cal_data.yaml: dist set to zeros")
    size, size_note = image_size_of(images, str(yaml_path))
    if size_note:
        notes.append(size_note)
    return {
        "K": np.array([[fx, 0.0, cx], [0.0, fy, cy], [0.0, 0.0, 1.0]]),
        "dist": dist,
        "image_size": size,
    }


def _setup(cfg: dict[str, Any], yaml_path: Path) -> Setup:
    """Eye-to-hand for ``static_camera: true``, else eye-in-hand; refuses a non-boolean."""
    static = cfg.get("static_camera", False)
    if not isinstance(static, bool):
        raise DatasetError(f"{yaml_path}: static_camera must be true or false, got {static!r}")
    return Setup.EYE_TO_HAND if static else Setup.EYE_IN_HAND


def _initial_guess(cfg: dict[str, Any], yaml_path: Path, setup: Setup) -> dict[str, np.ndarray]:
    """The mount-to-camera and mount-to-target guesses under our names of ``setup``'s
    unknowns (``T_flange_cam``, ``T_base_target`` eye-in-hand; metres)."""
    guess = {}
    for key, name in zip(
        ("camera_mount_to_camera_guess", "target_mount_to_target_guess"), setup.frames, strict=True
    ):
        if key in cfg:
            guess[name] = pose_from_xyz_quat_xyzw(cfg[key], f"{yaml_path}: {key}")
    return guess
