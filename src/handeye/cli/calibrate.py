"""``handeye calibrate DATASET --out DIR``: detect, run every closed form, refine, measure each
method's closing spread and leave-one-view-out error, choose the best, and write result.json,
easy_handeye YAML, a ROS 2 launch file, a URDF joint snippet and an HTML report into DIR."""

from __future__ import annotations

import argparse
import dataclasses
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

from handeye.cli.args import add_pose_argument, add_quat_order_argument, pose_from_text
from handeye.cli.limit_options import add_limit_arguments
from handeye.cli.progress import make_progress
from handeye.cli.recordings import add_arguments as add_recording_arguments

if TYPE_CHECKING:
    from handeye.io.ros import RosExport

#: Shared by ``handeye demo``.
#: The per-method table's columns after the method's (whose width follows the longest name).
TABLE_COLUMNS = (
    f"{'spread_mm':>9} {'spread_deg':>10} {'heldout_px':>10} "
    f"{'heldout_mm':>10} {'heldout_deg':>11} {'X_mm_95':>8} {'X_deg_95':>8}"
)

#: Exit code of ``--fail-on-poor`` when the verdict is not good.
EXIT_POOR = 3

#: The exit codes, as ``calibrate --help``, the README and docs/result-format.md state them.
EXIT_CODES = f"""exit codes:
  0    calibrated, outputs written (whatever the verdict, unless --fail-on-poor)
  1    error: bad input or an unsolvable problem, one line on stderr, nothing written
  2    usage: the command line cannot be parsed (argparse's message on stderr)
  {EXIT_POOR}    --fail-on-poor and the verdict is not 'good' (outputs still written)
  130  interrupted (Ctrl-C), nothing written"""

#: Default published camera frame: the optical frame, or the camera link when one is given.
OPTICAL_FRAME, CAMERA_LINK = "camera_optical_frame", "camera_link"


@dataclass(frozen=True)
class CalibrateOptions:
    """What ``handeye calibrate`` does with a loaded data set, typed: the pipeline's options,
    the ROS export and the output's. ``handeye calibrate`` builds it from its command line
    (:meth:`from_args`), ``handeye demo`` directly; the defaults are the command's.

    Attributes
    ----------
    out : Path
        The output folder as the user named it (printed paths are inside it).
    intrinsics, method, robust, loss : str
        As ``--intrinsics``, ``--method``, ``--robust``, ``--loss``.
    refiners : tuple of str or None
        ``--refiner`` (None: the pipeline's default refiners).
    heldout, html : bool
        The leave-one-view-out loop and report.html (``--no-heldout``, ``--no-html``).
    seed : int
    max_mount_m : float or None
        ``--max-mount-distance``, metres (None: the pipeline's default).
    ros : RosExport or None
        The published frames and camera link (None: ``base_link``, ``tool0`` and the optical
        frame, as the command's defaults).
    json, verbose, quiet, fail_on_poor : bool
        As the options of those names.
    jobs : int or None
        ``--jobs``: processes detecting the images (None: every core).
    cache : bool
        Detections cached by image content (``--no-cache``: False).
    mount : CameraMount or None
        Where the camera went in the data set's tf tree (a bag's;
        :func:`handeye.io.ros_frames.tf_export`): its lines are added to the notes once X is
        known (the CAD mount's distance from X).
    notes : tuple of str
        Notes about the options themselves, added to the run's (``--camera-link-to-optical``
        that does not look like a camera link's optical frame).
    """

    out: Path
    intrinsics: str = "auto"
    refiners: tuple[str, ...] | None = None
    method: str = "auto"
    robust: str = "ransac"
    loss: str = "linear"
    heldout: bool = True
    html: bool = True
    seed: int = 0
    max_mount_m: float | None = None
    ros: RosExport | None = None
    json: bool = False
    verbose: bool = False
    quiet: bool = False
    fail_on_poor: bool = False
    jobs: int | None = None
    cache: bool = True
    mount: Any = None
    notes: tuple[str, ...] = ()

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> CalibrateOptions:
        """The options of a parsed ``handeye calibrate`` command line, checked."""
        ros = check_common_args(args)
        return cls(
            out=Path(args.out),
            intrinsics=args.intrinsics,
            refiners=tuple(args.refiner) if args.refiner else None,
            method=args.method,
            robust=args.robust,
            loss=args.loss,
            heldout=not args.no_heldout,
            html=not args.no_html,
            seed=args.seed,
            max_mount_m=args.max_mount_distance,
            ros=ros,
            notes=_option_notes(args, ros.T_camlink_cam),
            json=args.json,
            verbose=args.verbose,
            quiet=args.quiet,
            fail_on_poor=args.fail_on_poor,
            jobs=check_jobs_arg(args.jobs),
            cache=not args.no_cache,
        )


