"""``handeye plan``: plan capture poses with the paper's star-polygon scheme, predict the
calibration error before the robot moves (Tsai's bound and a Monte-Carlo simulation), check the
robot can reach every view, and write the plan as JSON (and CSV). With --strategy optimal: the
views that minimise the predicted uncertainty of X for the robot (default ur5e); with --next
--dataset DIR: the next views to capture after those of a data set.

Frames: the board frame has its origin at the board centre and z along the board normal towards
the camera; poses are given as x y z qx qy qz qw (metres, unit quaternion in ROS's order;
--quat-order wxyz for scalar first).
Exit code 0, or 1 when a robot is given and some view stays unreachable (the plan file is
written either way, with null joint angles for those views)."""

from __future__ import annotations

import argparse

from handeye.cli import plan_optimal
from handeye.cli.args import (
    add_pose_argument,
    add_quat_order_argument,
    add_setup_argument,
    pose_from_text,
)
from handeye.cli.limit_options import add_limit_arguments
from handeye.cli.plan_export import add_output_arguments, output_format, write_output
from handeye.errors import HandEyeError, InvalidArgumentError


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "plan",
        help="plan capture poses (star-polygon scheme), predict their errors, write the plan",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    _star_arguments(p)
    _setup_arguments(p)
    _reach_arguments(p)
    _prediction_arguments(p)
    add_output_arguments(p)
    plan_optimal.add_arguments(p)
    add_limit_arguments(p)  # --next --dataset reads a data set's images and views
    return p


def _star_arguments(p: argparse.ArgumentParser) -> None:
    """The option group "the star plan"."""
    g = p.add_argument_group("the star plan")
    g.add_argument("--views", type=int, default=19, help="number of views N (default 19)")
    g.add_argument(
        "--radius",
        type=float,
        default=0.06,
        help="circumradius r of the star, metres (default 0.06)",
    )
    g.add_argument(
        "--distance",
        type=float,
        default=0.38,
        help="height |Pc| of the star's plane above the board centre, metres (default 0.38)",
    )
    g.add_argument(
        "--step",
        type=int,
        default=None,
        help="star step s, coprime with N (s = 1: polygon, 5 views s = 2: pentagram); default: "
        "the s minimising Tsai's translation bound at the default noise levels",
    )


def _setup_arguments(p: argparse.ArgumentParser) -> None:
    """The option group "the setup (rough values, e.g. from CAD)"."""
    g = p.add_argument_group("the setup (rough values, e.g. from CAD)")
    add_setup_argument(
        g, "eye_in_hand", "camera on the flange, or fixed camera and board on the flange"
    )
    add_pose_argument(
        g,
        "--board-pose",
        "eye-in-hand: board pose in the robot base T_base_target; eye-to-hand: board pose on the "
        "flange T_flange_target. Default eye-in-hand: the board flat on the table 0.5 m in front "
        "of the base (0.5 0 0 0 0 0 1); eye-to-hand: the simulator's default",
    )
    add_pose_argument(
        g,
        "--hand-eye",
        "rough hand-eye transform: T_flange_cam (eye-in-hand) or T_base_cam (eye-to-hand). "
        "Default: the simulator's default ground truth",
    )
    add_quat_order_argument(g)


def _reach_arguments(p: argparse.ArgumentParser) -> None:
    """The option group "reachability"."""
    g = p.add_argument_group("reachability")
    g.add_argument(
        "--robot",
        default=None,
        help="robot model for inverse kinematics: ur5e or panda (default: none, no check)",
    )
    g.add_argument(
        "--urdf",
        default=None,
        metavar="FILE",
        help="the robot from its URDF instead of --robot, with --base-frame and --flange-frame. "
        "A chain equal to the built-in UR5e uses its closed-form IK, any other the numerical IK",
    )
    g.add_argument(
        "--base-frame",
        "--base-link",
        dest="base_link",
        metavar="FRAME",
        default=None,
        help="--urdf: the link the flange poses are given in (e.g. base_link; --base-link is the "
        "same option)",
    )
    g.add_argument(
        "--flange-frame",
        "--tip-link",
        dest="tip_link",
        metavar="FRAME",
        default=None,
        help="--urdf: the flange link (e.g. tool0 for a Universal Robots arm; --tip-link is the "
        "same option)",
    )
    g.add_argument(
        "--adapt",
        action="store_true",
        help="if a view is unreachable, try other star centres (see --centre-search) and then "
        "smaller radii until every view is reachable",
    )
    g.add_argument(
        "--min-radius",
        type=float,
        default=None,
        help="smallest radius --adapt may use, metres (default radius / 4)",
    )
    g.add_argument(
        "--shrink",
        type=float,
        default=0.8,
        help="factor between successive radii tried by --adapt, in (0, 1) (default 0.8)",
    )
    g.add_argument(
        "--centre-search",
        type=float,
        default=0.0,
        help="half-width of the square of star centres on the board tried by --adapt, metres "
        "(default 0: keep the board centre)",
    )


