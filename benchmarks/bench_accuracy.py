"""Error of X against the truth for every method, and the coverage of ML's 95 % bounds.

PnP-simulated captures (the simulator's corners with Gaussian pixel noise, PnP with the true
intrinsics; robot noise on the flange pose or on the joints through forward kinematics), per
cell: median and 90th percentile of X's rotation (deg) and translation (mm) error for the closed
forms, ``lsq-pose``, ``lsq-reproj`` and ``ml``; the fraction of captures whose true error lies
inside ML's 95 % bounds; and the verdict's check (how often a "good" verdict had a true error
above the "good" tolerance).

    PYTHONPATH=src python benchmarks/bench_accuracy.py --captures 200 --workers 2

prints a Markdown table per figure (the tables of ``docs/accuracy.md``).
"""

from __future__ import annotations

import argparse
import os
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

METHODS = ("tsai", "park", "horaud", "shah", "lsq-pose", "lsq-reproj", "ml")


@dataclass(frozen=True)
class Cell:
    """One regime: setup, robot noise (flange deg / mm, or joints), pixel noise, views."""

    setup: str
    robot: str  # "d/m" flange noise deg/mm, or "joints"
    pixel_px: float
    views: int

    @property
    def label(self) -> str:
        robot = "joints (UR5e)" if self.robot == "joints" else self.robot.replace("/", " deg / ")
        robot += "" if self.robot == "joints" else " mm"
        return f"{self.setup}, robot {robot}, {self.pixel_px:g} px, {self.views} views"


CELLS = (
    Cell("eye_in_hand", "0/0", 0.2, 15),
    Cell("eye_in_hand", "0.01/0.1", 0.2, 15),
    Cell("eye_in_hand", "0.05/0.5", 0.2, 15),
    Cell("eye_in_hand", "0.02/0.2", 1.0, 15),
    Cell("eye_in_hand", "0.02/0.2", 0.1, 8),
    Cell("eye_in_hand", "0.02/0.2", 0.2, 30),
    Cell("eye_in_hand", "joints", 0.2, 15),
    Cell("eye_to_hand", "0/0", 0.2, 8),
    Cell("eye_to_hand", "0.01/0.1", 0.2, 15),
    Cell("eye_to_hand", "0.05/0.5", 0.5, 15),
)


def _noise(cell: Cell):
    from handeye.simulation import FlangeNoise, JointNoise, PnPNoise

    if cell.robot == "joints":
        robot = JointNoise()
    else:
        d, m = (float(v) for v in cell.robot.split("/"))
        robot = FlangeNoise(d, m)
    return PnPNoise(cell.pixel_px, robot=robot)


def one_capture(args: tuple[Cell, int]) -> dict[str, object]:
    """Every method's error of X on one capture of ``cell``; ML's bounds and verdict."""
    import warnings

    import handeye
    from handeye.calibration.uncertainty import Uncertainty, x_error_twist
    from handeye.refine import RefineContext, run_refiner
    from handeye.simulation import random_camera_poses
    from handeye.simulation.points import simulate_point_capture

    cell, seed = args
    rng = np.random.default_rng(seed)
    if cell.robot == "joints":  # views the UR5e reaches, with the experiments' board pose
        from handeye.experiments.common import Y_TABLE, random_plan

        T = random_plan(cell.views, rng)
        pc = simulate_point_capture(T, rng, cell.setup, _noise(cell), Y=Y_TABLE)
    else:
        T = random_camera_poses(cell.views, rng)
        pc = simulate_point_capture(T, rng, cell.setup, _noise(cell))
    c = pc.capture
    ctx = RefineContext(pc.object_points, pc.uv, pc.K, pc.dist)
    out: dict[str, object] = {"n": c.n_views}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        closed = handeye.calibrate_all(c.T_base_flange, c.T_cam_target, cell.setup)
        start = min(closed.values(), key=lambda r: r.spread_mm)
        Xs = {m: closed[m].X for m in METHODS if m in closed}
        for r in ("lsq-pose", "lsq-reproj", "ml"):
            res = run_refiner(
                r, c.T_base_flange, c.T_cam_target, start.X, start.Y, cell.setup, ctx
            )
            Xs[r] = res.X
            if r == "ml":
                u = Uncertainty(res.cov_xy[:6, :6], "ml")
                out["cover"] = u.contains(res.X, c.X_true)
                out["bounds"] = (u.rot_deg_95, u.trans_mm_95)
    for m, X in Xs.items():
        e = x_error_twist(c.X_true, X)
        out[m] = (float(np.degrees(np.linalg.norm(e[:3]))), float(1e3 * np.linalg.norm(e[3:])))
    return out


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--captures", type=int, default=200)
    p.add_argument("--workers", type=int, default=2)
    p.add_argument("--cells", type=str, default="all", help="comma-separated indices")
    args = p.parse_args(argv)
    cells = CELLS if args.cells == "all" else [CELLS[int(i)] for i in args.cells.split(",")]
    t0 = time.perf_counter()
    rows = []
    with ProcessPoolExecutor(args.workers) as pool:
        for k, cell in enumerate(cells):
            jobs = [(cell, 1000 * k + s) for s in range(args.captures)]
            res = list(pool.map(one_capture, jobs))
            rows.append((cell, res))
            print(f"# cell {cell.label}: {len(res)} captures, {time.perf_counter() - t0:.0f} s")
    report(rows)


def report(rows) -> None:
    """The Markdown tables: error per method and cell, default vs best, coverage."""
    print("\n| cell | " + " | ".join(METHODS) + " |")
    print("|---|" + "---|" * len(METHODS))
    for cell, res in rows:
        cells = []
        for m in METHODS:
            e = np.array([r[m] for r in res])
            med, p90 = np.median(e, axis=0), np.percentile(e, 90, axis=0)
            cells.append(f"{med[0]:.3f} / {med[1]:.3f} ({p90[0]:.3f} / {p90[1]:.3f})")
        print(f"| {cell.label} | " + " | ".join(cells) + " |")
    print("\n| cell | ml / best other median, rot (best other) | trans (best other) |")
    print("|---|---|---|")
    for cell, res in rows:
        med = {m: np.median(np.array([r[m] for r in res]), axis=0) for m in METHODS}
        others = [m for m in METHODS if m != "ml"]
        b_rot = min(others, key=lambda m: med[m][0])
        b_tr = min(others, key=lambda m: med[m][1])
        print(
            f"| {cell.label} | {med['ml'][0] / med[b_rot][0]:.2f} ({b_rot}) | "
            f"{med['ml'][1] / med[b_tr][1]:.2f} ({b_tr}) |"
        )
    print("\n| cell | captures | rot inside 95 % | trans inside 95 % | median bound deg / mm |")
    print("|---|---|---|---|---|")
    for cell, res in rows:
        cov = np.array([r["cover"] for r in res], dtype=float)
        b = np.median(np.array([r["bounds"] for r in res]), axis=0)
        print(
            f"| {cell.label} | {len(res)} | {100 * cov[:, 0].mean():.0f} % | "
            f"{100 * cov[:, 1].mean():.0f} % | {b[0]:.3f} / {b[1]:.3f} |"
        )


if __name__ == "__main__":
    main()
