"""``handeye plan --strategy optimal`` and ``handeye plan --next --dataset DIR``: the options, and
the runs that print the predicted uncertainty of X and write the plan file.

Optimal: the ``--views`` capture poses that minimise the predicted covariance of X
(:func:`handeye.planning.plan_optimal`) for the robot (default ur5e), in a short capture order.
Next: the ``--k`` poses that most reduce it after the views of a data set
(:func:`handeye.planning.next_best_views`), best first. Both write the plan JSON (and ``--csv``)
with the flange poses, camera poses, joint angles and the predicted standard deviations.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from handeye.errors import InvalidArgumentError


def add_arguments(p: argparse.ArgumentParser) -> None:
    """The option group "optimal design and next-best view"."""
    g = p.add_argument_group(
        "optimal design (--strategy optimal) and next-best view (--next --dataset DIR)"
    )
    g.add_argument(
        "--strategy",
        choices=("star", "optimal"),
        default="star",
        help="star: the paper's star-polygon scheme (default); optimal: the views that minimise "
        "the predicted covariance of X under the ML refiner's noise model, for --robot "
        "(default ur5e), ordered for a short joint-space path",
    )
    g.add_argument(
        "--next",
        action="store_true",
        help="propose the next --k views for the data set --dataset (views captured so far)",
    )
    g.add_argument("--dataset", default=None, help="data set folder or file for --next")
    g.add_argument("--k", type=int, default=5, help="views --next proposes (default 5)")
    g.add_argument(
        "--criterion",
        choices=("A", "D", "E"),
        default="A",
        help="A: trace (rotation weighed at the mean distance), D: log det, E: largest "
        "eigenvalue of the covariance of X (default A)",
    )
    g.add_argument(
        "--pool", type=int, default=300, help="candidate poses to choose from (default 300)"
    )
    g.add_argument(
        "--distance-range",
        type=float,
        nargs=2,
        default=(0.3, 0.55),
        metavar=("NEAR", "FAR"),
        help="camera-board distances of the candidates, metres (default 0.3 0.55)",
    )
    g.add_argument(
        "--max-tilt",
        type=float,
        default=40.0,
        help="largest angle of the candidates' view from the board normal, degrees (default 40)",
    )
    g.add_argument(
        "--pixel-px",
        type=float,
        default=0.2,
        help="image-point noise the design assumes, pixels per axis (default 0.2); the robot "
        "noise is --robot-rot-deg / --robot-trans-mm",
    )


def check_arguments(args: argparse.Namespace) -> None:
    """The optimal and next-best-view options in range, before any work."""
    import math

    if args.next and not args.dataset:
        raise InvalidArgumentError("--next: give the views captured so far with --dataset DIR")
    if args.dataset and not args.next:
        raise InvalidArgumentError("--dataset: only used with --next")
    if args.k < 1:
        raise InvalidArgumentError(f"--k: expected 1 or more proposals, got {args.k}")
    if args.pool < 1:
        raise InvalidArgumentError(f"--pool: expected 1 or more candidates, got {args.pool}")
    if args.strategy == "optimal" and not args.next and not (3 <= args.views <= args.pool):
        raise InvalidArgumentError(
            f"--views: expected 3 <= views <= --pool ({args.pool}), got {args.views}"
        )
    if not (math.isfinite(args.pixel_px) and args.pixel_px > 0):
        raise InvalidArgumentError(f"--pixel-px: expected a number > 0, got {args.pixel_px}")


def _design(args: argparse.Namespace) -> dict[str, Any]:
    """The design options shared by both runs, as keyword arguments."""
    from handeye.cli.progress import make_progress
    from handeye.planning.candidates import PoseRange
    from handeye.planning.optimal import DesignNoise

    return {
        "robot": args.robot or "ur5e",
        "setup": args.setup,
        "criterion": args.criterion,
        "pool_size": args.pool,
        "poses": PoseRange(tuple(args.distance_range), args.max_tilt),
        "noise": DesignNoise(args.pixel_px, args.robot_rot_deg, args.robot_trans_mm),
        "rng": args.seed,
        "progress": make_progress(False),
    }


def _noise_line(args: argparse.Namespace) -> str:
    return (
        f"assumed noise (std per axis): image points {args.pixel_px:g} px, robot "
        f"{args.robot_rot_deg:g} deg / {args.robot_trans_mm:g} mm (--pixel-px, --robot-rot-deg, "
        "--robot-trans-mm)"
    )


def _parameters(args: argparse.Namespace, kind: str) -> dict[str, Any]:
    return {
        "strategy": kind,
        "criterion": args.criterion,
        "pool": args.pool,
        "distance_range_m": list(args.distance_range),
        "max_tilt_deg": args.max_tilt,
        "seed": args.seed,
        "noise": {
            "pixel_px": args.pixel_px,
            "robot_rot_deg": args.robot_rot_deg,
            "robot_trans_mm": args.robot_trans_mm,
        },
    }


def run_optimal(args: argparse.Namespace, write) -> int:
    """Plan, print and write the optimal design; ``write(F, T, q, robot, params, pred)``."""
    from handeye.planning import default_plan_ground_truth
    from handeye.planning.optimal import plan_optimal

    X0, Y0 = default_plan_ground_truth(args.setup)
    X = X0 if args.hand_eye is None else args.hand_eye
    Y = Y0 if args.board_pose is None else args.board_pose
    plan = plan_optimal(args.views, X_guess=X, Y_guess=Y, **_design(args))
    print(f"handeye plan: optimal design of {args.views} views for {plan.robot}, {args.setup}")
    print(_noise_line(args))
    print(plan.describe())
    params = {"views": args.views, **_parameters(args, "optimal")}
    write(plan.T_base_flange, plan.T_target_cam, plan.q, plan.robot, params, plan.prediction())
    return 0


def _views_so_far(path: str, seed: int):
    """The data set, its flange and board poses, camera and target for the planner."""
    import numpy as np

    from handeye.io import load_dataset
    from handeye.pipeline.inputs import load_inputs
    from handeye.planning.next_view import camera_model_from_dict
    from handeye.vision.targets import target_from_dict

    ds = load_dataset(Path(path))
    inputs = load_inputs(ds, "auto", seed, None)
    notes = []
    camera = None
    if ds.camera is not None and ds.camera.get("image_size") is not None:
        camera = camera_model_from_dict(ds.camera)
    elif inputs.viewset is not None:
        vs = inputs.viewset
        cam = {"K": vs.K, "dist": np.asarray(vs.intrinsics.dist), "image_size": vs.image_size}
        camera = camera_model_from_dict(cam)
    else:
        notes.append("no camera with an image size in the data set: the simulator's camera")
    target = None
    if ds.target is not None:
        target = target_from_dict(ds.target)
    else:
        notes.append("no target in the data set: the simulator's 5 x 8 chessboard")
    return ds, inputs, camera, target, notes


def run_next(args: argparse.Namespace, write) -> int:
    """Propose, print and write the next-best views of ``--dataset``."""
    from handeye.planning.next_view import next_best_views

    ds, inputs, camera, target, notes = _views_so_far(args.dataset, args.seed)
    design = _design(args)
    design["setup"] = ds.setup
    v = inputs.views
    nv = next_best_views(
        v.T_base_flange, v.T_cam_target, args.k, target=target, camera=camera, **design
    )
    print(
        f"handeye plan --next: {len(inputs.views)} views of {ds.name} so far, "
        f"{len(nv.T_base_flange)} proposals for {nv.pool.robot}, {ds.setup}"
    )
    print(_noise_line(args))
    for n in notes:
        print(f"note: {n}")
    print(nv.pool.describe())
    print("\n".join(nv.describe()))
    pred = {
        "criterion": nv.criterion,
        "criterion_values": [float(v) for v in nv.criterion_values],
        "sigma_rot_deg_after_each": nv.sigma_rot_deg.tolist(),
        "sigma_trans_mm_after_each": nv.sigma_trans_mm.tolist(),
    }
    params = {"dataset": str(args.dataset), "k": args.k, **_parameters(args, "next")}
    write(nv.T_base_flange, nv.T_target_cam, nv.q, nv.pool.robot, params, pred, ds.setup)
    return 0