def _prediction_arguments(p: argparse.ArgumentParser) -> None:
    """The option group "error prediction"."""
    g = p.add_argument_group("error prediction")
    g.add_argument(
        "--trials",
        type=int,
        default=200,
        help="Monte-Carlo trials (simulated captures), 0 to skip (default 200)",
    )
    g.add_argument("--seed", type=int, default=0, help="random seed of the simulation (default 0)")
    g.add_argument(
        "--method", default="tsai", help="solver for the Monte-Carlo prediction (default tsai)"
    )
    g.add_argument(
        "--pairs",
        choices=("all", "consecutive"),
        default="all",
        help="view pairing of the solver: every pair or consecutive views (default all)",
    )
    g.add_argument(
        "--compare-random",
        action="store_true",
        help="also predict the paper's random baseline (scheme one) with the same N and |Pc|",
    )
    g.add_argument(
        "--cam-rot-deg",
        type=float,
        default=0.05,
        help="camera pose noise, rotation std per axis in degrees (default 0.05)",
    )
    g.add_argument(
        "--cam-trans-mm",
        type=float,
        default=0.5,
        help="camera pose noise, translation std per axis in mm (default 0.5)",
    )
    g.add_argument(
        "--robot-rot-deg",
        type=float,
        default=0.01,
        help="robot pose noise, rotation std per axis in degrees (default 0.01)",
    )
    g.add_argument(
        "--robot-trans-mm",
        type=float,
        default=0.1,
        help="robot pose noise, translation std per axis in mm (default 0.1)",
    )


def _mc_line(label: str, mc) -> str:
    import numpy as np

    return (
        f"{label:<22} rotation median {np.degrees(mc.rot_median_rad):.4f} deg, 95% "
        f"{np.degrees(mc.rot_p95_rad):.4f} deg; translation median "
        f"{1e3 * mc.trans_median_m:.3f} mm, 95% {1e3 * mc.trans_p95_m:.3f} mm"
        + (f" ({mc.n_failed} degenerate trials)" if mc.n_failed else "")
    )


def _print_prediction(pred, args: argparse.Namespace) -> dict:
    """Print the plan's predicted errors; returns them as the plan file's ``prediction``."""
    import numpy as np

    b = pred.bound
    print(
        f"\nTsai bound (eq. 5-6): rotation {np.degrees(b.rot_sigma_rad):.4f} deg, translation "
        f"{1e3 * b.trans_sigma_m:.3f} mm (cond(A) {np.median(b.cond_A):.3g})"
    )
    prediction = {
        "tsai_rot_sigma_deg": float(np.degrees(b.rot_sigma_rad)),
        "tsai_trans_sigma_mm": float(1e3 * b.trans_sigma_m),
    }
    if pred.monte_carlo is not None:
        mc = pred.monte_carlo
        print(f"Monte Carlo ({args.trials} trials, {args.method}, pairs {args.pairs}, seed "
              f"{args.seed}):")  # fmt: skip
        print(_mc_line("  star plan", mc))
        prediction.update(
            mc_trials=args.trials,
            mc_method=args.method,
            mc_seed=args.seed,
            mc_rot_median_deg=float(np.degrees(mc.rot_median_rad)),
            mc_rot_p95_deg=float(np.degrees(mc.rot_p95_rad)),
            mc_trans_median_mm=float(1e3 * mc.trans_median_m),
            mc_trans_p95_mm=float(1e3 * mc.trans_p95_m),
        )
    if pred.random_monte_carlo is not None:
        br = pred.random_bound
        print(_mc_line("  random baseline", pred.random_monte_carlo))
        print(
            f"  random baseline Tsai bound: rotation {np.degrees(br.rot_sigma_rad):.4f} deg, "
            f"translation {1e3 * br.trans_sigma_m:.3f} mm"
        )
    return prediction


