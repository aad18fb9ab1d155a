"""A capture plan as something a robot runs: a URScript program, MoveIt joint waypoints, a ROS 2
``trajectory_msgs/JointTrajectory``.

All three move through the plan's joint configurations in visiting order (radians, the robot's
joint order; :attr:`handeye.kinematics.Robot.joint_names` names them) and stop at each view for
the capture:

* **URScript** (:func:`write_plan_urscript`, ``.script``): one program ``handeye_capture()``;
  per view a ``textmsg`` naming it, ``movej(q, a, v)`` (joint acceleration in rad/s^2 and speed
  in rad/s), then the pause for the capture: ``pause="popup"`` (default) a blocking popup the
  operator closes once the image is taken, ``pause="sleep"`` ``sleep(dwell_s)`` for a camera
  that captures by itself. Load it on the controller (or send it to port 30002) and run it.
* **MoveIt waypoints** (:func:`write_plan_moveit`, ``.moveit.yaml``): ``joint_names`` and per
  view a waypoint ``{name: view_00, index: 0, joint_values: {joint: angle, ...}}``; each
  ``joint_values`` is what ``MoveGroupCommander.set_joint_value_target`` (or MoveItPy's
  ``set_goal_state(robot_state=...)``) takes, for the ``planning_group`` stored with them.
  MoveIt plans collision-free motions between the waypoints itself.
* **ROS 2 JointTrajectory** (:func:`write_plan_trajectory`, ``.trajectory.yaml``): the message as
  YAML, as ``ros2 topic pub <controller>/joint_trajectory trajectory_msgs/msg/JointTrajectory``
  reads it: ``joint_names`` and two points per view (arrive, then leave after ``dwell_s``), with
  zero velocities (the arm stops for each capture) and ``time_from_start`` (``sec``, ``nanosec``)
  from the joint speed limit: the first view at ``lead_in_s`` (time to reach it from wherever
  the arm is), each move after it taking ``max_j |q_j(k+1) - q_j(k)| / joint_speed`` seconds.
  The controller interpolates between the points; it does not avoid obstacles.

A robot program needs every view: a plan with unreachable views (NaN joints) is refused, with
the views named, rather than written with views left out.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from handeye.errors import InvalidArgumentError, listing

__all__ = ["write_plan_moveit", "write_plan_trajectory", "write_plan_urscript"]

_PAUSES = ("popup", "sleep")


def _joints(q: ArrayLike | None, joint_names: Sequence[str] | None) -> NDArray[np.float64]:
    """The plan's joints (N, n), every view reachable, with n names when names are given."""
    if q is None:
        raise InvalidArgumentError(
            "a robot program needs joint angles: plan with a robot (--robot or --urdf)"
        )
    arr = np.asarray(q, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[0] < 1:
        raise InvalidArgumentError(f"q: expected shape (N, n_joints), got {arr.shape}")
    bad = np.flatnonzero(~np.all(np.isfinite(arr), axis=1))
    if bad.size:
        views = listing(int(i) for i in bad)
        raise InvalidArgumentError(
            f"views {views} are unreachable (no joint angles): a robot program needs every "
            "view; adapt the plan (handeye plan --adapt) or write it as JSON"
        )
    if joint_names is not None and len(joint_names) != arr.shape[1]:
        raise InvalidArgumentError(
            f"joint_names: {len(joint_names)} names for {arr.shape[1]} joints"
        )
    return arr


def _positive(value: float, name: str) -> float:
    if not (math.isfinite(value) and value > 0):
        raise InvalidArgumentError(f"{name}: expected a positive number, got {value!r}")
    return float(value)


def _num(x: float) -> str:
    return repr(float(x))


def write_plan_urscript(
    path: str | Path,
    q: ArrayLike | None,
    *,
    joint_speed: float = 0.5,
    joint_acceleration: float = 1.0,
    pause: str = "popup",
    dwell_s: float = 2.0,
    robot: str | None = None,
    overwrite: bool = False,
) -> Path:
    """Write the plan as a URScript program (module docstring); returns the path.

    Parameters
    ----------
    path : str or Path
        The file, written all at once (through a file beside it).
    overwrite : bool
        Replace an existing file (else it is refused with an InvalidArgumentError, before
        anything is written).
    q : array_like, shape (N, 6)
        Joint angles in radians, in the controller's order (base, shoulder, elbow, wrist 1-3).
    joint_speed : float
        ``v`` of every ``movej``, rad/s (the controllers' default is 1.05).
    joint_acceleration : float
        ``a`` of every ``movej``, rad/s^2 (the controllers' default is 1.4).
    pause : {"popup", "sleep"}
        A blocking popup per view (the operator continues after the capture), or
        ``sleep(dwell_s)``.
    dwell_s : float
        Seconds to wait at each view with ``pause="sleep"``.
    robot : str, optional
        The robot model's name, written in the header comment.
    """
    Q = _joints(q, None)
    if Q.shape[1] != 6:
        raise InvalidArgumentError(
            f"URScript runs on Universal Robots arms (6 joints); this plan has {Q.shape[1]}"
        )
    v, a = _positive(joint_speed, "joint_speed"), _positive(joint_acceleration, "joint_accel")
    if pause not in _PAUSES:
        raise InvalidArgumentError(f"pause: expected one of {_PAUSES}, got {pause!r}")
    dwell = _positive(dwell_s, "dwell_s")
    n = Q.shape[0]
    lines = [
        f"# handeye capture plan: {n} views{f' for {robot}' if robot else ''}.",
        "# movej through each view's joint angles (rad), then pause for the capture.",
        "def handeye_capture():",
    ]
    for i, qi in enumerate(Q):
        lines += [
            f'  textmsg("handeye: view {i + 1} of {n}")',
            f"  movej([{', '.join(_num(x) for x in qi)}], a={_num(a)}, v={_num(v)})",
            f'  popup("Capture view {i + 1} of {n}, then continue", "handeye", blocking=True)'
            if pause == "popup"
            else f"  sleep({_num(dwell)})",
        ]
    lines += ['  textmsg("handeye: all views captured")', "end", "handeye_capture()", ""]
    from handeye.io.output_folder import write_file

    return write_file(path, "\n".join(lines), overwrite)


def _yaml_dump(doc: dict[str, Any], header: str) -> str:
    import yaml

    return header + yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=99)


