"""Benchmarks of the refinement (issue 3): speed, and quality over seeds. Not tests.

    .venv/bin/python benchmarks/bench_refine.py speed      # needs mealpy 3.0 (the bench extra)
    .venv/bin/python benchmarks/bench_refine.py quality [--seeds 30] [--budget 60000]

speed: one DLH-GWO-DE run, 30 wolves x 500 iterations on 19 random views (the paper objective on
the 18 consecutive motions), best and median of 7 repeats; beside it mealpy 3.0
``GWO.OriginalGWO`` (30 x 500) on the same objective written as a per-candidate function, and the
per-evaluation cost of each.

quality: for the paper's scheme (``handeye.planning.plan_star(19, 0.06, 0.38)``) and for 19 random
views (``handeye.simulation.random_camera_poses``), per seed: a simulated capture with the default
noise model (camera 0.05 deg / 0.5 mm, robot 0.01 deg / 0.1 mm per axis), Tsai on consecutive
pairs as the start, then GWO, IGWO, DE, DLH-GWO-DE (equal budgets, seed = the trial's seed) and
LM (from the same start, as many evaluations as it takes, at most the budget). Reports median
and IQR of the final objective, of e1 and e2, and of the ground-truth rotation (deg) and
translation (mm) error, and draws the convergence curves (docs/figures/refine_convergence.png).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np

from handeye.calibration import calibrate
from handeye.geometry.se3 import invert, pose_distance
from handeye.optimizers import minimize_dlh_gwo_de
from handeye.refine import refine_x
from handeye.refine.objectives import PaperObjective, vector_from_transform
from handeye.simulation import random_camera_poses, simulate_capture
from handeye.solvers.motions import motions_from_poses

ROOT = Path(__file__).resolve().parents[1]
FIGURES = ROOT / "docs" / "figures"
OPTIMIZERS = ("gwo", "igwo", "de", "dlh-gwo-de", "lm")


def _scene(seed: int, layout: str):
    rng = np.random.default_rng(seed)
    if layout == "scheme":
        from handeye.planning import plan_star

        poses = plan_star(19, 0.06, 0.38)
    else:
        poses = random_camera_poses(19, rng)
    cap = simulate_capture(poses, rng)
    X0 = calibrate(cap.T_base_flange, cap.T_cam_target, method="tsai", pairs="consecutive").X
    return cap, X0


def per_candidate_paper(A: np.ndarray, B: np.ndarray):
    """Eq. (7) for one candidate [q, t] as mealpy wants it (numpy over the motions)."""
    RA, pA = A[:, :3, :3], A[:, :3, 3]
    nA = np.linalg.norm(pA, axis=1)

    def f(x: np.ndarray) -> float:
        q = x[:4] / np.linalg.norm(x[:4])
        w, a, b, c = q
        R = np.array(
            [
                [1 - 2 * (b * b + c * c), 2 * (a * b - c * w), 2 * (a * c + b * w)],
                [2 * (a * b + c * w), 1 - 2 * (a * a + c * c), 2 * (b * c - a * w)],
                [2 * (a * c - b * w), 2 * (b * c + a * w), 1 - 2 * (a * a + b * b)],
            ]
        )
        X = np.eye(4)
        X[:3, :3] = R
        X[:3, 3] = x[4:]
        Ah = X @ B @ invert(X)
        e1 = np.sqrt(np.mean(np.sum((RA - Ah[:, :3, :3]) ** 2, axis=(1, 2))))
        e2 = np.sqrt(np.mean((np.linalg.norm(pA - Ah[:, :3, 3], axis=1) / nA) ** 2))
        return float(e1 + e2)

    return f


def speed(repeats: int = 7) -> None:
    cap, X0 = _scene(0, "random")
    m = motions_from_poses(cap.T_base_flange, cap.T_cam_target, pairs="consecutive")
    obj = PaperObjective(m)
    x0 = vector_from_transform(X0)
    lb, ub = x0 - 0.01, x0 + 0.01
    budget = 30 + 500 * 4 * 30  # initial pack + 500 iterations of 4 x 30 candidates
    times = []
    for s in range(repeats):
        t = time.perf_counter()
        res = minimize_dlh_gwo_de(obj, lb, ub, x0, budget=budget, pop=30, seed=s)
        times.append(time.perf_counter() - t)
    ours_us = min(times) / res.nfe * 1e6
    print(f"DLH-GWO-DE 30 x {res.nit} iterations, nfe = {res.nfe}, M = {len(m)} motions")
    print(f"  best {min(times) * 1e3:.1f} ms, median {statistics.median(times) * 1e3:.1f} ms")
    print(f"  {ours_us:.3f} us per evaluation (best run)")
    P = obj(np.repeat(x0[None], 120, axis=0))
    assert P.shape == (120,)
    t = time.perf_counter()
    for _ in range(2000):
        obj(np.repeat(x0[None], 120, axis=0))
    print(
        f"  objective alone, (120, 7) population: {(time.perf_counter() - t) / 2000 * 1e6:.1f} us"
    )

    try:
        import mealpy
        from mealpy import GWO, FloatVar
    except ImportError:
        print("mealpy not installed: .venv/bin/pip install 'mealpy==3.0.*'")
        return
    f = per_candidate_paper(m.A, m.B)
    assert abs(f(x0) - float(obj(x0[None])[0])) < 1e-12
    problem = {"obj_func": f, "bounds": FloatVar(lb=lb, ub=ub), "minmax": "min", "log_to": None}
    mt = []
    for s in range(3):
        model = GWO.OriginalGWO(epoch=500, pop_size=30)
        t = time.perf_counter()
        g = model.solve(problem, seed=s)
        mt.append(time.perf_counter() - t)
    nfe = model.nfe_counter
    mealpy_us = min(mt) / nfe * 1e6
    print(f"mealpy {mealpy.__version__} GWO.OriginalGWO 30 x 500: nfe = {nfe}")
    print(
        f"  best {min(mt):.3f} s, median {statistics.median(mt):.3f} s, "
        f"best f {g.target.fitness:.6g}"
    )
    print(f"  {mealpy_us:.1f} us per evaluation")
    t = time.perf_counter()
    for _ in range(3000):
        f(x0)
    print(f"  the per-candidate function alone: {(time.perf_counter() - t) / 3000 * 1e6:.1f} us")
    print(f"per-evaluation cost ratio (mealpy / ours): {mealpy_us / ours_us:.0f}x")


def _q(values):
    v = np.asarray(values, dtype=float)
    q1, med, q3 = np.percentile(v, [25, 50, 75])
    return med, q3 - q1


def quality(seeds: int, budget: int) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    grid = np.linspace(0, budget, 401)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2), sharey=False)
    for ax, layout in zip(axes, ("scheme", "random"), strict=True):
        t0 = time.perf_counter()
        rows, start, curves = _run_layout(layout, seeds, budget, grid)
        elapsed = time.perf_counter() - t0
        print(f"\n### {layout} poses: {seeds} seeds, budget {budget}, {elapsed:.0f} s\n")
        st = np.array(start)
        _print_table(rows, st)
        _print_comparisons(rows, st, seeds)
        _plot_curves(ax, grid, curves, layout, seeds, budget)
    fig.tight_layout()
    FIGURES.mkdir(parents=True, exist_ok=True)
    out = FIGURES / "refine_convergence.png"
    fig.savefig(out, dpi=110)
    print(f"\nwrote {out.relative_to(ROOT)}")


def _run_layout(layout: str, seeds: int, budget: int, grid: np.ndarray):
    """Every optimizer on every seed of one layout: per optimizer its rows (fobj, e1, e2, rot
    err deg, trans err mm, nfe), the starts' rows, and the relative best-so-far curves."""
    rows = {o: [] for o in OPTIMIZERS}
    start = []
    curves = {o: [] for o in OPTIMIZERS}
    for s in range(seeds):
        cap, X0 = _scene(s, layout)
        a0, d0 = pose_distance(X0, cap.X_true)
        runs = {}
        for o in OPTIMIZERS:
            r = refine_x(
                cap.T_base_flange, cap.T_cam_target, X0, optimizer=o, budget=budget, seed=s
            )
            runs[o] = r
            a, d = pose_distance(r.X, cap.X_true)
            rows[o].append((r.fun, r.e1, r.e2, np.degrees(a), 1e3 * d, r.nfev))
        start.append((r.fun0, r.e1_0, r.e2_0, np.degrees(a0), 1e3 * d0))
        best = min(r.fun for r in runs.values())
        for o, r in runs.items():
            # Best-so-far on a common grid (before the first record: the start value).
            idx = np.searchsorted(r.history[:, 0], grid, side="right") - 1
            c = np.where(idx >= 0, r.history[np.maximum(idx, 0), 1], r.fun0)
            curves[o].append((c - best) / r.fun0)
    return rows, start, curves


