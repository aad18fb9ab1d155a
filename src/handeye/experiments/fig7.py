"""Figure 7 of the paper: refinement from the scheme's Tsai solution, and the "further 19% lower
error than the closed forms" of its conclusion.

Each seed simulates one capture of the star scheme (|Pc| = 0.38 m, r = 0.06 m, N = 19), solves
it with the four closed forms, and refines Tsai's X with DLH-GWO-DE, IGWO, GWO, DE (all with
the same budget of objective evaluations, population 30, box +-0.01 per quaternion component and
+-10 mm, :func:`handeye.refine_x`) and with Levenberg-Marquardt, on the paper's objective
``e1 + e2`` over consecutive motions. Seed k of noise model m uses
``numpy.random.default_rng([seed, m, k])`` for the capture and ``seed * 1000 + k`` for the
optimisers.

Recorded per seed and method (closed forms included): the objective, e1, e2 and the errors of X
against the truth; and for the optimisers the best-so-far objective against evaluations. The
claim is checked as the paper states it (objective of DLH-GWO-DE against the best closed form)
and on the ground truth (error of the refined X against Tsai's).

Outputs in ``out``: ``fig7.csv`` (per noise model, seed and method), ``fig7_curves.csv`` (the
convergence curves on a common grid of evaluations), ``fig7.md`` and ``fig7.png``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

from handeye.experiments.common import (
    METHODS,
    Progress,
    evaluate,
    make_noise,
    quartiles,
    scheme_plan,
    simulate,
    write_csv,
)
from handeye.geometry.se3 import pose_distance
from handeye.simulation import SimulatedCapture

if TYPE_CHECKING:
    from handeye.refine.result import RefineResult

__all__ = ["OPTIMIZERS", "run_fig7"]

#: The optimisers of the comparison, the paper's first.
OPTIMIZERS = ("dlh-gwo-de", "igwo", "gwo", "de", "lm")
_COLUMNS = (
    "noise",
    "seed",
    "method",
    "kind",
    "fobj",
    "e1",
    "e2",
    "rot_err_deg",
    "trans_err_mm",
    "nfe",
)


def run_fig7(
    trials: int = 30,
    seed: int = 0,
    out: Path | None = None,
    noise: tuple[str, ...] = ("pnp", "pnp-joint"),
    budget: int = 12000,
    progress: Progress | None = None,
) -> tuple[list[dict], dict]:
    """Run the figure 7 experiment (module docstring).

    Parameters
    ----------
    trials : int
        Seeds (captures) per noise model.
    seed : int
        Base seed.
    out : path, optional
        Output folder; None writes nothing.
    noise : tuple of str
        Noise models.
    budget : int
        Objective evaluations per optimiser run (LM stops earlier when it converges).
    progress : callable, optional
        ``progress(i, n)`` after each seed.

    Returns
    -------
    rows : list of dict
        One row per noise model, seed and method (closed forms and optimisers).
    curves : dict
        ``{(noise, optimizer): (grid (G,), values (trials, G))}``: best-so-far objective
        relative to Tsai's, ``f / f_tsai``, on a common evaluation grid.
    """
    grid = np.unique(np.geomspace(1, budget, 200).astype(int))
    rows: list[dict] = []
    curves: dict = {}
    total, done = trials * len(noise), 0
    plan = scheme_plan(19, 0.06, 0.38)
    for m, nm in enumerate(noise):
        model = make_noise(nm)
        per_opt: dict[str, list[NDArray]] = {o: [] for o in OPTIMIZERS}
        for k in range(trials):
            cap = simulate(plan, np.random.default_rng([seed, m, k]), model)
            seed_rows, seed_curves = _run_seed(cap, nm, k, seed * 1000 + k, budget, grid)
            rows += seed_rows
            for opt in OPTIMIZERS:
                per_opt[opt].append(seed_curves[opt])
            done += 1
            if progress:
                progress(done, total)
        for opt in OPTIMIZERS:
            curves[(nm, opt)] = (grid, np.array(per_opt[opt]))
    if out is not None:
        _write_outputs(Path(out), rows, curves, trials, seed, budget)
    return rows, curves


def _run_seed(
    cap: SimulatedCapture, nm: str, k: int, opt_seed: int, budget: int, grid: NDArray
) -> tuple[list[dict], dict[str, NDArray]]:
    """One capture: a row per closed form and per optimiser refining Tsai's X, and each
    optimiser's best-so-far curve on ``grid`` relative to Tsai's objective."""
    from handeye.refine import refine_x

    metrics, Xs, _ = evaluate(cap, METHODS)
    rows = []
    for meth in METHODS:
        r = metrics[meth]
        rows.append(
            {
                "noise": nm,
                "seed": k,
                "method": meth,
                "kind": "closed form",
                "fobj": r["e1"] + r["e2"],
                **r,
                "nfe": 0,
            }
        )
    f_tsai = metrics["tsai"]["e1"] + metrics["tsai"]["e2"]
    curves = {}
    for opt in OPTIMIZERS:
        res = refine_x(
            cap.T_base_flange,
            cap.T_cam_target,
            Xs["tsai"],
            "eye_in_hand",
            optimizer=opt,
            objective="paper",
            budget=budget,
            seed=opt_seed,
            pairs="consecutive",
        )
        rows.append(_refined_row(res, cap.X_true, nm, k, opt))
        curves[opt] = _relative_curve(res.history, grid, f_tsai)
    return rows, curves


def _refined_row(res: RefineResult, X_true: NDArray, nm: str, k: int, opt: str) -> dict:
    """The row of one refinement: the paper's terms at the refined X and its errors."""
    ang, dist = pose_distance(res.X, X_true)
    # refine_x() of X alone always reports the paper's terms.
    assert res.e1 is not None and res.e2 is not None
    return {
        "noise": nm,
        "seed": k,
        "method": opt,
        "kind": "refined from tsai",
        "fobj": res.e1 + res.e2,
        "e1": res.e1,
        "e2": res.e2,
        "rot_err_deg": float(np.degrees(ang)),
        "trans_err_mm": float(1e3 * dist),
        "nfe": int(res.nfev),
    }


