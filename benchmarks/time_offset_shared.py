"""The camera clock offset of ``ethz_robot_arm`` estimated, and what pairing at it changes.

Runs :func:`handeye.io.time_offset.estimate_time_offset` on the full streams (the camera stream
inverted to ``T_cam_target``), then the pipeline (``lsq-pose`` from the best closed form, no
held-out loop) on the default views (every 25th camera sample) paired at offset 0 and at the
estimate, and prints the Markdown section of ``docs/results.md``:

    PYTHONPATH=src python benchmarks/time_offset_shared.py
"""

from __future__ import annotations

import sys
import time
import warnings
from pathlib import Path

from handeye.geometry.se3 import invert
from handeye.io import load_ethz, read_pose_stream
from handeye.io.time_offset import estimate_time_offset
from handeye.pipeline import run_pipeline

ETH = Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets" / "ethz_robot_arm"
ROBOT = ETH / "robot_arm_complete_bag_color_and_ir_base_link_sr300_hinge.csv"
CAMERA = ETH / "robot_arm_complete_bag_color_and_ir_target_ir.csv"


def main() -> int:
    t_r, F, _ = read_pose_stream(ROBOT)
    t_c, T_target_cam, _ = read_pose_stream(CAMERA)
    t0 = time.perf_counter()
    est = estimate_time_offset(t_r, F, t_c, invert(T_target_cam))
    dt = time.perf_counter() - t0
    print(
        f"Estimate: {1e3 * est.offset_s:.1f} ms +- {1e3 * est.sigma_s:.1f} ms (jackknife over "
        f"time blocks; rotation-rate correlation alone {1e3 * est.coarse_s:.1f} ms, peak "
        f"correlation {est.correlation:.3f}; {est.n_samples} camera samples; {dt:.1f} s).\n"
    )
    print("| pairing offset | views | method | spread mm | spread deg |")
    print("|---|---:|---|---:|---:|")
    for label, offset in (("0 (the default)", 0.0), ("estimate", est.offset_s)):
        ds = load_ethz(ETH, time_offset_s=offset)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            res = run_pipeline(ds, refiners=("lsq-pose",), heldout=False, select="auto")
        m = res.methods[res.method]
        print(
            f"| {label} | {len(res.view_names)} | {res.method} | {m.spread_mm:.2f} | "
            f"{m.spread_deg:.3f} |"
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
