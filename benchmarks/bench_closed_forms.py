"""Closed forms against OpenCV on identical data: N = 19, 200 and 1000 views, all pairs.

Times ``handeye.calibrate_hand_eye`` (the OpenCV drop-in: same inputs, same all-pairs motions,
including input validation and the degeneracy check) against ``cv2.calibrateHandEye`` in the same
run, interleaved, and reports the median of repeated runs and the speed ratio. Run:

    .venv/bin/python benchmarks/bench_closed_forms.py [--sizes 19 200 1000] [--json out.json]

Both sides run single-threaded (OpenBLAS and OpenCV thread pools set to 1 before import): on a
shared 2-core machine, BLAS threads fighting other processes turn a 3x3 product into a
millisecond stall, which measures the machine's load rather than either library.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402
import scipy  # noqa: E402

import handeye  # noqa: E402
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture  # noqa: E402
from handeye.solvers import AXXB_METHODS, SOLVERS  # noqa: E402


def _repeats(n: int) -> int:
    return {19: 30, 200: 5}.get(n, 2)


def _time(fn, *args, **kwargs) -> float:
    t0 = time.perf_counter()
    fn(*args, **kwargs)
    return time.perf_counter() - t0


def run(sizes: list[int]) -> list[dict]:
    rows = []
    for n in sizes:
        rng = np.random.default_rng(n)
        cap = simulate_capture(random_camera_poses(n, rng), rng, "eye_in_hand", NoiseModel())
        F, C = cap.T_base_flange, cap.T_cam_target
        args = (list(F[:, :3, :3]), list(F[:, :3, 3:]), list(C[:, :3, :3]), list(C[:, :3, 3:]))
        for name in AXXB_METHODS:
            code = SOLVERS[name].opencv_constant
            reps = _repeats(n)
            # Interleave the two so that machine noise hits both alike.
            t_cv, t_he = [], []
            for _ in range(reps):
                t_cv.append(_time(cv2.calibrateHandEye, *args, method=code))
                t_he.append(_time(handeye.calibrate_hand_eye, *args, method=name))
            R_cv, t_cv_vec = cv2.calibrateHandEye(*args, method=code)
            R, t = handeye.calibrate_hand_eye(*args, method=name)
            diff = max(np.abs(R - R_cv).max(), np.abs(t - t_cv_vec).max())
            row = {
                "n_views": n,
                "n_motions": n * (n - 1) // 2,
                "method": name,
                "opencv_ms": 1e3 * float(np.median(t_cv)),
                "handeye_ms": 1e3 * float(np.median(t_he)),
                "max_abs_diff": float(diff),
            }
            row["speedup"] = row["opencv_ms"] / row["handeye_ms"]
            rows.append(row)
            print(
                f"N={n:5d} {name:<11} opencv {row['opencv_ms']:10.2f} ms  handeye "
                f"{row['handeye_ms']:9.2f} ms  speedup {row['speedup']:7.1f}x  "
                f"max|diff| {diff:.1e}",
                flush=True,
            )
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[19, 200, 1000])
    ap.add_argument("--json", help="write the rows to this JSON file")
    args = ap.parse_args()
    cv2.setNumThreads(1)
    print(
        f"python {platform.python_version()}, numpy {np.__version__}, scipy {scipy.__version__}, "
        f"opencv {cv2.__version__}, handeye {handeye.__version__}, {platform.machine()}"
    )
    rows = run(args.sizes)
    if args.json:
        with open(args.json, "w") as f:
            json.dump(rows, f, indent=1)


if __name__ == "__main__":
    main()
