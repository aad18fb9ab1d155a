"""Wall and CPU time and memory of ``handeye calibrate`` against the number of views.

Simulated eye-in-hand pose tables (no images) of N = 15, 50, 200, 1000 views are written as
native data sets to a temporary folder and run through the command line as subprocesses,
``handeye calibrate DIR --out OUT --quiet --no-html --refiner lsq-pose`` (held-out evaluation
on: every closed form and the refiner, each view held out once), with this checkout's
``src`` and, as the reference measured in the same run, another checkout's (``--reference``,
e.g. the commit before the held-out folds reused the all-pairs moments) up to
``--reference-max`` views. Per run: the wall time, the CPU time (user + sys) and peak RSS of
the process (``os.wait4``), the stage timings of result.json, and at the end each target of
issue 23 next to its figure (N = 200 <= 10 s, N = 1000 <= 60 s, growth 50 -> 200 <= 5x,
peak memory at 1000 <= 300 MB). Run:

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


def run(src: Path, data: Path, out: Path) -> tuple[float, float, float, dict[str, float]]:
    """Wall seconds, CPU seconds (user + sys), peak RSS (MB) and stage timings of one
    ``handeye calibrate`` with ``src`` first on the path."""
    env = {**os.environ, "PYTHONPATH": str(src)}
    cmd = [sys.executable, "-m", "handeye", "calibrate", str(data), "--out", str(out), *ARGS]
    t0 = time.perf_counter()
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL)
    _, status, usage = os.wait4(proc.pid, 0)
    dt = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)
    if proc.returncode:
        raise SystemExit(f"{' '.join(cmd)} exited {proc.returncode}")
    timings = json.loads((out / "result.json").read_text()).get("timings_s", {})
    cpu, rss_mb = usage.ru_utime + usage.ru_stime, usage.ru_maxrss / 1024.0
    return dt, cpu, rss_mb, {k: float(v) for k, v in timings.items()}


#: The issue's targets: seconds at N views, growth from 50 to 200 views, peak MB at 1000.
TIME_TARGETS = {200: 10.0, 1000: 60.0}
GROWTH_TARGET, MEMORY_TARGET_MB = 5.0, 300.0


def verdicts(rows: dict[int, tuple[float, float, float]]) -> list[str]:
    """Each target next to its measured figure (CPU seconds; wall beside)."""
    out = []
    for n, limit in TIME_TARGETS.items():
        if n in rows:
            wall, cpu, _ = rows[n]
            ok = "met" if cpu <= limit else "**not met**"
            out.append(
                f"N = {n}: {cpu:.1f} s CPU ({wall:.1f} s wall), target <= {limit:g} s: {ok}"
            )
    if 50 in rows and 200 in rows:
        g = rows[200][1] / rows[50][1]
        ok = "met" if g <= GROWTH_TARGET else "**not met**"
        out.append(f"growth 50 -> 200 views: {g:.2f}x CPU, target <= {GROWTH_TARGET:g}x: {ok}")
    if 1000 in rows:
        mb = rows[1000][2]
        ok = "met" if mb <= MEMORY_TARGET_MB else "**not met**"
        out.append(
            f"peak memory at N = 1000: {mb:.0f} MB, target <= {MEMORY_TARGET_MB:g} MB: {ok}"
        )
    return out


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sizes", type=int, nargs="+", default=[15, 50, 200, 1000])
    ap.add_argument("--reference", type=Path, default=None)
    ap.add_argument("--reference-max", type=int, default=200)
    args = ap.parse_args(argv)
    print(
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
        f"{os.cpu_count()} cpu, load {' '.join(f'{x:.2f}' for x in os.getloadavg())}, "
        f"python {platform.python_version()}, numpy {np.__version__}"
    )
    print(f"command: handeye calibrate DIR --out OUT {' '.join(ARGS)}")
    rows: dict[int, tuple[float, float, float]] = {}
    with tempfile.TemporaryDirectory() as tmp:
        for n in args.sizes:
            data = write_set(Path(tmp) / f"set{n}", n)
            dt, cpu, mb, st = run(HERE / "src", data, Path(tmp) / f"out{n}")
            rows[n] = (dt, cpu, mb)
            stages = ", ".join(f"{k} {v:.2f}" for k, v in st.items())
            line = f"N={n:<5d} this checkout {dt:8.1f} s wall, {cpu:8.1f} s CPU, {mb:6.0f} MB"
            line += f" ({stages})"
            if args.reference is not None and n <= args.reference_max:
                rt, rcpu, _, _ = run(args.reference / "src", data, Path(tmp) / f"ref{n}")
                line += f"; reference {rt:8.1f} s wall, {rcpu:8.1f} s CPU; ratio {rcpu / cpu:.1f}"
            print(line, flush=True)
    for v in verdicts(rows):
        print(v)


if __name__ == "__main__":
    main()
