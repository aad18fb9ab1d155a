"""Reader of the ETH ``hand_eye_calibration`` time-stamped pose streams (CSV pair).

Each CSV row is ``t, x, y, z, qx, qy, qz, qw``: seconds, metres, Hamilton quaternion (scalar last).
The robot stream (e.g. ``..._base_link_sr300_hinge.csv``) holds the pose of the hand (our
``flange``) in the robot base, ``T_base_flange``. The camera stream (``..._target_ir.csv``) holds
the pose of the CAMERA in the TARGET frame, ``T_target_cam``; the reader inverts it into
``T_cam_target``. The streams are sampled at different rates: the robot pose is interpolated at
each (sub-sampled) camera time stamp, spherical-linear for the rotation and linear for the
translation, and never extrapolated.
"""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from handeye.errors import DatasetError, listing
from handeye.geometry.se3 import invert
from handeye.io.dataset import Dataset
from handeye.io.pose_stream import interpolate_pose_stream
from handeye.io.poses import QUAT_NORM_TOL, _is_number, _read_lines, parse_number
from handeye.setup import Setup

__all__ = ["interpolate_pose_stream", "load_ethz", "read_pose_stream"]


def read_pose_stream(path: str | Path) -> tuple[np.ndarray, np.ndarray, list[int]]:
    """Read one time-stamped pose CSV (``t, x, y, z, qx, qy, qz, qw`` per row).

    Parameters
    ----------
    path : str or Path
        The CSV file; an optional header line (no numbers in it) is skipped; ``#`` comments and
        blank lines are ignored.

    Returns
    -------
    t : ndarray, shape (N,)
        Time stamps in seconds, strictly increasing.
    T : ndarray, shape (N, 4, 4)
        The poses as written in the file (no inversion), metres.
    lines : list of int
        The 1-based line number of each row, for error messages downstream.

    Raises
    ------
    DatasetError
        Missing or empty file, a row without 8 fields, a non-numeric or non-finite value, a
        quaternion whose norm is off by more than ``QUAT_NORM_TOL``, time stamps that do not
        increase.
    """
    path = Path(path)
    rows = _read_lines(path)
    if rows and not any(_is_number(f) for f in rows[0][1]):
        rows = rows[1:]  # a header line such as "t, x, y, z, qx, qy, qz, qw"
    if not rows:
        raise DatasetError(f"{path}: no data rows")
    names = ("t", "x", "y", "z", "qx", "qy", "qz", "qw")
    values = np.empty((len(rows), 8))
    for r, (lineno, fields) in enumerate(rows):
        if len(fields) != 8:
            raise DatasetError(
                f"{path}: line {lineno}: expected 8 fields (t, x, y, z, qx, qy, qz, qw), "
                f"got {len(fields)}"
            )
        for j, f in enumerate(fields):
            try:
                values[r, j] = parse_number(f)
            except ValueError:
                raise DatasetError(
                    f"{path}: line {lineno}: column {names[j]}: {f!r} is not a number"
                ) from None
            if not np.isfinite(values[r, j]):
                raise DatasetError(f"{path}: line {lineno}: column {names[j]}: non-finite value")
        norm = float(np.linalg.norm(values[r, 4:]))
        if abs(norm - 1.0) > QUAT_NORM_TOL:
            raise DatasetError(
                f"{path}: line {lineno}: quaternion norm is {norm:.6g}, not 1 "
                f"(tolerance {QUAT_NORM_TOL:g})"
            )
    steps = np.diff(values[:, 0])
    if np.any(steps <= 0):
        k = int(np.argmax(steps <= 0)) + 1
        raise DatasetError(
            f"{path}: line {rows[k][0]}: time stamp {float(values[k, 0])!r} does not increase "
            f"(previous {float(values[k - 1, 0])!r})"
        )
    T = np.tile(np.eye(4), (len(rows), 1, 1))
    from scipy.spatial.transform import Rotation  # imported when used (start-up time)

    T[:, :3, :3] = Rotation.from_quat(values[:, 4:]).as_matrix()  # scipy default: x, y, z, w
    T[:, :3, 3] = values[:, 1:4]
    return values[:, 0], T, [lineno for lineno, _ in rows]


