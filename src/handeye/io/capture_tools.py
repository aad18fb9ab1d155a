"""Readers of the sample files that ROS hand-eye capture tools save: easy_handeye (ROS 1),
easy_handeye2 (ROS 2), MoveIt Calibration and handeye_calib_camodocal.

Each sample pairs a robot transform and a tracking transform that the tool looked up in tf.
``tf2`` ``lookup_transform(a, b)`` returns frame b's pose in frame a, our ``T_a_b``. A
``geometry_msgs/Transform`` is ``translation: {x, y, z}`` (metres) and ``rotation: {x, y, z, w}``
(Hamilton quaternion, scalar last; a norm within 1e-3 of 1 is normalised). The tool's robot
base and effector frames are read as our ``base`` and ``flange`` (an effector frame chosen at a
tool centre point makes the unknown that frame's pose: the reader cannot tell), its tracking
base and marker frames as ``cam`` and ``target``.

easy_handeye (ROS 1)
    easy_handeye keeps its samples in memory; the ``get_sample_list`` service returns them as
    an ``easy_handeye_msgs/SampleList`` (``rosservice call /<namespace>/get_sample_list >
    FILE.yaml`` saves them, nested under ``samples:``; the bare message is read too):
    ``hand_world_samples`` and ``camera_marker_samples``, two lists of ``Transform`` of equal
    length. ``camera_marker_samples[i]`` = ``lookup_transform(tracking_base_frame,
    tracking_marker_frame)`` = ``T_cam_target``. ``hand_world_samples[i]`` =
    ``lookup_transform(robot_base_frame, robot_effector_frame)`` = ``T_base_flange`` when
    eye-on-hand, but ``lookup_transform(robot_effector_frame, robot_base_frame)`` =
    ``T_flange_base`` when eye-on-base: the reader inverts it then. The list does not store the
    setup: it must be given.
easy_handeye2 (ROS 2)
    ``save_samples`` writes ``~/.ros2/easy_handeye2/samples/<name>.samples``, an
    ``easy_handeye2_msgs/SampleList`` as YAML: ``parameters`` (``name``, ``calibration_type``
    ``eye_in_hand`` or ``eye_on_base``, the four frame names, ...) and ``samples``, a list of
    ``{robot: Transform, tracking: Transform}``. ``tracking`` = ``T_cam_target``; ``robot`` =
    ``T_base_flange`` (eye-in-hand) or ``T_flange_base`` (eye-on-base, inverted by the reader),
    looked up as in easy_handeye. The setup comes from ``parameters.calibration_type``; the
    tool saves the message with empty parameters, so when it is empty the setup comes from
    ``../calibrations/<name>.calib`` (the calibration easy_handeye2 saves beside, whose
    ``parameters`` it fills), or must be given.
MoveIt Calibration
    "Save samples" writes a YAML list of ``{effector_wrt_world: [16 numbers], object_wrt_sensor:
    [16 numbers]}``, each a 4 x 4 matrix in row-major order: ``effector_wrt_world`` =
    ``lookupTransform(base, eef)`` = ``T_base_flange`` for both sensor mounts, and
    ``object_wrt_sensor`` = ``lookupTransform(sensor, object)`` = ``T_cam_target``. The file
    does not store the sensor mount: the setup must be given. The solver's own test file
    (``handeye_calibration_solver/test/pose_samples.json``) holds the same two transforms as a
    JSON list of pairs ``[effector_wrt_world, object_wrt_sensor]``, each a nested 4 x 4 list
    (its ``handeye_solver_test.cpp`` reads ``root[i][0]`` and ``root[i][1]`` that way); it is
    read too.
handeye_calib_camodocal
    Its node writes ``TransformPairsInput.yml`` with OpenCV's ``FileStorage`` (``%YAML:1.0``,
    or ``%YAML 1.2`` from OpenCV 4):
    ``frameCount`` and, for each pair ``i`` from 0, ``T1_i`` and ``T2_i``, 4 x 4
    ``!!opencv-matrix`` nodes. ``T1_i`` = tf ``lookupTransform(baseTF, EETF)`` =
    ``T_base_flange``; ``T2_i`` = ``lookupTransform(cameraTF, ARTagTF)`` = ``T_cam_target``
    (its ``handeye_calibration.cpp``, ``addFrame``). The file does not store the setup: it must
    be given (the tool's own example, a marker on the arm tip, is eye-to-hand, and its result
    ``ArmTipToMarkerTagTransform`` is our ``T_flange_target``).

View names are ``sample01``, ``sample02``, ... in file order (the tools number samples from 1).
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any

import numpy as np

from handeye.errors import DatasetError, InvalidPoseError, listing
from handeye.geometry.se3 import invert, make_transform
from handeye.geometry.so3 import matrix_from_quat_wxyz
from handeye.io._common import load_yaml, number
from handeye.io.camera_files import read_opencv_yaml
from handeye.io.dataset import Dataset
from handeye.io.poses import QUAT_NORM_TOL, check_pose_stack
from handeye.setup import Setup

__all__ = [
    "CAPTURE_TOOL_FORMATS",
    "capture_tool_format",
    "load_easy_handeye2_samples",
    "load_camodocal_pairs",
    "load_easy_handeye_samples",
    "load_moveit_samples",
]

#: The format names :func:`capture_tool_format` returns.
CAPTURE_TOOL_FORMATS = ("easy_handeye", "easy_handeye2", "moveit_calibration", "camodocal")

_SUFFIXES = (".yaml", ".yml", ".samples", ".json")
_EH2_TYPES = {"eye_in_hand": Setup.EYE_IN_HAND, "eye_on_base": Setup.EYE_TO_HAND}
_MOVEIT_KEYS = ("effector_wrt_world", "object_wrt_sensor")


def capture_tool_format(path: Path) -> str | None:
    """The capture tool whose sample file ``path`` is (one of :data:`CAPTURE_TOOL_FORMATS`),
    from its content, or None (also for a file that is no YAML)."""
    if path.suffix not in _SUFFIXES:
        return None
    if _is_opencv_yaml(path) and _camodocal_count(path) is not None:
        return "camodocal"
    try:
        doc = load_yaml(path)
    except DatasetError:
        return None
    if isinstance(doc, list):
        return "moveit_calibration" if _moveit_layout(doc) is not None else None
    if not isinstance(doc, dict):
        return None
    if _ros1_sample_list(doc) is not None:
        return "easy_handeye"
    if isinstance(doc.get("samples"), list) and ("parameters" in doc or path.suffix == ".samples"):
        return "easy_handeye2"
    return None


def _ros1_sample_list(doc: dict[str, Any]) -> dict[str, Any] | None:
    """The SampleList mapping of a ROS 1 file: the document or its ``samples`` entry."""
    for block in (doc, doc.get("samples")):
        if isinstance(block, dict) and "hand_world_samples" in block:
            return block
    return None


def _transform(msg: Any, where: str) -> np.ndarray:
    """T (4, 4) from a ``geometry_msgs/Transform`` mapping (metres; quaternion x, y, z, w)."""
    parts = {"translation": ("x", "y", "z"), "rotation": ("x", "y", "z", "w")}
    values: dict[str, list[float]] = {}
    for part, keys in parts.items():
        block = msg.get(part) if isinstance(msg, dict) else None
        if not isinstance(block, dict):
            raise DatasetError(
                f"{where}: expected a geometry_msgs/Transform (translation: x, y, z; rotation: "
                f"x, y, z, w), got {msg!r:.80}"
            )
        missing = [k for k in keys if k not in block]
        if missing:
            raise DatasetError(f"{where}: {part}: missing {', '.join(missing)}")
        values[part] = [number(block[k], f"{where}: {part}.{k}") for k in keys]
    x, y, z, w = values["rotation"]
    norm = math.sqrt(x * x + y * y + z * z + w * w)
    if abs(norm - 1.0) > QUAT_NORM_TOL:
        raise DatasetError(
            f"{where}: rotation: quaternion norm is {norm:.6g}, not 1 (tolerance "
            f"{QUAT_NORM_TOL:g})"
        )
    # Within the tolerance, normalised (as scipy does for the other readers' quaternions).
    q = np.array([w, x, y, z]) / norm
    return make_transform(matrix_from_quat_wxyz(q), values["translation"])


def _transforms(items: Any, where: str) -> np.ndarray:
    """A stack (N, 4, 4) from a list of ``Transform`` mappings."""
    if not isinstance(items, list):
        raise DatasetError(f"{where}: expected a list of transforms, got {items!r:.80}")
    return np.array([_transform(m, f"{where}[{i}]") for i, m in enumerate(items)]).reshape(
        -1, 4, 4
    )


def _resolve_setup(path: Path, stored: Setup | None, given: Setup | str | None, why: str) -> Setup:
    """The setup stored in the file or given by the caller; refuse a conflict or neither."""
    if given is not None:
        given = Setup.parse(given)
        if stored is not None and stored is not given:
            raise DatasetError(
                f"{path}: the file's setup is {stored} ({why}) but {given} was given; drop the "
                "given setup or correct the file"
            )
        return given
    if stored is None:
        raise DatasetError(
            f"{path}: this sample file does not store the setup ({why}); state it: setup="
            "'eye_in_hand' or 'eye_to_hand' (handeye calibrate --setup)"
        )
    return stored


def _views(path: Path, n: int) -> list[str]:
    if n == 0:
        raise DatasetError(f"{path}: no samples")
    return [f"sample{k:02d}" for k in range(1, n + 1)]


def _dataset(
    path: Path, setup: Setup, robot: np.ndarray, cam: np.ndarray, notes: list[str], **extra: Any
) -> Dataset:
    """The data set of ``n`` views, ``robot`` already ``T_base_flange``."""
    return Dataset(
        name=path.stem,
        setup=setup,
        T_base_flange=robot,
        T_cam_target=cam,
        image_paths=None,
        view_names=_views(path, len(robot)),
        camera=None,
        target=None,
        source=path,
        notes=notes,
        extra=extra,
    )


def _robot_poses(robot: np.ndarray, setup: Setup) -> np.ndarray:
    """easy_handeye's robot transforms as ``T_base_flange``: eye-on-base ones are inverted."""
    return robot if setup is Setup.EYE_IN_HAND else invert(robot)


