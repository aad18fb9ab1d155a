"""Figures 4, 5 and 6 of the paper: the star scheme's errors as N, r or |Pc| varies.

* fig4: |Pc| = 0.38 m, r = 0.06 m, N in 5..25 (paper: "N has little effect; errors fall
  slightly as N grows");
* fig5: |Pc| = 0.38 m, N = 19, r in 0.02..0.12 m (paper: "as r grows the rotation error rises
  and the translation error falls");
* fig6: r = 0.06 m, N = 19, |Pc| in 0.25..0.60 m (paper: "|Pc| hardly changes the rotation
  error; the translation error grows with |Pc|").

The paper's figures plot e1 and e2; we plot e1, e2 and the errors of X against the truth,
median and interquartile band over the trials, for Tsai (the paper's main method), for each
noise model. The star step is :func:`handeye.planning.default_step` for each (N, r, |Pc|).
Trial k of value v and noise model m uses ``numpy.random.default_rng([seed, m, v, k])``.

Outputs in ``out``: ``figN.csv`` (one row per noise model, value, trial and method),
``figN.md`` (medians per value, and Spearman's rank correlation of each median curve with the
swept variable, the trend the paper describes) and ``figN.png``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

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

__all__ = ["SWEEPS", "Sweep", "run_sweep", "sweep_markdown"]

METRICS = ("e1", "e2", "rot_err_deg", "trans_err_mm")
_YLABEL = {
    "e1": "e1 (x 1e-3)",
    "e2": "e2 (x 1e-3)",
    "rot_err_deg": "rotation error of X (deg)",
    "trans_err_mm": "translation error of X (mm)",
}
_SCALE = {"e1": 1e3, "e2": 1e3, "rot_err_deg": 1.0, "trans_err_mm": 1.0}


@dataclass(frozen=True)
class Sweep:
    """One of the paper's sweeps: the varied parameter, its values, the fixed ones, the claim."""

    name: str
    variable: str
    label: str
    values: tuple[float, ...]
    claim: str

    def plan_args(self, value: float) -> tuple[int, float, float]:
        """(N, r, |Pc|) of the star for one value of the swept variable."""
        n, r, pc = 19, 0.06, 0.38
        if self.variable == "n":
            n = int(value)
        elif self.variable == "radius_m":
            r = float(value)
        else:
            pc = float(value)
        return n, r, pc


SWEEPS = {
    "fig4": Sweep(
        "fig4",
        "n",
        "number of views N (|Pc| = 0.38 m, r = 0.06 m)",
        (5, 7, 9, 11, 13, 15, 17, 19, 21, 23, 25),
        "N has little effect; the errors fall slightly as N grows",
    ),
    "fig5": Sweep(
        "fig5",
        "radius_m",
        "star radius r, m (|Pc| = 0.38 m, N = 19)",
        tuple(np.round(np.arange(0.02, 0.121, 0.01), 3)),
        "as r grows the rotation error rises and the translation error falls",
    ),
    "fig6": Sweep(
        "fig6",
        "distance_m",
        "camera distance |Pc|, m (r = 0.06 m, N = 19)",
        tuple(np.round(np.arange(0.25, 0.601, 0.05), 3)),
        "|Pc| hardly changes the rotation error; the translation error grows with |Pc|",
    ),
}


def run_sweep(
    name: str,
    trials: int = 60,
    seed: int = 0,
    out: Path | None = None,
    noise: tuple[str, ...] = ("pnp", "pnp-joint"),
    progress: Progress | None = None,
) -> list[dict]:
    """Run one sweep (``"fig4"``, ``"fig5"`` or ``"fig6"``); write CSV, markdown and PNG.

    Parameters
    ----------
    name : str
        Which sweep (:data:`SWEEPS`).
    trials : int
        Noisy captures per value and noise model.
    seed : int
        Seed (module docstring).
    out : path, optional
        Output folder; None writes nothing.
    noise : tuple of str
        Noise models (:func:`handeye.experiments.common.make_noise`).
    progress : callable, optional
        ``progress(i, n)`` after each trial.

    Returns
    -------
    list of dict
        Rows ``noise, value, trial, method, n_views, e1, e2, rot_err_deg, trans_err_mm``.
    """
    sw = SWEEPS[name]
    rows: list[dict] = []
    total = len(noise) * len(sw.values) * trials
    done = 0
    for m, nm in enumerate(noise):
        model = make_noise(nm)
        for v_i, value in enumerate(sw.values):
            plan = scheme_plan(*sw.plan_args(value))
            for k in range(trials):
                rng = np.random.default_rng([seed, m, v_i, k])
                cap = simulate(plan, rng, model)
                metrics, _, _ = evaluate(cap, METHODS)
                for method in METHODS:
                    rows.append(
                        {
                            "noise": nm,
                            sw.variable: value,
                            "trial": k,
                            "method": method,
                            "n_views": cap.n_views,
                            **metrics[method],
                        }
                    )
                done += 1
                if progress:
                    progress(done, total)
    if out is not None:
        out = Path(out)
        cols = ("noise", sw.variable, "trial", "method", "n_views", *METRICS)
        write_csv(out / f"{name}.csv", rows, cols)
        header = f"Command: `handeye reproduce {name} --trials {trials} --seed {seed}`\n\n"
        (out / f"{name}.md").write_text(header + sweep_markdown(name, rows))
        plot_sweep(name, rows, out / f"{name}.png")
    return rows


