"""``handeye plan``'s output: the options of the plan file's format and of the robot programs,
and the writer of each format (:data:`handeye.planning.export.PLAN_FORMATS`)."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import TYPE_CHECKING

from handeye.errors import InvalidArgumentError

if TYPE_CHECKING:
    import numpy as np

#: Formats that are robot programs: they need the joint angles of every view.
PROGRAMS = ("urscript", "moveit", "trajectory")


def add_output_arguments(p: argparse.ArgumentParser) -> None:
    """The option group "output"."""
    g = p.add_argument_group("output")
    g.add_argument(
        "-o",
        "--out",
        "--output",
        dest="output",
        metavar="FILE",
        default="plan.json",
        help="plan file (default plan.json; --output is the same option); its format from "
        "--format or the name: .json "
        "(flange poses in the robot base, metres, wxyz quaternion; camera poses in the board "
        "frame; joint angles in radians), .csv, .script (URScript), .moveit.yaml (MoveIt joint "
        "waypoints), .trajectory.yaml (ROS 2 trajectory_msgs/JointTrajectory)",
    )
    g.add_argument(
        "--format",
        choices=("json", "csv", "urscript", "moveit", "trajectory"),
        default=None,
        help="format of -o/--out, overriding its name's ending; urscript, moveit and "
        "trajectory need a robot (--robot or --urdf) and every view reachable",
    )
    g.add_argument(
        "--csv", default=None, help="also write the flange poses (and joints) as CSV to this path"
    )
    g.add_argument(
        "--overwrite",
        action="store_true",
        help="replace an existing -o/--out / --csv file (else it is refused before any work)",
    )
    g.add_argument(
        "--joint-speed",
        type=float,
        default=0.5,
        help="urscript / trajectory: joint speed limit, rad/s (default 0.5)",
    )
    g.add_argument(
        "--joint-acceleration",
        type=float,
        default=1.0,
        help="urscript: movej joint acceleration, rad/s^2 (default 1.0)",
    )
    g.add_argument(
        "--pause",
        choices=("popup", "sleep"),
        default="popup",
        help="urscript: at each view a blocking popup the operator closes after the capture "
        "(default), or sleep --dwell seconds",
    )
    g.add_argument(
        "--dwell",
        type=float,
        default=2.0,
        help="urscript (--pause sleep) / trajectory: seconds held at each view (default 2)",
    )
    g.add_argument(
        "--planning-group",
        default="manipulator",
        help="moveit: the MoveIt planning group of the joints (default manipulator)",
    )


def output_format(args: argparse.Namespace) -> str:
    """The format of -o/--output, checked before any work (a program needs a robot)."""
    import math

    from handeye.planning.export import plan_format

    fmt = plan_format(args.output, args.format)
    if fmt in PROGRAMS and args.robot is None and args.urdf is None:
        raise InvalidArgumentError(
            f"--format {fmt}: a robot program needs joint angles; give --robot or --urdf"
        )
    for name in ("joint_speed", "joint_acceleration", "dwell"):
        v = getattr(args, name)
        if not (math.isfinite(v) and v > 0):
            raise InvalidArgumentError(
                f"--{name.replace('_', '-')}: expected a number > 0, got {v}"
            )
    return fmt


def write_output(
    path: Path,
    fmt: str,
    args: argparse.Namespace,
    T_base_flange: np.ndarray,
    q: np.ndarray | None,
    json_fields: dict,
) -> None:
    """Write the plan to ``path`` in ``fmt``: flange poses (N, 4, 4) in the robot base, metres,
    and joint angles (N, J), radians; ``json_fields`` are write_plan_json's keywords."""
    from handeye.kinematics import get_robot
    from handeye.planning import robot_programs as rp
    from handeye.planning.export import write_plan_csv, write_plan_json

    names: tuple[str, ...] = () if args.robot is None else get_robot(args.robot).joint_names
    if fmt == "json":
        write_plan_json(path, T_base_flange, **json_fields)
    elif fmt == "csv":
        write_plan_csv(path, T_base_flange, q)
    elif fmt == "urscript":
        rp.write_plan_urscript(
            path, q, joint_speed=args.joint_speed, joint_acceleration=args.joint_acceleration,
            pause=args.pause, dwell_s=args.dwell, robot=json_fields.get("robot"),
        )  # fmt: skip
    elif fmt == "moveit":
        rp.write_plan_moveit(
            path, q, names, planning_group=args.planning_group,
            robot=json_fields.get("robot"),
        )  # fmt: skip
    else:
        rp.write_plan_trajectory(path, q, names, joint_speed=args.joint_speed, dwell_s=args.dwell)
