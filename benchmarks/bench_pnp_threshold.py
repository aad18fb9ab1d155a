"""The PnP-RMSE outlier rule of ``detect_views`` validated in simulation (no shared data).

Rule: a view is an outlier when its PnP RMSE exceeds ``max(floor, median + k * 1.4826 * MAD)``
over the set's views (k = 3, floor 0.5 px; :func:`handeye.vision.robust.robust_threshold`). Noise
model: corners with i.i.d. Gaussian errors of standard deviation sigma per axis; a view's PnP RMSE
is then about ``sigma * sqrt(2 - 12 / M)`` for M corners, with a spread that shrinks as ``1 /
sqrt(M)``, so the median + 3 robust sigmas bound the good views' RMSE with a false-rejection rate
of about 0.1% per view, and the floor keeps sub-pixel sets (where the MAD is tiny) from rejecting
views over differences nobody would act on.

Measured per regime (sigma 0.05, 0.2, 0.5, 1.0 px; 15-view sets of a 9 x 11 chessboard at random
poses, K of a 1280 x 720 camera; 200 sets each): the fraction of good views rejected, and the
fraction of views with one corner displaced by 8 px (the fault of the issue: a corner the
detector did not refine) that are rejected. Run from the repository root:

    .venv/bin/python benchmarks/bench_pnp_threshold.py [--sets 200]
"""

from __future__ import annotations

import argparse
import sys

import numpy as np

from handeye.geometry.se3 import invert
from handeye.simulation.views import look_at
from handeye.vision import Chessboard, Detection, estimate_pose, project_points
from handeye.vision.robust import robust_threshold

BOARD = Chessboard(9, 11, 0.0202)
K = np.array([[900.0, 0.0, 639.5], [0.0, 900.0, 359.5], [0.0, 0.0, 1.0]])
SIGMAS = (0.05, 0.2, 0.5, 1.0)
BAD_PX = 8.0


def view_rmse(rng: np.random.Generator, sigma: float, bad: bool) -> float:
    """PnP RMSE of one simulated view (one corner BAD_PX off when ``bad``)."""
    P = BOARD.object_points()
    centre = P.mean(axis=0)
    while True:
        d = rng.uniform(0.45, 0.8)
        tilt, az = np.radians(rng.uniform(0, 40)), rng.uniform(0, 2 * np.pi)
        p = centre + d * np.array(
            [np.sin(tilt) * np.cos(az), np.sin(tilt) * np.sin(az), -np.cos(tilt)]
        )
        T = invert(look_at(p, centre, (0.0, 1.0, 0.0)))
        uv = project_points(T, P, K)
        if np.all((uv > 10) & (uv < [1270, 710])):
            break
    uv = uv + rng.normal(0, sigma, uv.shape)
    if bad:
        k = rng.integers(len(uv))
        ang = rng.uniform(0, 2 * np.pi)
        uv[k] += BAD_PX * np.array([np.cos(ang), np.sin(ang)])
    det = Detection(
        "sim", True, ids=np.arange(len(P)), uv=uv, object_points=P, image_size=(1280, 720)
    )
    return estimate_pose(det, K).reproj_rmse_px


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sets", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)
    print("| corner sigma px | good views rejected | views with one corner 8 px off rejected |")
    print("|---|---|---|")
    for s_i, sigma in enumerate(SIGMAS):
        rng = np.random.default_rng([args.seed, s_i])
        false_rej = caught = n_good = n_bad = 0
        for _ in range(args.sets):
            bad = rng.random(15) < 1 / 15
            rmse = np.array([view_rmse(rng, sigma, b) for b in bad])
            thr = robust_threshold(rmse, k=3.0, floor=0.5).threshold
            false_rej += int(np.sum(rmse[~bad] > thr))
            caught += int(np.sum(rmse[bad] > thr))
            n_good += int(np.sum(~bad))
            n_bad += int(np.sum(bad))
        print(
            f"| {sigma} | {false_rej} of {n_good} ({100 * false_rej / n_good:.2f}%) | "
            f"{caught} of {n_bad} ({100 * caught / max(n_bad, 1):.1f}%) |",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
