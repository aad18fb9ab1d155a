"""Forward and inverse kinematics of serial arms, for checking that a capture plan is reachable.

Everything here is pure numpy. The arms the planner targets are described completely by their
manufacturers' published Denavit-Hartenberg tables (:mod:`.robots`), and the two solvers needed
are short: the Universal Robots closed form (:mod:`.ur_analytic`) and a damped least-squares
solver (:mod:`.numeric_ik`). Libraries such as ``roboticstoolbox-python`` or ``ikpy`` would add
heavy dependencies (spatialmath, swift, matplotlib, compiled extensions, URDF parsing) for no
gain in accuracy, and would bring their own frame and unit conventions that we would have to
translate.

* :mod:`.robots`: :class:`RobotModel` (DH table, joint limits, flange), :data:`UR5E`,
  :data:`PANDA`;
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
from handeye.kinematics.robots import PANDA, UR5E, RobotModel, get_robot, known_robots

__all__ = [
    "PANDA",
    "UR5E",
    "IKResult",
    "ReachabilityReport",
    "RobotModel",
    "forward_kinematics",
    "geometric_jacobian",
    "get_robot",
    "inverse_kinematics",
    "is_reachable",
    "known_robots",
    "solve_ik",
    "within_joint_limits",
]