def load_easy_handeye_samples(path: str | Path, setup: Setup | str | None = None) -> Dataset:
    """Load the sample list of easy_handeye (ROS 1) saved as YAML (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The YAML file: an ``easy_handeye_msgs/SampleList`` (``hand_world_samples``,
        ``camera_marker_samples``), bare or under ``samples:`` as ``rosservice call`` prints it.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
        Required: the list does not store it. Eye-to-hand (easy_handeye's eye-on-base) robot
        transforms are ``T_flange_base`` and are inverted.

    Returns
    -------
    Dataset
        ``T_base_flange`` and ``T_cam_target`` (metres), one view per sample, no images.

    Raises
    ------
    DatasetError
        No setup given, lists of different lengths or empty, a transform with a missing or
        non-numeric field or a quaternion of norm far from 1; the message names the entry.
    """
    path = Path(path)
    block = _ros1_sample_list(_mapping(path))
    if block is None:
        raise DatasetError(f"{path}: no 'hand_world_samples' list (an easy_handeye SampleList)")
    robot = _transforms(block.get("hand_world_samples"), f"{path}: hand_world_samples")
    cam = _transforms(block.get("camera_marker_samples"), f"{path}: camera_marker_samples")
    if len(robot) != len(cam):
        raise DatasetError(
            f"{path}: {len(robot)} hand_world_samples but {len(cam)} camera_marker_samples"
        )
    kind = _resolve_setup(path, None, setup, "an easy_handeye SampleList has no eye_on_hand")
    notes = [
        "easy_handeye samples: camera_marker = T_cam_target; hand_world = "
        + ("T_base_flange" if kind is Setup.EYE_IN_HAND else "T_flange_base (inverted)")
    ]
    return _dataset(path, kind, _robot_poses(robot, kind), cam, notes)