def _find_pair(folder: Path) -> tuple[Path, Path]:
    csvs = sorted(folder.glob("*.csv"))
    cams = [p for p in csvs if "_target_" in p.name]
    robots = [p for p in csvs if "_target_" not in p.name]
    if len(cams) != 1 or len(robots) != 1:
        found = listing(p.name for p in csvs) or "no CSV files"
        raise DatasetError(
            f"{folder}: expected exactly two CSV streams, one robot stream and one camera stream "
            f"whose name contains '_target_' (e.g. ..._base_link_<hand>.csv and "
            f"..._target_<cam>.csv); found: {found}"
        )
    return robots[0], cams[0]


def _stream_paths(path: Path, camera_csv: str | Path | None) -> tuple[Path, Path]:
    """The robot and camera stream CSVs: given, or the pair in the folder ``path``."""
    if camera_csv is None:
        if not path.is_dir():
            raise DatasetError(
                f"{path}: an ETH robot stream needs its camera stream: pass camera_csv= or the "
                "folder holding both"
            )
        return _find_pair(path)
    return path, Path(camera_csv)


def _check_options(every: int, outside: str, time_offset_s: float | str) -> bool:
    """Check ``every``, ``outside`` and ``time_offset_s``; returns whether the offset is
    ``"auto"``."""
    if int(every) != every or every < 1:
        raise DatasetError(f"every: expected a positive integer, got {every!r}")
    if outside not in ("drop", "error"):
        raise DatasetError(f"outside: expected 'drop' or 'error', got {outside!r}")
    auto = isinstance(time_offset_s, str) and time_offset_s == "auto"
    if not auto and not (isinstance(time_offset_s, int | float) and np.isfinite(time_offset_s)):
        raise DatasetError(
            f"time_offset_s: expected a finite number or 'auto', got {time_offset_s!r}"
        )
    return auto


def _kept_samples(
    t_rob: np.ndarray,
    t_cam: np.ndarray,
    cam_lines: list[int],
    every: int,
    time_offset_s: float,
    outside: str,
    robot_csv: Path,
    cam_csv: Path,
    notes: list[str],
) -> tuple[np.ndarray, np.ndarray]:
    """The kept camera rows (every ``every``-th, robot time ``t + time_offset_s`` inside the
    robot stream's span, s) and the camera stamps dropped outside it (noted in ``notes``, or
    an error with ``outside="error"``)."""
    keep = np.arange(0, len(t_cam), int(every))
    t_query = t_cam[keep] + time_offset_s
    inside = (t_query >= t_rob[0]) & (t_query <= t_rob[-1])
    dropped = t_cam[keep[~inside]]
    if dropped.size:
        k = keep[~inside][0]
        if outside == "error":
            raise DatasetError(
                f"{cam_csv}: line {cam_lines[k]}: camera time {float(t_cam[k])!r} s "
                f"(+ offset {time_offset_s} s) is outside the robot stream's span "
                f"[{float(t_rob[0])!r}, {float(t_rob[-1])!r}] s of {robot_csv.name}: "
                "refusing to extrapolate"
            )
        notes.append(
            f"{dropped.size} camera sample(s) outside the robot stream's span dropped (no "
            f"extrapolation): t = {', '.join(f'{x:.6f}' for x in dropped)} s"
        )
    keep = keep[inside]
    if keep.size == 0:
        raise DatasetError(
            f"{cam_csv}: no camera sample falls inside the robot stream's span "
            f"[{float(t_rob[0])!r}, {float(t_rob[-1])!r}] s with time_offset_s = {time_offset_s}"
        )
    return keep, dropped


