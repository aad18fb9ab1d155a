"""Capture-pose planning study behind docs/planning.md.

1. A picture of the paper's plan (N = 19, |Pc| = 0.38 m, r = 0.06 m) and of the pentagram:
   docs/figures/planning_star.png.
2. The table: Tsai's bound and Monte-Carlo errors of the star scheme against the random baseline
   (scheme one) for N = 5, 10, 19 at |Pc| = 0.38 m, r = 0.06 m.
3. The rank correlation (Spearman) between Tsai's bound and the Monte-Carlo median over a sweep
   of r, |Pc|, N and s, overall and within the groups a user chooses from.

Run from the repository root:  .venv/bin/python benchmarks/planning_study.py --seed 0
Noise: handeye.simulation.NoiseModel() (camera 0.05 deg / 0.5 mm, robot 0.01 deg / 0.1 mm, std
per axis), eye-in-hand, the simulator's default ground truth, solver Tsai.
"""

from __future__ import annotations

import argparse
import itertools
import time
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from handeye.planning import (
    default_step,
    plan_star,
    predict_monte_carlo,
    random_baseline,
    tsai_bound,
    valid_steps,
)
from handeye.simulation import NoiseModel

ROOT = Path(__file__).resolve().parents[1]
FIG = ROOT / "docs" / "figures" / "planning_star.png"


