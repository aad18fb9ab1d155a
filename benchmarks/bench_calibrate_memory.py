"""Time and peak memory of ``handeye.calibrate(..., method="park", pairs="all")`` against N,
and the accuracy of the ``pairs="spread"`` pairing (about N log2 N pairs) against all pairs.

Part 1: for N = 19, 200, 1000, 10,000 simulated views, one call each in a fresh process (after
a 19-view warm-up call): wall time, the process's peak resident set size (before and after the
call) and, up to ``--trace-max`` views, the tracemalloc peak of a second, traced call (numpy's
buffers included); the ratio of each time to the 19-view call in the same run.

Part 2: over many seeds and two noise regimes, X's rotation and
translation error against the simulation's truth with all pairs and with ``"spread"``, per N:
medians, and the median of the per-capture ratio spread/all. Run:

    .venv/bin/python benchmarks/bench_calibrate_memory.py [--sizes 19 200 1000 10000]
        [--seeds 30] [--accuracy-sizes 100 300 1000]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import resource
import subprocess
import sys
import time
import tracemalloc
import warnings

import numpy as np

import handeye
from handeye.geometry.se3 import pose_distance
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture
from handeye.solvers.motions import pair_indices

REGIMES = {
    "default (0.05 deg, 0.5 mm camera; 0.01 deg, 0.1 mm robot)": NoiseModel(),
    "5x noise": NoiseModel(0.25, 2.5, 0.05, 0.5),
}


def _capture(n: int, seed: int, noise: NoiseModel):
    rng = np.random.default_rng(seed)
    return simulate_capture(random_camera_poses(n, rng), rng, "eye_in_hand", noise)


def one(n: int, pairs: str, trace: bool) -> None:
    """Child process: one calibrate call on n views after a 19-view warm-up; prints the
    seconds, the peak resident set size before and after (MB) and, with ``trace``, the
    tracemalloc peak of the call (MB; tracing slows the call, so its time is not used)."""
    cap = _capture(n, 0, NoiseModel())
    F, C = cap.T_base_flange, cap.T_cam_target
    handeye.calibrate(F[:19], C[:19], "eye_in_hand", "park", pairs)  # lazy imports
    rss0 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    t0 = time.perf_counter()
    handeye.calibrate(F, C, "eye_in_hand", "park", pairs)
    dt = time.perf_counter() - t0
    rss1 = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1e3
    peak = float("nan")
    if trace:
        tracemalloc.start()
        handeye.calibrate(F, C, "eye_in_hand", "park", pairs)
        peak = tracemalloc.get_traced_memory()[1] / 1e6
    print(json.dumps({"time": dt, "rss0": rss0, "rss1": rss1, "traced": peak}))


def _child(n: int, pairs: str, trace: bool) -> dict[str, float]:
    argv = [sys.executable, __file__, "--one", str(n), pairs] + (["--trace"] if trace else [])
    out = subprocess.run(argv, check=True, capture_output=True, text=True).stdout
    return dict(json.loads(out.strip().splitlines()[-1]))


def part_cost(sizes: list[int], trace_max: int) -> None:
    ref = np.median([_child(19, "all", False)["time"] for _ in range(3)])
    print(f"reference: calibrate on 19 views, {1e3 * ref:.1f} ms (median of 3 processes)")
    print(
        "N       pairs   motions      time s   x reference   peak RSS MB (before the call)"
        "   tracemalloc peak MB"
    )
    for n in sizes:
        for pairs in ("all", "spread"):
            m = n * (n - 1) // 2 if pairs == "all" else len(pair_indices(n, pairs))
            r = _child(n, pairs, n <= trace_max)
            print(
                f"{n:<7d} {pairs:7s} {m:<12,d} {r['time']:8.2f}   {r['time'] / ref:11.0f}   "
                f"{r['rss1']:7.0f} ({r['rss0']:.0f})   {r['traced']:7.1f}",
                flush=True,
            )


def _errors(cap, pairs: str) -> tuple[float, float]:
    r = handeye.calibrate(cap.T_base_flange, cap.T_cam_target, "eye_in_hand", "park", pairs)
    ang, d = pose_distance(r.X, cap.X_true)
    return float(np.degrees(ang)), float(1e3 * d)


def part_accuracy(sizes: list[int], seeds: int) -> None:
    print(
        "regime; N; median rot err deg all / spread; median trans err mm all / spread; "
        "median per-capture ratio spread/all (rot, trans); 90th pct ratio (rot, trans)"
    )
    for name, noise in REGIMES.items():
        for n in sizes:
            e = np.array(
                [
                    [*_errors(c, "all"), *_errors(c, "spread")]
                    for c in (_capture(n, 1000 + s, noise) for s in range(seeds))
                ]
            )
            ratio = e[:, 2:] / e[:, :2]
            print(
                f"{name}; {n}; {np.median(e[:, 0]):.4f} / {np.median(e[:, 2]):.4f}; "
                f"{np.median(e[:, 1]):.4f} / {np.median(e[:, 3]):.4f}; "
                f"{np.median(ratio[:, 0]):.3f}, {np.median(ratio[:, 1]):.3f}; "
                f"{np.percentile(ratio[:, 0], 90):.3f}, {np.percentile(ratio[:, 1], 90):.3f}"
            )


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[19, 200, 1000, 10000])
    ap.add_argument("--seeds", type=int, default=30)
    ap.add_argument("--accuracy-sizes", type=int, nargs="+", default=[100, 300, 1000])
    ap.add_argument("--trace-max", type=int, default=1000, help="tracemalloc up to this N")
    ap.add_argument("--one", nargs=2, help=argparse.SUPPRESS)
    ap.add_argument("--trace", action="store_true", help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", handeye.HandEyeWarning)
    if args.one:
        one(int(args.one[0]), args.one[1], args.trace)
        return
    print(
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
        f"{os.cpu_count()} cpu, python {platform.python_version()}, numpy {np.__version__}, "
        f"handeye {handeye.__version__}"
    )
    part_cost(args.sizes, args.trace_max)
    part_accuracy(args.accuracy_sizes, args.seeds)


if __name__ == "__main__":
    main()
