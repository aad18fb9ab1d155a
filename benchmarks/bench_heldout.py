"""Held-out evaluation of closed forms: folds from the all-pairs moments against re-solving.

``heldout_errors`` with ``closed_form_fit(method)`` (every fold from the all-pairs moments minus
the held-out view's pairs) against the same evaluation with a fit function that re-solves each
fold alone (what every fold cost before), on simulated eye-in-hand captures, interleaved in one
run; the ratio, and the largest difference of the held-out errors. Run:

    .venv/bin/python benchmarks/bench_heldout.py [--sizes 50 100 200] [--methods park tsai shah]
"""

from __future__ import annotations

import argparse
import os
import platform
import time
import warnings

import numpy as np

import handeye
from handeye.calibration import calibrate
from handeye.calibration.evaluation import closed_form_fit, heldout_errors
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[50, 100, 200])
    ap.add_argument("--methods", nargs="+", default=["park", "tsai", "shah"])
    args = ap.parse_args(argv)
    warnings.simplefilter("ignore", handeye.HandEyeWarning)
    print(
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
        f"{os.cpu_count()} cpu, python {platform.python_version()}, numpy {np.__version__}"
    )
    print("N     method      from moments   re-solved   ratio   max |diff| mm")
    for n in args.sizes:
        rng = np.random.default_rng(n)
        cap = simulate_capture(random_camera_poses(n, rng), rng, "eye_in_hand", NoiseModel())
        F, C = cap.T_base_flange, cap.T_cam_target
        for m in args.methods:

            def refit(Ft, Ct, train, m=m):
                r = calibrate(Ft, Ct, "eye_in_hand", m, "all")
                return r.X, r.Y

            t0 = time.perf_counter()
            fast = heldout_errors(F, C, "eye_in_hand", closed_form_fit(m, "eye_in_hand"))
            t1 = time.perf_counter()
            slow = heldout_errors(F, C, "eye_in_hand", refit)
            t2 = time.perf_counter()
            diff = float(np.max(np.abs(fast.trans_err_mm - slow.trans_err_mm)))
            ratio = (t2 - t1) / (t1 - t0)
            print(
                f"{n:<5d} {m:10s} {t1 - t0:10.2f} s {t2 - t1:10.2f} s {ratio:6.1f}x   {diff:.1e}",
                flush=True,
            )


if __name__ == "__main__":
    main()