def draw(path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig = plt.figure(figsize=(11, 5.2))
    for i, (n, s) in enumerate(((19, 6), (5, 2))):
        ax = fig.add_subplot(1, 2, i + 1, projection="3d")
        T = plan_star(n, 0.06, 0.38, s)
        w, h = 0.2, 0.15
        bx = np.array([-w, w, w, -w, -w]) / 2
        by = np.array([-h, -h, h, h, -h]) / 2
        ax.plot(bx, by, 0 * bx, "k-", lw=1.5)
        ax.plot_trisurf([-w / 2, w / 2, w / 2, -w / 2], [-h / 2, -h / 2, h / 2, h / 2],
                        [0, 0, 0, 0], color="0.85", alpha=0.6)  # fmt: skip
        p = T[:, :3, 3]
        ax.plot(*np.vstack([p, p[:1]]).T, "-", color="0.5", lw=0.8)
        L = 0.04
        for k in range(n):
            for j, c in enumerate("rgb"):
                a = T[k, :3, j] * L
                ax.plot(*np.stack([p[k], p[k] + a]).T, c, lw=1.2)
            ax.text(*(p[k] * [1.25, 1.25, 1.02]), str(k), fontsize=7)
        for k in (0,):
            ax.plot(*np.stack([p[k], [0, 0, 0]]).T, "b:", lw=0.8)
        ax.set_xlabel("x (m)")
        ax.set_ylabel("y (m)")
        ax.set_zlabel("z (m)")
        ax.set_title(f"star {{{n}/{s}}}, r = 0.06 m, |Pc| = 0.38 m\n(x red, y green, z blue)")
        ax.set_xlim(-0.12, 0.12)
        ax.set_ylim(-0.12, 0.12)
        ax.set_zlim(0, 0.42)
        ax.view_init(elev=28, azim=-60)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    print(f"wrote {path.relative_to(ROOT)}")


def deg(x: float) -> str:
    return f"{np.degrees(x):.3f}"


def mm(x: float) -> str:
    return f"{1e3 * x:.2f}"


BASELINES = {
    "random": {},
    "random, narrow (tilt <= 15 deg, roll +-15 deg)": {"max_tilt_deg": 15.0, "max_roll_deg": 15.0},
}


def table(seed: int, trials: int, plans: int) -> None:
    noise = NoiseModel()
    print(f"\n### Scheme vs random baseline (|Pc| = 0.38 m, r = 0.06 m, {trials} trials)\n")
    print("| N | plan | pairs | Tsai bound rot (deg) | Tsai bound trans (mm) | MC rot median "
          "(deg) | MC rot 95% (deg) | MC trans median (mm) | MC trans 95% (mm) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|---|---|")
    for n in (5, 10, 19):
        for pairs in ("all", "consecutive"):
            rng = np.random.default_rng([seed, n, pairs == "all"])
            s = default_step(n, 0.06, 0.38)
            T = plan_star(n, 0.06, 0.38, s)
            b = tsai_bound(T, noise)
            mc = predict_monte_carlo(T, rng, trials, noise=noise, pairs=pairs)
            print(f"| {n} | star {{{n}/{s}}} | {pairs} | {deg(b.rot_sigma_rad)} | "
                  f"{mm(b.trans_sigma_m)} | {deg(mc.rot_median_rad)} | {deg(mc.rot_p95_rad)} | "
                  f"{mm(mc.trans_median_m)} | {mm(mc.trans_p95_m)} |")  # fmt: skip
            for name, kw in BASELINES.items():
                rot, trans, br, bt = [], [], [], []
                for _ in range(plans):
                    R = random_baseline(n, rng, 0.38, **kw)
                    b = tsai_bound(R, noise)
                    br.append(b.rot_sigma_rad)
                    bt.append(b.trans_sigma_m)
                    m = predict_monte_carlo(R, rng, trials // plans, noise=noise, pairs=pairs)
                    rot.append(m.rot_err_rad)
                    trans.append(m.trans_err_m)
                rot, trans = np.concatenate(rot), np.concatenate(trans)
                print(f"| {n} | {name} | {pairs} | {deg(np.median(br))} | {mm(np.median(bt))} | "
                      f"{deg(np.median(rot))} | {deg(np.quantile(rot, 0.95))} | "
                      f"{mm(np.median(trans))} | {mm(np.quantile(trans, 0.95))} |")  # fmt: skip


def sweep(seed: int, trials: int) -> None:
    radii = (0.02, 0.04, 0.06, 0.1, 0.15)
    dists = (0.25, 0.38, 0.6)
    rows = _sweep_rows(seed, trials, radii, dists)
    _print_correlations(rows, trials, radii, dists)
    _print_default_steps(rows, radii, dists)
    _print_every_step(rows)
    _print_trends(rows, radii, dists)


def _sweep_rows(seed: int, trials: int, radii, dists) -> list[dict]:
    """Per star plan of the sweep: N, r (m), |Pc| (m), s, Tsai's bound (rad, m) and the
    Monte-Carlo medians (rad, m) with all and with consecutive pairs."""
    noise = NoiseModel()
    rows = []
    for n, r, d in itertools.product((5, 10, 19), radii, dists):
        for s in valid_steps(n):
            T = plan_star(n, r, d, s)
            b = tsai_bound(T, noise)
            row = {"n": n, "r": r, "d": d, "s": s, "br": b.rot_sigma_rad, "bt": b.trans_sigma_m}
            for pairs in ("all", "consecutive"):
                rng = np.random.default_rng([seed, n, s, int(1e3 * r), int(1e3 * d), len(pairs)])
                mc = predict_monte_carlo(T, rng, trials, noise=noise, pairs=pairs)
                row[f"mr_{pairs}"] = mc.rot_median_rad
                row[f"mt_{pairs}"] = mc.trans_median_m
            rows.append(row)
    return rows


def _rho(sub, pairs):
    """Spearman's rho between the bound and the Monte-Carlo median: rotation, translation."""
    a = spearmanr([x["br"] for x in sub], [x[f"mr_{pairs}"] for x in sub]).statistic
    b = spearmanr([x["bt"] for x in sub], [x[f"mt_{pairs}"] for x in sub]).statistic
    return a, b


def _print_correlations(rows, trials: int, radii, dists) -> None:
    """The table of rank correlations: overall, per N, default step only, s at N = 19."""
    print(f"\n### Rank correlation over the sweep ({len(rows)} plans, {trials} trials each)\n")
    print(f"r in {radii} m, |Pc| in {dists} m, N in (5, 10, 19), every s <= N/2 coprime with N.\n")
    print("| subset | pairs | plans | Spearman rho, rotation | Spearman rho, translation |")
    print("|---|---|---|---|---|")
    for pairs in ("all", "consecutive"):
        a, b = _rho(rows, pairs)
        print(f"| all plans | {pairs} | {len(rows)} | {a:.2f} | {b:.2f} |")
        for n in (5, 10, 19):
            sub = [x for x in rows if x["n"] == n]
            a, b = _rho(sub, pairs)
            print(f"| N = {n} | {pairs} | {len(sub)} | {a:.2f} | {b:.2f} |")
        sub = [x for x in rows if x["s"] == default_step(x["n"], x["r"], x["d"])]
        a, b = _rho(sub, pairs)
        print(f"| default step only (r, |Pc|, N vary) | {pairs} | {len(sub)} | {a:.2f} | "
              f"{b:.2f} |")  # fmt: skip
        # Choosing s at N = 19 for fixed r, |Pc|: mean rho over the 15 (r, |Pc|) groups.
        ra, rb = [], []
        for r, d in itertools.product(radii, dists):
            sub = [x for x in rows if x["n"] == 19 and x["r"] == r and x["d"] == d]
            a, b = _rho(sub, pairs)
            ra.append(a)
            rb.append(b)
        print(f"| N = 19, s varies (mean over 15 (r, |Pc|) groups) | {pairs} | 9 each | "
              f"{np.mean(ra):.2f} | {np.mean(rb):.2f} |")  # fmt: skip


def _print_default_steps(rows, radii, dists) -> None:
    """Per (r, |Pc|) at N = 19: the default step against the Monte-Carlo best one."""
    print("\n### Does the default step pick the Monte-Carlo best? (N = 19)\n")
    print("| r (m) | |Pc| (m) | default s | MC-best s (all pairs, trans) | ratio all | "
          "MC-best s (consecutive, trans) | ratio consecutive |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for r, d in itertools.product(radii, dists):
        sub = [x for x in rows if x["n"] == 19 and x["r"] == r and x["d"] == d]
        sd = default_step(19, r, d)
        dflt = next(x for x in sub if x["s"] == sd)
        cells = []
        for pairs in ("all", "consecutive"):
            best = min(sub, key=lambda x: x[f"mt_{pairs}"])
            cells += [str(best["s"]), f"{dflt[f'mt_{pairs}'] / best[f'mt_{pairs}']:.2f}"]
        print(f"| {r} | {d} | {sd} | " + " | ".join(cells) + " |")


def _print_every_step(rows) -> None:
    """Every step at N = 19, r = 0.06 m, |Pc| = 0.38 m: bound and Monte-Carlo medians."""
    print("\n### Every step at N = 19, r = 0.06 m, |Pc| = 0.38 m\n")
    print("| s | bound rot (deg) | MC rot, all (deg) | MC rot, consecutive (deg) | "
          "bound trans (mm) | MC trans, all (mm) | MC trans, consecutive (mm) |")  # fmt: skip
    print("|---|---|---|---|---|---|---|")
    for x in rows:
        if x["n"] == 19 and x["r"] == 0.06 and x["d"] == 0.38:
            print(f"| {x['s']} | {deg(x['br'])} | {deg(x['mr_all'])} | "
                  f"{deg(x['mr_consecutive'])} | {mm(x['bt'])} | {mm(x['mt_all'])} | "
                  f"{mm(x['mt_consecutive'])} |")  # fmt: skip


def _print_trends(rows, radii, dists) -> None:
    """The default step's errors at N = 19 as r varies and as |Pc| varies (paper figures 5, 6)."""
    print("\n### Trends at N = 19, |Pc| = 0.38 m, default step (paper figure 5: r varies)\n")
    print("| r (m) | s | bound rot (deg) | MC rot (deg) | bound trans (mm) | MC trans (mm) |")
    print("|---|---|---|---|---|---|")
    for r in radii:
        sd = default_step(19, r, 0.38)
        x = next(x for x in rows if x["n"] == 19 and x["r"] == r and x["d"] == 0.38
                 and x["s"] == sd)  # fmt: skip
        print(f"| {r} | {sd} | {deg(x['br'])} | {deg(x['mr_all'])} | {mm(x['bt'])} | "
              f"{mm(x['mt_all'])} |")  # fmt: skip
    print("\n### Trends at N = 19, r = 0.06 m, default step (paper figure 6: |Pc| varies)\n")
    print("| |Pc| (m) | s | bound rot (deg) | MC rot (deg) | bound trans (mm) | MC trans (mm) |")
    print("|---|---|---|---|---|---|")
    for d in dists:
        sd = default_step(19, 0.06, d)
        x = next(x for x in rows if x["n"] == 19 and x["r"] == 0.06 and x["d"] == d
                 and x["s"] == sd)  # fmt: skip
        print(f"| {d} | {sd} | {deg(x['br'])} | {deg(x['mr_all'])} | {mm(x['bt'])} | "
              f"{mm(x['mt_all'])} |")  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--trials", type=int, default=400, help="Monte-Carlo trials per table row")
    ap.add_argument("--sweep-trials", type=int, default=100, help="trials per sweep plan")
    ap.add_argument("--plans", type=int, default=20, help="random baseline plans per row")
    ap.add_argument("--no-figure", action="store_true")
    args = ap.parse_args()
    t0 = time.perf_counter()
    if not args.no_figure:
        draw(FIG)
    table(args.seed, args.trials, args.plans)
    sweep(args.seed, args.sweep_trials)
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