def _print_table(rows, st: np.ndarray) -> None:
    """The markdown table of medians (IQR) of the start and of each optimizer."""
    print(
        "| method | fobj median (IQR) | e1 x1e-3 | e2 x1e-3 | rot err deg median (IQR) "
        "| trans err mm median (IQR) | nfe median |"
    )
    print("|---|---|---|---|---|---|---|")
    cols = [_q(st[:, k]) for k in range(5)]
    print(
        f"| Tsai (start) | {cols[0][0]:.6f} ({cols[0][1]:.2e}) | {cols[1][0] * 1e3:.4f} "
        f"| {cols[2][0] * 1e3:.4f} | {cols[3][0]:.4f} ({cols[3][1]:.4f}) "
        f"| {cols[4][0]:.3f} ({cols[4][1]:.3f}) | - |"
    )
    for o in OPTIMIZERS:
        a = np.array(rows[o])
        cols = [_q(a[:, k]) for k in range(6)]
        print(
            f"| {o} | {cols[0][0]:.6f} ({cols[0][1]:.2e}) | {cols[1][0] * 1e3:.4f} "
            f"| {cols[2][0] * 1e3:.4f} | {cols[3][0]:.4f} ({cols[3][1]:.4f}) "
            f"| {cols[4][0]:.3f} ({cols[4][1]:.3f}) | {cols[5][0]:.0f} |"
        )


