"""Table 1 of the paper: 19 random views ("scheme one") against the star scheme ("scheme two",
|Pc| = 0.38 m, r = 0.06 m, N = 19), solved by Tsai, Park, Horaud and Daniilidis.

Each trial draws a new random pose set and new noise for both schemes (the star plan is fixed);
the paper's e1 and e2 (x 1e-3) and the errors of X against the truth are recorded per trial,
scheme and method. Trial k of noise model m uses ``numpy.random.default_rng([seed, m, k])``, so a
trial's result does not depend on how many trials run.

Outputs in ``out``: ``table1.csv`` (one row per noise model, trial, scheme and method: columns
``scheme, method, trial, e1, e2, rot_err_deg, trans_err_mm`` then ``noise, n_views``) and
``table1.md`` (the paper's layout, medians and interquartile ranges, the paper's numbers, the
reductions the paper claims).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from handeye.experiments.common import (
    METHODS,
    Progress,
    evaluate,
    fmt_med_iqr,
    make_noise,
    quartiles,
    random_plan,
    scheme_plan,
    simulate,
    write_csv,
)

__all__ = ["COLUMNS", "PAPER_TABLE1", "SCHEMES", "run_table1", "table1_markdown"]

SCHEMES = ("random", "scheme")
COLUMNS = (
    "scheme",
    "method",
    "trial",
    "e1",
    "e2",
    "rot_err_deg",
    "trans_err_mm",
    "noise",
    "n_views",
)
#: The paper's Table 1, units 1e-3: {scheme: {method: (e1, e2)}}.
PAPER_TABLE1 = {
    "random": {
        "tsai": (4.6795, 39.4150),
        "park": (4.6793, 39.4385),
        "horaud": (4.7931, 36.8387),
        "daniilidis": (14.9278, 18.3190),
    },
    "scheme": {
        "tsai": (1.1986, 2.8277),
        "park": (1.1978, 2.8296),
        "horaud": (1.1978, 2.8296),
        "daniilidis": (1.8772, 5.0873),
    },
}
_LABEL = {"random": "scheme one (19 random views)", "scheme": "scheme two (star, N=19)"}
_NAME = {"tsai": "Tsai", "park": "Park", "horaud": "Horaud", "daniilidis": "Daniilidis"}


def run_table1(
    trials: int = 100,
    seed: int = 0,
    out: Path | None = None,
    noise: tuple[str, ...] = ("pnp", "pnp-joint"),
    progress: Progress | None = None,
) -> list[dict]:
    """Run the Table 1 experiment; write ``table1.csv`` and ``table1.md`` into ``out``.

    Parameters
    ----------
    trials : int
        Trials per noise model (each: one random pose set and one noisy capture per scheme).
    seed : int
        Seed of every generator (module docstring).
    out : path, optional
        Output folder (created); None writes nothing.
    noise : tuple of str
        Noise models (:func:`handeye.experiments.common.make_noise`).
    progress : callable, optional
        ``progress(i, n)`` after each trial.

    Returns
    -------
    list of dict
        The CSV rows.
    """
    rows: list[dict] = []
    star = scheme_plan(19, 0.06, 0.38)
    total = trials * len(noise)
    done = 0
    for m, name in enumerate(noise):
        model = make_noise(name)
        for k in range(trials):
            rng = np.random.default_rng([seed, m, k])
            plans = {"random": random_plan(19, rng, 0.38), "scheme": star}
            for scheme in SCHEMES:
                cap = simulate(plans[scheme], rng, model)
                metrics, _, _ = evaluate(cap, METHODS)
                for method in METHODS:
                    rows.append(
                        {
                            "scheme": scheme,
                            "method": method,
                            "trial": k,
                            **metrics[method],
                            "noise": name,
                            "n_views": cap.n_views,
                        }
                    )
            done += 1
            if progress:
                progress(done, total)
    if out is not None:
        out = Path(out)
        write_csv(out / "table1.csv", rows, COLUMNS)
        header = f"Command: `handeye reproduce table1 --trials {trials} --seed {seed}`\n\n"
        (out / "table1.md").write_text(header + table1_markdown(rows))
    return rows


def _sel(rows, noise, scheme, method, key):
    return [
        r[key]
        for r in rows
        if r["noise"] == noise and r["scheme"] == scheme and r["method"] == method
    ]


def table1_markdown(rows: list[dict]) -> str:
    """The paper's layout for each noise model: e1, e2 (x 1e-3) and ground-truth errors,
    median [IQR], the paper's numbers, and the scheme-vs-random reductions of the medians."""
    from handeye.experiments.common import make_noise

    lines: list[str] = []
    noises = list(dict.fromkeys(r["noise"] for r in rows))
    n_trials = len({r["trial"] for r in rows})
    for noise in noises:
        lines += [
            f"### Noise model `{noise}`: {make_noise(noise).describe()}",
            "",
            f"e1, e2 in units of 1e-3 (the paper's), median [interquartile range] over "
            f"{n_trials} trials; consecutive view pairs.",
            "",
            "| scheme | " + " | ".join(f"{_NAME[m]} e1 | {_NAME[m]} e2" for m in METHODS) + " |",
            "|---|" + "---|---|" * len(METHODS),
        ]
        for scheme in SCHEMES:
            cells = []
            for m in METHODS:
                cells.append(fmt_med_iqr(_sel(rows, noise, scheme, m, "e1"), 1e3, 3))
                cells.append(fmt_med_iqr(_sel(rows, noise, scheme, m, "e2"), 1e3, 3))
            lines.append(f"| {_LABEL[scheme]} | " + " | ".join(cells) + " |")
        for scheme in SCHEMES:
            cells = [f"{v:.4f}" for m in METHODS for v in PAPER_TABLE1[scheme][m]]
            lines.append(f"| paper: {_LABEL[scheme]} | " + " | ".join(cells) + " |")
        lines += [
            "",
            "Error of X against the ground truth, median [interquartile range]:",
            "",
            "| scheme | "
            + " | ".join(f"{_NAME[m]} rot (deg) | {_NAME[m]} trans (mm)" for m in METHODS)
            + " |",
            "|---|" + "---|---|" * len(METHODS),
        ]
        for scheme in SCHEMES:
            cells = []
            for m in METHODS:
                cells.append(fmt_med_iqr(_sel(rows, noise, scheme, m, "rot_err_deg"), 1, 4))
                cells.append(fmt_med_iqr(_sel(rows, noise, scheme, m, "trans_err_mm"), 1, 3))
            lines.append(f"| {_LABEL[scheme]} | " + " | ".join(cells) + " |")
        lines += [
            "",
            "Reduction of the median, scheme two against scheme one (positive = the scheme is "
            "better; the paper: e1 +74%, e2 +92%):",
            "",
            "| method | e1 | e2 | rotation error | translation error |",
            "|---|---|---|---|---|",
        ]
        for m in METHODS:
            cells = []
            for key in ("e1", "e2", "rot_err_deg", "trans_err_mm"):
                a = quartiles(_sel(rows, noise, "random", m, key))[1]
                b = quartiles(_sel(rows, noise, "scheme", m, key))[1]
                cells.append(f"{100 * (1 - b / a):+.0f}%")
            lines.append(f"| {_NAME[m]} | " + " | ".join(cells) + " |")
        lines.append("")
    return "\n".join(lines)