def check_jobs_arg(jobs: int | None) -> int | None:
    """``--jobs`` checked: None or 0 (every core) or a positive count."""
    from handeye.errors import InvalidArgumentError

    if jobs is not None and jobs < 0:
        raise InvalidArgumentError(f"--jobs: expected 1 or more (0: every core), got {jobs}")
    return jobs or None


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "calibrate",
        help="calibrate from a data set folder and write the result and a report",
        description=__doc__,
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("dataset", type=Path, help="data-set folder or main file (any known format)")
    p.add_argument(
        "--out",
        type=Path,
        required=True,
        help="output folder (created; written all at once at the end, nothing on failure)",
    )
    p.add_argument(
        "--overwrite",
        action="store_true",
        help="replace the output folder of an earlier handeye run (as a whole); a folder "
        "holding files no handeye run wrote is refused, naming them",
    )
    p.add_argument(
        "--allow-outside-paths",
        action="store_true",
        help="accept image and pose files the data set names outside its folder",
    )
    p.add_argument(
        "--intrinsics",
        choices=("auto", "given", "estimate", "refine"),
        default="auto",
        help="camera intrinsics with images (default auto: the given camera unless the images "
        "show it inconsistent by a held-out reprojection test, then refined in only the "
        "parameters they determine; estimated when none is given)",
    )
    p.add_argument(
        "--refiner",
        action="append",
        default=None,
        help="refiner to run (repeatable; default lsq-pose, lsq-reproj and ml; also dlh-gwo-de, "
        "igwo, gwo, de, lm)",
    )
    p.add_argument(
        "--method",
        default="auto",
        help="the method to report: a closed form or '<refiner>(<closed form>)' (default: ml, "
        "maximum likelihood, when it runs; else the lowest closing spread)",
    )
    p.add_argument(
        "--robust",
        choices=("ransac", "lmeds", "none"),
        default="ransac",
        help="leave out views that do not fit the others (a wrong robot pose, a flipped or "
        "misdetected board) before calibrating, each judged against its own noise (default "
        "ransac; none keeps every view, suspects are named either way)",
    )
    p.add_argument(
        "--loss",
        choices=("linear", "huber", "cauchy"),
        default="linear",
        help="the least-squares refiners' loss (default linear: least squares; huber or "
        "cauchy: an M-estimator with its scale estimated, against bad views kept)",
    )
    p.add_argument(
        "--jobs",
        type=int,
        default=None,
        metavar="N",
        help="detect the images and compute the held-out folds in N processes (default: all "
        "cores this process may use, once the work repays starting the workers: for the "
        "folds of large sets; 1: in this process alone); the result does not depend on it",
    )
    p.add_argument(
        "--no-cache",
        action="store_true",
        help="detect every image again instead of reusing the detections cached by image "
        "content (and target and detector version) in $HANDEYE_CACHE_DIR, else "
        "$XDG_CACHE_HOME/handeye/detections, else ~/.cache/handeye/detections",
    )
    p.add_argument("--no-heldout", action="store_true", help="skip the leave-one-view-out loop")
    p.add_argument("--no-html", action="store_true", help="do not write report.html")
    p.add_argument("--every", type=int, default=None, help="ETH streams: keep every k-th view")
    p.add_argument("--seed", type=int, default=0, help="seed of stochastic refiners")
    p.add_argument("--base-frame", default="base_link", help="ROS name of the robot base frame")
    p.add_argument("--flange-frame", default="tool0", help="ROS name of the flange frame")
    p.add_argument(
        "--camera-frame",
        default=None,
        help=f"ROS name of the published camera frame (default {OPTICAL_FRAME}, or "
        f"{CAMERA_LINK} with --camera-link-to-optical, the --camera-link name with --camera-urdf)",
    )
    add_pose_argument(
        p,
        "--camera-link-to-optical",
        "the camera driver's camera_link -> optical frame transform (metres; the quaternion "
        "normalised if nearly unit): the ROS files then publish the camera link, X @ "
        "inv(link->optical), so the optical frame keeps its one parent",
    )
    add_quat_order_argument(p)
    p.add_argument(
        "--camera-urdf",
        type=Path,
        default=None,
        metavar="FILE",
        help="read the camera link -> optical frame transform from this URDF (fixed joints "
        "between --camera-link and --optical-frame)",
    )
    p.add_argument("--camera-link", default=None, help="with --camera-urdf: the camera's link")
    p.add_argument(
        "--optical-frame", default=None, help="with --camera-urdf: the camera's optical frame"
    )
    p.add_argument(
        "--easy-handeye-namespace",
        default=None,
        metavar="NS",
        help="easy_handeye (ROS 1) calibration namespace written into result.yaml (default "
        "easy_handeye_eye_on_hand or easy_handeye_eye_on_base, its launch files' default "
        "namespace_prefix); its publisher reads ~/.ros/easy_handeye/NS.yaml",
    )
    p.add_argument(
        "--max-mount-distance",
        type=float,
        default=None,
        metavar="M",
        help="largest plausible distance of the camera (eye-in-hand) or board (eye-to-hand) from "
        "the flange, metres (default 0.5); a calibration beyond it is refused, naming the "
        "inversion of the pose tables that fits",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bars")
    add_limit_arguments(p)
    add_recording_arguments(p)
    p.add_argument(
        "--json",
        action="store_true",
        help="print result.json to stdout and nothing else there (the summary goes to stderr)",
    )
    p.add_argument(
        "--verbose",
        action="store_true",
        help="also print the time of each stage, the per-view table and the refiners' details",
    )
    p.add_argument(
        "--fail-on-poor",
        action="store_true",
        help=f"exit with code {EXIT_POOR} when the verdict is not 'good' (outputs still written)",
    )
    return p


def print_table(result, file: IO[str] | None = None) -> None:
    """The per-method table, the chosen method marked with ``*`` (on ``file``, default stdout)."""
    file = file or sys.stdout
    width = max([19, *(len(n) for n in result.methods)])
    print(f"{'method':<{width + 1}} {TABLE_COLUMNS}", file=file)

    def f(v, nd):
        return "n/a" if v is None else f"{v:.{nd}f}"

    for n, m in result.methods.items():
        h = m.heldout
        mark = "*" if n == result.method else " "
        u = result.uncertainty if n == result.method else m.uncertainty
        print(
            f"{mark}{n:<{width}} {m.spread_mm:>9.2f} {m.spread_deg:>10.3f} "
            f"{f(m.heldout_px, 3):>10} "
            f"{f(h and h.trans_rms_mm, 2):>10} {f(h and h.rot_rms_deg, 3):>11} "
            f"{f(u and u.trans_mm_95, 2):>8} {f(u and u.rot_deg_95, 3):>8}",
            file=file,
        )
    counts = sorted({m.heldout.n_views for m in result.methods.values() if m.heldout is not None})
    if counts:
        n = str(counts[0]) if len(counts) == 1 else f"{counts[0]} to {counts[-1]}"
        k = max(m.heldout.k_folds or 0 for m in result.methods.values() if m.heldout)
        how = "without it" if not k else f"without its block ({k}-fold: view i in block i mod {k})"
        print(
            f"held-out columns: each view predicted by the method fitted {how}, on {n} "
            f"of {len(result.view_names)} views",
            file=file,
        )
    for note in result.notes:
        print(f"note: {note}", file=file)
    for f, r in result.suspects:
        print(f"suspect {f}: {r}", file=file)


def _camera_link_to_optical(args: argparse.Namespace) -> tuple[Any, str | None]:
    """``(T_camlink_cam or None, the camera link's name or None)`` from the camera options."""

    from handeye.errors import InvalidArgumentError
    from handeye.io.urdf_chain import link_transform

    values, urdf = args.camera_link_to_optical, args.camera_urdf
    names = {"--camera-link": args.camera_link, "--optical-frame": args.optical_frame}
    if urdf is None:
        given = [k for k, v in names.items() if v is not None]
        if given:
            raise InvalidArgumentError(f"{given[0]} applies with --camera-urdf only")
        T = pose_from_text(values, args.quat_order, "--camera-link-to-optical")
        return T, None
    if values is not None:
        raise InvalidArgumentError("--camera-link-to-optical and --camera-urdf: give one of them")
    if args.optical_frame is None:
        raise InvalidArgumentError(
            "--camera-urdf needs --optical-frame (and --camera-link to publish that link; "
            "without it the URDF's tree decides, as a bag's tf does)"
        )
    if args.camera_link is None:  # the URDF's tree places the camera (_with_tf)
        return None, None
    return link_transform(urdf, args.camera_link, args.optical_frame), args.camera_link


#: Smallest cosine between the optical frame's z axis (its view direction) and camera_link's x
#: axis (forward in ROS's REP 103) of a typed link -> optical transform: 45 degrees.
_FORWARD_COS = 0.7


def _option_notes(args: argparse.Namespace, T) -> tuple[str, ...]:
    """Notes on options that parse but look wrong: a --camera-link-to-optical (``T``, as read by
    :func:`check_common_args`) whose optical frame does not look forward along camera_link's x
    (REP 103), as when the transform typed is optical -> link."""
    if args.camera_link_to_optical is None or T is None or T[0, 2] >= _FORWARD_COS:
        return ()
    z = ", ".join(f"{v:.3g}" for v in T[:3, 2])
    return (
        f"--camera-link-to-optical: the optical frame's view direction (its z axis) is ({z}) in "
        "camera_link, not camera_link's forward x axis as ROS camera drivers have it (REP 103): "
        "if you typed the optical frame -> link transform, give its inverse (tf2_echo camera_link "
        "<optical frame> prints link -> optical)",
    )


def check_common_args(args: argparse.Namespace):
    """Validate the arguments ``calibrate`` and ``demo`` share before any work; returns the
    :class:`~handeye.io.ros.RosExport` of the frame, camera-link and namespace arguments."""
    import math

    from handeye.errors import InvalidArgumentError
    from handeye.io.ros import RosExport, RosFrames

    if args.seed < 0:
        raise InvalidArgumentError(f"--seed: expected 0 or more, got {args.seed}")
    m = args.max_mount_distance
    if m is not None and not (math.isfinite(m) and m > 0):
        raise InvalidArgumentError(f"--max-mount-distance: expected metres > 0, got {m}")
    T_camlink_cam, link = _camera_link_to_optical(args)
    camera = args.camera_frame
    if link is not None and camera not in (None, link):
        raise InvalidArgumentError(
            f"--camera-frame {camera} differs from --camera-link {link}: the published frame is "
            "the camera link; give one name"
        )
    if camera is None:
        camera = link or (OPTICAL_FRAME if T_camlink_cam is None else CAMERA_LINK)
    return RosExport(
        RosFrames(args.base_frame, args.flange_frame, camera),
        T_camlink_cam,
        args.easy_handeye_namespace,
    )


def _written(paths: dict[str, Path], ros, result) -> list[tuple[str, str]]:
    """The files of a run and how to load each (with this run's namespace and name), for the
    report."""
    from handeye.io.ros import ROS_FILES, default_namespace

    names = {
        "namespace": (ros.namespace or default_namespace(result.setup)).strip("/"),
        "name": result.dataset.name or "handeye",
    }
    how = {
        "json": "the result: handeye.load_result(<this folder>), or any JSON reader",
        **{kind: text.format(**names) for kind, (_, text) in ROS_FILES.items()},
    }
    return [(p.name, how[kind]) for kind, p in paths.items() if kind in how]


def _relocated(result, folder: Path, out: Path):
    """The result with file names inside the staging ``folder`` given at their final place in
    ``out`` (``handeye demo`` writes its data set there): what is printed and written names
    files that will exist. The view set (the images read by the report) keeps the real paths."""
    stage = str(folder)

    def moved(f):
        return f if f is None or not f.startswith(stage) else str(out) + f[len(stage) :]

    return dataclasses.replace(
        result,
        views=[dataclasses.replace(v, file=moved(v.file)) for v in result.views],
        skipped=[(moved(f), r) for f, r in result.skipped],
        suspects=[(moved(f), r) for f, r in result.suspects],
    )


def _print_verbose(result, file: IO[str]) -> None:
    """``--verbose``: each stage's time, the per-view table, the refiners' details."""
    times = ", ".join(f"{k} {v:.2f} s" for k, v in result.timings_s.items())
    print(f"time per stage: {times}", file=file)

    def f(v, nd):
        return "n/a" if v is None else f"{v:.{nd}f}"

    print(
        f"{'view':<24} {'spread_deg':>10} {'spread_mm':>9} {'pnp_px':>7} {'chain_px':>8} "
        f"{'heldout_deg':>11} {'heldout_mm':>10} {'heldout_px':>10}  suspect",
        file=file,
    )
    for v in result.views:
        mark = "yes" if v.suspect else ""
        print(
            f"{v.name:<24} {v.spread_rot_deg:>10.3f} {v.spread_trans_mm:>9.2f} "
            f"{f(v.pnp_rmse_px, 3):>7} {f(v.chain_rmse_px, 3):>8} {f(v.heldout_rot_deg, 3):>11} "
            f"{f(v.heldout_trans_mm, 2):>10} {f(v.heldout_px, 3):>10}  {mark}",
            file=file,
        )
    for n, m in result.methods.items():
        if m.info:
            i = m.info
            noise = f", noise {i['noise']}" if "noise" in i else ""
            print(
                f"{n}: {i.get('objective')} from {i.get('start'):.6g} to {i.get('final'):.6g} "
                f"in {i.get('nfev')} evaluations{noise}",
                file=file,
            )


def _headline(result) -> str:
    """X in the units of a tape measure and a CAD model: xyz mm, rpy deg, quaternion."""
    return f"{result.frames[0]}: {pose_text(result.X)}"


def pose_text(T) -> str:
    """A pose (4, 4, metres) as a tape measure and a CAD model read it: xyz mm, fixed-axis rpy
    deg, ROS quaternion."""
    from handeye.io.result_file import pose_entry

    e = pose_entry(T, "T")
    xyz = " ".join(f"{1e3 * v:.2f}" for v in e["xyz_m"])
    rpy = " ".join(f"{v:.3f}" for v in e["rpy_deg"])
    q = " ".join(f"{v:.6f}" for v in e["quat_xyzw"])
    return f"xyz {xyz} mm, rpy {rpy} deg (fixed-axis x-y-z), quat_xyzw {q}"


def calibrate_and_write(dataset, options: CalibrateOptions, folder: Path) -> int:
    """Run the pipeline on a loaded data set, print the summary, write the outputs into
    ``folder`` (the staging folder of ``options.out``: the printed paths are those of
    ``options.out``). With ``options.json`` the summary goes to stderr and stdout gets
    result.json alone.
    """
    from handeye.errors import HandEyeError
    from handeye.io.ros import RosExport, RosFrames
    from handeye.pipeline import run_pipeline, write_outputs
    from handeye.pipeline.checks import MAX_MOUNT_M
    from handeye.pipeline.run import DEFAULT_REFINERS
    from handeye.report.html import write_html

    o = options
    ros = o.ros or RosExport(RosFrames("base_link", "tool0", OPTICAL_FRAME), None, None)
    stream = sys.stderr if o.json else sys.stdout

    def say(text: str) -> None:
        print(text, file=stream)

    result = run_pipeline(
        dataset,
        refiners=o.refiners or DEFAULT_REFINERS,
        intrinsics=o.intrinsics,
        heldout=o.heldout,
        select=o.method,
        seed=o.seed,
        progress=make_progress(o.quiet),
        max_mount_m=o.max_mount_m or MAX_MOUNT_M,
        robust=o.robust,
        loss=o.loss,
        jobs=o.jobs,
        cache=o.cache,
    )
    result = _relocated(result, folder, o.out)
    extra = [*o.notes, *([] if o.mount is None else o.mount.describe(result.X))]
    if extra:
        result = dataclasses.replace(result, notes=[*result.notes, *extra])
    _print_summary(result, dataset.name, o.verbose, stream)
    published = f"{ros.frames.parent(result.setup)} -> {ros.frames.camera}"
    if ros.T_camlink_cam is not None or ros.T_parent_xparent is not None:
        # The files publish another link than X: its numbers, for a check against CAD.
        published += f" at {pose_text(ros.published(result.X))}"
    try:
        paths = write_outputs(result, folder, ros, place=o.out)
        if o.html:
            written = _written(paths, ros, result)
            paths["html"] = write_html(result, folder / "report.html", written, published)
    except OSError as exc:
        raise HandEyeError(
            f"--out: writing {Path(exc.filename or folder).name} failed ({exc.strerror or exc}); "
            f"nothing was written to {o.out}"
        ) from None
    ros_files = ", ".join(p.name for kind, p in paths.items() if kind not in ("json", "html"))
    say(
        f"{result.frames[0]} written to {o.out / paths['json'].name} (and, publishing "
        f"{published}, {ros_files})"
    )
    if "html" in paths:
        say(f"report: {o.out / paths['html'].name}")
    v = result.verdict
    say(f"verdict: {v.level}: {v.reason}")
    if o.json:
        sys.stdout.write(paths["json"].read_text(encoding="utf-8"))
    return EXIT_POOR if o.fail_on_poor and not v.good else 0


def _print_intrinsics(i, stream: IO[str]) -> None:
    """The intrinsics used, how they were chosen, and every change to a given camera with its
    standard deviation."""
    K = i.K
    print(
        f"intrinsics {i.mode}: fx {K[0, 0]:.2f} fy {K[1, 1]:.2f} cx {K[0, 2]:.2f} "
        f"cy {K[1, 2]:.2f} px, RMSE {i.rmse_px:.3f} px",
        file=stream,
    )
    if i.choice:
        print(f"  camera model: {i.choice}", file=stream)
    if i.changes:
        moved = ", ".join(f"{n} {g:.6g} -> {u:.6g} (sigma {sd:.2g})" for n, g, u, sd in i.changes)
        print(f"  changed from the given camera: {moved}", file=stream)


def _print_summary(result, name: str, verbose: bool, stream: IO[str]) -> None:
    """The views used and left out, the intrinsics, the methods' table, the choice and X."""
    print(
        f"{name}: {result.setup}, {len(result.view_names)} views used, "
        f"{len(result.skipped)} left out",
        file=stream,
    )
    for f, r in result.skipped:
        print(f"  skipped {f}: {r}", file=stream)
    if result.intrinsics is not None:
        _print_intrinsics(result.intrinsics, stream)
    print_table(result, stream)
    if verbose:
        _print_verbose(result, stream)
    print(f"chosen: {result.reason}", file=stream)
    print(_headline(result), file=stream)


def run(args: argparse.Namespace) -> int:
    from handeye.cli.recordings import bag_frames_named, reader_options
    from handeye.errors import InvalidArgumentError
    from handeye.io import load_dataset
    from handeye.io.loaders import detect_format
    from handeye.io.output_folder import OutputFolder, check_clear_of_inputs

    calibrate_options = CalibrateOptions.from_args(args)
    options = {}
    if args.every is not None:
        fmt = detect_format(args.dataset)
        if fmt != "ethz":
            raise InvalidArgumentError(
                f"--every applies to ETH pose streams only; {args.dataset} is a {fmt} data set"
            )
        if args.every < 1:
            raise InvalidArgumentError(f"--every: expected 1 or more, got {args.every}")
        options["every"] = args.every
    if args.setup is not None:  # a bag's is among reader_options'
        options["setup"] = args.setup
    with (
        OutputFolder(args.out, args.overwrite, inputs=_named_inputs(args)) as folder,
        bag_frames_named(folder, args.dataset),
    ):
        # After --out's checks (OutputFolder), as the data set's own errors come after them.
        options.update(reader_options(args, detect_format(args.dataset), folder))
        dataset = load_dataset(
            args.dataset, allow_outside_paths=args.allow_outside_paths, **options
        )
        check_clear_of_inputs(args.out, dataset_inputs(dataset, folder))
        return calibrate_and_write(dataset, _with_tf(calibrate_options, dataset, args), folder)


def _with_tf(options: CalibrateOptions, dataset, args: argparse.Namespace) -> CalibrateOptions:
    """The options with the ROS export placed in the frame tree the data come with, checked
    before any work: a bag's tf (the camera frame from the images' headers), or, for any data
    set, the fixed joints of ``--camera-urdf`` given with ``--optical-frame`` alone; no frame
    gets a second parent."""
    from handeye.io.ros import RosExport
    from handeye.io.ros_frames import tf_export

    tree, image_frame, t = _frame_tree(dataset, args)
    if tree is None:
        return options
    from_urdf = dataset.extra.get("tf") is None
    chosen = any(v is not None for v in (args.camera_frame, args.camera_link_to_optical)) or (
        args.camera_urdf is not None and not from_urdf
    )
    ros, mount = tf_export(
        options.ros or RosExport(), dataset.setup, tree, image_frame, t, chosen=chosen
    )
    return dataclasses.replace(options, ros=ros, mount=mount)


def _frame_tree(dataset, args: argparse.Namespace):
    """``(tree, camera frame, time s)``: the bag's tf, else the URDF's fixed joints (when
    ``--camera-urdf`` comes with ``--optical-frame`` and no ``--camera-link``), else Nones."""
    tree = dataset.extra.get("tf")
    if tree is not None:
        return tree, dataset.extra.get("camera_frame"), dataset.extra["t_tf_s"]
    if args.camera_urdf is None or args.camera_link is not None:
        return None, None, None
    from handeye.io.tf_tree import TfTree
    from handeye.io.urdf_chain import urdf_joints, urdf_root

    path = Path(args.camera_urdf)
    joints = urdf_joints(urdf_root(path, "--camera-urdf: "), path).values()
    fixed = [(0.0, j.parent, j.child, j.origin, True) for j in joints if j.type == "fixed"]
    return TfTree(fixed), args.optical_frame, 0.0


def _named_inputs(args: argparse.Namespace) -> list[tuple[str, Path]]:
    """The files and folders the command line names as inputs (``--out`` may not hold one)."""
    named = [("the data set", Path(args.dataset)), ("--camera-urdf", args.camera_urdf)]
    if args.target is not None and Path(args.target).is_file():
        named.append(("--target", Path(args.target)))
    return [(what, p) for what, p in named if p is not None]


def dataset_inputs(dataset, staging: Path) -> list[tuple[str, Path]]:
    """The files a loaded data set reads beyond its folder: its source and images (a bag's
    images extracted into the ``staging`` folder are not the user's)."""
    images = [p for p in dataset.image_paths or () if not Path(p).is_relative_to(staging)]
    return [("the data set", Path(dataset.source)), *(("the image", p) for p in images)]