def _mapping(path: Path) -> dict[str, Any]:
    doc = load_yaml(path)
    if not isinstance(doc, dict):
        raise DatasetError(f"{path}: expected a YAML mapping, got {type(doc).__name__}")
    return doc


def _eh2_type(parameters: Any, where: str) -> Setup | None:
    """The setup in an easy_handeye2 ``parameters`` block; None when it is empty."""
    if not isinstance(parameters, dict):
        return None
    value = parameters.get("calibration_type") or None
    if value is None:
        return None
    if not isinstance(value, str) or value not in _EH2_TYPES:
        raise DatasetError(
            f"{where}: calibration_type must be 'eye_in_hand' or 'eye_on_base', got {value!r}"
        )
    return _EH2_TYPES[value]


def _eh2_stored_setup(path: Path, doc: dict[str, Any]) -> tuple[Setup | None, str]:
    """The setup of the samples file, else of its ``.calib`` beside; and where it came from."""
    stored = _eh2_type(doc.get("parameters"), f"{path}: parameters")
    if stored is not None:
        return stored, "parameters.calibration_type"
    params = doc.get("parameters")
    name = params.get("name") if isinstance(params, dict) else None
    if not isinstance(name, str) or not name or Path(name).name != name:
        name = path.stem  # easy_handeye2 names the file <name>.samples
    calib = path.parent.parent / "calibrations" / f"{name}.calib"
    if calib.is_file():
        found = load_yaml(calib)
        params = found.get("parameters") if isinstance(found, dict) else None
        stored = _eh2_type(params, f"{calib}: parameters")
        if stored is not None:
            return stored, f"calibration_type of {calib}"
    return None, f"parameters.calibration_type is empty and no {calib} gives it"


