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
* :func:`plan_optimal`: the views that minimise the predicted covariance of X (optimal
  experimental design on the ML refiner's noise model), from :func:`candidate_pool`'s visible,
  clear, reachable poses, in a short capture order; :func:`next_best_views`: the views that
  most reduce it after those captured so far;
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
from handeye.planning.candidates import (
    BoardModel,
    CandidatePool,
    Clearance,
    PoseRange,
    candidate_pool,
    sees_board,
)
from handeye.planning.design import CRITERIA, Selection, criterion, greedy_exchange, x_covariance
from handeye.planning.export import (
    PlanFile,
    read_plan_csv,
    read_plan_json,
    write_plan_csv,
    write_plan_json,
)
from handeye.planning.flange import camera_poses_from_flange, flange_poses_from_camera
from handeye.planning.next_view import NextViews, camera_model_from_dict, next_best_views
from handeye.planning.optimal import DesignNoise, OptimalPlan, plan_optimal, x_sigmas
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
from handeye.planning.route import Route, joint_travel, short_route
from handeye.planning.star import default_step, plan_star, star_rotation_angle, valid_steps
from handeye.planning.star_plan import (
    PlanPrediction,
    StarPlanResult,
    default_plan_ground_truth,
    predict_plan,
    star_plan,
)

__all__ = [
    "CRITERIA",
    "PANDA",
    "RANDOM_BASELINES",
    "UR5E",
    "BoardModel",
    "CandidatePool",
    "Clearance",
    "DesignNoise",
    "IKResult",
    "MonteCarloPrediction",
    "MotionDescriptors",
    "NextViews",
    "OptimalPlan",
    "PinholeCamera",
    "PlanFile",
    "PlanPrediction",
    "PoseRange",
    "ReachabilityReport",
    "ReachablePlan",
    "RobotModel",
    "Route",
    "Selection",
    "StarPlanResult",
    "TsaiBound",
    "board_in_view",
    "camera_model_from_dict",
    "camera_poses_from_flange",
    "candidate_pool",
    "criterion",
    "default_plan_ground_truth",
    "default_step",
    "describe_motions",
    "describe_unreachable",
    "flange_poses_from_camera",
    "forward_kinematics",
    "get_robot",
    "greedy_exchange",
    "hand_motions",
    "inverse_kinematics",
    "is_reachable",
    "joint_travel",
    "known_robots",
    "next_best_views",
    "plan_optimal",
    "plan_star",
    "predict_monte_carlo",
    "predict_plan",
    "random_baseline",
    "reachable_star_plan",
    "read_plan_csv",
    "read_plan_json",
    "sees_board",
    "shift_plan",
    "short_route",
    "solve_ik",
    "star_plan",
    "star_rotation_angle",
    "tsai_bound",
    "valid_steps",
    "write_plan_csv",
    "write_plan_json",
    "x_covariance",
    "x_sigmas",
]
