"""Forward and inverse kinematics of serial arms, for checking that a capture plan is reachable.

The kinematics are pure numpy. The built-in arms are described completely by their
manufacturers' published Denavit-Hartenberg tables (:mod:`.robots`), and the two solvers needed
are short: the Universal Robots closed form (:mod:`.ur_analytic`) and a damped least-squares
solver (:mod:`.numeric_ik`). Any other arm comes from its URDF (:mod:`.urdf`, read by the
package's own URDF reader, no extra), and the chain it describes runs through
the same numpy kinematics and solvers (the UR closed form where the chain equals a built-in UR
model).

* :mod:`.robots`: :class:`Robot` (what every model offers), :class:`RobotModel` (DH table,
  joint limits, flange), :data:`UR5E`, :data:`PANDA`;
* :mod:`.urdf`: :func:`load_urdf`, a :class:`UrdfRobot` from a URDF's base and tip links;
* :mod:`.forward`: :func:`forward_kinematics`, :func:`geometric_jacobian`,
  :func:`within_joint_limits`;
* :mod:`.inverse`: :func:`solve_ik` (one pose, an :class:`IKResult`), :func:`inverse_kinematics`,
  :func:`is_reachable` (a plan, a :class:`ReachabilityReport`).

Frames and units: ``T_base_flange`` is the pose of the flange in the robot base (frame 0 of the
DH table), in metres; joint angles ``q`` in radians.
"""

from handeye.kinematics.forward import forward_kinematics, geometric_jacobian, within_joint_limits
from handeye.kinematics.ik_common import IKResult
from handeye.kinematics.inverse import (
    ReachabilityReport,
    inverse_kinematics,
    is_reachable,
    solve_ik,
)
from handeye.kinematics.robots import PANDA, UR5E, Robot, RobotModel, get_robot, known_robots
from handeye.kinematics.urdf import UrdfRobot, load_urdf

__all__ = [
    "PANDA",
    "UR5E",
    "IKResult",
    "ReachabilityReport",
    "Robot",
    "RobotModel",
    "UrdfRobot",
    "forward_kinematics",
    "geometric_jacobian",
    "get_robot",
    "inverse_kinematics",
    "is_reachable",
    "known_robots",
    "load_urdf",
    "solve_ik",
    "within_joint_limits",
]