def _curve(rows, sw: Sweep, noise: str, method: str, key: str) -> np.ndarray:
    """(len(values), 3) quartiles of ``key`` per swept value."""
    return np.array(
        [
            quartiles(
                r[key]
                for r in rows
                if r["noise"] == noise and r["method"] == method and r[sw.variable] == v
            )
            for v in sw.values
        ]
    )


def _spearman(x: np.ndarray, y: np.ndarray) -> float:
    from scipy.stats import spearmanr

    ok = np.isfinite(y)
    return float(spearmanr(x[ok], y[ok]).statistic) if ok.sum() > 2 else float("nan")


def sweep_markdown(name: str, rows: list[dict], method: str = "tsai") -> str:
    """Medians per value (Tsai) for each noise model, and the rank correlation of each median
    curve with the swept variable."""
    sw = SWEEPS[name]
    noises = list(dict.fromkeys(r["noise"] for r in rows))
    n_trials = len({r["trial"] for r in rows})
    x = np.array(sw.values, dtype=float)
    lines = [f"Paper's claim: {sw.claim}.", ""]
    for nm in noises:
        curves = {k: _curve(rows, sw, nm, method, k) for k in METRICS}
        lines += [
            f"### Noise model `{nm}`: {make_noise(nm).describe()}",
            "",
            f"{method.capitalize()}, median [interquartile range] over {n_trials} trials; e1 and "
            "e2 x 1e-3.",
            "",
            f"| {sw.variable} | e1 | e2 | rotation error (deg) | translation error (mm) |",
            "|---|---|---|---|---|",
        ]
        for i, v in enumerate(sw.values):
            cells = []
            for k in METRICS:
                q1, med, q3 = _SCALE[k] * curves[k][i]
                d = 4 if k == "rot_err_deg" else 3
                cells.append(f"{med:.{d}f} [{q1:.{d}f}, {q3:.{d}f}]")
            lines.append(f"| {v:g} | " + " | ".join(cells) + " |")
        rho = {k: _spearman(x, curves[k][:, 1]) for k in METRICS}
        first_last = {k: curves[k][-1, 1] / curves[k][0, 1] for k in METRICS}
        lines += [
            "",
            f"Trend over {sw.variable} (Spearman rho of the medians; ratio last/first value): "
            + "; ".join(f"{k} rho {rho[k]:+.2f}, ratio {first_last[k]:.2f}" for k in METRICS)
            + ".",
            "",
        ]
    return "\n".join(lines)


def plot_sweep(name: str, rows: list[dict], path: Path, method: str = "tsai") -> Path:
    """2 x 2 panels (e1, e2, rotation and translation error) against the swept variable:
    median and interquartile band per noise model."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    sw = SWEEPS[name]
    noises = list(dict.fromkeys(r["noise"] for r in rows))
    x = np.array(sw.values, dtype=float)
    fig, axes = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True)
    for ax, key in zip(axes.ravel(), METRICS, strict=True):
        for j, nm in enumerate(noises):
            c = _SCALE[key] * _curve(rows, sw, nm, method, key)
            color = f"C{j}"
            ax.plot(x, c[:, 1], "o-", color=color, ms=3, label=f"{nm} (median)")
            ax.fill_between(x, c[:, 0], c[:, 2], color=color, alpha=0.2, lw=0)
        ax.set_ylabel(_YLABEL[key])
        ax.grid(alpha=0.3)
        ax.set_ylim(bottom=0)
    for ax in axes[1]:
        ax.set_xlabel(sw.label)
    axes[0, 0].legend(fontsize=8)
    n_trials = len({r["trial"] for r in rows})
    fig.suptitle(
        f"{name}: star scheme, {method.capitalize()}, median and IQR over {n_trials} trials",
        fontsize=10,
    )
    fig.tight_layout()
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)
    return path
