"""The clock-offset estimator (:func:`handeye.io.time_offset.estimate_time_offset`) against the
truth in simulation: error and stated uncertainty over many seeds and regimes (no shared data).

Streams: a 100 Hz robot (flange noise 0.01 deg / 0.1 mm per axis) and a camera at 30 or 15 Hz
whose sample stamped t shows the robot at t + offset (offset uniform in +-0.2 s), with camera
pose noise 0.05 deg / 0.5 mm per axis times a factor 1 or 4. Two independent motions: a smooth
ever-moving one (sums of sinusoids, :func:`handeye.simulation.streams.wobble`, 20 s) and a
stop-and-go capture (12 random views over the board, 0.6 s still and 0.8 s moving each,
:func:`handeye.simulation.streams.stop_and_go`), both eye-in-hand. Per regime: the RMS and the
largest error, the mean stated sigma, and the fraction of runs whose error is within 2 sigma
(about 0.95 if sigma is right). Run from the repository root:

    .venv/bin/python benchmarks/bench_time_offset.py [--seeds 30]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from handeye.geometry.se3 import invert, make_transform
from handeye.io.time_offset import estimate_time_offset
from handeye.simulation import default_ground_truth, perturb_pose, random_camera_poses
from handeye.simulation.streams import stop_and_go, wobble


def run_once(rng, motion_kind, cam_hz, noise):
    X, Y = default_ground_truth("eye_in_hand")
    if motion_kind == "wobble":
        motion = wobble(make_transform(np.eye(3), [0.5, 0.0, 0.5]), rng)
        duration = 20.0
    else:
        F = Y @ random_camera_poses(12, rng, distance_m=(0.4, 0.6)) @ invert(X)
        motion = stop_and_go(F, 0.6, 0.8)
        duration = motion.duration_s
    offset = rng.uniform(-0.2, 0.2)
    t_r = np.arange(0.0, duration, 0.01)
    t_c = np.arange(0.25, duration - 0.25, 1.0 / cam_hz)
    F = perturb_pose(motion.pose_at(t_r), 0.01, 0.1, rng)
    C = invert(X) @ invert(motion.pose_at(t_c + offset)) @ Y
    C = perturb_pose(C, 0.05 * noise, 0.5 * noise, rng)
    est = estimate_time_offset(t_r, F, t_c, C)
    return est.offset_s - offset, est.sigma_s


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=30)
    args = ap.parse_args(argv)
    print(
        "| motion | camera Hz | camera noise | RMS error ms | max error ms | mean sigma ms "
        "| within 2 sigma |"
    )
    print("|---|---|---|---|---|---|---|")
    for m_i, kind in enumerate(("wobble", "stop-and-go")):
        for hz in (30.0, 15.0):
            for noise in (1.0, 4.0):
                rng = np.random.default_rng([m_i, int(hz), int(noise)])
                r = np.array([run_once(rng, kind, hz, noise) for _ in range(args.seeds)])
                err, sig = np.abs(r[:, 0]), r[:, 1]
                print(
                    f"| {kind} | {hz:g} | x{noise:g} | {1e3 * np.sqrt(np.mean(err**2)):.3f} | "
                    f"{1e3 * err.max():.3f} | {1e3 * sig.mean():.3f} | "
                    f"{np.mean(err <= 2 * sig):.2f} |"
                )
                sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
