"""Writing and reading capture plans: JSON (complete) and CSV (one row per view).

Both formats store the flange pose in the robot base per view, in visiting order, as the
position in metres and the rotation as a unit quaternion (w, x, y, z), Hamilton, scalar first,
w >= 0; plus the joint angles in radians when a robot model is given. Numbers are written with
17 significant digits, so a round trip is exact to the last bit of the position and to rounding
of the quaternion conversion (about 1e-16) for the rotation.

JSON layout (``"format": "handeye-plan"``, ``"version": 1``)::

    {"format": "handeye-plan", "version": 1, "setup": "eye_in_hand", "robot": "ur5e" | null,
     "joint_unit": "rad", "position_unit": "m", "quaternion_order": "wxyz", "n_joints": 6 | null,
     "parameters": {...}, "prediction": {...},
     "views": [{"index": 0, "flange_position_m": [x, y, z], "flange_quat_wxyz": [w, x, y, z],
                "camera_position_m": [...], "camera_quat_wxyz": [...],  # in the board frame
                "joints_rad": [...] | null, "reachable": true | null}, ...]}

CSV columns: ``index, x_m, y_m, z_m, qw, qx, qy, qz`` then ``q1_rad .. qn_rad`` when joint angles
are given (empty cells for unreachable views).

Besides these two, a plan is written as a program a robot runs
(:mod:`handeye.planning.robot_programs`: URScript, MoveIt waypoints, ROS 2 JointTrajectory);
:data:`PLAN_FORMATS` names all five and :func:`plan_format` picks one from a file name.
"""

from __future__ import annotations

import csv
import io
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import DatasetError, InvalidArgumentError
from handeye.geometry.checks import check_transforms
from handeye.geometry.se3 import make_transform
from handeye.geometry.so3 import matrix_from_quat_wxyz, quat_wxyz_from_matrix
from handeye.setup import Setup

__all__ = [
    "PLAN_FORMATS",
    "PlanFile",
    "plan_format",
    "read_plan_csv",
    "read_plan_json",
    "write_plan_csv",
    "write_plan_json",
]

FORMAT = "handeye-plan"
VERSION = 1
#: Plan file formats and the file name endings that select them.
PLAN_FORMATS = {
    "json": (".json",),
    "csv": (".csv",),
    "urscript": (".script", ".urscript"),
    "moveit": (".moveit.yaml", ".moveit.yml"),
    "trajectory": (".trajectory.yaml", ".trajectory.yml"),
}


def plan_format(path: str | Path, requested: str | None = None) -> str:
    """The format of a plan file: ``requested`` if given, else from the name's ending
    (:data:`PLAN_FORMATS`); JSON for any other ending.

    Raises
    ------
    InvalidArgumentError
        An unknown ``requested`` format, or a plain ``.yaml`` / ``.yml`` name (MoveIt waypoints
        or a JointTrajectory? the message asks for the format).
    """
    if requested is not None:
        if requested not in PLAN_FORMATS:
            raise InvalidArgumentError(
                f"format: expected one of {', '.join(PLAN_FORMATS)}, got {requested!r}"
            )
        return requested
    name = Path(path).name.lower()
    for fmt, endings in PLAN_FORMATS.items():
        if name.endswith(endings):
            return fmt
    if name.endswith((".yaml", ".yml")):
        raise InvalidArgumentError(
            f"{path}: a .yaml plan is MoveIt waypoints or a JointTrajectory; give --format "
            "moveit or --format trajectory (or name it .moveit.yaml / .trajectory.yaml)"
        )
    return "json"


@dataclass(frozen=True, eq=False)
class PlanFile:
    """A plan read back from disk.

    Attributes
    ----------
    T_base_flange : ndarray, shape (N, 4, 4)
        Flange poses in the robot base, metres.
    q : ndarray, shape (N, n) or None
        Joint angles in radians (NaN rows where unreachable), if stored.
    T_target_cam : ndarray, shape (N, 4, 4) or None
        Camera poses in the board frame, metres, if stored (JSON only).
    setup : Setup or None
        The plan's setup, if stored (JSON only).
    robot : str or None
        The robot model's name, if stored (JSON only).
    parameters, prediction : dict
        Free-form metadata stored with the plan (JSON only).
    """

    T_base_flange: NDArray[np.float64]
    q: NDArray[np.float64] | None = None
    T_target_cam: NDArray[np.float64] | None = None
    setup: Setup | None = None
    robot: str | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    prediction: dict[str, Any] = field(default_factory=dict)


def _pose_parts(T: NDArray) -> tuple[NDArray, NDArray]:
    return T[:, :3, 3], quat_wxyz_from_matrix(T[:, :3, :3])