def _relative_curve(history: NDArray, grid: NDArray, f_tsai: float) -> NDArray:
    """Best-so-far objective over ``grid`` divided by Tsai's; before the first record, the
    start (Tsai)."""
    h_n, h_f = history[:, 0], history[:, 1]
    idx = np.searchsorted(h_n, grid, side="right") - 1
    vals = np.where(idx >= 0, h_f[np.clip(idx, 0, None)], f_tsai)
    vals = np.minimum(vals, f_tsai)  # the start is part of every population
    return vals / f_tsai


def _write_outputs(
    out: Path, rows: list[dict], curves: dict, trials: int, seed: int, budget: int
) -> None:
    """``fig7.csv``, ``fig7_curves.csv`` (quartiles per evaluation), ``fig7.md``, ``fig7.png``."""
    write_csv(out / "fig7.csv", rows, _COLUMNS)
    crow = []
    for (nm, opt), (g, v) in curves.items():
        q = np.quantile(v, [0.25, 0.5, 0.75], axis=0)
        for i, n_ev in enumerate(g):
            crow.append(
                {
                    "noise": nm,
                    "optimizer": opt,
                    "nfe": int(n_ev),
                    "q25": float(q[0, i]),
                    "median": float(q[1, i]),
                    "q75": float(q[2, i]),
                }
            )
    write_csv(out / "fig7_curves.csv", crow, ("noise", "optimizer", "nfe", "q25", "median", "q75"))
    header = (
        f"Command: `handeye reproduce fig7 --trials {trials} --seed {seed}` "
        f"(budget {budget} evaluations per optimiser)\n\n"
    )
    (out / "fig7.md").write_text(header + fig7_markdown(rows, curves))
    plot_fig7(curves, out / "fig7.png")


def _vals(rows, nm, method, key):
    return np.array([r[key] for r in rows if r["noise"] == nm and r["method"] == method])


def fig7_markdown(rows: list[dict], curves: dict) -> str:
    """Final values per method, the evaluations to reach the median final value, and the
    "19%" checks."""
    noises = list(dict.fromkeys(r["noise"] for r in rows))
    lines: list[str] = []
    for nm in noises:
        n_seeds = len({r["seed"] for r in rows if r["noise"] == nm})
        lines += [
            f"### Noise model `{nm}`: {make_noise(nm).describe()}",
            "",
            f"Median [interquartile range] over {n_seeds} seeds. Objective e1 + e2 and its parts "
            "x 1e-3; change of the objective relative to Tsai's in parts per million (ppm).",
            "",
        ]
        lines += _method_table(rows, nm)
        lines += _convergence_table(curves, nm)
        lines += _claim_table(rows, nm)
        lines.append("")
    return "\n".join(lines)