def load_ethz(
    path: str | Path,
    camera_csv: str | Path | None = None,
    *,
    every: int = 25,
    time_offset_s: float | Literal["auto"] = 0.0,
    outside: Literal["drop", "error"] = "drop",
) -> Dataset:
    """Load an ETH robot/camera pose-stream pair, interpolating the robot at camera times.

    Parameters
    ----------
    path : str or Path
        The robot stream CSV (then ``camera_csv`` is required), or a folder holding exactly one
        robot stream and one camera stream (the one whose name contains ``_target_``).
    camera_csv : str or Path, optional
        The camera stream CSV (rows are ``T_target_cam``).
    every : int
        Keep camera rows 0, every, 2 * every, ... (the camera runs at about 30 Hz; neighbouring
        views add no motion).
    time_offset_s : float or "auto"
        Clock offset: the camera sample stamped ``t`` is paired with the robot pose at
        ``t + time_offset_s``. ``"auto"`` estimates it from the full streams
        (:func:`handeye.io.time_offset.estimate_time_offset`; the estimate is in ``notes`` and
        in ``extra["time_offset"]``).
    outside : {"drop", "error"}
        What to do with a kept camera sample whose robot time falls outside the robot stream's
        span (interpolation would be extrapolation): ``"drop"`` leaves it out and says so in
        ``notes`` and ``extra["dropped_t_cam_s"]``; ``"error"`` raises DatasetError.

    Returns
    -------
    Dataset
        Eye-in-hand; ``T_base_flange`` interpolated, ``T_cam_target`` = inverse of the camera rows;
        ``view_names`` are the camera time stamps; no images, camera or target (the intrinsics in
        the original ``calib/`` folder are not tied to this recording). ``extra``: ``t_cam_s``
        (kept camera time stamps), ``time_offset_s``, ``every``, ``robot_span_s``,
        ``dropped_t_cam_s``.

    Raises
    ------
    DatasetError
        A malformed stream (see :func:`read_pose_stream`), a folder without exactly one pair, a
        bad ``every`` or ``outside``, a camera sample outside the robot span with
        ``outside="error"``, or no camera sample inside it.
    """
    path = Path(path)
    robot_csv, cam_csv = _stream_paths(path, camera_csv)
    auto = _check_options(every, outside, time_offset_s)
    t_rob, T_base_flange_stream, _ = read_pose_stream(robot_csv)
    t_cam, T_target_cam, cam_lines = read_pose_stream(cam_csv)
    estimate = None
    if auto:
        from handeye.io.time_offset import estimate_time_offset

        estimate = estimate_time_offset(t_rob, T_base_flange_stream, t_cam, invert(T_target_cam))
        time_offset_s = estimate.offset_s
    assert not isinstance(time_offset_s, str)
    if len(t_rob) < 2:
        raise DatasetError(f"{robot_csv}: need at least 2 robot rows to interpolate")
    notes: list[str] = [
        f"robot pose interpolated at every {every}th camera time stamp (+ {time_offset_s:.6g} s)"
    ]
    if estimate is not None:
        notes.append(f"estimated {estimate.describe()}")
    keep, dropped = _kept_samples(
        t_rob, t_cam, cam_lines, every, time_offset_s, outside, robot_csv, cam_csv, notes
    )
    T_base_flange = interpolate_pose_stream(
        t_rob, T_base_flange_stream, t_cam[keep] + time_offset_s
    )
    T_cam_target = invert(T_target_cam[keep])  # the camera rows are T_target_cam
    stem = cam_csv.stem.split("_target_")[0] if "_target_" in cam_csv.stem else cam_csv.stem
    return Dataset(
        name=stem,
        setup=Setup.EYE_IN_HAND,
        T_base_flange=T_base_flange,
        T_cam_target=T_cam_target,
        image_paths=None,
        view_names=[f"{x:.6f}" for x in t_cam[keep]],
        camera=None,
        target=None,
        source=path,
        notes=notes,
        extra={
            "t_cam_s": t_cam[keep],
            "time_offset_s": float(time_offset_s),
            "time_offset": estimate,
            "every": int(every),
            "robot_span_s": (float(t_rob[0]), float(t_rob[-1])),
            "dropped_t_cam_s": dropped,
            "robot_csv": robot_csv,
            "camera_csv": cam_csv,
        },
    )