def _pose_words(T) -> list[float]:
    """A pose as the command line takes it: x y z (metres) qx qy qz qw."""
    from handeye.io.ros import quat_xyzw_from_transform

    return [*(float(v) for v in T[:3, 3]), *quat_xyzw_from_transform(T)]


def _parameters(plan, noise, args: argparse.Namespace, X, Y) -> dict:
    """The plan file's ``parameters``: the star as planned, the setup's poses it was planned
    for (as --hand-eye and --board-pose take them: x y z qx qy qz qw) and the noise assumed."""
    return {
        "hand_eye_xyz_quat_xyzw": _pose_words(X),
        "board_pose_xyz_quat_xyzw": _pose_words(Y),
        "views": args.views,
        "radius_m": float(plan.radius),
        "requested_radius_m": args.radius,
        "distance_m": args.distance,
        "step": int(plan.step),
        "centre_m": [float(c) for c in plan.centre_m],
        "noise": {
            "cam_rot_deg": noise.cam_rot_deg,
            "cam_trans_mm": noise.cam_trans_mm,
            "robot_rot_deg": noise.robot_rot_deg,
            "robot_trans_mm": noise.robot_trans_mm,
        },
    }


def run(args: argparse.Namespace) -> int:
    import numpy as np

    from handeye.planning import (
        default_plan_ground_truth,
        describe_motions,
        predict_plan,
        star_plan,
    )
    from handeye.simulation import NoiseModel

    for flag in ("board_pose", "hand_eye"):
        option = "--" + flag.replace("_", "-")
        setattr(args, flag, pose_from_text(getattr(args, flag), args.quat_order, option))
    _check_args(args)
    plan_optimal.check_arguments(args)
    fmt = output_format(args)
    args.robot = _robot(args)
    outputs = _output_files(args)

    def write(F, T, q, robot, parameters, prediction, setup=None):
        _write_outputs(outputs, fmt, args, F, T, q, robot, parameters, prediction, setup)

    if args.next:
        return plan_optimal.run_next(args, write)
    if args.strategy == "optimal":
        return plan_optimal.run_optimal(args, write)
    noise = NoiseModel(
        args.cam_rot_deg, args.cam_trans_mm, args.robot_rot_deg, args.robot_trans_mm
    )
    X0, Y0 = default_plan_ground_truth(args.setup)
    X = X0 if args.hand_eye is None else args.hand_eye
    Y = Y0 if args.board_pose is None else args.board_pose
    plan = star_plan(
        args.views, args.radius, args.distance, X, Y, setup=args.setup, step=args.step,
        robot=args.robot, adapt=args.adapt, min_radius=args.min_radius, shrink=args.shrink,
        centre_search_m=args.centre_search,
    )  # fmt: skip
    T = plan.T_target_cam
    print(
        f"handeye plan: star {{{args.views}/{plan.step}}}, r = {1e3 * plan.radius:.1f} mm, "
        f"|Pc| = {1e3 * args.distance:.1f} mm, {args.setup}"
    )
    print(
        f"noise (std per axis): camera {noise.cam_rot_deg} deg / {noise.cam_trans_mm} mm, "
        f"robot {noise.robot_rot_deg} deg / {noise.robot_trans_mm} mm"
    )
    print("\nmotions between consecutive views:")
    print(describe_motions(T, X).describe())
    pred = predict_plan(
        T, noise, X, Y, setup=args.setup, trials=args.trials,
        rng=np.random.default_rng(args.seed), method=args.method, pairs=args.pairs,
        compare_random=args.compare_random, distance=args.distance,
    )  # fmt: skip
    prediction = _print_prediction(pred, args)
    if plan.reach is not None:
        print("\n" + plan.reach.describe())
    _write_outputs(
        outputs, fmt, args, plan.T_base_flange, T, plan.q,
        None if plan.reach is None else plan.reach.robot, _parameters(plan, noise, args, X, Y),
        prediction,
    )  # fmt: skip
    return 0 if plan.reachable else 1


