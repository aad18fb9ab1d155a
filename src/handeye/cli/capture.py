"""``handeye capture --out DIR``: guided capture. A local web page (printed URL with a token,
bound to 127.0.0.1) shows the live camera image with the detected target and why a frame is
not usable, the robot's pose, and after each captured view the predicted uncertainty of X, the
next suggested views (joint targets and a small 3-D picture) and, once there are 3 views,
"calibrate": the verdict, X and the files ``handeye calibrate`` writes (into DIR/calibration).
Each view is written at once into the native data set DIR (``handeye calibrate DIR`` reads it
at any time). ``--simulate`` uses a simulated robot and camera; ``--simulate --auto --views N``
runs unattended, following its own suggestions, and ends calibrated. See docs/capture.md."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from handeye.cli.args import add_setup_argument
from handeye.errors import InvalidArgumentError


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "capture",
        help="guided capture: a local web page, live detection, next-best views, calibrate",
        description=__doc__,
    )
    p.add_argument("--out", type=Path, required=True, help="the capture's data set folder")
    g = p.add_mutually_exclusive_group()
    g.add_argument("--resume", action="store_true", help="add views to the capture in --out")
    g.add_argument(
        "--overwrite", action="store_true", help="delete what --out holds and start again"
    )
    _source_arguments(p)
    _run_arguments(p)
    return p


def _source_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("sources (one robot source and one camera source, or --simulate)")
    g.add_argument("--simulate", action="store_true", help="a simulated robot and camera")
    g.add_argument("--poses", default=None, help="a pose table the robot program appends to")
    g.add_argument(
        "--convention", default="native",
        help="--poses' row convention: a preset (kuka, fanuc, abb, ur, ros, native) or a "
        "mapping (as handeye dataset init --convention; default native)",
    )  # fmt: skip
    g.add_argument("--ur-host", default=None, help="a UR controller over RTDE (ur_rtde)")
    g.add_argument(
        "--ros-tf", default=None, metavar="BASE:FLANGE",
        help="ROS 2 tf lookup of FLANGE in BASE, e.g. base_link:tool0 (rclpy)",
    )  # fmt: skip
    g.add_argument("--images", default=None, help="a folder of images (the newest is read)")
    g.add_argument("--camera-device", default=None, help="OpenCV VideoCapture index or URL")
    g.add_argument("--ros-image", default=None, metavar="TOPIC", help="a ROS 2 image topic")
    g.add_argument("--camera", default=None, help="intrinsics file (ROS / OpenCV / Kalibr YAML)")
    g.add_argument("--target", default=None, help="target mapping (inline YAML or a file)")
    add_setup_argument(g, "eye_in_hand", "where the camera is")


def _run_arguments(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("guidance and run")
    g.add_argument("--robot", default="ur5e", help="robot model for the suggestions (ur5e, panda)")
    g.add_argument(
        "--urdf", default=None, nargs=3, metavar=("FILE", "BASE", "TIP"),
        help="the robot's URDF and its base and flange links instead of --robot",
    )  # fmt: skip
    g.add_argument("--goal-deg", type=float, default=0.1, help="goal: X's 95 %% rotation bound")
    g.add_argument("--goal-mm", type=float, default=1.0, help="goal: X's 95 %% translation bound")
    g.add_argument("--k", type=int, default=3, help="suggestions shown (default 3)")
    g.add_argument("--pool", type=int, default=300, help="candidate poses (default 300)")
    g.add_argument("--still-s", type=float, default=0.5, help="seconds still before a capture")
    g.add_argument("--max-blur-px", type=float, default=2.5, help="largest edge blur, pixels")
    g.add_argument("--auto-capture", action="store_true", help="capture when still at a new pose")
    g.add_argument("--auto", action="store_true", help="--simulate: run unattended, calibrate")
    g.add_argument("--views", type=int, default=12, help="--auto: views to capture (default 12)")
    g.add_argument(
        "--stop-at-goal", action="store_true",
        help="--auto: stop before --views once the predicted bounds meet the goal",
    )  # fmt: skip
    g.add_argument("--host", default="127.0.0.1", help="address to bind (default 127.0.0.1)")
    g.add_argument("--port", type=int, default=8765, help="port (default 8765; 0: any free)")
    g.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    g.add_argument("--quiet", action="store_true", help="no progress bars")


def _check(args: argparse.Namespace) -> None:
    """The options in range and consistent, before any work."""
    robot = [x for x in ("poses", "ur_host", "ros_tf") if getattr(args, x)]
    camera = [x for x in ("images", "camera_device", "ros_image") if getattr(args, x)]
    if args.simulate and (robot or camera or args.camera or args.target):
        raise InvalidArgumentError("--simulate: give no other source, --camera or --target")
    if not args.simulate and (len(robot) != 1 or len(camera) != 1):
        raise InvalidArgumentError(
            "sources: give one robot source (--poses, --ur-host, --ros-tf) and one camera "
            "source (--images, --camera-device, --ros-image), or --simulate"
        )
    if not args.simulate and (args.camera is None or args.target is None):
        raise InvalidArgumentError("--camera FILE and --target SPEC are needed with a real camera")
    if args.auto and not args.simulate:
        raise InvalidArgumentError("--auto: only with --simulate (it moves the robot)")
    if args.auto and args.views < 3:
        raise InvalidArgumentError(f"--views: need at least 3 views, got {args.views}")
    if args.ros_tf is not None and args.ros_tf.count(":") != 1:
        raise InvalidArgumentError(f"--ros-tf: expected BASE:FLANGE, got {args.ros_tf!r}")
    if not 0 <= args.port <= 65535:
        raise InvalidArgumentError(f"--port: expected 0..65535, got {args.port}")
    if args.k < 1 or args.pool < args.k:
        raise InvalidArgumentError(
            f"--k, --pool: expected 1 <= k <= pool, got {args.k}, {args.pool}"
        )


def _robot_source(args: argparse.Namespace):
    from handeye.capture import TablePoseSource
    from handeye.capture.optional_sources import Ros2TfPoseSource, UrRtdePoseSource

    if args.poses:
        from handeye.cli.dataset import _convention

        return TablePoseSource(args.poses, _convention(args.convention, None))
    if args.ur_host:
        return UrRtdePoseSource(args.ur_host)
    base, flange = args.ros_tf.split(":")
    return Ros2TfPoseSource(base, flange)


def _camera_source(args: argparse.Namespace):
    from handeye.capture import FolderImageSource, OpenCVCamera
    from handeye.capture.optional_sources import Ros2ImageSource

    if args.images:
        return FolderImageSource(args.images)
    if args.camera_device:
        d = args.camera_device
        return OpenCVCamera(int(d) if d.isdigit() else d)
    return Ros2ImageSource(args.ros_image)


def _session(args: argparse.Namespace):
    """The session of the command line's sources, store and options."""
    import numpy as np

    from handeye.capture import (
        CaptureSession,
        FrameLimits,
        Goal,
        PlanOptions,
        SimulatedCell,
        Truth,
        open_store,
    )
    from handeye.planning.optimal import DesignNoise

    limits = FrameLimits(max_blur_px=args.max_blur_px, still_s=args.still_s)
    goal = Goal(args.goal_deg, args.goal_mm)
    robot = args.robot
    if args.urdf:
        from handeye.kinematics import load_urdf

        robot = load_urdf(*args.urdf)
    plan = PlanOptions(robot=robot, k=args.k, pool=args.pool, noise=DesignNoise(), seed=args.seed)
    mover = truth = None
    if args.simulate:
        cell = SimulatedCell(args.setup, robot, rng=np.random.default_rng(args.seed))
        poses, images, mover = cell, cell.image_source(), cell
        truth = Truth(cell.X, cell.Y_chessboard)
        camera, target = cell.camera_dict(), cell.target_dict()
    else:
        from handeye.cli.dataset import _target
        from handeye.io.camera_files import read_camera_file

        camera, target = read_camera_file(args.camera), _target(args.target)
        poses, images = _robot_source(args), _camera_source(args)
    store = open_store(args.out, args.setup, camera, target, resume=args.resume,
                       overwrite=args.overwrite)  # fmt: skip
    return CaptureSession(
        store, poses, images, limits=limits, goal=goal, plan=plan, mover=mover, truth=truth,
        auto_capture=args.auto_capture, seed=args.seed,
    )  # fmt: skip


