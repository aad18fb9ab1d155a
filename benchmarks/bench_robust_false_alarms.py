"""Good views the robust stage leaves out on clean captures, under two independent generators.

``calibrate(..., "park", robust="ransac")`` on captures with no outlier planted (19 random
views, eye-in-hand): every view it leaves out is a false alarm. Generators: ``pose`` (isotropic
Gaussian pose noise, camera 0.05 deg / 0.5 mm, robot 0.01 deg / 0.1 mm per axis: the robust
fit's own noise model) and ``pixels`` (corners with 0.2 px Gaussian noise through the camera
model and PnP, so the board poses carry PnP's anisotropic, view-dependent errors; the robot
either 0.01 deg / 0.1 mm or exact), each with the PnP covariance shapes passed
(``cov_cam_target``, as the pipeline does) and without them (the pose-only camera model).
Target: at most 1 % of clean views. Run:

    .venv/bin/python benchmarks/bench_robust_false_alarms.py --captures 60
"""

from __future__ import annotations

import argparse
import warnings

import numpy as np

import handeye
from handeye.simulation import (
    FlangeNoise,
    NoiseModel,
    PnPNoise,
    random_camera_poses,
    simulate_capture,
)
from handeye.simulation.points import simulate_point_capture

N_VIEWS = 19
REGIMES = (
    "pose gauss",
    "pixels robot 0.01 deg / 0.1 mm, PnP shapes",
    "pixels robot 0.01 deg / 0.1 mm, no shapes",
    "pixels exact robot, PnP shapes",
    "pixels exact robot, no shapes",
)


def _capture(regime: str, rng: np.random.Generator):
    """(capture, PnP covariance shapes or None)."""
    poses = random_camera_poses(N_VIEWS, rng)
    if regime == "pose gauss":
        return simulate_capture(poses, rng, "eye_in_hand", NoiseModel()), None
    robot = FlangeNoise(0.0, 0.0) if "exact" in regime else FlangeNoise(0.01, 0.1)
    pc = simulate_point_capture(poses, rng, "eye_in_hand", PnPNoise(0.2, robot=robot))
    if "no shapes" in regime:
        return pc.capture, None
    return pc.capture, pc.pose_covariances()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--captures", type=int, default=60, help="captures per regime")
    args = ap.parse_args()
    print("| generator | good views left out (target <= 1 %) | captures with any left out |")
    print("|---|---:|---:|")
    for regime in REGIMES:
        left = total = hit = 0
        for seed in range(args.captures):
            cap, shapes = _capture(regime, np.random.default_rng(1000 + seed))
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", handeye.HandEyeWarning)
                res = handeye.calibrate(
                    cap.T_base_flange,
                    cap.T_cam_target,
                    "eye_in_hand",
                    "park",
                    robust="ransac",
                    seed=seed,
                    cov_cam_target=shapes,
                )
            k = int((~res.inliers).sum())
            left, total, hit = left + k, total + len(res.inliers), hit + (k > 0)
        rate = f"{100 * left / total:.2f} % ({left} / {total})"
        print(f"| {regime} | {rate} | {hit} / {args.captures} |")


if __name__ == "__main__":
    main()