def _method_table(rows: list[dict], nm: str) -> list[str]:
    """Quartiles of the objective, its terms and the errors of X, per method."""
    lines = [
        "| method | fobj | e1 | e2 | fobj vs Tsai (ppm) | rotation error (deg) | "
        "translation error (mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    f_tsai = _vals(rows, nm, "tsai", "fobj")
    for meth in (*METHODS, *OPTIMIZERS):
        f = _vals(rows, nm, meth, "fobj")
        cells = [
            "{1:.4f} [{0:.4f}, {2:.4f}]".format(*(1e3 * np.array(quartiles(f)))),
            "{1:.4f}".format(*(1e3 * np.array(quartiles(_vals(rows, nm, meth, "e1"))))),
            "{1:.4f}".format(*(1e3 * np.array(quartiles(_vals(rows, nm, meth, "e2"))))),
            "{1:+.0f} [{0:+.0f}, {2:+.0f}]".format(*(1e6 * np.array(quartiles(f / f_tsai - 1)))),
            "{1:.4f} [{0:.4f}, {2:.4f}]".format(*quartiles(_vals(rows, nm, meth, "rot_err_deg"))),
            "{1:.3f} [{0:.3f}, {2:.3f}]".format(*quartiles(_vals(rows, nm, meth, "trans_err_mm"))),
        ]
        lines.append(f"| {meth} | " + " | ".join(cells) + " |")
    return lines


def _convergence_table(curves: dict, nm: str) -> list[str]:
    """Per optimiser: the median curve's final reduction and the evaluations to 90% of it."""
    lines = ["", "Convergence (median curve of f / f_Tsai):", ""]
    lines += [
        "| optimiser | final reduction (ppm) | evaluations to 90% of it |",
        "|---|---|---|",
    ]
    for opt in OPTIMIZERS:
        g, v = curves[(nm, opt)]
        med = np.median(v, axis=0)
        red = 1 - med
        final = red[-1]
        reach = g[np.argmax(red >= 0.9 * final)] if final > 0 else 0
        lines.append(f"| {opt} | {1e6 * final:.0f} | {reach} |")
    return lines


def _claim_table(rows: list[dict], nm: str) -> list[str]:
    """The paper's 19 %: objective vs the best closed form, and ground truth vs Tsai."""
    best_cf = np.min([_vals(rows, nm, m, "fobj") for m in METHODS], axis=0)
    dlh = _vals(rows, nm, "dlh-gwo-de", "fobj")
    rot_t, tr_t = (
        _vals(rows, nm, "tsai", "rot_err_deg"),
        _vals(rows, nm, "tsai", "trans_err_mm"),
    )
    rot_d = _vals(rows, nm, "dlh-gwo-de", "rot_err_deg")
    tr_d = _vals(rows, nm, "dlh-gwo-de", "trans_err_mm")
    lines = [
        "",
        'The paper\'s "further 19% lower error than the closed forms" (DLH-GWO-DE from Tsai):',
        "",
        "| measure | median reduction | interquartile range | seeds improved |",
        "|---|---|---|---|",
    ]
    for label, a, b in (
        ("objective e1 + e2 vs the best closed form", best_cf, dlh),
        ("rotation error of X vs Tsai's", rot_t, rot_d),
        ("translation error of X vs Tsai's", tr_t, tr_d),
    ):
        red = 1 - b / a
        q1, med, q3 = quartiles(red)
        lines.append(
            f"| {label} | {100 * med:+.3f}% | [{100 * q1:+.3f}%, {100 * q3:+.3f}%] | "
            f"{int(np.sum(b < a))}/{len(a)} |"
        )
    return lines


def plot_fig7(curves: dict, path: Path) -> Path:
    """Best-so-far objective relative to Tsai's against evaluations: median and IQR band per
    optimiser, one panel per noise model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    noises = list(dict.fromkeys(k[0] for k in curves))
    fig, axes = plt.subplots(1, len(noises), figsize=(5.5 * len(noises), 4.2), squeeze=False)
    for ax, nm in zip(axes[0], noises, strict=True):
        for j, opt in enumerate(OPTIMIZERS):
            g, v = curves[(nm, opt)]
            q = 1e6 * (1 - np.quantile(v, [0.25, 0.5, 0.75], axis=0))
            ax.plot(g, q[1], color=f"C{j}", label=opt)
            ax.fill_between(g, q[0], q[2], color=f"C{j}", alpha=0.15, lw=0)
        ax.set_xscale("log")
        ax.set_xlabel("objective evaluations")
        ax.set_ylabel("reduction of e1 + e2 below Tsai's (ppm)")
        ax.set_title(f"noise {nm}: median and IQR over {v.shape[0]} seeds", fontsize=9)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.suptitle("fig7: refinement from the star scheme's Tsai solution (N = 19)", fontsize=10)
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