def run(args: argparse.Namespace) -> int:
    _check(args)
    session = _session(args)
    if args.auto:
        return _run_auto(args, session)
    return _serve(args, session)


def _run_auto(args: argparse.Namespace, session) -> int:
    from handeye.capture import run_auto
    from handeye.cli.progress import make_progress

    print(
        f"handeye capture --auto: {session.poses.describe()}; {args.views} views into {args.out}"
    )
    run = run_auto(session, args.views, stop_at_goal=args.stop_at_goal, say=print,
                   progress=make_progress(args.quiet))  # fmt: skip
    _print_calibration(run.calibration, args.out)
    return 0


def _print_calibration(cal: dict, out: Path) -> None:
    x = cal["X"]
    xyz = " ".join(f"{1e3 * v:.2f}" for v in x["xyz_m"])
    rpy = " ".join(f"{v:.3f}" for v in x["rpy_deg"])
    print(f"{cal['frames'][0]}: xyz {xyz} mm, rpy {rpy} deg ({cal['method']}, "
          f"{cal['views_used']} views)")  # fmt: skip
    print(f"verdict: {cal['verdict']['level']}: {cal['verdict']['reason']}")
    if "error" in cal:
        e = cal["error"]
        print(f"error against the simulation's truth: X {e['X_rot_deg']:.4f} deg, "
              f"{e['X_trans_mm']:.3f} mm")  # fmt: skip
    print(f"written: {out / 'calibration'} ({', '.join(Path(f).name for f in cal['files'])})")


def _serve(args: argparse.Namespace, session) -> int:
    import threading

    from handeye.capture.server import CaptureServer

    server = CaptureServer(session, host=args.host, port=args.port).start()
    print(f"handeye capture: {session.poses.describe()}; {session.images.describe()}")
    print(f"open {server.url}")
    print("(Ctrl-C ends the capture; every view is already in the data set)", flush=True)
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    n = len(session.store)
    print(f"handeye capture: {n} view{'' if n == 1 else 's'} in {args.out}", file=sys.stderr)
    return 0
