"""``load_dataset``: read a data set in any supported format, detected from its files."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path
from typing import Any

from handeye.errors import DatasetError, InvalidArgumentError, listing
from handeye.io._common import load_yaml
from handeye.io.bag import is_bag, load_bag
from handeye.io.capture_tools import (
    CAPTURE_TOOL_FORMATS,
    capture_tool_format,
    load_camodocal_pairs,
    load_easy_handeye2_samples,
    load_easy_handeye_samples,
    load_moveit_samples,
)
from handeye.io.dataset import Dataset
from handeye.io.ethz import load_ethz
from handeye.io.fishros import is_fishros_csv, load_fishros
from handeye.io.native import load_native
from handeye.io.poses import _is_number, _split
from handeye.io.ros_industrial import load_ros_industrial

__all__ = ["detect_format", "load_dataset"]

_EXPECTED = (
    "expected one of: a native data set (dataset.yaml), a ROS-Industrial data set "
    "(cal_data.yaml with poses/ and images/), an ETH pose-stream pair (two CSVs of "
    "t,x,y,z,qx,qy,qz,qw, the camera one named *_target_*.csv), one fishros CSV (hand/eye "
    "lines), a ROS bag (.bag, .db3, .mcap or a ROS 2 bag folder) or a capture tool's sample file "
    "(easy_handeye SampleList YAML, easy_handeye2 *.samples, MoveIt Calibration samples YAML or "
    "pose_samples.json, handeye_calib_camodocal TransformPairsInput.yml)"
)


def _is_stream_csv(path: Path) -> bool:
    """True if the first data line has 8 numeric fields (t, x, y, z, qx, qy, qz, qw)."""
    try:
        with path.open(encoding="utf-8-sig") as fh:
            for raw in fh:
                line = raw.strip()
                if line and not line.startswith("#"):
                    fields = _split(line)
                    return len(fields) == 8 and all(_is_number(f) for f in fields)
    except (OSError, UnicodeDecodeError):
        return False
    return False


def _is_ros_industrial_yaml(path: Path) -> bool:
    try:
        cfg = load_yaml(path)
    except DatasetError:
        return False
    data = cfg.get("data") if isinstance(cfg, dict) else None
    return (
        isinstance(data, list) and bool(data) and isinstance(data[0], dict) and "pose" in data[0]
    )


def detect_format(path: str | Path) -> str:
    """Name the format of a data set on disk.

    Parameters
    ----------
    path : str or Path
        A data-set folder, or its main file (``dataset.yaml``, ``cal_data.yaml``, a fishros CSV,
        a capture tool's sample file).

    Returns
    -------
    str
        ``"native"``, ``"ros_industrial"``, ``"ethz"``, ``"fishros"``, ``"rosbag"``, or one of
        :data:`~handeye.io.capture_tools.CAPTURE_TOOL_FORMATS` (``"easy_handeye"``,
        ``"easy_handeye2"``, ``"moveit_calibration"``, ``"camodocal"``).

    Raises
    ------
    DatasetError
        If ``path`` does not exist or holds no recognisable data set; the message lists what was
        found and what is expected.
    """
    path = Path(path)
    if not path.exists():
        raise DatasetError(f"{path}: no such file or folder")
    if is_bag(path):
        return "rosbag"
    if path.is_file():
        return _file_format(path)
    return _folder_format(path)


#: A data set given as its main file, tried in this order before the capture tools' sample
#: files: (format, test of the file).
_FILE_TESTS: tuple[tuple[str, Callable[[Path], bool]], ...] = (
    ("native", lambda p: p.name == "dataset.yaml"),
    ("ros_industrial", lambda p: p.suffix in (".yaml", ".yml") and _is_ros_industrial_yaml(p)),
    ("fishros", lambda p: p.suffix == ".csv" and is_fishros_csv(p)),
)

#: A data set given as its folder, recognised by its main file: (format, file name).
_FOLDER_FILES = (("native", "dataset.yaml"), ("ros_industrial", "cal_data.yaml"))


def _file_format(path: Path) -> str:
    """The format of a data set given as one file (not a bag), or a DatasetError."""
    for kind, test in _FILE_TESTS:
        if test(path):
            return kind
    tool = capture_tool_format(path)
    if tool is not None:
        return tool
    if path.suffix == ".csv" and _is_stream_csv(path):
        raise DatasetError(
            f"{path}: a time-stamped pose stream (ETH format) needs its pair: pass the folder "
            "holding both streams, or call load_ethz(robot_csv, camera_csv)"
        )
    raise DatasetError(f"{path}: not a recognised data-set file; {_EXPECTED}")


def _folder_format(path: Path) -> str:
    """The format of a data set given as its folder (not a bag), or a DatasetError listing
    what the folder holds."""
    for kind, name in _FOLDER_FILES:
        if (path / name).is_file():
            return kind
    csvs = sorted(path.glob("*.csv"))
    fishros = [p for p in csvs if is_fishros_csv(p)]
    streams = [p for p in csvs if _is_stream_csv(p)]
    if len(streams) == 2 and not fishros:
        return "ethz"
    if len(fishros) == 1 and not streams:
        return "fishros"
    raise DatasetError(_unrecognised_folder(path, fishros, streams))


def _unrecognised_folder(path: Path, fishros: list[Path], streams: list[Path]) -> str:
    """The message for a folder without a data set: its first 20 entries and, for CSV files
    that nearly make one, what is wrong with them."""
    entries = sorted(p.name + ("/" if p.is_dir() else "") for p in path.iterdir())
    found = listing(entries, 20) or "nothing"
    detail = ""
    if len(fishros) > 1:
        detail = (
            f" ({len(fishros)} fishros CSV files: {listing(p.name for p in fishros)}; pass one "
            "file)"
        )
    elif streams:
        detail = f" ({len(streams)} pose-stream CSV file(s), an ETH pair needs exactly 2)"
    return f"{path}: no data set recognised{detail}; found: {found}; {_EXPECTED}"


def load_dataset(path: str | Path, allow_outside_paths: bool = False, **options: Any) -> Dataset:
    """Load a data set, detecting its format (see :func:`detect_format`).

    Parameters
    ----------
    path : str or Path
        A data-set folder or its main file.
    allow_outside_paths : bool
        Native and ROS-Industrial data sets: accept files named in the data set that resolve
        (symlinks followed) outside its folder; refused by default.
    **options
        Passed to the format's reader (e.g. ``every=``, ``time_offset_s=`` for ETH streams;
        the topics, frames and ``image_dir=`` of :func:`~handeye.io.bag.load_bag` for bags;
        ``setup=`` for the capture tools' sample files, which may not store it).

    Returns
    -------
    Dataset

    Raises
    ------
    DatasetError
        From :func:`detect_format` or from the reader.
    InvalidArgumentError
        ``setup=`` for a format that stores its setup itself (neither a bag nor a sample file).

    Examples
    --------
    An eye-in-hand capture of five views (poses in metres), written in the native format by
    :func:`~handeye.io.save_native` to a temporary folder, read back and calibrated:

    >>> import numpy as np
    >>> import handeye
    >>> from handeye.geometry import invert, make_transform, matrix_from_rotvec
    >>> rotvecs = [[0, 0, 0], [0.4, 0, 0], [0, 0.5, 0.1], [-0.3, 0.2, 0.6], [0.2, -0.4, -0.3]]
    >>> t = [[0.5, 0.1, 0.4], [0.4, 0.2, 0.5], [0.6, -0.1, 0.4], [0.4, 0, 0.6], [0.5, 0.2, 0.3]]
    >>> T_base_flange = make_transform(matrix_from_rotvec(rotvecs), t)  # 5 views, metres
    >>> T_flange_cam = make_transform(matrix_from_rotvec([0.1, -0.2, 0.3]), [0.05, -0.02, 0.1])
    >>> T_base_target = make_transform(matrix_from_rotvec([0, 0.2, 1.0]), [0.8, 0.1, -0.05])
    >>> T_cam_target = invert(T_flange_cam) @ invert(T_base_flange) @ T_base_target
    >>> import shutil, tempfile
    >>> from pathlib import Path
    >>> from handeye.io import Dataset, load_dataset, save_native
    >>> folder = Path(tempfile.mkdtemp())
    >>> capture = Dataset(
    ...     name="capture", setup="eye_in_hand", T_base_flange=T_base_flange,
    ...     T_cam_target=T_cam_target, image_paths=None, view_names=["a", "b", "c", "d", "e"],
    ...     camera=None, target=None, source=folder,
    ... )
    >>> yaml_path = save_native(capture, folder / "capture")
    >>> sorted(p.name for p in (folder / "capture").iterdir())
    ['cam_target.csv', 'dataset.yaml', 'poses.csv']
    >>> data = load_dataset(folder / "capture")
    >>> print(data.setup, len(data.view_names), data.view_names[0])
    eye_in_hand 5 a
    >>> res = handeye.calibrate(data.T_base_flange, data.T_cam_target, data.setup)
    >>> np.allclose(res.T_flange_cam, T_flange_cam)
    True
    >>> shutil.rmtree(folder)
    """
    kind = detect_format(path)
    path = Path(path)
    if kind == "fishros" and path.is_dir():
        path = next(p for p in sorted(path.glob("*.csv")) if is_fishros_csv(p))
    readers: dict[str, Callable[..., Dataset]] = {
        "native": load_native,
        "ros_industrial": load_ros_industrial,
        "ethz": load_ethz,
        "fishros": load_fishros,
        "rosbag": load_bag,
        "easy_handeye": load_easy_handeye_samples,
        "easy_handeye2": load_easy_handeye2_samples,
        "moveit_calibration": load_moveit_samples,
        "camodocal": load_camodocal_pairs,
    }
    if options.get("setup") is None:
        options.pop("setup", None)
    elif kind not in ("rosbag", *CAPTURE_TOOL_FORMATS):
        raise InvalidArgumentError(
            f"setup applies to ROS bags and the capture tools' sample files only; {path} is a "
            f"{kind} data set, whose setup is in its own files"
        )
    if kind in ("native", "ros_industrial"):
        options["allow_outside_paths"] = allow_outside_paths
    return readers[kind](path, **options)