def load_easy_handeye2_samples(path: str | Path, setup: Setup | str | None = None) -> Dataset:
    """Load an easy_handeye2 (ROS 2) ``.samples`` file (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The ``<name>.samples`` YAML file (``parameters`` and ``samples``).
    setup : Setup or {"eye_in_hand", "eye_to_hand"}, optional
        Needed only when neither ``parameters.calibration_type`` nor
        ``../calibrations/<name>.calib`` states it; must agree with them when they do.

    Returns
    -------
    Dataset
        ``T_base_flange`` (eye-on-base robot transforms inverted) and ``T_cam_target``
        (metres), one view per sample, no images; ``extra["frames"]`` holds the non-empty frame
        names of ``parameters``.

    Raises
    ------
    DatasetError
        No setup stored or given, or a conflicting one, an unknown ``calibration_type``, no
        samples, a sample without ``robot`` and ``tracking``, a malformed transform.
    """
    path = Path(path)
    doc = _mapping(path)
    samples = doc.get("samples")
    if not isinstance(samples, list):
        raise DatasetError(f"{path}: no 'samples' list (an easy_handeye2 SampleList)")
    for i, s in enumerate(samples):
        if not isinstance(s, dict) or "robot" not in s or "tracking" not in s:
            raise DatasetError(f"{path}: samples[{i}]: expected 'robot' and 'tracking'")
    robot = _transforms([s["robot"] for s in samples], f"{path}: samples[].robot")
    cam = _transforms([s["tracking"] for s in samples], f"{path}: samples[].tracking")
    stored, why = _eh2_stored_setup(path, doc)
    kind = _resolve_setup(path, stored, setup, why)
    params = doc.get("parameters")
    params = params if isinstance(params, dict) else {}
    frames = {k: v for k, v in params.items() if str(k).endswith("_frame") and v}
    notes = [
        f"easy_handeye2 samples ({kind}: {why if stored else 'given'}): tracking = "
        "T_cam_target; robot = "
        + ("T_base_flange" if kind is Setup.EYE_IN_HAND else "T_flange_base (inverted)")
    ]
    return _dataset(path, kind, _robot_poses(robot, kind), cam, notes, frames=frames)


