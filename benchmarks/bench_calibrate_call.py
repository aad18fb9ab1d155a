"""One ``handeye.calibrate()`` call against one ``cv2.calibrateHandEye`` call; what checks cost.

A simulated eye-in-hand capture of N views (default 10; 0.01 deg / 0.1 mm robot noise and the
simulator's default camera noise). Timed in one process, interleaved call by call, each side
``--calls`` times per round and ``--rounds`` rounds, the median round reported (wall and CPU of
this process, per call):

- ``cv2``: ``cv2.calibrateHandEye`` (Park), its default pairing (consecutive views);
- ``calibrate``: ``handeye.calibrate(F, C, "eye_in_hand", "park")`` with its defaults (all
  pairs, input validation, the degeneracy diagnostics, the checks of the result: plausibility,
  the scale test, each view judged against its own noise);
- ``solve``: the same closed form without the checks of the result
  (``handeye.calibration.solve.solve_closed_form``), to show what the checks cost.

Targets (issue 23): ``calibrate`` at most 2x ``cv2``, and its checks (calibrate minus solve) at
most the solve. Both sides single-threaded (OpenBLAS and OpenCV set to one thread before import,
as in bench_closed_forms). Run:

    .venv/bin/python benchmarks/bench_calibrate_call.py [--views 10] [--calls 50] [--rounds 7]
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import platform  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import cv2  # noqa: E402
import numpy as np  # noqa: E402

import handeye  # noqa: E402
from handeye.calibration.solve import solve_closed_form  # noqa: E402
from handeye.setup import Setup  # noqa: E402
from handeye.simulation import NoiseModel, random_camera_poses, simulate_capture  # noqa: E402

cv2.setNumThreads(1)


def sides(F: np.ndarray, C: np.ndarray) -> dict:
    """The three calls timed, by name."""
    setup = Setup.EYE_IN_HAND
    RF, tF, RC, tC = F[:, :3, :3], F[:, :3, 3], C[:, :3, :3], C[:, :3, 3]
    return {
        "cv2": lambda: cv2.calibrateHandEye(RF, tF, RC, tC, method=cv2.CALIB_HAND_EYE_PARK),
        "calibrate": lambda: handeye.calibrate(F, C, "eye_in_hand", "park"),
        "solve": lambda: solve_closed_form(F, C, setup, "park"),
    }


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", type=int, default=10)
    ap.add_argument("--calls", type=int, default=50)
    ap.add_argument("--rounds", type=int, default=7)
    args = ap.parse_args(argv)
    rng = np.random.default_rng(0)
    cap = simulate_capture(random_camera_poses(args.views, rng), rng, noise=NoiseModel())
    calls = sides(cap.T_base_flange, cap.T_cam_target)
    warnings.simplefilter("ignore")  # a suspect view's warning would be timed, not read
    times: dict[str, list[tuple[float, float]]] = {k: [] for k in calls}
    for f in calls.values():
        f()  # warm-up: imports and caches
    for _ in range(args.rounds):
        for name, f in calls.items():
            w, c = time.perf_counter(), time.process_time()
            for _ in range(args.calls):
                f()
            dw, dc = time.perf_counter() - w, time.process_time() - c
            times[name].append((dw / args.calls, dc / args.calls))
    med = {k: np.median(np.array(v), axis=0) * 1e3 for k, v in times.items()}
    print(
        f"{time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
        f"{os.cpu_count()} cpu, load {os.getloadavg()[0]:.2f}, python "
        f"{platform.python_version()}, numpy {np.__version__}, opencv {cv2.__version__}, "
        f"handeye {handeye.__version__}; N = {args.views} views, median of {args.rounds} rounds "
        f"of {args.calls} calls"
    )
    for k, (w, c) in med.items():
        print(f"{k:10s} {w:7.3f} ms wall  {c:7.3f} ms CPU  ({c / med['cv2'][1]:5.2f}x cv2, CPU)")
    ratio = med["calibrate"][1] / med["cv2"][1]
    checks = med["calibrate"][1] - med["solve"][1]
    ok = "met" if ratio <= 2.0 else "**not met**"
    print(f"calibrate / cv2: {ratio:.2f}x CPU, target <= 2x: {ok}")
    ok = "met" if checks <= med["solve"][1] else "**not met**"
    print(f"checks {checks:.3f} ms against the solve's {med['solve'][1]:.3f} ms: {ok}")


if __name__ == "__main__":
    main()
