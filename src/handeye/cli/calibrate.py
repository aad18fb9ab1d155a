"""``handeye calibrate DATASET --out DIR``: detect, run every closed form, refine, measure each
method's closing spread and leave-one-view-out error, choose the best, and write result.json,
easy_handeye YAML, a ROS 2 launch file, a URDF joint snippet and an HTML report into DIR."""

from __future__ import annotations

import argparse
from pathlib import Path

from handeye.cli.progress import ProgressBar
from handeye.cli.recordings import add_arguments as add_recording_arguments

#: Shared by ``handeye demo``.
TABLE_HEADER = (
    f"{'method':<20} {'spread_mm':>9} {'spread_deg':>10} {'heldout_px':>10} "
    f"{'heldout_mm':>10} {'heldout_deg':>11} {'X_mm_95':>8} {'X_deg_95':>8}"
)

#: Exit code of ``--fail-on-poor`` when the verdict is not good.
EXIT_POOR = 3


def add_parser(sub) -> argparse.ArgumentParser:
    p = sub.add_parser(
        "calibrate",
        help="calibrate from a data set folder and write the result and a report",
        description=__doc__,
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
        help="replace an --out folder that already holds files (as a whole)",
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
        help="camera intrinsics with images: auto = refine the given ones if any, else estimate",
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
        help="the method to report: a closed form or '<refiner>(<closed form>)' (default: the "
        "lowest closing spread)",
    )
    p.add_argument(
        "--robust",
        choices=("ransac", "lmeds", "none"),
        default="none",
        help="leave out views that do not fit the others (a wrong robot pose, a flipped or "
        "misdetected board) before calibrating; default none (every view kept, suspects named)",
    )
    p.add_argument("--no-heldout", action="store_true", help="skip the leave-one-view-out loop")
    p.add_argument("--no-html", action="store_true", help="do not write report.html")
    p.add_argument("--every", type=int, default=None, help="ETH streams: keep every k-th view")
    p.add_argument("--seed", type=int, default=0, help="seed of stochastic refiners")
    p.add_argument("--base-frame", default="base_link", help="ROS name of the robot base frame")
    p.add_argument("--flange-frame", default="tool0", help="ROS name of the flange frame")
    p.add_argument(
        "--camera-frame", default="camera_optical_frame", help="ROS name of the camera frame"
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
    add_recording_arguments(p)
    p.add_argument(
        "--fail-on-poor",
        action="store_true",
        help=f"exit with code {EXIT_POOR} when the verdict is not 'good' (outputs still written)",
    )
    return p


def print_table(result) -> None:
    """The per-method table, the chosen method marked with ``*``."""
    print(TABLE_HEADER)

    def f(v, nd):
        return "n/a" if v is None else f"{v:.{nd}f}"

    for n, m in result.methods.items():
        h = m.heldout
        mark = "*" if n == result.method else " "
        u = result.uncertainty if n == result.method else m.uncertainty
        print(
            f"{mark}{n:<19} {m.spread_mm:>9.2f} {m.spread_deg:>10.3f} {f(m.heldout_px, 3):>10} "
            f"{f(h and h.trans_rms_mm, 2):>10} {f(h and h.rot_rms_deg, 3):>11} "
            f"{f(u and u.trans_mm_95, 2):>8} {f(u and u.rot_deg_95, 3):>8}"
        )
    for note in result.notes:
        print(f"note: {note}")
    for f, r in result.suspects:
        print(f"suspect {f}: {r}")


def make_progress(quiet: bool):
    """A ``progress(step, i, n)`` callback drawing one bar per step on stderr (or None)."""
    if quiet:
        return None
    bars: dict[str, ProgressBar] = {}

    def progress(step: str, i: int, n: int) -> None:
        if step not in bars:
            bars[step] = ProgressBar(step)
        bars[step](i, n)

    return progress


def check_common_args(args: argparse.Namespace):
    """Validate the arguments ``calibrate`` and ``demo`` share before any work; returns the
    :class:`~handeye.io.ros.RosFrames` of the frame-name arguments."""
    import math

    from handeye.errors import InvalidArgumentError
    from handeye.io.ros import RosFrames

    if args.seed < 0:
        raise InvalidArgumentError(f"--seed: expected 0 or more, got {args.seed}")
    m = args.max_mount_distance
    if m is not None and not (math.isfinite(m) and m > 0):
        raise InvalidArgumentError(f"--max-mount-distance: expected metres > 0, got {m}")
    return RosFrames(args.base_frame, args.flange_frame, args.camera_frame)


def _relocated(result, folder: Path, out: Path):
    """The result with file names inside the staging ``folder`` given at their final place in
    ``out`` (``handeye demo`` writes its data set there): what is printed and written names
    files that will exist. The view set (the images read by the report) keeps the real paths."""
    import dataclasses

    stage = str(folder)

    def moved(f):
        return f if f is None or not f.startswith(stage) else str(out) + f[len(stage) :]

    return dataclasses.replace(
        result,
        views=[dataclasses.replace(v, file=moved(v.file)) for v in result.views],
        skipped=[(moved(f), r) for f, r in result.skipped],
        suspects=[(moved(f), r) for f, r in result.suspects],
    )


def calibrate_and_write(dataset, args, folder: Path) -> int:
    """Run the pipeline on a loaded data set, print the summary, write the outputs into
    ``folder`` (the staging folder of ``args.out``: the printed paths are those of ``args.out``).
    """
    from handeye.errors import HandEyeError
    from handeye.pipeline import run_pipeline, write_outputs
    from handeye.pipeline.checks import MAX_MOUNT_M
    from handeye.pipeline.run import DEFAULT_REFINERS
    from handeye.report.html import write_html

    frames = check_common_args(args)
    refiners = tuple(args.refiner) if args.refiner else DEFAULT_REFINERS
    result = run_pipeline(
        dataset,
        refiners=refiners,
        intrinsics=args.intrinsics,
        heldout=not args.no_heldout,
        select=args.method,
        seed=args.seed,
        progress=make_progress(args.quiet),
        max_mount_m=args.max_mount_distance or MAX_MOUNT_M,
        robust=args.robust,
    )
    result = _relocated(result, folder, Path(args.out))
    print(
        f"{dataset.name}: {result.setup}, {len(result.view_names)} views used, "
        f"{len(result.skipped)} left out"
    )
    for f, r in result.skipped:
        print(f"  skipped {f}: {r}")
    if result.intrinsics is not None:
        i = result.intrinsics
        K = i.K
        print(
            f"intrinsics {i.mode}: fx {K[0, 0]:.2f} fy {K[1, 1]:.2f} cx {K[0, 2]:.2f} "
            f"cy {K[1, 2]:.2f} px, RMSE {i.rmse_px:.3f} px"
        )
    print_table(result)
    print(f"chosen: {result.reason}")
    try:
        paths = write_outputs(result, folder, frames)
        if not args.no_html:
            paths["html"] = write_html(result, folder / "report.html")
    except OSError as exc:
        raise HandEyeError(
            f"--out: writing {Path(exc.filename or folder).name} failed ({exc.strerror or exc}); "
            f"nothing was written to {args.out}"
        ) from None
    out = Path(args.out)
    print(
        f"{result.frames[0]} written to {out / paths['json'].name} (and {paths['yaml'].name}, "
        f"{paths['yaml2'].name}, {paths['launch'].name}, {paths['urdf'].name})"
    )
    if "html" in paths:
        print(f"report: {out / paths['html'].name}")
    v = result.verdict
    print(f"verdict: {v.level}: {v.reason}")
    return EXIT_POOR if args.fail_on_poor and not v.good else 0


def run(args: argparse.Namespace) -> int:
    from handeye.cli.recordings import reader_options
    from handeye.errors import InvalidArgumentError
    from handeye.io import load_dataset
    from handeye.io.loaders import detect_format
    from handeye.io.output_folder import OutputFolder

    check_common_args(args)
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
    with OutputFolder(args.out, overwrite=args.overwrite) as folder:
        # After --out's checks (OutputFolder), as the data set's own errors come after them.
        options.update(reader_options(args, detect_format(args.dataset), folder))
        dataset = load_dataset(
            args.dataset, allow_outside_paths=args.allow_outside_paths, **options
        )
        return calibrate_and_write(dataset, args, folder)