def write_plan_moveit(
    path: str | Path,
    q: ArrayLike | None,
    joint_names: Sequence[str],
    *,
    planning_group: str = "manipulator",
    robot: str | None = None,
    overwrite: bool = False,
) -> Path:
    """Write the plan as MoveIt joint waypoints (YAML, module docstring); returns the path.

    Parameters
    ----------
    path : str or Path
        The file, written all at once (through a file beside it).
    overwrite : bool
        Replace an existing file (else it is refused with an InvalidArgumentError, before
        anything is written).
    q : array_like, shape (N, n)
        Joint angles in radians.
    joint_names : sequence of str, length n
        The robot description's joint names, in the order of ``q``'s columns.
    planning_group : str
        The MoveIt planning group the joints belong to (``manipulator`` for Universal Robots'
        MoveIt configurations, ``panda_arm`` for the Panda's).
    robot : str, optional
        The robot model's name, stored with the waypoints.
    """
    Q = _joints(q, joint_names)
    names = [str(x) for x in joint_names]
    doc = {
        "format": "handeye-moveit-waypoints",
        "version": 1,
        "robot": robot,
        "planning_group": planning_group,
        "joint_unit": "rad",
        "joint_names": names,
        "waypoints": [
            {
                "name": f"view_{i:02d}",
                "index": i,
                "joint_values": {nm: float(x) for nm, x in zip(names, qi, strict=True)},
            }
            for i, qi in enumerate(Q)
        ],
    }
    header = "# handeye capture plan as MoveIt joint waypoints, in visiting order (radians).\n"
    from handeye.io.output_folder import write_file

    return write_file(path, _yaml_dump(doc, header), overwrite)


def trajectory_times(
    q: ArrayLike, joint_speed: float = 0.5, dwell_s: float = 2.0, lead_in_s: float = 5.0
) -> NDArray[np.float64]:
    """Arrival and departure time at each view (N, 2), seconds from the start (module docstring).

    Parameters
    ----------
    q : array_like, shape (N, n)
        Joint angles in radians.
    joint_speed : float
        Joint speed limit, rad/s: a move takes its largest joint change over this.
    dwell_s : float
        Seconds the arm holds each view for the capture.
    lead_in_s : float
        Seconds to reach the first view.
    """
    Q = _joints(q, None)
    v = _positive(joint_speed, "joint_speed")
    dwell, lead = _positive(dwell_s, "dwell_s"), _positive(lead_in_s, "lead_in_s")
    travel = np.max(np.abs(np.diff(Q, axis=0)), axis=1) / v if Q.shape[0] > 1 else np.zeros(0)
    arrive = lead + np.concatenate([[0.0], np.cumsum(travel + dwell)])
    return np.stack([arrive, arrive + dwell], axis=1)


def _duration(t: float) -> dict[str, int]:
    """builtin_interfaces/Duration of t seconds (nanoseconds rounded)."""
    ns = int(round(t * 1e9))
    return {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}


def write_plan_trajectory(
    path: str | Path,
    q: ArrayLike | None,
    joint_names: Sequence[str],
    *,
    joint_speed: float = 0.5,
    dwell_s: float = 2.0,
    lead_in_s: float = 5.0,
    frame_id: str = "",
    overwrite: bool = False,
) -> Path:
    """Write the plan as a ROS 2 ``trajectory_msgs/msg/JointTrajectory`` in YAML (module
    docstring); returns the path.

    Parameters
    ----------
    path : str or Path
        The file, written all at once (through a file beside it).
    overwrite : bool
        Replace an existing file (else it is refused with an InvalidArgumentError, before
        anything is written).
    q : array_like, shape (N, n)
        Joint angles in radians.
    joint_names : sequence of str, length n
        The controller's joint names, in the order of ``q``'s columns.
    joint_speed, dwell_s, lead_in_s : float
        Timing (:func:`trajectory_times`): rad/s, seconds, seconds.
    frame_id : str
        ``header.frame_id`` (empty by default, as joint trajectories need none).
    """
    Q = _joints(q, joint_names)
    times = trajectory_times(Q, joint_speed, dwell_s, lead_in_s)
    zeros = [0.0] * Q.shape[1]
    points = [
        {
            "positions": [float(x) for x in qi],
            "velocities": zeros,
            "time_from_start": _duration(t),
        }
        for qi, ts in zip(Q, times, strict=True)
        for t in ts
    ]
    doc = {
        "header": {"stamp": {"sec": 0, "nanosec": 0}, "frame_id": frame_id},
        "joint_names": [str(x) for x in joint_names],
        "points": points,
    }
    header = (
        "# handeye capture plan as a ROS 2 trajectory_msgs/msg/JointTrajectory: two points per\n"
        f"# view (arrive, leave after {dwell_s:g} s), joint speed limit {joint_speed:g} rad/s.\n"
    )
    from handeye.io.output_folder import write_file

    return write_file(path, _yaml_dump(doc, header), overwrite)
