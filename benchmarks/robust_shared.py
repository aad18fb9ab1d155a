"""The robust default on every shared data set: which views it leaves out, and the spread and
held-out errors with and without it.

``run_pipeline`` with its default (``robust="ransac"``) and with ``robust="none"``, same run
otherwise; the spread and held-out columns are over the views each run kept. The last column is
the ``none`` run's held-out translation error restricted to the views the robust run kept: the
like-for-like comparison of the two calibrations on the same views. Prints a Markdown table.
Run from the repository root:

    .venv/bin/python benchmarks/robust_shared.py
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import time  # noqa: E402
import warnings  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from handeye.io import load_dataset  # noqa: E402
from handeye.pipeline import run_pipeline  # noqa: E402

DATA = Path(__file__).resolve().parents[1] / ".." / "shared" / "datasets"
SETS = {
    "ric_charuco": DATA / "ric_charuco",
    "ric_10x10": DATA / "ric_10x10",
    "fishros i5": DATA / "fishros_aubo" / "base_aubo_i5_data.csv",
    "fishros i10": DATA / "fishros_aubo" / "base_hand_on_eye_test_data_aubo_i10_test_data.csv",
    "ethz_robot_arm": DATA / "ethz_robot_arm",
}


def _rms(values) -> float:
    v = np.asarray([x for x in values if x is not None and np.isfinite(x)], dtype=float)
    return float(np.sqrt(np.mean(v**2))) if len(v) else float("nan")


def _row(label: str, mode: str, r, same_views: str) -> str:
    left = [Path(f).name for f, why in r.skipped if why.startswith("robust")]
    px = _rms(v.heldout_px for v in r.views)
    cells = [
        label,
        mode,
        str(len(r.view_names)),
        ", ".join(left) or "-",
        r.method,
        f"{r.chosen.spread_mm:.3g}",
        f"{r.chosen.spread_deg:.3g}",
        f"{_rms(v.heldout_trans_mm for v in r.views):.3g}",
        f"{_rms(v.heldout_rot_deg for v in r.views):.3g}",
        "-" if np.isnan(px) else f"{px:.3g}",
        same_views,
    ]
    return "| " + " | ".join(cells) + " |"


def main() -> None:
    print(
        "| data set | robust | views used | left out by robust | chosen | spread mm | spread deg "
        "| held-out mm (RMS) | held-out deg (RMS) | held-out px | held-out mm on the same kept "
        "views without robust |"
    )
    print("|---|---|---:|---|---|---:|---:|---:|---:|---:|---:|")
    t0 = time.perf_counter()
    for label, path in SETS.items():
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            robust = run_pipeline(load_dataset(path))
            plain = run_pipeline(load_dataset(path), robust="none")
        kept = set(robust.view_names)
        same = _rms(v.heldout_trans_mm for v in plain.views if v.name in kept)
        print(_row(label, "ransac", robust, ""), flush=True)
        print(_row(label, "none", plain, f"{same:.3g}"), flush=True)
    print(
        f"\n{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {time.perf_counter() - t0:.0f} s"
    )


if __name__ == "__main__":
    main()
