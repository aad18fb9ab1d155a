"""Wall time of ``handeye calibrate`` against the number of views, with main's as reference.

Simulated eye-in-hand pose tables (no images) of N = 15, 50, 200, 1000 views are written as
native data sets to a temporary folder and run through the command line as subprocesses,
``handeye calibrate DIR --out OUT --quiet --no-html --refiner lsq-pose`` (held-out evaluation
on: every closed form and the refiner, each view held out once), with this checkout's
``src`` and, as the reference measured in the same run, another checkout's (``--reference``,
e.g. the commit before the held-out folds reused the all-pairs moments) up to
``--reference-max`` views. Per run: the wall time, and the stage timings of result.json. Run:

    .venv/bin/python benchmarks/bench_calibrate_n.py [--sizes 15 50 200 1000]
        [--reference /path/to/other/checkout] [--reference-max 200]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from handeye.io import Dataset, save_native
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture

HERE = Path(__file__).resolve().parents[1]
ARGS = ["--quiet", "--no-html", "--refiner", "lsq-pose"]


def write_set(root: Path, n: int) -> Path:
    """A simulated native data set of n views at root (returned)."""
    rng = np.random.default_rng(n)
    cap = simulate_capture(random_camera_poses(n, rng), rng, "eye_in_hand", NoiseModel())
    d = Dataset(
        name=f"sim{n}",
        setup="eye_in_hand",
        T_base_flange=cap.T_base_flange,
        T_cam_target=cap.T_cam_target,
        image_paths=None,
        view_names=[f"v{i}" for i in range(n)],
        camera=None,
        target=None,
        source=root,
    )
    save_native(d, root)
    return root


def run(src: Path, data: Path, out: Path) -> tuple[float, dict[str, float]]:
    """Wall seconds and stage timings of one ``handeye calibrate`` with ``src`` first."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    t0 = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "handeye", "calibrate", str(data), "--out", str(out), *ARGS],
        env=env,
        check=True,
        stdout=subprocess.DEVNULL,
    )
    dt = time.perf_counter() - t0
    timings = json.loads((out / "result.json").read_text()).get("timings_s", {})
    return dt, {k: float(v) for k, v in timings.items()}


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[15, 50, 200, 1000])
    ap.add_argument("--reference", type=Path, default=None)
    ap.add_argument("--reference-max", type=int, default=200)
    args = ap.parse_args(argv)
    print(
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
        f"{os.cpu_count()} cpu, python {platform.python_version()}, numpy {np.__version__}"
    )
    print(f"command: handeye calibrate DIR --out OUT {' '.join(ARGS)}")
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            data = write_set(Path(tmp) / f"set{n}", n)
            dt, st = run(HERE / "src", data, Path(tmp) / f"out{n}")
            stages = ", ".join(f"{k} {v:.2f}" for k, v in st.items())
            line = f"N={n:<5d} this checkout {dt:8.1f} s ({stages})"
            if args.reference is not None and n <= args.reference_max:
                rt, _ = run(args.reference / "src", data, Path(tmp) / f"ref{n}")
                line += f"; reference {rt:8.1f} s; reference / this = {rt / dt:.1f}"
            print(line, flush=True)


if __name__ == "__main__":
    main()
