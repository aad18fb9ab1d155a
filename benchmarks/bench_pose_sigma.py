"""The pose-determination rule of ``detect_views`` validated in simulation (no shared data).

Rule (:mod:`handeye.vision.pose_quality`): a view is kept when its points fix a pose whose
predicted PnP rotation standard deviation (Gauss-Newton covariance, the corner noise) is at most
5 deg. Checked here: that the prediction is honest (the true rotation error
against the predicted sigma) and what the rule keeps, for partial views of a ChArUco board's
corners (5 x 7 squares of 36.2 mm, 4 x 6 inner corners; the view shows a random block of
``n`` corners, the smallest 4 = one square) seen by a 1600 x 1200 camera (f 1352 px) at
0.6-1.4 m, tilt up to 40 deg, under Gaussian corner noise of 0.2, 0.5 and 1 px; 1000 views per
row. Columns: views the rule keeps; among all views, the median and 95th percentile of
``error / sigma`` (error = true rotation error of the PnP pose; for a Gaussian error in 3-D
whose largest axis has the predicted sigma, the ratio stays below about 2.8 in 95 % of cases);
among kept views, the median error, and the share above 3 sigma (mostly planar PnP's mirror
pose, which the rule leaves to the robust stage's planar-flip repair). Run from the repository
root:

    .venv/bin/python benchmarks/bench_pose_sigma.py [--views 1000]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from handeye.errors import DetectionError
from handeye.geometry.se3 import invert
from handeye.simulation.views import look_at
from handeye.vision import Charuco, Detection, estimate_pose, project_points
from handeye.vision.pose_quality import MAX_ROTATION_SIGMA_DEG, rotation_sigma_deg, undetermined

BOARD = Charuco(5, 7, 0.036195, 0.018256, "DICT_6X6_250")
K = np.array([[1352.0, 0.0, 789.7], [0.0, 1356.1, 627.3], [0.0, 0.0, 1.0]])
SIZE = (1600, 1200)
SIGMAS = (0.2, 0.5, 1.0)
COUNTS = (4, 6, 9, 12, 24)


def block(rng: np.random.Generator, n: int) -> np.ndarray:
    """Ids of a random near-square block of about n inner corners (n = 4: one square)."""
    rows, cols = BOARD.squares_y - 1, BOARD.squares_x - 1
    h = int(np.clip(round(np.sqrt(n)), 2, rows))
    w = int(np.clip(int(np.ceil(n / h)), 2, cols))
    r0, c0 = rng.integers(0, rows - h + 1), rng.integers(0, cols - w + 1)
    r, c = np.mgrid[r0 : r0 + h, c0 : c0 + w]
    return (r * cols + c).ravel()


def view(rng: np.random.Generator, sigma: float, n: int):
    """(predicted sigma deg, true rotation error deg, kept by the rule) of one partial view,
    or None."""
    P = BOARD.object_points()
    centre = P.mean(axis=0)
    d = rng.uniform(0.6, 1.4)
    tilt, az = np.radians(rng.uniform(0, 40)), rng.uniform(0, 2 * np.pi)
    p = centre + d * np.array(
        [np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)]
    )
    T = invert(look_at(p, centre, (0.0, 1.0, 0.0)))
    ids = block(rng, n)
    uv = project_points(T, P[ids], K) + rng.normal(0, sigma, (len(ids), 2))
    if not np.all((uv > 0) & (uv < SIZE)):
        return None
    det = Detection("sim", True, ids=ids, uv=uv, object_points=P[ids], image_size=SIZE)
    try:
        est = estimate_pose(det, K)
    except DetectionError:
        return None
    R = est.T_cam_target[:3, :3].T @ T[:3, :3]
    err = np.degrees(np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1)))
    s = rotation_sigma_deg(est.T_cam_target, P[ids], K, None, sigma)
    return s, err, undetermined(det, est, K, np.zeros(5), sigma) is None


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--views", type=int, default=1000)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    rng = np.random.default_rng(args.seed)
    print(f"{args.views} views per row; seed {args.seed}; bound {MAX_ROTATION_SIGMA_DEG} deg")
    print("sigma px  corners | kept | err/sigma median p95 | kept: median err deg, > 3 sigma")
    for sigma in SIGMAS:
        for n in COUNTS:
            got = []
            while len(got) < args.views:
                r = view(rng, sigma, n)
                if r is not None:
                    got.append(r)
            s, e, k = np.array(got).T
            kept = k.astype(bool)
            ratio = e / s
            worst = np.median(e[kept]) if kept.any() else float("nan")
            gross = np.mean(ratio[kept] > 3.0) if kept.any() else float("nan")
            print(
                f"{sigma:8.1f} {n:8d} | {kept.mean():5.1%} | {np.median(ratio):6.2f} "
                f"{np.percentile(ratio, 95):6.2f} | {worst:6.2f} {gross:7.2%}"
            )
            sys.stdout.flush()
    return 0


if __name__ == "__main__":
    sys.exit(main())