def _pose_from_parts(p: ArrayLike, q: ArrayLike, where: str) -> NDArray[np.float64]:
    q = np.asarray(q, dtype=float)
    p = np.asarray(p, dtype=float)
    if (
        q.shape != (4,)
        or p.shape != (3,)
        or not np.all(np.isfinite(q))
        or not np.all(np.isfinite(p))
    ):
        raise DatasetError(f"{where}: expected 3 finite position values and 4 quaternion values")
    norm = np.linalg.norm(q)
    if abs(norm - 1.0) > 1e-6:
        raise DatasetError(f"{where}: quaternion norm is {norm:.6g}, expected 1 (wxyz order)")
    return make_transform(matrix_from_quat_wxyz(q / norm), p)


def _check_q(q: ArrayLike | None, n: int) -> NDArray | None:
    if q is None:
        return None
    q = np.asarray(q, dtype=float)
    if q.ndim != 2 or q.shape[0] != n:
        raise DatasetError(f"q: expected shape ({n}, n_joints), got {q.shape}")
    return q


def _num(x: float) -> float:
    return float(x)


def write_plan_json(
    path: str | Path,
    T_base_flange: ArrayLike,
    *,
    T_target_cam: ArrayLike | None = None,
    q: ArrayLike | None = None,
    setup: Setup | str = Setup.EYE_IN_HAND,
    robot: str | None = None,
    parameters: dict[str, Any] | None = None,
    prediction: dict[str, Any] | None = None,
    overwrite: bool = False,
) -> Path:
    """Write a plan as JSON (layout in the module docstring); returns the path.

    Parameters
    ----------
    path : str or Path
        The file, written all at once (through a file beside it).
    overwrite : bool
        Replace an existing file (else it is refused with an InvalidArgumentError, before
        anything is written).
    T_base_flange : array_like, shape (N, 4, 4)
        Flange poses in the robot base, metres.
    T_target_cam : array_like, shape (N, 4, 4), optional
        Camera poses in the board frame, metres.
    q : array_like, shape (N, n), optional
        Joint angles in radians; NaN rows mark unreachable views.
    setup : Setup or {"eye_in_hand", "eye_to_hand"}
    robot : str, optional
    parameters, prediction : dict, optional
        JSON-serialisable metadata (plan parameters, predicted errors).
    """
    F = check_transforms(T_base_flange, "T_base_flange")
    C = None if T_target_cam is None else check_transforms(T_target_cam, "T_target_cam")
    if C is not None and C.shape[0] != F.shape[0]:
        raise DatasetError(f"T_target_cam: expected {F.shape[0]} poses, got {C.shape[0]}")
    qa = _check_q(q, F.shape[0])
    pf, qf = _pose_parts(F)
    views = []
    for i in range(F.shape[0]):
        v: dict[str, Any] = {
            "index": i,
            "flange_position_m": [_num(x) for x in pf[i]],
            "flange_quat_wxyz": [_num(x) for x in qf[i]],
        }
        if C is not None:
            pc, qc = _pose_parts(C[i : i + 1])
            v["camera_position_m"] = [_num(x) for x in pc[0]]
            v["camera_quat_wxyz"] = [_num(x) for x in qc[0]]
        if qa is not None:
            ok = bool(np.all(np.isfinite(qa[i])))
            v["joints_rad"] = [_num(x) for x in qa[i]] if ok else None
            v["reachable"] = ok
        views.append(v)
    doc = {
        "format": FORMAT,
        "version": VERSION,
        "setup": Setup.parse(setup).value,
        "robot": robot,
        "position_unit": "m",
        "joint_unit": "rad",
        "quaternion_order": "wxyz",
        "n_joints": None if qa is None else int(qa.shape[1]),
        "parameters": parameters or {},
        "prediction": prediction or {},
        "views": views,
    }
    from handeye.io.output_folder import write_file

    return write_file(path, json.dumps(doc, indent=2, allow_nan=False) + "\n", overwrite)


def read_plan_json(path: str | Path) -> PlanFile:
    """Read a plan written by :func:`write_plan_json`.

    Raises
    ------
    DatasetError
        Not a handeye plan, an unsupported version, or malformed poses (the message names the
        view).
    """
    path = Path(path)
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise DatasetError(f"{path}: cannot read a JSON plan ({exc})") from None
    _check_plan_header(path, doc)
    views = doc.get("views") or []
    if not views:
        raise DatasetError(f"{path}: the plan has no views")
    has_cam = all("camera_position_m" in v for v in views)
    has_q = all("joints_rad" in v for v in views)
    F, C, Q = _read_views(path, views, has_cam, has_q)
    setup = _plan_setup(path, doc.get("setup"))
    q = _joint_array(Q, doc.get("n_joints")) if has_q else None
    return PlanFile(
        T_base_flange=np.stack(F),
        q=q,
        T_target_cam=np.stack(C) if has_cam else None,
        setup=setup,
        robot=doc.get("robot"),
        parameters=doc.get("parameters") or {},
        prediction=doc.get("prediction") or {},
    )