def _is_pair(item: Any) -> bool:
    """True for ``[[4 rows], [4 rows]]``: a pair of nested 4 x 4 lists (the JSON layout)."""
    return (
        isinstance(item, list)
        and len(item) == 2
        and all(isinstance(m, list) and len(m) == 4 for m in item)
    )


def _moveit_layout(doc: list[Any]) -> str | None:
    """``"samples"`` (the saved YAML's mappings), ``"pairs"`` (the solver test's JSON pairs)
    or None, from the first entry of a list."""
    first = doc[0] if doc else None
    if isinstance(first, dict) and any(k in first for k in _MOVEIT_KEYS):
        return "samples"
    return "pairs" if _is_pair(first) else None


def _described(value: Any) -> str:
    """What an entry is, for a message about what the file holds instead."""
    if isinstance(value, dict):
        keys = listing(value, most=4)
        return f"a mapping of {keys or 'no keys'}"
    if isinstance(value, list):
        return f"a list of {len(value)} item(s)"
    return f"{type(value).__name__} {value!r:.40}"


def _flat16(item: Any, key: str, layout: str, where: str) -> list[float]:
    """The 16 numbers of one matrix, row-major, in either layout."""
    if layout == "samples":
        values = item.get(key) if isinstance(item, dict) else None
        if not isinstance(values, list) or len(values) != 16:
            found = _described(values if isinstance(item, dict) else item)
            raise DatasetError(
                f"{where}: expected a list of 16 numbers (4 x 4, row-major), found {found}"
            )
    else:
        rows = item[_MOVEIT_KEYS.index(key)] if _is_pair(item) else None
        if rows is None or not all(isinstance(r, list) and len(r) == 4 for r in rows):
            raise DatasetError(
                f"{where}: expected a pair [effector_wrt_world, object_wrt_sensor] of 4 x 4 "
                f"nested lists, found {_described(item)}"
            )
        values = [v for r in rows for v in r]
    return [number(v, f"{where}[{j}]") for j, v in enumerate(values)]


def _matrices(items: list[Any], key: str, path: Path, layout: str) -> np.ndarray:
    """A stack (N, 4, 4) of MoveIt's ``key`` transforms from either layout."""
    rows = []
    for i, item in enumerate(items):
        where = f"{path}: [{i}].{key}" if layout == "samples" else f"{path}: [{i}]"
        rows.append(_flat16(item, key, layout, where))
    try:
        return check_pose_stack(np.array(rows).reshape(-1, 4, 4), key)
    except InvalidPoseError as exc:
        raise DatasetError(f"{path}: {exc}") from None


def load_moveit_samples(path: str | Path, setup: Setup | str | None = None) -> Dataset:
    """Load the samples YAML that MoveIt Calibration saves (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The YAML list of ``effector_wrt_world`` / ``object_wrt_sensor`` matrices, or the JSON
        list of ``[effector_wrt_world, object_wrt_sensor]`` nested 4 x 4 pairs.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
        Required: the file does not store the sensor mount. The transforms are the same for
        both (``T_base_flange``, ``T_cam_target``); the setup says which X is sought.

    Returns
    -------
    Dataset
        ``T_base_flange`` and ``T_cam_target`` (metres), one view per sample, no images.

    Raises
    ------
    DatasetError
        No setup given, no samples, an entry without 16 numbers, a matrix that is no rigid
        transform (last row, orthonormality); the message names the entry.
    """
    path = Path(path)
    doc = load_yaml(path)
    layout = _moveit_layout(doc) if isinstance(doc, list) else None
    if layout is None:
        listed = isinstance(doc, list) and doc
        found = f"its first entry is {_described(doc[0])}" if listed else _described(doc)
        raise DatasetError(
            f"{path}: expected a list of samples (mappings of effector_wrt_world and "
            f"object_wrt_sensor, or [4 x 4, 4 x 4] pairs); {found}"
        )
    robot = _matrices(doc, "effector_wrt_world", path, layout)
    cam = _matrices(doc, "object_wrt_sensor", path, layout)
    kind = _resolve_setup(path, None, setup, "MoveIt Calibration saves no sensor mount type")
    notes = [
        "MoveIt Calibration samples: effector_wrt_world = T_base_flange, "
        "object_wrt_sensor = T_cam_target"
    ]
    return _dataset(path, kind, robot, cam, notes)