def _print_comparisons(rows, st: np.ndarray, seeds: int) -> None:
    """Paired comparisons per seed, and DLH-GWO-DE's change against the start."""
    f = {o: np.array(rows[o])[:, 0] for o in OPTIMIZERS}
    rot = {o: np.array(rows[o])[:, 3] for o in OPTIMIZERS}
    tr = {o: np.array(rows[o])[:, 4] for o in OPTIMIZERS}
    for a_, b_ in [
        ("dlh-gwo-de", "igwo"),
        ("dlh-gwo-de", "lm"),
        ("igwo", "lm"),
        ("dlh-gwo-de", "de"),
    ]:
        print(
            f"\n{a_} vs {b_}: lower fobj in {np.sum(f[a_] < f[b_])}/{seeds} seeds "
            f"(ties {np.sum(f[a_] == f[b_])}); median fobj ratio "
            f"{np.median(f[a_] / f[b_]):.6f}; lower rot err in "
            f"{np.sum(rot[a_] < rot[b_])}/{seeds}; lower trans err in "
            f"{np.sum(tr[a_] < tr[b_])}/{seeds}"
        )
    rel = (st[:, 0] - f["dlh-gwo-de"]) / st[:, 0]
    print(f"\nDLH-GWO-DE fobj reduction vs Tsai start: median {100 * np.median(rel):.2f} %")
    rr = (st[:, 3] - rot["dlh-gwo-de"]) / st[:, 3]
    tt = (st[:, 4] - tr["dlh-gwo-de"]) / st[:, 4]
    print(
        f"DLH-GWO-DE ground-truth change vs start: rot median {100 * np.median(rr):.1f} %, "
        f"trans median {100 * np.median(tt):.1f} % (positive = better)"
    )


def _plot_curves(ax, grid: np.ndarray, curves, layout: str, seeds: int, budget: int) -> None:
    """One layout's panel: median and IQR of each optimizer's relative best-so-far curve."""
    for o in OPTIMIZERS:
        c = np.array(curves[o])
        lo, med, hi = np.percentile(c, [25, 50, 75], axis=0)
        x = grid if o != "lm" else np.maximum(grid, 1)
        (line,) = ax.plot(x, np.maximum(med, 1e-9), label=o)
        ax.fill_between(
            x, np.maximum(lo, 1e-9), np.maximum(hi, 1e-9), alpha=0.2, color=line.get_color()
        )
    ax.set_yscale("log")
    ax.set_xscale("symlog", linthresh=100)
    ax.set_xlim(0, budget)
    ax.set_xlabel("objective evaluations")
    ax.set_ylabel("(best-so-far fobj - seed's best) / fobj(start), floor 1e-9")
    ax.set_title(f"{layout} poses, N = 19, {seeds} seeds: median and IQR")
    ax.legend()


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("mode", choices=["speed", "quality"])
    p.add_argument("--seeds", type=int, default=30)
    p.add_argument("--budget", type=int, default=60000)
    args = p.parse_args()
    if args.mode == "speed":
        speed()
    else:
        quality(args.seeds, args.budget)


if __name__ == "__main__":
    main()