def _write_outputs(
    outputs, fmt, args, T_base_flange, T_target_cam, q, robot, parameters, prediction, setup=None
) -> None:
    """Write the plan in ``fmt`` (and the CSV) all at once: the files of ``outputs``
    (:class:`~handeye.io.output_folder.OutputFiles`, checked before the work) placed together."""
    from handeye.planning import write_plan_csv

    try:
        with outputs as staged:
            json_fields = dict(
                T_target_cam=T_target_cam, q=q, setup=setup or args.setup, robot=robot,
                parameters=parameters, prediction=prediction,
            )  # fmt: skip
            write_output(staged[0], fmt, args, T_base_flange, q, json_fields)
            if args.csv:
                write_plan_csv(staged[1], T_base_flange, q)
    except OSError as exc:
        raise HandEyeError(f"writing the plan failed ({exc.strerror or exc})") from None
    print(f"\nwrote {args.output} ({fmt})")
    if args.csv:
        print(f"wrote {args.csv}")
    _warn_below_base(T_base_flange, setup or args.setup, args.quat_order)


def _warn_below_base(T_base_flange, setup: str, quat_order: str) -> None:
    """Eye-in-hand: say when flange poses lie below the robot base's xy plane (z < 0, metres):
    under the table for a robot standing on one, as when the board pose's quaternion was typed
    in the other order (a board facing down puts the camera beneath it)."""
    import numpy as np

    if setup != "eye_in_hand":
        return
    below = int(np.count_nonzero(np.asarray(T_base_flange)[:, 2, 3] < 0.0))
    if below:
        print(
            f"warning: {below} of {len(T_base_flange)} flange poses lie below the robot base's "
            "xy plane (z < 0): under the table for a robot standing on one; check --board-pose "
            f"and --hand-eye (x y z qx qy qz qw, --quat-order {quat_order})"
        )


def _output_files(args: argparse.Namespace):
    """-o and --csv checked before any work: writable, absent unless --overwrite, not an input
    (--dataset, --urdf) even with it."""
    from handeye.io.output_folder import OutputFiles

    paths = [(args.output, "-o/--out")] + ([(args.csv, "--csv")] if args.csv else [])
    named = (("--dataset", args.dataset), ("--urdf", args.urdf))
    return OutputFiles(paths, args.overwrite, inputs=[(k, v) for k, v in named if v])


#: Float options and whether they must be > 0 (True) or >= 0 (False); all must be finite.
_FLOAT_OPTIONS = {
    "radius": True, "distance": True, "min_radius": True, "shrink": True, "centre_search": False,
    "cam_rot_deg": False, "cam_trans_mm": False, "robot_rot_deg": False, "robot_trans_mm": False,
}  # fmt: skip


def _check_args(args: argparse.Namespace) -> None:
    """Every numeric option in range, and the prediction's cost within the planning limits."""
    import math

    from handeye.geometry.checks import MM_SUSPECT_M
    from handeye.planning.limits import check_plan_cost

    for name, positive in _FLOAT_OPTIONS.items():
        v = getattr(args, name)
        flag = "--" + name.replace("_", "-")
        if v is not None and not (math.isfinite(v) and (v > 0 if positive else v >= 0)):
            raise InvalidArgumentError(
                f"{flag}: expected a finite number {'> 0' if positive else '>= 0'}, got {v}"
            )
    if args.distance > MM_SUSPECT_M:
        raise InvalidArgumentError(
            f"--distance: {args.distance} m is implausibly far for a calibration board (more "
            f"than {MM_SUSPECT_M:g} m); the unit is metres: millimetres given?"
        )
    if not args.shrink < 1:
        raise InvalidArgumentError(f"--shrink: expected a factor in (0, 1), got {args.shrink}")
    for name in ("trials", "seed"):
        if getattr(args, name) < 0:
            raise InvalidArgumentError(f"--{name}: expected 0 or more, got {getattr(args, name)}")
    check_plan_cost(args.views, args.trials, args.pairs, args.compare_random)


def _robot(args: argparse.Namespace):
    """The robot of --robot, or the chain of --urdf between --base-frame and --flange-frame."""
    if args.urdf is None:
        if args.base_link is not None or args.tip_link is not None:
            raise InvalidArgumentError("--base-frame and --flange-frame go with --urdf FILE")
        return args.robot
    if args.robot is not None:
        raise InvalidArgumentError("give either --robot or --urdf, not both")
    if args.base_link is None or args.tip_link is None:
        raise InvalidArgumentError(
            "--urdf: name the chain with --base-frame and --flange-frame (e.g. base_link, tool0)"
        )
    from handeye.kinematics import load_urdf

    robot = load_urdf(args.urdf, args.base_link, args.tip_link)
    print(f"robot from URDF: {robot.description}")
    return robot