#: The first bytes of an OpenCV FileStorage YAML file: ``%YAML:1.0`` (OpenCV 2 and 3, what
#: handeye_calib_camodocal's own example holds) or ``%YAML 1.2`` (OpenCV 4).
_OPENCV_YAML = (b"%YAML:1.0", b"%YAML 1.2")


def _is_opencv_yaml(path: Path) -> bool:
    try:
        with path.open("rb") as fh:
            return fh.read(9).startswith(_OPENCV_YAML)
    except OSError:
        return False


def _camodocal_count(path: Path) -> int | None:
    """``frameCount`` of a camodocal pairs file, or None for another FileStorage file."""
    try:
        doc = read_opencv_yaml(path, "a camodocal pairs file")
    except DatasetError:
        return None
    count = doc.get("frameCount")
    return count if isinstance(count, int) and "T1_0" in doc else None


def _camodocal_stack(doc: dict[str, Any], prefix: str, n: int, path: Path) -> np.ndarray:
    """``T1_0 .. T1_{n-1}`` (or T2_...) as a stack (n, 4, 4), each checked as a rigid transform."""
    stack = []
    for i in range(n):
        key = f"{prefix}_{i}"
        value = doc.get(key)
        if not isinstance(value, np.ndarray) or value.shape != (4, 4):
            found = "missing" if value is None else f"{value!r:.60}"
            keys = sorted(k for k in doc if k.startswith(prefix))
            raise DatasetError(
                f"{path}: {key}: expected a 4 x 4 opencv-matrix ({n} pairs by frameCount), "
                f"found {found}; the file has {len(keys)} {prefix}_ entries"
            )
        stack.append(value)
    try:
        return check_pose_stack(np.array(stack).reshape(-1, 4, 4), prefix)
    except InvalidPoseError as exc:
        raise DatasetError(f"{path}: {exc}") from None


def load_camodocal_pairs(path: str | Path, setup: Setup | str | None = None) -> Dataset:
    """Load handeye_calib_camodocal's ``TransformPairsInput.yml`` (see the module docstring).

    Parameters
    ----------
    path : str or Path
        The OpenCV FileStorage YAML file of ``frameCount`` and ``T1_i`` / ``T2_i`` pairs.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
        Required: the file does not store it. ``T1_i`` is ``T_base_flange`` and ``T2_i``
        ``T_cam_target`` for both.

    Returns
    -------
    Dataset
        ``T_base_flange`` and ``T_cam_target`` (metres), one view per pair, no images.

    Raises
    ------
    DatasetError
        No setup given, no ``frameCount`` or fewer pairs than it says, a matrix that is no 4 x 4
        rigid transform; the message names the key and what the file holds.
    """
    path = Path(path)
    doc = read_opencv_yaml(path, "a camodocal pairs file")
    count = doc.get("frameCount")
    if not isinstance(count, int) or isinstance(count, bool) or count < 0:
        keys = listing(doc) or "nothing"
        raise DatasetError(
            f"{path}: expected frameCount (the number of T1_i / T2_i pairs); the file has {keys}"
        )
    robot = _camodocal_stack(doc, "T1", count, path)
    cam = _camodocal_stack(doc, "T2", count, path)
    kind = _resolve_setup(path, None, setup, "handeye_calib_camodocal saves no setup")
    notes = ["handeye_calib_camodocal pairs: T1 = T_base_flange, T2 = T_cam_target"]
    return _dataset(path, kind, robot, cam, notes)
