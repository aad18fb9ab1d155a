"""``handeye demo``: simulate a capture with exact ground truth and compare every closed form
against the truth; then render the capture's images (a chessboard seen through a distorted
pinhole camera, blurred, with sensor noise), write them with the robot poses as a native data
set, and run the ``handeye calibrate`` pipeline on it exactly as a user would (detection,
intrinsics, every closed form, refinement, spread and leave-one-view-out error in pixels, result
files and HTML report). Then the same capture is recorded as a small ROS 2 bag (stop-and-go
motion on /tf, images and camera_info; see :mod:`handeye.cli.demo_bag`) and calibrated from the
bag. Ends with both runs' error of the chosen method against the truth and where the report was
written."""

from __future__ import annotations

import argparse
import time
import warnings
from pathlib import Path
from typing import TYPE_CHECKING

from handeye.cli.args import add_setup_argument
from handeye.errors import HandEyeError, InvalidArgumentError, ResultCheckWarning
from handeye.setup import Setup

if TYPE_CHECKING:
    import numpy as np


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "demo",
        help="simulate a capture and compare every solver against the ground truth",
        description=__doc__,
    )
    p.add_argument("--views", type=int, default=15, help="number of views (default 15)")
    add_setup_argument(
        p,
        "both",
        "which setup to simulate (default both; the first is calibrated end to end)",
        extra=("both",),
    )
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument(
        "--out",
        type=Path,
        default=Path("out") / "demo",
        help="output folder of the calibrated data set and its report (default out/demo; "
        "written all at once at the end)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the output folder of an earlier handeye run (as a whole); a folder "
        "holding files no handeye run wrote is refused, naming them",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    p.add_argument(
        "--cam-rot-deg",
        type=float,
        default=0.05,
        help="camera pose noise, rotation std per axis in degrees (default 0.05)",
    )
    p.add_argument(
        "--cam-trans-mm",
        type=float,
        default=0.5,
        help="camera pose noise, translation std per axis in mm (default 0.5)",
    )
    p.add_argument(
        "--robot-rot-deg",
        type=float,
        default=0.01,
        help="robot pose noise, rotation std per axis in degrees (default 0.01)",
    )
    p.add_argument(
        "--robot-trans-mm",
        type=float,
        default=0.1,
        help="robot pose noise, translation std per axis in mm (default 0.1)",
    )
    return p


def run(args: argparse.Namespace) -> int:

    from handeye.io.output_folder import OutputFolder

    if args.views < 3:
        raise InvalidArgumentError(f"--views: need at least 3 views, got {args.views}")
    if args.seed < 0:
        raise InvalidArgumentError(f"--seed: expected 0 or more, got {args.seed}")
    with OutputFolder(args.out, overwrite=args.overwrite) as folder:
        return _simulate_and_calibrate(args, folder)


def _simulate_and_calibrate(args: argparse.Namespace, folder: Path) -> int:
    """Every closed form against the truth on simulated poses, then the end-to-end run."""
    import numpy as np

    from handeye.calibration import calibrate
    from handeye.geometry.se3 import pose_distance
    from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
    from handeye.solvers.registry import SOLVERS

    rng = np.random.default_rng(args.seed)
    noise = NoiseModel(
        args.cam_rot_deg, args.cam_trans_mm, args.robot_rot_deg, args.robot_trans_mm
    )
    setups = tuple(Setup) if args.setup == "both" else (Setup(args.setup),)
    print(f"handeye demo: {args.views} simulated views, seed {args.seed}")
    print(
        f"noise (std per axis): camera {noise.cam_rot_deg} deg / {noise.cam_trans_mm} mm, "
        f"robot {noise.robot_rot_deg} deg / {noise.robot_trans_mm} mm"
    )
    captures = {}
    for setup in setups:
        cap = simulate_capture(random_camera_poses(args.views, rng), rng, setup, noise)
        captures[setup] = cap
        print(f"\n{setup}: error of {setup.x_frame} against the ground truth")
        print(
            f"{'method':<11} {'rot_err_deg':>11} {'trans_err_mm':>12} "
            f"{'spread_deg':>10} {'spread_mm':>9} {'time_ms':>8}"
        )
        for name in SOLVERS:
            t0 = time.perf_counter()
            with warnings.catch_warnings():
                # The end-to-end run below names suspect views itself, once; the table does not.
                warnings.simplefilter("ignore", ResultCheckWarning)
                res = calibrate(cap.T_base_flange, cap.T_cam_target, setup, name)
            dt = 1e3 * (time.perf_counter() - t0)
            ang, dist = pose_distance(res.X, cap.X_true)
            print(
                f"{name:<11} {np.degrees(ang):>11.4f} {1e3 * dist:>12.3f} "
                f"{res.spread_deg:>10.4f} {res.spread_mm:>9.3f} {dt:>8.2f}"
            )
    print(
        "\nspread = RMS deviation of the per-view estimates of the constant transform "
        f"({' or '.join(s.y_frame for s in Setup)})."
    )
    return _end_to_end(args, setups[0], rng, folder)


def _visible_views(n: int, rng: np.random.Generator, measure) -> np.ndarray:
    """n random camera poses T_target_cam (metres) from which the whole board is in the image."""
    import numpy as np

    from handeye.geometry.se3 import invert
    from handeye.simulation import random_camera_poses

    kept: list[np.ndarray] = []
    for _ in range(50):
        T = random_camera_poses(4 * n, rng, distance_m=(0.3, 0.45))
        _, ok = measure.project(invert(T))
        kept.extend(T[ok])
        if len(kept) >= n:
            return np.stack(kept[:n])
    raise HandEyeError(f"demo: found only {len(kept)} of {n} views that see the whole board")


def _end_to_end(
    args: argparse.Namespace, setup: Setup, rng: np.random.Generator, folder: Path
) -> int:
    """Render a capture, write it as a native data set, calibrate it like ``handeye calibrate``
    (into ``folder``, the staging folder of ``args.out``)."""
    import dataclasses
    import importlib.util
    import tempfile

    import numpy as np

    from handeye.cli.calibrate import CalibrateOptions, calibrate_and_write
    from handeye.cli.demo_bag import calibrate_bag, write_demo_bag
    from handeye.geometry.se3 import invert, pose_distance
    from handeye.io import Dataset, load_native, save_native
    from handeye.io.result_file import load_result
    from handeye.planning.flange import flange_poses_from_camera
    from handeye.simulation import default_ground_truth
    from handeye.simulation.measure import FlangeNoise, PnPNoise
    from handeye.simulation.render import render_view
    from handeye.vision.imageio import write_image

    out = Path(args.out)
    measure = PnPNoise(robot=FlangeNoise(args.robot_rot_deg, args.robot_trans_mm))
    cam, board = measure.camera, measure.board
    T_target_cam = _visible_views(args.views, rng, measure)
    X_true, Y_true = default_ground_truth(setup)
    F_true = flange_poses_from_camera(T_target_cam, X_true, Y_true, setup)
    F_meas = measure.measure_robot(F_true, rng)
    with tempfile.TemporaryDirectory() as tmp:
        paths, images = [], []
        for i, T in enumerate(invert(T_target_cam)):
            img = render_view(
                board, cam, T, rng, blur=measure.blur_px, noise_sigma=measure.image_noise
            )
            images.append(img)
            paths.append(write_image(Path(tmp) / f"view{i:02d}.png", img))
        ds = Dataset(
            name=f"demo_{setup}",
            setup=setup,
            T_base_flange=F_meas,
            T_cam_target=None,
            image_paths=paths,
            view_names=[p.name for p in paths],
            camera={
                "K": cam.K.tolist(),
                "dist": cam.dist_coeffs.tolist(),
                "image_size": list(cam.image_size),
            },
            target=board.chessboard().to_dict(),
            source=out / "dataset",
            notes=[
                f"simulated by handeye demo, seed {args.seed}: rendered images, "
                f"{measure.describe()}"
            ],
        )
        yaml_path = save_native(ds, folder / "dataset")
    print(
        f"\n{setup}: {args.views} rendered views and robot poses written as a native data set: "
        f"{out / 'dataset' / yaml_path.name}"
    )
    print(f"handeye calibrate {out / 'dataset'} --out {out}\n")
    options = CalibrateOptions(out=out, seed=args.seed, quiet=args.quiet)
    # The data set's source is where it will be once the folder is in place.
    dataset = dataclasses.replace(load_native(yaml_path), source=out / "dataset")
    code = calibrate_and_write(dataset, options, folder)
    runs, bag_code = [("native data set", folder / "result.json")], 0
    if importlib.util.find_spec("rosbags") is None:  # installed without its dependencies
        print(f"\n{setup}: the ROS 2 bag step skipped: rosbags is missing (pip install rosbags)")
    else:
        bag = write_demo_bag(
            folder / "demo_bag", setup, F_true, F_meas, X_true, Y_true, images, measure, rng
        )
        bag_code, bag_json = calibrate_bag(bag, ds.target or {}, setup, options, folder)
        runs.append(("ROS 2 bag", bag_json))
    print(f"\n{setup}: the chosen method's error against the ground truth")
    for what, path in runs:
        X = load_result(path).X
        ang, dist = pose_distance(X, X_true)
        print(f"  {what:<16} {np.degrees(ang):.4f} deg, {1e3 * dist:.3f} mm")
    print(f"\nreport written to {(out / 'report.html').resolve()}")
    return code or bag_code
