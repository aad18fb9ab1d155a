"""The least-squares refiners' robust losses (Cauchy, Huber) against least squares, in simulation.

Two independent generators of captures (19 random views over the board, eye-in-hand):

``pose``
    Poses with Student-t noise (3 dof; camera 0.05 deg / 0.5 mm, robot 0.01 deg / 0.1 mm per
    axis) or Gaussian noise of the same standard deviations; outliers by
    :func:`handeye.simulation.corrupt_views` ("random": the robot pose of another moment;
    "gross": 5 deg / 50 mm errors on the board pose). Refiners ``lsq-pose`` and ``ml`` (on the
    measured board poses).
``pixels``
    Corners projected through the camera model with Gaussian pixel noise (0.2 px) and PnP
    (:func:`handeye.simulation.simulate_point_capture`), robot 0.01 deg / 0.1 mm; outliers are
    robot poses in error: "random" (another moment's pose) or "slip" (0.5 deg / 5 mm Gaussian
    per axis: a pose logged slightly off). Refiners ``lsq-reproj`` and ``ml`` (on the pixels).

Each refiner runs on all views (outliers included: the refiner alone must resist them) from
Park's closed form on all views, or, where the outliers are too many or too gross for a local
method from a contaminated start (30 % random robot poses put Park hundreds of millimetres off),
from ``calibrate(..., robust="ransac")``'s Park on its inliers, as in the pipeline when the
robust stage has missed views; it runs with ``loss="linear"``, ``"huber"`` and ``"cauchy"``. The
figure is X's translation error (mm) and rotation error (deg) against the truth, median and 90th
percentile per cell, and the ratio of the robust loss's median error to least squares' on the
same captures (at 0 % outliers, the price of robustness on clean data). Run:

    .venv/bin/python benchmarks/bench_robust_loss.py --captures 200 --json loss.json

(``--refiners lsq-pose,lsq-reproj`` runs the fast refiners alone, e.g. with more captures;
``--cells 0,6`` the two clean Gaussian cells, the price of robustness on clean data.)
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402
from concurrent.futures import ProcessPoolExecutor  # noqa: E402

import numpy as np  # noqa: E402

import handeye  # noqa: E402
from handeye.geometry.se3 import make_transform, pose_distance  # noqa: E402
from handeye.geometry.so3 import matrix_from_rotvec  # noqa: E402
from handeye.refine import RefineContext, run_refiner  # noqa: E402
from handeye.simulation import (  # noqa: E402
    FlangeNoise,
    NoiseModel,
    PnPNoise,
    corrupt_views,
    random_camera_poses,
    simulate_capture,
    student_t_perturb,
)
from handeye.simulation.points import simulate_point_capture  # noqa: E402

N_VIEWS = 19
LOSSES = ("linear", "huber", "cauchy")
#: (generator, noise, outlier kind, fraction, start of the refiners)
CELLS = [
    ("pose", "gauss", "none", 0.0, "park"),
    ("pose", "student", "none", 0.0, "park"),
    ("pose", "student", "gross", 0.1, "park"),
    ("pose", "student", "gross", 0.2, "park"),
    ("pose", "student", "random", 0.1, "park"),
    ("pose", "student", "random", 0.3, "ransac"),
    ("pixels", "gauss", "none", 0.0, "park"),
    ("pixels", "gauss", "slip", 0.1, "park"),
    ("pixels", "gauss", "slip", 0.2, "park"),
    ("pixels", "gauss", "random", 0.3, "ransac"),
]
REFINERS = {"pose": ("lsq-pose", "ml"), "pixels": ("lsq-reproj", "ml")}


def _pose_capture(seed: int, noise: str, kind: str, frac: float):
    rng = np.random.default_rng(seed)
    zero = NoiseModel(0.0, 0.0, 0.0, 0.0)
    cap = simulate_capture(random_camera_poses(N_VIEWS, rng), rng, noise=zero)
    if noise == "student":
        F = student_t_perturb(cap.T_base_flange, rng, 0.01, 0.1)
        C = student_t_perturb(cap.T_cam_target, rng, 0.05, 0.5)
    else:
        g = NoiseModel(0.05, 0.5, 0.01, 0.1)
        F = g.measure_robot(cap.T_base_flange, rng)
        C = g.measure_camera(cap.T_cam_target, rng).T_cam_target
    bad = rng.choice(N_VIEWS, int(round(frac * N_VIEWS)), replace=False).astype(np.int64)
    if len(bad):
        F, C, _ = corrupt_views(F, C, np.sort(bad), kind, rng)
    return cap.X_true, F, C, RefineContext()


def _pixel_capture(seed: int, kind: str, frac: float):
    rng = np.random.default_rng(seed)
    noise = PnPNoise(0.2, robot=FlangeNoise(0.01, 0.1))
    pc = simulate_point_capture(random_camera_poses(N_VIEWS, rng), rng, "eye_in_hand", noise)
    c = pc.capture
    F = c.T_base_flange.copy()
    n = len(F)
    bad = np.sort(rng.choice(n, int(round(frac * n)), replace=False)).astype(np.int64)
    if kind == "slip" and len(bad):
        rv = rng.normal(0.0, np.radians(0.5), (len(bad), 3))
        dt = rng.normal(0, 5e-3, (len(bad), 3))
        F[bad] = F[bad] @ make_transform(matrix_from_rotvec(rv), dt)
    elif kind == "random" and len(bad):
        F, _, _ = corrupt_views(F, c.T_cam_target, bad, "random", rng)
    return c.X_true, F, c.T_cam_target, RefineContext(pc.object_points, pc.uv, pc.K, pc.dist)


def run_cell(args):
    """Errors (deg, mm) of each refiner and loss on one capture of one cell."""
    seed, (track, noise, kind, frac, start_mode), refiners = args
    if track == "pose":
        X_true, F, C, ctx = _pose_capture(seed, noise, kind, frac)
    else:
        X_true, F, C, ctx = _pixel_capture(seed, kind, frac)
    out = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        try:
            start = handeye.calibrate(F, C, "eye_in_hand", "park")
        except handeye.HandEyeError:
            return track, noise, kind, frac, start_mode, None
        if start_mode == "ransac":
            start = handeye.calibrate(F, C, "eye_in_hand", "park", robust="ransac", seed=seed)
        for name in REFINERS[track]:
            if refiners and name not in refiners:
                continue
            for loss in LOSSES:
                c = RefineContext(ctx.object_points, ctx.uv, ctx.K, ctx.dist, loss=loss)
                r = run_refiner(name, F, C, start.X, start.Y, "eye_in_hand", c)
                rot, d = pose_distance(r.X, X_true)
                out[f"{name}/{loss}"] = (float(np.degrees(rot)), float(1e3 * d))
    return track, noise, kind, frac, start_mode, out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--captures", type=int, default=200, help="captures per cell")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--json", help="write the raw figures here")
    ap.add_argument("--refiners", default="", help="comma-separated subset of the refiners")
    ap.add_argument("--cells", default="", help="comma-separated indices into CELLS (default all)")
    args = ap.parse_args()
    only = tuple(r for r in args.refiners.split(",") if r)
    cells = [CELLS[int(i)] for i in args.cells.split(",") if i] or CELLS
    jobs = [(seed, cell, only) for cell in cells for seed in range(args.captures)]
    t0 = time.perf_counter()
    rows: dict = {}
    with ProcessPoolExecutor(args.workers) as ex:
        for track, noise, kind, frac, start, out in ex.map(run_cell, jobs, chunksize=4):
            if out is not None:
                rows.setdefault(f"{track} {noise} {kind} {frac:.0%} {start}", []).append(out)
    summary = {}
    print(f"{'cell':<33} {'refiner/loss':<18} {'med mm':>8} {'p90 mm':>8} {'med deg':>8} ratio")
    for cell, outs in rows.items():
        summary[cell] = {}
        for key in outs[0]:
            e = np.array([o[key] for o in outs])
            lin = np.array([o[key.split("/")[0] + "/linear"] for o in outs])
            ratio = float(np.median(e[:, 1]) / np.median(lin[:, 1]))
            summary[cell][key] = {
                "median_mm": float(np.median(e[:, 1])),
                "p90_mm": float(np.percentile(e[:, 1], 90)),
                "median_deg": float(np.median(e[:, 0])),
                "ratio_to_linear": ratio,
                "n": len(e),
            }
            s = summary[cell][key]
            print(
                f"{cell:<33} {key:<18} {s['median_mm']:8.3f} {s['p90_mm']:8.3f} "
                f"{s['median_deg']:8.4f} {ratio:.3f}"
            )
    meta = {
        "date": time.strftime("%Y-%m-%d"),
        "machine": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "captures": args.captures,
        "refiners": list(only) or "all",
        "seconds": time.perf_counter() - t0,
    }
    print(json.dumps(meta))
    if args.json:
        with open(args.json, "w") as f:
            json.dump({"meta": meta, "summary": summary}, f, indent=1)


if __name__ == "__main__":
    main()
