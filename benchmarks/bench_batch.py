"""Batched closed forms: 1000 subsets of 3 to 5 views of a 19-view capture in one call each.

``handeye.solve_batch`` (one call on 334 triples, 333 quadruples and 333 quintuples, given as a
list of the three index arrays; and, for comparison, three calls, one per size) against a
Python loop of ``cv2.calibrateHandEye`` over the same 1000 subsets, interleaved in one run; the
median of repeated runs and their ratio. Single-threaded BLAS (see bench_closed_forms). Run:

    .venv/bin/python benchmarks/bench_batch.py [--repeats 15] [--methods park tsai ...]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402

import cv2  # noqa: E402

cv2.utils.logging.setLogLevel(cv2.utils.logging.LOG_LEVEL_SILENT)
import numpy as np  # noqa: E402

import handeye  # noqa: E402
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture  # noqa: E402
from handeye.solvers import AXXB_METHODS, SOLVERS  # noqa: E402


def subsets(rng: np.random.Generator) -> list[np.ndarray]:
    """334 + 333 + 333 random view subsets of sizes 3, 4, 5 of 19 views."""
    return [
        np.array([rng.choice(19, k, replace=False) for _ in range(h)])
        for k, h in ((3, 334), (4, 333), (5, 333))
    ]


def timed(f, *args):
    """(wall, CPU time of this process) of one call f(*args), seconds."""
    w, c = time.perf_counter(), time.process_time()
    f(*args)
    return time.perf_counter() - w, time.process_time() - c


def batch_three_calls(method, F, C, S):
    for s in S:
        handeye.solve_batch(method, F, C, s)


def cv2_loop(code, F, C, S):
    for s in S:
        for r in s:
            cv2.calibrateHandEye(F[r, :3, :3], F[r, :3, 3], C[r, :3, :3], C[r, :3, 3], method=code)


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=15)
    ap.add_argument("--methods", nargs="+", default=list(AXXB_METHODS))
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    cap = simulate_capture(random_camera_poses(19, rng), rng, noise=NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    S = subsets(rng)
    print(
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
        f"{os.cpu_count()} cpu, numpy {np.__version__}, opencv {cv2.__version__}, "
        f"load average {os.getloadavg()[0]:.1f}"
    )
    print("median wall time [CPU time of this process: less sensitive to other load]")
    for m in args.methods:
        code = SOLVERS[m].opencv_constant
        one, three, ref = [], [], []
        for _ in range(args.repeats):
            one.append(timed(handeye.solve_batch, m, F, C, S))
            three.append(timed(batch_three_calls, m, F, C, S))
            ref.append(timed(cv2_loop, code, F, C, S))
        (b, bc), (b3, b3c), (c, cc) = (1e3 * np.median(t, axis=0) for t in (one, three, ref))
        print(
            f"{m:10s} solve_batch {b:6.1f} ms [{bc:6.1f}] (three calls {b3:6.1f} [{b3c:6.1f}])"
            f" | cv2 loop {c:6.1f} ms [{cc:6.1f}] | ratio {c / b:5.1f}x [{cc / bc:5.1f}x]"
            f" (three calls {c / b3:5.1f}x [{cc / b3c:5.1f}x])"
        )


if __name__ == "__main__":
    main()
