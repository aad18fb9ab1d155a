"""Predicted sigmas of X next to its leave-one-view-out scatter, on the shared real data sets.

For each set: the pipeline's default run (its chosen method, its uncertainty, its verdict), then
the chosen method re-run with each view left out; the jackknife standard deviation of X over
those runs, ``sqrt((N - 1) / N * sum_i (x_i - mean)^2)`` per axis in the covariance's
parametrisation, is the data's own figure for the sigma the method predicts.

    PYTHONPATH=src python benchmarks/uncertainty_shared.py [set ...]

prints one Markdown row per set (the uncertainty table of ``docs/results.md``).
"""

from __future__ import annotations

import sys
import warnings
from pathlib import Path

import numpy as np

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets"
SETS = {
    "ric_10x10": DATA / "ric_10x10",
    "ric_charuco": DATA / "ric_charuco",
    "ethz": DATA / "ethz_robot_arm",
    "fishros_i5": DATA / "fishros_aubo" / "base_aubo_i5_data.csv",
    "fishros_i10": DATA / "fishros_aubo" / "base_hand_on_eye_test_data_aubo_i10_test_data.csv",
}


def jackknife_sigma(r) -> tuple[np.ndarray, np.ndarray]:
    """Jackknife sigmas (rot deg (3,), trans mm (3,)) of the chosen method's X."""
    from handeye.calibration.evaluation import closed_form_fit
    from handeye.calibration.uncertainty import x_error_twist
    from handeye.pipeline.closed_forms import CLOSED_FORMS
    from handeye.pipeline.refinement import refined_fit

    m = r.chosen
    F, C = r.T_base_flange, r.T_cam_target
    n = len(F)
    ctx = _context(r)
    if m.refined_from is None:
        fit = closed_form_fit(m.name, r.setup)
    else:
        fit = refined_fit(m.name.split("(")[0], r.setup, CLOSED_FORMS, ctx)
    e = []
    for i in range(n):
        keep = np.arange(n) != i
        X = fit(F[keep], C[keep], keep)[0]
        e.append(x_error_twist(m.X, X))
    e = np.array(e)
    s = np.sqrt((n - 1) / n * np.sum((e - e.mean(axis=0)) ** 2, axis=0))
    return np.degrees(s[:3]), 1e3 * s[3:]


def _context(r):
    from handeye.refine import RefineContext

    vs = r.viewset
    if vs is None:
        return RefineContext()
    return RefineContext([d.object_points for d in vs.detections], vs.uv, vs.K, vs.dist)


def main(names: list[str]) -> None:
    from handeye.io import load_dataset
    from handeye.pipeline import run_pipeline

    print(
        "| set | views | chosen | predicted sigma rot deg (x, y, z) | jackknife rot deg | "
        "predicted sigma trans mm (x, y, z) | jackknife trans mm | 95 % mm / deg | verdict |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    for name in names or list(SETS):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            r = run_pipeline(load_dataset(SETS[name]), heldout=False)
            jr, jt = jackknife_sigma(r)
        u = r.uncertainty

        def f(v, nd):
            return ", ".join(f"{x:.{nd}f}" for x in v)

        print(
            f"| {name} | {len(r.view_names)} | {r.method} | {f(u.sigma_rot_deg, 3)} | "
            f"{f(jr, 3)} | {f(u.sigma_trans_mm, 2)} | {f(jt, 2)} | "
            f"{u.trans_mm_95:.2f} / {u.rot_deg_95:.3f} | {r.verdict.level} |",
            flush=True,
        )
        print(f"<!-- {name}: {r.reason}; verdict: {r.verdict.reason} -->", flush=True)


if __name__ == "__main__":
    main(sys.argv[1:])
