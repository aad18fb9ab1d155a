"""Capture-pose planning: pose plans, error prediction and reachability.

* :func:`plan_star`: the paper's star-polygon scheme (camera poses ``T_target_cam`` over the
  board); :func:`random_baseline`: the paper's random "scheme one";
* :func:`flange_poses_from_camera`: the robot poses of a plan, eye-in-hand or eye-to-hand;
* :func:`tsai_bound`, :func:`predict_monte_carlo`, :func:`describe_motions`: a plan's predicted
  errors before the robot moves;
* :func:`reachable_star_plan`: robot reachability through :mod:`handeye.kinematics`, shrinking
  the radius or moving the centre until a plan is reachable (the robot models and kinematics are
  re-exported here);
* :func:`star_plan`, :func:`predict_plan`: a whole plan for a ground truth (default
  :func:`default_plan_ground_truth`) and its predicted errors, as ``handeye plan`` makes it;
* :func:`write_plan_json`, :func:`write_plan_csv` and their readers.
"""

from handeye.kinematics import (
    PANDA,
    UR5E,
    IKResult,
    ReachabilityReport,
    RobotModel,
    forward_kinematics,
    get_robot,
    inverse_kinematics,
    is_reachable,
    known_robots,
    solve_ik,
)
from handeye.planning.baseline import (
    RANDOM_BASELINES,
    PinholeCamera,
    board_in_view,
    random_baseline,
)
from handeye.planning.export import (
    PlanFile,
    read_plan_csv,
    read_plan_json,
    write_plan_csv,
    write_plan_json,
)
from handeye.planning.flange import camera_poses_from_flange, flange_poses_from_camera
from handeye.planning.predict import (
    MonteCarloPrediction,
    MotionDescriptors,
    TsaiBound,
    describe_motions,
    hand_motions,
    predict_monte_carlo,
    tsai_bound,
)
from handeye.planning.reach import (
    ReachablePlan,
    describe_unreachable,
    reachable_star_plan,
    shift_plan,
)
from handeye.planning.star import default_step, plan_star, star_rotation_angle, valid_steps
from handeye.planning.star_plan import (
    PlanPrediction,
    StarPlanResult,
    default_plan_ground_truth,
    predict_plan,
    star_plan,
)

__all__ = [
    "PANDA",
    "RANDOM_BASELINES",
    "UR5E",
    "IKResult",
    "MonteCarloPrediction",
    "MotionDescriptors",
    "PinholeCamera",
    "PlanFile",
    "PlanPrediction",
    "ReachabilityReport",
    "ReachablePlan",
    "RobotModel",
    "StarPlanResult",
    "TsaiBound",
    "board_in_view",
    "camera_poses_from_flange",
    "default_plan_ground_truth",
    "default_step",
    "describe_motions",
    "describe_unreachable",
    "flange_poses_from_camera",
    "forward_kinematics",
    "get_robot",
    "hand_motions",
    "inverse_kinematics",
    "is_reachable",
    "known_robots",
    "plan_star",
    "predict_monte_carlo",
    "predict_plan",
    "random_baseline",
    "reachable_star_plan",
    "read_plan_csv",
    "read_plan_json",
    "shift_plan",
    "solve_ik",
    "star_plan",
    "star_rotation_angle",
    "tsai_bound",
    "valid_steps",
    "write_plan_csv",
    "write_plan_json",
]