def _check_plan_header(path: Path, doc: Any) -> None:
    """Refuse a JSON document that is not a handeye plan of the supported version."""
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise DatasetError(f'{path}: not a handeye plan (missing "format": "{FORMAT}")')
    if doc.get("version") != VERSION:
        raise DatasetError(f"{path}: unsupported plan version {doc.get('version')!r}")


def _read_views(
    path: Path, views: list[Any], has_cam: bool, has_q: bool
) -> tuple[list[NDArray[np.float64]], list[NDArray[np.float64]], list[Any]]:
    """Per view: ``T_base_flange``, ``T_target_cam`` (if every view has it; metres) and the
    joint angles as written (rad, None if unreachable; if every view has them)."""
    F, C, Q = [], [], []
    try:
        for i, v in enumerate(views):
            where = f"{path}: views[{i}]"
            F.append(_pose_from_parts(v["flange_position_m"], v["flange_quat_wxyz"], where))
            if has_cam:
                C.append(_pose_from_parts(v["camera_position_m"], v["camera_quat_wxyz"], where))
            if has_q:
                Q.append(v["joints_rad"])
    except (KeyError, TypeError) as exc:
        raise DatasetError(f"{path}: malformed view ({exc!r})") from None
    return F, C, Q


def _plan_setup(path: Path, setup: Any) -> Setup | None:
    """The plan's setup, None if it names none; a DatasetError for an unknown one."""
    if setup is None:
        return None
    try:
        return Setup.parse(setup)
    except InvalidArgumentError as exc:
        raise DatasetError(f"{path}: {exc}") from None


def _joint_array(Q: list[Any], n_joints: Any) -> NDArray[np.float64]:
    """The joint angles (N, n), radians, NaN rows for unreachable views (``None``)."""
    n = n_joints or max((len(x) for x in Q if x is not None), default=0)
    return np.array([np.full(n, np.nan) if x is None else x for x in Q], dtype=float)


_POSE_COLUMNS = ("x_m", "y_m", "z_m", "qw", "qx", "qy", "qz")


def write_plan_csv(
    path: str | Path,
    T_base_flange: ArrayLike,
    q: ArrayLike | None = None,
    *,
    overwrite: bool = False,
) -> Path:
    """Write the flange poses in the robot base (metres) and joint angles (radians) as CSV,
    columns in the module docstring; all at once, an existing file only with ``overwrite``."""
    F = check_transforms(T_base_flange, "T_base_flange")
    qa = _check_q(q, F.shape[0])
    pf, qf = _pose_parts(F)
    header = ["index", *_POSE_COLUMNS]
    if qa is not None:
        header += [f"q{j + 1}_rad" for j in range(qa.shape[1])]
    buf = io.StringIO(newline="")
    w = csv.writer(buf)
    w.writerow(header)
    for i in range(F.shape[0]):
        row = [str(i)] + [repr(float(x)) for x in (*pf[i], *qf[i])]
        if qa is not None:
            row += ["" if not np.isfinite(x) else repr(float(x)) for x in qa[i]]
        w.writerow(row)
    from handeye.io.output_folder import write_file

    return write_file(path, buf.getvalue(), overwrite)


def read_plan_csv(path: str | Path) -> PlanFile:
    """Read a plan written by :func:`write_plan_csv` (flange poses, joint angles if present)."""
    path = Path(path)
    try:
        with path.open(newline="", encoding="utf-8") as fh:
            rows = list(csv.reader(fh))
    except OSError as exc:
        raise DatasetError(f"{path}: cannot read ({exc})") from None
    if not rows or tuple(rows[0][1:8]) != _POSE_COLUMNS or rows[0][0] != "index":
        raise DatasetError(
            f"{path}: expected the header index,{','.join(_POSE_COLUMNS)}[,q1_rad,...]"
        )
    n_joints = len(rows[0]) - 8
    F, Q = [], []
    for k, row in enumerate(rows[1:], start=2):
        if len(row) != len(rows[0]):
            raise DatasetError(f"{path}: line {k}: expected {len(rows[0])} fields, got {len(row)}")
        try:
            vals = [float(x) for x in row[1:8]]
            Q.append([float(x) if x != "" else np.nan for x in row[8:]])
        except ValueError as exc:
            raise DatasetError(f"{path}: line {k}: {exc}") from None
        F.append(_pose_from_parts(vals[:3], vals[3:], f"{path}: line {k}"))
    if not F:
        raise DatasetError(f"{path}: the plan has no views")
    q = np.array(Q, dtype=float) if n_joints else None
    return PlanFile(T_base_flange=np.stack(F), q=q)
