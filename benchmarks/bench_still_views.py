"""The still-view rule of bags (:mod:`handeye.io.still_views`) against the truth in simulation.

Model: an image stamped t was really taken at t + e, e unknown with |e| <= 33 ms; the rule keeps
a frame when the robot's mean speeds over [t - 33 ms, t + 33 ms] are below 1.5 deg/s and
15 mm/s, so that the kept frames' robot poses are off by less than 0.05 deg and 0.5 mm (a good
camera pose's noise). Measured here: frames at 30 Hz with e uniform in +-33 ms, the robot pose
looked up at the stamp through a 100 Hz tf stream (with 0.01 deg / 0.1 mm noise per sample,
which also enters the speeds), against the true pose at t + e. Motions: stop-and-go (views 0.2
to 1.0 s still, 0.3 to 1.5 s moving, minimum jerk between random poses) and a slow wobble whose
speed crosses the limits continuously (the hard case: no stop, only slow passages). Per regime:
frames kept, and the kept frames' largest and 99th-percentile pose errors. Run from the
repository root:

    .venv/bin/python benchmarks/bench_still_views.py [--runs 40]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from handeye.errors import DatasetError
from handeye.geometry.se3 import invert, make_transform, pose_distance
from handeye.io.still_views import TIMING_ERROR_S, select_still
from handeye.io.tf_tree import TfTree
from handeye.simulation import default_ground_truth, perturb_pose, random_camera_poses
from handeye.simulation.streams import stop_and_go, wobble


def run_once(rng, kind, tf_noise):
    X, Y = default_ground_truth("eye_in_hand")
    if kind == "stop-and-go":
        F = Y @ random_camera_poses(8, rng) @ invert(X)
        motion = stop_and_go(F, rng.uniform(0.2, 1.0), rng.uniform(0.3, 1.5))
        duration = motion.duration_s
    else:
        scale = rng.uniform(0.02, 0.1)  # peak speeds of a few deg/s and mm/s
        motion = wobble(make_transform(np.eye(3), [0.5, 0, 0.5]), rng, scale, 0.3 * scale, 0.3)
        duration = 20.0
    t_tf = np.arange(0.0, duration, 0.01)
    T_tf = motion.pose_at(t_tf)
    if tf_noise:
        T_tf = perturb_pose(T_tf, 0.01, 0.1, rng)
    tree = TfTree((t, "base", "tool0", T, False) for t, T in zip(t_tf, T_tf, strict=True))
    t = np.arange(0.1, duration - 0.1, 1 / 30)
    w, v = tree.speeds("base", "tool0", t, TIMING_ERROR_S)
    try:
        keep = select_still(w, v).keep
    except DatasetError:  # a wobble that never slows below the limits: nothing kept
        keep = np.zeros(len(t), bool)
    e = rng.uniform(-TIMING_ERROR_S, TIMING_ERROR_S, len(t))
    ang, dist = pose_distance(motion.pose_at(t[keep]), motion.pose_at(t[keep] + e[keep]))
    return len(t), int(keep.sum()), np.degrees(ang), 1e3 * dist


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=40)
    args = ap.parse_args(argv)
    print(
        "| motion | tf noise | frames | kept | max error deg | p99 deg | max error mm | p99 mm |"
    )
    print("|---|---|---:|---:|---:|---:|---:|---:|")
    for k_i, kind in enumerate(("stop-and-go", "slow wobble")):
        for noise in (False, True):
            rng = np.random.default_rng([k_i, int(noise)])
            n = kept = 0
            angs, dists = [], []
            for _ in range(args.runs):
                a, b, ang, dist = run_once(rng, kind, noise)
                n, kept = n + a, kept + b
                angs.append(ang)
                dists.append(dist)
            ang, dist = np.concatenate(angs), np.concatenate(dists)
            print(
                f"| {kind} | {'0.01 deg / 0.1 mm' if noise else 'none'} | {n} | {kept} | "
                f"{ang.max():.4f} | {np.percentile(ang, 99):.4f} | {dist.max():.3f} | "
                f"{np.percentile(dist, 99):.3f} |"
            )
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
